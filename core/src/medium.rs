//! Homogeneous participating media, optionally confined to a box.
//!
//! Coefficients are per channel. Free-flight distances are sampled with a
//! single-channel exponential whose channel is chosen in proportion to the
//! current path throughput; the sample weight divides by the mixture pdf
//! Σ_c q_c σ_t,c e^{-σ_t,c t}, so chromatic media are rendered without bias
//! (the "hero channel" with the one-sample MIS / mixture density).

use crate::geometry::{Aabb, Ray};
use crate::math::{exp_neg, ln_1p};
use crate::phase::Phase;
use crate::{Rgb, Vec3};

/// A homogeneous medium.
#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// Scattering coefficient per unit length.
    pub sigma_s: Rgb,
    /// Absorption coefficient per unit length.
    pub sigma_a: Rgb,
    /// Extinction `sigma_s + sigma_a`.
    pub sigma_t: Rgb,
    /// Phase function.
    pub phase: Phase,
    /// The medium fills this box only (an index-matched boundary); `None`: all space.
    pub bounds: Option<Aabb>,
}

/// The outcome of a free-flight sample along a ray segment.
#[derive(Clone, Copy, Debug)]
pub enum FreeFlight {
    /// A real scattering event at distance `t`; `weight` = σ_s T(t) / pdf(t) per channel.
    Scatter {
        /// Distance along the ray.
        t: f32,
        /// Throughput multiplier.
        weight: Rgb,
    },
    /// The sample passed the end of the segment; `weight` = T(L) / P(pass).
    Pass {
        /// Throughput multiplier.
        weight: Rgb,
    },
}

impl Medium {
    /// A medium from its coefficients.
    pub fn new(sigma_s: Rgb, sigma_a: Rgb, phase: Phase, bounds: Option<Aabb>) -> Self {
        Medium {
            sigma_s,
            sigma_a,
            sigma_t: sigma_s + sigma_a,
            phase,
            bounds,
        }
    }

    /// The part `[t0, t1]` of `[0, tmax]` along `ray` that lies in the medium.
    #[inline]
    pub fn interval(&self, ray: &Ray, tmax: f32) -> Option<(f32, f32)> {
        if self.sigma_t.max_element() <= 0.0 {
            return None;
        }
        match &self.bounds {
            None => Some((0.0, tmax)),
            Some(b) => b.clip(ray, 0.0, tmax).filter(|(t0, t1)| t1 > t0),
        }
    }

    /// Transmittance along `ray` over `[0, dist]`.
    #[inline]
    pub fn transmittance(&self, ray: &Ray, dist: f32) -> Rgb {
        match self.interval(ray, dist) {
            Some((t0, t1)) => exp_neg(self.sigma_t * (t1 - t0)),
            None => Rgb::ONE,
        }
    }

    /// Samples a free flight along `ray` up to `tmax` (the next surface).
    /// `beta` is the current throughput (it picks the sampling channel);
    /// `u_channel`, `u_dist` are uniform numbers.
    #[inline]
    pub fn sample_free_flight(&self, ray: &Ray, tmax: f32, beta: Rgb, u_channel: f32, u_dist: f32) -> FreeFlight {
        let Some((t0, t1)) = self.interval(ray, tmax) else {
            return FreeFlight::Pass { weight: Rgb::ONE };
        };
        let q = channel_probs(beta);
        let c = if u_channel < q.x {
            0
        } else if u_channel < q.x + q.y {
            1
        } else {
            2
        };
        let st = self.sigma_t[c];
        // -ln(1 - u) / σ_t, through ln_1p for accuracy at small u.
        let s = if st > 0.0 { -ln_1p(-u_dist) / st } else { f32::INFINITY };
        if t0 + s < t1 {
            let tr = exp_neg(self.sigma_t * s);
            let pdf = (q * self.sigma_t * tr).element_sum();
            let weight = if pdf > 0.0 && pdf.is_finite() {
                self.sigma_s * tr / pdf
            } else {
                Rgb::ZERO
            };
            FreeFlight::Scatter { t: t0 + s, weight }
        } else {
            let tr = exp_neg(self.sigma_t * (t1 - t0));
            let p = (q * tr).element_sum();
            let weight = if p > 0.0 { tr / p } else { Rgb::ZERO };
            FreeFlight::Pass { weight }
        }
    }

    /// `exp(-σ_t len)` per channel (one exponential in a gray medium).
    #[inline]
    pub fn transmittance_along(&self, len: f32) -> Rgb {
        if self.is_gray() {
            Rgb::splat(crate::math::exp(-self.sigma_t.x * len))
        } else {
            exp_neg(self.sigma_t * len)
        }
    }

    /// Whether σ_t is the same in every channel (then survival and free-flight
    /// weights need no per-channel correction).
    #[inline]
    pub fn is_gray(&self) -> bool {
        self.sigma_t.x == self.sigma_t.y && self.sigma_t.y == self.sigma_t.z
    }

    /// A free-flight distance for photon tracing, from the mixture of the three
    /// channels' exponentials with equal weights (pdf [`Medium::distance_pdf`]).
    /// Infinite where the chosen channel has σ_t = 0.
    #[inline]
    pub fn sample_distance(&self, u_channel: f32, u_dist: f32) -> f32 {
        let c = ((u_channel * 3.0) as usize).min(2);
        let st = self.sigma_t[c];
        if st > 0.0 { -ln_1p(-u_dist) / st } else { f32::INFINITY }
    }

    /// The density of [`Medium::sample_distance`]: (1/3) Σ_c σ_t,c e^{-σ_t,c s}.
    #[inline]
    pub fn distance_pdf(&self, s: f32) -> f32 {
        if self.is_gray() {
            let st = self.sigma_t.x;
            return st * crate::math::exp(-st * s);
        }
        (self.sigma_t * exp_neg(self.sigma_t * s)).element_sum() / 3.0
    }

    /// `ln` of [`Medium::distance_pdf`], without underflow for large `σ_t s`
    /// (a log-sum-exp over the channels); `-inf` where a channel mix has σ_t = 0 everywhere.
    #[inline]
    pub fn ln_distance_pdf(&self, s: f32) -> f32 {
        use crate::math::{exp, ln};
        let term = |st: f32| if st > 0.0 { ln(st) - st * s } else { f32::NEG_INFINITY };
        if self.is_gray() {
            return term(self.sigma_t.x);
        }
        let t = [term(self.sigma_t.x), term(self.sigma_t.y), term(self.sigma_t.z)];
        let top = t[0].max(t[1]).max(t[2]);
        if top == f32::NEG_INFINITY {
            return top;
        }
        top + ln((exp(t[0] - top) + exp(t[1] - top) + exp(t[2] - top)) / 3.0)
    }

    /// `T(s) / pdf(s)` per channel for a sampled distance `s` (the tracer weight
    /// of a sampled segment); `1/σ_t` in a gray medium. Zero where the pdf underflows.
    #[inline]
    pub fn distance_weight(&self, s: f32) -> Rgb {
        if self.is_gray() {
            return Rgb::splat(1.0 / self.sigma_t.x);
        }
        let pdf = self.distance_pdf(s);
        if pdf > 0.0 {
            exp_neg(self.sigma_t * s) / pdf
        } else {
            Rgb::ZERO
        }
    }

    /// `T(s) / P(sample > s)` per channel: the correction that turns the
    /// survival indicator `1[s < sampled distance]` into the transmittance of
    /// each channel. Exactly 1 in a gray medium.
    #[inline]
    pub fn survival_weight(&self, s: f32) -> Rgb {
        if self.is_gray() {
            return Rgb::ONE;
        }
        let t = exp_neg(self.sigma_t * s);
        let p = t.element_sum() / 3.0;
        if p > 0.0 { t / p } else { Rgb::ZERO }
    }

    /// Whether a point lies in the medium (always, when unbounded).
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        self.bounds.as_ref().is_none_or(|b| b.contains(p))
    }

    /// The interval `[t0, t1]` of the whole line `o + t d`, t ≥ 0, inside the medium box.
    #[inline]
    pub fn line_interval(&self, ray: &Ray) -> Option<(f32, f32)> {
        match &self.bounds {
            None => Some((0.0, f32::INFINITY)),
            Some(b) => b.clip(ray, 0.0, f32::INFINITY),
        }
    }

    /// Single-scattering albedo per channel (0 where σ_t = 0).
    pub fn albedo(&self) -> Rgb {
        Rgb::select(self.sigma_t.cmpgt(Vec3::ZERO), self.sigma_s / self.sigma_t, Rgb::ZERO)
    }
}

/// Channel probabilities proportional to the throughput (uniform if it is zero or invalid).
#[inline]
fn channel_probs(beta: Rgb) -> Rgb {
    let b = beta.max(Rgb::ZERO);
    let s = b.element_sum();
    if s > 0.0 && s.is_finite() {
        b / s
    } else {
        Rgb::splat(1.0 / 3.0)
    }
}
