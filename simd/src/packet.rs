//! 8-wide camera-ray packets: structure-of-arrays rays with per-lane
//! intervals. Dead lanes carry the empty interval (+∞, -∞), so box tests
//! need no separate mask and never report them.

use crate::scene_bvh::inv_dir;
use crate::wide_lanes::F8;
use psurf_core::estimator::Segment;
use psurf_core::lanes::{LaneSet, RayLanes, V3};
use wide::f32x8;

/// Eight ray segments.
#[derive(Clone, Copy, Debug)]
pub struct RayPacket8 {
    /// Origins.
    pub o: V3<F8>,
    /// Unit directions.
    pub d: V3<F8>,
    /// Reciprocal directions, capped at ±1e18.
    pub inv: V3<F8>,
    /// Interval start per lane (+∞ in dead lanes).
    pub t_min: F8,
    /// Interval end per lane (-∞ in dead lanes).
    pub t_max: F8,
    /// Where each lane's segment enters the medium ([`Segment::s_enter`];
    /// 0 in dead lanes): the origin of its transmittance.
    pub s_enter: F8,
    /// The live lanes.
    pub live: LaneSet,
    /// The live lanes without a NaN component (origin, direction or
    /// interval end): those [`RayPacket8::hit_box`] reports, as the
    /// single-ray traversal visits nothing for a segment with a NaN.
    pub traversable: LaneSet,
}

impl RayPacket8 {
    /// A packet from up to 8 segments; `None` entries are dead lanes.
    pub fn new(segs: &[Option<Segment>; 8]) -> Self {
        let mut a = [[0.0f32; 8]; 12];
        let (mut live, mut traversable) = (LaneSet::NONE, LaneSet::NONE);
        for (l, s) in segs.iter().enumerate() {
            match s {
                Some(s) => {
                    if !s.has_nan() {
                        traversable.insert(l);
                    }
                    let inv = inv_dir(s.ray.d);
                    for c in 0..3 {
                        a[c][l] = s.ray.o[c];
                        a[3 + c][l] = s.ray.d[c];
                        a[6 + c][l] = inv[c];
                    }
                    a[9][l] = s.s_min;
                    a[10][l] = s.s_max;
                    a[11][l] = s.s_enter;
                    live.insert(l);
                }
                None => {
                    a[9][l] = f32::INFINITY;
                    a[10][l] = f32::NEG_INFINITY;
                }
            }
        }
        let v = |i: usize| F8(f32x8::from(a[i]));
        RayPacket8 {
            o: [v(0), v(1), v(2)],
            d: [v(3), v(4), v(5)],
            inv: [v(6), v(7), v(8)],
            t_min: v(9),
            t_max: v(10),
            s_enter: v(11),
            live,
            traversable,
        }
    }

    /// The segments as the intersection kernels take them.
    #[inline(always)]
    pub fn lanes(&self) -> RayLanes<F8> {
        RayLanes {
            o: self.o,
            d: self.d,
            s_min: self.t_min,
            s_max: self.t_max,
        }
    }

    /// The lanes whose intervals overlap the box `[min, max]` (of the
    /// [`RayPacket8::traversable`] lanes).
    ///
    /// The slabs take `minps`/`maxps`. For a finite box and a lane without
    /// NaN components every slab distance is a number, and they give that
    /// lane's single-ray test's answer; `wide`'s NaN-skipping `min` and `max`
    /// (a compare and a blend besides each) made the packet traversal bench
    /// 23-26% slower. Lanes with a NaN are left out whatever their slabs give.
    #[inline]
    pub fn hit_box(&self, min: [f32; 3], max: [f32; 3]) -> LaneSet {
        let mut near = self.t_min.0;
        let mut far = self.t_max.0;
        for c in 0..3 {
            let ta = (f32x8::splat(min[c]) - self.o[c].0) * self.inv[c].0;
            let tb = (f32x8::splat(max[c]) - self.o[c].0) * self.inv[c].0;
            near = near.fast_max(ta.fast_min(tb));
            far = far.fast_min(ta.fast_max(tb));
        }
        LaneSet::from_bits(near.simd_le(far).to_bitmask()) & self.traversable
    }
}

/// Lane-wise cross product, in the operand order of glam's scalar `Vec3::cross`
/// (so that lanes equal the scalar result bit for bit).
#[inline(always)]
pub(crate) fn cross(a: [f32x8; 3], b: [f32x8; 3]) -> [f32x8; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Lane-wise dot product, summed left to right as glam's scalar `Vec3::dot`.
#[inline(always)]
pub(crate) fn dot(a: [f32x8; 3], b: [f32x8; 3]) -> f32x8 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
