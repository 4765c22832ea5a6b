//! `psurf compare`: estimators run one after the other on the same scene,
//! for the same wall time or the same photon count, against one reference;
//! a table, the per-pass error curves (CSV), a log-log plot of relMSE
//! against time and an image strip with false-colour error images.

use crate::output::{OutputError, error_against, pass_mean_se, write_exr, write_png, write_png_rgb8};
use crate::render::{Image, Method, PassReport, RenderError, RenderSettings, render_with_progress};
use crate::scene_file::LoadedScene;
use std::path::{Path, PathBuf};

/// What each estimator gets the same of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Equal {
    /// Wall time.
    Time,
    /// Photon paths (the same passes of the same photon count); the table's
    /// time column is then the comparison.
    Photons,
}

/// The image every run is compared against.
pub struct Reference {
    /// The image.
    pub image: Image,
    /// Its own expected relMSE (from the variance between its passes), when
    /// known: subtracted in the table's `relMSE net` column.
    pub own_rel_mse: Option<f64>,
    /// Where it came from (for the table).
    pub source: String,
}

/// One estimator of a comparison.
pub struct CompareRun {
    /// Its name in the table, the plot and the file names.
    pub label: String,
    /// Its render settings (the pass budget is the comparison's).
    pub settings: RenderSettings,
}

/// One point of an error curve: after a pass.
#[derive(Clone, Copy, Debug)]
pub struct CurvePoint {
    /// Passes done.
    pub passes: u64,
    /// Seconds since the run's first pass started.
    pub elapsed: f64,
    /// relMSE against the reference.
    pub rel_mse: f64,
    /// MSE against the reference.
    pub mse: f64,
    /// Image mean minus reference mean.
    pub bias: f64,
    /// Standard error of the image mean from the passes (0 after one pass).
    pub bias_se: f64,
}

/// The outcome of one run.
pub struct RunResult {
    /// Its label.
    pub label: String,
    /// The error after every pass.
    pub curve: Vec<CurvePoint>,
    /// The final image.
    pub image: Image,
    /// Photon paths traced.
    pub photon_paths: u64,
    /// Rays traced.
    pub rays: u64,
    /// Wall time of all passes.
    pub seconds: f64,
}

/// What [`run`] wrote.
pub struct Summary {
    /// The results, in run order.
    pub results: Vec<RunResult>,
    /// The table as Markdown.
    pub table: String,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// A label as a file name: letters, digits, '-' and '.', the rest '_'.
pub fn file_stem(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Why a comparison failed: a render, or an output.
#[derive(Debug)]
pub enum CompareError {
    /// A run's render failed.
    Render(RenderError),
    /// A file could not be written or drawn.
    Output(OutputError),
}

impl std::fmt::Display for CompareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompareError::Render(e) => write!(f, "{e}"),
            CompareError::Output(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CompareError {}

impl From<RenderError> for CompareError {
    fn from(e: RenderError) -> Self {
        CompareError::Render(e)
    }
}

impl From<OutputError> for CompareError {
    fn from(e: OutputError) -> Self {
        CompareError::Output(e)
    }
}

/// Runs every estimator of `runs` in turn and writes, into `out_dir`:
/// `table.md` and `table.csv` (final error, passes, time, throughput),
/// `curves.csv` (the error after every pass: the data of the plot),
/// `relmse.png` (relMSE against time, log-log, one line per run),
/// `strip.png` (reference and images, with false-colour relative squared
/// error below each) and `<label>.exr` for each run. `progress` is called
/// after every pass.
pub fn run(
    loaded: &LoadedScene,
    runs: &[CompareRun],
    reference: &Reference,
    equal: Equal,
    out_dir: &Path,
    exposure: f32,
    mut progress: impl FnMut(&str, &PassReport) + Send,
) -> Result<Summary, CompareError> {
    std::fs::create_dir_all(out_dir).map_err(|e| OutputError::write(out_dir, e))?;
    let mut results = Vec::new();
    let mut files = Vec::new();
    for r in runs {
        let mut curve = Vec::new();
        let (image, stats) = render_with_progress(loaded, &r.settings, |p| {
            let e = error_against(p.image, &reference.image);
            curve.push(CurvePoint {
                passes: p.passes,
                elapsed: p.elapsed.as_secs_f64(),
                rel_mse: e.rel_mse,
                mse: e.mse,
                bias: e.mean - e.reference_mean,
                bias_se: pass_mean_se(p.pass_means).unwrap_or(0.0),
            });
            progress(&r.label, p);
        })?;
        let path = out_dir.join(format!("{}.exr", file_stem(&r.label)));
        write_exr(&path, &image, None)?;
        files.push(path);
        results.push(RunResult {
            label: r.label.clone(),
            curve,
            image,
            photon_paths: stats.photon_paths,
            rays: stats.rays,
            seconds: stats.elapsed.as_secs_f64(),
        });
        if stats.interrupted {
            break;
        }
    }
    let table = table(&results, runs, reference, equal);
    let md = out_dir.join("table.md");
    std::fs::write(&md, &table).map_err(|e| OutputError::write(&md, e))?;
    files.push(md);
    let csv = out_dir.join("table.csv");
    std::fs::write(&csv, table_csv(&results, reference)).map_err(|e| OutputError::write(&csv, e))?;
    files.push(csv);
    let curves = out_dir.join("curves.csv");
    std::fs::write(&curves, curves_csv(&results)).map_err(|e| OutputError::write(&curves, e))?;
    files.push(curves);
    let plot = out_dir.join("relmse.png");
    plot_curves(&plot, &results, reference)?;
    files.push(plot);
    let strip = out_dir.join("strip.png");
    image_strip(&strip, &results, reference, exposure)?;
    files.push(strip);
    let preview = out_dir.join("reference.png");
    write_png(&preview, &reference.image, exposure)?;
    files.push(preview);
    Ok(Summary { results, table, files })
}

fn last(r: &RunResult) -> CurvePoint {
    *r.curve.last().expect("a run has at least one pass")
}

/// The Markdown table.
fn table(results: &[RunResult], runs: &[CompareRun], reference: &Reference, equal: Equal) -> String {
    let mut t = format!(
        "Equal {}; reference: {}{}\n\n",
        match equal {
            Equal::Time => "time",
            Equal::Photons => "photon count",
        },
        reference.source,
        match reference.own_rel_mse {
            Some(e) => format!(" (own relMSE {e:.3e}, subtracted in `net`)"),
            None => String::new(),
        }
    );
    t += "| estimator | relMSE | relMSE net | MSE | bias ± s.e. | passes | time (s) | photons/s | rays/s |\n";
    t += "|---|---|---|---|---|---|---|---|---|\n";
    for (r, run) in results.iter().zip(runs) {
        let p = last(r);
        let photons = match &run.settings.method {
            Method::Pt => "-".to_owned(),
            Method::Photons { .. } => format!("{:.3e}", r.photon_paths as f64 / r.seconds.max(1e-9)),
        };
        t += &format!(
            "| {} | {:.3e} | {} | {:.3e} | {:+.3e} ± {} | {} | {:.2} | {} | {:.3e} |\n",
            r.label,
            p.rel_mse,
            net(p.rel_mse, reference),
            p.mse,
            p.bias,
            if p.passes > 1 {
                format!("{:.1e}", p.bias_se)
            } else {
                "-".to_owned()
            },
            p.passes,
            r.seconds,
            photons,
            r.rays as f64 / r.seconds.max(1e-9)
        );
    }
    t
}

/// relMSE minus the reference's own, formatted (`-` when unknown).
fn net(rel_mse: f64, reference: &Reference) -> String {
    match reference.own_rel_mse {
        Some(own) => format!("{:.3e}", rel_mse - own),
        None => "-".to_owned(),
    }
}

/// The header of `table.csv`.
pub const TABLE_HEADER: &str =
    "estimator,rel_mse,rel_mse_net,mse,bias,bias_se,passes,time_s,photon_paths,photons_per_s,rays_per_s";

fn table_csv(results: &[RunResult], reference: &Reference) -> String {
    let mut s = format!("{TABLE_HEADER}\n");
    for r in results {
        let p = last(r);
        let net = reference
            .own_rel_mse
            .map(|o| format!("{:.6e}", p.rel_mse - o))
            .unwrap_or_default();
        s += &format!(
            "{},{:.6e},{net},{:.6e},{:.6e},{:.6e},{},{:.4},{},{:.6e},{:.6e}\n",
            r.label,
            p.rel_mse,
            p.mse,
            p.bias,
            p.bias_se,
            p.passes,
            r.seconds,
            r.photon_paths,
            r.photon_paths as f64 / r.seconds.max(1e-9),
            r.rays as f64 / r.seconds.max(1e-9)
        );
    }
    s
}

/// The header of `curves.csv`.
pub const CURVES_HEADER: &str = "estimator,pass,elapsed_s,rel_mse,mse,bias,bias_se";

fn curves_csv(results: &[RunResult]) -> String {
    let mut s = format!("{CURVES_HEADER}\n");
    for r in results {
        for p in &r.curve {
            s += &format!(
                "{},{},{:.4},{:.6e},{:.6e},{:.6e},{:.6e}\n",
                r.label, p.passes, p.elapsed, p.rel_mse, p.mse, p.bias, p.bias_se
            );
        }
    }
    s
}

/// Registers the embedded DejaVu Sans as plotters' "sans-serif" (once).
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is a valid TrueType file; if registration ever failed, the
        // plots would lack text but still be drawn.
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Colour of line `i` of the plot.
fn line_colour(i: usize) -> plotters::style::RGBColor {
    const C: [(u8, u8, u8); 8] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
    ];
    let (r, g, b) = C[i % C.len()];
    plotters::style::RGBColor(r, g, b)
}

/// relMSE against time, log-log, one line per run (and the reference's own
/// error as a dashed level when known).
fn plot_curves(path: &Path, results: &[RunResult], reference: &Reference) -> Result<(), OutputError> {
    use plotters::prelude::*;
    register_font();
    const W: u32 = 800;
    const H: u32 = 560;
    let pts = || {
        results
            .iter()
            .flat_map(|r| r.curve.iter())
            .filter(|p| p.elapsed > 0.0 && p.rel_mse > 0.0)
    };
    let (mut t0, mut t1, mut e0, mut e1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for p in pts() {
        t0 = t0.min(p.elapsed);
        t1 = t1.max(p.elapsed);
        e0 = e0.min(p.rel_mse);
        e1 = e1.max(p.rel_mse);
    }
    if let Some(own) = reference.own_rel_mse.filter(|e| *e > 0.0) {
        e0 = e0.min(own);
        e1 = e1.max(own);
    }
    if !(t1 > 0.0 && e1 > 0.0) {
        (t0, t1, e0, e1) = (0.1, 1.0, 1e-3, 1.0);
    }
    let (t0, t1) = (t0 / 1.5, t1 * 1.5);
    let (e0, e1) = (e0 / 2.0, e1 * 2.0);
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let err = |e: &dyn std::fmt::Display| OutputError::Draw {
            path: path.to_path_buf(),
            why: e.to_string(),
        };
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption("relMSE against render time", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(76)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("relMSE")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| if *v >= 1.0 { format!("{v:.0}") } else { format!("{v}") })
            .draw()
            .map_err(|e| err(&e))?;
        for (i, r) in results.iter().enumerate() {
            let c = line_colour(i);
            let line: Vec<(f64, f64)> = r
                .curve
                .iter()
                .filter(|p| p.elapsed > 0.0 && p.rel_mse > 0.0)
                .map(|p| (p.elapsed, p.rel_mse))
                .collect();
            chart
                .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(r.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2)));
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 2, c.filled())))
                .map_err(|e| err(&e))?;
        }
        if let Some(own) = reference.own_rel_mse.filter(|e| *e > 0.0) {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(t0, own), (t1, own)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| err(&e))?
                .label("reference's own error")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    write_png_rgb8(path, W, H, &buf)
}

/// An inferno-like ramp: `v` in [0, 1] to sRGB.
fn false_colour(v: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.02],
        [0.34, 0.06, 0.43],
        [0.73, 0.21, 0.33],
        [0.98, 0.55, 0.04],
        [0.99, 1.0, 0.64],
    ];
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 1.0 } * (STOPS.len() - 1) as f32;
    let k = (v as usize).min(STOPS.len() - 2);
    let f = v - k as f32;
    core::array::from_fn(|c| ((STOPS[k][c] * (1.0 - f) + STOPS[k + 1][c] * f) * 255.0 + 0.5) as u8)
}

/// The false-colour error scale: log10 of the relative squared error from
/// [`ERR_LOG_MIN`] to [`ERR_LOG_MAX`].
const ERR_LOG_MIN: f32 = -4.0;
const ERR_LOG_MAX: f32 = 0.0;

/// Reference and runs side by side: tone-mapped images on top, per-pixel
/// relative squared error (x - r)²/(r² + 0.01), mean over channels, in false
/// colour (log scale) below; the reference's column shows the colour scale.
fn image_strip(path: &Path, results: &[RunResult], reference: &Reference, exposure: f32) -> Result<(), OutputError> {
    use plotters::prelude::*;
    register_font();
    let (iw, ih) = (reference.image.width as usize, reference.image.height as usize);
    // Small images are enlarged (nearest pixel) to at least 160 pixels wide.
    let zoom = 160usize.div_ceil(iw.max(1)).max(1);
    let (tw, th) = (iw * zoom, ih * zoom);
    const LABEL: usize = 26;
    const GAP: usize = 4;
    let cols = results.len() + 1;
    let w = cols * tw + (cols + 1) * GAP;
    let h = 2 * (th + LABEL) + GAP;
    let mut buf = vec![32u8; w * h * 3];
    let scale = 2f32.powf(exposure);
    let put = |buf: &mut [u8], x: usize, y: usize, rgb: [u8; 3]| {
        let i = 3 * (y * w + x);
        buf[i..i + 3].copy_from_slice(&rgb);
    };
    let images: Vec<&Image> = std::iter::once(&reference.image)
        .chain(results.iter().map(|r| &r.image))
        .collect();
    for (col, img) in images.iter().enumerate() {
        let x0 = GAP + col * (tw + GAP);
        for y in 0..th {
            for x in 0..tw {
                let k = (y / zoom) * iw + x / zoom;
                let p = img.pixels[k];
                put(&mut buf, x0 + x, LABEL + y, p.map(|c| crate::output::srgb8(c * scale)));
                let rgb = if col == 0 {
                    // The colour scale, left (low error) to right (high).
                    false_colour(x as f32 / (tw - 1).max(1) as f32)
                } else {
                    let r = reference.image.pixels[k];
                    let e: f32 = (0..3)
                        .map(|c| (p[c] - r[c]) * (p[c] - r[c]) / (r[c] * r[c] + 0.01))
                        .sum::<f32>()
                        / 3.0;
                    let v = (e.max(1e-30).log10() - ERR_LOG_MIN) / (ERR_LOG_MAX - ERR_LOG_MIN);
                    false_colour(v)
                };
                put(&mut buf, x0 + x, 2 * LABEL + th + GAP + y, rgb);
            }
        }
    }
    {
        let err = |e: &dyn std::fmt::Display| OutputError::Draw {
            path: path.to_path_buf(),
            why: e.to_string(),
        };
        let root = BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
        let font = ("sans-serif", 15).into_font().color(&WHITE);
        for col in 0..cols {
            let x0 = (GAP + col * (tw + GAP)) as i32;
            let (top, bottom) = if col == 0 {
                (
                    "reference".to_owned(),
                    format!("log10 rel. sq. error {ERR_LOG_MIN}..{ERR_LOG_MAX}"),
                )
            } else {
                let r = &results[col - 1];
                (r.label.clone(), format!("relMSE {:.2e}", last(r).rel_mse))
            };
            root.draw(&Text::new(top, (x0 + 2, 5), font.clone()))
                .map_err(|e| err(&e))?;
            root.draw(&Text::new(
                bottom,
                (x0 + 2, (LABEL + th + GAP + 5) as i32),
                font.clone(),
            ))
            .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    write_png_rgb8(path, w as u32, h as u32, &buf)
}
