//! Image output: float EXR and a tone-mapped sRGB PNG preview, both written
//! atomically (a temporary file in the same folder, then a rename).

use crate::render::Image;
use std::path::{Path, PathBuf};

/// Why an image, a report or a merge could not be written or read;
/// displayed as the message the command line prints.
#[derive(Debug)]
pub enum OutputError {
    /// A file could not be written (`why`: the system's or encoder's message).
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        why: String,
    },
    /// The output path is a folder.
    IsFolder {
        /// The path.
        path: PathBuf,
    },
    /// The image could not be written at its path but was at `fallback`.
    WrittenElsewhere {
        /// Why its path failed.
        error: Box<OutputError>,
        /// Where it was written instead.
        fallback: PathBuf,
    },
    /// A file is not a readable OpenEXR image.
    Read {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        why: String,
    },
    /// A psurf header attribute is missing or malformed.
    BadRecord {
        /// The file.
        path: PathBuf,
        /// The attribute.
        attribute: String,
    },
    /// `merge` without inputs.
    NoInputs,
    /// A merge input without psurf's render record.
    NotPsurf {
        /// The file.
        path: PathBuf,
    },
    /// A file is not a readable PNG image.
    ReadPng {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        why: String,
    },
    /// No folder to cache measured picks in.
    NoCacheFolder,
    /// A chart or strip could not be drawn.
    Draw {
        /// The file it was for.
        path: PathBuf,
        /// The plotting library's message.
        why: String,
    },
    /// A merge input rendered with other settings than the first.
    OtherSettings {
        /// The file.
        path: PathBuf,
        /// The first input.
        first: PathBuf,
        /// Its settings.
        settings: String,
        /// The first input's.
        first_settings: String,
    },
    /// A merge input of another size than the first.
    OtherSize {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: (u32, u32),
        /// The first input.
        first: PathBuf,
        /// The first input's size.
        first_size: (u32, u32),
    },
    /// Merge inputs holding the same passes.
    Overlap {
        /// The first pass in more than one input.
        first: u64,
        /// The end of the overlap.
        end: u64,
        /// The seed.
        seed: u64,
    },
}

impl OutputError {
    /// [`OutputError::Write`] of `path` with `e`'s message.
    pub fn write(path: &Path, e: impl std::fmt::Display) -> Self {
        OutputError::Write {
            path: path.to_path_buf(),
            why: e.to_string(),
        }
    }
}

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputError::Write { path, why } => write!(f, "cannot write {}: {why}", path.display()),
            OutputError::IsFolder { path } => write!(f, "cannot write {}: it is a folder", path.display()),
            OutputError::WrittenElsewhere { error, fallback } => {
                write!(f, "{error}; the image was written to {} instead", fallback.display())
            }
            OutputError::Read { path, why } => write!(f, "cannot read {} as an OpenEXR image: {why}", path.display()),
            OutputError::BadRecord { path, attribute } => write!(
                f,
                "{}: header attribute {attribute} is missing or malformed",
                path.display()
            ),
            OutputError::NoInputs => write!(f, "no inputs to merge"),
            OutputError::ReadPng { path, why } => write!(f, "cannot read {} as a PNG image: {why}", path.display()),
            OutputError::NoCacheFolder => write!(f, "no cache folder (set PSURF_CACHE_DIR or HOME)"),
            OutputError::Draw { path, why } => write!(f, "cannot draw {}: {why}", path.display()),
            OutputError::NotPsurf { path } => write!(
                f,
                "{}: not written by psurf (no {KEY_SETTINGS} header attribute)",
                path.display()
            ),
            OutputError::OtherSettings {
                path,
                first,
                settings,
                first_settings,
            } => write!(
                f,
                "{}: rendered with other settings than {}:\n  {settings}\n  {first_settings}",
                path.display(),
                first.display()
            ),
            OutputError::OtherSize {
                path,
                size,
                first,
                first_size,
            } => write!(
                f,
                "{}: the image is {}x{}, {} is {}x{}",
                path.display(),
                size.0,
                size.1,
                first.display(),
                first_size.0,
                first_size.1
            ),
            OutputError::Overlap { first, end, seed } => write!(
                f,
                "the inputs overlap: passes {first}..{end} of seed {seed} are in more than one input"
            ),
        }
    }
}

impl std::error::Error for OutputError {}

impl From<OutputError> for String {
    fn from(e: OutputError) -> String {
        e.to_string()
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Writes to a temporary file with `write`, then renames it onto `path`.
/// Writes `text` to `path` through a temporary file and a rename, so the
/// file is whole or absent.
pub fn write_text(path: &Path, text: &str) -> Result<(), OutputError> {
    atomically(path, |tmp| std::fs::write(tmp, text).map_err(|e| e.to_string()))
}

fn atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), OutputError> {
    let tmp = temp_path(path);
    match write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(|e| e.to_string())) {
        Ok(()) => Ok(()),
        Err(why) => {
            let _ = std::fs::remove_file(&tmp);
            Err(OutputError::Write {
                path: path.to_path_buf(),
                why,
            })
        }
    }
}

/// Checks, before a render, that `path` can be written the way
/// [`write_exr`] and [`write_png`] write it: creates and removes the
/// temporary file they would create next to it. A render whose output
/// folder is missing or read-only then fails at once, not after its
/// render time has been spent.
pub fn check_writable(path: &Path) -> Result<(), OutputError> {
    if path.is_dir() {
        return Err(OutputError::IsFolder {
            path: path.to_path_buf(),
        });
    }
    let tmp = temp_path(path);
    std::fs::File::create(&tmp).map_err(|e| OutputError::write(path, e))?;
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// A per-pass report file: created with its header, then one line appended
/// (in one write, flushed) per pass.
pub struct ReportFile {
    file: std::fs::File,
    path: PathBuf,
}

impl ReportFile {
    /// Creates (or truncates) the file and writes the header.
    pub fn create(path: &Path) -> Result<Self, OutputError> {
        let mut r = ReportFile {
            file: std::fs::File::create(path).map_err(|e| OutputError::write(path, e))?,
            path: path.to_path_buf(),
        };
        r.append(REPORT_HEADER)?;
        Ok(r)
    }

    /// Appends one line.
    pub fn append(&mut self, line: &str) -> Result<(), OutputError> {
        use std::io::Write;
        let text = format!("{line}\n");
        self.file
            .write_all(text.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|e| OutputError::write(&self.path, e))
    }
}

/// A run of passes `first..first + count` rendered with `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct PassRange {
    /// The seed.
    pub seed: u64,
    /// The first pass index.
    pub first: u64,
    /// How many passes.
    pub count: u64,
}

/// What an EXR written by psurf records of the render that made it, in its
/// header (`psurf.*` attributes): enough to merge renders split across
/// machines.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderRecord {
    /// [`crate::render::settings_key`]: renders merge only if these match.
    pub settings: String,
    /// The passes, as disjoint runs.
    pub passes: Vec<PassRange>,
    /// Photon paths traced in all passes.
    pub photon_paths: u64,
    /// Camera samples per pixel in all passes (of the photon estimators in a
    /// photon render).
    pub spp: u64,
    /// Camera samples per pixel of the path-traced complement in all passes.
    pub spp_pt: u64,
    /// The pass sizes and the split, as text (informative).
    pub split: String,
}

impl RenderRecord {
    /// The number of passes.
    pub fn pass_count(&self) -> u64 {
        self.passes.iter().map(|r| r.count).sum()
    }
}

const KEY_SETTINGS: &str = "psurf.settings";
const KEY_PASSES: &str = "psurf.passes";
const KEY_PHOTONS: &str = "psurf.photon_paths";
const KEY_SPP: &str = "psurf.spp";
const KEY_SPP_PT: &str = "psurf.spp_pt";
const KEY_SPLIT: &str = "psurf.split";
const KEY_PASS_COUNT: &str = "psurf.pass_count";
const KEY_SEED: &str = "psurf.seed";

/// `seed:first+count` runs, comma-separated.
fn format_passes(ranges: &[PassRange]) -> String {
    let r: Vec<String> = ranges
        .iter()
        .map(|r| format!("{}:{}+{}", r.seed, r.first, r.count))
        .collect();
    r.join(",")
}

fn parse_passes(text: &str) -> Option<Vec<PassRange>> {
    text.split(',')
        .map(|run| {
            let (seed, rest) = run.split_once(':')?;
            let (first, count) = rest.split_once('+')?;
            Some(PassRange {
                seed: seed.parse().ok()?,
                first: first.parse().ok()?,
                count: count.parse().ok()?,
            })
        })
        .collect()
}

/// Latin-1 text for an EXR attribute (other characters become '?').
fn exr_text(s: &str) -> exr::meta::attribute::Text {
    let latin: String = s.chars().map(|c| if (c as u32) < 256 { c } else { '?' }).collect();
    exr::meta::attribute::Text::new_or_panic(latin)
}

/// Writes a linear float32 RGB OpenEXR file, with `record` in its header.
/// Every EXR psurf writes holds a finished render: where the write fails
/// (a full disk, or the folder removed after [`check_writable`]), the image
/// is written to the system's temporary folder as `psurf-PID-NAME` instead,
/// so its render time is not lost, and the error names both paths.
pub fn write_exr(path: &Path, img: &Image, record: Option<&RenderRecord>) -> Result<(), OutputError> {
    let Err(e) = write_exr_at(path, img, record) else {
        return Ok(());
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let fallback = std::env::temp_dir().join(format!("psurf-{}-{name}", std::process::id()));
    match write_exr_at(&fallback, img, record) {
        Ok(()) => Err(OutputError::WrittenElsewhere {
            error: Box::new(e),
            fallback,
        }),
        Err(_) => Err(e),
    }
}

/// [`write_exr`] at `path` alone.
fn write_exr_at(path: &Path, img: &Image, record: Option<&RenderRecord>) -> Result<(), OutputError> {
    use exr::meta::attribute::AttributeValue;
    use exr::prelude::*;
    atomically(path, |tmp| {
        let w = img.width as usize;
        let layer = Layer::new(
            (w, img.height as usize),
            LayerAttributes::default(),
            Encoding::FAST_LOSSLESS,
            SpecificChannels::rgb(|pos: Vec2<usize>| {
                let p = img.pixels[pos.y() * w + pos.x()];
                (p[0], p[1], p[2])
            }),
        );
        let mut image = exr::image::Image::from_layer(layer);
        if let Some(r) = record {
            let other = &mut image.attributes.other;
            let mut put = |k: &str, v: String| other.insert(exr_text(k), AttributeValue::Text(exr_text(&v)));
            put(KEY_SETTINGS, r.settings.clone());
            put(KEY_PASSES, format_passes(&r.passes));
            put(KEY_PHOTONS, r.photon_paths.to_string());
            put(KEY_SPP, r.spp.to_string());
            put(KEY_SPP_PT, r.spp_pt.to_string());
            put(KEY_SPLIT, r.split.clone());
            put(KEY_PASS_COUNT, r.pass_count().to_string());
            if let [one] = r.passes[..] {
                put(KEY_SEED, one.seed.to_string());
            }
        }
        image.write().to_file(tmp).map_err(|e| e.to_string())
    })
}

/// Reads the first RGB(A) layer of an EXR file.
pub fn read_exr(path: &Path) -> Result<Image, OutputError> {
    read_exr_with_record(path).map(|(img, _)| img)
}

/// Reads the first RGB(A) layer of an EXR file and, if psurf wrote it, the
/// record of its render (an error if that record is malformed).
pub fn read_exr_with_record(path: &Path) -> Result<(Image, Option<RenderRecord>), OutputError> {
    use exr::meta::attribute::AttributeValue;
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .map_err(|e| OutputError::Read {
        path: path.to_path_buf(),
        why: e.to_string(),
    })?;
    // A single-part file has one header: unknown attributes are read back
    // into the layer's attributes, whichever side wrote them.
    let get = |k: &str| {
        let k = exr_text(k);
        match img
            .attributes
            .other
            .get(&k)
            .or_else(|| img.layer_data.attributes.other.get(&k))
        {
            Some(AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        }
    };
    let record = match get(KEY_SETTINGS) {
        None => None,
        Some(settings) => {
            let bad = |k: &str| OutputError::BadRecord {
                path: path.to_path_buf(),
                attribute: k.to_owned(),
            };
            let passes = get(KEY_PASSES)
                .and_then(|t| parse_passes(&t))
                .ok_or_else(|| bad(KEY_PASSES))?;
            let num = |k: &str| get(k).and_then(|t| t.parse::<u64>().ok()).ok_or_else(|| bad(k));
            Some(RenderRecord {
                settings,
                passes,
                photon_paths: num(KEY_PHOTONS)?,
                spp: num(KEY_SPP)?,
                spp_pt: get(KEY_SPP_PT).and_then(|t| t.parse().ok()).unwrap_or(0),
                split: get(KEY_SPLIT).unwrap_or_default(),
            })
        }
    };
    let size = img.layer_data.size;
    let image = crate::render::Image {
        width: size.width() as u32,
        height: size.height() as u32,
        pixels: img.layer_data.channel_data.pixels.1,
    };
    Ok((image, record))
}

/// Merges renders of the same settings into the image one run over all
/// their passes gives: the mean weighted by samples (photon paths where
/// every input has them, else camera samples, both parts), which is the
/// pass-weighted mean for passes of one size and stays unbiased for passes
/// of different sizes. Refuses (naming the file)
/// inputs without a psurf record, of other settings or size, or whose
/// passes overlap (the same samples twice).
pub fn merge(inputs: &[(PathBuf, Image, Option<RenderRecord>)]) -> Result<(Image, RenderRecord), OutputError> {
    let Some((first_path, first, Some(first_rec))) = inputs.first() else {
        return Err(match inputs.first() {
            None => OutputError::NoInputs,
            Some((p, _, _)) => OutputError::NotPsurf { path: p.clone() },
        });
    };
    let mut ranges = Vec::new();
    let (mut photons, mut spp, mut spp_pt) = (0, 0, 0);
    let mut sum = vec![[0.0f64; 3]; first.pixels.len()];
    let by_photons = inputs
        .iter()
        .all(|(_, _, r)| r.as_ref().is_some_and(|r| r.photon_paths > 0));
    let mut total_weight = 0.0;
    for (path, img, rec) in inputs {
        let rec = rec
            .as_ref()
            .ok_or_else(|| OutputError::NotPsurf { path: path.clone() })?;
        if rec.settings != first_rec.settings {
            return Err(OutputError::OtherSettings {
                path: path.clone(),
                first: first_path.clone(),
                settings: rec.settings.clone(),
                first_settings: first_rec.settings.clone(),
            });
        }
        if (img.width, img.height) != (first.width, first.height) {
            return Err(OutputError::OtherSize {
                path: path.clone(),
                size: (img.width, img.height),
                first: first_path.clone(),
                first_size: (first.width, first.height),
            });
        }
        let n = if by_photons {
            rec.photon_paths as f64
        } else {
            (rec.spp + rec.spp_pt).max(rec.pass_count()) as f64
        };
        total_weight += n;
        for (s, p) in sum.iter_mut().zip(&img.pixels) {
            for c in 0..3 {
                s[c] += n * p[c] as f64;
            }
        }
        ranges.extend(rec.passes.iter().copied());
        photons += rec.photon_paths;
        spp += rec.spp;
        spp_pt += rec.spp_pt;
    }
    ranges.sort();
    let mut merged: Vec<PassRange> = Vec::new();
    for r in ranges {
        match merged.last_mut() {
            Some(last) if last.seed == r.seed && r.first < last.first + last.count => {
                return Err(OutputError::Overlap {
                    first: r.first,
                    end: (last.first + last.count).min(r.first + r.count),
                    seed: r.seed,
                });
            }
            Some(last) if last.seed == r.seed && r.first == last.first + last.count => last.count += r.count,
            _ => merged.push(r),
        }
    }
    let record = RenderRecord {
        settings: first_rec.settings.clone(),
        passes: merged,
        photon_paths: photons,
        spp,
        spp_pt,
        split: first_rec.split.clone(),
    };
    let inv = 1.0 / total_weight.max(1.0);
    let image = Image {
        width: first.width,
        height: first.height,
        pixels: sum.iter().map(|s| s.map(|v| (v * inv) as f32)).collect(),
    };
    Ok((image, record))
}

/// Linear to sRGB-encoded 8-bit, with clamping to [0, 1].
pub fn srgb8(v: f32) -> u8 {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Writes an 8-bit sRGB PNG preview, scaled by 2^`exposure`.
pub fn write_png(path: &Path, img: &Image, exposure: f32) -> Result<(), OutputError> {
    let scale = 2f32.powf(exposure);
    let data: Vec<u8> = img.pixels.iter().flat_map(|p| p.map(|c| srgb8(c * scale))).collect();
    write_png_rgb8(path, img.width, img.height, &data)
}

/// Writes 8-bit sRGB pixels (row-major RGB triples) as a PNG.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<(), OutputError> {
    atomically(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| e.to_string())?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = enc.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(data).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())
    })
}

/// The standard error of the mean of the passes' image means; `None` for
/// fewer than two passes.
pub fn pass_mean_se(pass_means: &[f64]) -> Option<f64> {
    let n = pass_means.len();
    if n < 2 {
        return None;
    }
    let m = pass_means.iter().sum::<f64>() / n as f64;
    let var = pass_means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
    Some((var / n as f64).sqrt())
}

/// Error of an image against a reference of the same size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageError {
    /// Mean over pixels and channels of (x - r)² / (r² + 0.01).
    pub rel_mse: f64,
    /// Mean over pixels and channels of (x - r)².
    pub mse: f64,
    /// Mean of the image.
    pub mean: f64,
    /// Mean of the reference.
    pub reference_mean: f64,
    /// The share of the relMSE in the 0.1% of pixels with the largest error
    /// (at least one pixel): how much of the error is in the tails.
    pub top_share: f64,
}

/// The error of `img` against `reference` (same size).
pub fn error_against(img: &Image, reference: &Image) -> ImageError {
    let (mut rel, mut mse) = (0.0, 0.0);
    let mut per_pixel = Vec::with_capacity(img.pixels.len());
    for (p, r) in img.pixels.iter().zip(&reference.pixels) {
        let mut px = 0.0;
        for c in 0..3 {
            let (x, r) = (p[c] as f64, r[c] as f64);
            mse += (x - r) * (x - r);
            px += (x - r) * (x - r) / (r * r + 0.01);
        }
        rel += px;
        per_pixel.push(px);
    }
    let top = per_pixel.len().div_ceil(1000).max(1).min(per_pixel.len());
    let top_sum: f64 = if top > 0 {
        per_pixel.select_nth_unstable_by(top - 1, |a, b| b.total_cmp(a));
        per_pixel[..top].iter().sum()
    } else {
        0.0
    };
    let n = (3 * img.pixels.len()).max(1) as f64;
    ImageError {
        rel_mse: rel / n,
        mse: mse / n,
        mean: img.mean(),
        reference_mean: reference.mean(),
        top_share: if rel > 0.0 { top_sum / rel } else { 0.0 },
    }
}

/// The header of the per-pass error report (`--report`).
pub const REPORT_HEADER: &str = "pass,elapsed_s,photon_paths,camera_samples,spp,mean,mean_se,rel_mse,mse,bias,bias_se,own_rel_mse,spp_pt,pass_photons,pass_spp,pass_spp_pt";

/// One line of the per-pass report: the running image's mean and the
/// standard error of that mean from the passes' own means, and, with a
/// reference, relMSE, MSE and the bias of the mean (with the same s.e.).
/// Unknown values are left empty.
pub fn report_line(report: &crate::render::PassReport, reference: Option<&Image>) -> String {
    let img = report.image;
    let mean = img.mean();
    let se = pass_mean_se(report.pass_means)
        .map(|v| format!("{v:.6e}"))
        .unwrap_or_default();
    let err = reference.map(|r| error_against(img, r));
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.6e}")).unwrap_or_default();
    format!(
        "{},{:.4},{},{},{},{:.6e},{},{},{},{},{},{},{},{},{},{}",
        report.passes,
        report.elapsed.as_secs_f64(),
        report.photon_paths,
        report.spp * img.width as u64 * img.height as u64,
        report.spp,
        mean,
        se,
        opt(err.map(|e| e.rel_mse)),
        opt(err.map(|e| e.mse)),
        opt(err.map(|e| e.mean - e.reference_mean)),
        if err.is_some() { se.clone() } else { String::new() },
        opt(report.self_rel_mse),
        report.spp_pt,
        report.size.photons,
        report.size.spp,
        report.size.spp_pt,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32) -> Image {
        Image {
            width: w,
            height: h,
            pixels: vec![[0.5; 3]; (w * h) as usize],
        }
    }

    fn record(settings: &str, first: u64) -> RenderRecord {
        RenderRecord {
            settings: settings.into(),
            passes: vec![PassRange {
                seed: 1,
                first,
                count: 2,
            }],
            photon_paths: 0,
            spp: 4,
            spp_pt: 0,
            split: String::new(),
        }
    }

    /// Each refusal of `merge` and of the output checks is its own variant,
    /// and displays the message the command line prints.
    #[test]
    fn output_errors_are_variants_with_the_messages_of_the_cli() {
        assert!(matches!(merge(&[]), Err(OutputError::NoInputs)));
        let a = PathBuf::from("a.exr");
        let b = PathBuf::from("b.exr");
        let e = merge(&[(a.clone(), image(2, 2), None)]).unwrap_err();
        assert!(matches!(&e, OutputError::NotPsurf { path } if *path == a), "{e}");
        assert!(e.to_string().contains("not written by psurf"), "{e}");
        let e = merge(&[
            (a.clone(), image(2, 2), Some(record("x", 0))),
            (b.clone(), image(2, 2), Some(record("y", 2))),
        ])
        .unwrap_err();
        assert!(
            matches!(&e, OutputError::OtherSettings { path, .. } if *path == b),
            "{e}"
        );
        let e = merge(&[
            (a.clone(), image(2, 2), Some(record("x", 0))),
            (b.clone(), image(3, 2), Some(record("x", 2))),
        ])
        .unwrap_err();
        assert!(matches!(e, OutputError::OtherSize { size: (3, 2), .. }), "{e}");
        let e = merge(&[
            (a.clone(), image(2, 2), Some(record("x", 0))),
            (b, image(2, 2), Some(record("x", 1))),
        ])
        .unwrap_err();
        assert!(
            matches!(
                e,
                OutputError::Overlap {
                    first: 1,
                    end: 2,
                    seed: 1
                }
            ),
            "{e}"
        );
        assert!(merge(&[(a, image(2, 2), Some(record("x", 0)))]).is_ok());
        let dir = std::env::temp_dir();
        let e = check_writable(&dir).unwrap_err();
        assert!(matches!(e, OutputError::IsFolder { .. }), "{e}");
        assert!(e.to_string().ends_with("it is a folder"), "{e}");
    }
}
