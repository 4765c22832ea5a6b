//! BSDFs, media, phase functions and (under `--approximate`) textures.

use super::props::{FileCtx, Props, Value};
use crate::json::SceneError;
use glam::{DVec3, Vec3};
use psurf_core::phase::Phase;
use roxmltree::Node;
use std::path::Path;

/// A scattering model of a shape.
#[derive(Clone, Copy, Debug)]
pub(super) enum Bsdf {
    Diffuse(Vec3),
    /// Index-matched boundary (a medium's box).
    Null,
}

/// A homogeneous medium as the file gives it.
#[derive(Clone, Copy, Debug)]
pub(super) struct MediumSpec {
    pub(super) sigma_s: Vec3,
    pub(super) sigma_a: Vec3,
    pub(super) phase: Phase,
}

pub(super) fn non_negative(cx: &FileCtx, node: Node, c: DVec3) -> Result<Vec3, SceneError> {
    let v = c.as_vec3();
    if v.is_finite() && v.cmpge(Vec3::ZERO).all() {
        Ok(v)
    } else {
        Err(cx.error(node, "a colour of finite values >= 0", format!("{c}")))
    }
}

/// The colour property `name` of `p`, finite and >= 0; `default` if absent.
pub(super) fn non_negative_prop(cx: &FileCtx, p: &mut Props, name: &str, default: Vec3) -> Result<Vec3, SceneError> {
    Ok(p.color(cx, name)?
        .map(|(c, n)| non_negative(cx, n, c))
        .transpose()?
        .unwrap_or(default))
}

/// A diffuse BSDF's `reflectance` (Mitsuba's default 0.5), in [0, 1].
pub(super) fn reflectance(cx: &FileCtx, p: &mut Props) -> Result<Vec3, SceneError> {
    match p.color(cx, "reflectance")? {
        None => Ok(Vec3::splat(0.5)),
        Some((c, n)) => {
            let v = non_negative(cx, n, c)?;
            if v.cmple(Vec3::ONE).all() {
                Ok(v)
            } else {
                Err(cx.error(n, "a reflectance in [0, 1]", format!("{c}")))
            }
        }
    }
}

/// A `<medium type="homogeneous">`.
pub(super) fn medium(cx: &FileCtx, node: Node) -> Result<MediumSpec, SceneError> {
    let ty = cx.req_attr(node, "type")?;
    if ty != "homogeneous" {
        return Err(cx.unsupported(node, "<medium type=\"homogeneous\">"));
    }
    let mut p = Props::read(cx, node)?;
    let sigma_t = non_negative_prop(cx, &mut p, "sigma_t", Vec3::ONE)?;
    let albedo = match p.color(cx, "albedo")? {
        None => Vec3::splat(0.75),
        Some((c, n)) => {
            let v = non_negative(cx, n, c)?;
            if !v.cmple(Vec3::ONE).all() {
                return Err(cx.error(n, "an albedo in [0, 1]", format!("{c}")));
            }
            v
        }
    };
    let scale = p.number(cx, "scale")?.unwrap_or(1.0);
    if scale < 0.0 {
        return Err(cx.error(node, "a scale >= 0", format!("{scale}")));
    }
    p.ignore(&["sample_emitters", "has_spectral_extinction"]);
    let mut phase = Phase::Isotropic;
    for (v, n, _) in p.take_objects() {
        match (v, n.tag_name().name()) {
            (Value::Object, "phase") => phase = read_phase(cx, n)?,
            _ => return Err(cx.unsupported(n, "a <phase> in the medium")),
        }
    }
    p.done(cx)?;
    let st = sigma_t * scale as f32;
    if !st.is_finite() {
        return Err(cx.error(node, "sigma_t x scale finite in f32", format!("{st}")));
    }
    let sigma_s = st * albedo;
    Ok(MediumSpec {
        sigma_s,
        sigma_a: (st - sigma_s).max(Vec3::ZERO),
        phase,
    })
}

pub(super) fn read_phase(cx: &FileCtx, node: Node) -> Result<Phase, SceneError> {
    let ty = cx.req_attr(node, "type")?;
    let mut p = Props::read(cx, node)?;
    let phase = match ty.as_str() {
        "isotropic" => Phase::Isotropic,
        "hg" => {
            let g = p.number(cx, "g")?.unwrap_or(0.8);
            if !(g > -1.0 && g < 1.0) {
                return Err(cx.error(node, "a g in (-1, 1)", format!("{g}")));
            }
            Phase::HenyeyGreenstein { g: g as f32 }
        }
        _ => return Err(cx.unsupported(node, "<phase type=\"isotropic\"> or \"hg\"")),
    };
    p.done(cx)?;
    Ok(phase)
}

/// The mean colour of a `<texture>` (`--approximate`): a checkerboard's two
/// colours averaged (Mitsuba's defaults 0.4 and 0.2), a bitmap's pixels
/// averaged (PNG as sRGB, EXR as linear), 0.5 for any other.
pub(super) fn texture_mean(cx: &FileCtx, node: Node) -> Result<DVec3, SceneError> {
    let ty = cx.attr(node, "type")?.unwrap_or_default();
    let mut p = Props::read(cx, node)?;
    match ty.as_str() {
        "checkerboard" => {
            let a = p.color(cx, "color0")?.map_or(DVec3::splat(0.4), |c| c.0);
            let b = p.color(cx, "color1")?.map_or(DVec3::splat(0.2), |c| c.0);
            Ok(0.5 * (a + b))
        }
        "bitmap" => {
            let (name, n) = p
                .text(cx, "filename")?
                .ok_or_else(|| cx.error(node, "a <string name=\"filename\">", "none"))?;
            image_mean(&cx.dir.join(&name))
                .map_err(|e| cx.error(n, "a readable PNG or EXR image", format!("\"{name}\" ({e})")))
        }
        _ => Ok(DVec3::splat(0.5)),
    }
}

/// The mean linear colour of a PNG (sRGB-encoded) or EXR image.
pub(super) fn image_mean(path: &Path) -> Result<DVec3, crate::output::OutputError> {
    let read = |e: &dyn std::fmt::Display| crate::output::OutputError::ReadPng {
        path: path.to_path_buf(),
        why: e.to_string(),
    };
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        let img = crate::output::read_exr(path)?;
        let n = img.pixels.len().max(1) as f64;
        let sum = img
            .pixels
            .iter()
            .fold(DVec3::ZERO, |s, p| s + Vec3::from(*p).as_dvec3());
        return Ok(sum / n);
    }
    let file = std::fs::File::open(path).map_err(|e| read(&e))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| read(&e))?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or_else(|| read(&"image too large"))?];
    let info = reader.next_frame(&mut buf).map_err(|e| read(&e))?;
    let channels = info.color_type.samples();
    let linear = |v: u8| {
        let c = v as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let (mut sum, mut n) = (DVec3::ZERO, 0usize);
    for px in buf[..info.buffer_size()].chunks_exact(channels) {
        let rgb = if channels >= 3 {
            DVec3::new(linear(px[0]), linear(px[1]), linear(px[2]))
        } else {
            DVec3::splat(linear(px[0]))
        };
        sum += rgb;
        n += 1;
    }
    Ok(sum / n.max(1) as f64)
}
