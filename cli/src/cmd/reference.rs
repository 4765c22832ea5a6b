//! `psurf reference`: a long path-traced reference with its own error estimate.

use crate::*;

/// The arguments of `psurf reference`.
#[derive(Args)]
pub struct ReferenceArgs {
    /// Scene file or builtin:NAME.
    #[arg(default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Render for this many seconds.
    #[arg(long)]
    pub time: f64,
    #[command(flatten)]
    pub transport: Transport,
    /// Camera samples per pixel per pass.
    #[arg(long, default_value_t = 1)]
    pub spp: u32,
    /// Output OpenEXR file.
    #[arg(long, default_value = "reference.exr")]
    pub out: PathBuf,
    /// Tone-mapped sRGB PNG preview (not written unless given).
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: ReferenceArgs, approximate: bool) -> Result<(), Failure> {
    let ReferenceArgs {
        scene,
        time,
        transport,
        spp,
        out,
        png,
    } = args;
    let budget = pass_budget(None, Some(time))?;
    if spp == 0 {
        return Err(bad("--spp: expected a positive integer, found 0"));
    }
    let pt = pt_config(&transport)?;
    let loaded = load_scene(&scene, approximate)?;
    check_writable(&out)?;
    if let Some(png) = &png {
        check_writable(png)?;
    }
    let stop = stop_flag();
    let settings = command_settings(pt, Method::Pt, spp, budget, &transport, true, &stop);
    let bar = progress_bar(budget)?;
    let (img, stats) = render_with_progress(&loaded, &settings, |p| show_progress(&bar, budget, p))
        .map_err(|e| Failure(1, e.to_string()))?;
    bar.finish_and_clear();
    println!("scene:      {}", loaded.name);
    println!(
        "reference:  pt, {} spp in {} passes, {:.3} s",
        stats.spp,
        stats.passes,
        stats.elapsed.as_secs_f64()
    );
    match stats.self_rel_mse {
        Some(e) => println!("own error:  relMSE {e:.4e} expected from the variance between passes"),
        None => println!("own error:  unknown (one pass)"),
    }
    write_exr(&out, &img, Some(&record(&loaded, &settings, &stats))).map_err(|e| Failure(1, e.to_string()))?;
    println!("wrote:      {}", out.display());
    if let Some(png) = png {
        write_png(&png, &img, 0.0).map_err(|e| Failure(1, e.to_string()))?;
        println!("wrote:      {}", png.display());
    }
    interrupted(&stats)
}
