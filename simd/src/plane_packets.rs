//! 8-wide plane intersection: one camera ray against a block of 8 planes
//! (structure of arrays, `wide::f32x8`), the vectorized form of
//! [`psurf_core::estimator::plane::intersect`] with the same operations in
//! the same order. Padding lanes have an infinite `min_det`, so they never hit.

use crate::wide_lanes::{F8, lanes as wide_lanes};
use psurf_core::estimator::mis::{MAX_DEPTH, PathView};
use psurf_core::estimator::plane::{self, PlaneHit, PlaneHot, PlanePrim, PlaneShading};
use psurf_core::estimator::{Combine, EvalContext, Kind, Segment};
use psurf_core::geometry::Ray;
use psurf_core::lanes::LaneSet;
use psurf_core::scene::SceneGeometry;
use psurf_core::{Rgb, Vec3};
use wide::f32x8;

/// Eight planes' intersection data.
#[derive(Clone, Copy, Debug)]
pub struct PlaneBlock {
    o: [f32x8; 3],
    a: [f32x8; 3],
    b: [f32x8; 3],
    min_det: f32x8,
}

/// Per-lane results of [`intersect8`].
#[derive(Clone, Copy, Debug)]
pub struct Hits8 {
    /// The lanes that hit.
    pub mask: LaneSet,
    u: [f32; 8],
    v: [f32; 8],
    s: [f32; 8],
    det: [f32; 8],
}

impl Hits8 {
    /// The hit of lane `l` (meaningful where `mask` holds lane `l`).
    #[inline]
    pub fn lane(&self, l: usize) -> PlaneHit {
        PlaneHit {
            u: self.u[l],
            v: self.v[l],
            s: self.s[l],
            det: self.det[l],
        }
    }
}

impl PlaneBlock {
    /// A block from up to 8 planes; missing lanes are padding.
    pub fn new(planes: &[PlaneHot]) -> Self {
        assert!(planes.len() <= 8);
        let lane = |f: &dyn Fn(&PlaneHot) -> f32, pad: f32| {
            let mut v = [pad; 8];
            for (i, p) in planes.iter().enumerate() {
                v[i] = f(p);
            }
            f32x8::from(v)
        };
        let comp =
            |f: &dyn Fn(&PlaneHot) -> Vec3| [lane(&|p| f(p).x, 0.0), lane(&|p| f(p).y, 0.0), lane(&|p| f(p).z, 0.0)];
        PlaneBlock {
            o: comp(&|p| p.o),
            a: comp(&|p| p.e_a),
            b: comp(&|p| p.e_b),
            min_det: lane(&|p| p.min_det, f32::INFINITY),
        }
    }
}

use crate::packet::{cross, dot};

/// Intersects the ray's open segment `(s_min, s_max)` with the 8 planes of a block.
#[inline]
pub fn intersect8(blk: &PlaneBlock, ray: &Ray, s_min: f32, s_max: f32) -> Hits8 {
    let d = [f32x8::splat(ray.d.x), f32x8::splat(ray.d.y), f32x8::splat(ray.d.z)];
    let ro = [f32x8::splat(ray.o.x), f32x8::splat(ray.o.y), f32x8::splat(ray.o.z)];
    let pvec = cross(d, blk.b);
    let det = dot(blk.a, pvec);
    let tvec = [ro[0] - blk.o[0], ro[1] - blk.o[1], ro[2] - blk.o[2]];
    let qvec = cross(tvec, blk.a);
    let inv = f32x8::ONE / det;
    let u = dot(tvec, pvec) * inv;
    let v = dot(d, qvec) * inv;
    let s = dot(blk.b, qvec) * inv;
    let (zero, one) = (f32x8::ZERO, f32x8::ONE);
    let ok = det.abs().simd_gt(blk.min_det)
        & u.simd_ge(zero)
        & u.simd_le(one)
        & v.simd_ge(zero)
        & v.simd_le(one)
        & s.simd_gt(f32x8::splat(s_min))
        & s.simd_lt(f32x8::splat(s_max));
    Hits8 {
        mask: LaneSet::from_bits(ok.to_bitmask()),
        u: u.to_array(),
        v: v.to_array(),
        s: s.to_array(),
        det: det.to_array(),
    }
}

/// Per-lane results of [`intersect_packet`]: one plane against 8 rays
/// (kept in registers; most tests hit no lane).
#[derive(Clone, Copy, Debug)]
pub struct PacketHits {
    /// The lanes that hit.
    pub mask: LaneSet,
    u: f32x8,
    pub(crate) v: f32x8,
    pub(crate) s: f32x8,
    pub(crate) det: f32x8,
}

impl PacketHits {
    /// The hit of lane `l` (meaningful where `mask` holds lane `l`).
    #[inline]
    pub fn lane(&self, l: usize) -> PlaneHit {
        PlaneHit {
            u: self.u.to_array()[l],
            v: self.v.to_array()[l],
            s: self.s.to_array()[l],
            det: self.det.to_array()[l],
        }
    }
}

impl crate::surface_packets::LaneCrossings<[Option<PlaneHit>; 1]> for PacketHits {
    #[inline]
    fn lane(&self, l: usize) -> [Option<PlaneHit>; 1] {
        [self.mask.contains(l).then(|| PacketHits::lane(self, l))]
    }

    #[inline]
    fn count(&self, lanes: LaneSet) -> u32 {
        (self.mask & lanes).count()
    }
}

/// Intersects one plane with the 8 rays of a packet (lane = ray), the same
/// operations in the same order as the scalar test.
#[inline]
pub fn intersect_packet(h: &PlaneHot, pkt: &crate::packet::RayPacket8) -> PacketHits {
    let sp = |v: Vec3| [f32x8::splat(v.x), f32x8::splat(v.y), f32x8::splat(v.z)];
    let (po, pa, pb) = (sp(h.o), sp(h.e_a), sp(h.e_b));
    let (o, d) = (pkt.o.map(|x| x.0), pkt.d.map(|x| x.0));
    let pvec = cross(d, pb);
    let det = dot(pa, pvec);
    let tvec = [o[0] - po[0], o[1] - po[1], o[2] - po[2]];
    let qvec = cross(tvec, pa);
    let inv = f32x8::ONE / det;
    let u = dot(tvec, pvec) * inv;
    let v = dot(d, qvec) * inv;
    let s = dot(pb, qvec) * inv;
    let (zero, one) = (f32x8::ZERO, f32x8::ONE);
    let ok = det.abs().simd_gt(f32x8::splat(h.min_det))
        & u.simd_ge(zero)
        & u.simd_le(one)
        & v.simd_ge(zero)
        & v.simd_le(one)
        & s.simd_gt(pkt.t_min.0)
        & s.simd_lt(pkt.t_max.0);
    PacketHits {
        mask: LaneSet::from_bits(ok.to_bitmask()) & pkt.live,
        u,
        v,
        s,
        det,
    }
}

/// The contributions of one plane to the lanes in `lanes` that hit it
/// (`hits` from [`intersect_packet`]), added to `out`: lane by lane the
/// value [`plane::shade`] gives, with the moved chain re-connected by packet
/// shadow rays (every moved segment has one direction across the lanes:
/// the plane's edges or the stored photon directions).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn shade_packet<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    p: &PlanePrim,
    hits: &PacketHits,
    lanes: LaneSet,
    segs: &[Option<Segment>; 8],
    out: &mut [Rgb; 8],
    rays: &mut u64,
) {
    let Some((i, j)) = plane::indices(ctx, p) else {
        return;
    };
    let mut sh: [Option<PlaneShading>; 8] = [None; 8];
    let mut alive = LaneSet::NONE;
    let mut x = [Vec3::ZERO; 8];
    lanes.for_each(|l| {
        if let Some(seg) = &segs[l] {
            let s = plane::prepare(ctx, p, (i, j), hits.lane(l), seg);
            if ctx.medium.contains(s.start) {
                alive.insert(l);
                x[l] = s.start;
            }
            sh[l] = Some(s);
        }
    });
    let b = |l: usize| sh[l].map_or(0.0, |s| s.b);
    // Segments i-1 … 2 ([`plane::moved_length`]), then the last one,
    // traced back from y_0 ([`EvalContext::reconnect`]); a segment's
    // direction is the same in every lane.
    for k in (2..i).rev() {
        let dir = ctx.vertices[p.key.vertex as usize - k].dir;
        let mut len = [0.0f32; 8];
        let mut next = [Vec3::ZERO; 8];
        alive.for_each(|l| {
            len[l] = plane::moved_length(ctx.vertices, p, k, j, b(l));
            next[l] = x[l] + dir * len[l];
            if !ctx.medium.contains(next[l]) {
                alive.remove(l);
            }
        });
        *rays += alive.count() as u64;
        alive &= !ctx.geometry.occluded_shared(&x, dir, &len, alive);
        x = next;
    }
    if alive.is_empty() {
        return;
    }
    let mut len = [0.0f32; 8];
    let mut y0 = [Vec3::ZERO; 8];
    let mut w1 = Vec3::ZERO;
    alive.for_each(|l| {
        let s = sh[l].as_ref().expect("alive lanes are prepared");
        len[l] = plane::moved_length(ctx.vertices, p, 1, j, s.b);
        y0[l] = s.y0;
        w1 = s.w1;
    });
    *rays += alive.count() as u64;
    alive &= !ctx.geometry.occluded_shared(&y0, -w1, &len, alive);
    if ctx.set.members.len() > 1 && plane_mis(ctx, p, (i, j), &sh, alive, segs, out) {
        return;
    }
    alive.for_each(|l| {
        if let (Some(s), Some(seg)) = (&sh[l], &segs[l]) {
            out[l] += plane::finish(ctx, p, (i, j), s, seg.ray.d);
        }
    });
}

/// The most plane members [`plane_mis`] weighs with its shared terms.
const PLANE_MIS_MAX: usize = 16;

/// The MIS-weighted contributions of the lanes in `lanes`, added to `out`,
/// where every member of the set that can make a path of the plane's length
/// is a plane (false, and nothing added, otherwise). The lanes' paths share
/// every direction and all lengths but t_i and t_j, so each member's scaled
/// normal ω_a × ω_b and the free-flight densities of the other segments are
/// formed once for the 8 lanes. Lane by lane the value equals
/// [`plane::finish`]'s: the same operations on the same numbers
/// (`psurf_core::estimator::mis::weight`), and its log-space branch where a
/// lane's proxies underflow.
#[inline]
fn plane_mis<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    p: &PlanePrim,
    (i, j): (usize, usize),
    sh: &[Option<PlaneShading>; 8],
    lanes: LaneSet,
    segs: &[Option<Segment>; 8],
    out: &mut [Rgb; 8],
) -> bool {
    let set = ctx.set;
    if set.combine != Combine::Mis {
        return false;
    }
    let n = p.key.length as usize;
    let depth = set.mis_depth(n);
    // (member, a, b) of the members that apply, all planes (sets of more
    // than PLANE_MIS_MAX of them take the general path).
    let mut planes = [(0usize, 0usize, 0usize); PLANE_MIS_MAX];
    let mut count = 0;
    for (m, k) in set.members.iter().enumerate() {
        if !k.applies(n) {
            continue;
        }
        let Kind::Plane { i: a, j: b } = *k else {
            return false;
        };
        if count == PLANE_MIS_MAX {
            return false;
        }
        planes[count] = (m, a as usize, b as usize);
        count += 1;
    }
    let own = p.key.member as usize;
    if count <= 1 {
        lanes.for_each(|l| {
            if let Some(s) = &sh[l] {
                out[l] += s.c;
            }
        });
        return true;
    }
    let planes = &planes[..count];
    // The stored path, as `mis::weighted` reads it.
    let base = PathView::new(ctx.vertices, p.key.vertex as usize, n, depth, Vec3::ZERO, Vec3::ZERO);
    let (dirs, lens) = (&base.dirs, &base.lens);
    let medium = ctx.medium;
    let mut shared_pdf = [f32::NAN; MAX_DEPTH + 1];
    for k in 1..=depth {
        if k != i && k != j {
            shared_pdf[k] = medium.distance_pdf(lens[k]);
        }
    }
    let mut normals = [Vec3::ZERO; PLANE_MIS_MAX];
    for (n, &(_, a, b)) in normals.iter_mut().zip(planes) {
        *n = dirs[a].cross(dirs[b]);
    }
    // The densities of t_i and t_j, 8 lanes at a time (each lane equals
    // `Medium::distance_pdf` of its own length).
    let (mut ti, mut tj) = ([0.0f32; 8], [0.0f32; 8]);
    lanes.for_each(|l| {
        if let Some(s) = &sh[l] {
            (ti[l], tj[l]) = (s.a - p.a0, s.b);
        }
    });
    let pdf8 = |t: [f32; 8]| wide_lanes(medium.distance_pdf_lanes(F8(t.into())));
    let (pi8, pj8) = (pdf8(ti), pdf8(tj));
    lanes.for_each(|l| {
        let (Some(s), Some(seg)) = (&sh[l], &segs[l]) else {
            return;
        };
        let d = seg.ray.d;
        let (pi, pj) = (pi8[l], pj8[l]);
        let pdf = |k: usize| {
            if k == i {
                pi
            } else if k == j {
                pj
            } else {
                shared_pdf[k]
            }
        };
        let mut own_p = 0.0f32;
        let mut sum = 0.0f32;
        for (q, &(member, a, b)) in planes.iter().enumerate() {
            let jac = normals[q].dot(d).abs();
            let r = set.fractions[member] * (jac / (pdf(a) * pdf(b)));
            sum += r;
            if member == own {
                own_p = r;
            }
        }
        out[l] += if own_p > 0.0 && own_p.is_finite() && sum.is_finite() {
            s.c * (own_p / sum)
        } else {
            plane::finish(ctx, p, (i, j), s, d)
        };
    });
    true
}

/// The photon planes through the same 8-ray interface as every other kind:
/// one plane against 8 rays ([`intersect_packet`]), shaded by
/// [`shade_packet`]. The photon BVH keeps planes in their own block layout
/// ([`crate::photon_bvh::PlaneBvh`]: one ray against 8 planes, the planes'
/// test precomputed), which calls the same two functions per plane.
impl crate::surface_packets::PacketSurface for PlanePrim {
    type Lanes = PacketHits;

    #[inline(always)]
    fn crossings8(&self, pkt: &crate::packet::RayPacket8, _: &[Option<Segment>; 8], _: LaneSet) -> PacketHits {
        intersect_packet(&self.hot(), pkt)
    }

    #[inline]
    fn shade8<G: SceneGeometry + ?Sized>(
        &self,
        at: &mut crate::surface_packets::PacketShading<'_, G>,
        hits: PacketHits,
    ) {
        let mask = hits.mask & at.lanes;
        if mask.any() {
            shade_packet(at.ctx, self, &hits, mask, at.segs, at.out, at.rays);
        }
    }
}
