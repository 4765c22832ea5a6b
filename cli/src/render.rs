//! Full-image rendering with rayon: the reference path tracer alone, or a
//! photon estimator set plus the path tracer on the part of the path class
//! the set does not compute.
//!
//! A render runs in passes. Each pass traces its own photon paths (new
//! random streams), builds their primitives and BVH, and takes `spp` camera
//! samples per pixel; passes are independent and averaged, so a render can
//! go on as long as wanted and stays unbiased. Every camera sample and every
//! photon path draws from its own random stream keyed by (seed, pixel or
//! pass, sample or path index), and each pixel sums its samples in order, so
//! an image is the same bit for bit whatever the thread count.

use crate::scene_file::LoadedScene;
use psurf_core::Rgb;
use psurf_core::estimator::{EstimatorSet, EvalContext, Segment, build_primitives};
use psurf_core::geometry::Ray;
use psurf_core::photon::{PhotonConfig, PhotonPaths, trace_path_with};
use psurf_core::pt::{LengthSet, PathFilter, PathTracer, PtConfig};
use psurf_core::rng::{Rng, mix64};
use psurf_core::scene::SceneGeometry;
use psurf_simd::occluders::Occluders;
use psurf_simd::photon_bvh::{EvalCounters, PhotonBvh};
use psurf_simd::scene_bvh::SceneBvh;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How many passes to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Passes {
    /// A fixed number.
    Count(u32),
    /// Until the wall time is spent (at least one pass).
    Time(Duration),
}

/// What computes the image.
#[derive(Clone, Debug)]
pub enum Method {
    /// The reference path tracer.
    Pt,
    /// A photon estimator set; the path tracer adds what the set does not
    /// cover unless `only` is set.
    Photons {
        /// The estimators.
        set: EstimatorSet,
        /// Photon paths per pass.
        photons: u32,
        /// Drop the path tracer's complement (per-estimator images).
        only: bool,
    },
}

/// Render settings.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// Path class, bounce limit and path-tracer options.
    pub pt: PtConfig,
    /// What computes the image.
    pub method: Method,
    /// Camera samples per pixel per pass.
    pub spp: u32,
    /// Pass budget.
    pub passes: Passes,
    /// Random seed.
    pub seed: u64,
    /// Index of the first pass: passes `first_pass..` are rendered, so that
    /// disjoint ranges rendered apart merge into the image of one long run.
    pub first_pass: u64,
    /// Worker threads; 0 = one per core.
    pub threads: usize,
    /// Evaluate photon estimators on 8-ray packets (4x2 pixel tiles); off:
    /// one ray at a time (the same image, for comparison).
    pub simd: bool,
    /// When set (e.g. by Ctrl-C), the render stops after the pass in flight.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// Packet tile width in pixels.
const TILE_W: usize = 4;
/// Packet tile height in pixels (and the height of a band of rows).
const TILE_H: usize = 2;
/// Width in pixels of a task: a band is cut into parts this wide, so that
/// the most expensive part (photon estimators concentrate their cost on a
/// few rows) is short next to the pass. Measured on fog-room, 256×256, 5k
/// photon paths, `3-planes`, 2 threads: with whole bands as tasks one thread
/// worked alone for the last ~1 s of a 4.8 s pass.
const TASK_W: usize = 32;
/// Rays per packet.
const LANES: usize = TILE_W * TILE_H;

impl RenderSettings {
    /// Path-tracer settings with `spp` samples in one pass.
    pub fn pt(pt: PtConfig, spp: u32, seed: u64) -> Self {
        RenderSettings {
            pt,
            method: Method::Pt,
            spp,
            passes: Passes::Count(1),
            seed,
            first_pass: 0,
            threads: 0,
            simd: true,
            stop: None,
        }
    }
}

/// A linear RGB float image; row-major, (0, 0) top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// The mean over pixels and channels.
    pub fn mean(&self) -> f64 {
        let s: f64 = self.pixels.iter().flat_map(|p| p.iter()).map(|&v| v as f64).sum();
        s / (3 * self.pixels.len()).max(1) as f64
    }
}

/// What a render did.
#[derive(Clone, Debug, Default)]
pub struct RenderStats {
    /// Samples per pixel (all passes).
    pub spp: u64,
    /// Passes run.
    pub passes: u64,
    /// Rays traced (camera, continuation, shadow, photon).
    pub rays: u64,
    /// Photon paths traced.
    pub photon_paths: u64,
    /// Photon primitives built (all passes).
    pub primitives: u64,
    /// Ray–primitive tests (BVH candidates evaluated).
    pub prim_tests: u64,
    /// Camera samples whose estimate was not finite (dropped, counted here; expected 0).
    pub non_finite: u64,
    /// Wall time of all passes (excluding scene set-up).
    pub elapsed: Duration,
    /// Time spent tracing photons.
    pub photon_time: Duration,
    /// Time spent building primitives and their BVH.
    pub build_time: Duration,
    /// Time to build the scene BVH.
    pub setup: Duration,
    /// The all-medium path lengths the estimators computed.
    pub coverage: LengthSet,
    /// The lengths of the paths through a surface vertex they compute.
    pub surface_coverage: LengthSet,
    /// Whether the render stopped early on request.
    pub interrupted: bool,
    /// The relMSE the image's own noise is expected to give against the
    /// exact image (see [`PassReport::self_rel_mse`]); `None` for one pass.
    pub self_rel_mse: Option<f64>,
}

/// The random stream of photon path `path` of pass `pass`.
fn photon_rng(seed: u64, pass: u64, path: u64) -> Rng {
    Rng::for_sample(mix64(seed ^ 0x7068_6f74_6f6e_7321), pass, path)
}

/// The coverage of a method for the settings' path class.
pub fn coverage(settings: &RenderSettings) -> LengthSet {
    match &settings.method {
        Method::Pt => LengthSet::EMPTY,
        Method::Photons { set, .. } => set
            .coverage(settings.pt.class, settings.pt.max_bounces)
            .intersect(settings.pt.filter.all_medium),
    }
}

/// The lengths of the paths through a surface vertex (see
/// [`psurf_core::pt::PathFilter::surface_first`]) the method computes.
pub fn surface_coverage(settings: &RenderSettings) -> LengthSet {
    match &settings.method {
        Method::Pt => LengthSet::EMPTY,
        Method::Photons { set, .. } => set
            .surface_coverage(settings.pt.class, settings.pt.max_bounces)
            .intersect(settings.pt.filter.surface_first),
    }
}

/// Photon paths traced by the pilot of [`estimate_memory`].
const PILOT_PATHS: u32 = 1024;

/// Bytes per photon primitive for its BVH while it is built: obvhs's input
/// boxes (32), about two nodes of 32 bytes, the index array (4), builder
/// scratch of the same order, and the plane blocks' hot copy; a bound
/// checked against measured peaks (README).
const BVH_BYTES_PER_PRIM: u64 = 192;

/// Safety factor on the extrapolated pilot.
const MEMORY_MARGIN: f64 = 1.25;

/// An estimate of the peak memory of a render, in bytes: the image buffers,
/// and for photon estimators the photon vertices, primitives (twice: built
/// and reordered into BVH order) and BVH of one pass, extrapolated from a
/// pilot of 1024 photon paths traced and built exactly as a pass
/// does (so path lengths, albedo and the set's primitive counts are the
/// scene's own), times a margin of 1.25.
pub fn estimate_memory(loaded: &LoadedScene, settings: &RenderSettings) -> u64 {
    let cam = &loaded.scene.camera;
    let pixels = cam.width as u64 * cam.height as u64;
    // Running sum, pass sum, sum of squares (f64 RGB) and the f32 image.
    let images = pixels * (3 * 3 * 8 + 3 * 4);
    let (set, photons) = match &settings.method {
        Method::Pt => return images,
        Method::Photons { set, photons, .. } => (set, *photons),
    };
    let scene = &loaded.scene;
    let Some(medium) = scene.medium.as_ref().filter(|m| m.sigma_t.max_element() > 0.0) else {
        return images;
    };
    let cov = coverage(settings);
    let surface = surface_coverage(settings);
    if cov.is_empty() && surface.is_empty() {
        return images;
    }
    let prims = scene.primitives();
    let bvh = SceneBvh::new(&prims);
    let cfg = PhotonConfig {
        max_vertices: settings.pt.max_bounces,
        virtual_depth: set.virtual_depth(),
        surface_bounces: !surface.is_empty(),
    };
    let n = photons.min(PILOT_PATHS);
    let rays = AtomicU64::new(0);
    let paths = trace_photons(loaded, &bvh, &cfg, settings.seed ^ 0x7069_6c6f_7400, 0, n, &rays);
    let built = build_primitives(set, &paths, &scene.lights, medium, cov);
    let per_path = (paths.vertices.len() * core::mem::size_of::<psurf_core::photon::PhotonVertex>()
        + paths.starts.len() * 4
        + paths.bounces.len() * core::mem::size_of::<psurf_core::photon::Bounce>()
        + 2 * built.bytes()) as f64
        + (built.len() as u64 * BVH_BYTES_PER_PRIM) as f64;
    images + (per_path / n.max(1) as f64 * photons as f64 * MEMORY_MARGIN) as u64
}

/// The default `--max-memory`: half the physical memory (Linux
/// `/proc/meminfo`), or 8 GiB where that cannot be read.
pub fn default_memory_limit() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024 / 2)
        })
        .unwrap_or(8 << 30)
}

/// `bytes` as GiB, MiB or KiB.
pub fn format_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.2} GiB", b / (1u64 << 30) as f64)
    } else if b >= (1u64 << 20) as f64 {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    } else {
        format!("{:.1} KiB", b / 1024.0)
    }
}

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Everything that decides what a render converges to and how its passes
/// are sampled, except the seed and the passes rendered: the psurf version,
/// a hash of the whole scene, the path class and filter, the method and the
/// samples per pass. Renders with equal keys may be merged (`psurf merge`).
pub fn settings_key(scene: &LoadedScene, settings: &RenderSettings) -> String {
    let cam = &scene.scene.camera;
    format!(
        "psurf {}; scene {:016x}; {}x{}; {:?}; {:?}; spp {}",
        env!("CARGO_PKG_VERSION"),
        fnv1a(format!("{:?}", scene.scene).as_bytes()),
        cam.width,
        cam.height,
        settings.pt,
        settings.method,
        settings.spp
    )
}

/// Renders an image.
pub fn render(scene: &LoadedScene, settings: &RenderSettings) -> Result<(Image, RenderStats), String> {
    render_with_progress(scene, settings, |_| {})
}

/// What a render has after one more pass (for error-against-time reports).
pub struct PassReport<'a> {
    /// Passes done.
    pub passes: u64,
    /// Wall time since the first pass started.
    pub elapsed: Duration,
    /// Photon paths traced so far.
    pub photon_paths: u64,
    /// Camera samples per pixel so far.
    pub spp: u64,
    /// The image so far (the mean of all passes).
    pub image: &'a Image,
    /// The image mean of each pass alone, in order.
    pub pass_means: &'a [f64],
    /// Rays traced so far.
    pub rays: u64,
    /// The relMSE that the image's own noise is expected to give against the
    /// exact image: the mean over pixels and channels of s²/(n (m² + 0.01)),
    /// with m the pixel's mean and s² its sample variance over the n passes.
    /// `None` after one pass. A reference's own error, to subtract from the
    /// relMSE of images compared against it.
    pub self_rel_mse: Option<f64>,
}

/// Renders an image, calling `on_pass` after every pass.
pub fn render_with_progress(
    scene: &LoadedScene,
    settings: &RenderSettings,
    on_pass: impl FnMut(&PassReport) + Send,
) -> Result<(Image, RenderStats), String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| format!("cannot start {} threads: {e}", settings.threads))?;
    pool.install(|| render_in_pool(scene, settings, on_pass))
}

/// The mean image of `sum` over `spp` samples per pixel.
fn mean_image(sum: &[[f64; 3]], spp: u64, width: u32, height: u32) -> Image {
    let inv = 1.0 / spp.max(1) as f64;
    Image {
        width,
        height,
        pixels: sum
            .iter()
            .map(|p| [(p[0] * inv) as f32, (p[1] * inv) as f32, (p[2] * inv) as f32])
            .collect(),
    }
}

/// The expected relMSE of the mean of `n` passes from its own noise (see
/// [`PassReport::self_rel_mse`]), from the sums of the pixels' samples and of
/// their squared pass means.
fn self_rel_mse(sum: &[[f64; 3]], sum_sq: &[[f64; 3]], n: u64, spp: u64) -> Option<f64> {
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mut acc = 0.0;
    for (s, q) in sum.iter().zip(sum_sq) {
        for c in 0..3 {
            let m = s[c] / (nf * spp.max(1) as f64);
            let var = ((q[c] - nf * m * m) / (nf - 1.0)).max(0.0);
            acc += var / nf / (m * m + 0.01);
        }
    }
    Some(acc / (3 * sum.len()).max(1) as f64)
}

/// Traces `n` photon paths of one pass in parallel (in path order).
fn trace_photons(
    scene: &LoadedScene,
    bvh: &SceneBvh,
    cfg: &PhotonConfig,
    seed: u64,
    pass: u64,
    n: u32,
    rays: &AtomicU64,
) -> PhotonPaths {
    const CHUNK: u32 = 256;
    let chunks: Vec<PhotonPaths> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = PhotonPaths::new();
            let mut buf = Vec::new();
            let mut bounce = None;
            let mut local_rays = 0;
            for p in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let mut rng = photon_rng(seed, pass, p as u64);
                trace_path_with(&scene.scene, bvh, cfg, &mut rng, &mut buf, &mut bounce, &mut local_rays);
                out.push_path_with(&buf, bounce);
            }
            rays.fetch_add(local_rays, Ordering::Relaxed);
            out
        })
        .collect();
    let mut all = PhotonPaths::new();
    for c in &chunks {
        all.append(c);
    }
    all
}

fn render_in_pool(
    loaded: &LoadedScene,
    settings: &RenderSettings,
    mut on_pass: impl FnMut(&PassReport),
) -> Result<(Image, RenderStats), String> {
    let t_setup = Instant::now();
    let scene = &loaded.scene;
    let scene_prims = scene.primitives();
    let bvh = SceneBvh::new(&scene_prims);
    // Moved photon segments have both ends in the medium: only surfaces
    // reaching into the medium box can block them.
    let occluders = Occluders::new(&SceneBvh::interior_primitives(
        &scene_prims,
        scene.medium.as_ref().and_then(|m| m.bounds.as_ref()),
    ));
    let mut stats = RenderStats {
        setup: t_setup.elapsed(),
        coverage: coverage(settings),
        surface_coverage: surface_coverage(settings),
        ..RenderStats::default()
    };
    let (set, photons, only) = match &settings.method {
        Method::Pt => (None, 0, false),
        Method::Photons { set, photons, only } => (Some(set), *photons, *only),
    };
    // The photon pass is needed only if the set computes some path of the class in this medium.
    let medium = scene.medium.as_ref().filter(|m| m.sigma_t.max_element() > 0.0);
    let covers = !stats.coverage.is_empty() || !stats.surface_coverage.is_empty();
    let active_set = set.filter(|_| covers && medium.is_some() && photons > 0);
    if active_set.is_none() {
        stats.coverage = LengthSet::EMPTY;
        stats.surface_coverage = LengthSet::EMPTY;
    }
    let mut pt_cfg = settings.pt;
    if active_set.is_some() {
        pt_cfg.filter = PathFilter {
            all_medium: stats.coverage.complement().intersect(settings.pt.filter.all_medium),
            surface_first: stats
                .surface_coverage
                .complement()
                .intersect(settings.pt.filter.surface_first),
            other: settings.pt.filter.other,
        };
    }
    let run_pt = !(only && set.is_some());
    let pt = PathTracer::new(scene, &bvh, pt_cfg);
    let photon_cfg = PhotonConfig {
        max_vertices: settings.pt.max_bounces,
        virtual_depth: active_set.map_or(0, EstimatorSet::virtual_depth),
        surface_bounces: !stats.surface_coverage.is_empty(),
    };

    let cam = &scene.camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut sum = vec![[0.0f64; 3]; w * h];
    // Per pass: the pixels' sample sums, and over passes the sum of squared
    // pass means (for the image's own error estimate).
    let mut pass_sum = vec![[0.0f64; 3]; w * h];
    let mut sum_sq = vec![[0.0f64; 3]; w * h];
    let rays = AtomicU64::new(0);
    let tests = AtomicU64::new(0);
    let non_finite = AtomicU64::new(0);
    let start = Instant::now();
    let spp = settings.spp as u64;
    let mut pass = 0u64;
    let mut pass_means = Vec::new();
    loop {
        let index = settings.first_pass + pass;
        // Photon pass.
        let photon_bvh = if let (Some(set), Some(medium)) = (active_set, medium) {
            let t0 = Instant::now();
            let paths = trace_photons(loaded, &bvh, &photon_cfg, settings.seed, index, photons, &rays);
            stats.photon_time += t0.elapsed();
            stats.photon_paths += paths.traced;
            let t1 = Instant::now();
            let prims = build_primitives(set, &paths, &scene.lights, medium, stats.coverage);
            stats.primitives += prims.len() as u64;
            let pb = PhotonBvh::new(prims);
            stats.build_time += t1.elapsed();
            Some((paths, pb))
        } else {
            None
        };

        // Camera pass: bands of TILE_H rows; with packets, tiles of 4x2 pixels.
        let (s0, s1) = (index * spp, (index + 1) * spp);
        // One task: the rows y0 .. y0 + TILE_H (cut at the image's edge) and
        // columns xa .. xb of the camera pass, into `part` (row-major).
        let render_part = |y0: usize, xa: usize, xb: usize, part: &mut [[f64; 3]]| {
            let mut counters = EvalCounters::default();
            let mut local_rays = 0u64;
            let mut local_bad = 0u64;
            let ctx = match (&photon_bvh, active_set, medium) {
                (Some((paths, _)), Some(set), Some(medium)) => Some(EvalContext {
                    set,
                    medium,
                    vertices: &paths.vertices,
                    geometry: &occluders,
                }),
                _ => None,
            };
            let pw = xb - xa;
            let band_h = part.len() / pw;
            let estimate = ctx.as_ref().zip(photon_bvh.as_ref().map(|(_, pb)| pb));
            let mut add = |acc: &mut [f64; 3], l: Rgb| {
                if l.is_finite() {
                    for c in 0..3 {
                        acc[c] += l[c] as f64;
                    }
                } else {
                    local_bad += 1;
                }
            };
            for x0 in (xa..xb).step_by(TILE_W) {
                // The tile's pixels, lane = ty * tile width + tx (partial tiles at the edges).
                let tw = TILE_W.min(xb - x0);
                let n = tw * band_h;
                let pixel = |k: usize| (x0 + k % tw, y0 + k / tw);
                for s in s0..s1 {
                    let mut rngs: [Rng; LANES] = core::array::from_fn(|k| {
                        let (x, y) = pixel(k.min(n - 1));
                        Rng::for_sample(settings.seed, (y * w + x) as u64, s)
                    });
                    let cam_rays: [Ray; LANES] = core::array::from_fn(|k| {
                        let (x, y) = pixel(k.min(n - 1));
                        let [jx, jy] = rngs[k].uniform2();
                        cam.ray(x as f32 + jx, y as f32 + jy)
                    });
                    let mut l = [Rgb::ZERO; LANES];
                    if let Some((ctx, pb)) = estimate {
                        let mut segs = [None; LANES];
                        for k in 0..n {
                            local_rays += 1;
                            let t_surf = bvh
                                .intersect(&cam_rays[k], f32::INFINITY)
                                .map_or(f32::INFINITY, |h| h.t);
                            segs[k] = Segment::in_medium(ctx.medium, cam_rays[k], t_surf);
                        }
                        if settings.simd {
                            l = pb.radiance8(ctx, &segs, &mut counters);
                        } else {
                            for (lk, seg) in l.iter_mut().zip(&segs) {
                                if let Some(seg) = seg {
                                    *lk = pb.radiance_scalar(ctx, seg, &mut counters);
                                }
                            }
                        }
                    }
                    for k in 0..n {
                        let (x, y) = pixel(k);
                        let mut lk = l[k];
                        if run_pt {
                            lk += pt.radiance(cam_rays[k], &mut rngs[k], &mut local_rays);
                        }
                        add(&mut part[(y - y0) * pw + x - xa], lk);
                    }
                }
            }
            rays.fetch_add(local_rays + counters.rays, Ordering::Relaxed);
            tests.fetch_add(counters.tests, Ordering::Relaxed);
            non_finite.fetch_add(local_bad, Ordering::Relaxed);
        };
        pass_sum.iter_mut().for_each(|p| *p = [0.0; 3]);
        pass_sum
            .par_chunks_mut(TILE_H * w)
            .enumerate()
            .for_each(|(band, rows)| {
                let band_h = rows.len() / w;
                let parts: Vec<(usize, Vec<[f64; 3]>)> = (0..w.div_ceil(TASK_W))
                    .into_par_iter()
                    .map(|t| {
                        let xa = t * TASK_W;
                        let xb = (xa + TASK_W).min(w);
                        let mut part = vec![[0.0f64; 3]; band_h * (xb - xa)];
                        render_part(band * TILE_H, xa, xb, &mut part);
                        (xa, part)
                    })
                    .collect();
                for (xa, part) in parts {
                    let pw = part.len() / band_h;
                    for (y, src) in part.chunks(pw).enumerate() {
                        rows[y * w + xa..y * w + xa + pw].copy_from_slice(src);
                    }
                }
            });
        pass += 1;
        {
            let inv = 1.0 / spp.max(1) as f64;
            let mut total = 0.0;
            for ((acc, sq), p) in sum.iter_mut().zip(&mut sum_sq).zip(&pass_sum) {
                for c in 0..3 {
                    acc[c] += p[c];
                    sq[c] += (p[c] * inv) * (p[c] * inv);
                    total += p[c];
                }
            }
            pass_means.push(total * inv / (3 * w * h) as f64);
            stats.self_rel_mse = self_rel_mse(&sum, &sum_sq, pass, spp);
            let image = mean_image(&sum, pass * spp, cam.width, cam.height);
            on_pass(&PassReport {
                passes: pass,
                elapsed: start.elapsed(),
                photon_paths: stats.photon_paths,
                spp: pass * spp,
                image: &image,
                pass_means: &pass_means,
                rays: rays.load(Ordering::Relaxed),
                self_rel_mse: stats.self_rel_mse,
            });
        }
        if settings.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
            stats.interrupted = true;
            break;
        }
        match settings.passes {
            Passes::Count(n) if pass >= n as u64 => break,
            Passes::Time(t) if start.elapsed() >= t => break,
            _ => {}
        }
    }
    stats.elapsed = start.elapsed();
    stats.passes = pass;
    stats.spp = pass * spp;
    stats.rays = rays.into_inner();
    stats.prim_tests = tests.into_inner();
    stats.non_finite = non_finite.into_inner();
    Ok((mean_image(&sum, stats.spp, cam.width, cam.height), stats))
}
