//! Photon cones: integrate the azimuth φ_1 and the length t_1 of the segment
//! leaving the last medium vertex x_1; the merge vertex sweeps the cone of
//! apex x_1, axis ω_2 (the direction arriving at x_1, about which the phase
//! sample's azimuth is uniform) and half-angle θ_1 (docs/math/cones.md).
//! Survival form: t_1 ∈ (0, t̂_1]. Per root,
//!
//! ```text
//! C = W · S(t_1*) ρ(ω_1* · -d) T_cam(s) / J,   J = t_1* |(ω_2 - μ_1 ω_1*) · d|,
//! W = β_1⁺ σ_s / (2π N)
//! ```
//!
//! (ρ(μ_1)/p(μ_1) = 1/(2π) under phase sampling), one shadow ray x_1 → y_0*.

use super::Build;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::{circle_bounds, clip_bounds, last_medium_vertices, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, add, dot, length, map2, nan, scale, splat3, sub};
use crate::math::{PI, quadratic_roots_lanes, safe_sqrt};
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Roots with J / t_1* = |(ω_2 - μ_1 ω_1*)·d| = sin θ_1 |n̂ · d| at or below
/// this are dropped (grazing hits and needle cones, where the f32 root is
/// noise); as for planes ([`super::plane::PLANE_MIN_SIN`]) the dropped part
/// of the estimate is O(1e-6) and MIS partners carry these paths.
pub const CONE_MIN_SIN: f32 = 1.0e-6;

/// Roots whose point lies farther than this times the configuration's size
/// (distance of the ray from the apex + distance along it + t) from the nappe after polishing are rejected: 64 ε, well
/// above the rounding of the distance itself.
pub const CONE_ROOT_TOL: f32 = 64.0 * f32::EPSILON;

/// Polishing stops where the distance to the nappe is at most this times
/// the size of the point (the ray's distance from the apex + the distance
/// along it): 4 ε, the rounding of the distance itself, where a Newton step
/// can no longer move the root by more than its own rounding.
pub const CONE_CONVERGED: f32 = 4.0 * f32::EPSILON;

/// Before polishing, a root is dropped if its point lies farther from the
/// apex than the slant length plus this times the configuration's size (the
/// ray's distance from the apex + the slant length, and the distance along
/// the ray): 1e-2, some thirty times the largest error of an unpolished f32
/// root (√ε relative, at a double root), so no root the polishing would
/// bring within the length is lost; the exact length test follows it.
pub const CONE_LEN_SLACK: f32 = 1.0e-2;

/// A photon cone.
#[derive(Clone, Copy, Debug)]
pub struct ConePrim {
    /// Apex x_1.
    pub apex: Vec3,
    /// Unit axis ω_2.
    pub axis: Vec3,
    /// cos θ_1 = ω_2 · ω_1.
    pub mu: f32,
    /// Slant length bound t̂_1.
    pub len: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// The camera-ray distances where the ray `o + s d` crosses the nappe
/// {x : (x - apex)·axis = μ |x - apex|}, with slant length in (0, len] and
/// s in (s_min, s_max) (NaN where absent).
///
/// Squaring gives A s² + 2B s + C = 0 with A = (d·a)² - μ², B = (v·a)(d·a) -
/// μ²(v·d), C = (v·a)² - μ²|v|², v = o - apex. A and C are formed as
/// products (d·a - μ)(d·a + μ) and (v·a - μ|v|)(v·a + μ|v|), so they keep
/// their relative accuracy near zero (a ray parallel to a generator: degree
/// drop; an origin on the cone); the roots come from
/// [`crate::math::quadratic_roots`]. The squared equation also holds on the
/// mirrored nappe; each root is polished by two Newton steps on the signed
/// distance to the nappe and kept only if that distance is below
/// [`CONE_ROOT_TOL`], which rejects the mirrored nappe and the spurious roots
/// of nearly double roots.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn intersect(apex: Vec3, axis: Vec3, mu: f32, len: f32, o: Vec3, d: Vec3, s_min: f32, s_max: f32) -> [f32; 2] {
    intersect_lanes(splat3(apex), splat3(axis), mu, len, RayLanes::one(o, d, s_min, s_max))
}

/// [`intersect`] in lanes of `L` (the packet kernels' form; one formula).
/// Lanes whose roots all fail the range and nappe tests skip the polishing.
#[inline(always)]
pub fn intersect_lanes<L: Lane>(apex: V3<L>, axis: V3<L>, mu: L, len: L, ray: RayLanes<L>) -> [L; 2] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let zero = L::splat(0.0);
    // Solve from the ray's point nearest the apex: the coefficients then
    // involve only the (small) offset of the line from the apex, so a ray
    // passing close to the apex from afar loses no digits to cancellation.
    let oa = sub(o, apex);
    let s_c = -dot(oa, d);
    let v = add(oa, scale(d, s_c));
    let (da, va) = (dot(d, axis), dot(v, axis));
    let (vv, vd) = (dot(v, v), dot(v, d));
    let vl = vv.sqrt();
    let a = (da - mu) * (da + mu);
    let b = va * da - mu * mu * vd;
    let c = (va - mu * vl) * (va + mu * vl);
    // Roots are distances from the nearest point.
    let roots = quadratic_roots_lanes(a, b, c);
    let (s_min, s_max) = (s_min - s_c, s_max - s_c);
    // The squared equation's roots on the mirrored nappe are dropped
    // before polishing, which could otherwise pull them onto this one, and
    // so are roots beyond the slant length by more than the polishing can
    // move them (CONE_LEN_SLACK; the final test is exact).
    // The height (x - apex)·a and |x - apex|² at a root from those at the
    // nearest point (|d| = 1): a few operations per lane instead of forming x.
    let valid = map2(roots, |s| {
        let reach = len + L::splat(CONE_LEN_SLACK) * (vl + len + s.abs());
        let near = (vv + s * (s + vd + vd)).le(reach * reach);
        s.gt(s_min) & s.lt(s_max) & ((va + da * s) * mu).ge(zero) & near
    });
    if !L::any(valid[0] | valid[1]) {
        return [nan(); 2];
    }
    let sin = ((L::splat(1.0) - mu) * (L::splat(1.0) + mu)).safe_sqrt();
    // Polish on the signed distance to the nappe in the meridian plane,
    // r(s) = μ ρ - sin θ h (ρ: distance to the axis, h: height), and keep
    // the root only if it really lies on the nappe: near a double root
    // (a ray through the apex along a needle cone's axis) the squared
    // equation's roots can be far off, and the mirrored nappe has r ≠ 0.
    // Returns (r, ρ dr/ds, ρ, h) at s.
    let resid = |s: L| {
        let x = add(v, scale(d, s));
        let h = dot(x, axis);
        let radial = sub(x, scale(axis, h));
        let rho = length(radial);
        // dr/ds = μ (radial·d)/ρ - sin θ (d·a), kept as ρ dr/ds (no division).
        [mu * rho - sin * h, mu * dot(radial, d) - sin * da * rho, rho, h]
    };
    // Polishes the roots `s` of the lanes in `valid`: the camera-ray
    // distance where it lands on the nappe, NaN elsewhere. The operations
    // on a lane do not depend on the other lanes, so one pass can polish
    // the first root of some lanes and the second of others.
    let polish = |mut s: L, valid: L::Mask| {
        let mut at = resid(s);
        // A lane whose distance is at the rounding of the point itself
        // (CONE_CONVERGED) takes no step.
        let unsettled = |at: &[L; 4], s: L| at[0].abs().gt(L::splat(CONE_CONVERGED) * (vl + s.abs()));
        let mut active = valid & unsettled(&at, s);
        for _ in 0..2 {
            // A step is taken only where it reduces the distance (near the
            // apex ρ → 0 and the derivative is noise); a lane that refuses
            // one step, or has settled, takes no further steps.
            if !L::any(active) {
                break;
            }
            let next = s - at[0] * at[2] / at[1];
            let at_next = resid(next);
            active = active & at_next[0].abs().lt(at[0].abs());
            s = L::select(active, next, s);
            at = [
                L::select(active, at_next[0], at[0]),
                L::select(active, at_next[1], at[1]),
                L::select(active, at_next[2], at[2]),
                L::select(active, at_next[3], at[3]),
            ];
            active = active & unsettled(&at, s);
        }
        // The distance to the nappe is |r| where the point projects onto the
        // generator half-line, and its distance to the apex elsewhere.
        let [r, _, rho, h] = at;
        let t = (rho * rho + h * h).safe_sqrt();
        let dist = L::select((rho * sin + h * mu).ge(zero), r.abs(), t);
        let ok = valid
            & s.gt(s_min)
            & s.lt(s_max)
            & dist.le(L::splat(CONE_ROOT_TOL) * (vl + s.abs() + t))
            & t.gt(zero)
            & t.le(len);
        (s + s_c).or_nan(ok)
    };
    // Most lanes have at most one candidate: polish the first candidate of
    // every lane in one pass, and the second roots of lanes with two in
    // another, only if there are any.
    let both = valid[0] & valid[1];
    let first = polish(L::select(valid[0], roots[0], roots[1]), valid[0] | valid[1]);
    // The second output: a lane's first candidate where it was its second
    // root, then the polished second roots of the lanes with two.
    let mut later = first.or_nan(!valid[0]);
    if L::any(both) {
        later = L::select(both, polish(roots[1], both), later);
    }
    // Two roots polished onto one crossing count once.
    let out0 = first.or_nan(valid[0]);
    [out0, later.or_nan(!out0.eq(later))]
}

/// The scaled normal ∂x_0/∂φ_1 × ∂x_0/∂t_1 = t_1 (ω_2 - μ_1 ω_1) (up to
/// sign; length t_1 sin θ_1) of the cone of axis `axis` and cosine `mu` at
/// the point at distance `t1` from the apex in direction `w1`.
/// Over lanes of `L` (one formula, two widths).
#[inline(always)]
pub fn scaled_normal<L: Lane>(axis: V3<L>, mu: L, w1: V3<L>, t1: L) -> V3<L> {
    scale(sub(axis, scale(w1, mu)), t1)
}

super::spinning_surface!(ConePrim, |p, seg| intersect(
    p.apex, p.axis, p.mu, p.len, seg.ray.o, seg.ray.d, seg.s_min, seg.s_max
));

/// The crossing at distance `s` along `o + s d` of the cone of apex `apex`
/// (x_1), axis `axis` and cosine `mu`: ω_1* towards x_0 from the apex,
/// t_1* = |x_0 - x_1|; the cones at medium vertices, lights and surfaces
/// share it.
#[inline(always)]
pub fn crossing_lanes<L: Lane>(apex: Vec3, axis: Vec3, mu: f32, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
    let y0 = add(o, scale(d, s));
    let (w1, t1) = mis::Crossing::from_pivot(apex, y0);
    let jac = dot(scaled_normal(splat3(axis), L::splat(mu), w1, t1), d).abs();
    mis::Crossing::last_moved(y0, (w1, t1), jac, jac.gt(L::splat(CONE_MIN_SIN) * t1))
}

impl mis::Spinning for ConePrim {
    /// x_0 on the cone: ω_1* towards x_0 from the apex, t_1* = |x_0 - x_1|.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
        crossing_lanes(self.apex, self.axis, self.mu, o, d, s)
    }

    #[inline(always)]
    fn contribution<L: Lane>(&self, medium: &Medium, x: &mis::Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
        mis::moved_length_contribution(self.weight, medium, x, d, cam)
    }
}

/// The box of the cone of apex `apex` about `axis` with cosine `mu` and
/// generators of length `len`: its apex and its rim.
pub(super) fn bounds(apex: Vec3, axis: Vec3, mu: f32, len: f32) -> Aabb {
    let sin = safe_sqrt((1.0 - mu) * (1.0 + mu));
    circle_bounds(apex + axis * (len * mu), axis, len * sin).with_point(apex)
}

/// Cones with apex at every real medium vertex x_1 = `path[k]` of one photon
/// path, for merge lengths k + 1 in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<ConePrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for k in last_medium_vertices(path, coverage) {
        let x1 = &path[k];
        let axis = path[k - 1].dir;
        let mu = axis.dot(x1.dir).clamp(-1.0, 1.0);
        let len = x1.t_hat;
        let weight = x1.beta * medium.sigma_s * (inv_n / (2.0 * PI));
        if !(positive(len) && usable(weight)) {
            continue;
        }
        let Some(bbox) = clip_bounds(bounds(x1.pos, axis, mu, len), medium) else {
            continue;
        };
        out.push(ConePrim {
            apex: x1.pos,
            axis,
            mu,
            len,
            weight,
            bbox,
            key: b.key(k + 1),
        });
    }
}

/// The Jacobian of photon cones on the path `z`: |n · d| of the cone about
/// ω_2 (docs/math/cones.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z) -> L {
    let (w1, w2) = (z.dir(1), z.dir(2));
    dot(scaled_normal(w2, dot(w2, w1), w1, z.len(1)), z.d()).abs()
}
