//! Photon beams with a 1D box kernel ("Beam × Beam 1D", Jarosz et al. 2011;
//! estimators.md §6), a biased baseline. A beam is the visible, in-medium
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
use crate::math::safe_sqrt;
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

impl BeamPrim {
    /// Bounding box of the segment padded by the radius.
    pub fn bounds(&self) -> Aabb {
        let p1 = self.p0 + self.dir * self.len;
        let r = Vec3::splat(self.radius);
        Aabb::new(self.p0.min(p1) - r, self.p0.max(p1) + r)
    }

    /// Contribution to the radiance along the camera segment.
    #[inline]
    pub fn eval(&self, medium: &Medium, seg: &Segment) -> Rgb {
        let d = seg.ray.d;
        let cos = d.dot(self.dir);
        let sin2 = d.cross(self.dir).length_squared();
        if !(sin2 > BEAM_MIN_SIN2) {
            return Rgb::ZERO;
        }
        // Closest points of y + s d and p0 + v ω.
        let w0 = seg.ray.o - self.p0;
        let (dd, e) = (d.dot(w0), self.dir.dot(w0));
        let s = (cos * e - dd) / sin2;
        let v = (e - cos * dd) / sin2;
        if !(v >= 0.0 && v <= self.len && s > seg.s_min && s < seg.s_max) {
            return Rgb::ZERO;
        }
        let sep = w0 + d * s - self.dir * v;
        if sep.length_squared() > self.radius * self.radius {
            return Rgb::ZERO;
        }
        let t_cam = medium.transmittance_along((s - seg.s_enter).max(0.0));
        self.weight * t_cam * (medium.phase.eval(self.dir, -d) / safe_sqrt(sin2)) * medium.survival_weight(v)
    }
}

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
