//! `psurf`: render scenes with homogeneous participating media.

use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use psurf::budget;
use psurf::compare::{self, CompareRun, Equal};
use psurf::output::{RenderRecord, merge, read_exr, read_exr_with_record, write_exr, write_png};
use psurf::render::{
    Budget, Method, Passes, RenderSettings, RenderStats, coverage, default_memory_limit, format_bytes, memory_model,
    render_with_progress, settings_key,
};
use psurf::scene_file::{self, BUILTIN, DEFAULT_SCENE, LoadedScene};
use psurf::select::{auto_candidates, auto_estimators, estimators_table, fraction_variants};
use psurf_core::estimator::{Combine, EstimatorSet};
use psurf_core::pt::{LengthSet, PathClass, PathFilter, PtConfig};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

mod cmd;

#[derive(Parser)]
#[command(
    name = "psurf",
    version,
    about = "Unbiased volumetric light transport with photon surfaces"
)]
struct Cli {
    /// Mitsuba 3 scenes: give what psurf cannot render a documented
    /// stand-in (a diffuse BSDF of the material's albedo or the texture's
    /// mean, a hard-edged spot, dropped environment maps and unknown
    /// shapes and properties), each with a warning, instead of an error.
    #[arg(long, global = true)]
    approximate: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Paths {
    /// light -> exactly one medium scattering vertex -> camera
    Single,
    /// every vertex between light and camera is a medium scattering vertex
    Medium,
    /// everything, including surface bounces and directly seen emitters
    All,
}

impl Paths {
    fn class(self) -> PathClass {
        match self {
            Paths::Single => PathClass::Single,
            Paths::Medium => PathClass::Medium,
            Paths::All => PathClass::All,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum CombineArg {
    /// Balance heuristic, estimator values as pdf proxies.
    Mis,
    /// Plain average.
    Avg,
}

/// What decides the light transport and its sampling (shared by `render`,
/// `reference` and `compare`).
#[derive(Args, Clone)]
struct Transport {
    /// Which light transport paths to compute.
    #[arg(long, value_enum, default_value = "all")]
    paths: Paths,
    /// Most scattering vertices (medium or surface) per path.
    #[arg(long, default_value_t = 16)]
    max_bounces: u32,
    /// Fewest scattering vertices per path (with --paths medium: compare
    /// estimators of different coverage on the lengths they share).
    #[arg(long, default_value_t = 1)]
    min_bounces: u32,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Refuse a render whose estimated peak memory exceeds this (e.g. 4GiB,
    /// 512MiB, 2GB, 1e9) [default: half the physical memory].
    #[arg(long, value_name = "SIZE")]
    max_memory: Option<String>,
    /// Path tracer: equiangular distance sampling towards point and spot
    /// lights, MIS-combined with free-flight sampling.
    #[arg(long, value_enum, default_value = "on")]
    equiangular: Toggle,
    /// Path tracer: Russian roulette on the throughput from the fifth
    /// scattering vertex on (--max-bounces still bounds every path).
    #[arg(long, value_enum, default_value = "on")]
    roulette: Toggle,
}

/// A switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Toggle {
    On,
    Off,
}

/// Parses a size: a number with an optional unit K, M, G, T (powers of 1000,
/// also KB, MB, ...) or KiB, MiB, GiB, TiB (powers of 1024).
fn parse_size(text: &str) -> Option<u64> {
    let t = text.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let v: f64 = num.trim().parse().ok()?;
    let scale = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kb" => 1e3,
        "m" | "mb" => 1e6,
        "g" | "gb" => 1e9,
        "t" | "tb" => 1e12,
        "kib" => 1024.0,
        "mib" => 1024.0 * 1024.0,
        "gib" => 1024.0 * 1024.0 * 1024.0,
        "tib" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        _ => return None,
    };
    let bytes = v * scale;
    (1.0..1.8e19).contains(&bytes).then_some(bytes as u64)
}

/// The memory limit of `t`.
fn memory_limit(t: &Transport) -> Result<u64, Failure> {
    match &t.max_memory {
        None => Ok(default_memory_limit()),
        Some(s) => parse_size(s).ok_or_else(|| {
            bad(format!(
                "--max-memory: expected a size such as 4GiB, 512MiB, 2GB or 1e9 (bytes), found \"{s}\""
            ))
        }),
    }
}

/// Refuses, before anything is rendered, a render whose estimated peak
/// memory is above `limit`; returns the estimate. Where the budget chooses
/// the photon paths per pass, it gets the most that fit (each pass size it
/// considers is checked against the same model), and the render is refused
/// only if one path per pass does not fit.
fn check_memory(loaded: &LoadedScene, settings: &mut RenderSettings, limit: u64) -> Result<u64, Failure> {
    let model = memory_model(loaded, settings);
    settings.budget.max_photons = model.max_photons(limit);
    let photons = match &settings.method {
        Method::Pt => 0,
        Method::Photons { .. } if settings.budget.chooses() && settings.budget.choose_photons => 1,
        Method::Photons { photons, .. } => *photons,
    };
    let need = model.bytes(photons);
    if need <= limit {
        return Ok(need);
    }
    let hint = match &settings.method {
        Method::Photons { .. } => format!(
            "; at most about {} photon paths per pass fit (--photons), or raise --max-memory",
            settings.budget.max_photons
        ),
        Method::Pt => "; lower the resolution or raise --max-memory".to_owned(),
    };
    Err(bad(format!(
        "--max-memory: this render needs about {} (the photon buffers, primitives and BVH of one pass, \
         extrapolated from a pilot of photon paths), more than the limit of {}{hint}",
        format_bytes(need),
        format_bytes(limit)
    )))
}

/// How photon estimators are set up (shared by `render` and `compare`).
#[derive(Args, Clone)]
struct PhotonArgs {
    /// How the members of a combination are combined.
    #[arg(long, value_enum, default_value = "mis")]
    combine: CombineArg,
    /// Render only what the estimators compute (no path-traced complement).
    #[arg(long)]
    only: bool,
    /// Photon paths per pass [default: 20000 for render, 1000 for compare].
    #[arg(long)]
    photons: Option<u32>,
    /// Kernel radius of beams and points.
    #[arg(long, default_value_t = 0.02)]
    radius: f32,
    /// Evaluate photon estimators with the scalar kernels, one ray and one primitive at a time, and trace the camera rays one by one, instead of in 8-ray packets (for comparison).
    #[arg(long)]
    no_simd: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file or a built-in scene (builtin:NAME).
    Render(cmd::render::RenderArgs),
    /// Render a long path-traced reference (one sample per pixel per pass)
    /// and print its own error estimate.
    Reference(cmd::reference::ReferenceArgs),
    /// Run estimators one after the other for the same wall time (or the same
    /// photon count) and write a table, a plot of relMSE against time and an
    /// image strip with false-colour errors.
    Compare(cmd::compare::CompareArgs),
    /// Merge renders of the same scene and settings (e.g. pieces of one
    /// render run as array jobs) into the image one run would give.
    Merge {
        /// Output OpenEXR file.
        out: PathBuf,
        /// Input EXR files written by psurf.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Tone-mapped sRGB PNG preview of the result (not written unless given).
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// List every estimator, whether it applies to a scene and path class,
    /// and why not; marks the set `--estimator auto` picks.
    Estimators(cmd::estimators::EstimatorsArgs),
    /// Print the error of an image against a reference image (relMSE, MSE,
    /// bias of the mean, and the share of the relMSE in the top 0.1% of pixels).
    Error {
        /// The image (EXR).
        image: PathBuf,
        /// The reference (EXR of the same size).
        reference: PathBuf,
    },
    /// List the built-in scenes, or print one as JSON.
    Scenes {
        /// Print this built-in scene's JSON.
        #[arg(long, value_name = "NAME")]
        dump: Option<String>,
    },
    /// Write a scene (JSON, Mitsuba 3 XML or builtin:NAME) as psurf's JSON
    /// or as Mitsuba 3 XML, by the output's extension; triangle meshes go to
    /// OBJ files beside it.
    Convert {
        /// Scene file or builtin:NAME.
        scene: String,
        /// Output file: .json or .xml.
        #[arg(long)]
        out: std::path::PathBuf,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum EqualArg {
    /// The same wall time per estimator.
    Time,
    /// The same photon count (passes x photons) per estimator.
    Photons,
}

/// Where `render` writes its image.
#[derive(Args, Clone)]
struct OutputArgs {
    /// Output OpenEXR file (linear float32 RGB; the render's settings, seed and
    /// passes are recorded in its header).
    #[arg(long, default_value = "psurf.exr")]
    out: PathBuf,
    /// Tone-mapped sRGB PNG preview.
    #[arg(long, default_value = "psurf.png")]
    png: PathBuf,
    /// Do not write the PNG preview.
    #[arg(long)]
    no_png: bool,
    /// Exposure of the PNG preview in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
}

/// A failure and its exit code: 2 for bad input, 1 for anything else.
struct Failure(u8, String);

fn bad(msg: impl Into<String>) -> Failure {
    Failure(2, msg.into())
}

const DEFAULT_SPP: u32 = 16;
/// The budget of `render` without --passes or --time, in seconds.
const DEFAULT_TIME: f64 = 10.0;
/// Photon paths per pass of `render`.
const RENDER_PHOTONS: u32 = 20_000;
/// Photon paths per pass of `compare`: short passes, so that the error
/// curves have points within a few seconds (fog-room 3-planes: about 1 s).
const COMPARE_PHOTONS: u32 = 1_000;
/// Mixed into `--seed` for the reference `compare` renders, so that it is
/// independent of the path tracer run being compared.
const REFERENCE_SEED: u64 = 0x7265_6665_7265_6e63;

fn load_scene(spec: &str, approximate: bool) -> Result<LoadedScene, Failure> {
    let loaded = scene_file::load_with(spec, approximate).map_err(|e| bad(e.to_string()))?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(loaded)
}

/// The path-tracer configuration of `t`, after checking its bounds.
fn pt_config(t: &Transport) -> Result<PtConfig, Failure> {
    if t.max_bounces > 127 {
        return Err(bad(format!(
            "--max-bounces: expected at most 127, found {}",
            t.max_bounces
        )));
    }
    if t.min_bounces == 0 || t.min_bounces > t.max_bounces {
        return Err(bad(format!(
            "--min-bounces: expected an integer in 1..={} (--max-bounces), found {}",
            t.max_bounces, t.min_bounces
        )));
    }
    if t.min_bounces > 1 && t.paths != Paths::Medium {
        return Err(bad(
            "--min-bounces: only with --paths medium (paths with surface vertices are not counted by length)",
        ));
    }
    Ok(PtConfig {
        filter: if t.min_bounces > 1 {
            PathFilter {
                all_medium: LengthSet::range(t.min_bounces, t.max_bounces),
                surface_first: LengthSet::EMPTY,
                other: false,
                surface_first_min: 0.0,
            }
        } else {
            PathFilter::ALL
        },
        equiangular: t.equiangular == Toggle::On,
        roulette: t.roulette == Toggle::On,
        ..PtConfig::new(t.paths.class(), t.max_bounces)
    })
}

/// The method for `--estimator SPEC` (`auto` resolved for the scene).
fn method(
    spec: &str,
    p: &PhotonArgs,
    default_photons: u32,
    scene: &LoadedScene,
    pt: &PtConfig,
) -> Result<Method, Failure> {
    let auto;
    let spec = if spec == "auto" {
        auto = auto_estimators(&scene.scene, pt.class, pt.max_bounces);
        auto.as_deref().unwrap_or("pt")
    } else {
        spec
    };
    if spec == "pt" {
        if p.only {
            return Err(bad("--only: needs a photon estimator, not pt"));
        }
        return Ok(Method::Pt);
    }
    let combine = match p.combine {
        CombineArg::Mis => Combine::Mis,
        CombineArg::Avg => Combine::Avg,
    };
    let set = EstimatorSet::parse(spec, combine, p.radius).map_err(|e| bad(format!("--estimator: {e}")))?;
    let photons = p.photons.unwrap_or(default_photons);
    if photons == 0 {
        return Err(bad("--photons: expected a positive integer, found 0"));
    }
    Ok(Method::Photons {
        set,
        photons,
        only: p.only,
    })
}

/// Ctrl-C: finish the pass in flight, write what there is, exit 130.
fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    stop
}

fn pass_budget(passes: Option<u32>, time: Option<f64>) -> Result<Passes, Failure> {
    match (passes, time) {
        (Some(0), _) => Err(bad("--passes: expected a positive integer, found 0")),
        (Some(n), _) => Ok(Passes::Count(n)),
        (None, Some(t)) if t.is_finite() && t > 0.0 => Ok(Passes::Time(Duration::from_secs_f64(t))),
        (None, Some(t)) => Err(bad(format!("--time: expected a positive number of seconds, found {t}"))),
        (None, None) => Ok(Passes::Time(Duration::from_secs_f64(DEFAULT_TIME))),
    }
}

fn check_exposure(exposure: f32) -> Result<(), Failure> {
    if exposure.is_finite() {
        Ok(())
    } else {
        Err(bad(format!("--exposure: expected a finite number, found {exposure}")))
    }
}

/// Reads a reference image for `loaded` and checks its size and values.
fn read_reference(path: &std::path::Path, loaded: &LoadedScene) -> Result<psurf::render::Image, Failure> {
    let cam = &loaded.scene.camera;
    read_image_of_size(path, "--reference", (cam.width, cam.height), "the scene renders")
}

/// Reads the EXR at `path` (the argument `what`) and checks that it is
/// `size` (what `other` has) and finite.
fn read_image_of_size(
    path: &std::path::Path,
    what: &str,
    size: (u32, u32),
    other: &str,
) -> Result<psurf::render::Image, Failure> {
    let r = read_exr(path).map_err(|e| bad(format!("{what}: {e}")))?;
    if (r.width, r.height) != size {
        return Err(bad(format!(
            "{what}: {} is {}x{}, {other} {}x{}",
            path.display(),
            r.width,
            r.height,
            size.0,
            size.1
        )));
    }
    if r.pixels.iter().flatten().any(|v| !v.is_finite()) {
        return Err(bad(format!("{what}: {} has NaN or infinite pixels", path.display())));
    }
    Ok(r)
}

/// The header record of a finished render.
fn record(loaded: &LoadedScene, settings: &RenderSettings, stats: &RenderStats) -> RenderRecord {
    let split = match &stats.split {
        Some(sp) => format!(
            "{}; pilot {} passes, {:.3} s{}",
            stats.size,
            sp.pilot_passes,
            sp.pilot_secs,
            sp.rel_mse()
                .map(|e| format!("; expected relMSE {e:.4e}"))
                .unwrap_or_default()
        ),
        None => stats.size.to_string(),
    };
    RenderRecord {
        spp_pt: stats.spp_pt,
        split,
        settings: settings_key(loaded, settings),
        passes: vec![psurf::output::PassRange {
            seed: settings.seed,
            first: settings.first_pass,
            count: stats.passes,
        }],
        photon_paths: stats.photon_paths,
        spp: stats.spp,
    }
}

fn progress_bar(budget: Passes) -> Result<indicatif::ProgressBar, Failure> {
    let bar = match budget {
        Passes::Count(n) => indicatif::ProgressBar::new(n as u64),
        Passes::Time(t) => indicatif::ProgressBar::new(t.as_millis() as u64),
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {msg} (eta {eta})")
            .map_err(|e| Failure(1, e.to_string()))?
            .progress_chars("=> "),
    );
    Ok(bar)
}

fn show_progress(bar: &indicatif::ProgressBar, budget: Passes, p: &psurf::render::PassReport) {
    match budget {
        Passes::Count(_) => bar.set_position(p.passes),
        Passes::Time(_) => bar.set_position(p.elapsed.as_millis() as u64),
    }
    let size = if p.size.photons > 0 {
        format!(
            " (passes of {} photon paths, {} + {} pt spp)",
            p.size.photons, p.size.spp, p.size.spp_pt
        )
    } else {
        String::new()
    };
    bar.set_message(format!(
        "{} passes, {} spp{size}, {:.2} M rays/s",
        p.passes,
        p.spp,
        p.rays as f64 / p.elapsed.as_secs_f64().max(1e-9) / 1e6
    ));
}

fn run(cli: Cli, given: &[String]) -> Result<(), Failure> {
    let approximate = cli.approximate;
    match cli.command {
        Command::Scenes { dump } => cmd::files::scenes(dump),
        Command::Convert { scene, out } => cmd::files::convert(&scene, &out, approximate),
        Command::Error { image, reference } => cmd::files::error(&image, &reference),
        Command::Merge { out, inputs, png } => cmd::files::merge_renders(&out, &inputs, png),
        Command::Estimators(args) => cmd::estimators::run(args, approximate),
        Command::Reference(args) => cmd::reference::run(args, approximate),
        Command::Compare(args) => cmd::compare::run(args, approximate),
        Command::Render(args) => cmd::render::run(args, approximate, given),
    }
}

/// The settings of a render of `method` with the command's transport options
/// (seed, threads), packets on or off (`simd`) and the stop flag, from pass 0,
/// every size as given and the complement's samples equal to `spp`.
fn command_settings(
    pt: PtConfig,
    method: Method,
    spp: u32,
    passes: Passes,
    transport: &Transport,
    simd: bool,
    stop: &Arc<AtomicBool>,
) -> RenderSettings {
    RenderSettings {
        seed: transport.seed,
        threads: transport.threads,
        simd,
        stop: Some(stop.clone()),
        ..RenderSettings::new(pt, method, spp, passes)
    }
}

/// A budget whose pilot chooses, when `timed`, the pass sizes the command
/// line leaves free (photon paths, estimator samples, complement samples).
fn free_sizes(timed: bool, photons: Option<u32>, spp: Option<u32>, spp_pt: Option<u32>) -> Budget {
    Budget {
        choose_photons: timed && photons.is_none(),
        choose_spp: timed && spp.is_none(),
        choose_spp_pt: timed && spp_pt.is_none(),
        ..Budget::default()
    }
}

/// A budget at least this long (seconds) lets `auto` measure its candidates.
const AUTO_MEASURE_SECS: f64 = 20.0;

/// Every line of `text` indented by 12 spaces.
fn indent(text: &str) -> String {
    text.lines().map(|l| format!("            {l}\n")).collect()
}

/// Runs the pilots of `auto`'s candidates (or of `candidates`) for
/// `pilot_secs` seconds in all and gives their measurements (for
/// `image_secs` seconds of image) and the pick: the candidates in a first
/// round ([`budget::CANDIDATES_SHARE`] of the time); then, where the pick
/// is a set of several families, the pick and its [`fraction_variants`] in
/// paired pilots, and the pick becomes the variant that measures better by
/// a margin ([`budget::pick_fraction`]).
#[allow(clippy::too_many_arguments)]
fn measure_auto(
    loaded: &LoadedScene,
    pt: &PtConfig,
    photon: &PhotonArgs,
    transport: &Transport,
    pilot_secs: f64,
    image_secs: f64,
    limit: u64,
    stop: &Arc<AtomicBool>,
    candidates: Option<&[String]>,
) -> Result<(Vec<budget::Measured>, Option<usize>), Failure> {
    let runs_of = |labels: &[String]| -> Result<Vec<(String, RenderSettings)>, Failure> {
        let mut runs = Vec::new();
        for c in labels {
            let m = method(c, photon, RENDER_PHOTONS, loaded, pt)?;
            let time = Passes::Time(budget::duration(image_secs));
            let mut s = RenderSettings {
                budget: free_sizes(true, None, None, None),
                ..command_settings(*pt, m, 1, time, transport, !photon.no_simd, stop)
            };
            // A candidate that does not fit in memory is left out.
            if check_memory(loaded, &mut s, limit).is_ok() {
                runs.push((c.clone(), s));
            }
        }
        Ok(runs)
    };
    let listed = match candidates {
        Some(c) => c.to_vec(),
        None => auto_candidates(&loaded.scene, pt.class, pt.max_bounces),
    };
    let runs = runs_of(&listed)?;
    let failed = |e: psurf::render::RenderError| Failure(1, e.to_string());
    let first = budget::measure(
        loaded,
        &runs,
        pilot_secs * budget::CANDIDATES_SHARE,
        image_secs,
        transport.threads,
    )
    .map_err(failed)?;
    let mut rows = first.rows;
    let Some(i) = budget::pick(&rows) else {
        return Ok((rows, None));
    };
    // The second round: the pick at other member fractions, in paired pilots.
    let variants = fraction_variants(&rows[i].label);
    if variants.is_empty() || stop.load(Ordering::Relaxed) {
        return Ok((rows, Some(i)));
    }
    let mut labels = vec![rows[i].label.clone()];
    labels.extend(variants);
    let runs = runs_of(&labels)?;
    // (Paired pilots need the pick itself first, and a variant beside it.)
    if runs.len() < 2 || runs[0].0 != labels[0] {
        return Ok((rows, Some(i)));
    }
    let second = budget::measure_paired(
        loaded,
        &runs,
        pilot_secs * (1.0 - budget::CANDIDATES_SHARE),
        image_secs,
        transport.threads,
        first.mean.as_deref(),
    )
    .map_err(failed)?;
    let offset = rows.len();
    let pick = budget::pick_fraction(&second).map_or(i, |j| offset + j);
    rows.extend(second);
    Ok((rows, Some(pick)))
}

/// [`psurf::output::check_writable`], as the commands' failure (exit 1).
fn check_writable(path: &std::path::Path) -> Result<(), Failure> {
    psurf::output::check_writable(path).map_err(|e| Failure(1, e.to_string()))
}

fn interrupted(stats: &RenderStats) -> Result<(), Failure> {
    if stats.interrupted {
        return Err(Failure(
            130,
            format!(
                "interrupted after {} passes; the image and report so far were written",
                stats.passes
            ),
        ));
    }
    Ok(())
}

fn print_summary(
    loaded: &LoadedScene,
    settings: &RenderSettings,
    stats: &RenderStats,
    planned: LengthSet,
    transport: &Transport,
    auto: bool,
) {
    let (class, max_bounces, min_bounces) = (settings.pt.class, transport.max_bounces, transport.min_bounces);
    let cam = &loaded.scene.camera;
    let secs = stats.elapsed.as_secs_f64();
    let picked = if auto { " (picked by --estimator auto)" } else { "" };
    println!("scene:      {}", loaded.name);
    match &settings.method {
        Method::Pt => println!("estimator:  pt (volumetric path tracing, NEE + MIS){picked}"),
        Method::Photons { set, photons, only } => {
            let combine = if set.members.len() > 1 {
                match set.combine {
                    Combine::Mis => " (MIS, balance heuristic)",
                    Combine::Avg => " (average)",
                }
            } else {
                ""
            };
            println!("estimator:  {}{combine}{picked}", set.name());
            if set.members.iter().any(|k| !k.unbiased()) {
                println!("radius:     {}", set.radius);
            }
            println!("photons:    {photons} paths per pass");
            let runs = |s: LengthSet| {
                let r: Vec<String> = s
                    .runs(max_bounces)
                    .map(|(a, b)| if a == b { format!("{a}") } else { format!("{a}-{b}") })
                    .collect();
                if r.is_empty() { "none".to_owned() } else { r.join(", ") }
            };
            let surface = if stats.surface_coverage.is_empty() {
                String::new()
            } else {
                format!(
                    " and paths through a surface bounce (before their last medium vertex) with {}",
                    runs(stats.surface_coverage)
                )
            };
            println!(
                "split:      estimators compute all-medium paths with {} scattering vertices{surface}; {}",
                runs(stats.coverage),
                if *only {
                    "the rest is left out (--only)".to_owned()
                } else {
                    format!("pt computes the rest of `{}`", class.name())
                }
            );
            if stats.coverage.is_empty() && stats.surface_coverage.is_empty() && !planned.is_empty() {
                println!("            (no photon pass: the scene has no scattering medium)");
            }
        }
    }
    if min_bounces > 1 {
        println!(
            "paths:      {} ({min_bounces} to {max_bounces} scattering vertices)",
            class.name()
        );
    } else {
        println!(
            "paths:      {} (at most {max_bounces} scattering vertices)",
            class.name()
        );
    }
    println!("resolution: {}x{}", cam.width, cam.height);
    println!(
        "samples:    {} spp in {} pass{} ({} camera samples), seed {}, first pass {}",
        stats.spp,
        stats.passes,
        if stats.passes == 1 { "" } else { "es" },
        stats.spp * cam.width as u64 * cam.height as u64,
        settings.seed,
        settings.first_pass
    );
    if stats.size.photons > 0 || !matches!(settings.method, Method::Pt) {
        println!("pass:       {}", stats.size);
    }
    if let Some(sp) = &stats.split {
        match sp.parts {
            Some([p, c, t]) => println!(
                "budget:     sizes from a pilot of {} passes ({:.3} s, not in the image); expected relMSE {:.3e} \
                 = photons {:.3e} + camera samples {:.3e} + path tracer {:.3e}",
                sp.pilot_passes,
                sp.pilot_secs,
                p + c + t,
                p,
                c,
                t
            ),
            None => println!(
                "budget:     sizes from the measured cost of {} pilot pass{} ({:.3} s, not in the image)",
                sp.pilot_passes,
                if sp.pilot_passes == 1 { "" } else { "es" },
                sp.pilot_secs
            ),
        }
    }
    println!(
        "threads:    {}",
        if transport.threads == 0 {
            rayon::current_num_threads()
        } else {
            transport.threads
        }
    );
    if stats.photon_paths > 0 {
        println!(
            "photons:    {} paths traced, {} primitives, {:.3} s tracing, {:.3} s building; {} ray-primitive tests",
            stats.photon_paths,
            stats.primitives,
            stats.photon_time.as_secs_f64(),
            stats.build_time.as_secs_f64(),
            stats.prim_tests
        );
    }
    println!(
        "time:       {secs:.3} s (scene set-up {:.3} s)",
        stats.setup.as_secs_f64()
    );
    println!(
        "rays:       {} ({:.2} M rays/s)",
        stats.rays,
        stats.rays as f64 / secs.max(1e-9) / 1e6
    );
    if let Some(e) = stats.self_rel_mse {
        println!("own error:  relMSE {e:.4e} expected from the variance between passes");
    }
    if stats.non_finite > 0 {
        eprintln!(
            "warning: {} camera samples were not finite and were dropped",
            stats.non_finite
        );
    }
}

/// A binary built for x86-64-v3 (see `.cargo/config.toml`) would fault on a
/// CPU without AVX2/FMA; say so instead.
fn check_cpu() -> Result<(), &'static str> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")) {
            return Err(
                "this psurf was built for x86-64-v3 (AVX2 + FMA), which this CPU lacks; \
                 rebuild it for the baseline: RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release -p psurf",
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    if let Err(msg) = check_cpu() {
        eprintln!("error: {msg}");
        return ExitCode::from(2);
    }
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    // Flags given on the command line win over what a scene file says.
    let given: Vec<String> = matches
        .subcommand()
        .map(|(_, m)| {
            m.ids()
                .filter(|id| m.value_source(id.as_str()) == Some(ValueSource::CommandLine))
                .map(|id| id.as_str().to_owned())
                .collect()
        })
        .unwrap_or_default();
    match run(cli, &given) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(code, msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(code)
        }
    }
}
