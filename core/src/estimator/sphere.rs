//! Photon spheres: integrate the direction ω_1 leaving the last medium vertex
//! x_1; the merge vertex sweeps the sphere of centre x_1 and radius t̂_1, the
//! sampled length (docs/math/spheres.md). Per root of the camera ray,
//!
//! ```text
//! C = W · ρ(ω_2 · ω_1*) ρ(ω_1* · -d) T_cam(s) / J,   J = t̂_1² |ω_1* · d|,
//! W = β_1⁺ [T/p](t̂_1) σ_s / N,
//! ```
//!
//! with ω_1* = (y_0* - x_1)/t̂_1 and one shadow ray x_1 → y_0*. The phase
//! function at x_1 is evaluated, not sampled, so strongly forward-scattering
//! media give high variance (MIS partners: cones, cylinders).

use super::Build;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::{last_medium_vertices, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, add, cross, dot, length, map2, scale, splat3, sub};
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Roots with |ω_1* · d| (the cosine between the camera ray and the sphere
/// normal) at or below this are dropped: grazing hits, where the f32 root
/// carries an error of order ε/cos² (see [`intersect`]) and the value ∝ 1/cos.
/// The hit probability of such roots is ∝ cos, so for rays spread over the
/// sphere the dropped part of the estimate is O(1e-6) of it; MIS partners
/// carry these paths.
pub const SPHERE_MIN_COS: f32 = 1.0e-6;

/// A photon sphere.
#[derive(Clone, Copy, Debug)]
pub struct SpherePrim {
    /// Centre x_1.
    pub center: Vec3,
    /// Radius t̂_1.
    pub radius: f32,
    /// ω_2, the direction arriving at x_1.
    pub w2: Vec3,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// The camera-ray distances of the sphere's crossings within `(s_min, s_max)`
/// (NaN where absent).
///
/// With v = c - o and b = d·v (|d| = 1), the roots are b ∓ sqrt(R² - |v × d|²):
/// |v × d| is the distance of the ray's line from the centre, so the
/// discriminant has no cancellation for distant rays, and its terms have a
/// short dependency chain (forming v - b d instead, as the closest point,
/// waits on b). Both roots are plain sums: the product form c/q of the
/// textbook stable quadratic is no more accurate here, because
/// c = |v|² - R² cancels where it matters (an origin near the sphere), and
/// without its division both kernels run 16-20% faster. One square root (the
/// factored (R - |f|)(R + |f|) took a second). No FMA: in the discriminant
/// it made near-tangent crossings differ between the x86-64-v3 and
/// baseline builds, 1.5% in pixels of a `spheres` render. Error: the line's
/// distance is accurate to a few ε·|v|, so each root is accurate to about
/// 4ε(|v| + R)/cos, with cos = |ω_1*·d| (the root moves by δ/cos for a
/// perturbation δ of the surface along the ray); `surface_numerics` checks
/// it against f64 roots.
#[inline]
pub fn intersect(center: Vec3, radius: f32, o: Vec3, d: Vec3, s_min: f32, s_max: f32) -> [f32; 2] {
    intersect_lanes(splat3(center), radius, RayLanes::one(o, d, s_min, s_max))
}

/// [`intersect`] in lanes of `L` (the packet kernels' form; one formula).
#[inline(always)]
pub fn intersect_lanes<L: Lane>(center: V3<L>, radius: L, ray: RayLanes<L>) -> [L; 2] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let v = sub(center, o);
    let b = dot(d, v);
    let f = cross(v, d);
    let disc = radius * radius - dot(f, f);
    // NaN where the ray misses (disc < 0), which makes both roots NaN and
    // fails the interval test below: no separate miss mask.
    let root = disc.sqrt();
    map2([b - root, b + root], |s| s.within(s_min, s_max))
}

/// The scaled normal ∂x_0/∂μ_1 × ∂x_0/∂φ_1 = t̂_1² ω_1 (up to sign) of the
/// sphere of radius `radius` at the point in direction `w1` from the centre.
/// Over lanes of `L` (one formula, two widths).
#[inline(always)]
pub fn scaled_normal<L: Lane>(radius: L, w1: V3<L>) -> V3<L> {
    scale(w1, radius * radius)
}

super::spinning_surface!(SpherePrim, |p, seg| intersect(
    p.center, p.radius, seg.ray.o, seg.ray.d, seg.s_min, seg.s_max
));

/// The crossing at distance `s` along `o + s d` of the sphere of centre
/// `center` (x_1, which does not move) and radius `radius` (t_1): ω_1*
/// towards x_0 from the centre; the spheres at medium vertices, lights and
/// surfaces share it.
#[inline(always)]
pub fn crossing_lanes<L: Lane>(center: Vec3, radius: f32, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
    let y0 = add(o, scale(d, s));
    let v = sub(y0, splat3(center));
    let w1 = scale(v, L::splat(1.0) / length(v));
    let jac = dot(scaled_normal(L::splat(radius), w1), d).abs();
    let ok = jac.gt(L::splat(SPHERE_MIN_COS * radius * radius));
    mis::Crossing::last_moved(y0, (w1, L::splat(radius)), jac, ok)
}

impl mis::Spinning for SpherePrim {
    /// x_0 on the sphere: ω_1* towards x_0 from the centre; t_1 does not move.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
        crossing_lanes(self.center, self.radius, o, d, s)
    }

    #[inline(always)]
    fn contribution<L: Lane>(&self, medium: &Medium, x: &mis::Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
        mis::turned_contribution(self.weight, medium, self.w2, (x, d), cam, None)
    }
}

/// Spheres around every real medium vertex x_1 = `path[k]` of one photon path
/// (`base` = index of its first vertex), for merge lengths k + 1 in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<SpherePrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for k in last_medium_vertices(path, coverage) {
        let x1 = &path[k];
        let r = x1.t_hat;
        let weight = x1.beta * x1.seg_weight * medium.sigma_s * inv_n;
        if !(positive(r) && usable(weight)) {
            continue;
        }
        let Some(bbox) = super::clip_bounds(Aabb::new(x1.pos - r, x1.pos + r), medium) else {
            continue;
        };
        out.push(SpherePrim {
            center: x1.pos,
            radius: r,
            w2: path[k - 1].dir,
            weight,
            bbox,
            key: b.key(k + 1),
        });
    }
}

/// The Jacobian of photon spheres on the path `z`, |t_1² ω_1 · d|
/// (docs/math/spheres.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z) -> L {
    dot(scaled_normal(z.len(1), z.dir(1)), z.d()).abs()
}
