//! Photon spheres at the light vertex: single scattering from point, spot
//! and area lights (docs/math/light-vertex.md). The emitted direction ω_l is
//! integrated; the merge vertex sweeps the sphere of centre x_l (the light,
//! or the photon's point on an area light) and radius t̂_l, the photon's
//! sampled first flight. Per root of the camera ray,
//!
//! ```text
//! C = W · p_e(ω*) ρ(ω* · -d) T_cam(s) / J,   J = t̂_l² |ω* · d|,
//! W = β_l⁺ [T/p](t̂_l) σ_s / N,
//! ```
//!
//! with ω* = (y_0* - x_l)/t̂_l, p_e the density with which the light samples
//! emitted directions ([`Emitter::pdf`]: I(ω*)/p_light = β_l⁺ p_e(ω*), 0
//! outside a spot's cone or behind an area light) and one shadow ray
//! y_0* → x_l. The kept dimension is the flight length t̂_l; its density must
//! not depend on the integrated direction, so only lights inside the medium
//! (or in unbounded media) get spheres: there the flight starts at the light
//! in every direction and its density is the free-flight pdf. Lights outside
//! a medium box are left to the other estimators.
//!
//! J is the Jacobian of the spheres at medium vertices, about x_l: the
//! registry's MIS proxy of `light-spheres` is `sphere::jacobian`
//! (docs/math/light-vertex.md#mis-terms).

use super::Build;
use super::light_vertex::{Emitter, SpinOrigin};
use super::mis::{self, PathKey, Spinning};
use super::sphere::intersect;
use super::{positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, V3, neg};
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// A photon sphere about a light.
#[derive(Clone, Copy, Debug)]
pub struct LightSpherePrim {
    /// Centre x_l.
    pub center: Vec3,
    /// Radius t̂_l.
    pub radius: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// The light at x_l.
    pub emitter: Emitter,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

super::spinning_surface!(LightSpherePrim, at_emitter, |p, seg| intersect(
    p.center, p.radius, seg.ray.o, seg.ray.d, seg.s_min, seg.s_max
));

impl Spinning for LightSpherePrim {
    /// x_0 on the sphere: ω* towards x_0 from x_l; t̂_l does not move.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
        let mut x = super::sphere::crossing_lanes(self.center, self.radius, o, d, s);
        // Outside a spot's cone or behind an area light: nothing.
        x.ok = x.ok & self.emitter.pdf_lanes(x.w1).gt(L::splat(0.0));
        x
    }

    #[inline(always)]
    fn contribution<L: Lane>(&self, medium: &Medium, x: &mis::Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
        mis::crossing_contribution(
            self.weight,
            self.emitter.pdf_lanes(x.w1) * medium.phase.eval_lanes(x.w1, neg(d)) / x.jac,
            medium,
            cam,
            None,
        )
    }
}

/// The sphere of one photon path about its light, if the light is inside
/// the medium and single scattering is in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<LightSpherePrim>) {
    if let Some(v) = SpinOrigin::of(b, false) {
        push(b, &v, out);
    }
}

/// The sphere about a photon's first surface bounce (`surface-spheres`):
/// centre x_s, radius the flight leaving it, the Lambertian BSDF's cosine
/// density about the normal in place of the emission density (the bounce's
/// β⁺ holds the albedo, so f_s cos / p = β⁺ p_cos(ω*) as for a diffuse
/// emitter); one shadow ray y_0* → x_s, stopping short of the surface.
pub(super) fn build_surface(b: &Build<'_>, out: &mut Vec<LightSpherePrim>) {
    // Every crossing lies t̂ from the bounce: none of a sphere smaller than
    // the shortest segment the surface-vertex kinds compute.
    let min = super::surface_first_min(b.medium);
    if let Some(v) = SpinOrigin::of(b, true).filter(|v| v.t_hat >= min) {
        push(b, &v, out);
    }
}

/// The sphere about `v` of radius its flight t̂, for a vertex of weight
/// β⁺ [T/p](t̂), if it can contribute.
fn push(b: &Build<'_>, v: &SpinOrigin, out: &mut Vec<LightSpherePrim>) {
    let (center, r) = (v.pos, v.t_hat);
    let weight = (v.beta.0 * v.beta.1) * (b.inv_n * b.medium.sigma_s);
    if !(positive(r) && usable(weight)) {
        return;
    }
    let Some(bbox) = super::clip_bounds(Aabb::new(center - r, center + r), b.medium) else {
        return;
    };
    let (emitter, key) = (v.emitter, v.key);
    out.push(LightSpherePrim {
        center,
        radius: r,
        weight,
        emitter,
        bbox,
        key,
    });
}
