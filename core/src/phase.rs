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
use crate::math::{INV_4PI, PI, safe_sqrt, spherical_about};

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
    let omc = 0.5 * (a - b).length_squared();
    let opc = 0.5 * (a + b).length_squared();
    (omc.clamp(0.0, 2.0), opc.clamp(0.0, 2.0))
}

/// The HG density for a given `1 - cos θ`, `1 + cos θ`.
#[inline]
pub fn hg_eval(g: f32, omc: f32, opc: f32) -> f32 {
    // 1 + g² - 2g cos θ, written so that it never cancels:
    // (1-g)² + 2g(1-cos) for g ≥ 0, (1+g)² - 2g(1+cos) for g < 0.
    let denom = if g >= 0.0 {
        (1.0 - g) * (1.0 - g) + 2.0 * g * omc
    } else {
        (1.0 + g) * (1.0 + g) - 2.0 * g * opc
    };
    INV_4PI * (1.0 - g * g) / (denom * safe_sqrt(denom))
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
        match *self {
            Phase::Isotropic => INV_4PI,
            Phase::HenyeyGreenstein { g } => {
                let (omc, opc) = one_minus_plus_cos(wi, wo);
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
