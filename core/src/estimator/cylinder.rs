//! Photon cylinders: integrate the length t_2 of the segment arriving at x_1
//! and the azimuth φ_1 about it; x_1 slides along the segment from x_2 and the
//! merge vertex sweeps the cylinder of axis line (x_2, ω_2) and radius
//! r = t̂_1 sin θ_1, at axial heights t_2 + t̂_1 μ_1 (docs/math/cylinders.md).
//! Survival form on t_2 (bounded by the sampled length and the visible,
//! in-medium part of segment 2, as for planes). Per root,
//!
//! ```text
//! C = W · S(t_2*) ρ(ω_1* · -d) T_cam(s) / J,   J = t̂_1 |(ω_1* - μ_1 ω_2) · d|,
//! W = β_2⁺ σ_s² [T/p](t̂_1) / (2π N),
//! ```
//!
//! with x_1* = x_2 + t_2* ω_2, ω_1* = (y_0* - x_1*)/t̂_1 and one shadow ray
//! x_1* → y_0* (x_2 → x_1* is visible by the bound on t_2).

use super::Build;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::{circle_bounds, clip_bounds, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, add, cross, dot, length, map2, max, min, neg, scale, splat3, sub};
use crate::math::{PI, safe_sqrt};
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Roots with J / t̂_1 = |(ω_1* - μ_1 ω_2)·d| = sin θ_1 |n̂ · d| at or below
/// this are dropped (grazing hits, thin cylinders); see
/// [`super::cone::CONE_MIN_SIN`] for the bias bound.
pub const CYLINDER_MIN_SIN: f32 = 1.0e-6;

/// A photon cylinder.
#[derive(Clone, Copy, Debug)]
pub struct CylinderPrim {
    /// x_2, a point of the axis line (t_2 = 0).
    pub base: Vec3,
    /// Unit axis ω_2.
    pub axis: Vec3,
    /// cos θ_1.
    pub mu: f32,
    /// t̂_1.
    pub len1: f32,
    /// Radius t̂_1 sin θ_1.
    pub radius: f32,
    /// Smallest t_2: where segment 2 enters the medium.
    pub t2_min: f32,
    /// Largest t_2.
    pub t2_max: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// The camera-ray distances where `o + s d` crosses the infinite cylinder of
/// axis line (p, a) and radius r, with the axial coordinate (x - p)·a in
/// [h_min, h_max] and s in (s_min, s_max) (NaN where absent).
///
/// With v⊥, d⊥ the parts of v = o - p and d perpendicular to a, the equation
/// is |d⊥|² s² + 2(v⊥·d⊥) s + |v⊥|² - r² = 0, whose discriminant equals
/// |d⊥|² r² - ((v × d)·a)² (Lagrange's identity): formed that way it has no
/// cancellation for rays far from the axis; the ray is taken from its point
/// nearest the axis line, so distant origins cost no digits. Rays parallel to the axis
/// (|d⊥| = 0) have no isolated crossing.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn intersect(
    p: Vec3,
    a: Vec3,
    r: f32,
    h_min: f32,
    h_max: f32,
    o: Vec3,
    d: Vec3,
    s_min: f32,
    s_max: f32,
) -> [f32; 2] {
    intersect_lanes(splat3(p), splat3(a), r, h_min, h_max, RayLanes::one(o, d, s_min, s_max))
}

/// [`intersect`] in lanes of `L` (the packet kernels' form; one formula).
#[inline(always)]
pub fn intersect_lanes<L: Lane>(p: V3<L>, a: V3<L>, r: L, h_min: L, h_max: L, ray: RayLanes<L>) -> [L; 2] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let dp = sub(d, scale(a, dot(d, a)));
    let qa = dot(dp, dp);
    // Work from the ray's point nearest the axis line, where the linear
    // coefficient vanishes and the roots are ±sqrt(disc)/|d⊥|².
    let v0 = sub(o, p);
    // One division by |d⊥|² for both of its uses (the lanes' divider is the
    // kernel's bottleneck).
    let inv_qa = L::splat(1.0) / qa;
    let s_c = -dot(sub(v0, scale(a, dot(v0, a))), dp) * inv_qa;
    let v = add(v0, scale(d, s_c));
    let vp = sub(v, scale(a, dot(v, a)));
    let b = dot(vp, dp);
    let m = dot(cross(v, d), a);
    let disc = qa * r * r - m * m;
    let ok = disc.ge(L::splat(0.0)) & qa.gt(L::splat(0.0));
    let q = -(b + disc.safe_sqrt().copysign(b));
    let vl = dot(vp, vp).sqrt();
    let c = (vl - r) * (vl + r);
    map2([q * inv_qa, c / q], |s| {
        let h = dot(add(v, scale(d, s)), a);
        let t = s + s_c;
        let keep = ok & t.gt(s_min) & t.lt(s_max) & h.ge(h_min) & h.le(h_max);
        t.or_nan(keep)
    })
}

/// The scaled normal ∂x_0/∂t_2 × ∂x_0/∂φ_1 = t̂_1 (ω_1 - μ_1 ω_2) (up to
/// sign; length t̂_1 sin θ_1 = the radius) at the point reached along `w1`.
/// Over lanes of `L` (one formula, two widths).
#[inline(always)]
pub fn scaled_normal<L: Lane>(axis: V3<L>, mu: L, w1: V3<L>, len1: L) -> V3<L> {
    scale(sub(w1, scale(axis, mu)), len1)
}

super::spinning_surface!(CylinderPrim, |p, seg| {
    let h0 = p.len1 * p.mu;
    intersect(
        p.base,
        p.axis,
        p.radius,
        p.t2_min + h0,
        p.t2_max + h0,
        seg.ray.o,
        seg.ray.d,
        seg.s_min,
        seg.s_max,
    )
});

impl mis::Spinning for CylinderPrim {
    /// x_0 on the cylinder: t_2* along the axis to the circle through x_0,
    /// x_1 = x_2 + t_2* ω_2, ω_1* towards x_0; t_1 does not move.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
        let y0 = add(o, scale(d, s));
        let (base, axis) = (splat3(self.base), splat3(self.axis));
        let (mu, len1) = (L::splat(self.mu), L::splat(self.len1));
        // f32::clamp (a NaN stays NaN): max(a, b) is `a > b ? a : b`, so
        // max(t2_min, t2) is `t2 < t2_min ? t2_min : t2` (`maxps` in lanes).
        let t2 = dot(sub(y0, base), axis) - len1 * mu;
        let t2 = min(L::splat(self.t2_max), max(L::splat(self.t2_min), t2));
        let v = sub(y0, add(base, scale(axis, t2)));
        let w1 = scale(v, L::splat(1.0) / length(v));
        let jac = dot(scaled_normal(axis, mu, w1, len1), d).abs();
        mis::Crossing {
            y0,
            w1,
            t1: len1,
            t2: Some(t2 - L::splat(self.t2_min)),
            jac,
            ok: jac.gt(L::splat(CYLINDER_MIN_SIN * self.len1)),
        }
    }

    #[inline(always)]
    fn contribution<L: Lane>(&self, medium: &Medium, x: &mis::Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
        let t2 = x.t2.expect("cylinders move t_2");
        mis::crossing_contribution(
            self.weight,
            medium.phase.eval_lanes(x.w1, neg(d)) / x.jac,
            medium,
            cam,
            Some(t2),
        )
    }
}

/// Cylinders about every real segment x_2 → x_1 (x_2 = `path[k - 2]` real,
/// x_1 possibly virtual) of one photon path, for merge lengths k in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<CylinderPrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for k in 2..=path.len() {
        if !coverage.contains(k as u32) {
            continue;
        }
        let x2 = &path[k - 2];
        let x1 = &path[k - 1];
        if !x2.is_real() {
            continue;
        }
        let t2_max = x2.t_hat.min(x2.t_vis);
        let len1 = x1.t_hat;
        let weight = x2.beta * medium.sigma_s * medium.sigma_s * x1.seg_weight * (inv_n / (2.0 * PI));
        if !(t2_max > x2.t_enter && t2_max.is_finite() && positive(len1) && usable(weight)) {
            continue;
        }
        let axis = x2.dir;
        let mu = axis.dot(x1.dir).clamp(-1.0, 1.0);
        let radius = len1 * safe_sqrt((1.0 - mu) * (1.0 + mu));
        let h0 = len1 * mu;
        let c0 = x2.pos + axis * (x2.t_enter + h0);
        let c1 = x2.pos + axis * (t2_max + h0);
        let bbox = circle_bounds(c0, axis, radius).union(&circle_bounds(c1, axis, radius));
        let Some(bbox) = clip_bounds(bbox, medium) else {
            continue;
        };
        out.push(CylinderPrim {
            base: x2.pos,
            axis,
            mu,
            len1,
            radius,
            t2_min: x2.t_enter,
            t2_max,
            weight,
            bbox,
            key: b.key(k),
        });
    }
}

/// The Jacobian of photon cylinders on the path `z`
/// (docs/math/cylinders.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z) -> L {
    let (w1, w2) = (z.dir(1), z.dir(2));
    dot(scaled_normal(w2, dot(w2, w1), w1, z.len(1)), z.d()).abs()
}
