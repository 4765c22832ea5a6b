//! Photon cones at the light vertex: single scattering from point and spot
//! lights (estimators.md §4.1). The azimuth of the emitted direction about
//! the light's axis and the first flight's length are integrated; the merge
//! vertex sweeps the cone of apex x_l, that axis and the photon's polar
//! angle, up to the sampled length t̂_l (survival form, as for the cones at
//! medium vertices). Per root,
//!
//! ```text
//! C = W · S(t*) ρ(ω* · -d) T_cam(s) / J,   J = t* |(a - μ ω*) · d|,
//! W = β_l⁺ σ_s / (2π N),
//! ```
//!
//! since I(ω*) / (p_light p(μ)) = β_l⁺ p_ω / p(μ) = β_l⁺ / (2π) for both a
//! point light (p_ω = 1/(4π), p(μ) = 1/2 about any axis) and a spot light
//! (p_ω = 1/(2π(1 - cos)), p(μ) = 1/(1 - cos) about its direction; every
//! direction of the cone keeps μ, so it stays inside the spot). The axis is
//! the spot's direction, and for point lights [`POINT_AXIS`]; lights inside
//! the medium only, as for [`super::light_sphere`]. One shadow ray y_0* →
//! x_l. Needle cones along the axis and rays in a cone's tangent plane are
//! singular; `light-spheres` covers them by MIS.

use super::Build;
use super::cone::{CONE_MIN_SIN, intersect, scaled_normal};
use super::mis::{self, PathKey};
use super::{EvalContext, Segment, Surface, circle_bounds, clip_bounds, positive, roots, usable};
use crate::geometry::Aabb;
use crate::light::Light;
use crate::math::{PI, safe_sqrt};
use crate::photon::VertexKind;
use crate::pt::SHADOW_END_EPS;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// The cone axis at point lights (their emission is uniform, so any axis
/// gives the same density of the polar cosine): the scene's up direction.
pub const POINT_AXIS: Vec3 = Vec3::Y;

/// The cone axis for a stored light axis (zero: a point light).
#[inline]
pub fn axis(stored: Vec3) -> Vec3 {
    if stored == Vec3::ZERO { POINT_AXIS } else { stored }
}

/// A photon cone at a point or spot light.
#[derive(Clone, Copy, Debug)]
pub struct LightConePrim {
    /// Apex x_l (the light's position).
    pub apex: Vec3,
    /// Unit axis (the spot's direction, or [`POINT_AXIS`]).
    pub axis: Vec3,
    /// The stored axis for MIS (zero for a point light).
    pub light_axis: Vec3,
    /// cos θ = axis · ω_l.
    pub mu: f32,
    /// Slant length bound t̂_l.
    pub len: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Solid-angle density of the emitted direction (for MIS with spheres).
    pub emission_pdf: f32,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

impl Surface for LightConePrim {
    type Hit = f32;
    type Hits = [Option<f32>; 2];

    fn bounds(&self) -> Aabb {
        self.bbox
    }

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<f32>; 2] {
        let (o, d) = (seg.ray.o, seg.ray.d);
        roots(intersect(
            self.apex, self.axis, self.mu, self.len, o, d, seg.s_min, seg.s_max,
        ))
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, ctx: &EvalContext<'_, G>, seg: &Segment, s: f32, rays: &mut u64) -> Rgb {
        let d = seg.ray.d;
        let y0 = seg.ray.at(s);
        let x = y0 - self.apex;
        let t = x.length();
        let w = x / t;
        let jac = scaled_normal(self.axis, self.mu, w, t).dot(d).abs();
        if !(jac > CONE_MIN_SIN * t && ctx.visible(y0, -w, t * (1.0 - SHADOW_END_EPS), rays)) {
            return Rgb::ZERO;
        }
        let medium = ctx.medium;
        let c = self.weight
            * (medium.phase.eval(w, -d) / jac)
            * ctx.camera_transmittance(seg, s)
            * medium.survival_weight(t);
        let (pdf, light_axis) = (self.emission_pdf, self.light_axis);
        mis::weighted(ctx, self.key, c, y0, d, |z| {
            z.set_last(w, t);
            z.emission_pdf = pdf;
            z.light_axis = light_axis;
        })
    }
}

/// The emission density and stored axis of a point or spot light, if it is one.
pub(super) fn light_params(light: Option<&Light>) -> Option<(f32, Vec3, Option<f32>)> {
    match light {
        Some(Light::Point { .. }) => Some((1.0 / (4.0 * PI), Vec3::ZERO, None)),
        Some(Light::Spot {
            direction,
            one_minus_cos_cone,
            ..
        }) => Some((
            1.0 / (2.0 * PI * one_minus_cos_cone),
            *direction,
            Some(*one_minus_cos_cone),
        )),
        _ => None,
    }
}

/// The cone of one photon path at its light, if the light is a point or spot
/// light inside the medium and single scattering is in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<LightConePrim>) {
    let (path, medium, inv_n) = (b.path, b.medium, b.inv_n);
    if !b.coverage.contains(1) {
        return;
    }
    let Some(xl) = path.first().filter(|v| v.kind == VertexKind::Light) else {
        return;
    };
    let Some((emission_pdf, light_axis, _)) = light_params(b.lights.get(xl.light as usize)) else {
        return;
    };
    if xl.t_enter != 0.0 || !medium.contains(xl.pos) {
        return;
    }
    let axis = axis(light_axis);
    let mu = axis.dot(xl.dir).clamp(-1.0, 1.0);
    let len = xl.t_hat;
    let weight = xl.beta * medium.sigma_s * (inv_n / (2.0 * PI));
    if !(positive(len) && usable(weight)) {
        return;
    }
    let sin = safe_sqrt((1.0 - mu) * (1.0 + mu));
    let bbox = circle_bounds(xl.pos + axis * (len * mu), axis, len * sin).with_point(xl.pos);
    let Some(bbox) = clip_bounds(bbox, medium) else {
        return;
    };
    out.push(LightConePrim {
        apex: xl.pos,
        axis,
        light_axis,
        mu,
        len,
        weight,
        emission_pdf,
        bbox,
        key: b.key(1),
    });
}
