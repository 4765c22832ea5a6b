//! Occlusion tests for short segments against a small set of surfaces,
//! 8 at a time: what the shadow rays of moved photon segments need when
//! only a few surfaces reach into the medium (the boxes inside a room). Flat
//! shapes (quads, triangles) are packed into blocks of 8 and tested with one
//! `wide::f32x8` Möller–Trumbore each; spheres are tested one by one. Larger
//! sets go through the BVH ([`Occluders::new`] decides).

use crate::scene_bvh::{INV_DIR_CAP, SceneBvh, inv_dir};
use crate::wide_lanes::lane3;
use psurf_core::Vec3;
use psurf_core::geometry::{Ray, Shape};
use psurf_core::lanes::LaneSet;
use psurf_core::scene::{Primitive, SceneGeometry, SurfaceHit};
use wide::f32x8;

/// Sets with at most this many flat shapes are tested by brute force.
pub const BRUTE_FORCE_MAX: usize = 32;

/// A flat shape as (corner, first edge, second edge, 1 for triangles / 0 for parallelograms).
type Flat = (Vec3, Vec3, Vec3, f32);

#[derive(Clone, Copy, Debug)]
struct FlatBlock {
    p0: [f32x8; 3],
    e1: [f32x8; 3],
    e2: [f32x8; 3],
    /// 1 for triangles (u + v ≤ 1), 0 for parallelograms (u, v ≤ 1).
    tri: f32x8,
    /// 1 for real lanes, 0 for padding.
    live: f32x8,
}

/// A group's padded bounds and its flat shapes.
#[derive(Clone, Copy, Debug)]
struct Group {
    min: Vec3,
    max: Vec3,
    first: usize,
    count: usize,
}

/// Relative padding of the groups' bounds (of their extent plus the
/// distance from the origin): far above the rounding of a hit point, so
/// culling by the bounds never drops a shape's hit.
const GROUP_PAD: f32 = 1.0e-4;

/// Orders `flats` into groups of at most 8 that are close in space (median
/// splits of the centroids along their longest axis) and returns the groups.
fn group(flats: &mut [Flat]) -> Vec<Group> {
    fn split(flats: &mut [Flat], first: usize, out: &mut Vec<Group>) {
        let centroid = |f: &Flat| f.0 + (f.1 + f.2) * 0.5;
        if flats.len() > 8 {
            let (lo, hi) = flats.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), f| {
                (lo.min(centroid(f)), hi.max(centroid(f)))
            });
            let axis = (hi - lo).max_position();
            flats.sort_by(|a, b| centroid(a)[axis].total_cmp(&centroid(b)[axis]));
            let half = flats.len().div_ceil(16) * 8;
            let (a, b) = flats.split_at_mut(half);
            split(a, first, out);
            split(b, first + half, out);
            return;
        }
        let mut min = Vec3::INFINITY;
        let mut max = Vec3::NEG_INFINITY;
        for &(p0, e1, e2, tri) in flats.iter() {
            let far = if tri > 0.0 { p0 } else { p0 + e1 + e2 };
            for p in [p0, p0 + e1, p0 + e2, far] {
                (min, max) = (min.min(p), max.max(p));
            }
        }
        let pad = GROUP_PAD * ((max - min).max_element() + min.abs().max(max.abs()).max_element()) + f32::MIN_POSITIVE;
        out.push(Group {
            min: min - pad,
            max: max + pad,
            first,
            count: flats.len(),
        });
    }
    let mut out = Vec::new();
    split(flats, 0, &mut out);
    out
}

/// Whether the open segment `(0, tmax)` of `ray` meets the box.
#[inline]
fn segment_meets(ray: &Ray, inv: Vec3, tmax: f32, g: &Group) -> bool {
    let ta = (g.min - ray.o) * inv;
    let tb = (g.max - ray.o) * inv;
    let near = ta.min(tb).max_element().max(0.0);
    let far = ta.max(tb).min_element().min(tmax);
    near <= far
}

/// The second half of Möller–Trumbore on 8 ray–shape pairs, given
/// `pvec = d × e2` and `inv = 1 / det` (formed by the caller, per lane or once
/// where the lanes share them): the lanes whose pairs hit with
/// 0 < t < `tmax` (parallelograms: u, v ≤ 1; triangles, where `tri` is set:
/// u + v ≤ 1), in the operation order of `Shape::intersect`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn mt_hits(
    p0: [f32x8; 3],
    e1: [f32x8; 3],
    e2: [f32x8; 3],
    tri: f32x8,
    o: [f32x8; 3],
    d: [f32x8; 3],
    pvec: [f32x8; 3],
    inv: f32x8,
    tmax: f32x8,
) -> LaneSet {
    let (zero, one) = (f32x8::ZERO, f32x8::ONE);
    let tvec = [o[0] - p0[0], o[1] - p0[1], o[2] - p0[2]];
    let u = dot(tvec, pvec) * inv;
    let qvec = cross(tvec, e1);
    let v = dot(d, qvec) * inv;
    let t = dot(e2, qvec) * inv;
    let tri = tri.simd_gt(zero);
    let inside =
        u.simd_ge(zero) & v.simd_ge(zero) & ((tri & (u + v).simd_le(one)) | (!tri & u.simd_le(one) & v.simd_le(one)));
    LaneSet::from_bits((inside & t.simd_gt(zero) & t.simd_lt(tmax)).to_bitmask())
}

/// The lanes in `open` whose open segments `(0, tmax)` (origins `o`,
/// reciprocal directions `inv`) meet the group's bounds. The slabs take
/// `minps`/`maxps` (as `RayPacket8::hit_box`): a lane without NaN gets the
/// single-ray test's answer, and a lane with one, whatever it gets here, is
/// blocked by no flat shape (its Möller–Trumbore test fails).
#[inline(always)]
fn group_lanes(g: &Group, o: &[f32x8; 3], inv: &[f32x8; 3], tmax: f32x8, open: LaneSet) -> LaneSet {
    let mut near = f32x8::ZERO;
    let mut far = tmax;
    for c in 0..3 {
        let ta = (f32x8::splat(g.min[c]) - o[c]) * inv[c];
        let tb = (f32x8::splat(g.max[c]) - o[c]) * inv[c];
        near = near.fast_max(ta.fast_min(tb));
        far = far.fast_min(ta.fast_max(tb));
    }
    LaneSet::from_bits(near.simd_le(far).to_bitmask()) & open
}

/// Every lane the same vector.
#[inline(always)]
fn splat8(v: Vec3) -> [f32x8; 3] {
    [f32x8::splat(v.x), f32x8::splat(v.y), f32x8::splat(v.z)]
}

/// Whether a sphere occluder blocks `(0, tmax)` of the ray.
#[inline]
fn spheres_block(spheres: &[(Vec3, f32)], ray: &Ray, tmax: f32) -> bool {
    spheres
        .iter()
        .any(|&(center, radius)| Shape::Sphere { center, radius }.intersect(ray, 0.0, tmax).is_some())
}

/// Surfaces that may block moved photon segments.
pub struct Occluders(Repr);

enum Repr {
    /// Few surfaces: 8-wide brute force over the flat ones, spheres one by one.
    Few {
        /// Spatially coherent groups of up to 8 flat shapes; group `g` is
        /// `blocks[g]` and `flats[first..first + count]`.
        groups: Vec<Group>,
        blocks: Vec<FlatBlock>,
        /// The same flat shapes one by one (for packets of shadow rays).
        flats: Vec<Flat>,
        spheres: Vec<(Vec3, f32)>,
        prims: Vec<Primitive>,
    },
    /// Many: a BVH.
    Many(std::sync::Arc<SceneBvh>),
}

use crate::packet::{cross, dot};

impl Occluders {
    /// Occluders that are all of `bvh`'s primitives, through `bvh` itself
    /// (no second build) when they are too many for the brute-force form.
    pub fn shared(bvh: &std::sync::Arc<SceneBvh>) -> Self {
        let flats = bvh
            .primitives()
            .iter()
            .filter(|p| !matches!(p.shape, Shape::Sphere { .. }))
            .count();
        if flats > BRUTE_FORCE_MAX {
            Occluders(Repr::Many(bvh.clone()))
        } else {
            Occluders::new(bvh.primitives())
        }
    }

    /// Chooses the representation for `prims`.
    pub fn new(prims: &[Primitive]) -> Self {
        let mut flat: Vec<Flat> = prims
            .iter()
            .filter_map(|p| match p.shape {
                Shape::Quad { corner, edge_u, edge_v } => Some((corner, edge_u, edge_v, 0.0)),
                Shape::Triangle { p } => Some((p[0], p[1] - p[0], p[2] - p[0], 1.0)),
                Shape::Sphere { .. } => None,
            })
            .collect();
        if flat.len() > BRUTE_FORCE_MAX {
            return Occluders(Repr::Many(std::sync::Arc::new(SceneBvh::new(prims))));
        }
        let spheres = prims
            .iter()
            .filter_map(|p| match p.shape {
                Shape::Sphere { center, radius } => Some((center, radius)),
                _ => None,
            })
            .collect();
        let groups = group(&mut flat);
        let blocks = groups
            .iter()
            .map(|g| &flat[g.first..g.first + g.count])
            .map(|c| {
                let lane = |f: &dyn Fn(&Flat) -> f32, pad: f32| {
                    let mut v = [pad; 8];
                    for (i, x) in c.iter().enumerate() {
                        v[i] = f(x);
                    }
                    f32x8::from(v)
                };
                let comp = |k: usize| {
                    [0, 1, 2].map(|a| {
                        lane(
                            &|x| match k {
                                0 => x.0[a],
                                1 => x.1[a],
                                _ => x.2[a],
                            },
                            0.0,
                        )
                    })
                };
                FlatBlock {
                    p0: comp(0),
                    e1: comp(1),
                    e2: comp(2),
                    tri: lane(&|x| x.3, 0.0),
                    live: lane(&|_| 1.0, 0.0),
                }
            })
            .collect();
        Occluders(Repr::Few {
            groups,
            blocks,
            flats: flat,
            spheres,
            prims: prims.to_vec(),
        })
    }

    /// The primitives.
    pub fn primitives(&self) -> &[Primitive] {
        match &self.0 {
            Repr::Few { prims, .. } => prims,
            Repr::Many(bvh) => bvh.primitives(),
        }
    }
}

impl SceneGeometry for Occluders {
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        match &self.0 {
            Repr::Few { prims, .. } => prims[..].intersect(ray, tmax),
            Repr::Many(bvh) => bvh.intersect(ray, tmax),
        }
    }

    #[inline]
    fn occluded(&self, ray: &Ray, tmax: f32) -> bool {
        let (groups, blocks, spheres) = match &self.0 {
            Repr::Few {
                groups,
                blocks,
                spheres,
                ..
            } => (groups, blocks, spheres),
            Repr::Many(bvh) => return bvh.occluded(ray, tmax),
        };
        let inv = inv_dir(ray.d);
        let (d, o) = (splat8(ray.d), splat8(ray.o));
        let (zero, tmax8) = (f32x8::ZERO, f32x8::splat(tmax));
        for (g, b) in groups.iter().zip(blocks) {
            if !segment_meets(ray, inv, tmax, g) {
                continue;
            }
            // Möller–Trumbore against the group's 8 shapes at once.
            let pvec = cross(d, b.e2);
            let det = dot(b.e1, pvec);
            let real = LaneSet::from_bits((b.live.simd_gt(zero) & det.simd_ne(zero)).to_bitmask());
            if (mt_hits(b.p0, b.e1, b.e2, b.tri, o, d, pvec, f32x8::ONE / det, tmax8) & real).any() {
                return true;
            }
        }
        spheres_block(spheres, ray, tmax)
    }

    /// One flat shape against up to 8 rays of one direction at a time (the
    /// direction's products with the shape's edges are shared), the
    /// operations of [`Occluders::occluded`] per ray–shape pair.
    #[inline]
    fn occluded_shared(&self, o: &[Vec3; 8], d: Vec3, tmax: &[f32; 8], lanes: LaneSet) -> LaneSet {
        if let Repr::Many(bvh) = &self.0 {
            return bvh.occluded_shared(o, d, tmax, lanes);
        }
        let ox = [0, 1, 2].map(|c| f32x8::from(o.map(|p| p[c])));
        let (d8, tmax8) = (splat8(d), f32x8::from(*tmax));
        let inv = splat8(inv_dir(d));
        self.block_lanes(
            &ox,
            &inv,
            tmax8,
            lanes,
            |l| Ray::new(o[l], d),
            |&(p0, e1, e2, tri)| {
                // The direction's products with the shape's edges, once for the lanes.
                let pvec = d.cross(e2);
                let det = e1.dot(pvec);
                if det == 0.0 {
                    return LaneSet::NONE;
                }
                let (p0, e1, e2) = (splat8(p0), splat8(e1), splat8(e2));
                let inv = f32x8::splat(1.0 / det);
                mt_hits(p0, e1, e2, f32x8::splat(tri), ox, d8, splat8(pvec), inv, tmax8)
            },
        )
    }

    /// One flat shape against up to 8 rays at a time (one ray–shape pair per
    /// lane, the operations of [`Occluders::occluded`] per pair); the groups'
    /// bounds are tested for the 8 segments at once.
    #[inline]
    fn occluded_lanes(&self, o: &[[f32; 8]; 3], d: &[[f32; 8]; 3], tmax: &[f32; 8], lanes: LaneSet) -> LaneSet {
        if let Repr::Many(bvh) = &self.0 {
            return bvh.occluded_lanes(o, d, tmax, lanes);
        }
        let o8 = o.map(f32x8::from);
        let d8 = d.map(f32x8::from);
        let tmax8 = f32x8::from(*tmax);
        // `inv_dir` per lane: 1/d, capped at ±INV_DIR_CAP.
        let cap = f32x8::splat(INV_DIR_CAP);
        let inv = d8.map(|c| {
            (c.abs() * cap)
                .simd_lt(f32x8::ONE)
                .bitselect(cap.copysign(c), f32x8::ONE / c)
        });
        let ray = |l| Ray::new(lane3(o, l), lane3(d, l));
        self.block_lanes(&o8, &inv, tmax8, lanes, ray, |&(p0, e1, e2, tri)| {
            let e2_8 = splat8(e2);
            let pvec = cross(d8, e2_8);
            let e1_8 = splat8(e1);
            let det = dot(e1_8, pvec);
            let real = LaneSet::from_bits(det.simd_ne(f32x8::ZERO).to_bitmask());
            mt_hits(
                splat8(p0),
                e1_8,
                e2_8,
                f32x8::splat(tri),
                o8,
                d8,
                pvec,
                f32x8::ONE / det,
                tmax8,
            ) & real
        })
    }
}

impl Occluders {
    /// The lanes in `lanes` whose segments (origins `o`, reciprocal
    /// directions `inv`, lengths `tmax`) a surface blocks, for the
    /// brute-force representation: per group whose bounds some open lane
    /// meets, `flat_hits` of each of its shapes (the lanes it blocks, before
    /// the bounds mask), then the spheres for the lanes still open, each
    /// lane's `ray`.
    #[inline(always)]
    fn block_lanes(
        &self,
        o: &[f32x8; 3],
        inv: &[f32x8; 3],
        tmax: f32x8,
        lanes: LaneSet,
        ray: impl Fn(usize) -> Ray,
        flat_hits: impl Fn(&Flat) -> LaneSet,
    ) -> LaneSet {
        let Repr::Few {
            groups, flats, spheres, ..
        } = &self.0
        else {
            unreachable!("the BVH representation answers on its own");
        };
        if lanes.is_empty() {
            return LaneSet::NONE;
        }
        let mut open = lanes;
        for g in groups {
            let meets = group_lanes(g, o, inv, tmax, open);
            if meets.is_empty() {
                continue;
            }
            for f in &flats[g.first..g.first + g.count] {
                open &= !(flat_hits(f) & meets);
                if open.is_empty() {
                    return lanes;
                }
            }
        }
        let (still, tmax) = (open, tmax.to_array());
        still.for_each(|l| {
            if spheres_block(spheres, &ray(l), tmax[l]) {
                open.remove(l);
            }
        });
        lanes & !open
    }
}
