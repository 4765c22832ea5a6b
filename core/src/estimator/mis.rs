//! MIS between the members of an estimator set (docs/math/mis.md).
//!
//! Every unbiased estimator integrates two photon dimensions A_s analytically
//! and divides by its Jacobian J_s, so its value on a path z is
//! C_s(z) = F(z) / p̂_s(z) with the pdf proxy
//!
//! ```text
//! p̂_s(z) = Π_{dims ∉ A_s} p(dim) · J_s(z) = [Π_all p(dim)] · J_s(z) / Π_{dims ∈ A_s} p(dim).
//! ```
//!
//! The bracket is the same for every member, so the balance heuristic only
//! needs the ratio r_s = J_s / Π_{A_s} p(dim). The tracer's densities are
//! p(t_k) = the free-flight pdf of the in-medium length, and for a direction
//! sampled at x_k about ω_{k+1} with the phase function, p(μ_k) = 2π ρ(μ_k)
//! and p(φ_k) = 1/(2π). The ratios are formed in log space, so that
//! transmittances that underflow f32 (thousands of mean free paths) still
//! give weights that sum to one.

use super::light_vertex::{Emitter, EmitterTerms};
use super::{Combine, EstimatorSet, EvalContext, Kind};
use crate::lanes::{self, Lane, V3, length, neg, splat3, sub, vec3};
use crate::math::{PI, ln};
use crate::medium::Medium;
use crate::photon::PhotonVertex;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};

/// The most segments a path view holds: plane index 8, or the axis segment
/// above a hyperboloid's spin vertex.
pub const MAX_DEPTH: usize = super::MAX_PLANE_INDEX as usize + 1;

/// The geometry of a found path z that the MIS proxies read: for segments
/// k = 1..=depth (segment 1 ends at the merge vertex x_0) the unit direction
/// ω_k and the in-medium length t_k, the merge vertex and the camera direction.
#[derive(Clone, Copy, Debug)]
pub struct PathView {
    /// Number of scattering vertices (x_0 is the n-th after the light).
    pub n: usize,
    /// How many segments `dirs` and `lens` hold (index 0 unused).
    pub depth: usize,
    /// Directions ω_k.
    pub dirs: [Vec3; MAX_DEPTH + 1],
    /// In-medium lengths t_k.
    pub lens: [f32; MAX_DEPTH + 1],
    /// The merge vertex x_0.
    pub x0: Vec3,
    /// Camera ray direction.
    pub d: Vec3,
    /// For single scattering and paths through a surface vertex: the
    /// emitter at x_1 (set by the estimators at lights and surfaces, which
    /// know it), and the terms its proxies read.
    pub emitter: Option<(Emitter, EmitterTerms<f32>)>,
}

impl PathView {
    /// The view of the stored path whose merge vertex would be
    /// `verts[m]` (which need not be stored), of length `n`, with the
    /// segments `depth` deep the set's proxies read; the estimator then
    /// overwrites what it moved.
    pub fn new(verts: &[PhotonVertex], m: usize, n: usize, depth: usize, x0: Vec3, d: Vec3) -> Self {
        debug_assert!(depth <= n && depth <= MAX_DEPTH && m >= depth);
        let mut z = PathView {
            n,
            depth,
            dirs: [Vec3::ZERO; MAX_DEPTH + 1],
            lens: [0.0; MAX_DEPTH + 1],
            x0,
            d,
            emitter: None,
        };
        for k in 1..=depth {
            (z.dirs[k], z.lens[k]) = Self::stored_segment(verts, m, k);
        }
        z
    }

    /// Segment k (ω_k, t_k) of the stored path whose merge vertex would be
    /// `verts[m]`, as [`PathView::new`] reads it.
    #[inline(always)]
    pub fn stored_segment(verts: &[PhotonVertex], m: usize, k: usize) -> (Vec3, f32) {
        let v = &verts[m - k];
        (v.dir, v.t_hat - v.t_enter)
    }

    /// Whether the path's vertex before the merge vertex is a surface bounce.
    #[inline]
    pub fn through_surface(&self) -> bool {
        matches!(self.emitter, Some((Emitter::Surface { .. }, _)))
    }

    /// Sets the last segment (into the merge vertex) to direction `w1` and length `t1`.
    #[inline]
    pub fn set_last(&mut self, w1: Vec3, t1: f32) {
        self.dirs[1] = w1;
        self.lens[1] = t1;
    }

    /// Records the light a light-vertex estimator moved the path from, for
    /// the emitted direction `w` (after the camera direction is set).
    #[inline]
    pub fn set_emitter(&mut self, e: &Emitter, w: Vec3) {
        self.emitter = Some((*e, EmitterTerms::new(*e, None, splat3(w), splat3(self.d))));
    }

    /// The vertex x_k = x_0 - Σ_{k' ≤ k} t_k' ω_k', for k < n (a medium
    /// vertex, whose outgoing segment lies wholly in the medium).
    #[inline]
    pub fn pos(&self, k: usize) -> Vec3 {
        let mut x = self.x0;
        for q in 1..=k {
            x -= self.dirs[q] * self.lens[q];
        }
        x
    }
}

/// The path an estimator's MIS proxy reads ([`Kind::mis_terms`]), in lanes
/// of `L`: the scalar weights read a [`PathView`], the packet weights of
/// `psurf-simd` 8 moved paths at once.
pub trait ProxyPath<L: Lane> {
    /// The unit direction ω_k of segment k (k = 1 ends at x_0).
    fn dir(&self, k: usize) -> V3<L>;
    /// The in-medium length t_k of segment k.
    fn len(&self, k: usize) -> L;
    /// The vertex x_k = x_0 - Σ_{q ≤ k} t_q ω_q.
    fn pos(&self, k: usize) -> V3<L>;
    /// The merge vertex x_0.
    fn x0(&self) -> V3<L>;
    /// The camera ray direction.
    fn d(&self) -> V3<L>;
    /// The terms of the emitter at x_1, for the kinds at lights and surfaces.
    fn emitter(&self) -> Option<&EmitterTerms<L>>;
    /// The exact mean over rotations of a rotated light plane's proxy
    /// (`ua-planes-smis`), where these lanes form it (the scalar path: a
    /// closed form in f64); `None` elsewhere.
    fn exact_rotation_mean(&self, q: &super::light_vertex::QuadLight) -> Option<L> {
        let _ = q;
        None
    }
}

impl ProxyPath<f32> for PathView {
    #[inline(always)]
    fn dir(&self, k: usize) -> V3<f32> {
        splat3(self.dirs[k])
    }
    #[inline(always)]
    fn len(&self, k: usize) -> f32 {
        self.lens[k]
    }
    #[inline(always)]
    fn pos(&self, k: usize) -> V3<f32> {
        splat3(PathView::pos(self, k))
    }
    #[inline(always)]
    fn x0(&self) -> V3<f32> {
        splat3(self.x0)
    }
    #[inline(always)]
    fn d(&self) -> V3<f32> {
        splat3(self.d)
    }
    #[inline(always)]
    fn emitter(&self) -> Option<&EmitterTerms<f32>> {
        self.emitter.as_ref().map(|(_, t)| t)
    }
    fn exact_rotation_mean(&self, q: &super::light_vertex::QuadLight) -> Option<f32> {
        let xl = self.x0 - self.dirs[1] * self.lens[1];
        Some(q.mean_chord_jacobian(xl, self.dirs[1], self.d))
    }
}

/// A density of the photon tracer over one dimension of a path: what an
/// estimator's proxy divides its Jacobian by ([`Kind::mis_terms`]); the
/// scalar and the packet weights each evaluate it their own way (the packet
/// forms each once for 8 lanes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Density {
    /// p(t_k): the free-flight pdf of the in-medium length of segment k.
    Distance(usize),
    /// p(μ_1) = 2π ρ(ω_2 · ω_1): the polar cosine of the phase sample at x_1.
    Polar,
    /// p(φ) = 1/(2π): an azimuth about the phase sample's (or emission's) axis.
    Azimuth,
    /// The solid-angle density of the emitted direction at the light (both
    /// dimensions of the direction).
    Emission,
    /// 1: a placeholder for a density already counted (with `Emission`), or
    /// of a light's parameters.
    Unit,
    /// What a uv-surface's proxy divides by: the emitted direction's density
    /// at a sphere light, 1 at a mesh light's triangle
    /// ([`super::light_vertex::EmitterTerms::uv`]).
    UvEmitter,
}

impl Density {
    #[inline]
    fn eval(self, z: &PathView, medium: &Medium) -> f32 {
        match self {
            Density::Distance(k) => medium.distance_pdf(z.lens[k]),
            Density::Polar => 2.0 * PI * medium.phase.eval(z.dirs[2], z.dirs[1]),
            Density::Azimuth => 1.0 / (2.0 * PI),
            Density::Emission => z.emitter.as_ref().map_or(0.0, |(_, t)| t.emission),
            Density::UvEmitter => z.emitter.as_ref().map_or(0.0, |(_, t)| t.uv.1),
            Density::Unit => 1.0,
        }
    }

    /// [`Density::eval`], with the free-flight densities of the segments
    /// kept in `cache` (NaN: not yet computed): members of a set share
    /// segments, and each density is an exponential.
    #[inline]
    fn eval_cached(self, z: &PathView, medium: &Medium, cache: &mut [f32; MAX_DEPTH + 1]) -> f32 {
        match self {
            Density::Distance(k) => {
                if cache[k].is_nan() {
                    cache[k] = medium.distance_pdf(z.lens[k]);
                }
                cache[k]
            }
            _ => self.eval(z, medium),
        }
    }

    #[inline]
    fn ln_eval(self, z: &PathView, medium: &Medium) -> f32 {
        match self {
            Density::Distance(k) => medium.ln_distance_pdf(z.lens[k]),
            _ => ln(self.eval(z, medium)),
        }
    }
}

impl Kind {
    /// Whether it can produce a path with `n` scattering vertices.
    #[inline]
    pub fn applies(&self, n: usize) -> bool {
        n >= self.min_length() as usize && n <= self.max_length() as usize
    }

    /// Whether it can produce the path `z`: its length, and whether its
    /// vertex before the merge vertex is a surface.
    #[inline]
    pub fn applies_to(&self, z: &PathView) -> bool {
        self.applies(z.n) && self.surface_vertex() == z.through_surface()
    }

    /// [`Kind::mis_terms`] on a scalar path view: one out-of-line instance
    /// (inlined into the member loop of [`weight`], every kind's Jacobian
    /// made that loop 40% more instructions on `3-planes+spheres`).
    #[inline(never)]
    fn scalar_terms(&self, z: &PathView) -> (f32, [Density; 2]) {
        self.mis_terms(z)
    }

    /// r_s(z) = J_s(z) / Π_{dims ∈ A_s} p(dim) (module docs); may be 0 or
    /// infinite where the densities underflow.
    pub fn proxy(&self, z: &PathView, medium: &Medium) -> f32 {
        let (jac, [a, b]) = self.scalar_terms(z);
        jac / (a.eval(z, medium) * b.eval(z, medium))
    }

    /// [`Kind::proxy`] with the free-flight densities cached across members
    /// ([`Density::eval_cached`]).
    #[inline]
    fn proxy_cached(&self, z: &PathView, medium: &Medium, cache: &mut [f32; MAX_DEPTH + 1]) -> f32 {
        let (jac, [a, b]) = self.scalar_terms(z);
        jac / (a.eval_cached(z, medium, cache) * b.eval_cached(z, medium, cache))
    }

    /// ln r_s(z), finite where [`Kind::proxy`] underflows or overflows;
    /// `-inf` where J_s vanishes.
    pub fn ln_proxy(&self, z: &PathView, medium: &Medium) -> f32 {
        let (jac, [a, b]) = self.scalar_terms(z);
        ln(jac) - a.ln_eval(z, medium) - b.ln_eval(z, medium)
    }
}

/// The photon path a primitive was built from, as MIS needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PathKey {
    /// Index the merge vertex x_0 has (or would have) in the photon vertex
    /// array; the path's other vertices precede it.
    pub vertex: u32,
    /// Member of the estimator set that built the primitive.
    pub member: u8,
    /// Path length (scattering vertices; x_0 is the `length`-th after the light).
    pub length: u8,
}

/// What a [`Spinning`] kind's crossing moved in the stored path, with the
/// contribution before MIS ([`Spinning::prepare`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Moved {
    /// Contribution before the MIS weight.
    pub c: Rgb,
    /// The merge vertex x_0.
    pub y0: Vec3,
    /// The moved ω_1.
    pub w1: Vec3,
    /// The moved t_1.
    pub t1: f32,
    /// The moved t_2, if it moved.
    pub t2: Option<f32>,
}

impl Moved {
    /// Writes what moved into the path view.
    #[inline]
    pub fn apply(&self, z: &mut PathView) {
        z.set_last(self.w1, self.t1);
        if let Some(t2) = self.t2 {
            z.lens[2] = t2;
        }
    }
}

/// A crossing of a spinning surface in lanes of `L`, before its shadow
/// rays: where the moved merge vertex lies, what moved in the last two
/// segments, and the crossing's Jacobian.
#[derive(Clone, Copy, Debug)]
pub struct Crossing<L: Lane> {
    /// The merge vertex x_0 = o + s d.
    pub y0: V3<L>,
    /// The moved ω_1 (unit, from x_1 towards x_0).
    pub w1: V3<L>,
    /// The moved t_1: x_1 = x_0 - t_1 ω_1, the shadow ray's length.
    pub t1: L,
    /// The moved t_2, for the kinds that move it (cylinders).
    pub t2: Option<L>,
    /// |scaled normal · d|.
    pub jac: L,
    /// The lanes whose crossing adds something, before the shadow ray (not
    /// grazing).
    pub ok: L::Mask,
}

impl<L: Lane> Crossing<L> {
    /// A crossing at x_0 = `y0` that moves only the last segment (to `w1`,
    /// `t1`), with its Jacobian `jac` and the lanes `ok` it keeps.
    #[inline(always)]
    pub fn last_moved(y0: V3<L>, (w1, t1): (V3<L>, L), jac: L, ok: L::Mask) -> Self {
        Crossing {
            y0,
            w1,
            t1,
            t2: None,
            jac,
            ok,
        }
    }

    /// ω_1* and t_1* of a crossing at `y0` of a surface whose last segment
    /// pivots about x_1 = `pivot` (cones, disks): the unit direction from the
    /// pivot towards x_0 and their distance.
    #[inline(always)]
    pub fn from_pivot(pivot: Vec3, y0: V3<L>) -> (V3<L>, L) {
        let x = sub(y0, splat3(pivot));
        let t1 = length(x);
        ([x[0] / t1, x[1] / t1, x[2] / t1], t1)
    }
}

/// Where a spinning primitive's photon path starts: its key, and for the
/// kinds at lights and surfaces the emitter at x_1 (their proxies read it).
/// `spinning_surface!` implements it from the primitive's `key` and
/// `emitter` fields.
pub trait PathOrigin {
    /// The photon path the primitive came from.
    fn path_key(&self) -> PathKey;
    /// The emitter at x_1; `None` for the kinds at medium vertices.
    #[cfg(any(feature = "light-spheres", feature = "light-cones"))]
    #[inline(always)]
    fn emitter(&self) -> Option<super::light_vertex::Emitter> {
        None
    }
}

/// The shading of the spinning kinds that move only the last one or two
/// segments (spheres, cones, disks, cylinders, and the spheres and cones at
/// lights and surfaces), written once over [`Lane`]: the scalar
/// `Surface::shade` is [`Spinning::shade_crossing`] ([`Spinning::prepare`],
/// then [`Spinning::weigh`]); the packet shading of `psurf-simd` runs the
/// same steps in 8 lanes.
pub trait Spinning: PathOrigin {
    /// The crossing at distance `s` along the camera ray `o + s d`.
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> Crossing<L>;
    /// The contribution before MIS of the crossing `x` of the camera ray of
    /// direction `d`, whose camera segment in the medium has length `cam`
    /// before it (negative or NaN: none).
    fn contribution<L: Lane>(&self, medium: &Medium, x: &Crossing<L>, d: V3<L>, cam: L) -> V3<L>;

    /// The shadow ray's length from the merge vertex back towards x_1: t_1,
    /// or, where x_1 is on a light or a surface (an emitter), short of it as
    /// the path tracer's shadow rays stop (a light may sit on a surface, and
    /// an area light is one).
    #[inline(always)]
    fn shadow_len<L: Lane>(&self, x: &Crossing<L>) -> L {
        #[cfg(any(feature = "light-spheres", feature = "light-cones"))]
        if self.emitter().is_some() {
            return x.t1 * L::splat(1.0 - crate::pt::SHADOW_END_EPS);
        }
        x.t1
    }

    /// The MIS-weighted contribution of the prepared crossing `m`:
    /// [`weighted`] with what moved written by [`Moved::apply`], and the
    /// emitted direction where x_1 is an emitter.
    #[inline]
    fn weigh<G: SceneGeometry + ?Sized>(&self, ctx: &EvalContext<'_, G>, seg: &super::Segment, m: Moved) -> Rgb {
        #[cfg(any(feature = "light-spheres", feature = "light-cones"))]
        if let Some(e) = self.emitter() {
            return super::light_vertex::weigh_at_emitter(ctx, self.path_key(), &e, seg, m);
        }
        weighted(ctx, self.path_key(), m.c, m.y0, seg.ray.d, |z| m.apply(z))
    }

    /// `Surface::shade` of the kinds: [`Spinning::prepare`], then [`Spinning::weigh`].
    #[inline]
    fn shade_crossing<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &super::Segment,
        s: f32,
        rays: &mut u64,
    ) -> Rgb {
        self.prepare(ctx, seg, s, rays)
            .map_or(Rgb::ZERO, |m| self.weigh(ctx, seg, m))
    }

    /// The crossing at camera-ray distance `s` before its MIS weight: the
    /// moved segments and the contribution, or `None` where it adds nothing
    /// (grazing, or the re-connection to x_1 is occluded).
    #[inline]
    fn prepare<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &super::Segment,
        s: f32,
        rays: &mut u64,
    ) -> Option<Moved> {
        let d = splat3(seg.ray.d);
        let x = self.crossing::<f32>(splat3(seg.ray.o), d, s);
        let (y0, w1) = (vec3(x.y0), vec3(x.w1));
        if !(x.ok && ctx.visible(y0, vec3(neg(x.w1)), self.shadow_len(&x), rays)) {
            return None;
        }
        Some(Moved {
            c: vec3(self.contribution(ctx.medium, &x, d, s - seg.s_enter)),
            y0,
            w1,
            t1: x.t1,
            t2: x.t2,
        })
    }
}

/// The camera transmittance over the medium length `cam` (negative or NaN:
/// none) in lanes: [`EvalContext::camera_transmittance`]'s formula.
#[inline(always)]
pub fn camera_transmittance_lanes<L: Lane>(medium: &Medium, cam: L) -> V3<L> {
    medium.transmittance_along_lanes(lanes::max(cam, L::splat(0.0)))
}

/// The contribution before MIS of a spinning kind's crossing, per channel:
/// `weight · q · T_cam(cam) · S(t)`, in the order `((weight q) T) S` of
/// glam's `Rgb * f32 * Rgb * Rgb`, with `q` the kind's ratio of densities
/// to its Jacobian and S the survival weight of the moved length `t`
/// (`None`: no length moved, S = 1).
#[inline(always)]
pub fn crossing_contribution<L: Lane>(weight: Rgb, q: L, medium: &Medium, cam: L, t: Option<L>) -> V3<L> {
    let tr = camera_transmittance_lanes(medium, cam);
    let one = L::splat(1.0);
    let sv = t.map_or([one, one, one], |t| medium.survival_weight_lanes(t));
    let ch = |i: usize| L::splat(weight[i]) * q * tr[i] * sv[i];
    [ch(0), ch(1), ch(2)]
}

/// [`crossing_contribution`] of the kinds whose density ratio is the
/// phase function at the moved vertex over the Jacobian, ρ(ω_1* · -d) / J,
/// and which move the segment length t_1 (cones at vertices and lights,
/// hyperboloids).
#[inline(always)]
pub fn moved_length_contribution<L: Lane>(weight: Rgb, medium: &Medium, x: &Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
    crossing_contribution(
        weight,
        medium.phase.eval_lanes(x.w1, neg(d)) / x.jac,
        medium,
        cam,
        Some(x.t1),
    )
}

/// [`crossing_contribution`] of the kinds that turn the direction leaving
/// x_1 (spheres, disks): the density ratio is the phase function at x_1,
/// from the arriving direction `w_in` into ω_1*, times the one at the moved
/// vertex, over the Jacobian; `t` as in [`crossing_contribution`].
#[inline(always)]
pub fn turned_contribution<L: Lane>(
    weight: Rgb,
    medium: &Medium,
    w_in: Vec3,
    (x, d): (&Crossing<L>, V3<L>),
    cam: L,
    t: Option<L>,
) -> V3<L> {
    let phase = &medium.phase;
    let q = phase.eval_lanes(splat3(w_in), x.w1) * phase.eval_lanes(x.w1, neg(d)) / x.jac;
    crossing_contribution(weight, q, medium, cam, t)
}

/// `c` times the MIS weight of the primitive `key` for the path it found,
/// with merge vertex `x0` and camera direction `d`; `moved` writes into the
/// path view what the estimator moved. Nothing is computed for a one-member set.
#[inline]
pub fn weighted<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    key: PathKey,
    c: Rgb,
    x0: Vec3,
    d: Vec3,
    moved: impl FnOnce(&mut PathView),
) -> Rgb {
    if ctx.set.members.len() == 1 {
        return c;
    }
    let n = key.length as usize;
    // Paths through a surface vertex are read one segment deep (only the
    // surface-vertex members apply to them).
    let depth = if ctx.set.members[key.member as usize].surface_vertex() {
        1
    } else {
        ctx.set.mis_depth(n)
    };
    let mut z = PathView::new(ctx.vertices, key.vertex as usize, n, depth, x0, d);
    moved(&mut z);
    c * weight(ctx.set, key.member as usize, &z, ctx.medium)
}

impl EstimatorSet {
    /// The path depth the proxies of the members that apply at length `n` read.
    pub fn mis_depth(&self, n: usize) -> usize {
        let mut depth = 0;
        for k in &self.members {
            if k.applies(n) {
                depth = depth.max(k.mis_depth());
            }
        }
        depth.min(n)
    }
}

/// The MIS weight of member `own` for the path `z` it found, among the
/// members of `set` that can produce a path of that length: the balance
/// heuristic on the proxies (module docs) times the members' fractions of
/// photon paths ([`EstimatorSet::fractions`]), or the plain average. Falls back
/// to the average if the proxies are not comparable (all zero or NaN).
pub fn weight(set: &EstimatorSet, own: usize, z: &PathView, medium: &Medium) -> f32 {
    // Which members apply (a bit each for the first 64, which is all that
    // `EstimatorSet::parse` accepts).
    let mut bits = 0u64;
    let mut count = 0;
    for (m, k) in set.members.iter().enumerate() {
        if k.applies_to(z) {
            count += 1;
            if m < 64 {
                bits |= 1 << m;
            }
        }
    }
    if count <= 1 {
        return 1.0;
    }
    if set.combine == Combine::Avg {
        return 1.0 / count as f32;
    }
    let applies = |m: usize| {
        if m < 64 {
            bits >> m & 1 == 1
        } else {
            set.members[m].applies_to(z)
        }
    };
    // Linear proxies first (the common case, no logarithms); log space only
    // where they underflow or overflow.
    let mut cache = [f32::NAN; MAX_DEPTH + 1];
    let mut own_p = 0.0f32;
    let mut sum = 0.0f32;
    for (m, k) in set.members.iter().enumerate() {
        if applies(m) {
            let p = set.fractions[m] * k.proxy_cached(z, medium, &mut cache);
            sum += p;
            if m == own {
                own_p = p;
            }
        }
    }
    if own_p > 0.0 && own_p.is_finite() && sum.is_finite() {
        return own_p / sum;
    }
    let ln_proxy = |m: usize| ln(set.fractions[m]) + set.members[m].ln_proxy(z, medium);
    let own_lp = ln_proxy(own);
    sum = 0.0;
    for m in 0..set.members.len() {
        if !applies(m) {
            continue;
        }
        sum += if m == own {
            1.0
        } else {
            crate::math::exp(ln_proxy(m) - own_lp)
        };
    }
    let w = 1.0 / sum;
    if w.is_finite() && w >= 0.0 {
        w
    } else {
        1.0 / count as f32
    }
}
