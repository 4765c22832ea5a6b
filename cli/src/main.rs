//! `psurf`: render scenes with homogeneous participating media.

use clap::{Parser, Subcommand, ValueEnum};
use psurf::output::{read_exr, write_exr, write_png};
use psurf::render::{Method, Passes, RenderSettings, coverage, render_with_progress};
use psurf::scene_file::{self, BUILTIN, DEFAULT_SCENE};
use psurf_core::estimator::{Combine, EstimatorSet};
use psurf_core::pt::{LengthSet, PathClass, PathFilter, PtConfig};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "psurf",
    version,
    about = "Unbiased volumetric light transport with photon surfaces"
)]
struct Cli {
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

#[derive(Clone, Copy, ValueEnum)]
enum CombineArg {
    /// Balance heuristic, estimator values as pdf proxies.
    Mis,
    /// Plain average.
    Avg,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file or a built-in scene (builtin:NAME).
    Render {
        /// Scene file or builtin:NAME.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: String,
        /// Estimator: pt (reference path tracer), planes, planes:I,J, 3-planes,
        /// spheres, cones, disks, cylinders, hyperboloids, hyperboloids:I, toroids,
        /// toroids:I,J, beams, points, or a combination a+b+c (e.g. cones+cylinders).
        #[arg(long, default_value = "pt")]
        estimator: String,
        /// How the members of a combination are combined.
        #[arg(long, value_enum, default_value = "mis")]
        combine: CombineArg,
        /// Render only what the estimators compute (no path-traced complement).
        #[arg(long)]
        only: bool,
        /// Photon paths per pass.
        #[arg(long, default_value_t = 20_000)]
        photons: u32,
        /// Kernel radius of beams and points.
        #[arg(long, default_value_t = 0.02)]
        radius: f32,
        /// Number of passes (independent photon sets and camera samples).
        #[arg(long, conflicts_with = "time")]
        passes: Option<u32>,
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
        /// Camera samples per pixel per pass (default: 16 for pt, 4 with photons;
        /// 1 for pt under --time).
        #[arg(long)]
        spp: Option<u32>,
        /// Render passes until this many seconds have passed (at least one).
        #[arg(long)]
        time: Option<f64>,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Worker threads (0 = one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Output OpenEXR file (linear float32 RGB).
        #[arg(long, default_value = "psurf.exr")]
        out: PathBuf,
        /// Tone-mapped sRGB PNG preview.
        #[arg(long, default_value = "psurf.png")]
        png: PathBuf,
        /// Do not write the PNG preview.
        #[arg(long)]
        no_png: bool,
        /// Write a CSV line per pass: time, samples, mean and its standard
        /// error, and with --reference relMSE, MSE and bias.
        #[arg(long, value_name = "REPORT.csv")]
        report: Option<PathBuf>,
        /// Evaluate photon estimators one ray at a time instead of in 8-ray packets.
        #[arg(long)]
        no_simd: bool,
        /// A reference image (EXR of the same size): print the error against it.
        #[arg(long, value_name = "REF.exr")]
        reference: Option<PathBuf>,
        /// Exposure of the PNG preview in stops.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        exposure: f32,
    },
    /// List the built-in scenes, or print one as JSON.
    Scenes {
        /// Print this built-in scene's JSON.
        #[arg(long, value_name = "NAME")]
        dump: Option<String>,
    },
}

/// A failure and its exit code: 2 for bad input, 1 for anything else.
struct Failure(u8, String);

const DEFAULT_SPP: u32 = 16;

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Scenes { dump: None } => {
            for (name, about, _) in BUILTIN {
                println!("builtin:{name:<12} {about}");
            }
            Ok(())
        }
        Command::Scenes { dump: Some(name) } => {
            let name = name.strip_prefix("builtin:").unwrap_or(&name);
            let text = scene_file::builtin_text(name).ok_or_else(|| {
                Failure(
                    2,
                    format!(
                        "no built-in scene named \"{name}\"; expected one of {}",
                        BUILTIN.iter().map(|(n, _, _)| *n).collect::<Vec<_>>().join(", ")
                    ),
                )
            })?;
            print!("{text}");
            Ok(())
        }
        Command::Render {
            scene,
            estimator,
            combine,
            only,
            photons,
            radius,
            passes,
            paths,
            max_bounces,
            min_bounces,
            spp,
            time,
            seed,
            threads,
            out,
            png,
            no_png,
            exposure,
            reference,
            no_simd,
            report,
        } => {
            let reference = match &reference {
                Some(p) => Some(read_exr(p).map_err(|e| Failure(2, format!("--reference: {e}")))?),
                None => None,
            };
            let method = if estimator == "pt" {
                if only {
                    return Err(Failure(2, "--only: needs a photon estimator, not pt".into()));
                }
                Method::Pt
            } else {
                let combine = match combine {
                    CombineArg::Mis => Combine::Mis,
                    CombineArg::Avg => Combine::Avg,
                };
                let set = EstimatorSet::parse(&estimator, combine, radius)
                    .map_err(|e| Failure(2, format!("--estimator: {e}")))?;
                if photons == 0 {
                    return Err(Failure(2, "--photons: expected a positive integer, found 0".into()));
                }
                Method::Photons { set, photons, only }
            };
            if max_bounces > 127 {
                return Err(Failure(
                    2,
                    format!("--max-bounces: expected at most 127, found {max_bounces}"),
                ));
            }
            if min_bounces == 0 || min_bounces > max_bounces {
                return Err(Failure(
                    2,
                    format!(
                        "--min-bounces: expected an integer in 1..={max_bounces} (--max-bounces), found {min_bounces}"
                    ),
                ));
            }
            if min_bounces > 1 && paths != Paths::Medium {
                return Err(Failure(
                    2,
                    "--min-bounces: only with --paths medium (paths with surface vertices are not counted by length)"
                        .into(),
                ));
            }
            let pass_budget = match (passes, time) {
                (Some(0), _) => return Err(Failure(2, "--passes: expected a positive integer, found 0".into())),
                (Some(n), _) => Passes::Count(n),
                (None, Some(t)) if t.is_finite() && t > 0.0 => Passes::Time(Duration::from_secs_f64(t)),
                (None, Some(t)) => {
                    return Err(Failure(
                        2,
                        format!("--time: expected a positive number of seconds, found {t}"),
                    ));
                }
                (None, None) => Passes::Count(1),
            };
            let spp = match (spp, &method, pass_budget) {
                (Some(0), _, _) => return Err(Failure(2, "--spp: expected a positive integer, found 0".into())),
                (Some(n), _, _) => n,
                (None, Method::Pt, Passes::Time(_)) => 1,
                (None, Method::Pt, _) => DEFAULT_SPP,
                (None, Method::Photons { .. }, _) => 4,
            };
            if !exposure.is_finite() {
                return Err(Failure(
                    2,
                    format!("--exposure: expected a finite number, found {exposure}"),
                ));
            }
            let loaded = scene_file::load(&scene).map_err(|e| Failure(2, e.to_string()))?;
            for w in &loaded.warnings {
                eprintln!("warning: {w}");
            }
            let class = match paths {
                Paths::Single => PathClass::Single,
                Paths::Medium => PathClass::Medium,
                Paths::All => PathClass::All,
            };
            // Ctrl-C: finish the pass in flight, write what there is, exit 130.
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let flag = stop.clone();
            let _ = ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::Relaxed));
            let settings = RenderSettings {
                pt: PtConfig {
                    filter: if min_bounces > 1 {
                        PathFilter {
                            all_medium: LengthSet::range(min_bounces, max_bounces),
                            other: false,
                        }
                    } else {
                        PathFilter::ALL
                    },
                    ..PtConfig::new(class, max_bounces)
                },
                method,
                spp,
                passes: pass_budget,
                seed,
                threads,
                simd: !no_simd,
                stop: Some(stop.clone()),
            };
            let planned = coverage(&settings);
            let bar = match pass_budget {
                Passes::Count(n) => indicatif::ProgressBar::new(n as u64),
                Passes::Time(t) => indicatif::ProgressBar::new(t.as_millis() as u64),
            };
            bar.set_style(
                indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {msg} (eta {eta})")
                    .map_err(|e| Failure(1, e.to_string()))?
                    .progress_chars("=> "),
            );
            if let Some(r) = &reference {
                let cam = &loaded.scene.camera;
                if (r.width, r.height) != (cam.width, cam.height) {
                    return Err(Failure(
                        2,
                        format!(
                            "--reference: the image is {}x{}, the scene renders {}x{}",
                            r.width, r.height, cam.width, cam.height
                        ),
                    ));
                }
                if r.pixels.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(Failure(2, "--reference: the image has NaN or infinite pixels".into()));
                }
            }
            // The report is created now and gets one line per pass, appended
            // and flushed as each pass ends, so an interrupted render keeps it.
            let mut report_file = match &report {
                Some(path) => Some(psurf::output::ReportFile::create(path).map_err(|e| Failure(1, e))?),
                None => None,
            };
            let mut report_error = None;
            let (img, stats) = render_with_progress(&loaded, &settings, |p| {
                match pass_budget {
                    Passes::Count(_) => bar.set_position(p.passes),
                    Passes::Time(_) => bar.set_position(p.elapsed.as_millis() as u64),
                }
                bar.set_message(format!("{} passes, {} spp", p.passes, p.spp));
                if let Some(Err(e)) = report_file
                    .as_mut()
                    .map(|f| f.append(&psurf::output::report_line(p, reference.as_ref())))
                {
                    report_error.get_or_insert(e);
                }
            })
            .map_err(|e| Failure(1, e))?;
            bar.finish_and_clear();
            if let Some(e) = report_error {
                return Err(Failure(1, e));
            }
            let cam = &loaded.scene.camera;
            let secs = stats.elapsed.as_secs_f64();
            println!("scene:      {}", loaded.name);
            match &settings.method {
                Method::Pt => println!("estimator:  pt (volumetric path tracing, NEE + MIS)"),
                Method::Photons { set, photons, only } => {
                    let combine = if set.members.len() > 1 {
                        match set.combine {
                            Combine::Mis => " (MIS, balance heuristic)",
                            Combine::Avg => " (average)",
                        }
                    } else {
                        ""
                    };
                    println!("estimator:  {}{combine}", set.name());
                    if set.members.iter().any(|k| !k.unbiased()) {
                        println!("radius:     {}", set.radius);
                    }
                    println!("photons:    {photons} paths per pass");
                    let runs = |s: psurf_core::pt::LengthSet| {
                        let r: Vec<String> = s
                            .runs(max_bounces)
                            .map(|(a, b)| if a == b { format!("{a}") } else { format!("{a}-{b}") })
                            .collect();
                        if r.is_empty() { "none".to_owned() } else { r.join(", ") }
                    };
                    println!(
                        "split:      estimators compute all-medium paths with {} scattering vertices; {}",
                        runs(stats.coverage),
                        if *only {
                            "the rest is left out (--only)".to_owned()
                        } else {
                            format!("pt computes the rest of `{}`", class.name())
                        }
                    );
                    if stats.coverage.is_empty() && !planned.is_empty() {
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
                "samples:    {} spp in {} pass{} ({} camera samples), seed {seed}",
                stats.spp,
                stats.passes,
                if stats.passes == 1 { "" } else { "es" },
                stats.spp * cam.width as u64 * cam.height as u64
            );
            println!(
                "threads:    {}",
                if threads == 0 {
                    rayon::current_num_threads()
                } else {
                    threads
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
            if stats.non_finite > 0 {
                eprintln!(
                    "warning: {} camera samples were not finite and were dropped",
                    stats.non_finite
                );
            }
            if let Some(r) = &reference {
                let e = psurf::output::error_against(&img, r);
                println!(
                    "error:      relMSE {:.4e}, MSE {:.4e}, mean {:.6} vs reference {:.6} (bias {:+.3}%)",
                    e.rel_mse,
                    e.mse,
                    e.mean,
                    e.reference_mean,
                    100.0 * (e.mean / e.reference_mean - 1.0)
                );
            }
            write_exr(&out, &img).map_err(|e| Failure(1, e))?;
            println!("wrote:      {}", out.display());
            if !no_png {
                write_png(&png, &img, exposure).map_err(|e| Failure(1, e))?;
                println!("wrote:      {}", png.display());
            }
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
    }
}

/// A binary built for x86-64-v3 (see `.cargo/config.toml`) would fault on a
/// CPU without AVX2/FMA; say so instead.
fn check_cpu() -> Result<(), String> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")) {
            return Err(
                "this psurf was built for x86-64-v3 (AVX2 + FMA), which this CPU lacks; \
                 rebuild it for the baseline: RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release -p psurf"
                    .to_owned(),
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
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(code, msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(code)
        }
    }
}
