//! Photon beams with a 1D box kernel ("Beam × Beam 1D", Jarosz et al. 2011;
//! docs/math/baselines.md), a biased baseline. A beam is the visible, in-medium
//! part of a real photon segment, bounded by its sampled length ("short
//! beams": survival instead of transmittance). With ω the beam direction,
//! sin θ = |d × ω|, v the beam parameter and s the camera parameter of the
//! lines' closest approach, and r the kernel radius,
//!
//! ```text
//! C = σ_s β⁺ / (2r N) · S(v) · ρ(ω · -d) · T_cam(s) / sin θ    if the lines pass within r.
//! ```

use super::Build;
use super::{Segment, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, add, cross, dot, length_squared, neg, scale, splat3, sub, vec3};
use crate::medium::Medium;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Camera rays closer than this to parallel with a beam (sin² θ) are
/// skipped: the 1/sin θ factor of the 1D kernel diverges there. Part of the
/// baseline's bias, which vanishes with the radius anyway.
pub const BEAM_MIN_SIN2: f32 = 1.0e-10;

/// A beam primitive.
#[derive(Clone, Copy, Debug)]
pub struct BeamPrim {
    /// Start (where the segment enters the medium).
    pub p0: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Length.
    pub len: f32,
    /// Kernel radius.
    pub radius: f32,
    /// σ_s β⁺ / (2r N).
    pub weight: Rgb,
}

/// The segment's box padded by the radius.
impl super::Bounded for BeamPrim {
    fn bounds(&self) -> Aabb {
        let p1 = self.p0 + self.dir * self.len;
        let r = Vec3::splat(self.radius);
        Aabb::new(self.p0.min(p1) - r, self.p0.max(p1) + r)
    }
}

impl BeamPrim {
    /// Where the camera segment passes the beam within the kernel radius.
    #[inline]
    pub fn crossing(&self, seg: &Segment) -> Option<BeamHit> {
        let [s, v, sin2] = closest_lanes(
            splat3(self.p0),
            splat3(self.dir),
            self.len,
            self.radius,
            RayLanes::one(seg.ray.o, seg.ray.d, seg.s_min, seg.s_max),
        );
        (!s.is_nan()).then_some(BeamHit { s, v, sin2 })
    }

    /// The contribution of a crossing.
    #[inline]
    pub fn shade_in(&self, medium: &Medium, seg: &Segment, h: BeamHit) -> Rgb {
        vec3(self.contribution(medium, splat3(seg.ray.d), h.s - seg.s_enter, h.v, h.sin2))
    }

    /// [`BeamPrim::shade_in`] of the crossing (`cam` = s - s_enter, v,
    /// sin²θ) of a camera ray of direction `d`, in lanes of `L` (the packet
    /// shading's form; one formula): W ρ(ω · -d) / sin θ · T_cam · S(v), as
    /// [`super::mis::crossing_contribution`] forms the spinning kinds'.
    #[inline(always)]
    pub fn contribution<L: Lane>(&self, medium: &Medium, d: V3<L>, cam: L, v: L, sin2: L) -> V3<L> {
        let q = medium.phase.eval_lanes(splat3(self.dir), neg(d)) / sin2.safe_sqrt();
        super::mis::crossing_contribution(self.weight, q, medium, cam, Some(v))
    }
}

/// Where a camera ray passes a beam: the lines' closest approach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamHit {
    /// Camera-ray parameter.
    pub s: f32,
    /// Beam parameter.
    pub v: f32,
    /// sin² of the angle between the ray and the beam.
    pub sin2: f32,
}

/// The closest approach of the ray `o + s d` to the beam `p0 + v dir`,
/// v ∈ [0, len], as `[s, v, sin²θ]`, with s NaN unless the lines pass within
/// `radius` there, s ∈ (s_min, s_max) and sin²θ > [`BEAM_MIN_SIN2`]; in lanes
/// of `L` (one formula for the scalar and the packet kernels).
#[inline(always)]
pub fn closest_lanes<L: Lane>(p0: V3<L>, dir: V3<L>, len: L, radius: L, ray: RayLanes<L>) -> [L; 3] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let zero = L::splat(0.0);
    let cos = dot(d, dir);
    let sin2 = length_squared(cross(d, dir));
    // Closest points of y + s d and p0 + v ω.
    let w0 = sub(o, p0);
    let (dd, e) = (dot(d, w0), dot(dir, w0));
    let s = (cos * e - dd) / sin2;
    let v = (e - cos * dd) / sin2;
    let sep = sub(add(w0, scale(d, s)), scale(dir, v));
    let ok = sin2.gt(L::splat(BEAM_MIN_SIN2))
        & v.ge(zero)
        & v.le(len)
        & s.gt(s_min)
        & s.lt(s_max)
        & length_squared(sep).le(radius * radius);
    [s.or_nan(ok), v, sin2]
}

super::kernel_surface!(BeamPrim, BeamHit);

/// Beams from the real vertices of one path: the beam from x_k ends on the
/// merge vertex of a path of length k + 1.
pub(super) fn build(b: &Build<'_>, radius: f32, out: &mut Vec<BeamPrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for (k, v) in path.iter().enumerate() {
        if !v.is_real() || !coverage.contains(k as u32 + 1) {
            continue;
        }
        let end = v.t_hat.min(v.t_vis);
        if !(end > v.t_enter && end.is_finite()) {
            continue;
        }
        let weight = medium.sigma_s * v.beta * (inv_n / (2.0 * radius));
        if !usable(weight) {
            continue;
        }
        out.push(BeamPrim {
            p0: v.pos + v.dir * v.t_enter,
            dir: v.dir,
            len: end - v.t_enter,
            radius,
            weight,
        });
    }
}
