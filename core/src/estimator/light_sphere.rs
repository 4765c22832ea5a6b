//! Photon spheres at the light vertex: single scattering from point and spot
//! lights (estimators.md §4.1). The emitted direction ω_l is integrated; the
//! merge vertex sweeps the sphere of centre x_l (the light) and radius t̂_l,
//! the photon's sampled first flight. Per root of the camera ray,
//!
//! ```text
//! C = W · ρ(ω* · -d) T_cam(s) / J,   J = t̂_l² |ω* · d|,
//! W = I(ω*) / p_light · [T/p](t̂_l) σ_s / N,
//! ```
//!
//! with ω* = (y_0* - x_l)/t̂_l and one shadow ray y_0* → x_l. The emission is
//! evaluated in the new direction: I(ω*)/p_light = β_l⁺ p_ω for a point light
//! (p_ω = 1/(4π)), and the same inside a spot's cone (p_ω = 1/(2π(1 - cos))),
//! 0 outside it. The kept dimension is the flight length t̂_l; its density
//! must not depend on the integrated direction, so only lights inside the
//! medium (or in unbounded media) get spheres: there the flight starts at the
//! light in every direction and its density is the free-flight pdf. Lights
//! outside a medium box, and area lights, are left to the other estimators.

use super::Build;
use super::mis::{self, PathKey};
use super::sphere::{SPHERE_MIN_COS, intersect};
use super::{EvalContext, Segment, Surface, positive, roots, usable};
use crate::geometry::Aabb;
use crate::light::Light;
use crate::math::PI;
use crate::phase::one_minus_plus_cos;
use crate::photon::VertexKind;
use crate::pt::SHADOW_END_EPS;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// A spot light's cone, for the emission test at the new direction.
#[derive(Clone, Copy, Debug)]
pub struct Cone {
    /// Unit axis.
    pub axis: Vec3,
    /// 1 - cos of the half-angle (kept apart for narrow cones).
    pub one_minus_cos: f32,
}

/// A photon sphere about a point or spot light.
#[derive(Clone, Copy, Debug)]
pub struct LightSpherePrim {
    /// Centre x_l (the light's position).
    pub center: Vec3,
    /// Radius t̂_l.
    pub radius: f32,
    /// Ray-independent weight W (for directions the light emits into).
    pub weight: Rgb,
    /// The spot's cone; `None` for a point light.
    pub cone: Option<Cone>,
    /// Solid-angle density of the emitted direction (for MIS with cones).
    pub emission_pdf: f32,
    /// The spot's direction, zero for a point light (for MIS with cones).
    pub light_axis: Vec3,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

impl Surface for LightSpherePrim {
    type Hit = f32;
    type Hits = [Option<f32>; 2];

    fn bounds(&self) -> Aabb {
        self.bbox
    }

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<f32>; 2] {
        roots(intersect(
            self.center,
            self.radius,
            seg.ray.o,
            seg.ray.d,
            seg.s_min,
            seg.s_max,
        ))
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, ctx: &EvalContext<'_, G>, seg: &Segment, s: f32, rays: &mut u64) -> Rgb {
        let d = seg.ray.d;
        let y0 = seg.ray.at(s);
        let w = (y0 - self.center).normalize();
        if let Some(cone) = self.cone
            && one_minus_plus_cos(w, cone.axis).0 > cone.one_minus_cos
        {
            return Rgb::ZERO;
        }
        let r2 = self.radius * self.radius;
        let jac = r2 * w.dot(d).abs();
        // The shadow ray stops short of the light, as the path tracer's do
        // (a light may sit on a surface).
        if !(jac > SPHERE_MIN_COS * r2 && ctx.visible(y0, -w, self.radius * (1.0 - SHADOW_END_EPS), rays)) {
            return Rgb::ZERO;
        }
        let c = self.weight * (ctx.medium.phase.eval(w, -d) / jac) * ctx.camera_transmittance(seg, s);
        let (pdf, light_axis) = (self.emission_pdf, self.light_axis);
        mis::weighted(ctx, self.key, c, y0, d, |z| {
            z.set_last(w, self.radius);
            z.emission_pdf = pdf;
            z.light_axis = light_axis;
        })
    }
}

/// The sphere of one photon path about its light, if the light is a point or
/// spot light inside the medium and single scattering is in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<LightSpherePrim>) {
    let (path, medium, inv_n) = (b.path, b.medium, b.inv_n);
    if !b.coverage.contains(1) {
        return;
    }
    let Some(xl) = path.first().filter(|v| v.kind == VertexKind::Light) else {
        return;
    };
    let (p_dir, cone) = match b.lights.get(xl.light as usize) {
        Some(Light::Point { .. }) => (1.0 / (4.0 * PI), None),
        Some(Light::Spot {
            direction,
            one_minus_cos_cone,
            ..
        }) => (
            1.0 / (2.0 * PI * one_minus_cos_cone),
            Some(Cone {
                axis: *direction,
                one_minus_cos: *one_minus_cos_cone,
            }),
        ),
        _ => return,
    };
    if xl.t_enter != 0.0 || !medium.contains(xl.pos) {
        return;
    }
    let r = xl.t_hat;
    let weight = xl.beta * (p_dir * inv_n) * xl.seg_weight * medium.sigma_s;
    if !(positive(r) && usable(weight)) {
        return;
    }
    let Some(bbox) = super::clip_bounds(Aabb::new(xl.pos - r, xl.pos + r), medium) else {
        return;
    };
    out.push(LightSpherePrim {
        center: xl.pos,
        radius: r,
        weight,
        cone,
        emission_pdf: p_dir,
        light_axis: cone.map_or(Vec3::ZERO, |c| c.axis),
        bbox,
        key: b.key(1),
    });
}
