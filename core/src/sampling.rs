//! Sampling routines shared by the integrators.

use crate::Vec3;
use crate::math::{INV_PI, PI, orthonormal_basis, safe_sqrt, sin_cos};
use alloc::vec::Vec;

/// Cosine-weighted direction about the unit normal `n`; pdf `cos θ / π`.
#[inline]
pub fn cosine_hemisphere(n: Vec3, u: [f32; 2]) -> Vec3 {
    let r = safe_sqrt(u[0]);
    let (s, c) = sin_cos(2.0 * PI * u[1]);
    let z = safe_sqrt(1.0 - u[0]);
    let (e1, e2) = orthonormal_basis(n);
    (e1 * (r * c) + e2 * (r * s) + n * z).normalize()
}

/// The pdf of [`cosine_hemisphere`] for `cos θ`.
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * INV_PI
}

/// Uniform direction on the unit sphere; pdf `1 / (4π)`.
#[inline]
pub fn uniform_sphere(u: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = safe_sqrt(1.0 - z * z);
    let (s, c) = sin_cos(2.0 * PI * u[1]);
    Vec3::new(r * c, r * s, z)
}

/// Uniform direction in the cone of directions within θ_max of `axis`, given
/// `1 - cos θ_max` (passed directly so that tiny cones stay accurate);
/// pdf `1 / (2π (1 - cos θ_max))`.
#[inline]
pub fn uniform_cone(axis: Vec3, one_minus_cos_max: f32, u: [f32; 2]) -> Vec3 {
    let omc = u[0] * one_minus_cos_max;
    crate::math::spherical_about(axis, omc, 2.0 - omc, 2.0 * PI * u[1])
}

/// Uniform point in a triangle as barycentrics `(b1, b2)` (the weights of the
/// second and third vertex), by the square-root parameterization.
#[inline]
pub fn uniform_triangle(u: [f32; 2]) -> (f32, f32) {
    let su = safe_sqrt(u[0]);
    (su * (1.0 - u[1]), su * u[1])
}

/// Power heuristic (β = 2) weight of a strategy with pdf `a` against one with
/// pdf `b`; the two weights of a pair sum to 1, infinite pdfs included.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    // Squares of pdfs below 1e18 cannot overflow: the direct form. Larger
    // ones (equiangular samples next to a light, free flights in σ_t = 1e6
    // fog) go through the ratio of the smaller pdf to the larger.
    const DIRECT: f32 = 1.0e18;
    if a < DIRECT && b < DIRECT {
        let (a2, b2) = (a * a, b * b);
        return if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 };
    }
    if a.is_nan() || b.is_nan() {
        0.0
    } else if a.is_infinite() || b.is_infinite() {
        match (a.is_infinite(), b.is_infinite()) {
            (true, true) => 0.5,
            (true, false) => 1.0,
            _ => 0.0,
        }
    } else if a >= b {
        let r = b / a;
        1.0 / (1.0 + r * r)
    } else {
        let r = a / b;
        let r2 = r * r;
        r2 / (1.0 + r2)
    }
}

/// A discrete distribution over `n` items with the given non-negative weights.
#[derive(Clone, Debug)]
pub struct Discrete {
    cdf: Vec<f32>,
    total: f32,
}

impl Discrete {
    /// Builds the distribution. Non-finite or negative weights count as zero;
    /// if every weight is zero the distribution is uniform.
    pub fn new(weights: &[f32]) -> Self {
        let clean = |w: f32| if w.is_finite() && w > 0.0 { w } else { 0.0 };
        let mut total: f32 = weights.iter().map(|&w| clean(w)).sum();
        let uniform = total <= 0.0;
        if uniform {
            total = weights.len() as f32;
        }
        let mut acc = 0.0;
        let cdf = weights
            .iter()
            .map(|&w| {
                acc += if uniform { 1.0 } else { clean(w) };
                acc / total
            })
            .collect();
        let mut d = Discrete { cdf, total };
        if let Some(last) = d.cdf.last_mut() {
            *last = 1.0;
        }
        d.total = total;
        d
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.cdf.len()
    }

    /// Whether there are no items.
    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }

    /// The probability of item `i`.
    pub fn prob(&self, i: usize) -> f32 {
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        self.cdf[i] - lo
    }

    /// Picks an item for `u` in [0, 1); returns it with its probability.
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        match self.cdf.len() {
            0 => return None,
            // One item (one light, a one-shape area light): the search's
            // answer, without it.
            1 => return Some((0, self.cdf[0])),
            _ => {}
        }
        let i = self.cdf.partition_point(|&c| c <= u).min(self.cdf.len() - 1);
        // Skip zero-probability items that share a CDF value.
        let p = self.prob(i);
        if p > 0.0 { Some((i, p)) } else { None }
    }

    /// The sum of the (clean) weights.
    pub fn total(&self) -> f32 {
        self.total
    }
}

#[cfg(test)]
mod tests {
    use super::{Discrete, power_heuristic};

    /// One item, of any weight (zero included: uniform), is picked with
    /// probability 1 for every u, as by the search over two or more.
    #[test]
    fn one_item_is_always_picked() {
        for w in [1.0f32, 7.5, 0.0, f32::NAN] {
            let d = Discrete::new(&[w]);
            for u in [0.0f32, 0.3, 0.999_999_94, 1.0] {
                assert_eq!(d.sample(u), Some((0, 1.0)), "weight {w}, u {u}");
            }
        }
        let d = Discrete::new(&[1.0, 3.0]);
        assert_eq!(d.sample(0.1), Some((0, 0.25)));
        assert_eq!(d.sample(0.5), Some((1, 0.75)));
    }

    /// The two weights of a pair sum to 1 (within rounding) for pdfs whose
    /// squares overflow f32 as for ordinary ones, and a NaN weighs 0.
    #[test]
    fn power_heuristic_pairs_sum_to_one() {
        for (a, b) in [
            (0.5f32, 2.0f32),
            (1.0, 1.0),
            (1e20, 1.0),
            (1e30, 1e30),
            (3e38, 1e-3),
            (f32::INFINITY, 1.0),
            (f32::INFINITY, f32::INFINITY),
            (0.0, 1e25),
        ] {
            let s = power_heuristic(a, b) + power_heuristic(b, a);
            assert!((s - 1.0).abs() < 1e-6, "({a}, {b}): weights sum to {s}");
        }
        assert!((power_heuristic(1e20, 1e19) - 100.0 / 101.0).abs() < 1e-6);
        assert_eq!(power_heuristic(f32::NAN, 1.0), 0.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }
}
