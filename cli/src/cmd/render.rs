//! `psurf render`: a render under a time budget or a number of passes, `auto` resolved (measured, cached or by rules), the report and the error against a reference.

use crate::*;

/// The arguments of `psurf render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Scene file or builtin:NAME.
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Estimator: auto, pt, a name `psurf estimators` lists, or a
    /// combination a+b+c (e.g. cones+cylinders).
    #[arg(long, default_value = "auto", long_help = psurf::select::estimator_help())]
    pub estimator: String,
    #[command(flatten)]
    pub photon: PhotonArgs,
    #[command(flatten)]
    pub transport: Transport,
    /// Number of passes (independent photon sets and camera samples);
    /// without --passes or --time, a budget of 10 s.
    #[arg(long, conflicts_with = "time")]
    pub passes: Option<u32>,
    /// A time budget in seconds, counted from the command's start to the
    /// image written: pass sizes left free (--photons, --spp, --spp-pt)
    /// are chosen by a pilot of at most 5% of it, and passes run until it
    /// is spent. Not bit-reproducible (the sizes follow the clock); for
    /// that, give --passes and the sizes.
    #[arg(long, allow_negative_numbers = true)]
    pub time: Option<f64>,
    /// Index of the first pass: renders of disjoint pass ranges with the
    /// same seed merge (`psurf merge`) into the image of one long run.
    #[arg(long, default_value_t = 0)]
    pub first_pass: u64,
    /// Camera samples per pixel per pass (default: 16 for pt, 4 with photons;
    /// chosen by the budget under --time).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Camera samples per pixel per pass of the path-traced complement of
    /// a photon render (default: --spp; chosen by the budget under --time).
    #[arg(long)]
    pub spp_pt: Option<u32>,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Write a CSV line per pass: time, samples, mean and its standard
    /// error, the image's own expected relMSE, and with --reference
    /// relMSE, MSE and bias.
    #[arg(long, value_name = "REPORT.csv")]
    pub report: Option<PathBuf>,
    /// A reference image (EXR of the same size): print the error against it.
    #[arg(long, value_name = "REF.exr")]
    pub reference: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: RenderArgs, approximate: bool, given: &[String]) -> Result<(), Failure> {
    let RenderArgs {
        scene,
        estimator,
        photon,
        mut transport,
        passes,
        time,
        first_pass,
        mut spp,
        spp_pt,
        output,
        report,
        reference,
    } = args;
    let started = Instant::now();
    let mut budget = pass_budget(passes, time)?;
    check_exposure(output.exposure)?;
    let mut pt = pt_config(&transport)?;
    if estimator == "pt" && photon.only {
        return Err(bad("--only: needs a photon estimator, not pt"));
    }
    if spp == Some(0) {
        return Err(bad("--spp: expected a positive integer, found 0"));
    }
    if spp_pt == Some(0) {
        return Err(bad("--spp-pt: expected a positive integer, found 0"));
    }
    // Estimator names are checked before the scene is read.
    if estimator != "pt" && estimator != "auto" {
        EstimatorSet::parse(&estimator, Combine::Mis, photon.radius).map_err(|e| bad(format!("--estimator: {e}")))?;
    }
    let loaded = load_scene(&scene, approximate)?;
    // What the scene file says about the render (a Mitsuba
    // integrator's max_depth, a sampler's sample_count), where the
    // command line says nothing.
    let hints = loaded.render;
    if let Some(b) = hints.max_bounces
        && !given.iter().any(|g| g == "max_bounces")
    {
        transport.max_bounces = b;
        pt = pt_config(&transport)?;
    }
    if let Some(n) = hints.spp
        && passes.is_none()
        && time.is_none()
        && spp.is_none()
    {
        spp = Some(n);
        budget = Passes::Count(1);
    }
    let limit = memory_limit(&transport)?;
    let stop = stop_flag();
    let reference = match &reference {
        Some(p) => Some(read_reference(p, &loaded)?),
        None => None,
    };
    check_writable(&output.out)?;
    if !output.no_png {
        check_writable(&output.png)?;
    }
    let auto = if estimator == "auto" && !photon.only {
        resolve_auto(&loaded, &pt, &photon, &transport, budget, started, limit, &stop)?
    } else {
        Auto::Rules
    };
    let spec = auto.pick().unwrap_or(&estimator).to_owned();
    let method = method(&spec, &photon, RENDER_PHOTONS, &loaded, &pt)?;
    let budgeted = matches!(budget, Passes::Time(_));
    let spp_value = match (spp, &method, budget) {
        (Some(n), _, _) => n,
        (None, _, Passes::Time(_)) => 1,
        (None, Method::Pt, _) => DEFAULT_SPP,
        (None, Method::Photons { .. }, _) => 4,
    };
    let plan = match &auto {
        Auto::Measured { table, pick: Some(i) } => Some(table[*i].split.size),
        _ => None,
    };
    let mut settings = RenderSettings {
        spp_pt,
        first_pass,
        budget: Budget {
            plan,
            started: Some(started),
            ..free_sizes(budgeted, photon.photons, spp, spp_pt)
        },
        ..command_settings(pt, method, spp_value, budget, &transport, !photon.no_simd, &stop)
    };
    let memory = check_memory(&loaded, &mut settings, limit)?;
    let planned = coverage(&settings).union(psurf::render::surface_coverage(&settings));
    let bar = progress_bar(budget)?;
    // The report is created now and gets one line per pass, appended
    // and flushed as each pass ends, so an interrupted render keeps it.
    let mut report_file = match &report {
        Some(path) => Some(psurf::output::ReportFile::create(path).map_err(|e| Failure(1, e.to_string()))?),
        None => None,
    };
    let mut report_error = None;
    let (img, stats) = render_with_progress(&loaded, &settings, |p| {
        show_progress(&bar, budget, p);
        if let Some(Err(e)) = report_file
            .as_mut()
            .map(|f| f.append(&psurf::output::report_line(p, reference.as_ref())))
        {
            report_error.get_or_insert(e);
        }
    })
    .map_err(|e| Failure(1, e.to_string()))?;
    bar.finish_and_clear();
    if let Some(e) = report_error {
        return Err(Failure(1, e.to_string()));
    }
    if estimator == "auto" {
        auto.print();
    }
    print_summary(&loaded, &settings, &stats, planned, &transport, estimator == "auto");
    println!("memory:     about {} estimated peak", format_bytes(memory));
    if let Some(r) = &reference {
        let e = psurf::output::error_against(&img, r);
        println!(
            "error:      relMSE {:.4e}, MSE {:.4e}, mean {:.6} vs reference {:.6} (bias {:+.3}%); \
             top 0.1% of pixels {:.1}% of the relMSE",
            e.rel_mse,
            e.mse,
            e.mean,
            e.reference_mean,
            100.0 * (e.mean / e.reference_mean - 1.0),
            100.0 * e.top_share
        );
    }
    write_exr(&output.out, &img, Some(&record(&loaded, &settings, &stats))).map_err(|e| Failure(1, e.to_string()))?;
    println!("wrote:      {}", output.out.display());
    if !output.no_png {
        write_png(&output.png, &img, output.exposure).map_err(|e| Failure(1, e.to_string()))?;
        println!("wrote:      {}", output.png.display());
    }
    if let Passes::Time(t) = budget {
        println!(
            "budget:     {:.3} s of {:.3} s spent, from the command's start to the image written",
            started.elapsed().as_secs_f64(),
            t.as_secs_f64()
        );
    }
    if let Some(note) = &stats.budget_note {
        eprintln!("warning: {note}");
    }
    interrupted(&stats)
}

/// How `auto` was resolved.
enum Auto {
    /// Measured by a pilot of its candidates (`pick`: the chosen row).
    Measured {
        table: Vec<budget::Measured>,
        pick: Option<usize>,
    },
    /// A pick measured earlier for this scene and path class.
    Cached(String),
    /// By the rules of `psurf estimators` (or not `auto` at all).
    Rules,
}

impl Auto {
    /// The estimator set picked, where a measurement picked one.
    fn pick(&self) -> Option<&str> {
        match self {
            Auto::Measured { table, pick } => pick.map(|i| table[i].label.as_str()),
            Auto::Cached(p) => Some(p),
            Auto::Rules => None,
        }
    }

    /// The `auto:` lines of the summary.
    fn print(&self) {
        match self {
            Auto::Measured { table, pick } => {
                print!(
                    "auto:       measured pilot, relMSE x seconds per candidate:\n{}",
                    indent(&budget::measure_table(table, *pick))
                );
                if pick.is_none() {
                    println!("            (no candidate could be measured: the path tracer renders)");
                }
            }
            Auto::Cached(p) => println!(
                "auto:       {p}, measured earlier for this scene and path class (cached in {})",
                budget::pick_cache_path()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            ),
            Auto::Rules => println!(
                "auto:       picked by rules (a measured pick needs --time of at least {AUTO_MEASURE_SECS} s, \
                 or one cached by `psurf estimators --measure`)"
            ),
        }
    }
}

/// `auto` under a budget long enough for a pilot: measured (the pick cached
/// for later short renders); otherwise a cached pick, else the rules.
#[allow(clippy::too_many_arguments)]
fn resolve_auto(
    loaded: &LoadedScene,
    pt: &PtConfig,
    photon: &PhotonArgs,
    transport: &Transport,
    budget: Passes,
    started: Instant,
    limit: u64,
    stop: &Arc<AtomicBool>,
) -> Result<Auto, Failure> {
    let key = budget::pick_key(loaded, pt);
    Ok(match budget {
        Passes::Time(t) if t.as_secs_f64() >= AUTO_MEASURE_SECS => {
            let total = t.as_secs_f64();
            let left = total - started.elapsed().as_secs_f64();
            let pilot = 0.05 * total;
            let (table, pick) = measure_auto(loaded, pt, photon, transport, pilot, left - pilot, limit, stop, None)?;
            if let Some(i) = pick
                && let Err(e) = budget::store_pick(&key, &table[i].label)
            {
                eprintln!("warning: the measured pick is not cached: {e}");
            }
            Auto::Measured { table, pick }
        }
        _ => budget::cached_pick(&key).map_or(Auto::Rules, Auto::Cached),
    })
}
