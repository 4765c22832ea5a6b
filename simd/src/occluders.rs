//! Occlusion tests for short segments against a small set of surfaces,
//! 8 at a time: what the shadow rays of moved photon segments need when
//! only a few surfaces reach into the medium (the boxes inside a room). Flat
//! shapes (quads, triangles) are packed into blocks of 8 and tested with one
//! `wide::f32x8` Möller–Trumbore each; spheres are tested one by one. Larger
//! sets go through the BVH ([`Occluders::new`] decides).

use crate::scene_bvh::SceneBvh;
use psurf_core::Vec3;
use psurf_core::geometry::{Ray, Shape};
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

/// Surfaces that may block moved photon segments.
pub struct Occluders(Repr);

enum Repr {
    /// Few surfaces: 8-wide brute force over the flat ones, spheres one by one.
    Few {
        blocks: Vec<FlatBlock>,
        /// The same flat shapes one by one (for packets of shadow rays).
        flats: Vec<Flat>,
        spheres: Vec<(Vec3, f32)>,
        prims: Vec<Primitive>,
    },
    /// Many: a BVH.
    Many(SceneBvh),
}

use crate::packet::{cross, dot};

impl Occluders {
    /// Chooses the representation for `prims`.
    pub fn new(prims: &[Primitive]) -> Self {
        let flat: Vec<Flat> = prims
            .iter()
            .filter_map(|p| match p.shape {
                Shape::Quad { corner, edge_u, edge_v } => Some((corner, edge_u, edge_v, 0.0)),
                Shape::Triangle { p } => Some((p[0], p[1] - p[0], p[2] - p[0], 1.0)),
                Shape::Sphere { .. } => None,
            })
            .collect();
        if flat.len() > BRUTE_FORCE_MAX {
            return Occluders(Repr::Many(SceneBvh::new(prims)));
        }
        let spheres = prims
            .iter()
            .filter_map(|p| match p.shape {
                Shape::Sphere { center, radius } => Some((center, radius)),
                _ => None,
            })
            .collect();
        let blocks = flat
            .chunks(8)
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
        let (blocks, spheres) = match &self.0 {
            Repr::Few { blocks, spheres, .. } => (blocks, spheres),
            Repr::Many(bvh) => return bvh.occluded(ray, tmax),
        };
        let d = [f32x8::splat(ray.d.x), f32x8::splat(ray.d.y), f32x8::splat(ray.d.z)];
        let o = [f32x8::splat(ray.o.x), f32x8::splat(ray.o.y), f32x8::splat(ray.o.z)];
        let (zero, tmax8) = (f32x8::ZERO, f32x8::splat(tmax));
        for b in blocks {
            // Möller–Trumbore, as `Shape::intersect` does it one at a time.
            let pvec = cross(d, b.e2);
            let det = dot(b.e1, pvec);
            let inv = f32x8::ONE / det;
            let tvec = [o[0] - b.p0[0], o[1] - b.p0[1], o[2] - b.p0[2]];
            let u = dot(tvec, pvec) * inv;
            let qvec = cross(tvec, b.e1);
            let v = dot(d, qvec) * inv;
            let t = dot(b.e2, qvec) * inv;
            let one = f32x8::ONE;
            // Parallelograms: u, v ≤ 1; triangles: u + v ≤ 1.
            let tri = b.tri.simd_gt(zero);
            let inside = u.simd_ge(zero)
                & v.simd_ge(zero)
                & ((tri & (u + v).simd_le(one)) | (!tri & u.simd_le(one) & v.simd_le(one)));
            let hit = inside & t.simd_gt(zero) & t.simd_lt(tmax8) & b.live.simd_gt(zero) & det.simd_ne(zero);
            if hit.to_bitmask() != 0 {
                return true;
            }
        }
        spheres
            .iter()
            .any(|&(center, radius)| Shape::Sphere { center, radius }.intersect(ray, 0.0, tmax).is_some())
    }

    /// One flat shape against up to 8 rays of one direction at a time (the
    /// direction's products with the shape's edges are shared), the
    /// operations of [`Occluders::occluded`] per ray–shape pair.
    #[inline]
    fn occluded_shared(&self, o: &[Vec3; 8], d: Vec3, tmax: &[f32; 8], lanes: u32) -> u32 {
        let (flats, spheres) = match &self.0 {
            Repr::Few { flats, spheres, .. } => (flats, spheres),
            Repr::Many(bvh) => return bvh.occluded_shared(o, d, tmax, lanes),
        };
        if lanes == 0 {
            return 0;
        }
        let ox = [0, 1, 2].map(|c| f32x8::from(o.map(|p| p[c])));
        let tmax8 = f32x8::from(*tmax);
        let (zero, one) = (f32x8::ZERO, f32x8::ONE);
        let mut open = lanes;
        for &(p0, e1, e2, tri) in flats {
            let pvec = d.cross(e2);
            let det = e1.dot(pvec);
            if det == 0.0 {
                continue;
            }
            let inv = f32x8::splat(1.0 / det);
            let sp = |v: Vec3| [f32x8::splat(v.x), f32x8::splat(v.y), f32x8::splat(v.z)];
            let (p0, e1, e2, pvec, d8) = (sp(p0), sp(e1), sp(e2), sp(pvec), sp(d));
            let tvec = [ox[0] - p0[0], ox[1] - p0[1], ox[2] - p0[2]];
            let u = dot(tvec, pvec) * inv;
            let qvec = cross(tvec, e1);
            let v = dot(d8, qvec) * inv;
            let t = dot(e2, qvec) * inv;
            let inside = u.simd_ge(zero)
                & v.simd_ge(zero)
                & if tri > 0.0 {
                    (u + v).simd_le(one)
                } else {
                    u.simd_le(one) & v.simd_le(one)
                };
            let hit = inside & t.simd_gt(zero) & t.simd_lt(tmax8);
            open &= !hit.to_bitmask();
            if open == 0 {
                return lanes;
            }
        }
        let mut mask = open;
        while mask != 0 {
            let l = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let ray = Ray::new(o[l], d);
            if spheres
                .iter()
                .any(|&(center, radius)| Shape::Sphere { center, radius }.intersect(&ray, 0.0, tmax[l]).is_some())
            {
                open &= !(1 << l);
            }
        }
        lanes & !open
    }
}
