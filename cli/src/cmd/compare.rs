//! `psurf compare`: estimators at equal time or equal photon count against one reference.

use crate::*;

/// The arguments of `psurf compare`.
#[derive(Args)]
pub struct CompareArgs {
    /// Scene file or builtin:NAME.
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Comma-separated estimators (pt, auto, or any `render --estimator`).
    #[arg(long, default_value = "pt,beams,3-planes")]
    pub estimators: String,
    /// Seconds per estimator (with --equal time).
    #[arg(long, default_value_t = 10.0)]
    pub time: f64,
    /// Equal wall time per estimator, or an equal photon count (the same
    /// --passes of --photons each; pt then runs the same passes).
    #[arg(long, value_enum, default_value = "time")]
    pub equal: EqualArg,
    /// Passes per estimator with --equal photons.
    #[arg(long, default_value_t = 4)]
    pub passes: u32,
    /// Camera samples per pixel per pass.
    #[arg(long)]
    pub spp: Option<u32>,
    #[command(flatten)]
    pub photon: PhotonArgs,
    #[command(flatten)]
    pub transport: Transport,
    /// Reference image; default: a path-traced reference rendered first for
    /// --reference-time seconds (its own error is reported and subtracted).
    #[arg(long, value_name = "REF.exr")]
    pub reference: Option<PathBuf>,
    /// Seconds for the reference when none is given (default 4 x --time).
    #[arg(long)]
    pub reference_time: Option<f64>,
    /// Folder for the table, the CSV, the plot, the strip and the images.
    #[arg(long, default_value = "compare")]
    pub out_dir: PathBuf,
    /// Exposure of the image strip in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
}

/// Runs the command.
pub fn run(args: CompareArgs, approximate: bool) -> Result<(), Failure> {
    let CompareArgs {
        scene,
        estimators,
        time,
        equal,
        passes,
        spp,
        photon,
        transport,
        reference,
        reference_time,
        out_dir,
        exposure,
    } = args;
    check_exposure(exposure)?;
    if !(time.is_finite() && time > 0.0) {
        return Err(bad(format!(
            "--time: expected a positive number of seconds, found {time}"
        )));
    }
    if passes == 0 {
        return Err(bad("--passes: expected a positive integer, found 0"));
    }
    if spp == Some(0) {
        return Err(bad("--spp: expected a positive integer, found 0"));
    }
    let reference_time = reference_time.unwrap_or(4.0 * time);
    if !(reference_time.is_finite() && reference_time > 0.0) {
        return Err(bad(format!(
            "--reference-time: expected a positive number of seconds, found {reference_time}"
        )));
    }
    let pt = pt_config(&transport)?;
    let loaded = load_scene(&scene, approximate)?;
    let names: Vec<&str> = estimators.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if names.is_empty() {
        return Err(bad("--estimators: expected a comma-separated list, found none"));
    }
    let budget = match equal {
        EqualArg::Time => Passes::Time(Duration::from_secs_f64(time)),
        EqualArg::Photons => Passes::Count(passes),
    };
    let stop = stop_flag();
    let mut runs = Vec::new();
    for name in &names {
        let m = method(name, &photon, COMPARE_PHOTONS, &loaded, &pt)
            .map_err(|Failure(c, e)| Failure(c, format!("{name}: {e}")))?;
        let spp_value = spp.unwrap_or(1);
        let timed = matches!(equal, EqualArg::Time);
        let limit = memory_limit(&transport)?;
        runs.push(CompareRun {
            label: name.to_string(),
            // At equal time each run is budgeted like `render --time`:
            // the sizes not given are chosen by its pilot.
            settings: RenderSettings {
                budget: free_sizes(timed, photon.photons, spp, spp),
                ..command_settings(pt, m, spp_value, budget, &transport, !photon.no_simd, &stop)
            },
        });
        check_memory(&loaded, &mut runs.last_mut().expect("just pushed").settings, limit)
            .map_err(|Failure(c, e)| Failure(c, format!("{name}: {e}")))?;
    }
    // The folder is made and checked before the first render (the
    // reference may take minutes).
    std::fs::create_dir_all(&out_dir).map_err(|e| Failure(1, format!("cannot create {}: {e}", out_dir.display())))?;
    check_writable(&out_dir.join("table.md"))?;
    let reference = match &reference {
        Some(p) => compare::Reference {
            image: read_reference(p, &loaded)?,
            own_rel_mse: None,
            source: p.display().to_string(),
        },
        None => {
            eprintln!("rendering a path-traced reference for {reference_time} s (give --reference to reuse one)");
            let time = Passes::Time(Duration::from_secs_f64(reference_time));
            let settings = RenderSettings {
                seed: transport.seed ^ REFERENCE_SEED,
                ..command_settings(pt, Method::Pt, 1, time, &transport, true, &stop)
            };
            let (image, stats) = psurf::render::render(&loaded, &settings).map_err(|e| Failure(1, e.to_string()))?;
            let path = out_dir.join("reference.exr");
            write_exr(&path, &image, Some(&record(&loaded, &settings, &stats)))
                .map_err(|e| Failure(1, e.to_string()))?;
            compare::Reference {
                image,
                own_rel_mse: stats.self_rel_mse,
                source: format!("pt, {} s, {} spp ({})", reference_time, stats.spp, path.display()),
            }
        }
    };
    let equal = match equal {
        EqualArg::Time => Equal::Time,
        EqualArg::Photons => Equal::Photons,
    };
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let summary = compare::run(&loaded, &runs, &reference, equal, &out_dir, exposure, |label, p| {
        if terminal {
            eprint!("\r{label}: {} passes, {:.1} s   ", p.passes, p.elapsed.as_secs_f64());
        }
    })
    .map_err(|e| Failure(1, e.to_string()))?;
    if terminal {
        eprintln!();
    }
    print!("{}", summary.table);
    for f in &summary.files {
        println!("wrote:      {}", f.display());
    }
    if stop.load(Ordering::Relaxed) {
        return Err(Failure(
            130,
            "interrupted; the table and images of the finished runs were written".into(),
        ));
    }
    Ok(())
}
