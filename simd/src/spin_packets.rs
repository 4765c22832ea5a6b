//! Packet shading of spheres, cones, disks and cylinders (and of the
//! spheres and cones at lights and surfaces): psurf-core's
//! [`Spinning`] steps over [`F8`] lanes. The lanes of a packet that cross one
//! primitive share its photon path, so [`shade_spin`] forms the crossings,
//! their contributions and their MIS weights 8 rays at a time: the moved
//! merge vertices and Jacobians ([`Spinning::crossing`]), one packet of shadow
//! rays ([`SceneGeometry::occluded_lanes`]), the contributions before MIS
//! ([`Spinning::contribution`]) and every member's proxy, with the unmoved
//! segments' free-flight densities formed once.
//!
//! Lane by lane the result equals `Surface::shade`: the same f32 operations
//! on the same numbers as [`Spinning::prepare`] and
//! `psurf_core::estimator::mis::weight` (the proxies of every kind at
//! medium vertices: (t_i, t_j)-planes, spheres, cones, disks, cylinders,
//! hyperboloids and toroids, over the moved path), and the scalar weight
//! where a lane's proxies underflow, or where the set has a member these
//! proxies do not cover; those lanes take the kind's own scalar weight
//! ([`Spinning::weigh`]). For the spheres and cones at lights and surfaces
//! the covered proxies are those of the light and surface spheres and cones,
//! which read the emitter, and at quad lights those of the light planes
//! (whose packet shading, in `crate::surface_packets`, weighs with `weights` too).

use crate::surface_packets::{PacketShading, shade_roots};
use crate::wide_lanes::{F8, arrays, lane3, lanes};
use psurf_core::estimator::light_vertex::{Emitter, EmitterTerms};
use psurf_core::estimator::mis::{self, Crossing, Density, Moved, PathView, ProxyPath, Spinning};
use psurf_core::estimator::{Combine, EstimatorSet, EvalContext, Kind, LightPlane};
use psurf_core::lanes::{Lane, LaneSet, V3, is_finite, neg, scale, splat3, sub};
use psurf_core::math::PI;
use psurf_core::scene::SceneGeometry;
use psurf_core::{Rgb, Vec3};

/// The most members [`weights`] weighs in lanes.
const SPIN_MIS_MAX: usize = 16;

/// Adds to `local[l]`, for each lane `l` in `live`, the contribution `c`
/// (one array per channel) times the lane weight `w[l]`, or where that is
/// NaN (the lane weights do not cover the lane) what `scalar(l, c_l)`, the
/// kind's own scalar MIS weighting, gives.
#[inline(always)]
pub(crate) fn add_weighted(
    live: LaneSet,
    c: &[[f32; 8]; 3],
    w: &[f32; 8],
    local: &mut [Rgb; 8],
    mut scalar: impl FnMut(usize, Rgb) -> Rgb,
) {
    live.for_each(|l| {
        let cl = lane3(c, l);
        local[l] += if w[l].is_nan() { scalar(l, cl) } else { cl * w[l] };
    });
}

/// The radiance the crossings `roots` (per lane, NaN: none) of one sphere,
/// cone, disk or cylinder `prim` add to the lanes `at.lanes` of `at.out`: per lane
/// the sum `Surface::eval` forms, in the same order.
#[inline]
pub fn shade_spin<G: SceneGeometry + ?Sized, P: Spinning>(prim: &P, at: &mut PacketShading<'_, G>, roots: [F8; 2]) {
    let (ctx, pkt, segs, rays) = (at.ctx, at.pkt, at.segs, &mut *at.rays);
    let (o, d) = (pkt.o, pkt.d);
    let enter = pkt.s_enter;
    shade_roots(pkt, at.lanes, roots, at.out, |s, has, local| {
        let x = prim.crossing::<F8>(o, d, s);
        let cand = x.ok.bits() & has;
        if cand.is_empty() {
            return LaneSet::NONE;
        }
        // The re-connections to x_1, traced back from the merge vertices.
        *rays += cand.count() as u64;
        let (y0, w1) = (arrays(x.y0), arrays(x.w1));
        let len = lanes(prim.shadow_len(&x));
        let live = cand & !ctx.geometry.occluded_lanes(&y0, &arrays(neg(x.w1)), &len, cand);
        if live.is_empty() {
            return LaneSet::NONE;
        }
        let c = arrays(prim.contribution::<F8>(ctx.medium, &x, d, s - enter));
        let w = lanes(weights(
            ctx,
            &MovedPaths {
                key: prim.path_key(),
                emitter: prim.emitter(),
                normal8: None,
                turned: &[],
                x: &x,
                d,
                live,
            },
        ));
        let (t1, t2) = (lanes(x.t1), x.t2.map(lanes));
        add_weighted(live, &c, &w, local, |l, c| {
            let seg = segs[l].as_ref().expect("live lanes have segments");
            let m = Moved {
                c,
                y0: lane3(&y0, l),
                w1: lane3(&w1, l),
                t1: t1[l],
                t2: t2.map(|t| t[l]),
            };
            prim.weigh(ctx, seg, m)
        });
        live
    });
}

/// The moved paths of one primitive's crossings in a packet, as the packet
/// weights ([`weights`]) read them.
#[derive(Clone, Copy)]
pub(crate) struct MovedPaths<'a> {
    /// The photon path the primitive came from.
    pub key: mis::PathKey,
    /// The emitter at x_1, for the kinds at lights and surfaces.
    pub emitter: Option<Emitter>,
    /// The emitter's normal per lane (a uv-surface's crossings of a moved
    /// sphere light), read in place of the emitter's own by its proxies and
    /// the emitted direction's density.
    pub normal8: Option<V3<F8>>,
    /// The moved ω_2, ω_3, … per lane, in order, where the crossing moves
    /// more of the path than its last segment (a hyperboloid's or toroid's
    /// spin at x_i turns ω_2 … ω_i); empty otherwise. The rest of the path
    /// is the stored one.
    pub turned: &'a [V3<F8>],
    /// The crossings: merge vertices and the moved last segment.
    pub x: &'a Crossing<F8>,
    /// The camera directions.
    pub d: V3<F8>,
    /// The lanes to weigh.
    pub live: LaneSet,
}

/// Per lane in `q.live`, the MIS weight `mis::weighted` gives the crossing
/// `q.x` of the camera rays `q.d`, or NaN where that lane takes `mis::weighted`
/// itself: every lane where the set is not one [`weights`] covers (the
/// average; more than [`SPIN_MIS_MAX`] members; a member that applies and
/// is not, at medium vertices, one of the kinds at medium vertices (the
/// (t_i, t_j)-planes, spheres, cones, disks, cylinders, hyperboloids and
/// toroids), or, at lights and surfaces (`emitter`), a light or surface
/// sphere or cone, at a quad light a light plane other than
/// `ua-planes-smis`, or at a sphere or mesh light a uv-surface), and lanes
/// whose proxies underflow (the log-space branch). Other lanes are
/// unspecified.
///
#[inline]
pub(crate) fn weights<G: SceneGeometry + ?Sized>(ctx: &EvalContext<'_, G>, q: &MovedPaths<'_>) -> F8 {
    let (key, emitter) = (q.key, q.emitter);
    // One instance per side, so that the one at medium vertices holds no
    // code that reads an emitter: in a single one the compiler hoisted the
    // emitter members' terms out of the member loop and ran them on an
    // absent emitter's bytes, whose subnormals stall Intel cores.
    let mut m = Members {
        list: [(0usize, Kind::Cone); SPIN_MIS_MAX],
        count: 0,
        deepest: 0,
        polar: false,
    };
    match emitter {
        None => match members_of::<false>(ctx.set, key, None, &mut m) {
            Cover::Lanes if m.deepest <= SHALLOW => weights_with::<G, false, { SHALLOW + 1 }>(ctx, q, &m),
            Cover::Lanes => weights_with::<G, false, { mis::MAX_DEPTH + 1 }>(ctx, q, &m),
            Cover::One => F8::splat(1.0),
            Cover::Scalar => F8::splat(f32::NAN),
        },
        Some(_) => match members_of::<true>(ctx.set, key, emitter, &mut m) {
            Cover::Lanes => weights_with::<G, true, 3>(ctx, q, &m),
            Cover::One => F8::splat(1.0),
            Cover::Scalar => F8::splat(f32::NAN),
        },
    }
}

/// The deepest path view of [`weights`]' shallow instance at medium
/// vertices (planes over segments 1 to 3, spheres, cones, disks,
/// cylinders, hyperboloids at x_2). The deeper sets (planes of later
/// segments, hyperboloids at x_3 on, toroids) take one as deep as any set
/// reads (arrays that deep for every set were slower on `cones+cylinders`).
const SHALLOW: usize = 3;

/// Which members [`weights`] weighs in lanes (the members themselves are
/// written into the caller's [`Members`], which the instance then reads in
/// place).
enum Cover {
    /// One member applies: the weight is 1.
    One,
    /// The lanes take the scalar weight.
    Scalar,
    /// The members found, in order.
    Lanes,
}

/// The members that apply to a path, and the deepest segment their proxies read.
struct Members {
    list: [(usize, Kind); SPIN_MIS_MAX],
    count: usize,
    deepest: usize,
    /// Whether a member's proxy reads the polar density at x_1.
    polar: bool,
}

/// The members of `set` that apply to the path of `key` (`Kind::applies_to`:
/// its length, and a surface vertex before the merge vertex exactly where
/// the own member has one), in order, if [`weights`] covers them all (at
/// medium vertices, or at the emitter `emitter`, `AT_EMITTER`).
#[inline(always)]
fn members_of<const AT_EMITTER: bool>(
    set: &EstimatorSet,
    key: mis::PathKey,
    emitter: Option<Emitter>,
    m: &mut Members,
) -> Cover {
    let emitter = if AT_EMITTER { emitter } else { None };
    if set.members.len() == 1 {
        return Cover::One;
    }
    if set.combine != Combine::Mis {
        return Cover::Scalar;
    }
    let (n, own) = (key.length as usize, key.member as usize);
    let through = set.members[own].surface_vertex();
    for (i, k) in set.members.iter().enumerate() {
        if !k.applies(n) || k.surface_vertex() != through {
            continue;
        }
        // Every kind named (no wildcard): a new kind must say whether its
        // proxy has a lane form here.
        let covered = match *k {
            Kind::Sphere
            | Kind::Cone
            | Kind::Disk
            | Kind::Cylinder
            | Kind::Plane { .. }
            | Kind::Hyperboloid { .. }
            | Kind::Toroid { .. } => emitter.is_none(),
            Kind::LightSphere | Kind::SurfaceSphere | Kind::LightCone | Kind::SurfaceCone => emitter.is_some(),
            // At quad lights, every light plane but the exact rotation mean.
            Kind::LightPlane { form: p } => p != LightPlane::UaSmis && emitter.and_then(|e| e.quad()).is_some(),
            // At sphere and mesh lights.
            Kind::UvSurface => matches!(emitter, Some(Emitter::Sphere { .. } | Emitter::Triangle { .. })),
            // The biased kernels never combine (one member: `Cover::One` above).
            Kind::Beam | Kind::Point => false,
        };
        if !covered || m.count == SPIN_MIS_MAX {
            return Cover::Scalar;
        }
        m.list[m.count] = (i, *k);
        m.count += 1;
        m.deepest = m.deepest.max(k.mis_depth().min(n));
        m.polar |= k.mis_densities().contains(&Density::Polar);
    }
    if m.count <= 1 { Cover::One } else { Cover::Lanes }
}

/// [`weights`] at an emitter (`AT_EMITTER`) or at medium vertices, for
/// path views of at most `N - 1` segments.
fn weights_with<G: SceneGeometry + ?Sized, const AT_EMITTER: bool, const N: usize>(
    ctx: &EvalContext<'_, G>,
    q: &MovedPaths<'_>,
    members: &Members,
) -> F8 {
    let MovedPaths {
        key,
        normal8,
        turned,
        x,
        d,
        live,
        ..
    } = *q;
    let emitter = if AT_EMITTER { q.emitter } else { None };
    let set = ctx.set;
    let scalar = F8::splat(f32::NAN);
    let own = key.member as usize;
    let deepest = members.deepest;
    let medium = ctx.medium;
    // The path as `mis::weighted` reads it, one direction and length per
    // segment: the stored path (at medium vertices, n ≥ 2) with the
    // crossing's moved ω_1 and t_1, its t_2 where it moves it (cylinders)
    // and the directions it turns (`turned`); at lights and surfaces,
    // segment 1 alone.
    let zero3 = splat3::<F8>(Vec3::ZERO);
    let mut dirs = [zero3; N];
    let mut lens = [F8::splat(0.0); N];
    // Segments no member reads are left out (`mis::weighted`'s view holds
    // them as deep as the deepest member that applies at the length).
    let depth = if emitter.is_none() {
        for k in 2..=deepest {
            let (w, t) = PathView::stored_segment(ctx.vertices, key.vertex as usize, k);
            (dirs[k], lens[k]) = (splat3(w), F8::splat(t));
        }
        if let Some(t2) = x.t2 {
            lens[2] = t2;
        }
        // (Directions past the deepest segment a member reads are not read.)
        for (k, w) in turned.iter().enumerate().take(deepest.saturating_sub(1)) {
            dirs[k + 2] = *w;
        }
        deepest
    } else {
        1
    };
    (dirs[1], lens[1]) = (x.w1, x.t1);
    let (w1, w2) = (dirs[1], dirs[2]);
    // The free-flight densities of the segments, each formed once (and
    // once for all lanes where every lane has the same length: an unmoved
    // segment), as `mis::weight` caches them.
    let density = |tk: F8| {
        let tl = lanes(tk);
        let first = tl[live.lowest().unwrap_or(0)];
        let mut same = true;
        live.for_each(|l| same &= tl[l].to_bits() == first.to_bits());
        if same {
            F8::splat(medium.distance_pdf(first))
        } else {
            medium.distance_pdf_lanes(tk)
        }
    };
    let mut pdfs = [F8::splat(f32::NAN); N];
    for k in 1..=depth {
        pdfs[k] = density(lens[k]);
    }
    let azimuth = F8::splat(1.0 / (2.0 * PI));
    // The emitter's terms, from the fields of its own variant only; known
    // to be there in the instance at an emitter (whose callers have one),
    // so the proxies' checks of them fold away.
    let terms = if AT_EMITTER {
        Some(EmitterTerms::new(emitter.unwrap_or(Emitter::Point), normal8, w1, d))
    } else {
        None
    };
    let view = LaneView {
        dirs: &dirs,
        lens: &lens,
        x0: x.y0,
        d,
        terms: terms.as_ref(),
    };
    // The densities the members divide by, each formed once for all of
    // them (`Kind::mis_densities` does not depend on the path): p(μ_1) =
    // 2π ρ(ω_2 · ω_1) only where a member reads it.
    let polar = if members.polar {
        F8::splat(2.0 * PI) * medium.phase.eval_lanes(w2, w1)
    } else {
        F8::splat(f32::NAN)
    };
    let zero = F8::splat(0.0);
    let (emission, uv) = terms.as_ref().map_or((zero, zero), |t| (t.emission, t.uv.1));
    let one = F8::splat(1.0);
    let eval_dim = |dim: Density| match dim {
        Density::Distance(k) => pdfs[k],
        Density::Polar => polar,
        Density::Azimuth => azimuth,
        Density::Emission => emission,
        Density::UvEmitter => uv,
        Density::Unit => one,
    };
    let mut own_p = F8::splat(0.0);
    let mut sum = F8::splat(0.0);
    for &(m, k) in &members.list[..members.count] {
        let (jac, [a, b]) = k.mis_terms(&view);
        let p = F8::splat(set.fractions[m]) * (jac / (eval_dim(a) * eval_dim(b)));
        sum = sum + p;
        if m == own {
            own_p = p;
        }
    }
    let ok = own_p.gt(F8::splat(0.0)) & is_finite(own_p) & is_finite(sum);
    F8::select(ok, own_p / sum, scalar)
}

/// The moved paths of a packet's lanes as the proxies read them
/// ([`ProxyPath`]): the segments `weights_with` holds, the merge vertices,
/// the camera directions and the emitter's terms.
struct LaneView<'a, const N: usize> {
    dirs: &'a [V3<F8>; N],
    lens: &'a [F8; N],
    x0: V3<F8>,
    d: V3<F8>,
    terms: Option<&'a EmitterTerms<F8>>,
}

impl<const N: usize> ProxyPath<F8> for LaneView<'_, N> {
    #[inline(always)]
    fn dir(&self, k: usize) -> V3<F8> {
        self.dirs[k]
    }
    #[inline(always)]
    fn len(&self, k: usize) -> F8 {
        self.lens[k]
    }
    /// `PathView::pos` in lanes.
    #[inline(always)]
    fn pos(&self, k: usize) -> V3<F8> {
        let mut p = self.x0;
        for q in 1..=k {
            p = sub(p, scale(self.dirs[q], self.lens[q]));
        }
        p
    }
    #[inline(always)]
    fn x0(&self) -> V3<F8> {
        self.x0
    }
    #[inline(always)]
    fn d(&self) -> V3<F8> {
        self.d
    }
    #[inline(always)]
    fn emitter(&self) -> Option<&EmitterTerms<F8>> {
        self.terms
    }
}
