//! Photon points with the beam radiance estimate and a 3D box kernel of
//! radius r (estimators.md §6), a biased baseline. A point is a real medium
//! vertex x_0 with its arriving weight β⁻; the camera ray collects it over
//! the chord it cuts through the kernel ball, with the camera transmittance
//! integrated exactly over that chord:
//!
//! ```text
//! C = β⁻ σ_s · 3/(4π r³ N) · ρ(ω_1 · -d) · ∫_chord T_cam(s) ds.
//! ```

use super::Build;
use super::{Segment, usable};
use crate::geometry::Aabb;
use crate::math::{PI, exp, exp_m1, safe_sqrt};
use crate::medium::Medium;
use crate::photon::VertexKind;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// A point primitive.
#[derive(Clone, Copy, Debug)]
pub struct PointPrim {
    /// Position.
    pub pos: Vec3,
    /// Direction of the photon arriving at the point.
    pub dir_in: Vec3,
    /// Kernel radius.
    pub radius: f32,
    /// β⁻ σ_s · 3/(4π r³ N).
    pub weight: Rgb,
}

impl PointPrim {
    /// Bounding box of the kernel ball.
    pub fn bounds(&self) -> Aabb {
        let r = Vec3::splat(self.radius);
        Aabb::new(self.pos - r, self.pos + r)
    }

    /// Contribution to the radiance along the camera segment.
    #[inline]
    pub fn eval(&self, medium: &Medium, seg: &Segment) -> Rgb {
        let d = seg.ray.d;
        let w0 = self.pos - seg.ray.o;
        let sm = w0.dot(d);
        let h2 = (w0 - d * sm).length_squared();
        let r2 = self.radius * self.radius;
        if !(h2 < r2) {
            return Rgb::ZERO;
        }
        let half = safe_sqrt(r2 - h2);
        let sa = (sm - half).max(seg.s_min);
        let sb = (sm + half).min(seg.s_max);
        if !(sb > sa) {
            return Rgb::ZERO;
        }
        // ∫_sa^sb e^{-σ (s - s_enter)} ds = e^{-σ (sa - s_enter)} (1 - e^{-σ (sb - sa)}) / σ.
        let chord = |st: f32| {
            if st > 0.0 {
                exp(-st * (sa - seg.s_enter).max(0.0)) * (-exp_m1(-st * (sb - sa))) / st
            } else {
                sb - sa
            }
        };
        let st = medium.sigma_t;
        let integral = Rgb::new(chord(st.x), chord(st.y), chord(st.z));
        self.weight * integral * medium.phase.eval(self.dir_in, -d)
    }
}

/// Points at the real medium vertices of one path (vertex m merges a path of length m).
pub(super) fn build(b: &Build<'_>, radius: f32, out: &mut Vec<PointPrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    let norm = 3.0 / (4.0 * PI * radius * radius * radius);
    for m in 1..path.len() {
        let v = &path[m];
        if v.kind != VertexKind::Medium || !coverage.contains(m as u32) {
            continue;
        }
        let prev = &path[m - 1];
        let weight = prev.beta_next() * medium.sigma_s * (norm * inv_n);
        if !usable(weight) {
            continue;
        }
        out.push(PointPrim {
            pos: v.pos,
            dir_in: prev.dir,
            radius,
            weight,
        });
    }
}
