//! Time budgets: pass sizes from measured cost, the split between the photon
//! estimators and the path-traced complement from measured variance, and
//! `auto`'s pick from measured efficiency.
//!
//! A pass of a photon render has three sizes ([`PassSize`]): N photon paths,
//! s_p camera samples per pixel that evaluate the estimators on those
//! photons, and s_c camera samples per pixel of the path-traced complement.
//! After P passes a pixel's variance is
//!
//! ```text
//! V = V_p(N) / P + V_c(N) / (P s_p) + V_t / (P s_c)
//! ```
//!
//! V_p is the variance between passes of the photon part (its photons), V_c
//! the variance of one camera sample about its pass's mean (the camera
//! samples of a pass share its photons), V_t that of one path-traced sample.
//! A pass costs t = o + a N + s_p (e_0 + e_1 N) + s_c c_t seconds. With P =
//! T / t, the relMSE at the end of a budget T is J / T, with
//!
//! ```text
//! J = (V_p + V_c / s_p + V_t / s_c) t
//! ```
//!
//! in relMSE × seconds: the split minimises J over the sizes the user left
//! free, subject to a pass short enough that the budget ends within a few
//! percent of its mark and that the memory check allows.
//!
//! V_p and V_c scale as 1 / N (a pass's estimate is a mean over its photon
//! paths). The variances are measured by pilot passes that are not part of
//! the image: each takes two camera samples of each part per pixel, so that
//! V_c and V_t are the samples' variance within a pass and V_p the variance
//! between the passes' means less V_c / 2. All variances are normalised as
//! relMSE, by m² + 0.01 with m the pixel's mean, and averaged over pixels
//! and channels. Once chosen, the sizes stay fixed for the whole image: a
//! sample mean whose count depended on its own samples could be biased.

use crate::render::{PassSize, PixelAcc, RenderSettings, RenderStats, Renderer};
use std::time::{Duration, Instant};

/// Mixed into the seed of pilot passes, so that the image's own streams are
/// never used by a pilot.
pub const PILOT_SEED: u64 = 0x7069_6c6f_7470_6173;

/// Passes an image should have at least: a pass then ends at most 1/40 of
/// the budget before its mark.
const MIN_PASSES: f64 = 40.0;

/// The shortest pass worth planning (per-pass overheads dominate below it).
const MIN_PASS_SECS: f64 = 0.005;

/// Photon paths of the first pilot pass.
const FIRST_PHOTONS: u32 = 32;

/// Variance pilot passes a measurement needs at least.
const MIN_PILOT_PASSES: u32 = 3;

/// Variance pilot passes a measurement takes at most.
const MAX_PILOT_PASSES: u32 = 12;

/// A split chosen for a budget.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The image's pass sizes.
    pub size: PassSize,
    /// Pilot passes run (not in the image).
    pub pilot_passes: u32,
    /// Seconds the pilot took.
    pub pilot_secs: f64,
    /// The predicted wall time of one pass, in seconds.
    pub pass_secs: f64,
    /// The relMSE each part is expected to have at the end of the budget:
    /// the photons' between-pass term, the camera samples' within-pass term
    /// and the path-traced complement. `None` when no variance was measured
    /// (the sizes then come from the cost alone).
    pub parts: Option<[f64; 3]>,
    /// relMSE × seconds of the split (J), when measured.
    pub rel_mse_seconds: Option<f64>,
    /// relMSE × seconds of the path-traced part alone, given all the time
    /// (V_t c_t): what no cost of the photon part can go below. For the
    /// path tracer, its own J (less the per-pass overhead).
    pub complement_floor: Option<f64>,
}

impl Split {
    /// The expected relMSE at the end of the budget (the sum of the parts).
    pub fn rel_mse(&self) -> Option<f64> {
        self.parts.map(|p| p.iter().sum())
    }
}

/// The per-pixel variance sums and the costs a pilot measured.
#[derive(Clone, Debug, Default)]
pub struct Pilot {
    /// The variance passes' size.
    pub size: PassSize,
    /// Variance passes run.
    pub passes: u32,
    /// Per pixel and channel: the mean (both parts).
    pub mean: Vec<[f64; 3]>,
    /// Per pixel and channel: V_p, V_c, V_t (raw, not normalised).
    pub var: Vec<[[f64; 3]; 3]>,
    /// Per pixel: whether the pilot rendered it (sparse pilots).
    pub rendered: Vec<bool>,
    /// The image's width in pixels.
    pub width: usize,
    /// The cost model.
    pub cost: Cost,
    /// Seconds the pilot took.
    pub secs: f64,
}

/// Seconds per pass: t = overhead + per_photon N + s_p (eval0 + eval1 N) + s_c per_pt.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cost {
    /// Per-pass overhead (accumulating the image), in seconds.
    pub overhead: f64,
    /// Tracing and building per photon path.
    pub per_photon: f64,
    /// Evaluating the estimators per camera sample per pixel, the part that
    /// does not grow with N.
    pub eval0: f64,
    /// ... and the part per photon path.
    pub eval1: f64,
    /// One path-traced camera sample per pixel.
    pub per_pt: f64,
}

impl Cost {
    /// Seconds one pass of `size` takes.
    pub fn pass(&self, size: PassSize) -> f64 {
        let n = size.photons as f64;
        self.overhead
            + self.per_photon * n
            + size.spp as f64 * (self.eval0 + self.eval1 * n)
            + size.spp_pt as f64 * self.per_pt
    }
}

/// The normalised variances of a pilot at its own N: relMSE per pass of
/// one sample each.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Variances {
    /// V_p at N photon paths.
    pub between: f64,
    /// V_c at N photon paths.
    pub within: f64,
    /// V_t.
    pub pt: f64,
    /// The N they were measured at.
    pub photons: u32,
}

impl Pilot {
    /// The variances normalised by `m² + 0.01` with the pixel means `mean`
    /// (the pilot's own when `None`), each first averaged over the rendered
    /// pixels within [`NORMALISER_RADIUS`] ([`smoothed`]).
    ///
    /// Why smoothed: a pixel's variance and its own mean come from the same
    /// few samples, and a bright sample raises both, so dividing one by the
    /// other caps what a rare large sample can add (with 8 samples at most
    /// about 8 times the mean squared). With heavy-tailed samples the
    /// relMSE came out about half of what the render then had (fog-room
    /// `all`, a planes set: 5.6e-4 expected, 1.32e-3 measured; normalised
    /// by a 480-s reference instead, the same pilot expected 1.04e-3). The
    /// mean of a neighbourhood depends on each pixel's samples little.
    pub fn variances(&self, mean: Option<&[[f64; 3]]>) -> Variances {
        let mean = smoothed(mean.unwrap_or(&self.mean), &self.rendered, self.width);
        let mut v = [0.0f64; 3];
        let mut count = 0usize;
        for ((var, m), _) in self.var.iter().zip(&mean).zip(&self.rendered).filter(|(_, r)| **r) {
            count += 1;
            for c in 0..3 {
                let d = 1.0 / (m[c] * m[c] + 0.01);
                for (vk, part) in v.iter_mut().zip(var) {
                    *vk += part[c] * d;
                }
            }
        }
        let n = (3 * count).max(1) as f64;
        Variances {
            between: (v[0] / n).max(0.0),
            within: (v[1] / n).max(0.0),
            pt: (v[2] / n).max(0.0),
            photons: self.size.photons,
        }
    }
}

/// Half the side of the window over which [`smoothed`] averages a pilot's
/// pixel means: 9×9 pixels (about 18 rendered ones in a sparse pilot's
/// bands of two rows, 81 in a dense one).
pub const NORMALISER_RADIUS: usize = 4;

/// Per rendered pixel, the mean of `mean` over the rendered pixels within
/// [`NORMALISER_RADIUS`] (the others keep theirs); `width` 0: `mean` as it is.
pub fn smoothed(mean: &[[f64; 3]], rendered: &[bool], width: usize) -> Vec<[f64; 3]> {
    if width == 0 || mean.len() != rendered.len() {
        return mean.to_vec();
    }
    let height = mean.len() / width;
    let r = NORMALISER_RADIUS;
    (0..mean.len())
        .map(|i| {
            if !rendered[i] {
                return mean[i];
            }
            let (x, y) = (i % width, i / width);
            let mut sum = [0.0; 3];
            let mut n = 0.0;
            for yy in y.saturating_sub(r)..(y + r + 1).min(height) {
                for xx in x.saturating_sub(r)..(x + r + 1).min(width) {
                    let j = yy * width + xx;
                    if rendered[j] {
                        for c in 0..3 {
                            sum[c] += mean[j][c];
                        }
                        n += 1.0;
                    }
                }
            }
            sum.map(|v| v / n)
        })
        .collect()
}

/// What a renderer's passes have: a photon part, a path-traced part.
#[derive(Clone, Copy, Debug)]
struct Shape {
    photons: bool,
    pt: bool,
}

impl Shape {
    fn of(r: &Renderer) -> Self {
        Shape {
            photons: r.has_photons(),
            pt: r.runs_pt(),
        }
    }
}

/// The free and fixed sizes of a split.
#[derive(Clone, Copy, Debug)]
struct Free {
    photons: Option<u32>,
    spp: Option<u32>,
    spp_pt: Option<u32>,
}

fn free_sizes(settings: &RenderSettings) -> Free {
    let given = crate::render::given_size(settings);
    let b = &settings.budget;
    Free {
        photons: (!b.choose_photons).then_some(given.photons),
        spp: (!b.choose_spp).then_some(given.spp),
        spp_pt: (!(b.choose_spp_pt || b.choose_spp)).then_some(given.spp_pt),
    }
}

/// The sparsity of pilot passes ([`Renderer::pass`]): a pilot renders one
/// pixel in 16 of an image of 128x128 and more, one in 4 from 64x64, so that
/// its passes cost a small part of the budget; the variances are per pixel
/// and the costs are scaled to the whole image.
fn pilot_sparsity(width: usize, pixels: usize) -> usize {
    if pixels >= 128 * 128 && width >= 128 {
        4
    } else if pixels >= 64 * 64 && width >= 64 {
        2
    } else {
        1
    }
}

/// The per-pixel sums of a pilot's variance passes (two samples of each
/// part per pixel and pass): the photon part's pass mean and its square,
/// its samples' variance within the pass, the path-traced part's mean and
/// its samples' variance.
struct VarianceSums {
    sums: Vec<[[f64; 3]; 5]>,
    passes: u32,
}

impl VarianceSums {
    fn new(pixels: usize) -> Self {
        VarianceSums {
            sums: vec![[[0.0f64; 3]; 5]; pixels],
            passes: 0,
        }
    }

    /// Adds one pass of `size` whose accumulators are `buf`.
    fn add(&mut self, buf: &[PixelAcc], size: PassSize) {
        let (sp, st) = (size.spp.max(1) as f64, size.spp_pt.max(1) as f64);
        for (s, p) in self.sums.iter_mut().zip(buf) {
            #[allow(clippy::needless_range_loop)]
            for c in 0..3 {
                let a = p.photon[c] / sp;
                let wa = if size.spp > 1 {
                    ((p.photon_sq[c] - sp * a * a) / (sp - 1.0)).max(0.0)
                } else {
                    0.0
                };
                let b = p.pt[c] / st;
                let wb = if size.spp_pt > 1 {
                    ((p.pt_sq[c] - st * b * b) / (st - 1.0)).max(0.0)
                } else {
                    0.0
                };
                s[0][c] += a;
                s[1][c] += a * a;
                s[2][c] += wa;
                s[3][c] += b;
                s[4][c] += wb;
            }
        }
        self.passes += 1;
    }

    /// Writes the means and the variances V_p, V_c, V_t of passes of `size`
    /// into `pilot`, with which pixels a pass of sparsity `sparse` renders.
    fn finish(&self, pilot: &mut Pilot, size: PassSize, sparse: usize, width: usize) {
        let k = self.passes;
        let kf = k.max(1) as f64;
        let sp = size.spp.max(1) as f64;
        pilot.mean = self
            .sums
            .iter()
            .map(|s| core::array::from_fn(|c| (s[0][c] + s[3][c]) / kf))
            .collect();
        pilot.var = self
            .sums
            .iter()
            .map(|s| {
                let mut v = [[0.0; 3]; 3];
                for c in 0..3 {
                    let ma = s[0][c] / kf;
                    let between = if k > 1 {
                        ((s[1][c] - kf * ma * ma) / (kf - 1.0)).max(0.0)
                    } else {
                        0.0
                    };
                    let within = s[2][c] / kf;
                    // Between-pass variance of a pass mean of s_p samples, less
                    // the camera samples' share; may be negative per pixel
                    // (noise), and is clamped only after the sum over pixels.
                    v[0][c] = between - within / sp;
                    v[1][c] = within;
                    v[2][c] = s[4][c] / kf;
                }
                v
            })
            .collect();
        pilot.width = width;
        pilot.rendered = (0..self.sums.len())
            .map(|i| crate::render::in_sparse(i % width, i / width, sparse))
            .collect();
        pilot.passes = k;
        pilot.size = size;
    }
}

/// A pilot's costing pass: one sample of each part per pixel and few
/// photons, at the pilot streams of pass 0. Returns its timings.
fn costing_pass(
    r: &Renderer,
    seed: u64,
    max_photons: u32,
    sparse: usize,
    buf: &mut [PixelAcc],
) -> crate::render::PassTimes {
    let first = r.effective(PassSize {
        photons: if r.has_photons() {
            FIRST_PHOTONS.clamp(1, max_photons.max(1))
        } else {
            0
        },
        spp: 1,
        spp_pt: 1,
    });
    let mut scratch = RenderStats::default();
    r.pass(seed, 0, first, sparse, buf, &mut scratch)
}

/// What a pass of `s` takes in a pilot, whose camera part renders one pixel
/// in `scale` of the image.
fn pilot_pass_secs(c: &Cost, s: PassSize, scale: f64) -> f64 {
    let fixed = c.overhead + c.per_photon * s.photons as f64;
    fixed + (c.pass(s) - fixed) / scale
}

/// The size of a variance pass (two samples of each part) of `r` that takes
/// about `per` seconds by the cost model `cost`.
fn variance_size(r: &Renderer, cost: &Cost, scale: f64, per: f64, first_photons: u32, max_photons: u32) -> PassSize {
    let mut size = r.effective(PassSize {
        photons: first_photons,
        spp: 2,
        spp_pt: 2,
    });
    if r.has_photons() {
        let fixed = cost.overhead + (2.0 * cost.eval0 + 2.0 * cost.per_pt) / scale;
        let per_n = cost.per_photon + 2.0 * cost.eval1 / scale;
        let n = if per_n > 0.0 {
            (per - fixed) / per_n
        } else {
            f64::INFINITY
        };
        size.photons = (n.clamp(1.0, 1.0e6) as u32).clamp(1, max_photons.max(1));
    }
    size
}

fn stopped(settings: &RenderSettings) -> bool {
    settings
        .stop
        .as_ref()
        .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
}

/// Runs the pilot of `r` for about `secs` seconds (at least one costing
/// pass; variance passes only when `measure` and three of them fit) with
/// the pilot streams of `seed`.
pub fn run_pilot(r: &Renderer, settings: &RenderSettings, secs: f64, measure: bool, max_photons: u32) -> Pilot {
    let t0 = Instant::now();
    let pixels = r.pixels();
    let mut buf = vec![PixelAcc::default(); pixels];
    let seed = settings.seed ^ PILOT_SEED;
    let sparse = pilot_sparsity(r.width(), pixels);
    let t_first = costing_pass(r, seed, max_photons, sparse, &mut buf);
    let mut cost = cost_from(&[t_first]);
    let scale = t_first.scale.max(1.0);
    let mut pilot = Pilot {
        size: t_first.size,
        cost,
        ..Pilot::default()
    };
    let left = secs - t0.elapsed().as_secs_f64();
    if !measure || left <= 0.0 || stopped(settings) {
        pilot.secs = t0.elapsed().as_secs_f64();
        return pilot;
    }
    // Variance passes: N sized so that the passes fill the pilot's time.
    let per = left / (MIN_PILOT_PASSES as f64 + 1.0);
    let size = variance_size(r, &cost, scale, per, t_first.size.photons, max_photons);
    // Three variance passes must fit in twice what is left, else the sizes
    // come from the cost alone.
    if pilot_pass_secs(&cost, size, scale) * MIN_PILOT_PASSES as f64 > left * 2.0 {
        pilot.secs = t0.elapsed().as_secs_f64();
        return pilot;
    }
    let mut sums = VarianceSums::new(pixels);
    let mut times = vec![t_first];
    let mut scratch = RenderStats::default();
    while sums.passes < MAX_PILOT_PASSES
        && !stopped(settings)
        && (sums.passes < MIN_PILOT_PASSES || t0.elapsed().as_secs_f64() + pilot_pass_secs(&cost, size, scale) < secs)
    {
        let t = r.pass(seed, 1 + sums.passes as u64, size, sparse, &mut buf, &mut scratch);
        times.push(t);
        sums.add(&buf, size);
        cost = cost_from(&times);
    }
    sums.finish(&mut pilot, size, sparse, r.width());
    pilot.cost = cost;
    pilot.secs = t0.elapsed().as_secs_f64();
    pilot
}

/// Paired pilots of renderers that differ only in which photon paths build
/// which primitives (one set at different member fractions): every pilot
/// takes the same pass sizes, the same pass count and the same random
/// streams (common random numbers), with their passes interleaved, so that
/// the differences between their variances and costs are measured more
/// finely than each alone. The sizes are the first renderer's, for about
/// `secs` seconds in all. `settings` gives the seed and the stop flag.
pub fn run_paired_pilots(rs: &[Renderer], settings: &RenderSettings, secs: f64, max_photons: u32) -> Vec<Pilot> {
    let t0 = Instant::now();
    let Some(base) = rs.first() else {
        return Vec::new();
    };
    let pixels = base.pixels();
    let mut buf = vec![PixelAcc::default(); pixels];
    let seed = settings.seed ^ PILOT_SEED;
    let sparse = pilot_sparsity(base.width(), pixels);
    let mut times: Vec<Vec<crate::render::PassTimes>> = rs
        .iter()
        .map(|r| vec![costing_pass(r, seed, max_photons, sparse, &mut buf)])
        .collect();
    let costs = |times: &[Vec<crate::render::PassTimes>]| times.iter().map(|t| cost_from(t)).collect::<Vec<_>>();
    let mut cost = costs(&times);
    let scale = times[0][0].scale.max(1.0);
    let mut pilots: Vec<Pilot> = times
        .iter()
        .zip(&cost)
        .map(|(t, c)| Pilot {
            size: t[0].size,
            cost: *c,
            ..Pilot::default()
        })
        .collect();
    let n = rs.len() as f64;
    let left = secs - t0.elapsed().as_secs_f64();
    let per = left / (n * (MIN_PILOT_PASSES as f64 + 1.0));
    let size = variance_size(base, &cost[0], scale, per, times[0][0].size.photons, max_photons);
    let round = |c: &[Cost]| c.iter().map(|c| pilot_pass_secs(c, size, scale)).sum::<f64>();
    // Each pilot's seconds: its own passes' wall time.
    let own_secs = |pilots: &mut [Pilot], times: &[Vec<crate::render::PassTimes>]| {
        for (p, t) in pilots.iter_mut().zip(times) {
            p.secs = t.iter().map(|t| t.wall).sum();
        }
    };
    if left <= 0.0 || stopped(settings) || round(&cost) * MIN_PILOT_PASSES as f64 > left * 2.0 {
        own_secs(&mut pilots, &times);
        return pilots;
    }
    let mut sums: Vec<VarianceSums> = rs.iter().map(|_| VarianceSums::new(pixels)).collect();
    let mut scratch = RenderStats::default();
    let mut k = 0u32;
    while k < MAX_PILOT_PASSES
        && !stopped(settings)
        && (k < MIN_PILOT_PASSES || t0.elapsed().as_secs_f64() + round(&cost) < secs)
    {
        for ((r, s), t) in rs.iter().zip(&mut sums).zip(&mut times) {
            t.push(r.pass(seed, 1 + k as u64, size, sparse, &mut buf, &mut scratch));
            s.add(&buf, size);
        }
        k += 1;
        cost = costs(&times);
    }
    for ((p, s), c) in pilots.iter_mut().zip(&sums).zip(&cost) {
        s.finish(p, size, sparse, base.width());
        p.cost = *c;
    }
    own_secs(&mut pilots, &times);
    pilots
}

/// The cost model from pass timings: the first pass (few photons) and the
/// rest (the variance passes' N) give the estimators' cost at two N.
fn cost_from(times: &[crate::render::PassTimes]) -> Cost {
    let per = |t: &crate::render::PassTimes| {
        let s = t.size;
        (
            s.photons as f64,
            if s.photons > 0 {
                t.photon / s.photons as f64
            } else {
                0.0
            },
            if s.spp > 0 { t.eval / s.spp as f64 } else { 0.0 },
            if s.spp_pt > 0 { t.pt / s.spp_pt as f64 } else { 0.0 },
            (t.wall - t.photon - (t.eval + t.pt) / t.scale.max(1.0)).max(0.0),
        )
    };
    // The variance passes (all of one size) when there are any, else the first.
    let rest = if times.len() > 1 { &times[1..] } else { times };
    let k = rest.len() as f64;
    let mut m = (0.0, 0.0, 0.0, 0.0, 0.0);
    for t in rest {
        let p = per(t);
        m.0 = p.0;
        m.1 += p.1 / k;
        m.2 += p.2 / k;
        m.3 += p.3 / k;
        m.4 += p.4 / k;
    }
    let (n, per_photon, eval, per_pt, overhead) = m;
    // Split the estimators' cost into a fixed part and a part per photon
    // path from the first pass's N; proportional when there is one N.
    let (eval0, eval1) = match times.first().map(per) {
        Some(f) if times.len() > 1 && f.0 > 0.0 && (n >= 4.0 * f.0 || 4.0 * n <= f.0) => {
            let e1 = ((eval - f.2) / (n - f.0)).max(0.0);
            ((eval - e1 * n).max(0.0), e1)
        }
        _ if n > 0.0 => (0.0, eval / n),
        _ => (0.0, 0.0),
    };
    Cost {
        overhead,
        per_photon,
        eval0,
        eval1,
        per_pt,
    }
}

/// The sizes that minimise J = (V_p + V_c / s_p + V_t / s_c) t over the
/// free sizes, with passes of at most `max_pass` seconds and at most
/// `max_photons` photon paths; `v` is `None` when no variance was measured
/// (then s_p and s_c stay at one and N fills the pass). Returns the sizes and J.
fn optimise(
    r: Shape,
    v: Option<Variances>,
    cost: &Cost,
    free: Free,
    max_pass: f64,
    max_photons: u32,
) -> (PassSize, Option<f64>) {
    let max_photons = max_photons.max(1);
    let photon_grid: Vec<u32> = if !r.photons {
        vec![0]
    } else if let Some(n) = free.photons {
        vec![n.clamp(1, max_photons)]
    } else {
        let mut g = Vec::new();
        let mut n = 1u32;
        while n < max_photons {
            g.push(n);
            n = n.saturating_mul(2);
            if n > 1 << 26 {
                break;
            }
        }
        g.push(max_photons.min(1 << 26));
        g
    };
    let spp_grid: Vec<u32> = if !r.photons {
        vec![0]
    } else if let Some(s) = free.spp {
        vec![s.max(1)]
    } else {
        (1..=16).collect()
    };
    let mut best: Option<(PassSize, f64, f64)> = None; // (size, J or -cost, time)
    let mut fastest: Option<(PassSize, f64)> = None;
    for &n in &photon_grid {
        for &sp in &spp_grid {
            let base = PassSize {
                photons: n,
                spp: sp,
                spp_pt: 0,
            };
            let t_base = cost.pass(base);
            let scale = |x: f64, vn: u32| if n > 0 && vn > 0 { x * vn as f64 / n as f64 } else { x };
            let (vp, vc, vt) = match v {
                Some(v) => (scale(v.between, v.photons), scale(v.within, v.photons), v.pt),
                None => (0.0, 0.0, 0.0),
            };
            let photon_var = vp + if sp > 0 { vc / sp as f64 } else { 0.0 };
            let sc_options: Vec<u32> = if !r.pt {
                vec![0]
            } else if let Some(s) = free.spp_pt {
                vec![s.max(1)]
            } else if !r.photons {
                // The path tracer alone: the fullest pass that fits (its
                // variance is V_t / samples whatever the passes).
                vec![((max_pass - t_base) / cost.per_pt.max(1e-12)).floor().clamp(1.0, 1.0e6) as u32]
            } else if v.is_none() {
                vec![1]
            } else {
                // The continuous optimum, and what fills the pass.
                let fill = ((max_pass - t_base) / cost.per_pt.max(1e-12)).floor().max(1.0);
                let opt = if photon_var > 0.0 && cost.per_pt > 0.0 {
                    (vt * t_base / (photon_var * cost.per_pt)).sqrt()
                } else {
                    fill
                };
                let opt = opt.clamp(1.0, fill.max(1.0)).min(1.0e6);
                let mut o = vec![opt.floor().max(1.0) as u32, opt.ceil().max(1.0) as u32];
                o.dedup();
                o
            };
            for sc in sc_options {
                let size = PassSize { spp_pt: sc, ..base };
                let t = cost.pass(size);
                if fastest.is_none_or(|(_, ft)| t < ft) {
                    fastest = Some((size, t));
                }
                if t > max_pass {
                    continue;
                }
                let score = match v {
                    Some(_) => (photon_var + if sc > 0 { vt / sc as f64 } else { 0.0 }) * t,
                    // Without variances: the largest pass that fits.
                    None => -t,
                };
                if best.is_none_or(|(_, b, _)| score < b) {
                    best = Some((size, score, t));
                }
            }
        }
    }
    match best {
        Some((size, score, _)) => (size, v.map(|_| score)),
        None => {
            let (size, t) = fastest.expect("at least one size");
            let score = v.map(|v| {
                let n = size.photons.max(1) as f64;
                let f = if v.photons > 0 { v.photons as f64 / n } else { 1.0 };
                (v.between * f
                    + if size.spp > 0 {
                        v.within * f / size.spp as f64
                    } else {
                        0.0
                    }
                    + if size.spp_pt > 0 {
                        v.pt / size.spp_pt as f64
                    } else {
                        0.0
                    })
                    * t
            });
            (size, score)
        }
    }
}

/// The predicted relMSE parts at the end of `secs` seconds for `size`.
fn parts(v: &Variances, cost: &Cost, size: PassSize, secs: f64) -> [f64; 3] {
    let passes = (secs / cost.pass(size).max(1e-9)).max(1.0);
    let f = if v.photons > 0 && size.photons > 0 {
        v.photons as f64 / size.photons as f64
    } else {
        1.0
    };
    [
        if size.photons > 0 { v.between * f / passes } else { 0.0 },
        if size.spp > 0 {
            v.within * f / (size.spp as f64 * passes)
        } else {
            0.0
        },
        if size.spp_pt > 0 {
            v.pt / (size.spp_pt as f64 * passes)
        } else {
            0.0
        },
    ]
}

/// The longest pass for `secs` seconds of image.
fn max_pass(secs: f64) -> f64 {
    (secs / MIN_PASSES).max(MIN_PASS_SECS)
}

/// A split from a pilot for the image's `secs` seconds.
pub fn split_from(
    r: &Renderer,
    settings: &RenderSettings,
    pilot: &Pilot,
    v: Option<Variances>,
    secs: f64,
    max_photons: u32,
) -> Split {
    let free = free_sizes(settings);
    let v = v.filter(|_| pilot.passes >= 2);
    let (size, j) = optimise(Shape::of(r), v, &pilot.cost, free, max_pass(secs), max_photons);
    if std::env::var_os("PSURF_DEBUG_BUDGET").is_some() {
        eprintln!(
            "budget: pilot {:?} x{} in {:.3} s; cost {:?}; variances {:?}; {secs:.3} s left, max pass {:.3} s -> {size:?}, J {j:?}",
            pilot.size,
            pilot.passes,
            pilot.secs,
            pilot.cost,
            v,
            max_pass(secs)
        );
    }
    Split {
        size,
        pilot_passes: pilot.passes + 1,
        pilot_secs: pilot.secs,
        pass_secs: pilot.cost.pass(size),
        parts: v.map(|v| parts(&v, &pilot.cost, size, secs)),
        rel_mse_seconds: j,
        complement_floor: v.filter(|_| r.runs_pt()).map(|v| v.pt * pilot.cost.per_pt),
    }
}

/// The split of a budgeted render: a pilot of up to the budget's pilot
/// share (its variance passes only when some sample count is free), then the
/// sizes for what is left until `deadline`.
pub fn plan_split(r: &Renderer, settings: &RenderSettings, deadline: Instant) -> Split {
    let left = secs_to(deadline);
    let max_photons = settings.budget.max_photons;
    let free = free_sizes(settings);
    // Variances decide only between the photon estimators' samples and the
    // complement's: without a photon part, or with both counts given, the
    // cost alone sizes the passes.
    let measure = r.has_photons() && (free.spp.is_none() || (r.runs_pt() && free.spp_pt.is_none()));
    let pilot = run_pilot(r, settings, left * settings.budget.pilot_share, measure, max_photons);
    let v = (pilot.passes >= 2).then(|| pilot.variances(None));
    let rest = secs_to(deadline);
    split_from(r, settings, &pilot, v, rest, max_photons)
}

/// The time from now to `deadline`, in seconds (0 when past).
pub fn secs_to(deadline: Instant) -> f64 {
    deadline.saturating_duration_since(Instant::now()).as_secs_f64()
}

/// A duration of `secs` seconds (0 for negative or NaN).
pub fn duration(secs: f64) -> Duration {
    Duration::from_secs_f64(if secs.is_finite() { secs.max(0.0) } else { 0.0 })
}

/// One candidate of a measured pick.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The candidate, as an `--estimator` string.
    pub label: String,
    /// Its split for the image's time, from its pilot.
    pub split: Split,
    /// The round that measured it.
    pub round: Round,
}

impl Measured {
    /// relMSE × seconds (J), when its variance was measured.
    pub fn rel_mse_seconds(&self) -> Option<f64> {
        self.split.rel_mse_seconds
    }
}

/// Which round of a measured pick a row comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Round {
    /// The candidates, each with its own pilot.
    Candidates,
    /// The picked set at other member fractions, in paired pilots.
    Fractions,
}

/// The rows of a measurement and the pixel means their relMSE is
/// normalised by.
#[derive(Clone, Debug)]
pub struct Measurement {
    /// One row per candidate.
    pub rows: Vec<Measured>,
    /// The mean of the measured pilots' pixel means (`None`: none measured).
    pub mean: Option<Vec<[f64; 3]>>,
}

/// Runs the pilots of `runs` (label and settings, each with its budget's
/// free sizes), `pilot_secs` seconds in all, shared equally, and gives each
/// candidate's split for `image_secs` seconds of image. The relMSE of every
/// candidate is normalised by the same pixel means (the pilots' mean), so
/// that candidates are compared on one scale. Runs in a pool of `threads`.
pub fn measure(
    loaded: &crate::scene_file::LoadedScene,
    runs: &[(String, RenderSettings)],
    pilot_secs: f64,
    image_secs: f64,
    threads: usize,
) -> Result<Measurement, crate::render::RenderError> {
    let pool = crate::render::thread_pool(threads)?;
    Ok(pool.install(|| {
        let setup = loaded.setup();
        let share = pilot_secs / runs.len().max(1) as f64;
        let pilots: Vec<Pilot> = runs
            .iter()
            .map(|(_, s)| {
                let r = Renderer::new(loaded, s, setup);
                run_pilot(&r, s, share, true, s.budget.max_photons)
            })
            .collect();
        let mean = pool_mean(&pilots);
        let rows = rows_of(loaded, runs, &pilots, mean.as_deref(), image_secs, Round::Candidates);
        Measurement { rows, mean }
    }))
}

/// [`measure`] for the same set at different member fractions: paired
/// pilots ([`run_paired_pilots`]), normalised by `mean` (an earlier
/// round's, so that both rounds share one scale) or by their own.
pub fn measure_paired(
    loaded: &crate::scene_file::LoadedScene,
    runs: &[(String, RenderSettings)],
    pilot_secs: f64,
    image_secs: f64,
    threads: usize,
    mean: Option<&[[f64; 3]]>,
) -> Result<Vec<Measured>, crate::render::RenderError> {
    let pool = crate::render::thread_pool(threads)?;
    Ok(pool.install(|| {
        let Some((_, first)) = runs.first() else {
            return Vec::new();
        };
        let setup = loaded.setup();
        let rs: Vec<Renderer> = runs.iter().map(|(_, s)| Renderer::new(loaded, s, setup)).collect();
        let max_photons = runs.iter().map(|(_, s)| s.budget.max_photons).min().unwrap_or(1);
        let pilots = run_paired_pilots(&rs, first, pilot_secs, max_photons);
        let own = pool_mean(&pilots);
        rows_of(
            loaded,
            runs,
            &pilots,
            mean.or(own.as_deref()),
            image_secs,
            Round::Fractions,
        )
    }))
}

/// The pixel means of the pilots that measured variance, averaged.
fn pool_mean(pilots: &[Pilot]) -> Option<Vec<[f64; 3]>> {
    let measured: Vec<&Pilot> = pilots.iter().filter(|p| p.passes >= 2).collect();
    (!measured.is_empty()).then(|| {
        let k = measured.len() as f64;
        (0..measured[0].mean.len())
            .map(|i| core::array::from_fn(|c| measured.iter().map(|p| p.mean[i][c]).sum::<f64>() / k))
            .collect()
    })
}

fn rows_of(
    loaded: &crate::scene_file::LoadedScene,
    runs: &[(String, RenderSettings)],
    pilots: &[Pilot],
    mean: Option<&[[f64; 3]]>,
    image_secs: f64,
    round: Round,
) -> Vec<Measured> {
    let setup = loaded.setup();
    runs.iter()
        .zip(pilots)
        .map(|((label, s), pilot)| {
            let r = Renderer::new(loaded, s, setup);
            let v = (pilot.passes >= 2).then(|| pilot.variances(mean));
            Measured {
                label: label.clone(),
                split: split_from(&r, s, pilot, v, image_secs, s.budget.max_photons),
                round,
            }
        })
        .collect()
}

/// The index of the most efficient measured candidate (lowest relMSE ×
/// seconds, above 0); `None` when none was measured.
pub fn pick(measured: &[Measured]) -> Option<usize> {
    measured
        .iter()
        .enumerate()
        // (A relMSE of exactly 0 is an image of nothing, not a win.)
        .filter_map(|(i, m)| {
            m.rel_mse_seconds()
                .filter(|j| j.is_finite() && *j > 0.0)
                .map(|j| (i, j))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The share of a measured pick's pilot that its first round (the
/// candidates) takes; the rest measures the pick's member fractions.
pub const CANDIDATES_SHARE: f64 = 0.7;

/// How much lower a variant's relMSE × seconds must measure than its set's
/// at full fractions, in the same paired pilot, to be picked instead.
/// Picking the lowest of several noisy estimates favours whichever pilot
/// read low; the margin keeps the full fractions unless a variant's
/// advantage stands out.
pub const FRACTION_MARGIN: f64 = 0.05;

/// The pick of a fractions round (`rows[0]` the set at its fractions, the
/// rest its variants): the lowest relMSE × seconds, where it is below
/// `rows[0]`'s by [`FRACTION_MARGIN`], else `rows[0]`; `None` when `rows[0]`
/// was not measured.
pub fn pick_fraction(rows: &[Measured]) -> Option<usize> {
    let base = rows.first()?.rel_mse_seconds().filter(|j| j.is_finite())?;
    let best = pick(rows)?;
    let j = rows[best].rel_mse_seconds()?;
    Some(if j < base * (1.0 - FRACTION_MARGIN) { best } else { 0 })
}

/// The table of a measurement: candidate, pilot passes, relMSE × seconds,
/// efficiency relative to pt, the chosen pass sizes; the pick marked.
pub fn measure_table(measured: &[Measured], picked: Option<usize>) -> String {
    let pt_row = measured.iter().find(|m| m.label == "pt");
    let pt = pt_row.and_then(Measured::rel_mse_seconds);
    let pt_floor = pt_row.and_then(|m| m.split.complement_floor);
    let w = measured.iter().map(|m| m.label.len()).max().unwrap_or(0).max(34);
    let mut out = format!(
        "{:<w$} {:>7} {:>13} {:>10} {:>9}  {}\n",
        "candidate", "passes", "relMSE x s", "vs pt", "at most", "pass (photons / spp / pt spp)"
    );
    let ratio = |p: Option<f64>, j: Option<f64>| match (p, j) {
        (Some(p), Some(j)) if j > 0.0 => format!("{:.2}x", p / j),
        _ => "-".to_owned(),
    };
    for (i, m) in measured.iter().enumerate() {
        if m.round == Round::Fractions && (i == 0 || measured[i - 1].round != Round::Fractions) {
            out += "member fractions of the pick (paired pilots: the same photons and camera samples):\n";
        }
        let j = m.rel_mse_seconds();
        out += &format!(
            "{:<w$} {:>7} {:>13} {:>10} {:>9}  {} / {} / {}{}\n",
            m.label,
            m.split.pilot_passes,
            j.map_or("unmeasured".to_owned(), |j| format!("{j:.3e}")),
            ratio(pt, j),
            ratio(pt_floor, m.split.complement_floor),
            m.split.size.photons,
            m.split.size.spp,
            m.split.size.spp_pt,
            if Some(i) == picked { "   <- pick" } else { "" }
        );
    }
    out
}

/// Where measured picks are cached: `$PSURF_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/psurf`, else `~/.cache/psurf`; the file `auto-picks.tsv`.
pub fn pick_cache_path() -> Option<std::path::PathBuf> {
    let dir = std::env::var_os("PSURF_CACHE_DIR")
        .map(std::path::PathBuf::from)
        .or_else(|| std::env::var_os("XDG_CACHE_HOME").map(|d| std::path::PathBuf::from(d).join("psurf")))
        .or_else(|| std::env::var_os("HOME").map(|d| std::path::PathBuf::from(d).join(".cache").join("psurf")))?;
    Some(dir.join("auto-picks.tsv"))
}

/// The cache key of a measured pick: the psurf version, a hash of the whole
/// scene (resolution included), the path class and filter, the bounce limit.
pub fn pick_key(loaded: &crate::scene_file::LoadedScene, pt: &psurf_core::pt::PtConfig) -> String {
    format!(
        "psurf {} scene {:016x} {:?}",
        env!("CARGO_PKG_VERSION"),
        crate::render::scene_hash(&loaded.scene),
        pt
    )
}

/// The pick measured last for `key`, if the cache has one.
pub fn cached_pick(key: &str) -> Option<String> {
    let text = std::fs::read_to_string(pick_cache_path()?).ok()?;
    text.lines()
        .filter_map(|l| l.split_once('\t'))
        .filter(|(k, _)| *k == key)
        .map(|(_, v)| v.to_owned())
        .next_back()
}

/// Records `pick` as the measured pick for `key` (appended; the last line
/// for a key wins). Returns the cache's path, or why it could not be written.
pub fn store_pick(key: &str, pick: &str) -> Result<std::path::PathBuf, crate::output::OutputError> {
    use crate::output::OutputError;
    use std::io::Write;
    let path = pick_cache_path().ok_or(OutputError::NoCacheFolder)?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| OutputError::write(dir, e))?;
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| OutputError::write(&path, e))?;
    writeln!(f, "{key}\t{pick}").map_err(|e| OutputError::write(&path, e))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pilot of heavy-tailed path-traced samples (mean 1, relative
    /// variance 9: 10 with probability 0.1, else 0; four passes of two
    /// samples per pixel on a 64×64 image) measures V_t within 10% of
    /// 9 / (1 + 0.01). Normalised by each pixel's own mean it read less than
    /// half of that (a pixel's bright samples raise its mean with its
    /// variance).
    #[test]
    fn the_pilot_normalises_by_means_its_own_samples_barely_move() {
        let (w, passes) = (64usize, 4u32);
        let mut rng = psurf_core::rng::Rng::new(0x5eed, 7);
        let mut pilot = Pilot {
            passes,
            width: w,
            rendered: vec![true; w * w],
            ..Pilot::default()
        };
        for _ in 0..w * w {
            let (mut sum, mut within) = (0.0, 0.0);
            for _ in 0..passes {
                let x: [f64; 2] = core::array::from_fn(|_| if rng.uniform() < 0.1 { 10.0 } else { 0.0 });
                sum += x[0] + x[1];
                within += (x[0] - x[1]).powi(2) / 2.0;
            }
            let m = sum / (2 * passes) as f64;
            let vt = within / passes as f64;
            pilot.mean.push([m; 3]);
            pilot.var.push([[0.0; 3], [0.0; 3], [vt; 3]]);
        }
        let want = 9.0 / 1.01;
        let got = pilot.variances(None).pt;
        assert!((got / want - 1.0).abs() < 0.1, "V_t {got}, expected {want}");
        let own = Pilot { width: 0, ..pilot }.variances(None).pt;
        assert!(
            own < 0.5 * want,
            "own-mean normalisation {own} (the bias the smoothing removes)"
        );
    }

    /// V_p = 1 and V_t = 4 at N = 100, no camera-sample variance; a photon
    /// path costs 1 ms and a path-traced sample per pixel 0.1 s. Everything
    /// scales with N, so N takes its cap, and the complement's optimum is
    /// s_c = sqrt(V_t a N / (V_p c_t)) = 2: J = (1 + 4 / 2) (0.1 + 0.2) = 0.9.
    #[test]
    fn the_split_is_the_analytic_optimum() {
        let v = Variances {
            between: 1.0,
            within: 0.0,
            pt: 4.0,
            photons: 100,
        };
        let cost = Cost {
            per_photon: 1e-3,
            per_pt: 0.1,
            ..Cost::default()
        };
        let free = Free {
            photons: None,
            spp: None,
            spp_pt: None,
        };
        let shape = Shape {
            photons: true,
            pt: true,
        };
        let (size, j) = optimise(shape, Some(v), &cost, free, 10.0, 100);
        assert_eq!(
            size,
            PassSize {
                photons: 100,
                spp: 1,
                spp_pt: 2
            }
        );
        assert!((j.unwrap() - 0.9).abs() < 1e-9, "{j:?}");
        // Camera-sample variance that costs little per sample: more samples.
        let v2 = Variances { within: 8.0, ..v };
        let cost2 = Cost { eval0: 0.005, ..cost };
        let (size, _) = optimise(shape, Some(v2), &cost2, free, 10.0, 100);
        assert!(size.spp > 1, "{size:?}");
        // A pass cap below the optimum's pass: the best that fits.
        let (size, _) = optimise(shape, Some(v), &cost, free, 0.15, 100);
        assert!(cost.pass(size) <= 0.15, "{size:?}");
        assert_eq!((size.photons, size.spp_pt), (32, 1));
        // Nothing fits: the fastest pass.
        let (size, _) = optimise(shape, Some(v), &cost, free, 0.05, 100);
        assert_eq!((size.photons, size.spp, size.spp_pt), (1, 1, 1));
        // Fixed sizes stay as given.
        let fixed = Free {
            photons: Some(30),
            spp: Some(2),
            spp_pt: None,
        };
        let (size, _) = optimise(shape, Some(v), &cost, fixed, 10.0, 100);
        assert_eq!((size.photons, size.spp), (30, 2));
        // No complement: no path-traced samples.
        let (size, _) = optimise(
            Shape {
                photons: true,
                pt: false,
            },
            Some(v),
            &cost,
            free,
            10.0,
            100,
        );
        assert_eq!(size.spp_pt, 0);
        // The path tracer alone fills its pass.
        let (size, _) = optimise(
            Shape {
                photons: false,
                pt: true,
            },
            Some(v),
            &cost,
            free,
            1.0,
            100,
        );
        assert_eq!((size.photons, size.spp, size.spp_pt), (0, 0, 10));
    }

    /// A fractions round keeps the set at its fractions unless a variant
    /// measures lower by the margin; unmeasured rows, and rows of relMSE 0,
    /// are never picked.
    #[test]
    fn a_variant_must_beat_its_set_by_the_margin() {
        let row = |j: Option<f64>| Measured {
            label: String::new(),
            split: Split {
                size: PassSize::default(),
                pilot_passes: 4,
                pilot_secs: 0.1,
                pass_secs: 0.1,
                parts: None,
                rel_mse_seconds: j,
                complement_floor: None,
            },
            round: Round::Fractions,
        };
        let just_below = 1.0 - FRACTION_MARGIN * 0.5;
        let clearly_below = 1.0 - FRACTION_MARGIN * 2.0;
        assert_eq!(pick_fraction(&[row(Some(1.0)), row(Some(just_below))]), Some(0));
        assert_eq!(
            pick_fraction(&[row(Some(1.0)), row(Some(1.2)), row(Some(clearly_below))]),
            Some(2)
        );
        assert_eq!(pick_fraction(&[row(Some(1.0)), row(None)]), Some(0));
        assert_eq!(pick_fraction(&[row(None), row(Some(0.5))]), None);
        assert_eq!(pick_fraction(&[]), None);
        // A relMSE of 0 (an image of nothing) is not picked.
        assert_eq!(pick(&[row(Some(0.0)), row(Some(2.0))]), Some(1));
        assert_eq!(pick(&[row(Some(0.0))]), None);
    }

    /// The cost model separates the estimators' fixed and per-path parts
    /// from passes at two photon counts.
    #[test]
    fn cost_model_from_two_photon_counts() {
        let t = |n: u32, eval: f64| crate::render::PassTimes {
            size: PassSize {
                photons: n,
                spp: 2,
                spp_pt: 2,
            },
            wall: 1.0,
            photon: 1e-4 * n as f64,
            eval: 2.0 * eval,
            pt: 0.2,
            scale: 1.0,
        };
        // eval(N) = 0.01 + 1e-4 N per camera sample.
        let c = cost_from(&[t(10, 0.011), t(1000, 0.11), t(1000, 0.11)]);
        assert!((c.eval0 - 0.01).abs() < 1e-9 && (c.eval1 - 1e-4).abs() < 1e-12, "{c:?}");
        assert!(
            (c.per_photon - 1e-4).abs() < 1e-12 && (c.per_pt - 0.1).abs() < 1e-12,
            "{c:?}"
        );
    }
}
