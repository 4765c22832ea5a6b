//! What evaluating primitives on a camera segment reads: the context (set,
//! medium, photon vertices, scene geometry), the segment, and the shadow
//! rays that re-connect moved photon chains.

use super::set::EstimatorSet;
use crate::geometry::Ray;
use crate::medium::Medium;
use crate::photon::PhotonVertex;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};

/// What evaluating a primitive on a camera segment needs.
pub struct EvalContext<'a, G: SceneGeometry + ?Sized> {
    /// The estimator set.
    pub set: &'a EstimatorSet,
    /// The medium.
    pub medium: &'a Medium,
    /// All photon vertices (primitives refer to them by index).
    pub vertices: &'a [PhotonVertex],
    /// Scene geometry, for shadow rays of moved photon segments.
    pub geometry: &'a G,
}

/// One camera segment being shaded: what [`super::Surface::shade`] reads of
/// it (the context and the segment) and the count of shadow rays it adds to.
pub struct Shading<'a, G: SceneGeometry + ?Sized> {
    /// The evaluation context.
    pub ctx: &'a EvalContext<'a, G>,
    /// The camera segment.
    pub seg: &'a Segment,
    /// Shadow rays traced so far.
    pub rays: &'a mut u64,
}

/// A camera-ray segment in the medium: `ray.o + s ray.d`, `s ∈ (s_min, s_max)`;
/// the medium starts at `s_enter` along the ray (for transmittance).
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    /// The camera ray (unit direction).
    pub ray: Ray,
    /// Start of the medium interval.
    pub s_min: f32,
    /// End of the medium interval (at most the first surface).
    pub s_max: f32,
    /// Where the medium starts along the ray.
    pub s_enter: f32,
}

impl Segment {
    /// Whether the ray's origin or direction or the interval's ends hold a
    /// NaN (such a segment crosses nothing; the traversals skip it).
    #[inline]
    pub fn has_nan(&self) -> bool {
        self.ray.o.is_nan() || self.ray.d.is_nan() || self.s_min.is_nan() || self.s_max.is_nan()
    }

    /// The part of the camera ray `[0, t_surf)` that lies in the medium, or
    /// `None` if it misses the medium.
    #[inline]
    pub fn in_medium(medium: &Medium, ray: Ray, t_surf: f32) -> Option<Segment> {
        medium.interval(&ray, t_surf).map(|(s_min, s_max)| Segment {
            ray,
            s_min,
            s_max,
            s_enter: s_min,
        })
    }
}

impl<G: SceneGeometry + ?Sized> EvalContext<'_, G> {
    /// Camera-segment transmittance from the medium entry to `s`.
    #[inline]
    pub fn camera_transmittance(&self, seg: &Segment, s: f32) -> Rgb {
        // `mis::camera_transmittance_lanes`' formula (NaN or negative: no
        // medium length) with the scalar exp: only the planes call it, lane
        // by lane in both paths, so no lane form has to match it bit for bit.
        self.medium.transmittance_along(crate::lanes::max(s - seg.s_enter, 0.0))
    }

    /// Whether the open segment from `p` along unit `dir` of length `len` is unoccluded.
    #[inline]
    pub fn visible(&self, p: Vec3, dir: Vec3, len: f32, rays: &mut u64) -> bool {
        *rays += 1;
        !self.geometry.occluded(&Ray::new(p, dir), len)
    }

    /// Whether a moved photon chain is a real path: `start` lies in the
    /// medium; from it, each segment (unit direction, length) of `segs` ends
    /// in the medium and is unoccluded; and the last segment, of unit
    /// direction `w1` and length `len1`, reaches the merge vertex `y0`
    /// unoccluded (traced back from `y0`, which is exact at the hit point).
    #[inline]
    pub fn reconnect(
        &self,
        start: Vec3,
        segs: impl Iterator<Item = (Vec3, f32)>,
        y0: Vec3,
        w1: Vec3,
        len1: f32,
        rays: &mut u64,
    ) -> bool {
        if !self.medium.contains(start) {
            return false;
        }
        let mut x = start;
        for (w, len) in segs {
            let next = x + w * len;
            if !self.medium.contains(next) || !self.visible(x, w, len, rays) {
                return false;
            }
            x = next;
        }
        self.visible(y0, -w1, len1, rays)
    }
}
