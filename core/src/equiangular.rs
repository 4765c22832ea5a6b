//! Equiangular distance sampling along a ray towards a point (Kulla and
//! Fajardo, "Importance Sampling Techniques for Path Tracing in Participating
//! Media", EGSR 2012).
//!
//! Single scattering from a point light at `c` along a ray `o + t d` carries
//! the factor `1 / r(t)²`, `r² = D² + (t - Δ)²`, where `Δ = (c - o)·d` is the
//! foot of the perpendicular from the light and `D` its length. With
//! `t - Δ = D tan θ`, `dt / r² = dθ / D`: sampling θ uniformly between the
//! angles of the segment's ends cancels the peak, and
//!
//!   pdf(t) = D / ((θ_b - θ_a) (D² + (t - Δ)²)).
//!
//! Free-flight sampling instead follows the transmittance and has no idea
//! where the light is: its estimate of the same integral has infinite
//! variance when the light is close to the ray (the `1/r²` peak, ∫ dt / r⁴
//! ∝ 1/D³). The path tracer uses both and weights them by MIS; see
//! `docs/math/equiangular.md`.
//!
//! Singular cases. A light on the ray's line has `D = 0`, where the density
//! degenerates to a point mass at `Δ`. `D` is floored at
//! [`MIN_REL_DISTANCE`] times the light's distance from the ray origin (or
//! [`MIN_DISTANCE`]); the floored density is still a density on the segment,
//! the same one in [`Equiangular::sample`] and [`Equiangular::pdf`], so the
//! estimate stays unbiased wherever the integral is finite (with the light on
//! the segment itself the true radiance is infinite). θ is sampled with
//! `atan2`, so segments of infinite length (unbounded fog with nothing
//! behind) have θ_b = π/2, and every sample is clamped into the segment
//! against the rounding of `tan` near ±π/2.

use crate::Vec3;
use crate::geometry::Ray;
use crate::math::{atan2, max_abs, tan};

/// The perpendicular distance is floored at this fraction of the light's
/// distance from the ray origin (its largest coordinate difference).
pub const MIN_REL_DISTANCE: f32 = 1.0e-6;
/// The floor of the perpendicular distance where the light sits at the ray
/// origin.
pub const MIN_DISTANCE: f32 = 1.0e-12;

/// The largest f32 below π/2.
const HALF_PI_BELOW: f32 = 1.570_796_2;

/// Equiangular sampling of `[t0, t1]` along a ray towards a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equiangular {
    /// Foot of the perpendicular from the point, along the ray.
    delta: f32,
    /// Perpendicular distance (floored).
    dist: f32,
    /// Angles of the segment's ends.
    theta_a: f32,
    theta_b: f32,
    t0: f32,
    t1: f32,
}

impl Equiangular {
    /// The sampler of `[t0, t1]` (`t1` may be infinite) along `ray` (unit
    /// direction) towards `c`; `None` for an empty or invalid segment.
    #[inline]
    pub fn new(ray: &Ray, t0: f32, t1: f32, c: Vec3) -> Option<Self> {
        if !(t1 > t0) || !t0.is_finite() {
            return None;
        }
        let v = c - ray.o;
        let delta = v.dot(ray.d);
        // |v - Δ d| rather than sqrt(|v|² - Δ²): no cancellation when the
        // light lies close to the ray's line; in units of the largest
        // coordinate, so that squares neither overflow nor underflow.
        let scale = max_abs(v);
        let perp = if scale > 0.0 {
            let (vs, ds) = (v / scale, delta / scale);
            scale * (vs - ray.d * ds).length()
        } else {
            0.0
        };
        let dist = perp.max((MIN_REL_DISTANCE * scale).max(MIN_DISTANCE));
        if !dist.is_finite() || !delta.is_finite() {
            return None;
        }
        let theta_a = atan2(t0 - delta, dist);
        let theta_b = if t1.is_finite() {
            atan2(t1 - delta, dist)
        } else {
            core::f32::consts::FRAC_PI_2
        };
        (theta_b > theta_a).then_some(Equiangular {
            delta,
            dist,
            theta_a,
            theta_b,
            t0,
            t1,
        })
    }

    /// A distance in `[t0, t1]` from a uniform number, and its pdf.
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32) {
        // f32's π/2 lies above π/2, where tan turns negative: keep θ inside.
        let theta = (self.theta_a + u * (self.theta_b - self.theta_a)).clamp(-HALF_PI_BELOW, HALF_PI_BELOW);
        let t = (self.delta + self.dist * tan(theta)).clamp(self.t0, self.t1.min(f32::MAX));
        (t, self.pdf(t))
    }

    /// The density of [`Equiangular::sample`] at `t` (0 outside the segment).
    #[inline]
    pub fn pdf(&self, t: f32) -> f32 {
        if !(t >= self.t0 && t <= self.t1) {
            return 0.0;
        }
        let s = t - self.delta;
        let p = self.dist / ((self.theta_b - self.theta_a) * (self.dist * self.dist + s * s));
        if p.is_finite() { p } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray() -> Ray {
        Ray::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0))
    }

    /// The pdf integrates to 1 over the segment (midpoint rule in θ-space
    /// would be circular; plain midpoint rule in t), and samples land in it.
    #[test]
    fn pdf_integrates_to_one() {
        for (c, t0, t1) in [
            (Vec3::new(0.5, 0.3, 0.0), 0.0, 2.0),
            (Vec3::new(-1.0, 0.01, 0.0), 0.0, 3.0),
            (Vec3::new(5.0, 2.0, 1.0), 0.5, 1.0),
            (Vec3::new(1.0, 1e-3, 0.0), 0.0, 2.0),
        ] {
            let e = Equiangular::new(&ray(), t0, t1, c).unwrap();
            let n = 400_000;
            let h = (t1 - t0) as f64 / n as f64;
            let sum: f64 = (0..n)
                .map(|i| e.pdf(t0 + ((i as f64 + 0.5) * h) as f32) as f64 * h)
                .sum();
            assert!((sum - 1.0).abs() < 2e-3, "c {c:?} [{t0}, {t1}]: ∫pdf = {sum}");
            for k in 0..100 {
                let (t, p) = e.sample((k as f32 + 0.5) / 100.0);
                assert!(t >= t0 && t <= t1 && p > 0.0 && p.is_finite(), "{t} {p}");
            }
        }
    }

    /// The sample's CDF is the uniform number: θ(t) is linear in u.
    #[test]
    fn samples_follow_the_pdf() {
        let c = Vec3::new(0.7, 0.2, 0.1);
        let e = Equiangular::new(&ray(), 0.0, 2.0, c).unwrap();
        for k in 1..10 {
            let u = k as f32 / 10.0;
            let (t, _) = e.sample(u);
            let n = 20_000;
            let h = t as f64 / n as f64;
            let cdf: f64 = (0..n).map(|i| e.pdf(((i as f64 + 0.5) * h) as f32) as f64 * h).sum();
            assert!((cdf - u as f64).abs() < 1e-3, "u {u}: CDF(t) = {cdf}");
        }
    }

    /// The light on the ray, behind the origin, at the origin, and an
    /// infinite segment: finite samples and pdfs inside the segment.
    #[test]
    fn singular_placements_stay_finite() {
        let cases = [
            (Vec3::new(1.0, 0.0, 0.0), 0.0, 2.0),
            (Vec3::new(-1.0, 0.0, 0.0), 0.0, 2.0),
            (Vec3::ZERO, 0.0, 2.0),
            (Vec3::new(0.0, 1.0, 0.0), 0.0, f32::INFINITY),
            (Vec3::new(1.0, 0.0, 0.0), 0.0, f32::INFINITY),
            (Vec3::new(1e30, 1e30, 0.0), 0.0, 1e30),
            (Vec3::new(1e-30, 0.0, 0.0), 0.0, 1e-20),
        ];
        for (c, t0, t1) in cases {
            let Some(e) = Equiangular::new(&ray(), t0, t1, c) else {
                panic!("no sampler for {c:?} [{t0}, {t1}]");
            };
            for k in 0..=64 {
                let (t, p) = e.sample(k as f32 / 64.0);
                assert!(t.is_finite() && t >= t0 && t <= t1, "{c:?}: t = {t}");
                assert!(p.is_finite() && p >= 0.0, "{c:?}: pdf {p} at {t}");
            }
        }
        assert!(Equiangular::new(&ray(), 1.0, 1.0, Vec3::ONE).is_none());
        assert!(Equiangular::new(&ray(), f32::NAN, 1.0, Vec3::ONE).is_none());
    }
}
