//! Scene intersection without a hierarchy for small scenes: the quads and
//! triangles in groups of eight, each group tested against one ray in one
//! 8-wide Möller–Trumbore ([`psurf_core::geometry::mt_lanes`], the scalar
//! test's arithmetic, so hits are bit-identical to
//! [`psurf_core::geometry::Shape::intersect`]), and spheres one by one.
//!
//! A room of twenty quads is three groups: about 150 vector operations per
//! ray, against a BVH2 walk of a dozen boxes and scalar tests with a
//! branch each. [`crate::scene_bvh::SceneBvh`] takes this layout up to
//! [`FLAT_MAX_PRIMITIVES`] primitives.

use crate::wide_lanes::{F8, M8, lanes};
use psurf_core::Vec3;
use psurf_core::geometry::{Ray, Shape, mt_hit_lanes, mt_lanes};
use psurf_core::lanes::{Lane, LaneSet, V3, splat3};
use psurf_core::scene::{Primitive, SurfaceHit};
use wide::f32x8;

/// Scenes of at most this many primitives are intersected flat (measured
/// in `benches/benches/kernels.rs`, `scene_intersect`: see
/// docs/performance.md).
pub const FLAT_MAX_PRIMITIVES: usize = 64;

/// Eight parallelograms or triangles, `p0 + a e1 + b e2`.
#[derive(Clone, Copy)]
struct Group8 {
    p0: V3<F8>,
    e1: V3<F8>,
    e2: V3<F8>,
    /// Lanes that are triangles.
    triangle: M8,
}

/// One parallelogram or triangle, `p0 + a e1 + b e2`, for the packet test.
#[derive(Clone, Copy)]
struct Planar {
    /// The primitive's index.
    index: u32,
    p0: Vec3,
    e1: Vec3,
    e2: Vec3,
    /// All lanes set for a triangle.
    triangle: M8,
}

/// The flat layout of a scene.
pub struct FlatScene {
    groups: Vec<Group8>,
    /// The same quads and triangles one by one, in the groups' order.
    planar: Vec<Planar>,
    /// For lane `8 g + l` of the groups, the primitive's index.
    lane_prim: Vec<u32>,
    /// The spheres' indices.
    spheres: Vec<u32>,
    /// Unit front normals of the quads and triangles, by primitive index.
    normals: Vec<Vec3>,
}

fn lanes_of(v: [Vec3; 8]) -> V3<F8> {
    let c = |k: usize| F8(f32x8::from(core::array::from_fn::<f32, 8, _>(|l| v[l][k])));
    [c(0), c(1), c(2)]
}

fn mask_of(b: [bool; 8]) -> M8 {
    let ones = F8::splat(1.0);
    F8(f32x8::from(b.map(|x| if x { 1.0 } else { 0.0 }))).eq(ones)
}

impl FlatScene {
    /// The layout of `prims`.
    pub fn new(prims: &[Primitive]) -> Self {
        let mut planar = Vec::new();
        let mut spheres = Vec::new();
        let mut normals = vec![Vec3::ZERO; prims.len()];
        for (i, p) in prims.iter().enumerate() {
            match p.shape {
                Shape::Quad { corner, edge_u, edge_v } => {
                    normals[i] = edge_u.cross(edge_v).normalize();
                    planar.push((i as u32, corner, edge_u, edge_v, false));
                }
                Shape::Triangle { p: v } => {
                    let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
                    normals[i] = e1.cross(e2).normalize();
                    planar.push((i as u32, v[0], e1, e2, true));
                }
                Shape::Sphere { .. } => spheres.push(i as u32),
            }
        }
        let mut groups = Vec::new();
        let mut lane_prim = Vec::new();
        for chunk in planar.chunks(8) {
            // The last group's spare lanes repeat its first primitive: the
            // same hit at the same distance, so no lane mask is needed.
            let at = |l: usize| chunk.get(l).copied().unwrap_or(chunk[0]);
            groups.push(Group8 {
                p0: lanes_of(core::array::from_fn(|l| at(l).1)),
                e1: lanes_of(core::array::from_fn(|l| at(l).2)),
                e2: lanes_of(core::array::from_fn(|l| at(l).3)),
                triangle: mask_of(core::array::from_fn(|l| at(l).4)),
            });
            lane_prim.extend((0..8).map(|l| at(l).0));
        }
        let planar = planar
            .iter()
            .map(|&(index, p0, e1, e2, triangle)| Planar {
                index,
                p0,
                e1,
                e2,
                triangle: mask_of([triangle; 8]),
            })
            .collect();
        FlatScene {
            groups,
            planar,
            lane_prim,
            spheres,
            normals,
        }
    }

    /// The nearest hit in `(0, tmax)`.
    #[inline]
    pub fn intersect(&self, prims: &[Primitive], ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        let (o, d) = (splat3::<F8>(ray.o), splat3::<F8>(ray.d));
        let zero = F8::splat(0.0);
        let mut best_t = tmax;
        let mut best: Option<u32> = None;
        for (g, grp) in self.groups.iter().enumerate() {
            let (det, t, a, b) = mt_lanes(o, d, grp.p0, grp.e1, grp.e2);
            let hit = mt_hit_lanes(det, t, a, b, grp.triangle, zero, F8::splat(best_t));
            let hits = hit.bits();
            if hits.is_empty() {
                continue;
            }
            let ts = lanes(t);
            for l in hits {
                if ts[l] < best_t {
                    best_t = ts[l];
                    best = Some(self.lane_prim[8 * g + l]);
                }
            }
        }
        let hit = best.map(|i| self.planar_hit(prims, i, best_t));
        self.spheres_after(prims, ray, tmax, hit)
    }

    /// The nearest hits in `(0, tmax)` of the rays `rays` in the lanes
    /// `mask` (the others `None`), equal lane by lane to
    /// [`FlatScene::intersect`]'s: the same Möller–Trumbore arithmetic with
    /// the rays in lanes, one quad or triangle at a time in the groups'
    /// order, a later one kept only where it is strictly nearer (so ties go
    /// to the same primitive), then the spheres ray by ray.
    pub fn intersect_lanes(
        &self,
        prims: &[Primitive],
        rays: &[Ray; 8],
        tmax: f32,
        mask: LaneSet,
    ) -> [Option<SurfaceHit>; 8] {
        let (o, d) = (lanes_of(rays.map(|r| r.o)), lanes_of(rays.map(|r| r.d)));
        let zero = F8::splat(0.0);
        let (mut best_t, mut best_i) = (F8::splat(tmax), F8::splat(-1.0));
        for p in &self.planar {
            let (det, t, a, b) = mt_lanes(o, d, splat3(p.p0), splat3(p.e1), splat3(p.e2));
            // `t < best_t` strictly, as the scalar scan's update.
            let hit = mt_hit_lanes(det, t, a, b, p.triangle, zero, best_t);
            best_t = F8::select(hit, t, best_t);
            best_i = F8::select(hit, F8::splat(p.index as f32), best_i);
        }
        let (ts, is) = (lanes(best_t), lanes(best_i));
        let mut out = [None; 8];
        mask.for_each(|l| {
            let hit = (is[l] >= 0.0).then(|| self.planar_hit(prims, is[l] as u32, ts[l]));
            out[l] = self.spheres_after(prims, &rays[l], tmax, hit);
        });
        out
    }

    /// The hit of quad or triangle `i` at `t`.
    #[inline(always)]
    fn planar_hit(&self, prims: &[Primitive], i: u32, t: f32) -> SurfaceHit {
        SurfaceHit {
            t,
            n: self.normals[i as usize],
            material: prims[i as usize].material,
        }
    }

    /// The nearest of `hit` (of the quads and triangles) and the spheres'
    /// hits, in `(0, tmax)`.
    #[inline(always)]
    fn spheres_after(
        &self,
        prims: &[Primitive],
        ray: &Ray,
        tmax: f32,
        mut hit: Option<SurfaceHit>,
    ) -> Option<SurfaceHit> {
        for &i in &self.spheres {
            let p = &prims[i as usize];
            let tmax = hit.map_or(tmax, |h| h.t);
            if let Some(h) = p.shape.intersect(ray, 0.0, tmax) {
                hit = Some(SurfaceHit {
                    t: h.t,
                    n: h.n,
                    material: p.material,
                });
            }
        }
        hit
    }

    /// Whether anything is hit in `(0, tmax)`.
    #[inline]
    pub fn occluded(&self, prims: &[Primitive], ray: &Ray, tmax: f32) -> bool {
        let (o, d) = (splat3::<F8>(ray.o), splat3::<F8>(ray.d));
        let (zero, tmax8) = (F8::splat(0.0), F8::splat(tmax));
        for grp in &self.groups {
            let (det, t, a, b) = mt_lanes(o, d, grp.p0, grp.e1, grp.e2);
            if F8::any(mt_hit_lanes(det, t, a, b, grp.triangle, zero, tmax8)) {
                return true;
            }
        }
        self.spheres
            .iter()
            .any(|&i| prims[i as usize].shape.intersect(ray, 0.0, tmax).is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use psurf_core::Rgb;
    use psurf_core::rng::Rng;
    use psurf_core::sampling::uniform_sphere;
    use psurf_core::scene::Material;

    fn point(rng: &mut Rng, k: f32) -> Vec3 {
        (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * k
    }

    /// Random quads, triangles (some degenerate) and spheres, `n` in all.
    fn scene(rng: &mut Rng, n: usize) -> Vec<Primitive> {
        (0..n)
            .map(|i| {
                let shape = match i % 5 {
                    0 | 1 => Shape::Quad {
                        corner: point(rng, 2.0),
                        edge_u: point(rng, 1.0),
                        edge_v: point(rng, 1.0),
                    },
                    2 => {
                        let p0 = point(rng, 2.0);
                        Shape::Triangle {
                            p: [p0, p0 + point(rng, 1.0), p0 + point(rng, 1.0)],
                        }
                    }
                    // Degenerate: collinear vertices (det = 0 for every ray).
                    3 if i % 10 == 3 => {
                        let (p0, e) = (point(rng, 2.0), point(rng, 1.0));
                        Shape::Triangle {
                            p: [p0, p0 + e, p0 + e * 2.0],
                        }
                    }
                    3 => Shape::Quad {
                        corner: point(rng, 2.0),
                        edge_u: point(rng, 1.0),
                        edge_v: point(rng, 0.01),
                    },
                    _ => Shape::Sphere {
                        center: point(rng, 2.0),
                        radius: 0.2 * rng.uniform(),
                    },
                };
                Primitive {
                    shape,
                    material: Material::Diffuse(Rgb::splat(i as f32)),
                }
            })
            .collect()
    }

    /// The nearest hit of every primitive tested by [`Shape::intersect`].
    fn brute(prims: &[Primitive], ray: &Ray, tmax: f32) -> Option<(f32, Vec3, u32)> {
        let mut best: Option<(f32, Vec3, u32)> = None;
        for (i, p) in prims.iter().enumerate() {
            let lim = best.map_or(tmax, |b| b.0);
            if let Some(h) = p.shape.intersect(ray, 0.0, lim) {
                best = Some((h.t, h.n, i as u32));
            }
        }
        best
    }

    /// Hits, distances and normals of the flat layout equal the scalar
    /// tests bit for bit, for closest hits and occlusion, on scenes of 1 to
    /// 40 primitives (padded groups included) and rays from inside and
    /// outside them.
    #[test]
    fn flat_hits_equal_scalar_tests() {
        for (seed, n) in [(1u64, 1usize), (2, 7), (3, 8), (4, 9), (5, 20), (6, 40)] {
            let mut rng = Rng::new(seed, 0);
            let prims = scene(&mut rng, n);
            let flat = FlatScene::new(&prims);
            let mut hits = 0;
            for k in 0..4000 {
                let o = point(&mut rng, if k % 2 == 0 { 1.0 } else { 8.0 });
                let ray = Ray::new(o, uniform_sphere(rng.uniform2()));
                let tmax = if k % 3 == 0 { 1.0 } else { f32::INFINITY };
                let want = brute(&prims, &ray, tmax);
                let got = flat.intersect(&prims, &ray, tmax);
                match (want, got) {
                    (None, None) => {}
                    (Some((t, nrm, i)), Some(h)) => {
                        hits += 1;
                        assert_eq!(t.to_bits(), h.t.to_bits(), "seed {seed} ray {k}: t");
                        assert_eq!(nrm, h.n, "seed {seed} ray {k}: normal");
                        assert_eq!(prims[i as usize].material, h.material, "seed {seed} ray {k}");
                    }
                    (w, g) => panic!("seed {seed} ray {k}: scalar {w:?}, flat {:?}", g.map(|h| h.t)),
                }
                assert_eq!(
                    want.is_some(),
                    flat.occluded(&prims, &ray, tmax),
                    "seed {seed} ray {k}: occlusion"
                );
            }
            assert!(n < 8 || hits > 100, "seed {seed}: only {hits} hits");
        }
    }
}
