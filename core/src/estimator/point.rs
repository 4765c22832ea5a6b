//! Photon points with the beam radiance estimate and a 3D box kernel of
//! radius r (docs/math/baselines.md), a biased baseline. A point is a real medium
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
use crate::lanes::{Lane, RayLanes, V3, dot, length_squared, max, min, neg, scale, splat3, sub, vec3};
use crate::math::{PI, exp_lanes, exp_m1_lanes};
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

/// The kernel ball's box.
impl super::Bounded for PointPrim {
    fn bounds(&self) -> Aabb {
        let r = Vec3::splat(self.radius);
        Aabb::new(self.pos - r, self.pos + r)
    }
}

impl PointPrim {
    /// The chord the camera segment cuts through the kernel ball.
    #[inline]
    pub fn crossing(&self, seg: &Segment) -> Option<PointHit> {
        let [sa, sb] = chord_lanes(
            splat3(self.pos),
            self.radius,
            RayLanes::one(seg.ray.o, seg.ray.d, seg.s_min, seg.s_max),
        );
        (!sa.is_nan()).then_some(PointHit { sa, sb })
    }

    /// The contribution of a chord.
    #[inline]
    pub fn shade_in(&self, medium: &Medium, seg: &Segment, h: PointHit) -> Rgb {
        vec3(self.contribution(medium, splat3(seg.ray.d), h.sa, h.sb, seg.s_enter))
    }

    /// [`PointPrim::shade_in`] of the chord [`sa`, `sb`] of a camera ray of
    /// direction `d` entering the medium at `enter`, in lanes of `L` (the
    /// packet shading's form; one formula; `exp` and `exp_m1` per lane).
    #[inline(always)]
    pub fn contribution<L: Lane>(&self, medium: &Medium, d: V3<L>, sa: L, sb: L, enter: L) -> V3<L> {
        // ∫_sa^sb e^{-σ (s - s_enter)} ds = e^{-σ (sa - s_enter)} (1 - e^{-σ (sb - sa)}) / σ.
        let (len, before) = (sb - sa, max(sa - enter, L::splat(0.0)));
        let chord = |st: f32| {
            if st > 0.0 {
                let k = L::splat(-st);
                exp_lanes(k * before) * -exp_m1_lanes(k * len) / L::splat(st)
            } else {
                len
            }
        };
        let st = medium.sigma_t;
        let ph = medium.phase.eval_lanes(splat3(self.dir_in), neg(d));
        let ch = |i: usize, c: L| L::splat(self.weight[i]) * c * ph;
        [ch(0, chord(st.x)), ch(1, chord(st.y)), ch(2, chord(st.z))]
    }
}

/// The chord of a camera ray through a point's kernel ball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointHit {
    /// Start of the chord (within the segment).
    pub sa: f32,
    /// End of the chord.
    pub sb: f32,
}

/// The chord `[sa, sb]` of the ray `o + s d` through the ball of centre
/// `pos` and radius `radius`, cut to `[s_min, s_max]`, with sa NaN where it
/// is empty; in lanes of `L` (one formula for the scalar and the packet kernels).
#[inline(always)]
pub fn chord_lanes<L: Lane>(pos: V3<L>, radius: L, ray: RayLanes<L>) -> [L; 2] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let w0 = sub(pos, o);
    let sm = dot(w0, d);
    let h2 = length_squared(sub(w0, scale(d, sm)));
    let r2 = radius * radius;
    let half = (r2 - h2).safe_sqrt();
    let sa = max(sm - half, s_min);
    let sb = min(sm + half, s_max);
    let ok = h2.lt(r2) & sb.gt(sa);
    [sa.or_nan(ok), sb]
}

super::kernel_surface!(PointPrim, PointHit);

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
