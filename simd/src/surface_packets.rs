//! Photon primitives against 8 rays at once: [`PacketSurface::hits8`]
//! gives, lane by lane, the crossings [`Surface::hits`] gives for that
//! lane's segment. Spheres (at medium vertices, lights and surfaces),
//! uv-surfaces and moved triangles, cones (at medium vertices and lights),
//! disks, cylinders, hyperboloids, beams and points run psurf-core's own
//! kernels over [`F8`] lanes (one formula, two widths); the quad-light planes
//! run the plane packet kernel; the zones of adjacent-spin toroids run the
//! zone kernel in lanes, and the quartic toroids isolate their roots in f32
//! lanes and refine them in 8 f64 lanes (thin meridians: an 8-lane culling
//! test, then the f64 isolation in 8 f64 lanes).
//! [`PacketSurface::eval8`] shades every kind's crossings in lanes too:
//! the spinning kinds in [`crate::spin_packets`] and here (hyperboloids,
//! toroids), the quad-light planes, the uv-surfaces and moved triangles
//! (light point, shadow-ray packet, contribution; the MIS weight lane by
//! lane), beams and points.

use crate::packet::RayPacket8;
use crate::plane_packets::{PacketHits, intersect_packet};
use crate::spin_packets::{MovedPaths, add_weighted};
use crate::wide_lanes::{D8, F8, M8, arrays, lane3, lanes, mask64, narrow, widen};
use psurf_core::Rgb;
use psurf_core::Vec3;
use psurf_core::estimator::LightPlane;
use psurf_core::estimator::beam::{self, BeamHit, BeamPrim};
use psurf_core::estimator::cone::{self, ConePrim};
use psurf_core::estimator::cylinder::{self, CylinderPrim};
use psurf_core::estimator::disk::{self, DiskPrim};
use psurf_core::estimator::hyperboloid::{self, HyperboloidHit, HyperboloidPrim};
use psurf_core::estimator::light_cone::LightConePrim;
use psurf_core::estimator::light_plane::{self, LightPlanePrim};
use psurf_core::estimator::light_sphere::LightSpherePrim;
use psurf_core::estimator::light_vertex::Emitter;
use psurf_core::estimator::mis::Crossing;
use psurf_core::estimator::point::{self, PointHit, PointPrim};
use psurf_core::estimator::sphere::{self, SPHERE_MIN_COS, SpherePrim};
use psurf_core::estimator::spun_chain::{self, SpunChain};
use psurf_core::estimator::toroid::{self, ToroidHit, ToroidPrim};
use psurf_core::estimator::uv_surface::{self, UvSurfacePrim, UvTrianglePrim};
use psurf_core::estimator::{EvalContext, Segment, Surface, mis};
use psurf_core::lanes::{self as lv, Lane, LaneSet, V3, splat3};
use psurf_core::pt::SHADOW_END_EPS;
use psurf_core::scene::SceneGeometry;

/// What one shading call of [`PacketSurface::shade8`] reads and adds to:
/// the packet's segments (`segs`, one per live lane of `pkt`), the lanes to
/// shade, and the sums and shadow-ray count it adds to.
pub struct PacketShading<'a, G: SceneGeometry + ?Sized> {
    /// The photon pass and the scene.
    pub ctx: &'a EvalContext<'a, G>,
    /// The camera segments as lanes.
    pub pkt: &'a RayPacket8,
    /// The same segments lane by lane (for the scalar fall-backs).
    pub segs: &'a [Option<Segment>; 8],
    /// The lanes to shade.
    pub lanes: LaneSet,
    /// Per lane, the radiance so far.
    pub out: &'a mut [Rgb; 8],
    /// Shadow rays traced.
    pub rays: &'a mut u64,
}

/// A kind's crossings of 8 rays as lanes (per crossing slot, its lanes'
/// distances, NaN: none): what [`PacketSurface::crossings8`] finds, read
/// back lane by lane as [`Surface::hits`] gives them (`Hits`).
pub trait LaneCrossings<Hits>: Copy {
    /// The crossings of lane `l`.
    fn lane(&self, l: usize) -> Hits;

    /// How many crossings the lanes `lanes` have.
    fn count(&self, lanes: LaneSet) -> u32;
}

/// Roots given by their distances alone.
impl<const K: usize> LaneCrossings<[Option<f32>; K]> for [F8; K] {
    #[inline(always)]
    fn lane(&self, l: usize) -> [Option<f32>; K] {
        self.map(|s| {
            let s = lanes(s)[l];
            (!s.is_nan()).then_some(s)
        })
    }

    #[inline(always)]
    fn count(&self, lanes: LaneSet) -> u32 {
        count_lanes(*self, lanes)
    }
}

/// A photon surface with an 8-ray crossing test and shading in lanes: each
/// kind gives [`PacketSurface::crossings8`] and [`PacketSurface::shade8`];
/// the photon BVH calls [`PacketSurface::eval8`], the tests and benchmarks
/// [`PacketSurface::hits8`] and [`PacketSurface::count8`], all three made of
/// those two.
pub trait PacketSurface: Surface<Hits: Default> {
    /// The crossings of 8 rays as lanes.
    type Lanes: LaneCrossings<Self::Hits>;

    /// The crossings of the live lanes of `pkt` (those in `lanes` at least;
    /// `segs` are the same segments lane by lane).
    fn crossings8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> Self::Lanes;

    /// Adds to `at.out[l]`, for every lane `l` of `at.lanes` with a
    /// segment, the radiance of its crossings `x` (from
    /// [`PacketSurface::crossings8`]): the sum [`Surface::eval`] forms for
    /// that lane, in the same order.
    fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, x: Self::Lanes);

    /// Per lane in `lanes`, the crossings of that lane's segment; other
    /// lanes are left empty.
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> [Self::Hits; 8] {
        let x = self.crossings8(pkt, segs, lanes);
        let mut out: [Self::Hits; 8] = Default::default();
        lanes.for_each(|l| out[l] = x.lane(l));
        out
    }

    /// The number of crossings in the lanes `lanes` of `pkt` (those with a
    /// segment): the 8-lane test [`PacketSurface::eval8`] runs, without its
    /// shading, equal to the crossings [`Surface::hits`] finds in those
    /// lanes. The `render_leaves` benchmark times it against `hits`.
    #[inline]
    fn count8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        self.crossings8(pkt, segs, lanes).count(lanes & pkt.live)
    }

    /// What the packet traversal runs per primitive: the crossings, shaded
    /// ([`PacketSurface::shade8`]).
    #[inline]
    fn eval8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        pkt: &RayPacket8,
        segs: &[Option<Segment>; 8],
        lanes: LaneSet,
        out: &mut [Rgb; 8],
        rays: &mut u64,
    ) {
        let x = self.crossings8(pkt, segs, lanes);
        self.shade8(
            &mut PacketShading {
                ctx,
                pkt,
                segs,
                lanes,
                out,
                rays,
            },
            x,
        );
    }
}

/// The [`PacketSurface`] of the kinds [`crate::spin_packets`] shades in lanes
/// (spheres, cones, disks, cylinders: two roots per lane from `$roots`).
macro_rules! spin_packet {
    ($prim:ty, |$p:ident, $pkt:ident| $roots:expr) => {
        impl PacketSurface for $prim {
            type Lanes = [F8; 2];

            #[inline(always)]
            fn crossings8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> [F8; 2] {
                let ($p, $pkt) = (self, pkt);
                $roots
            }

            #[inline]
            fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, roots: [F8; 2]) {
                crate::spin_packets::shade_spin(self, at, roots);
            }
        }
    };
}

/// The roots (NaN: none) in the lanes of `mask`.
#[inline(always)]
fn count_lanes<const K: usize>(r: [F8; K], mask: LaneSet) -> u32 {
    r.iter().map(|s| (s.numbers() & mask).count()).sum()
}

/// The sphere kernel of psurf-core over 8 lanes.
#[inline(always)]
fn sphere8(center: psurf_core::Vec3, radius: f32, pkt: &RayPacket8) -> [F8; 2] {
    sphere::intersect_lanes(splat3::<F8>(center), F8::splat(radius), pkt.lanes())
}

spin_packet!(SpherePrim, |p, pkt| sphere8(p.center, p.radius, pkt));

spin_packet!(LightSpherePrim, |p, pkt| sphere8(p.center, p.radius, pkt));

impl PacketSurface for UvSurfacePrim {
    type Lanes = [F8; 2];

    #[inline(always)]
    fn crossings8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> [F8; 2] {
        sphere8(self.center(), self.radius, pkt)
    }

    #[inline]
    fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, roots: [F8; 2]) {
        let (ctx, pkt, rays) = (at.ctx, at.pkt, &mut *at.rays);
        let (o, d) = (pkt.o, pkt.d);
        let w = splat3::<F8>(self.dir);
        let enter = pkt.s_enter;
        shade_roots(pkt, at.lanes, roots, at.out, |s, has, local| {
            let y0 = lv::add(o, lv::scale(d, s));
            let n = self.normal(y0);
            let (cos, jac) = (lv::dot(n, w), lv::dot(n, d).abs());
            let cand = (cos.gt(F8::splat(0.0)) & jac.gt(F8::splat(SPHERE_MIN_COS))).bits() & has;
            let live = to_light8(ctx, y0, self.dir, F8::splat(self.t_hat), cand, rays);
            if live.is_empty() {
                return LaneSet::NONE;
            }
            let c = arrays(self.contribution(ctx.medium, d, cos, jac, s - enter));
            let (center, radius, na) = (self.light_center, self.radius, arrays(n));
            let sphere = |normal| Emitter::Sphere { center, radius, normal };
            // The lane weights read the moved sphere's normal per lane
            // (`Some(n)`), not the emitter's own, which is a placeholder.
            let emitter = (sphere(self.dir), Some(n));
            weigh_lanes(
                ctx,
                self.key,
                (self.dir, F8::splat(self.t_hat)),
                (y0, d),
                emitter,
                live,
                &c,
                local,
                |l| sphere(lane3(&na, l)),
            );
            live
        });
    }
}

/// The disk kernel of psurf-core over 8 lanes (one root).
#[inline(always)]
fn disk8(p: &DiskPrim, pkt: &RayPacket8) -> [F8; 2] {
    let s = disk::intersect_lanes(
        splat3::<F8>(p.center),
        splat3(p.normal),
        splat3(p.e_phi),
        F8::splat(p.radius),
        pkt.lanes(),
    );
    [s, F8::splat(f32::NAN)]
}

spin_packet!(DiskPrim, |p, pkt| disk8(p, pkt));

/// The cylinder kernel of psurf-core over 8 lanes.
#[inline(always)]
fn cylinder8(p: &CylinderPrim, pkt: &RayPacket8) -> [F8; 2] {
    let h0 = p.len1 * p.mu;
    let (h_min, h_max) = (p.t2_min + h0, p.t2_max + h0);
    cylinder::intersect_lanes(
        splat3::<F8>(p.base),
        splat3(p.axis),
        F8::splat(p.radius),
        F8::splat(h_min),
        F8::splat(h_max),
        pkt.lanes(),
    )
}

spin_packet!(CylinderPrim, |p, pkt| cylinder8(p, pkt));

impl PacketSurface for LightPlanePrim {
    type Lanes = PacketHits;

    #[inline(always)]
    fn crossings8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> PacketHits {
        intersect_packet(&self.hot, pkt)
    }

    #[inline]
    fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, hits: PacketHits) {
        shade_light_plane8(self, at, &hits);
    }
}

/// The radiance of a quad-light plane's crossings `hits` (from
/// [`intersect_packet`]) in the lanes `at.lanes`, added to `at.out`: the
/// steps of `LightPlanePrim::shade` over 8 lanes (the light point, the
/// Jacobian, one packet of shadow rays to the light point,
/// `LightPlanePrim::contribution`), then the MIS weight in lanes
/// ([`crate::spin_packets`]'s, which covers the light planes but `ua-planes-smis`
/// and the light spheres and cones), lane by lane where it does not.
#[inline]
fn shade_light_plane8<G: SceneGeometry + ?Sized>(p: &LightPlanePrim, at: &mut PacketShading<'_, G>, hits: &PacketHits) {
    let (ctx, pkt) = (at.ctx, at.pkt);
    let have = hits.mask & at.lanes & pkt.live;
    if have.is_empty() {
        return;
    }
    let (o, d) = (pkt.o, pkt.d);
    let (s, det) = (F8(hits.s), F8(hits.det));
    let y0 = lv::add(o, lv::scale(d, s));
    let w = splat3::<F8>(p.dir);
    let t_hat = F8::splat(p.t_hat);
    let t = if p.form == LightPlane::Uv {
        t_hat
    } else {
        F8(hits.v) * t_hat
    };
    let denom = match p.form {
        LightPlane::Uv => det.abs(),
        LightPlane::Ut | LightPlane::Vt | LightPlane::Ua => det.abs() / t_hat,
        LightPlane::UaCmis => F8::splat(p.chord) * light_plane::cmis_jacobian_lanes(&p.light, w, d),
        LightPlane::UaSmis => {
            // The closed-form mean over rotations, in f64 per lane.
            let (y0l, tl, dl) = (arrays(y0), lanes(t), arrays(d));
            let mut j = [0.0f32; 8];
            have.for_each(|l| {
                let xl = lane3(&y0l, l) - p.dir * tl[l];
                j[l] = p.light.mean_chord_jacobian(xl, p.dir, lane3(&dl, l));
            });
            F8(j.into())
        }
    };
    let zero = F8::splat(0.0);
    let cand = (t.gt(zero) & denom.gt(zero)).bits() & have;
    let live = to_light8(ctx, y0, p.dir, t, cand, at.rays);
    if live.is_empty() {
        return;
    }
    let c = arrays(p.contribution(ctx.medium, w, d, denom, t, s - pkt.s_enter));
    let moved = (p.key, (p.dir, t), (y0, d));
    weigh_at(ctx, moved, Emitter::Quad(p.light), live, &c, at.out);
}

/// The cone kernel of psurf-core over 8 lanes.
#[inline(always)]
fn cone8(apex: Vec3, axis: Vec3, mu: f32, len: f32, pkt: &RayPacket8) -> [F8; 2] {
    cone::intersect_lanes(
        splat3::<F8>(apex),
        splat3(axis),
        F8::splat(mu),
        F8::splat(len),
        pkt.lanes(),
    )
}

spin_packet!(ConePrim, |p, pkt| cone8(p.apex, p.axis, p.mu, p.len, pkt));

spin_packet!(LightConePrim, |p, pkt| cone8(p.apex, p.axis, p.mu, p.len, pkt));
/// The hyperboloid kernel of psurf-core over 8 lanes: per root, (s, t).
#[inline(always)]
fn hyperboloid8(p: &HyperboloidPrim, pkt: &RayPacket8) -> [[F8; 2]; 2] {
    hyperboloid::intersect_lanes(
        splat3::<F8>(p.pivot),
        splat3(p.axis),
        splat3(p.x1),
        splat3(p.w1),
        F8::splat(p.len),
        pkt.lanes(),
    )
}

/// A hyperboloid's crossings: per root, (s, t).
impl LaneCrossings<[Option<HyperboloidHit>; 2]> for [[F8; 2]; 2] {
    #[inline]
    fn lane(&self, l: usize) -> [Option<HyperboloidHit>; 2] {
        self.map(|[s, t]| {
            let (s, t) = (lanes(s)[l], lanes(t)[l]);
            (!s.is_nan()).then_some(HyperboloidHit { s, t })
        })
    }

    #[inline]
    fn count(&self, lanes: LaneSet) -> u32 {
        count_lanes(self.map(|[s, _]| s), lanes)
    }
}

impl PacketSurface for HyperboloidPrim {
    type Lanes = [[F8; 2]; 2];

    #[inline(always)]
    fn crossings8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> [[F8; 2]; 2] {
        hyperboloid8(self, pkt)
    }

    /// The crossings in lanes, shaded by `shade_spun8` (`spun_chain::shade` in lanes).
    #[inline]
    fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, roots: [[F8; 2]; 2]) {
        shade_spun8(self, at, roots, |r| r[0]);
    }
}

/// The moved-triangle kernel of psurf-core over 8 lanes (one root).
#[inline(always)]
fn triangle8(p: &UvTrianglePrim, pkt: &RayPacket8) -> F8 {
    uv_surface::triangle_lanes(
        splat3::<F8>(p.p[0]),
        splat3(p.p[1] - p.p[0]),
        splat3(p.p[2] - p.p[0]),
        pkt.lanes(),
    )
}

impl PacketSurface for UvTrianglePrim {
    type Lanes = [F8; 1];

    #[inline(always)]
    fn crossings8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> [F8; 1] {
        [triangle8(self, pkt)]
    }

    #[inline]
    fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, [s]: [F8; 1]) {
        let (ctx, pkt) = (at.ctx, at.pkt);
        let (o, d) = (pkt.o, pkt.d);
        let have = s.numbers() & at.lanes & pkt.live;
        if have.is_empty() {
            return;
        }
        let jac = lv::dot(splat3(self.normal), d).abs();
        let y0 = lv::add(o, lv::scale(d, s));
        let cand = jac.gt(F8::splat(SPHERE_MIN_COS)).bits() & have;
        let live = to_light8(ctx, y0, self.dir, F8::splat(self.t_hat), cand, at.rays);
        if live.is_empty() {
            return;
        }
        let c = arrays(self.contribution(ctx.medium, d, jac, s - pkt.s_enter));
        let moved = (self.key, (self.dir, F8::splat(self.t_hat)), (y0, d));
        weigh_at(ctx, moved, self.emitter(), live, &c, at.out);
    }
}

/// Of the lanes `cand`, those whose light point, `t` back from the merge
/// vertex `y0` along the emitted direction `dir`, is visible: one packet of
/// shadow rays y_0* → x_l* (`ctx.visible` per lane, which `rays` counts).
#[inline]
fn to_light8<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    y0: V3<F8>,
    dir: Vec3,
    t: F8,
    cand: LaneSet,
    rays: &mut u64,
) -> LaneSet {
    if cand.is_empty() {
        return LaneSet::NONE;
    }
    *rays += cand.count() as u64;
    let len = lanes(t * F8::splat(1.0 - SHADOW_END_EPS));
    let back = arrays(splat3(-dir));
    cand & !ctx.geometry.occluded_lanes(&arrays(y0), &back, &len, cand)
}

/// A moved light vertex as [`weigh_lanes`] reads it: the photon path, the
/// emitted direction and the flight back to the light point per lane, and
/// the crossings with their camera directions.
type MovedLight = (mis::PathKey, (Vec3, F8), (V3<F8>, V3<F8>));

/// [`weigh_lanes`] over one `emitter` for every lane (the quad-light planes,
/// the moved triangles), added to `out`.
#[inline(always)]
fn weigh_at<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    (key, light, camera): MovedLight,
    emitter: Emitter,
    live: LaneSet,
    c: &[[f32; 8]; 3],
    out: &mut [Rgb; 8],
) {
    let mut local = [Rgb::ZERO; 8];
    weigh_lanes(ctx, key, light, camera, (emitter, None), live, c, &mut local, |_| {
        emitter
    });
    live.for_each(|l| out[l] += local[l]);
}

/// Adds to `local[l]`, per lane of `live`, the contribution `c` (one array
/// per channel) of a crossing at `y0` of the camera rays `d` that moved the
/// light vertex to `t` back along the emitted direction `w` (the light
/// planes, uv-surfaces and moved triangles), times its MIS weight, over
/// `emitter`, whose normal is `normal8` per lane where given (a sphere
/// light). The weights come from [`crate::spin_packets`]'s lanes, or where they do
/// not cover a lane from `mis::weighted`, with `emitter_of(l)` the lane's
/// own emitter.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn weigh_lanes<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    key: mis::PathKey,
    (w, t): (Vec3, F8),
    (y0, d): (V3<F8>, V3<F8>),
    (emitter, normal8): (Emitter, Option<V3<F8>>),
    live: LaneSet,
    c: &[[f32; 8]; 3],
    local: &mut [Rgb; 8],
    emitter_of: impl Fn(usize) -> Emitter,
) {
    // The Jacobian is not read by the weights.
    let x = Crossing::last_moved(y0, (splat3(w), t), F8::splat(0.0), t.gt(F8::splat(0.0)));
    let wt = lanes(crate::spin_packets::weights(
        ctx,
        &MovedPaths {
            key,
            emitter: Some(emitter),
            normal8,
            turned: &[],
            x: &x,
            d,
            live,
        },
    ));
    let (y0, d, t) = (arrays(y0), arrays(d), lanes(t));
    add_weighted(live, c, &wt, local, |l, cl| {
        let e = emitter_of(l);
        mis::weighted(ctx, key, cl, lane3(&y0, l), lane3(&d, l), |z| {
            z.set_last(w, t[l]);
            z.set_emitter(&e, w);
        })
    });
}

/// The beam kernel of psurf-core over 8 lanes: (s, v, sin²θ).
#[inline(always)]
fn beam8(p: &BeamPrim, pkt: &RayPacket8) -> [F8; 3] {
    beam::closest_lanes(
        splat3::<F8>(p.p0),
        splat3(p.dir),
        F8::splat(p.len),
        F8::splat(p.radius),
        pkt.lanes(),
    )
}

/// The point kernel of psurf-core over 8 lanes: the chord [sa, sb].
#[inline(always)]
fn point8(p: &PointPrim, pkt: &RayPacket8) -> [F8; 2] {
    point::chord_lanes(splat3::<F8>(p.pos), F8::splat(p.radius), pkt.lanes())
}

/// The [`PacketSurface`] of the kernel-radius baselines: one crossing per
/// lane from `$kernel` (its lanes of the hit's fields, NaN in the first:
/// none), whose contribution `$contribution` reads the primitive `$p`, the
/// medium `$m`, the camera directions `$d`, the medium entries `$enter` and
/// the fields.
macro_rules! kernel_packet {
    ($prim:ty, $kernel:ident, $hit:ident { $first:ident $(, $rest:ident)* } in $k:literal,
     |$p:ident, $m:ident, $d:ident, $enter:ident| $contribution:expr) => {
        impl LaneCrossings<[Option<$hit>; 1]> for [F8; $k] {
            #[inline]
            fn lane(&self, l: usize) -> [Option<$hit>; 1] {
                let [$first $(, $rest)*] = self.map(|c| lanes(c)[l]);
                [(!$first.is_nan()).then_some($hit { $first $(, $rest)* })]
            }

            #[inline]
            fn count(&self, lanes: LaneSet) -> u32 {
                count_lanes([self[0]], lanes)
            }
        }

        impl PacketSurface for $prim {
            type Lanes = [F8; $k];

            #[inline(always)]
            fn crossings8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> [F8; $k] {
                $kernel(self, pkt)
            }

            #[inline]
            fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, x: [F8; $k]) {
                let [$first $(, $rest)*] = x;
                let have = $first.numbers() & at.lanes & at.pkt.live;
                if have.any() {
                    let ($p, $m, $d, $enter) = (self, at.ctx.medium, at.pkt.d, at.pkt.s_enter);
                    add_lanes(have, &arrays($contribution), at.out);
                }
            }
        }
    };
}

kernel_packet!(BeamPrim, beam8, BeamHit { s, v, sin2 } in 3, |p, medium, d, enter| p
    .contribution(medium, d, s - enter, v, sin2));
kernel_packet!(PointPrim, point8, PointHit { sa, sb } in 2, |p, medium, d, enter| p
    .contribution(medium, d, sa, sb, enter));

/// Relative margin of the toroids' 8-lane ball test: f32 rounding of the
/// ray's closest point is a few ε (|o - pivot| + L), far below it, so a lane
/// it culls is one the f64 kernel rejects too.
const TOROID_CULL_MARGIN: f32 = 1.0e-4;

/// A toroid's crossings: per crossing, (s, cos β, sin β).
impl LaneCrossings<[Option<ToroidHit>; 4]> for [[F8; 3]; 4] {
    #[inline]
    fn lane(&self, l: usize) -> [Option<ToroidHit>; 4] {
        self.map(|[s, cos, sin]| {
            let [s, cos, sin] = [s, cos, sin].map(|c| lanes(c)[l]);
            (!s.is_nan()).then_some(ToroidHit { s, cos, sin })
        })
    }

    #[inline]
    fn count(&self, lanes: LaneSet) -> u32 {
        count_lanes(self.map(|h| h[0]), lanes)
    }
}

impl PacketSurface for ToroidPrim {
    type Lanes = [[F8; 3]; 4];

    /// The crossings of `toroid_hits8` (zone or f32 quartic lanes, or the f64 quartic lane by lane).
    #[inline(always)]
    fn crossings8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> [[F8; 3]; 4] {
        toroid_hits8(self, pkt, segs, lanes)
    }

    /// The crossings, shaded by `shade_spun8` (`spun_chain::shade` in lanes).
    #[inline]
    fn shade8<G: SceneGeometry + ?Sized>(&self, at: &mut PacketShading<'_, G>, hits: [[F8; 3]; 4]) {
        shade_spun8(self, at, hits, |h| h[0]);
    }
}

/// A toroid's crossings in the lanes of `mask` (per crossing, lanes of s,
/// cos β, sin β; s NaN: none), as `Surface::hits` finds them: zones
/// (adjacent spins) run the zone kernel in lanes; well-conditioned meridian
/// ellipses isolate their roots in lanes ([`toroid::quartic_lanes`]) and
/// refine them in 8 f64 lanes, two halves side by side
/// ([`toroid::Meridian::refine_lanes`]), narrowed back to f32; thin ones are solved in 8 f64 lanes
/// ([`toroid::Meridian::ellipse_lanes`]) after an 8-lane test that rejects
/// most lanes (the ray misses the ball of radius L about the pivot, or its
/// interval ends before or starts after the ball); rank-1 ones lane by lane.
#[inline(always)]
pub fn toroid_hits8(t: &ToroidPrim, pkt: &RayPacket8, segs: &[Option<Segment>; 8], mask: LaneSet) -> [[F8; 3]; 4] {
    let (o, d, s_min, s_max) = (pkt.o, pkt.d, pkt.t_min, pkt.t_max);
    if let Some(z) = t.meridian.zone() {
        return toroid::zone_lanes(z, pkt.lanes());
    }
    let none = [[F8::splat(f32::NAN); 3]; 4];
    let r = if let Some(q) = t.meridian.quartic() {
        let x = toroid::quartic_lanes(q, pkt.lanes());
        let with = x.iter().fold(LaneSet::NONE, |m, x| m | x.numbers()) & mask & pkt.live;
        if with.is_empty() {
            return none;
        }
        // The lanes are refined in 8 f64 lanes, two halves of four side by
        // side (`D8`: their chains interleave), and narrowed back to f32
        // lanes: no lane is handled on its own (gathering a sparse packet's
        // lanes cost more per lane than the f64 lanes it saved).
        let keep = mask64(with);
        let roots = x.map(|x| lv::Real::or_nan(widen(&lanes(x)), keep));
        let r = t.meridian.refine_lanes(q, &ray64_8(t, o, d), roots);
        r.map(|r| [lv::Real::or_nan(r.s, r.ok), r.cos, r.sin])
    } else if let Some(e) = t.meridian.ellipse() {
        // Thin meridians: the lanes the ball test keeps, in 8 f64 lanes
        // (`Meridian::ellipse_lanes`, the scalar kernel's formula, the two
        // halves side by side), narrowed back to f32 lanes.
        let near = mask & pkt.live & toroid_near8(t, pkt);
        if near.is_empty() {
            return none;
        }
        let (keep, span) = (mask64(near), (widen(&lanes(s_min)), widen(&lanes(s_max))));
        let r = t.meridian.ellipse_lanes(e, &ray64_8(t, o, d), span.0, span.1);
        r.map(|[s, cos, sin]| [lv::Real::or_nan(s, keep), cos, sin])
    } else {
        return toroid_rank1_hits8(t, pkt, segs, mask);
    };
    narrowed(r, s_min, s_max)
}

/// The crossings of a toroid of rank-1 meridian, lane by lane
/// ([`Surface::hits`]) in the lanes of `mask` that reach its ball.
#[inline]
fn toroid_rank1_hits8(t: &ToroidPrim, pkt: &RayPacket8, segs: &[Option<Segment>; 8], mask: LaneSet) -> [[F8; 3]; 4] {
    let mut h = [[[f32::NAN; 8]; 3]; 4];
    (mask & toroid_near8(t, pkt)).for_each(|l| {
        if let Some(seg) = &segs[l] {
            for (k, hit) in t.hits(seg).into_iter().enumerate() {
                if let Some(hit) = hit {
                    (h[k][0][l], h[k][1][l], h[k][2][l]) = (hit.s, hit.cos, hit.sin);
                }
            }
        }
    });
    h.map(|hit| hit.map(|c| F8(c.into())))
}

/// The f64 ray of each lane of `o + s d` against `t`'s meridian
/// ([`toroid::Meridian::ray64_lanes`] in 8 f64 lanes).
#[inline(always)]
fn ray64_8(t: &ToroidPrim, o: V3<F8>, d: V3<F8>) -> toroid::Ray64<D8> {
    t.meridian
        .ray64_lanes(arrays(o).map(|c| widen(&c)), arrays(d).map(|c| widen(&c)))
}

/// A toroid's crossings from their f64 lanes `h` (per crossing, s, cos β,
/// sin β; s NaN: none), rounded to f32 lanes, each kept where its distance
/// rounded to f32 lies in (`s_min`, `s_max`) (as [`toroid::Refined::hit`]
/// and the scalar thin-meridian kernel).
#[inline(always)]
fn narrowed(h: [[D8; 3]; 4], s_min: F8, s_max: F8) -> [[F8; 3]; 4] {
    h.map(|[s, cos, sin]| {
        let [s, cos, sin] = [s, cos, sin].map(narrow);
        let s = s.within(s_min, s_max);
        let keep = M8(!s.0.is_nan());
        [s, cos.or_nan(keep), sin.or_nan(keep)]
    })
}

/// The packet shading of the spun-chain kinds (hyperboloids, toroids),
/// [`spun_chain::shade`]'s steps over 8 lanes: per crossing slot of `roots`
/// (`s_of` gives their lanes' s; NaN: none) in the lanes `sh.lanes`, the
/// crossing and its spins, the spun chain as one packet of shadow rays per
/// segment, the contribution, and the MIS weight in lanes
/// (`spin_packets::weights`, with ω_2* … ω_i* as the spins turn them); a
/// lane the lane weights do not cover takes [`spun_chain::weigh`].
#[inline]
fn shade_spun8<P: SpunChain, G: SceneGeometry + ?Sized, const K: usize>(
    p: &P,
    sh: &mut PacketShading<'_, G>,
    roots: [P::Roots<F8>; K],
    s_of: impl Fn(&P::Roots<F8>) -> F8,
) {
    let (ctx, pkt, rays) = (sh.ctx, sh.pkt, &mut *sh.rays);
    let (o, d, enter) = (pkt.o, pkt.d, pkt.s_enter);
    let (verts, key, i) = (ctx.vertices, p.path_key(), p.spin_index());
    let m = key.vertex as usize;
    shade_crossings(pkt, sh.lanes, roots, &s_of, sh.out, |r, has, local| {
        let s = s_of(&r);
        let x = p.crossing::<F8>(o, d, r);
        let at = p.moved(&x, verts);
        let alive = at.ok.bits() & has;
        if alive.is_empty() {
            return LaneSet::NONE;
        }
        let mut turned = [splat3::<F8>(Vec3::ZERO); mis::MAX_DEPTH + 1];
        for (k, w) in turned.iter_mut().enumerate().take(i + 1).skip(2) {
            *w = p.spun(&x, k, verts[m - k].dir);
        }
        let chain = (2..=i).rev().map(|k| (turned[k], verts[m - k].t_hat));
        let alive = reconnect8(ctx, p.pivot(), chain, at.y0, at.w1, p.last_len(&at, verts), alive, rays);
        if alive.is_empty() {
            return LaneSet::NONE;
        }
        let c = arrays(p.contribution::<F8>(ctx.medium, &x, &at, d, s - enter));
        // The MIS weights in lanes (NaN: the lane takes the scalar weight).
        let w = lanes(crate::spin_packets::weights(
            ctx,
            &MovedPaths {
                key,
                emitter: None,
                normal8: None,
                turned: &turned[2..=i],
                x: &at,
                d,
                live: alive,
            },
        ));
        let (y0, w1, t1, dl) = (arrays(at.y0), arrays(at.w1), lanes(at.t1), arrays(d));
        add_weighted(alive, &c, &w, local, |l, c| {
            // The lane's own spun directions, taken out of the lanes only here.
            let mut dirs = [Vec3::ZERO; mis::MAX_DEPTH + 1];
            for k in 2..=i {
                dirs[k] = lane3(&arrays(turned[k]), l);
            }
            let (y0, d) = (lane3(&y0, l), lane3(&dl, l));
            spun_chain::weigh(ctx, key, c, (y0, d), &dirs[2..=i], (lane3(&w1, l), t1[l]))
        });
        alive
    });
}

/// The loop of every kind's packet shading with several crossings per
/// ray: for each crossing slot of `roots` (its lanes' s from `s_of`, NaN:
/// none) with a lane in `lanes & pkt.live`, `shade(root, has, local)` adds
/// that crossing's radiance to `local` in the lanes `has` it keeps and
/// returns them; the lanes' sums are then added to `out`. A crossing that
/// adds nothing adds exactly +0, which leaves a sum that starts at +0
/// unchanged, so only the lanes with a contribution are added: per lane
/// the sum [`Surface::eval`] forms, in the same order.
#[inline(always)]
pub(crate) fn shade_crossings<R: Copy, const K: usize>(
    pkt: &RayPacket8,
    lanes: LaneSet,
    roots: [R; K],
    s_of: impl Fn(&R) -> F8,
    out: &mut [Rgb; 8],
    mut shade: impl FnMut(R, LaneSet, &mut [Rgb; 8]) -> LaneSet,
) {
    let have = lanes & pkt.live;
    if have.is_empty() {
        return;
    }
    let mut local = [Rgb::ZERO; 8];
    let mut any = LaneSet::NONE;
    for r in roots {
        let has = s_of(&r).numbers() & have;
        if has.any() {
            any |= shade(r, has, &mut local);
        }
    }
    any.for_each(|l| out[l] += local[l]);
}

/// [`shade_crossings`] of crossings given by their s alone.
#[inline(always)]
pub(crate) fn shade_roots<const K: usize>(
    pkt: &RayPacket8,
    lanes: LaneSet,
    roots: [F8; K],
    out: &mut [Rgb; 8],
    shade: impl FnMut(F8, LaneSet, &mut [Rgb; 8]) -> LaneSet,
) {
    shade_crossings(pkt, lanes, roots, |s| *s, out, shade)
}

/// Adds lane `l` of `c` (one array per channel) to `out[l]` for each lane of `have`.
#[inline(always)]
fn add_lanes(have: LaneSet, c: &[[f32; 8]; 3], out: &mut [Rgb; 8]) {
    have.for_each(|l| out[l] += lane3(c, l));
}

/// `EvalContext::reconnect` over 8 lanes: of the lanes in `alive`, those
/// whose spun chain from `start` (the segments `chain`, a direction per
/// lane and a length each) keeps every vertex in the medium and every
/// segment unoccluded, and whose last segment, traced back from `y0` along
/// `-w1` for `len1`, is unoccluded. Each segment is one packet of shadow
/// rays; `rays` counts them as the scalar form does (none after a lane
/// fails).
#[allow(clippy::too_many_arguments)]
#[inline]
fn reconnect8<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    start: Vec3,
    chain: impl Iterator<Item = (lv::V3<F8>, f32)>,
    y0: lv::V3<F8>,
    w1: lv::V3<F8>,
    len1: F8,
    mut alive: LaneSet,
    rays: &mut u64,
) -> LaneSet {
    if alive.is_empty() || !ctx.medium.contains(start) {
        return LaneSet::NONE;
    }
    let mut at = splat3::<F8>(start);
    for (w, len) in chain {
        if alive.is_empty() {
            return LaneSet::NONE;
        }
        let next = lv::add(at, lv::scale(w, F8::splat(len)));
        let na = arrays(next);
        alive.for_each(|l| {
            if !ctx.medium.contains(lane3(&na, l)) {
                alive.remove(l);
            }
        });
        *rays += alive.count() as u64;
        alive &= !ctx.geometry.occluded_lanes(&arrays(at), &arrays(w), &[len; 8], alive);
        at = next;
    }
    if alive.is_empty() {
        return LaneSet::NONE;
    }
    *rays += alive.count() as u64;
    alive
        & !ctx
            .geometry
            .occluded_lanes(&arrays(y0), &arrays(lv::neg(w1)), &lanes(len1), alive)
}

/// The lanes of `pkt` that reach the ball of radius L about the toroid's
/// pivot within their intervals (with [`TOROID_CULL_MARGIN`]).
#[inline(always)]
fn toroid_near8(t: &ToroidPrim, pkt: &RayPacket8) -> LaneSet {
    let (pivot, l) = t.meridian.ball();
    let (o, d) = (pkt.o, pkt.d);
    let op = lv::sub(o, splat3::<F8>(pivot));
    let s_c = -lv::dot(op, d);
    let q = lv::add(op, lv::scale(d, s_c));
    let reach = F8::splat(l) + F8::splat(TOROID_CULL_MARGIN) * (s_c.abs() + lv::length(op) + F8::splat(l));
    let near = lv::dot(q, q).le(reach * reach) & (pkt.t_min - s_c).lt(reach) & (pkt.t_max - s_c).gt(-reach);
    near.bits()
}
