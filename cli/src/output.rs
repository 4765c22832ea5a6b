//! Image output: float EXR and a tone-mapped sRGB PNG preview, both written
//! atomically (a temporary file in the same folder, then a rename).

use crate::render::Image;
use std::path::{Path, PathBuf};

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Writes to a temporary file with `write`, then renames it onto `path`.
fn atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let tmp = temp_path(path);
    match write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(|e| e.to_string())) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(format!("cannot write {}: {e}", path.display()))
        }
    }
}

/// A per-pass report file: created with its header, then one line appended
/// (in one write, flushed) per pass.
pub struct ReportFile {
    file: std::fs::File,
    path: PathBuf,
}

impl ReportFile {
    /// Creates (or truncates) the file and writes the header.
    pub fn create(path: &Path) -> Result<Self, String> {
        let mut r = ReportFile {
            file: std::fs::File::create(path).map_err(|e| format!("cannot write {}: {e}", path.display()))?,
            path: path.to_path_buf(),
        };
        r.append(REPORT_HEADER)?;
        Ok(r)
    }

    /// Appends one line.
    pub fn append(&mut self, line: &str) -> Result<(), String> {
        use std::io::Write;
        let text = format!("{line}\n");
        self.file
            .write_all(text.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }
}

/// Writes a linear float32 RGB OpenEXR file.
pub fn write_exr(path: &Path, img: &Image) -> Result<(), String> {
    atomically(path, |tmp| {
        let w = img.width as usize;
        exr::prelude::write_rgb_file(tmp, w, img.height as usize, |x, y| {
            let p = img.pixels[y * w + x];
            (p[0], p[1], p[2])
        })
        .map_err(|e| e.to_string())
    })
}

/// Reads the first RGB(A) layer of an EXR file.
pub fn read_exr(path: &Path) -> Result<Image, String> {
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .map_err(|e| format!("cannot read {} as an OpenEXR image: {e}", path.display()))?;
    let size = img.layer_data.size;
    Ok(crate::render::Image {
        width: size.width() as u32,
        height: size.height() as u32,
        pixels: img.layer_data.channel_data.pixels.1,
    })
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
pub fn write_png(path: &Path, img: &Image, exposure: f32) -> Result<(), String> {
    let scale = 2f32.powf(exposure);
    let data: Vec<u8> = img.pixels.iter().flat_map(|p| p.map(|c| srgb8(c * scale))).collect();
    atomically(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| e.to_string())?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), img.width, img.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = enc.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&data).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())
    })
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
}

/// The error of `img` against `reference` (same size).
pub fn error_against(img: &Image, reference: &Image) -> ImageError {
    let (mut rel, mut mse) = (0.0, 0.0);
    for (p, r) in img.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (x, r) = (p[c] as f64, r[c] as f64);
            mse += (x - r) * (x - r);
            rel += (x - r) * (x - r) / (r * r + 0.01);
        }
    }
    let n = (3 * img.pixels.len()).max(1) as f64;
    ImageError {
        rel_mse: rel / n,
        mse: mse / n,
        mean: img.mean(),
        reference_mean: reference.mean(),
    }
}

/// The header of the per-pass error report (`--report`).
pub const REPORT_HEADER: &str = "pass,elapsed_s,photon_paths,camera_samples,spp,mean,mean_se,rel_mse,mse,bias,bias_se";

/// One line of the per-pass report: the running image's mean and the
/// standard error of that mean from the passes' own means, and, with a
/// reference, relMSE, MSE and the bias of the mean (with the same s.e.).
/// Unknown values are left empty.
pub fn report_line(report: &crate::render::PassReport, reference: Option<&Image>) -> String {
    let img = report.image;
    let n = report.pass_means.len();
    let mean = img.mean();
    let se = if n > 1 {
        let m = report.pass_means.iter().sum::<f64>() / n as f64;
        let var = report.pass_means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
        format!("{:.6e}", (var / n as f64).sqrt())
    } else {
        String::new()
    };
    let err = reference.map(|r| error_against(img, r));
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.6e}")).unwrap_or_default();
    format!(
        "{},{:.4},{},{},{},{:.6e},{},{},{},{},{}",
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
    )
}
