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
//!
//! A pass has three sizes ([`PassSize`]): its photon paths, the camera
//! samples per pixel that evaluate the photon estimators on them, and the
//! camera samples per pixel of the path-traced complement. The two parts of
//! a pixel are averaged apart, each over its own samples. Under a time
//! budget ([`Passes::Time`]) the sizes the user left free are chosen by
//! [`crate::budget`] from pilot passes that are not part of the image.

use crate::scene_file::LoadedScene;
use psurf_core::Rgb;
use psurf_core::estimator::{EstimatorSet, EvalContext, Segment, build_primitives};
use psurf_core::geometry::Ray;
use psurf_core::lanes::LaneSet;
use psurf_core::photon::{PhotonConfig, PhotonPaths, trace_path_with};
use psurf_core::pt::{LengthSet, PathFilter, PathTracer, PtConfig};
use psurf_core::rng::{Rng, mix64};
use psurf_core::scene::{Scene, SceneGeometry, SurfaceHit};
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
    /// Camera samples per pixel per pass (of the photon estimators; of the
    /// path tracer for [`Method::Pt`]).
    pub spp: u32,
    /// Camera samples per pixel per pass of the path-traced complement of a
    /// photon render; `None`: `spp`.
    pub spp_pt: Option<u32>,
    /// Pass budget.
    pub passes: Passes,
    /// Under [`Passes::Time`]: which pass sizes the budget chooses, when it
    /// started counting and the memory a pass may take.
    pub budget: Budget,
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

/// What a time budget decides besides the number of passes.
#[derive(Clone, Debug)]
pub struct Budget {
    /// Choose the photon paths per pass (else `Method::Photons::photons`).
    pub choose_photons: bool,
    /// Choose the camera samples per pass (else `spp` and `spp_pt`).
    pub choose_spp: bool,
    /// Choose the complement's camera samples per pass (else `spp_pt`, or
    /// `spp` when that is `None`).
    pub choose_spp_pt: bool,
    /// Pass sizes already chosen (by `auto`'s pilot): used as they are.
    pub plan: Option<PassSize>,
    /// When the budget started: the command's start; `None`: when the render starts.
    pub started: Option<Instant>,
    /// The most photon paths a pass may have (from the memory check).
    pub max_photons: u32,
    /// Share of the budget the pilot of a split may take.
    pub pilot_share: f64,
}

impl Default for Budget {
    /// Every size as given, the budget counted from the render's start.
    fn default() -> Self {
        Budget {
            choose_photons: false,
            choose_spp: false,
            choose_spp_pt: false,
            plan: None,
            started: None,
            max_photons: u32::MAX,
            pilot_share: 0.05,
        }
    }
}

impl Budget {
    /// Whether the budget chooses some size.
    pub fn chooses(&self) -> bool {
        self.plan.is_none() && (self.choose_photons || self.choose_spp || self.choose_spp_pt)
    }
}

/// The sizes of one pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PassSize {
    /// Photon paths (0 without photon estimators).
    pub photons: u32,
    /// Camera samples per pixel of the photon estimators (0 without them).
    pub spp: u32,
    /// Camera samples per pixel of the path tracer (the complement, or the
    /// whole image for [`Method::Pt`]; 0 when it computes nothing).
    pub spp_pt: u32,
}

impl PassSize {
    /// Camera sample streams a pass uses per pixel.
    pub fn stride(&self) -> u32 {
        self.spp.max(self.spp_pt)
    }
}

impl core::fmt::Display for PassSize {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.photons == 0 {
            write!(f, "{} pt spp", self.spp_pt)
        } else {
            write!(
                f,
                "{} photon paths, {} spp for the estimators, {} spp for the path tracer",
                self.photons, self.spp, self.spp_pt
            )
        }
    }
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
    /// A render of `method` with `spp` camera samples per pass (the
    /// complement's too) for `passes`: every size as given, seed 0 from pass
    /// 0, one thread per core, packets on, no stop flag. Callers change the
    /// rest with struct update syntax.
    pub fn new(pt: PtConfig, method: Method, spp: u32, passes: Passes) -> Self {
        RenderSettings {
            pt,
            method,
            spp,
            spp_pt: None,
            passes,
            budget: Budget::default(),
            seed: 0,
            first_pass: 0,
            threads: 0,
            simd: true,
            stop: None,
        }
    }

    /// Path-tracer settings with `spp` samples in one pass.
    pub fn pt(pt: PtConfig, spp: u32, seed: u64) -> Self {
        RenderSettings {
            seed,
            ..RenderSettings::new(pt, Method::Pt, spp, Passes::Count(1))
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
    /// Samples per pixel (all passes; of the photon estimators in a photon
    /// render, of the path tracer for [`Method::Pt`]).
    pub spp: u64,
    /// Samples per pixel of the path-traced complement of a photon render (all passes).
    pub spp_pt: u64,
    /// The sizes of the image's passes.
    pub size: PassSize,
    /// The split a budget chose, with its pilot; `None` when nothing was chosen.
    pub split: Option<crate::budget::Split>,
    /// Why the render spent less or more than its budget, if it did.
    pub budget_note: Option<String>,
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
    /// Wall time of all passes (excluding scene set-up); under a time
    /// budget, from the budget's start (set-up and pilot included).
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

/// The path tracer's filter of exactly the paths the method computes on
/// `scene` (what a split render is checked against): the estimators'
/// all-medium lengths, their surface-vertex lengths from
/// [`psurf_core::estimator::surface_first_min`] on, and nothing else.
pub fn computed_paths(settings: &RenderSettings, scene: &Scene) -> PathFilter {
    let surface_first = surface_coverage(settings);
    PathFilter {
        all_medium: coverage(settings),
        surface_first,
        other: false,
        surface_first_min: surface_first_min(surface_first, scene.medium.as_ref()),
    }
}

/// Where the set computes paths through a surface vertex (`surface`), the
/// shortest bounce-to-merge segment it computes; 0 elsewhere.
fn surface_first_min(surface: LengthSet, medium: Option<&psurf_core::medium::Medium>) -> f32 {
    match medium {
        Some(m) if !surface.is_empty() => psurf_core::estimator::surface_first_min(m),
        _ => 0.0,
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

/// Photon paths traced by the sample of [`memory_model`].
const PILOT_PATHS: u32 = 1024;

/// Bytes per photon primitive for its BVH while it is built: obvhs's input
/// boxes (32), about two nodes of 32 bytes, the index array (4), builder
/// scratch of the same order, and the plane blocks' hot copy; a bound
/// checked against measured peaks (docs/bad-input.md).
const BVH_BYTES_PER_PRIM: u64 = 192;

/// Safety factor on the extrapolated pilot.
const MEMORY_MARGIN: f64 = 1.25;

/// Bytes per pixel of the image buffers: the running sums of both parts
/// and of the squared pass estimates, a pass's buffer (both parts and their
/// squares), the pilot's sums (f64 RGB each) and the f32 image.
const IMAGE_BYTES_PER_PIXEL: u64 = (3 + 4 + 5) * 3 * 8 + 3 * 4;

/// The peak memory of a render as a function of its photon paths per pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryModel {
    /// The image buffers, in bytes.
    pub images: u64,
    /// Bytes per photon path of one pass (vertices, primitives twice: built
    /// and reordered into BVH order, and the BVH), with the margin.
    pub per_path: f64,
}

impl MemoryModel {
    /// The estimate for `photons` paths per pass, in bytes.
    pub fn bytes(&self, photons: u32) -> u64 {
        self.images + (self.per_path * photons as f64) as u64
    }

    /// The most photon paths per pass under `limit` bytes (0 if even the
    /// images do not fit; `u32::MAX` when paths take no memory).
    pub fn max_photons(&self, limit: u64) -> u32 {
        if self.images > limit {
            return 0;
        }
        if self.per_path <= 0.0 {
            return u32::MAX;
        }
        ((limit - self.images) as f64 / self.per_path).min(u32::MAX as f64) as u32
    }
}

/// The memory model of a render: the image buffers, and for photon
/// estimators the photon vertices, primitives (twice: built and reordered
/// into BVH order) and BVH of one pass per photon path, measured on a pilot
/// of 1024 photon paths traced and built exactly as a pass does (so path
/// lengths, albedo and the set's primitive counts are the scene's own),
/// times a margin of 1.25.
pub fn memory_model(loaded: &LoadedScene, settings: &RenderSettings) -> MemoryModel {
    let cam = &loaded.scene.camera;
    let pixels = cam.width as u64 * cam.height as u64;
    let images = MemoryModel {
        images: pixels * IMAGE_BYTES_PER_PIXEL,
        per_path: 0.0,
    };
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
    let bvh = &loaded.setup().bvh;
    let cfg = PhotonConfig {
        max_vertices: settings.pt.max_bounces,
        virtual_depth: set.virtual_depth(),
        surface_bounces: !surface.is_empty(),
    };
    let n = if settings.budget.choose_photons {
        PILOT_PATHS
    } else {
        photons.min(PILOT_PATHS)
    };
    let rays = AtomicU64::new(0);
    let paths = trace_photons(loaded, bvh, &cfg, settings.seed ^ 0x7069_6c6f_7400, 0, n, &rays);
    let built = build_primitives(set, &paths, &scene.lights, medium, cov);
    let bytes = (paths.vertices.len() * core::mem::size_of::<psurf_core::photon::PhotonVertex>()
        + paths.starts.len() * 4
        + paths.bounces.len() * core::mem::size_of::<psurf_core::photon::Bounce>()
        + 2 * built.bytes()) as f64
        + (built.len() as u64 * BVH_BYTES_PER_PRIM) as f64;
    MemoryModel {
        images: images.images,
        per_path: bytes / n.max(1) as f64 * MEMORY_MARGIN,
    }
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

/// Folds `bytes` into the FNV-1a hash `h`.
fn fnv1a(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h = (*h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
}

/// Folds the bits of `v` into `h`.
fn fnv1a_f32s(h: &mut u64, v: &[f32]) {
    for x in v {
        fnv1a(h, &x.to_bits().to_le_bytes());
    }
}

/// Folds a shape's kind and floats into `h`.
fn hash_shape(h: &mut u64, s: &psurf_core::geometry::Shape) {
    use psurf_core::geometry::Shape;
    match *s {
        Shape::Quad { corner, edge_u, edge_v } => {
            fnv1a(h, &[0]);
            for v in [corner, edge_u, edge_v] {
                fnv1a_f32s(h, &v.to_array());
            }
        }
        Shape::Triangle { p } => {
            fnv1a(h, &[1]);
            for v in p {
                fnv1a_f32s(h, &v.to_array());
            }
        }
        Shape::Sphere { center, radius } => {
            fnv1a(h, &[2]);
            fnv1a_f32s(h, &[center.x, center.y, center.z, radius]);
        }
    }
}

/// A hash of everything in `scene` (FNV-1a): the camera, medium and point
/// and spot lights through their `Debug` text, shapes and albedos by their
/// floats' bits (formatting 200k triangles' floats took 2.5% of a render).
pub fn scene_hash(scene: &psurf_core::scene::Scene) -> u64 {
    use psurf_core::light::Light;
    use psurf_core::scene::Material;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    fnv1a(&mut h, format!("{:?} {:?}", scene.camera, scene.medium).as_bytes());
    for light in &scene.lights {
        match light {
            Light::Area(a) => {
                fnv1a(&mut h, format!("area {:?} {}", a.radiance, a.shapes.len()).as_bytes());
                for s in &a.shapes {
                    hash_shape(&mut h, s);
                }
            }
            other => fnv1a(&mut h, format!("{other:?}").as_bytes()),
        }
    }
    for p in &scene.surfaces {
        hash_shape(&mut h, &p.shape);
        match p.material {
            Material::Diffuse(a) => {
                fnv1a(&mut h, &[0]);
                fnv1a_f32s(&mut h, &a.to_array());
            }
            Material::Emitter { light, shape } => {
                fnv1a(&mut h, &[1]);
                fnv1a(&mut h, &light.to_le_bytes());
                fnv1a(&mut h, &shape.to_le_bytes());
            }
        }
    }
    h
}

/// Everything that decides what a render converges to and how its passes
/// are sampled, except the seed, the passes rendered and their sizes: the
/// psurf version, a hash of the whole scene, the path class and filter, the
/// method and estimator set. Renders with equal keys may be merged (`psurf
/// merge`, which weights them by their samples).
pub fn settings_key(scene: &LoadedScene, settings: &RenderSettings) -> String {
    let cam = &scene.scene.camera;
    let method = match &settings.method {
        Method::Pt => "pt".to_owned(),
        Method::Photons { set, only, .. } => format!("{set:?}; only {only}"),
    };
    format!(
        "psurf {}; scene {:016x}; {}x{}; {:?}; {method}",
        env!("CARGO_PKG_VERSION"),
        scene_hash(&scene.scene),
        cam.width,
        cam.height,
        settings.pt,
    )
}

/// Why a render (or a measurement of pilots) could not run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RenderError {
    /// The pool of worker threads did not start.
    Threads {
        /// The threads asked for (0: one per core).
        threads: usize,
        /// What the system said.
        message: String,
    },
}

impl core::fmt::Display for RenderError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RenderError::Threads { threads, message } => write!(f, "cannot start {threads} threads: {message}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// A rayon pool of `threads` workers (0: one per core).
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, RenderError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RenderError::Threads {
            threads,
            message: e.to_string(),
        })
}

/// Renders an image.
pub fn render(scene: &LoadedScene, settings: &RenderSettings) -> Result<(Image, RenderStats), RenderError> {
    render_with_progress(scene, settings, |_| {})
}

/// What a render has after one more pass (for error-against-time reports).
pub struct PassReport<'a> {
    /// Passes done.
    pub passes: u64,
    /// Wall time since the first pass started; under a time budget, since
    /// the budget started (set-up and pilot included).
    pub elapsed: Duration,
    /// Photon paths traced so far.
    pub photon_paths: u64,
    /// Camera samples per pixel so far (of the photon estimators in a photon
    /// render, of the path tracer for [`Method::Pt`]).
    pub spp: u64,
    /// Camera samples per pixel of the path-traced complement so far.
    pub spp_pt: u64,
    /// The sizes of the image's passes.
    pub size: PassSize,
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
) -> Result<(Image, RenderStats), RenderError> {
    Ok(thread_pool(settings.threads)?.install(|| render_in_pool(scene, settings, on_pass)))
}

/// The samples of one pixel in one pass: the sums of the photon estimators'
/// and of the path tracer's camera samples, and of their squares (for the
/// pilot's within-pass variances).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelAcc {
    /// Sum of the photon estimators' samples.
    pub photon: [f64; 3],
    /// Sum of their squares.
    pub photon_sq: [f64; 3],
    /// Sum of the path tracer's samples.
    pub pt: [f64; 3],
    /// Sum of their squares.
    pub pt_sq: [f64; 3],
}

/// What a scene's renders share: its BVH and the occluders of moved photon
/// segments, built once per loaded scene ([`LoadedScene::setup`]): the
/// memory model, the measured `auto`'s pilot and the render use the same.
pub struct SceneSetup {
    /// The scene's BVH.
    pub bvh: std::sync::Arc<SceneBvh>,
    /// The surfaces that reach into the medium box.
    pub occluders: Occluders,
    /// Time taken to build both.
    pub time: Duration,
}

impl SceneSetup {
    /// Builds the BVH and occluders of `loaded`.
    pub fn new(loaded: &LoadedScene) -> Self {
        let t = Instant::now();
        let scene = &loaded.scene;
        let prims = scene.primitives();
        let bvh = std::sync::Arc::new(SceneBvh::new(&prims));
        // Moved photon segments have both ends in the medium: only surfaces
        // reaching into the medium box can block them. Where those are all
        // of them (a room in fog), the occluders go through the same BVH.
        let interior = SceneBvh::interior_primitives(&prims, scene.medium.as_ref().and_then(|m| m.bounds.as_ref()));
        let occluders = if interior.len() == prims.len() {
            Occluders::shared(&bvh)
        } else {
            Occluders::new(&interior)
        };
        SceneSetup {
            bvh,
            occluders,
            time: t.elapsed(),
        }
    }
}

/// How long the parts of one pass took.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// The pass's sizes.
    pub size: PassSize,
    /// Wall time of the whole pass, in seconds.
    pub wall: f64,
    /// Tracing photons and building their primitives and BVH (wall), in seconds.
    pub photon: f64,
    /// The photon estimators' share of the camera pass (wall), in seconds.
    pub eval: f64,
    /// The path tracer's share of the camera pass (wall), in seconds.
    pub pt: f64,
    /// The factor `eval` and `pt` were scaled by from a sparse pass to the
    /// whole image (1 for a full pass).
    pub scale: f64,
}

/// Whether pixel (x, y) is rendered by a pass of sparsity `sparse` (see
/// [`Renderer::pass`]).
pub fn in_sparse(x: usize, y: usize, sparse: usize) -> bool {
    let k = sparse.max(1);
    (y / TILE_H).is_multiple_of(k) && (x / TASK_W).is_multiple_of(k)
}

/// One method's renderer over a scene set-up: the path tracer with the
/// complement's filter, the estimator set and the photon settings.
pub struct Renderer<'a> {
    loaded: &'a LoadedScene,
    settings: &'a RenderSettings,
    setup: &'a SceneSetup,
    pt: PathTracer<'a, SceneBvh>,
    active_set: Option<&'a EstimatorSet>,
    medium: Option<&'a psurf_core::medium::Medium>,
    photon_cfg: PhotonConfig,
    coverage: LengthSet,
    surface_coverage: LengthSet,
    run_pt: bool,
    /// Rays traced.
    pub rays: AtomicU64,
    /// Ray–primitive tests.
    pub tests: AtomicU64,
    /// Camera samples whose value was not finite (dropped).
    pub non_finite: AtomicU64,
}

/// The photon paths and primitives of one pass.
type PhotonPass = (PhotonPaths, PhotonBvh);

impl<'a> Renderer<'a> {
    /// The renderer of `settings` over `setup`.
    pub fn new(loaded: &'a LoadedScene, settings: &'a RenderSettings, setup: &'a SceneSetup) -> Self {
        let scene = &loaded.scene;
        let mut cov = coverage(settings);
        let mut surface = surface_coverage(settings);
        let (set, photons, only) = match &settings.method {
            Method::Pt => (None, 0, false),
            Method::Photons { set, photons, only } => (Some(set), *photons, *only),
        };
        // The photon pass is needed only if the set computes some path of the class in this medium.
        let medium = scene.medium.as_ref().filter(|m| m.sigma_t.max_element() > 0.0);
        let covers = !cov.is_empty() || !surface.is_empty();
        let active_set = set.filter(|_| covers && medium.is_some() && (photons > 0 || settings.budget.chooses()));
        if active_set.is_none() {
            cov = LengthSet::EMPTY;
            surface = LengthSet::EMPTY;
        }
        let mut pt_cfg = settings.pt;
        if active_set.is_some() {
            pt_cfg.filter = PathFilter {
                all_medium: cov.complement().intersect(settings.pt.filter.all_medium),
                surface_first: surface.complement().intersect(settings.pt.filter.surface_first),
                other: settings.pt.filter.other,
                // The surface-vertex estimators leave the paths whose bounce
                // is nearest the merge vertex to the path tracer.
                surface_first_min: surface_first_min(surface, medium),
            };
        }
        let run_pt = !(complement_empty(&pt_cfg) || only && set.is_some());
        Renderer {
            loaded,
            settings,
            setup,
            pt: PathTracer::new(scene, &setup.bvh, pt_cfg),
            active_set,
            medium,
            photon_cfg: PhotonConfig {
                max_vertices: settings.pt.max_bounces,
                virtual_depth: active_set.map_or(0, EstimatorSet::virtual_depth),
                surface_bounces: !surface.is_empty(),
            },
            coverage: cov,
            surface_coverage: surface,
            run_pt,
            rays: AtomicU64::new(0),
            tests: AtomicU64::new(0),
            non_finite: AtomicU64::new(0),
        }
    }

    /// Whether a pass traces photons.
    pub fn has_photons(&self) -> bool {
        self.active_set.is_some()
    }

    /// Whether the path tracer computes some path (the whole class, or a
    /// non-empty complement).
    pub fn runs_pt(&self) -> bool {
        self.run_pt
    }

    /// The all-medium lengths the estimators compute.
    pub fn coverage(&self) -> LengthSet {
        self.coverage
    }

    /// The surface-vertex lengths the estimators compute.
    pub fn surface_coverage(&self) -> LengthSet {
        self.surface_coverage
    }

    /// The image width in pixels.
    pub fn width(&self) -> usize {
        self.loaded.scene.camera.width as usize
    }

    /// The pixel count.
    pub fn pixels(&self) -> usize {
        let cam = &self.loaded.scene.camera;
        cam.width as usize * cam.height as usize
    }

    /// `size` as this renderer runs it: no photon part without a photon pass,
    /// no path-tracer part when it computes nothing.
    pub fn effective(&self, size: PassSize) -> PassSize {
        if self.has_photons() {
            PassSize {
                photons: size.photons.max(1),
                spp: size.spp.max(1),
                spp_pt: if self.run_pt { size.spp_pt.max(1) } else { 0 },
            }
        } else {
            PassSize {
                photons: 0,
                spp: 0,
                spp_pt: if self.run_pt { size.spp_pt.max(1) } else { 0 },
            }
        }
    }

    /// Renders pass `index` of the streams of `seed` at `size` into `out`
    /// (one entry per pixel, overwritten); adds photon counts to `stats`.
    /// With `sparse` = k > 1 only the pixels where [`in_sparse`] holds are
    /// rendered (one task in k across and one band in k down; the others
    /// are zero), and the camera pass's times are scaled to the whole image
    /// (for pilots).
    pub fn pass(
        &self,
        seed: u64,
        index: u64,
        size: PassSize,
        sparse: usize,
        out: &mut [PixelAcc],
        stats: &mut RenderStats,
    ) -> PassTimes {
        let sparse = sparse.max(1);
        let t_pass = Instant::now();
        let size = self.effective(size);
        let scene = &self.loaded.scene;
        let photon_pass: Option<PhotonPass> = match (self.active_set, self.medium) {
            (Some(set), Some(medium)) => {
                let t0 = Instant::now();
                let paths = trace_photons(
                    self.loaded,
                    &self.setup.bvh,
                    &self.photon_cfg,
                    seed,
                    index,
                    size.photons,
                    &self.rays,
                );
                stats.photon_time += t0.elapsed();
                stats.photon_paths += paths.traced;
                let t1 = Instant::now();
                let prims = build_primitives(set, &paths, &scene.lights, medium, self.coverage);
                stats.primitives += prims.len() as u64;
                let pb = PhotonBvh::new(prims);
                stats.build_time += t1.elapsed();
                Some((paths, pb))
            }
            _ => None,
        };
        let photon_secs = t_pass.elapsed().as_secs_f64();
        let t_cam = Instant::now();
        let eval_ns = AtomicU64::new(0);
        let pt_ns = AtomicU64::new(0);
        let w = scene.camera.width as usize;
        let rendered = AtomicU64::new(0);
        out.par_chunks_mut(TILE_H * w).enumerate().for_each(|(band, rows)| {
            let band_h = rows.len() / w;
            if !band.is_multiple_of(sparse) {
                rows.fill(PixelAcc::default());
                return;
            }
            let parts: Vec<(usize, Vec<PixelAcc>)> = (0..w.div_ceil(TASK_W))
                .into_par_iter()
                .map(|t| {
                    let xa = t * TASK_W;
                    let xb = (xa + TASK_W).min(w);
                    let mut part = vec![PixelAcc::default(); band_h * (xb - xa)];
                    if !t.is_multiple_of(sparse) {
                        return (xa, part);
                    }
                    rendered.fetch_add(1, Ordering::Relaxed);
                    let (e, p) = self.render_part(
                        photon_pass.as_ref(),
                        seed,
                        index,
                        size,
                        band * TILE_H,
                        xa,
                        xb,
                        &mut part,
                    );
                    eval_ns.fetch_add(e, Ordering::Relaxed);
                    pt_ns.fetch_add(p, Ordering::Relaxed);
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
        let cam_secs = t_cam.elapsed().as_secs_f64();
        let (e, p) = (eval_ns.into_inner() as f64, pt_ns.into_inner() as f64);
        let eval_share = if e + p > 0.0 { e / (e + p) } else { 0.0 };
        let h = scene.camera.height as usize;
        let tasks = (h.div_ceil(TILE_H) * w.div_ceil(TASK_W)) as f64;
        let scale = tasks / rendered.into_inner().max(1) as f64;
        PassTimes {
            size,
            wall: t_pass.elapsed().as_secs_f64(),
            photon: photon_secs,
            eval: cam_secs * eval_share * scale,
            pt: cam_secs * (1.0 - eval_share) * scale,
            scale,
        }
    }

    /// The first hits of the tile's camera rays (the first `n` lanes): in
    /// one 8-ray packet ([`SceneGeometry::intersect_lanes`]), or with
    /// `--no-simd` ray by ray; the same hits either way.
    fn first_hits(&self, rays: &[Ray; LANES], n: usize) -> [Option<SurfaceHit>; LANES] {
        let bvh = &self.setup.bvh;
        let lanes = LaneSet::from_bits((1u32 << n) - 1);
        if self.settings.simd {
            bvh.intersect_lanes(rays, f32::INFINITY, lanes)
        } else {
            psurf_core::scene::intersect_each(&**bvh, rays, f32::INFINITY, lanes)
        }
    }

    /// One task: the rows `y0 .. y0 + TILE_H` (cut at the image's edge) and
    /// columns `xa .. xb` of a camera pass, into `part` (row-major). Returns
    /// the thread time of the photon estimators and of the path tracer, in ns.
    #[allow(clippy::too_many_arguments)]
    fn render_part(
        &self,
        photon_pass: Option<&PhotonPass>,
        seed: u64,
        index: u64,
        size: PassSize,
        y0: usize,
        xa: usize,
        xb: usize,
        part: &mut [PixelAcc],
    ) -> (u64, u64) {
        let cam = &self.loaded.scene.camera;
        let w = cam.width as usize;
        let mut counters = EvalCounters::default();
        let mut local_rays = 0u64;
        let mut local_bad = 0u64;
        let (mut eval_ns, mut pt_ns) = (0u64, 0u64);
        let ctx = match (photon_pass, self.active_set, self.medium) {
            (Some((paths, _)), Some(set), Some(medium)) => Some(EvalContext {
                set,
                medium,
                vertices: &paths.vertices,
                geometry: &self.setup.occluders,
            }),
            _ => None,
        };
        let pw = xb - xa;
        let band_h = part.len() / pw;
        let estimate = ctx.as_ref().zip(photon_pass.map(|(_, pb)| pb));
        let add = |sum: &mut [f64; 3], sq: &mut [f64; 3], l: Rgb, bad: &mut u64| {
            if l.is_finite() {
                for c in 0..3 {
                    let v = l[c] as f64;
                    sum[c] += v;
                    sq[c] += v * v;
                }
            } else {
                *bad += 1;
            }
        };
        let stride = size.stride() as u64;
        let s0 = index * stride;
        for x0 in (xa..xb).step_by(TILE_W) {
            // The tile's pixels, lane = ty * tile width + tx (partial tiles at the edges).
            let tw = TILE_W.min(xb - x0);
            let n = tw * band_h;
            let pixel = |k: usize| (x0 + k % tw, y0 + k / tw);
            for j in 0..stride {
                let s = s0 + j;
                let mut rngs: [Rng; LANES] = core::array::from_fn(|k| {
                    let (x, y) = pixel(k.min(n - 1));
                    Rng::for_sample(seed, (y * w + x) as u64, s)
                });
                let cam_rays: [Ray; LANES] = core::array::from_fn(|k| {
                    let (x, y) = pixel(k.min(n - 1));
                    let [jx, jy] = rngs[k].uniform2();
                    cam.ray(x as f32 + jx, y as f32 + jy)
                });
                // The camera rays' first hits, when the estimators traced
                // them: the path tracer starts from them.
                let mut first_hits: Option<[Option<SurfaceHit>; LANES]> = None;
                if let Some((ctx, pb)) = estimate.filter(|_| j < size.spp as u64) {
                    let t0 = Instant::now();
                    let mut l = [Rgb::ZERO; LANES];
                    let mut segs = [None; LANES];
                    let hits = self.first_hits(&cam_rays, n);
                    local_rays += n as u64;
                    for k in 0..n {
                        let t_surf = hits[k].map_or(f32::INFINITY, |h| h.t);
                        segs[k] = Segment::in_medium(ctx.medium, cam_rays[k], t_surf);
                    }
                    first_hits = Some(hits);
                    if self.settings.simd {
                        l = pb.radiance8(ctx, &segs, &mut counters);
                    } else {
                        for (lk, seg) in l.iter_mut().zip(&segs) {
                            if let Some(seg) = seg {
                                *lk = pb.radiance_scalar(ctx, seg, &mut counters);
                            }
                        }
                    }
                    for (k, &lk) in l.iter().enumerate().take(n) {
                        let (x, y) = pixel(k);
                        let acc = &mut part[(y - y0) * pw + x - xa];
                        add(&mut acc.photon, &mut acc.photon_sq, lk, &mut local_bad);
                    }
                    eval_ns += t0.elapsed().as_nanos() as u64;
                }
                if j < size.spp_pt as u64 {
                    let t0 = Instant::now();
                    if first_hits.is_none() && self.settings.simd {
                        first_hits = Some(self.first_hits(&cam_rays, n));
                        local_rays += n as u64;
                    }
                    for (k, rng) in rngs.iter_mut().enumerate().take(n) {
                        let (x, y) = pixel(k);
                        let lk = match &first_hits {
                            Some(h) => self.pt.radiance_after_hit(cam_rays[k], h[k], rng, &mut local_rays),
                            None => self.pt.radiance(cam_rays[k], rng, &mut local_rays),
                        };
                        let acc = &mut part[(y - y0) * pw + x - xa];
                        add(&mut acc.pt, &mut acc.pt_sq, lk, &mut local_bad);
                    }
                    pt_ns += t0.elapsed().as_nanos() as u64;
                }
            }
        }
        self.rays.fetch_add(local_rays + counters.rays, Ordering::Relaxed);
        self.tests.fetch_add(counters.tests, Ordering::Relaxed);
        self.non_finite.fetch_add(local_bad, Ordering::Relaxed);
        (eval_ns, pt_ns)
    }
}

/// Whether the path tracer with `cfg` computes no path at all: in the
/// `single` and `medium` classes, when its filter leaves out every
/// all-medium length (and, for `medium`, every surface-vertex one) up to the
/// bounce limit. The `all` class always keeps some.
fn complement_empty(cfg: &PtConfig) -> bool {
    use psurf_core::pt::PathClass;
    let lengths = match cfg.class {
        PathClass::Single => LengthSet::range(1, 1),
        PathClass::Medium => LengthSet::range(1, cfg.max_bounces),
        PathClass::All => return false,
    };
    cfg.filter.all_medium.intersect(lengths).is_empty()
}

/// The running image of the image's passes: both parts' sums and the sum of
/// the squared pass estimates.
struct Accumulator {
    photon: Vec<[f64; 3]>,
    pt: Vec<[f64; 3]>,
    sq: Vec<[f64; 3]>,
    passes: u64,
}

impl Accumulator {
    fn new(pixels: usize) -> Self {
        Accumulator {
            photon: vec![[0.0; 3]; pixels],
            pt: vec![[0.0; 3]; pixels],
            sq: vec![[0.0; 3]; pixels],
            passes: 0,
        }
    }

    /// Adds a pass of `size`; returns the pass's image mean.
    fn add(&mut self, pass: &[PixelAcc], size: PassSize) -> f64 {
        let ip = 1.0 / size.spp.max(1) as f64;
        let it = 1.0 / size.spp_pt.max(1) as f64;
        let mut total = 0.0;
        for (((a, b), q), p) in self.photon.iter_mut().zip(&mut self.pt).zip(&mut self.sq).zip(pass) {
            for c in 0..3 {
                a[c] += p.photon[c];
                b[c] += p.pt[c];
                let e = p.photon[c] * ip + p.pt[c] * it;
                q[c] += e * e;
                total += e;
            }
        }
        self.passes += 1;
        total / (3 * pass.len()).max(1) as f64
    }

    /// The mean image of passes of `size`.
    fn image(&self, size: PassSize, width: u32, height: u32) -> Image {
        let n = self.passes.max(1) as f64;
        let ip = 1.0 / (n * size.spp.max(1) as f64);
        let it = 1.0 / (n * size.spp_pt.max(1) as f64);
        Image {
            width,
            height,
            pixels: self
                .photon
                .iter()
                .zip(&self.pt)
                .map(|(a, b)| core::array::from_fn(|c| (a[c] * ip + b[c] * it) as f32))
                .collect(),
        }
    }

    /// The expected relMSE of the mean from its own noise (see
    /// [`PassReport::self_rel_mse`]): the pixels' variances between passes.
    fn self_rel_mse(&self, size: PassSize) -> Option<f64> {
        let n = self.passes;
        if n < 2 {
            return None;
        }
        let nf = n as f64;
        let ip = 1.0 / (nf * size.spp.max(1) as f64);
        let it = 1.0 / (nf * size.spp_pt.max(1) as f64);
        let mut acc = 0.0;
        for ((a, b), q) in self.photon.iter().zip(&self.pt).zip(&self.sq) {
            for c in 0..3 {
                let m = a[c] * ip + b[c] * it;
                let var = ((q[c] - nf * m * m) / (nf - 1.0)).max(0.0);
                acc += var / nf / (m * m + 0.01);
            }
        }
        Some(acc / (3 * self.photon.len()).max(1) as f64)
    }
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

/// The sizes a render's passes have without a budget's choice.
pub fn given_size(settings: &RenderSettings) -> PassSize {
    match &settings.method {
        Method::Pt => PassSize {
            photons: 0,
            spp: 0,
            spp_pt: settings.spp,
        },
        Method::Photons { photons, .. } => PassSize {
            photons: *photons,
            spp: settings.spp,
            spp_pt: settings.spp_pt.unwrap_or(settings.spp),
        },
    }
}

/// The camera samples per pixel a pass reports as its `spp`: the photon
/// estimators', or the path tracer's when there is no photon part.
fn main_spp(size: PassSize) -> u32 {
    if size.photons == 0 { size.spp_pt } else { size.spp }
}

/// Seconds per pixel to write the image at the end (EXR and PNG), for the budget's
/// reserve: the time to write them is part of the budget.
const WRITE_SECS_PER_PIXEL: f64 = 1.5e-7;

fn render_in_pool(
    loaded: &LoadedScene,
    settings: &RenderSettings,
    mut on_pass: impl FnMut(&PassReport),
) -> (Image, RenderStats) {
    let started = settings.budget.started.unwrap_or_else(Instant::now);
    let setup = loaded.setup();
    let r = Renderer::new(loaded, settings, setup);
    let mut stats = RenderStats {
        setup: setup.time,
        coverage: r.coverage(),
        surface_coverage: r.surface_coverage(),
        ..RenderStats::default()
    };
    let cam = &loaded.scene.camera;
    let pixels = r.pixels();
    // The budget's end, less the time to write the image.
    let deadline = match settings.passes {
        Passes::Time(t) => {
            Some(started + t.saturating_sub(Duration::from_secs_f64(0.01 + WRITE_SECS_PER_PIXEL * pixels as f64)))
        }
        Passes::Count(_) => None,
    };
    let size = match (settings.passes, settings.budget.plan) {
        (Passes::Time(_), Some(plan)) => r.effective(plan),
        (Passes::Time(_), None) if settings.budget.chooses() => {
            let deadline = deadline.expect("a time budget");
            let split = crate::budget::plan_split(&r, settings, deadline);
            let size = split.size;
            stats.split = Some(split);
            size
        }
        _ => r.effective(given_size(settings)),
    };
    stats.size = size;
    let mut acc = Accumulator::new(pixels);
    let mut pass_buf = vec![PixelAcc::default(); pixels];
    // Under a budget, times count from the budget's start (set-up and pilot
    // included); otherwise from the first pass.
    let start = if deadline.is_some() { started } else { Instant::now() };
    let mut pass_means = Vec::new();
    let mut slowest = 0.0f64;
    if let Some(d) = deadline
        && Instant::now() >= d
    {
        stats.budget_note = Some(format!(
            "the budget was spent before the first pass (set-up and pilot took {:.3} s); one pass was rendered",
            started.elapsed().as_secs_f64()
        ));
    }
    loop {
        let index = settings.first_pass + acc.passes;
        let times = r.pass(settings.seed, index, size, 1, &mut pass_buf, &mut stats);
        slowest = slowest.max(times.wall);
        pass_means.push(acc.add(&pass_buf, size));
        stats.self_rel_mse = acc.self_rel_mse(size);
        let image = acc.image(size, cam.width, cam.height);
        on_pass(&PassReport {
            passes: acc.passes,
            elapsed: start.elapsed(),
            photon_paths: stats.photon_paths,
            spp: acc.passes * main_spp(size) as u64,
            spp_pt: acc.passes * size.spp_pt as u64,
            size,
            image: &image,
            pass_means: &pass_means,
            rays: r.rays.load(Ordering::Relaxed),
            self_rel_mse: stats.self_rel_mse,
        });
        if settings.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
            stats.interrupted = true;
            break;
        }
        let done = match (settings.passes, deadline) {
            (Passes::Count(n), _) => acc.passes >= n as u64,
            // Stop when the next pass would end after the deadline: the
            // passes are of one size, so the slowest so far predicts it.
            (Passes::Time(_), Some(d)) => Instant::now() + Duration::from_secs_f64(slowest) > d,
            (Passes::Time(_), None) => true,
        };
        if done {
            break;
        }
    }
    stats.elapsed = start.elapsed();
    stats.passes = acc.passes;
    stats.spp = acc.passes * main_spp(size) as u64;
    stats.spp_pt = acc.passes * size.spp_pt as u64;
    stats.rays = r.rays.into_inner();
    stats.prim_tests = r.tests.into_inner();
    stats.non_finite = r.non_finite.into_inner();
    (acc.image(size, cam.width, cam.height), stats)
}
