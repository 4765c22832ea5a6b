//! Phase functions: isotropic and Henyey–Greenstein.
//!
//! Directions are *propagation* directions: `wi` is the direction the light
//! travelled before the scattering event and `wo` the one after it, so
//! forward scattering (g > 0) keeps `wo` close to `wi`.
//!
//! The HG density and its sampling are written in terms of `1 - cos θ` and
//! `1 + cos θ`, which are computed without cancellation from the two
//! directions; this keeps |g| up to 0.999 accurate in f32 (the lobe of
//! g = 0.99 is about 0.01 rad wide, where `1 - dot` would lose three digits).

use crate::Vec3;
use crate::lanes::{Lane, V3, add, length_squared, max, min, splat3, sub};
use crate::math::{INV_4PI, PI, spherical_about};

/// A phase function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Uniform over the sphere: 1/(4π).
    Isotropic,
    /// Henyey–Greenstein with mean cosine `g`, -1 < g < 1.
    HenyeyGreenstein {
        /// Mean cosine.
        g: f32,
    },
}

/// `(1 - cos θ, 1 + cos θ)` of the angle between two unit vectors, without cancellation.
#[inline]
pub fn one_minus_plus_cos(a: Vec3, b: Vec3) -> (f32, f32) {
    one_minus_plus_cos_lanes::<f32>(splat3(a), splat3(b))
}

/// [`one_minus_plus_cos`] in lanes of `L` (one formula): half the squared
/// distances, clamped to [0, 2] as `f32::clamp` does (a NaN stays NaN).
#[inline(always)]
pub fn one_minus_plus_cos_lanes<L: Lane>(a: V3<L>, b: V3<L>) -> (L, L) {
    let (zero, two, half) = (L::splat(0.0), L::splat(2.0), L::splat(0.5));
    // max(a, b) is `a > b ? a : b` and min(a, b) `a < b ? a : b`: these are
    // the selects `x < 0 ? 0 : (x > 2 ? 2 : x)` (`maxps`/`minps` in lanes).
    let clamp = |x: L| max(zero, min(two, x));
    (
        clamp(half * length_squared(sub(a, b))),
        clamp(half * length_squared(add(a, b))),
    )
}

/// The HG density for a given `1 - cos θ`, `1 + cos θ`, in lanes of `L`.
#[inline(always)]
pub fn hg_eval<L: Lane>(g: f32, omc: L, opc: L) -> L {
    // 1 + g² - 2g cos θ, written so that it never cancels:
    // (1-g)² + 2g(1-cos) for g ≥ 0, (1+g)² - 2g(1+cos) for g < 0.
    let denom = if g >= 0.0 {
        L::splat((1.0 - g) * (1.0 - g)) + L::splat(2.0 * g) * omc
    } else {
        L::splat((1.0 + g) * (1.0 + g)) - L::splat(2.0 * g) * opc
    };
    L::splat(INV_4PI * (1.0 - g * g)) / (denom * denom.safe_sqrt())
}

/// `1 - cos θ` of an HG sample for the uniform number `u` (u = 0 gives cos θ = -1,
/// u = 1 gives cos θ = 1), in a form with no cancellation and no division by g.
#[inline]
fn hg_one_minus_cos(g: f32, u: f32) -> f32 {
    let q = 1.0 - g + 2.0 * g * u;
    let s = (1.0 - g * g) / q;
    ((1.0 - g) * (1.0 - u) * (s + 1.0 - g) / q).clamp(0.0, 2.0)
}

/// The HG cumulative distribution of cos θ, for tests: P(cos ≤ mu).
pub fn hg_cdf(g: f64, mu: f64) -> f64 {
    if g.abs() < 1e-9 {
        return 0.5 * (mu + 1.0);
    }
    (1.0 - g * g) / (2.0 * g) * (1.0 / libm::sqrt(1.0 + g * g - 2.0 * g * mu) - 1.0 / (1.0 + g))
}

impl Phase {
    /// The phase function value for propagation directions `wi` → `wo` (unit vectors).
    #[inline]
    pub fn eval(&self, wi: Vec3, wo: Vec3) -> f32 {
        self.eval_lanes::<f32>(splat3(wi), splat3(wo))
    }

    /// [`Phase::eval`] in lanes of `L` (the packet MIS weights' form; one
    /// formula: [`one_minus_plus_cos_lanes`], then [`hg_eval`]).
    #[inline(always)]
    pub fn eval_lanes<L: Lane>(&self, wi: V3<L>, wo: V3<L>) -> L {
        match *self {
            Phase::Isotropic => L::splat(INV_4PI),
            Phase::HenyeyGreenstein { g } => {
                let (omc, opc) = one_minus_plus_cos_lanes(wi, wo);
                hg_eval(g, omc, opc)
            }
        }
    }

    /// The phase function value for a given cosine.
    #[inline]
    pub fn eval_cos(&self, cos: f32) -> f32 {
        match *self {
            Phase::Isotropic => INV_4PI,
            Phase::HenyeyGreenstein { g } => {
                let c = cos.clamp(-1.0, 1.0);
                hg_eval(g, 1.0 - c, 1.0 + c)
            }
        }
    }

    /// Samples an outgoing propagation direction for incoming `wi`. The pdf
    /// (solid angle) equals [`Phase::eval`], so the sample weight is exactly 1.
    #[inline]
    pub fn sample(&self, wi: Vec3, u: [f32; 2]) -> Vec3 {
        let (omc, opc) = match *self {
            Phase::Isotropic => {
                let omc = 2.0 * (1.0 - u[0]);
                (omc, 2.0 - omc)
            }
            Phase::HenyeyGreenstein { g } => {
                // 1 + cos θ(g, u) = 1 - cos θ(-g, 1-u): the mirrored lobe.
                (hg_one_minus_cos(g, u[0]), hg_one_minus_cos(-g, 1.0 - u[0]))
            }
        };
        spherical_about(wi, omc, opc, 2.0 * PI * u[1])
    }

    /// Mean cosine (0 for isotropic).
    pub fn g(&self) -> f32 {
        match *self {
            Phase::Isotropic => 0.0,
            Phase::HenyeyGreenstein { g } => g,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    const GS: [f32; 9] = [-0.99, -0.9, -0.5, -0.1, 0.0, 0.1, 0.5, 0.9, 0.99];

    /// 2π ∫ p(θ) sin θ dθ over [0, π] by composite Simpson in θ, where the
    /// g = ±0.99 lobes (about 0.01 rad wide) are resolved by 2·10⁵ intervals.
    fn integral(phase: Phase) -> f64 {
        let n = 200_000;
        let h = core::f64::consts::PI / n as f64;
        let f = |theta: f64| {
            let (s, c) = (theta.sin(), theta.cos());
            // Evaluate through directions so that the direction-based path is the one tested.
            let wi = Vec3::Z;
            let wo = Vec3::new(s as f32, 0.0, c as f32);
            phase.eval(wi, wo) as f64 * s
        };
        let mut acc = f(0.0) + f(core::f64::consts::PI);
        for i in 1..n {
            acc += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        2.0 * core::f64::consts::PI * acc * h / 3.0
    }

    #[test]
    fn hg_is_normalized() {
        for g in GS {
            let phase = Phase::HenyeyGreenstein { g };
            let i = integral(phase);
            assert!((i - 1.0).abs() < 2e-4, "g = {g}: ∫p dω = {i}");
        }
        assert!((integral(Phase::Isotropic) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn hg_eval_cos_matches_eval() {
        for g in GS {
            let phase = Phase::HenyeyGreenstein { g };
            for k in 0..=20 {
                let theta = k as f32 * PI / 20.0;
                let wo = Vec3::new(theta.sin(), 0.0, theta.cos());
                let (a, b) = (phase.eval(Vec3::Z, wo), phase.eval_cos(theta.cos()));
                assert!((a - b).abs() <= 1e-3 * a.max(b), "g = {g}, θ = {theta}: {a} vs {b}");
            }
        }
    }

    /// Kolmogorov–Smirnov test of sampled cos θ against the exact HG CDF.
    /// The 0.1% critical value of D·√n is 1.95; 1.95 is used for each g.
    #[test]
    fn hg_sampling_matches_cdf() {
        let n = 20_000;
        for (k, g) in GS.iter().copied().enumerate() {
            let seed = 1000 + k as u64;
            let mut rng = Rng::new(seed, 7);
            let phase = Phase::HenyeyGreenstein { g };
            let wi = Vec3::new(0.3, -0.5, 0.81).normalize();
            let mut mus: alloc::vec::Vec<f64> = (0..n)
                .map(|_| {
                    let wo = phase.sample(wi, rng.uniform2());
                    assert!(wo.is_finite() && (wo.length() - 1.0).abs() < 1e-5, "g = {g}: {wo}");
                    wi.dot(wo) as f64
                })
                .collect();
            mus.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let mut d: f64 = 0.0;
            for (i, &mu) in mus.iter().enumerate() {
                let f = hg_cdf(g as f64, mu.clamp(-1.0, 1.0));
                d = d
                    .max((f - i as f64 / n as f64).abs())
                    .max((f - (i + 1) as f64 / n as f64).abs());
            }
            let stat = d * (n as f64).sqrt();
            assert!(stat < 1.95, "seed {seed}, g = {g}: KS statistic {stat}");
        }
    }

    /// The azimuth must be uniform too: the mean of the sampled direction is g·wi.
    #[test]
    fn hg_sample_mean_is_g_times_axis() {
        for (k, g) in GS.iter().copied().enumerate() {
            let seed = 2000 + k as u64;
            let mut rng = Rng::new(seed, 3);
            let phase = Phase::HenyeyGreenstein { g };
            let wi = Vec3::new(-0.2, 0.9, 0.1).normalize();
            let n = 40_000;
            let mut m = glam::DVec3::ZERO;
            for _ in 0..n {
                m += phase.sample(wi, rng.uniform2()).as_dvec3();
            }
            m /= n as f64;
            let err = (m - wi.as_dvec3() * g as f64).length();
            // Each component has variance ≤ 1/n: 5/√n bounds the error vector.
            assert!(
                err < 5.0 / (n as f64).sqrt(),
                "seed {seed}, g = {g}: mean {m}, error {err}"
            );
        }
    }

    #[test]
    fn hg_extreme_g_stays_finite() {
        for g in [-0.999, -0.99, 0.99, 0.999] {
            let phase = Phase::HenyeyGreenstein { g };
            for k in 0..=1000 {
                let c = -1.0 + 2.0 * k as f32 / 1000.0;
                let v = phase.eval_cos(c);
                assert!(v.is_finite() && v >= 0.0, "g = {g}, cos = {c}: {v}");
            }
            for u in [0.0, 1e-7, 0.5, 1.0 - 1e-7, 0.999_999_9] {
                let wo = phase.sample(Vec3::X, [u, 0.3]);
                assert!(wo.is_finite(), "g = {g}, u = {u}");
                assert!(phase.eval(Vec3::X, wo).is_finite());
            }
        }
    }
}
