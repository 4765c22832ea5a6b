//! Homogeneous participating media, optionally confined to a box.
//!
//! Coefficients are per channel. Free-flight distances are sampled with a
//! single-channel exponential whose channel is chosen in proportion to the
//! current path throughput; the sample weight divides by the mixture pdf
//! Σ_c q_c σ_t,c e^{-σ_t,c t}, so chromatic media are rendered without bias
//! (the "hero channel" with the one-sample MIS / mixture density).

use crate::geometry::{Aabb, Ray};
use crate::lanes::{Lane, V3};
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

/// A scattering event forced inside a ray's medium interval
/// ([`Medium::sample_forced_scatter`]).
#[derive(Clone, Copy, Debug)]
pub struct ForcedFlight {
    /// Distance along the ray.
    pub t: f32,
    /// Throughput multiplier of the scattering branch: σ_s T(t) / pdf(t).
    pub weight: Rgb,
    /// Transmittance of the whole interval: the weight of the branch that
    /// passes through.
    pub pass: Rgb,
    /// The density of `t` ([`Medium::flight_pdf`] with `forced`).
    pub pdf: f32,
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
        /// The density of `t` (the channel mixture's; [`Medium::flight_pdf`]).
        pdf: f32,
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

    /// Samples a free flight over a ray's medium part `part` = `[t0, t1]`
    /// ([`Medium::interval`] up to the next surface). `beta` is the current
    /// throughput (it picks the sampling channel); `u_channel`, `u_dist`
    /// are uniform numbers.
    #[inline]
    pub fn sample_free_flight(&self, part: (f32, f32), beta: Rgb, u_channel: f32, u_dist: f32) -> FreeFlight {
        let (t0, t1) = part;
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
            let pdf = self.mixture_pdf(q, tr, t1 - t0, false);
            let weight = if pdf > 0.0 && pdf.is_finite() {
                self.sigma_s * tr / pdf
            } else {
                Rgb::ZERO
            };
            FreeFlight::Scatter { t: t0 + s, weight, pdf }
        } else {
            let tr = exp_neg(self.sigma_t * (t1 - t0));
            let p = (q * tr).element_sum();
            let weight = if p > 0.0 { tr / p } else { Rgb::ZERO };
            FreeFlight::Pass { weight }
        }
    }

    /// A scattering distance forced into a ray's medium part `part` =
    /// `[t0, t1)` ([`Medium::interval`]), or `None` where the part is
    /// infinite and nothing scatters. Distances follow the mixture (channel
    /// `c` with probability ∝ `beta`) of each channel's exponential
    /// truncated to the interval (uniform for a channel with σ_t = 0 over a
    /// finite interval); `weight` = σ_s T(s) / pdf(s), and `pass` =
    /// T(t1 - t0) is the transmittance of the whole interval, the weight of
    /// the branch that does not scatter. A path tracer that scores the pass
    /// branch deterministically wherever it ends the path (path classes
    /// without surface vertices) wastes no sample on flights that leave thin
    /// media: at σ_t L = 1e-6 free-flight sampling scatters once in a
    /// million tries, this every time.
    #[inline]
    pub fn sample_forced_scatter(
        &self,
        part: (f32, f32),
        beta: Rgb,
        u_channel: f32,
        u_dist: f32,
    ) -> Option<ForcedFlight> {
        let (t0, t1) = part;
        let len = t1 - t0;
        let q = channel_probs(beta);
        let c = if u_channel < q.x {
            0
        } else if u_channel < q.x + q.y {
            1
        } else {
            2
        };
        let st = self.sigma_t[c];
        let pc = scatter_probability(st, len);
        let s = if st > 0.0 && pc > 0.0 {
            // Inverse of the truncated CDF (1 - e^{-σ s}) / P.
            -ln_1p(-u_dist * pc) / st
        } else if len.is_finite() {
            u_dist * len
        } else {
            return None;
        };
        let s = s.min(len);
        let tr = exp_neg(self.sigma_t * s);
        let pdf = self.mixture_pdf(q, tr, len, true);
        let weight = if pdf > 0.0 && pdf.is_finite() {
            self.sigma_s * tr / pdf
        } else {
            Rgb::ZERO
        };
        let pass = if len.is_finite() {
            exp_neg(self.sigma_t * len)
        } else {
            Rgb::ZERO
        };
        Some(ForcedFlight {
            t: t0 + s,
            weight,
            pass,
            pdf,
        })
    }

    /// The density at distance `t` of the scattering distance that
    /// [`Medium::sample_free_flight`] (`forced` false) or
    /// [`Medium::sample_forced_scatter`] (`forced` true) draws over the
    /// medium part `[t0, t1]` with throughput `beta`; 0 outside the part.
    /// What MIS against another distance sampler (equiangular sampling)
    /// needs.
    #[inline]
    pub fn flight_pdf(&self, t0: f32, t1: f32, beta: Rgb, forced: bool, t: f32) -> f32 {
        if !(t >= t0 && t <= t1) {
            return 0.0;
        }
        let pdf = self.mixture_pdf(channel_probs(beta), exp_neg(self.sigma_t * (t - t0)), t1 - t0, forced);
        if pdf.is_finite() { pdf } else { 0.0 }
    }

    /// The density of the flight samplers at an offset whose transmittance
    /// is `tr` per channel, for channel probabilities `q` over a part of
    /// length `len`: the mixture of the channels' exponentials (free flight)
    /// or of the exponentials truncated to `len` (forced; uniform for a
    /// channel with σ_t = 0 over a finite part).
    #[inline]
    fn mixture_pdf(&self, q: Rgb, tr: Rgb, len: f32, forced: bool) -> f32 {
        if !forced {
            return (q * self.sigma_t * tr).element_sum();
        }
        let mut pdf = 0.0;
        for k in 0..3 {
            let sk = self.sigma_t[k];
            let pk = scatter_probability(sk, len);
            pdf += q[k]
                * if sk > 0.0 && pk > 0.0 {
                    sk * tr[k] / pk
                } else if len.is_finite() {
                    1.0 / len
                } else {
                    0.0
                };
        }
        pdf
    }

    /// `exp(-σ_t len)` per channel (one exponential in a gray medium), by
    /// the scalar [`crate::math::exp`] (the C library's): for scalar code
    /// that no lane kernel has to match bit for bit (the planes shade lane
    /// by lane in both paths); [`Medium::transmittance_along_lanes`], by
    /// [`crate::math::exp_lanes`], agrees with it to about 1 ulp.
    #[inline]
    pub fn transmittance_along(&self, len: f32) -> Rgb {
        if self.is_gray() {
            Rgb::splat(crate::math::exp(-self.sigma_t.x * len))
        } else {
            exp_neg(self.sigma_t * len)
        }
    }

    /// [`Medium::transmittance_along`] over lanes of `L` (the channels as a
    /// 3-vector of lanes; one formula, two widths).
    #[inline(always)]
    pub fn transmittance_along_lanes<L: Lane>(&self, len: L) -> V3<L> {
        if self.is_gray() {
            let t = crate::math::exp_lanes(L::splat(-self.sigma_t.x) * len);
            [t, t, t]
        } else {
            self.exp_neg_lanes(len)
        }
    }

    /// `exp(-σ_t,c s)` per channel c, in lanes.
    #[inline(always)]
    fn exp_neg_lanes<L: Lane>(&self, s: L) -> V3<L> {
        let e = |c: usize| crate::math::exp_lanes(-(L::splat(self.sigma_t[c]) * s));
        [e(0), e(1), e(2)]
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
        self.distance_pdf_lanes(s)
    }

    /// [`Medium::distance_pdf`] over lanes of `L`.
    #[inline(always)]
    pub fn distance_pdf_lanes<L: Lane>(&self, s: L) -> L {
        if self.is_gray() {
            let st = self.sigma_t.x;
            return L::splat(st) * crate::math::exp_lanes(L::splat(-st) * s);
        }
        let t = self.exp_neg_lanes(s);
        let st = |c: usize| L::splat(self.sigma_t[c]);
        (st(0) * t[0] + st(1) * t[1] + st(2) * t[2]) / L::splat(3.0)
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
        crate::lanes::vec3(self.survival_weight_lanes(s))
    }

    /// [`Medium::survival_weight`] over lanes of `L`.
    #[inline(always)]
    pub fn survival_weight_lanes<L: Lane>(&self, s: L) -> V3<L> {
        let one = L::splat(1.0);
        if self.is_gray() {
            return [one, one, one];
        }
        let t = self.exp_neg_lanes(s);
        let p = (t[0] + t[1] + t[2]) / L::splat(3.0);
        let ok = p.gt(L::splat(0.0));
        let w = |c: usize| L::select(ok, t[c] / p, L::splat(0.0));
        [w(0), w(1), w(2)]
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

/// The probability that a flight of extinction `st` scatters within `len`.
#[inline]
fn scatter_probability(st: f32, len: f32) -> f32 {
    if len.is_finite() {
        -crate::math::exp_m1(-st * len)
    } else if st > 0.0 {
        1.0
    } else {
        0.0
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `flight_pdf` is the density the samplers report at their samples,
    /// and integrates over the part to the probability of scattering there
    /// (free flight) or to 1 (forced), in gray, chromatic and partly
    /// transparent media.
    #[test]
    fn flight_pdf_is_the_samplers_density() {
        for (sigma_t, beta) in [
            (Rgb::splat(0.7), Rgb::ONE),
            (Rgb::new(0.2, 1.0, 3.0), Rgb::new(1.0, 0.5, 0.1)),
            (Rgb::new(0.0, 0.5, 2.0), Rgb::ONE),
        ] {
            let m = Medium::new(sigma_t * 0.8, sigma_t * 0.2, Phase::Isotropic, None);
            let (t0, t1) = (0.5f32, 2.5f32);
            for forced in [false, true] {
                for k in 0..50 {
                    let (uc, ud) = ((k as f32 + 0.5) / 50.0, ((k * 7) % 50) as f32 / 50.0 + 0.01);
                    let (t, pdf) = if forced {
                        let f = m.sample_forced_scatter((t0, t1), beta, uc, ud).unwrap();
                        (f.t, f.pdf)
                    } else {
                        match m.sample_free_flight((t0, t1), beta, uc, ud) {
                            FreeFlight::Scatter { t, pdf, .. } => (t, pdf),
                            FreeFlight::Pass { .. } => continue,
                        }
                    };
                    let p = m.flight_pdf(t0, t1, beta, forced, t);
                    assert!(
                        (p - pdf).abs() <= 1e-5 * pdf,
                        "{sigma_t:?} forced {forced}: {p} vs {pdf} at {t}"
                    );
                }
                let n = 100_000;
                let h = (t1 - t0) as f64 / n as f64;
                let total: f64 = (0..n)
                    .map(|i| m.flight_pdf(t0, t1, beta, forced, t0 + ((i as f64 + 0.5) * h) as f32) as f64 * h)
                    .sum();
                let q = channel_probs(beta);
                let want = if forced {
                    1.0
                } else {
                    (0..3)
                        .map(|c| q[c] as f64 * (1.0 - (-(sigma_t[c] as f64) * 2.0).exp()))
                        .sum()
                };
                assert!(
                    (total - want).abs() < 1e-4,
                    "{sigma_t:?} forced {forced}: ∫pdf = {total}, want {want}"
                );
                assert_eq!(m.flight_pdf(t0, t1, beta, forced, t0 - 0.1), 0.0);
            }
        }
    }

    /// The forced scattering weight integrates, per channel, to the
    /// probability of scattering within the interval times the albedo,
    /// (σ_s/σ_t)(1 - e^{-σ_t L}), whichever channel the mixture favours; and
    /// its pass weight is e^{-σ_t L}. Midpoint rule over both uniforms, in f64.
    #[test]
    fn forced_scatter_weight_integrates_to_the_scattering_probability() {
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        let cases = [
            (Rgb::splat(0.8e-6), Rgb::splat(0.2e-6), 2.0, Rgb::ONE),
            (Rgb::splat(0.8), Rgb::splat(0.2), 2.0, Rgb::ONE),
            (
                Rgb::new(0.004, 0.4, 4.0),
                Rgb::new(0.001, 0.1, 1.0),
                2.0,
                Rgb::new(1.0, 0.2, 0.05),
            ),
            (Rgb::new(0.0, 0.5, 2.0), Rgb::new(0.0, 0.0, 1.0), 1.5, Rgb::ONE),
            (Rgb::splat(800.0), Rgb::splat(200.0), 2.0, Rgb::ONE),
        ];
        for (sigma_s, sigma_a, len, beta) in cases {
            let m = Medium::new(sigma_s, sigma_a, Phase::Isotropic, None);
            let n = 400;
            let mut acc = [0.0f64; 3];
            for i in 0..n {
                for j in 0..n {
                    let (uc, ud) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                    let part = m.interval(&ray, len).unwrap();
                    let f = m.sample_forced_scatter(part, beta, uc, ud).unwrap();
                    assert!(f.t >= 0.0 && f.t <= len && f.weight.is_finite(), "{f:?}");
                    for c in 0..3 {
                        acc[c] += f.weight[c] as f64 / (n * n) as f64;
                    }
                    let pass = m.sigma_t * -len;
                    for c in 0..3 {
                        assert!((f.pass[c] - pass[c].exp()).abs() <= 1e-6, "{f:?}");
                    }
                }
            }
            for c in 0..3 {
                let (ss, st) = (sigma_s[c] as f64, m.sigma_t[c] as f64);
                let want = if st > 0.0 {
                    ss / st * -(-st * len as f64).exp_m1()
                } else {
                    0.0
                };
                assert!(
                    (acc[c] - want).abs() <= 2e-3 * want + 1e-12,
                    "σ_s {sigma_s:?}, σ_a {sigma_a:?}, channel {c}: {} vs {want}",
                    acc[c]
                );
            }
        }
    }
}
