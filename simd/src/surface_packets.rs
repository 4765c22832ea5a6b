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
use crate::plane_packets::intersect_packet;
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
use psurf_core::estimator::plane::PlaneHit;
use psurf_core::estimator::point::{self, PointHit, PointPrim};
use psurf_core::estimator::sphere::{self, SPHERE_MIN_COS, SpherePrim};
use psurf_core::estimator::spun_chain::{self, SpunChain};
use psurf_core::estimator::toroid::{self, ToroidHit, ToroidPrim};
use psurf_core::estimator::uv_surface::{self, UvSurfacePrim, UvTrianglePrim};
use psurf_core::estimator::{EvalContext, Segment, Shading, Surface, mis};
use psurf_core::lanes::{self as lv, Lane, LaneSet, V3, splat3};
use psurf_core::pt::SHADOW_END_EPS;
use psurf_core::scene::SceneGeometry;

/// A photon surface with an 8-ray crossing test.
pub trait PacketSurface: Surface<Hits: Default> {
    /// Per lane in `lanes` (live lanes of `pkt`, whose segments are `segs`),
    /// the crossings of that lane's segment; other lanes are left empty.
    fn hits8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> [Self::Hits; 8] {
        let _ = pkt;
        let mut out: [Self::Hits; 8] = Default::default();
        lanes.for_each(|l| {
            if let Some(seg) = &segs[l] {
                out[l] = self.hits(seg);
            }
        });
        out
    }

    /// The number of crossings in the lanes `lanes` of `pkt` (those with a
    /// segment): the 8-lane test [`PacketSurface::eval8`] runs, without its
    /// shading, equal to the crossings [`Surface::hits`] finds in those
    /// lanes. The `render_leaves` benchmark times it against `hits`. The
    /// default counts [`PacketSurface::hits8`]; every kind of psurf-core
    /// overrides it with its lanes' test.
    fn count8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        let hits = self.hits8(pkt, segs, lanes & pkt.live);
        hits.into_iter().map(|h| h.into_iter().flatten().count() as u32).sum()
    }

    /// What the packet traversal runs per primitive: adds to `out[l]`, for
    /// every lane `l` in `lanes` with a segment, the radiance of its
    /// crossings, the sum [`Surface::eval`] forms for that lane in the same
    /// order (`rays` counts shadow rays). The default shades the crossings
    /// of [`PacketSurface::hits8`] lane by lane; every kind of psurf-core
    /// overrides it to shade in lanes.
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
        let mut hits = self.hits8(pkt, segs, lanes);
        lanes.for_each(|lane| {
            let Some(seg) = &segs[lane] else { return };
            let mut local = Rgb::ZERO;
            let mut at = Shading { ctx, seg, rays };
            for h in core::mem::take(&mut hits[lane]).into_iter().flatten() {
                local += self.shade(&mut at, h);
            }
            out[lane] += local;
        });
    }
}

/// The [`PacketSurface`] of the kinds [`crate::spin_packets`] shades in lanes
/// (spheres, cones, disks, cylinders: two roots per lane from `$roots`).
macro_rules! spin_packet {
    ($prim:ty, |$p:ident, $pkt:ident| $roots:expr) => {
        impl PacketSurface for $prim {
            #[inline]
            fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> [[Option<f32>; 2]; 8] {
                let ($p, $pkt) = (self, pkt);
                roots8($roots, lanes)
            }

            #[inline]
            fn count8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
                let ($p, $pkt) = (self, pkt);
                count_lanes($roots, lanes & pkt.live)
            }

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
                let ($p, $pkt) = (self, pkt);
                crate::spin_packets::shade_spin(self, ctx, pkt, segs, $roots, lanes, out, rays);
            }
        }
    };
}

/// The roots (NaN: none) in the lanes of `mask`.
#[inline(always)]
fn count_lanes<const K: usize>(r: [F8; K], mask: LaneSet) -> u32 {
    r.iter().map(|s| (s.numbers() & mask).count()).sum()
}

/// Two roots per lane (NaN: none) as the scalar kernels' options.
#[inline(always)]
fn roots8(r: [F8; 2], lanes_mask: LaneSet) -> [[Option<f32>; 2]; 8] {
    let (a, b) = (lanes(r[0]), lanes(r[1]));
    let mut out = [[None; 2]; 8];
    lanes_mask.for_each(|l| {
        out[l] = [a[l], b[l]].map(|s| (!s.is_nan()).then_some(s));
    });
    out
}

/// The sphere kernel of psurf-core over 8 lanes.
#[inline(always)]
fn sphere8(center: psurf_core::Vec3, radius: f32, pkt: &RayPacket8) -> [F8; 2] {
    sphere::intersect_lanes(splat3::<F8>(center), F8::splat(radius), pkt.lanes())
}

spin_packet!(SpherePrim, |p, pkt| sphere8(p.center, p.radius, pkt));

spin_packet!(LightSpherePrim, |p, pkt| sphere8(p.center, p.radius, pkt));

impl PacketSurface for UvSurfacePrim {
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> [[Option<f32>; 2]; 8] {
        roots8(sphere8(self.center(), self.radius, pkt), lanes)
    }

    #[inline]
    fn count8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        count_lanes(sphere8(self.center(), self.radius, pkt), lanes & pkt.live)
    }

    #[inline]
    fn eval8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        pkt: &RayPacket8,
        _segs: &[Option<Segment>; 8],
        lanes_mask: LaneSet,
        out: &mut [Rgb; 8],
        rays: &mut u64,
    ) {
        let (o, d) = (pkt.o, pkt.d);
        let w = splat3::<F8>(self.dir);
        let enter = pkt.s_enter;
        let roots = sphere8(self.center(), self.radius, pkt);
        shade_roots(pkt, lanes_mask, roots, out, |s, has, local| {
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
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes_mask: LaneSet) -> [[Option<PlaneHit>; 1]; 8] {
        let hits = intersect_packet(&self.hot, pkt);
        let mut out = [[None]; 8];
        (hits.mask & lanes_mask).for_each(|l| out[l] = [Some(hits.lane(l))]);
        out
    }

    #[inline]
    fn count8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        (intersect_packet(&self.hot, pkt).mask & lanes & pkt.live).count()
    }

    #[inline]
    fn eval8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        pkt: &RayPacket8,
        _segs: &[Option<Segment>; 8],
        lanes_mask: LaneSet,
        out: &mut [Rgb; 8],
        rays: &mut u64,
    ) {
        let hits = intersect_packet(&self.hot, pkt);
        shade_light_plane8(self, ctx, pkt, &hits, lanes_mask, out, rays);
    }
}

/// The radiance of a quad-light plane's crossings `hits` (from
/// [`intersect_packet`]) in the lanes `lanes_mask`, added to `out`: the
/// steps of `LightPlanePrim::shade` over 8 lanes (the light point, the
/// Jacobian, one packet of shadow rays to the light point,
/// `LightPlanePrim::contribution`), then the MIS weight in lanes
/// ([`crate::spin_packets`]'s, which covers the light planes but `ua-planes-smis`
/// and the light spheres and cones), lane by lane where it does not.
#[allow(clippy::too_many_arguments)]
#[inline]
fn shade_light_plane8<G: SceneGeometry + ?Sized>(
    p: &LightPlanePrim,
    ctx: &EvalContext<'_, G>,
    pkt: &RayPacket8,
    hits: &crate::plane_packets::PacketHits,
    lanes_mask: LaneSet,
    out: &mut [Rgb; 8],
    rays: &mut u64,
) {
    let have = hits.mask & lanes_mask & pkt.live;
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
    let live = to_light8(ctx, y0, p.dir, t, cand, rays);
    if live.is_empty() {
        return;
    }
    let c = arrays(p.contribution(ctx.medium, w, d, denom, t, s - pkt.s_enter));
    let emitter = Emitter::Quad(p.light);
    let mut local = [Rgb::ZERO; 8];
    weigh_lanes(
        ctx,
        p.key,
        (p.dir, t),
        (y0, d),
        (emitter, None),
        live,
        &c,
        &mut local,
        |_| emitter,
    );
    live.for_each(|l| out[l] += local[l]);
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

impl PacketSurface for HyperboloidPrim {
    #[inline]
    fn hits8(
        &self,
        pkt: &RayPacket8,
        _: &[Option<Segment>; 8],
        lanes_mask: LaneSet,
    ) -> [[Option<HyperboloidHit>; 2]; 8] {
        let r = hyperboloid8(self, pkt).map(|[s, t]| [lanes(s), lanes(t)]);
        let mut out = [[None; 2]; 8];
        lanes_mask.for_each(|l| {
            out[l] = [0, 1].map(|k| {
                let (s, t) = (r[k][0][l], r[k][1][l]);
                (!s.is_nan()).then_some(HyperboloidHit { s, t })
            });
        });
        out
    }

    #[inline]
    fn count8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        count_lanes(hyperboloid8(self, pkt).map(|[s, _]| s), lanes & pkt.live)
    }

    /// The crossings in lanes, shaded by `shade_spun8` (`spun_chain::shade` in lanes).
    #[inline]
    fn eval8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        pkt: &RayPacket8,
        _: &[Option<Segment>; 8],
        lanes_mask: LaneSet,
        out: &mut [Rgb; 8],
        rays: &mut u64,
    ) {
        shade_spun8(self, ctx, pkt, hyperboloid8(self, pkt), |r| r[0], lanes_mask, out, rays);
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
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes_mask: LaneSet) -> [[Option<f32>; 1]; 8] {
        let s = triangle8(self, pkt);
        roots8([s, F8::splat(f32::NAN)], lanes_mask).map(|[r, _]| [r])
    }

    #[inline]
    fn count8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        count_lanes([triangle8(self, pkt)], lanes & pkt.live)
    }

    #[inline]
    fn eval8<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        pkt: &RayPacket8,
        _segs: &[Option<Segment>; 8],
        lanes_mask: LaneSet,
        out: &mut [Rgb; 8],
        rays: &mut u64,
    ) {
        let (o, d) = (pkt.o, pkt.d);
        let s = triangle8(self, pkt);
        let have = s.numbers() & lanes_mask & pkt.live;
        if have.is_empty() {
            return;
        }
        let jac = lv::dot(splat3(self.normal), d).abs();
        let y0 = lv::add(o, lv::scale(d, s));
        let cand = jac.gt(F8::splat(SPHERE_MIN_COS)).bits() & have;
        let live = to_light8(ctx, y0, self.dir, F8::splat(self.t_hat), cand, rays);
        if live.is_empty() {
            return;
        }
        let c = arrays(self.contribution(ctx.medium, d, jac, s - pkt.s_enter));
        let emitter = self.emitter();
        let mut local = [Rgb::ZERO; 8];
        weigh_lanes(
            ctx,
            self.key,
            (self.dir, F8::splat(self.t_hat)),
            (y0, d),
            (emitter, None),
            live,
            &c,
            &mut local,
            |_| emitter,
        );
        live.for_each(|l| out[l] += local[l]);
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

/// Adds to `local[l]`, per lane of `live`, the contribution `c` (one array
/// per channel) of a crossing at `y0` of the camera rays `d` that moved the
/// light vertex to `t` back along the emitted direction `w` (the light
/// planes, uv-surfaces and moved triangles), times its MIS weight, over
/// `emitter`, whose normal is `normal8` per lane where given (a sphere
/// light). The weights come from [`crate::spin_packets`]'s lanes, or where they do
/// not cover a lane from `mis::weighted`, with `emitter_of(l)` the lane's
/// own emitter.
#[allow(clippy::too_many_arguments)]
#[inline]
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
    ($prim:ty, $kernel:ident, $hit:ident { $first:ident $(, $rest:ident)* },
     |$p:ident, $m:ident, $d:ident, $enter:ident| $contribution:expr) => {
        impl PacketSurface for $prim {
            #[inline]
            fn hits8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes_mask: LaneSet) -> [[Option<$hit>; 1]; 8] {
                let [$first $(, $rest)*] = $kernel(self, pkt).map(lanes);
                let mut out = [[None]; 8];
                lanes_mask.for_each(|l| {
                    out[l] = [(!$first[l].is_nan()).then_some($hit {
                        $first: $first[l],
                        $($rest: $rest[l],)*
                    })];
                });
                out
            }

            #[inline]
            fn count8(&self, pkt: &RayPacket8, _: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
                count_lanes([$kernel(self, pkt)[0]], lanes & pkt.live)
            }

            #[inline]
            fn eval8<G: SceneGeometry + ?Sized>(
                &self,
                ctx: &EvalContext<'_, G>,
                pkt: &RayPacket8,
                _segs: &[Option<Segment>; 8],
                lanes_mask: LaneSet,
                out: &mut [Rgb; 8],
                _: &mut u64,
            ) {
                let [$first $(, $rest)*] = $kernel(self, pkt);
                let have = $first.numbers() & lanes_mask & pkt.live;
                if have.any() {
                    let ($p, $m, $d, $enter) = (self, ctx.medium, pkt.d, pkt.s_enter);
                    add_lanes(have, &arrays($contribution), out);
                }
            }
        }
    };
}

kernel_packet!(BeamPrim, beam8, BeamHit { s, v, sin2 }, |p, medium, d, enter| p
    .contribution(medium, d, s - enter, v, sin2));
kernel_packet!(PointPrim, point8, PointHit { sa, sb }, |p, medium, d, enter| p
    .contribution(medium, d, sa, sb, enter));

/// Relative margin of the toroids' 8-lane ball test: f32 rounding of the
/// ray's closest point is a few ε (|o - pivot| + L), far below it, so a lane
/// it culls is one the f64 kernel rejects too.
const TOROID_CULL_MARGIN: f32 = 1.0e-4;

impl PacketSurface for ToroidPrim {
    /// The crossings of `toroid_hits8` (zone or f32 quartic lanes, or the f64 quartic lane by lane), as options.
    #[inline]
    fn hits8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes_mask: LaneSet) -> [[Option<ToroidHit>; 4]; 8] {
        let h = toroid_hits8(self, pkt, segs, lanes_mask).map(|hit| hit.map(lanes));
        let mut out = [[None; 4]; 8];
        lanes_mask.for_each(|l| {
            out[l] = h.map(|[s, cos, sin]| {
                (!s[l].is_nan()).then(|| ToroidHit {
                    s: s[l],
                    cos: cos[l],
                    sin: sin[l],
                })
            })
        });
        out
    }

    #[inline]
    fn count8(&self, pkt: &RayPacket8, segs: &[Option<Segment>; 8], lanes: LaneSet) -> u32 {
        count_lanes(toroid_hits8(self, pkt, segs, lanes).map(|h| h[0]), lanes & pkt.live)
    }

    /// The crossings (`toroid_hits8`), shaded by `shade_spun8` (`spun_chain::shade` in lanes).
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
        let hits = toroid_hits8(self, pkt, segs, lanes);
        shade_spun8(self, ctx, pkt, hits, |h| h[0], lanes, out, rays);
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
    if let Some(q) = t.meridian.quartic() {
        let x = toroid::quartic_lanes(q, pkt.lanes());
        let with = x.iter().fold(LaneSet::NONE, |m, x| m | x.numbers()) & mask & pkt.live;
        if with.is_empty() {
            return [[F8::splat(f32::NAN); 3]; 4];
        }
        // The lanes are refined in 8 f64 lanes, two halves of four side by
        // side (`D8`: their chains interleave), and narrowed back to f32
        // lanes: no lane is handled on its own (gathering a sparse packet's
        // lanes cost more per lane than the f64 lanes it saved).
        let keep = mask64(with);
        let ray = ray64_8(t, o, d);
        let r = t
            .meridian
            .refine_lanes(q, &ray, x.map(|x| lv::Real::or_nan(widen(&lanes(x)), keep)));
        return narrowed(r.map(|r| [lv::Real::or_nan(r.s, r.ok), r.cos, r.sin]), s_min, s_max);
    }
    if let Some(e) = t.meridian.ellipse() {
        // Thin meridians: the lanes the ball test keeps, in 8 f64 lanes
        // (`Meridian::ellipse_lanes`, the scalar kernel's formula, the two
        // halves side by side), narrowed back to f32 lanes.
        let near = mask & pkt.live & toroid_near8(t, pkt);
        if near.is_empty() {
            return [[F8::splat(f32::NAN); 3]; 4];
        }
        let keep = mask64(near);
        let ray = ray64_8(t, o, d);
        let r = t
            .meridian
            .ellipse_lanes(e, &ray, widen(&lanes(s_min)), widen(&lanes(s_max)));
        return narrowed(
            r.map(|[s, cos, sin]| [lv::Real::or_nan(s, keep), cos, sin]),
            s_min,
            s_max,
        );
    }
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
/// (`s_of` gives their lanes' s; NaN: none) in the lanes `lanes`, the
/// crossing and its spins, the spun chain as one packet of shadow rays per
/// segment, the contribution, and the MIS weight in lanes
/// (`spin_packets::weights`, with ω_2* … ω_i* as the spins turn them); a
/// lane the lane weights do not cover takes [`spun_chain::weigh`].
#[allow(clippy::too_many_arguments)]
#[inline]
fn shade_spun8<P: SpunChain, G: SceneGeometry + ?Sized, const K: usize>(
    p: &P,
    ctx: &EvalContext<'_, G>,
    pkt: &RayPacket8,
    roots: [P::Roots<F8>; K],
    s_of: impl Fn(&P::Roots<F8>) -> F8,
    lanes_mask: LaneSet,
    out: &mut [Rgb; 8],
    rays: &mut u64,
) {
    let (o, d, enter) = (pkt.o, pkt.d, pkt.s_enter);
    let (verts, key, i) = (ctx.vertices, p.path_key(), p.spin_index());
    let m = key.vertex as usize;
    shade_crossings(pkt, lanes_mask, roots, &s_of, out, |r, has, local| {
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
