//! uv-surfaces at sphere lights: single scattering from a sphere light inside
//! the medium (docs/math/uv-surfaces.md). The light point is integrated over the
//! whole light: with the emitted direction ω and the first flight t̂ kept, the
//! merge vertex sweeps the light's sphere translated by t̂ ω, and the camera
//! ray's crossing y_0* gives x_l* = y_0* - t̂ ω with unit normal n* = (y_0* -
//! c - t̂ ω) / R; only crossings where n* · ω > 0 (x_l* emits into ω) count.
//!
//! **The direction's density.** The photon's direction is cosine-sampled
//! about the normal at its own light point, so the density of the kept ω is
//! the marginal over the integrated point: (1/A) ∫ max(0, n · ω)/π dA. For a
//! sphere that is (1/A) π R² / π = 1/(4π) for every ω: independent of the
//! point, so the estimator is exact with it. Per crossing
//!
//! ```text
//! C = W · (n* · ω) ρ(ω · -d) T_cam(s) / |n* · d|,   W = β_l⁺ [T/p](t̂) σ_s / (π R² N),
//! ```
//!
//! from L_e cos θ* / (P_L p(ω) p(t̂) |n*·d|) with p(ω) = 1/(4π) and
//! β_l⁺ = π A L_e / P_L (A the light's whole area; a light of several
//! spheres picks one with probability A_i / A, which the 1/A_i of W
//! accounts for: R is the photon's sphere's). One shadow ray y_0* → x_l*.
//! Silhouettes of the moved sphere (|n* · d| → 0) are singular;
//! `light-spheres` and `light-cones` cover them by MIS.
//!
//! **Mesh lights: per-triangle integration.** Over a mesh the marginal
//! density of ω is a mixture of the triangles' cosine lobes, which depends on
//! the whole mesh. Instead the photon's own triangle is kept (photon vertices
//! record it; chosen with probability A_i / A) and the point is integrated
//! over that triangle only: there ω's density is the triangle's own cos/π,
//! whatever the point, and
//!
//! ```text
//! C = W ρ(ω · -d) T_cam(s) / |n_i · d|,   W = β_l⁺ [T/p](t̂) σ_s / (A_i N),
//! ```
//!
//! the (u, v)-plane of that triangle (`UvTrianglePrim`). Quad lights have
//! `uv-planes`, the same estimator.

use super::Build;
use super::light_vertex::Emitter;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::sphere::{SPHERE_MIN_COS, intersect};
use super::{Segment, Shading, Surface, clip_bounds, positive, roots, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, length, neg, scale, splat3, sub, vec3};
use crate::math::PI;
use crate::medium::Medium;
use crate::pt::SHADOW_END_EPS;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// A sphere light moved by a photon's first flight.
#[derive(Clone, Copy, Debug)]
pub struct UvSurfacePrim {
    /// The light's centre.
    pub light_center: Vec3,
    /// The light's radius R.
    pub radius: f32,
    /// The emitted direction ω.
    pub dir: Vec3,
    /// The sampled first flight t̂.
    pub t_hat: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

impl UvSurfacePrim {
    /// The centre of the moved sphere.
    #[inline]
    pub fn center(&self) -> Vec3 {
        self.light_center + self.dir * self.t_hat
    }

    /// The moved sphere's unit normal n* at the crossing `y0`, in lanes of
    /// `L` (one formula for the scalar and the packet shading; glam's
    /// `normalize`: v · (1 / |v|)).
    #[inline(always)]
    pub fn normal<L: Lane>(&self, y0: V3<L>) -> V3<L> {
        let v = sub(y0, splat3(self.center()));
        scale(v, L::splat(1.0) / length(v))
    }

    /// The contribution before MIS of a crossing with n* · ω = `cos` and
    /// |n* · d| = `jac`, `cam` past the camera segment's medium entry, in
    /// lanes of `L`: W (n* · ω) ρ(ω · -d) / |n* · d| · T_cam.
    #[inline(always)]
    pub fn contribution<L: Lane>(&self, medium: &Medium, d: V3<L>, cos: L, jac: L, cam: L) -> V3<L> {
        let q = cos * medium.phase.eval_lanes(splat3(self.dir), neg(d)) / jac;
        mis::crossing_contribution(self.weight, q, medium, cam, None)
    }
}

impl UvTrianglePrim {
    /// The contribution before MIS of a crossing with |n · d| = `jac`,
    /// `cam` past the camera segment's medium entry, in lanes of `L`: W
    /// ρ(ω · -d) / |n · d| · T_cam.
    #[inline(always)]
    pub fn contribution<L: Lane>(&self, medium: &Medium, d: V3<L>, jac: L, cam: L) -> V3<L> {
        let q = medium.phase.eval_lanes(splat3(self.dir), neg(d)) / jac;
        mis::crossing_contribution(self.weight, q, medium, cam, None)
    }

    /// The emitter of the photon's light point: the triangle before it was
    /// moved by t̂ ω.
    #[inline]
    pub fn emitter(&self) -> Emitter {
        let off = self.dir * self.t_hat;
        Emitter::Triangle {
            p: self.p.map(|p| p - off),
            normal: self.normal,
        }
    }
}

super::bounded_by_bbox!(UvSurfacePrim);

impl Surface for UvSurfacePrim {
    type Hit = f32;
    type Hits = [Option<f32>; 2];

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<f32>; 2] {
        roots(intersect(
            self.center(),
            self.radius,
            seg.ray.o,
            seg.ray.d,
            seg.s_min,
            seg.s_max,
        ))
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, s: Self::Hit) -> Rgb {
        let (ctx, seg, rays) = (at.ctx, at.seg, &mut *at.rays);
        let d = seg.ray.d;
        let y0 = seg.ray.at(s);
        let w = self.dir;
        let n = vec3(self.normal(splat3(y0)));
        let (cos, jac) = (n.dot(w), n.dot(d).abs());
        if !(cos > 0.0 && jac > SPHERE_MIN_COS && ctx.visible(y0, -w, self.t_hat * (1.0 - SHADOW_END_EPS), rays)) {
            return Rgb::ZERO;
        }
        let c = vec3(self.contribution(ctx.medium, splat3(d), cos, jac, s - seg.s_enter));
        let emitter = Emitter::Sphere {
            center: self.light_center,
            radius: self.radius,
            normal: n,
        };
        let t = self.t_hat;
        mis::weighted(ctx, self.key, c, y0, d, |z| {
            z.set_last(w, t);
            z.set_emitter(&emitter, w);
        })
    }
}

/// A triangle of a mesh light moved by a photon's first flight.
#[derive(Clone, Copy, Debug)]
pub struct UvTrianglePrim {
    /// The moved triangle's corners.
    pub p: [Vec3; 3],
    /// Its unit normal (the emitting side).
    pub normal: Vec3,
    /// The emitted direction ω.
    pub dir: Vec3,
    /// The sampled first flight t̂.
    pub t_hat: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// The camera-ray distance of the crossing of the triangle `p0 + a e1 + b e2`
/// (a, b ≥ 0, a + b ≤ 1) within `(s_min, s_max)`, NaN where there is none:
/// Möller–Trumbore in the operation order of [`crate::geometry::Shape::intersect`], in lanes
/// of `L` (one formula for the scalar and the packet kernels).
#[inline(always)]
pub fn triangle_lanes<L: Lane>(p0: V3<L>, e1: V3<L>, e2: V3<L>, ray: RayLanes<L>) -> L {
    let RayLanes { o, d, s_min, s_max } = ray;
    let zero = L::splat(0.0);
    let (det, t, a, b) = crate::geometry::mt_lanes(o, d, p0, e1, e2);
    // Every lane a triangle (a ≤ 1 then follows from b ≥ 0, a + b ≤ 1).
    let triangle = zero.eq(zero);
    t.or_nan(crate::geometry::mt_hit_lanes(det, t, a, b, triangle, s_min, s_max))
}

super::bounded_by_bbox!(UvTrianglePrim);

impl Surface for UvTrianglePrim {
    type Hit = f32;
    type Hits = [Option<f32>; 1];

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<f32>; 1] {
        let s = triangle_lanes(
            splat3(self.p[0]),
            splat3(self.p[1] - self.p[0]),
            splat3(self.p[2] - self.p[0]),
            RayLanes::one(seg.ray.o, seg.ray.d, seg.s_min, seg.s_max),
        );
        [(!s.is_nan()).then_some(s)]
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, s: Self::Hit) -> Rgb {
        let (ctx, seg, rays) = (at.ctx, at.seg, &mut *at.rays);
        let d = seg.ray.d;
        let y0 = seg.ray.at(s);
        let w = self.dir;
        let jac = self.normal.dot(d).abs();
        if !(jac > SPHERE_MIN_COS && ctx.visible(y0, -w, self.t_hat * (1.0 - SHADOW_END_EPS), rays)) {
            return Rgb::ZERO;
        }
        let c = vec3(self.contribution(ctx.medium, splat3(d), jac, s - seg.s_enter));
        let emitter = self.emitter();
        let t = self.t_hat;
        mis::weighted(ctx, self.key, c, y0, d, |z| {
            z.set_last(w, t);
            z.set_emitter(&emitter, w);
        })
    }
}

/// The moved triangle of one photon path emitted from a mesh light's
/// triangle `p` with normal `normal`.
fn build_triangle(
    b: &Build<'_>,
    xl: &crate::photon::PhotonVertex,
    p: [Vec3; 3],
    normal: Vec3,
    out: &mut Vec<UvTrianglePrim>,
) {
    let (medium, inv_n) = (b.medium, b.inv_n);
    let (w, t_hat) = (xl.dir, xl.t_hat);
    let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
    let weight = xl.beta * xl.seg_weight * medium.sigma_s * (inv_n / area);
    if !(positive(t_hat) && positive(area) && usable(weight) && normal.dot(w) > 0.0) {
        return;
    }
    let p = p.map(|p| p + w * t_hat);
    let bbox = Aabb::new(p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
    let Some(bbox) = clip_bounds(bbox, medium) else {
        return;
    };
    out.push(UvTrianglePrim {
        p,
        normal,
        dir: w,
        t_hat,
        weight,
        bbox,
        key: b.key(1),
    });
}

/// The moved light of one photon path, if it starts on a sphere light or a
/// mesh light inside the medium and single scattering is in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<UvSurfacePrim>, triangles: &mut Vec<UvTrianglePrim>) {
    let (medium, inv_n) = (b.medium, b.inv_n);
    let (xl, center, radius) = match super::light_vertex::light_vertex(b) {
        Some((xl, Emitter::Sphere { center, radius, .. })) => (xl, center, radius),
        Some((xl, Emitter::Triangle { p, normal })) => return build_triangle(b, xl, p, normal, triangles),
        _ => return,
    };
    let (w, t_hat) = (xl.dir, xl.t_hat);
    let weight = xl.beta * xl.seg_weight * medium.sigma_s * (inv_n / (PI * radius * radius));
    if !(positive(t_hat) && positive(radius) && usable(weight)) {
        return;
    }
    let c = center + w * t_hat;
    let Some(bbox) = clip_bounds(Aabb::new(c - radius, c + radius), medium) else {
        return;
    };
    out.push(UvSurfacePrim {
        light_center: center,
        radius,
        dir: w,
        t_hat,
        weight,
        bbox,
        key: b.key(1),
    });
}

/// The Jacobian of uv-surfaces on the path `z`, from the emitter's terms
/// ([`emitter_terms`]), docs/math/uv-surfaces.md#mis-terms.
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z) -> L {
    z.emitter().map_or(L::splat(0.0), |t| t.uv.0)
}

/// A uv-surface's Jacobian at emitter `e` of normal `normal` (per lane
/// where the crossing moved a sphere light) for the camera direction `d`,
/// and the density its proxy divides by ([`super::mis::Density::UvEmitter`]),
/// given the emitted direction's density `emission`. At a sphere light the
/// kept direction has the marginal density 1/(4π) over the sphere,
/// (π R² / cos θ) × the light's cos θ/π: r = R² |n·d| / p_e. At a mesh
/// light's triangle the point is integrated over it (density 1/A given the
/// triangle): A |n · d| over 1, the direction's density the tracer's.
/// Elsewhere 0.
#[inline(always)]
pub(crate) fn emitter_terms<L: Lane>(e: Emitter, normal: V3<L>, emission: L, d: V3<L>) -> (L, L) {
    let on = |n: V3<L>| crate::lanes::dot(n, d).abs();
    // From the fields of the active variant only (`EmitterTerms`).
    let zero3 = Vec3::ZERO;
    let (radius, corners) = match e {
        Emitter::Sphere { radius, .. } => (radius, [zero3; 3]),
        Emitter::Triangle { p, .. } => (0.0, p),
        _ => (0.0, [zero3; 3]),
    };
    match e {
        Emitter::Sphere { .. } => (L::splat(radius * radius) * on(normal), emission),
        Emitter::Triangle { .. } => {
            let [p0, p1, p2] = corners;
            let area = 0.5 * (p1 - p0).cross(p2 - p0).length();
            (L::splat(area) * on(normal), L::splat(1.0))
        }
        _ => (L::splat(0.0), emission),
    }
}
