//! Photon cones at the light vertex: single scattering from point, spot and
//! area lights (docs/math/light-vertex.md). The azimuth of the emitted direction
//! about the light's axis ([`Emitter::axis`]: the spot's direction, an area
//! light's normal, [`super::light_vertex::POINT_AXIS`] for point lights) and
//! the first flight's length are integrated; the merge vertex sweeps the
//! cone of apex x_l, that axis and the photon's polar angle, up to the
//! sampled length t̂_l (survival form, as for the cones at medium vertices).
//! Per root,
//!
//! ```text
//! C = W · S(t*) ρ(ω* · -d) T_cam(s) / J,   J = t* |(a - μ ω*) · d|,
//! W = β_l⁺ σ_s / (2π N),
//! ```
//!
//! since I(ω*) / (p_light p(μ)) = β_l⁺ p_e(ω) / p(μ) = β_l⁺ / (2π) for every
//! light kind: the cone keeps μ, so the emission does not change, and
//! p_e = p(μ)/(2π) about the axis (p(μ) = 1/2 for a point light about any
//! axis, 1/(1 - cos) inside a spot, 2μ for an area light). Lights inside the
//! medium only, as for [`super::light_sphere`]. One shadow ray y_0* → x_l.
//! Needle cones along the axis and rays in a cone's tangent plane are
//! singular; `light-spheres` covers them by MIS.

use super::Build;
use super::cone::intersect;
use super::light_vertex::{Emitter, SpinOrigin};
use super::mis::ProxyPath;
use super::mis::{self, PathKey, Spinning};
use super::{clip_bounds, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, V3};
use crate::math::PI;
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// A photon cone at a light.
#[derive(Clone, Copy, Debug)]
pub struct LightConePrim {
    /// Apex x_l.
    pub apex: Vec3,
    /// Unit axis ([`Emitter::axis`]).
    pub axis: Vec3,
    /// cos θ = axis · ω_l.
    pub mu: f32,
    /// Slant length bound t̂_l.
    pub len: f32,
    /// The shortest t* it computes ([`super::surface_first_min`] at a
    /// surface bounce, 0 at a light).
    pub near: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// The light at x_l (for the MIS proxies).
    pub emitter: Emitter,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

super::spinning_surface!(LightConePrim, at_emitter, |p, seg| intersect(
    p.apex, p.axis, p.mu, p.len, seg.ray.o, seg.ray.d, seg.s_min, seg.s_max
));

impl Spinning for LightConePrim {
    /// x_0 on the cone: ω* towards x_0 from the apex, t* = |x_0 - x_l|.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, s: L) -> mis::Crossing<L> {
        let mut x = super::cone::crossing_lanes(self.apex, self.axis, self.mu, o, d, s);
        x.ok = x.ok & x.t1.ge(L::splat(self.near));
        x
    }

    #[inline(always)]
    fn contribution<L: Lane>(&self, medium: &Medium, x: &mis::Crossing<L>, d: V3<L>, cam: L) -> V3<L> {
        mis::moved_length_contribution(self.weight, medium, x, d, cam)
    }
}

/// The cone of one photon path at its light, if the light is inside the
/// medium and single scattering is in `coverage`.
pub(super) fn build(b: &Build<'_>, out: &mut Vec<LightConePrim>) {
    if let Some(v) = SpinOrigin::of(b, false) {
        push(b, &v, 0.0, out);
    }
}

/// The cone at a photon's first surface bounce (`surface-cones`): apex x_s,
/// axis the normal on the photon's side (about which the Lambertian BSDF
/// samples a uniform azimuth), the bounce's polar angle and flight; no
/// crossing nearer the bounce than [`super::surface_first_min`].
pub(super) fn build_surface(b: &Build<'_>, out: &mut Vec<LightConePrim>) {
    if let Some(v) = SpinOrigin::of(b, true) {
        push(b, &v, super::surface_first_min(b.medium), out);
    }
}

/// The cone of apex `v` about its emitter's axis through the direction it
/// leaves in, up to its flight t̂, for a vertex of weight β⁺, if it can
/// contribute; no crossing nearer the apex than `near`.
fn push(b: &Build<'_>, v: &SpinOrigin, near: f32, out: &mut Vec<LightConePrim>) {
    let (apex, len, emitter) = (v.pos, v.t_hat, v.emitter);
    let axis = emitter.axis();
    let mu = axis.dot(v.dir).clamp(-1.0, 1.0);
    let weight = v.beta.0 * b.medium.sigma_s * (b.inv_n / (2.0 * PI));
    if !(positive(len) && len >= near && usable(weight)) {
        return;
    }
    let Some(bbox) = clip_bounds(super::cone::bounds(apex, axis, mu, len), b.medium) else {
        return;
    };
    let key = v.key;
    out.push(LightConePrim {
        apex,
        axis,
        mu,
        len,
        near,
        weight,
        emitter,
        bbox,
        key,
    });
}

/// The Jacobian of photon cones at lights and surfaces on the path `z`: the
/// cone about the emitter's axis (docs/math/light-vertex.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z) -> L {
    use crate::lanes::{dot, splat3};
    let a = z.emitter().map_or(splat3(Vec3::ZERO), |t| t.axis);
    let w1 = z.dir(1);
    dot(super::cone::scaled_normal(a, dot(a, w1), w1, z.len(1)), z.d()).abs()
}
