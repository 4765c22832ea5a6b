//! Photon disks: integrate the polar cosine μ_1 and the length t_1 of the
//! segment leaving the last medium vertex x_1, keeping its azimuth φ_1; the
//! merge vertex sweeps the meridian half-plane through x_1 that holds the
//! axis ω_2 and the sampled ω_1 (docs/math/disks.md), cut to the half-disk of
//! radius t̂_1 (survival on t_1). Per root,
//!
//! ```text
//! C = W · ρ(μ_1*) S(t_1*) ρ(ω_1* · -d) T_cam(s) / J,   J = t_1* |m · d| / sin θ_1*,
//! W = 2π β_1⁺ σ_s / N,
//! ```
//!
//! with m the half-plane's unit normal and one shadow ray x_1 → y_0*. The
//! phase function at x_1 is evaluated, so forward-peaked media give high
//! variance.

use super::Build;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::{circle_bounds, clip_bounds, last_medium_vertices, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, add, cross, dot, is_finite, scale, splat3, sub};
use crate::math::PI;
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Hits with |m · d| at or below this are dropped (rays within the
/// half-plane); as for planes, an O(1e-6) part of the estimate.
pub const DISK_MIN_COS: f32 = 1.0e-6;

/// A photon disk (a half-disk in the meridian plane).
#[derive(Clone, Copy, Debug)]
pub struct DiskPrim {
    /// Centre x_1.
    pub center: Vec3,
    /// Unit axis ω_2.
    pub axis: Vec3,
    /// Unit direction in the half-plane perpendicular to the axis (the half-plane is β ≥ 0 along it).
    pub e_phi: Vec3,
    /// Unit normal ω_2 × e_φ.
    pub normal: Vec3,
    /// Radius t̂_1.
    pub radius: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// The camera-ray distance where `o + s d` crosses the half-disk, if it does
/// within (s_min, s_max) (NaN otherwise): a ray–plane test, then the
/// half-plane side and the radius.
///
/// Error bound: the crossing's f32 error along the plane is about
/// ε |o - x_1| / |n · d|; the contribution's relative error is that over
/// t_1 sin² θ_1 (the direction x / t_1 and the Jacobian's 1/sin² θ). Tested
/// against f64 within 2e-4 for |n · d|, t_1 / t̂_1 and sin θ_1 of at least 0.1
/// (`tests/tests/contributions.rs`).
#[inline]
pub fn intersect(p: &DiskPrim, o: Vec3, d: Vec3, s_min: f32, s_max: f32) -> f32 {
    intersect_lanes(
        splat3(p.center),
        splat3(p.normal),
        splat3(p.e_phi),
        p.radius,
        RayLanes::one(o, d, s_min, s_max),
    )
}

/// [`intersect`] in lanes of `L` (the packet kernels' form; one formula).
#[inline(always)]
pub fn intersect_lanes<L: Lane>(center: V3<L>, normal: V3<L>, e_phi: V3<L>, radius: L, ray: RayLanes<L>) -> L {
    let RayLanes { o, d, s_min, s_max } = ray;
    let dn = dot(d, normal);
    let s = dot(sub(center, o), normal) / dn;
    let x = sub(add(o, scale(d, s)), center);
    let ok = s.gt(s_min) & s.lt(s_max) & dot(x, e_phi).ge(L::splat(0.0)) & dot(x, x).le(radius * radius);
    s.or_nan(ok)
}

/// The scaled normal ∂x_0/∂μ_1 × ∂x_0/∂t_1 = t_1 (ω_2 × ω_1) / sin² θ_1
/// (up to sign; length t_1 / sin θ_1) at the point at distance `t1` in
/// direction `w1` from the centre.
/// Over lanes of `L` (one formula, two widths).
#[inline(always)]
pub fn scaled_normal<L: Lane>(axis: V3<L>, w1: V3<L>, t1: L) -> V3<L> {
    let c = cross(axis, w1);
    scale(c, t1 / dot(c, c))
}

// One crossing: a disk is flat.
super::spinning_surface!(DiskPrim, |p, seg| [
    intersect(p, seg.ray.o, seg.ray.d, seg.s_min, seg.s_max),
    f32::NAN
]);

impl mis::Spinning for DiskPrim {
    /// x_0 on the half-disk: ω_1* towards x_0 from the centre, t_1* = |x_0 - x_1|.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
        let y0 = add(o, scale(d, s));
        let (w1, t1) = mis::Crossing::from_pivot(self.center, y0);
        // Infinite (then NaN) on the axis, where the meridian has no polar
        // cosine.
        let jac = dot(scaled_normal(splat3(self.axis), w1, t1), d).abs();
        let facing = dot(splat3(self.normal), d).abs().gt(L::splat(DISK_MIN_COS));
        mis::Crossing::last_moved(y0, (w1, t1), jac, facing & is_finite(jac))
    }

    #[inline(always)]
    fn contribution<L: Lane>(&self, medium: &Medium, x: &mis::Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
        mis::turned_contribution(self.weight, medium, self.axis, (x, d), cam, Some(x.t1))
    }
}

/// Half-disks at every real medium vertex x_1 = `path[k]` of one photon path,
/// for merge lengths k + 1 in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<DiskPrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for k in last_medium_vertices(path, coverage) {
        let x1 = &path[k];
        let axis = path[k - 1].dir;
        let normal = axis.cross(x1.dir);
        let sin = normal.length();
        let radius = x1.t_hat;
        let weight = x1.beta * medium.sigma_s * (2.0 * PI * inv_n);
        // A sampled direction along the axis has no meridian plane (probability 0).
        if !(sin > 0.0 && positive(radius) && usable(weight)) {
            continue;
        }
        let normal = normal / sin;
        let e_phi = normal.cross(axis).normalize();
        let Some(bbox) = clip_bounds(circle_bounds(x1.pos, normal, radius), medium) else {
            continue;
        };
        out.push(DiskPrim {
            center: x1.pos,
            axis,
            e_phi,
            normal,
            radius,
            weight,
            bbox,
            key: b.key(k + 1),
        });
    }
}

/// The Jacobian of photon disks on the path `z` (docs/math/disks.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z) -> L {
    dot(scaled_normal(z.dir(2), z.dir(1), z.len(1)), z.d()).abs()
}
