//! Scene intersection with an obvhs BVH2.

use glam::Vec3A;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb as OAabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::ray::{Ray as ORay, RayHit};
use psurf_core::geometry::Ray;
use psurf_core::math::max_abs;
use psurf_core::scene::{Primitive, SceneGeometry, SurfaceHit};

/// Reciprocal direction components are capped at this magnitude (as in
/// Embree), so that axis-parallel rays give large-but-finite slab distances
/// and `0 · ∞ = NaN` never reaches the box test. obvhs's own `safe_inverse`
/// caps at 1/ε ≈ 8e6, which can cull boxes far along near-axis rays.
pub(crate) const INV_DIR_CAP: f32 = 1.0e18;

/// Boxes are padded by this fraction of their coordinates' magnitude, so that
/// the f32 slab test never culls a box whose primitive the exact
/// intersection routine would accept (flat boxes of axis-aligned quads).
const BOX_PAD_REL: f32 = 1.0e-6;

/// A BVH over scene primitives, reordered so that BVH slots index them directly.
pub struct SceneBvh {
    bvh: Bvh2,
    prims: Vec<Primitive>,
}

fn to_oaabb(p: &Primitive) -> OAabb {
    let b = p.shape.bounds();
    let pad = BOX_PAD_REL * max_abs(b.min).max(max_abs(b.max)) + f32::MIN_POSITIVE;
    OAabb::new(Vec3A::from(b.min - pad), Vec3A::from(b.max + pad))
}

/// An obvhs ray over `[0, tmax]` with a capped reciprocal direction.
pub fn obvhs_ray(ray: &Ray, tmax: f32) -> ORay {
    obvhs_ray_segment(ray, 0.0, tmax)
}

/// The reciprocal of a direction, each component capped at ±1e18.
#[inline]
pub fn inv_dir(d: glam::Vec3) -> glam::Vec3 {
    let inv = |d: f32| {
        if d.abs() * INV_DIR_CAP < 1.0 {
            INV_DIR_CAP.copysign(d)
        } else {
            1.0 / d
        }
    };
    glam::Vec3::new(inv(d.x), inv(d.y), inv(d.z))
}

/// An obvhs ray over `[tmin, tmax]` with a capped reciprocal direction.
pub fn obvhs_ray_segment(ray: &Ray, tmin: f32, tmax: f32) -> ORay {
    ORay {
        origin: Vec3A::from(ray.o),
        direction: Vec3A::from(ray.d),
        inv_direction: Vec3A::from(inv_dir(ray.d)),
        tmin,
        tmax,
    }
}

impl SceneBvh {
    /// Builds the BVH.
    pub fn new(prims: &[Primitive]) -> Self {
        if prims.is_empty() {
            return SceneBvh {
                bvh: Bvh2::default(),
                prims: Vec::new(),
            };
        }
        let boxes: Vec<OAabb> = prims.iter().map(to_oaabb).collect();
        let mut time = core::time::Duration::default();
        let bvh = build_bvh2(&boxes, BvhBuildParams::medium_build(), &mut time);
        let prims = bvh.primitive_indices.iter().map(|&i| prims[i as usize]).collect();
        SceneBvh { bvh, prims }
    }

    /// The primitives that can block a segment whose end points lie in the
    /// medium box `bounds`: those whose bounds reach into the box's interior.
    /// Surfaces on the box's faces (the walls of a room the medium fills)
    /// cannot, so shadow rays of moved photon segments skip them.
    pub fn interior_primitives(prims: &[Primitive], bounds: Option<&psurf_core::geometry::Aabb>) -> Vec<Primitive> {
        match bounds {
            None => prims.to_vec(),
            Some(b) => prims
                .iter()
                .filter(|p| {
                    let pb = p.shape.bounds();
                    pb.max.cmpgt(b.min).all() && pb.min.cmplt(b.max).all()
                })
                .copied()
                .collect(),
        }
    }

    /// The primitives, in BVH order.
    pub fn primitives(&self) -> &[Primitive] {
        &self.prims
    }
}

impl SceneGeometry for SceneBvh {
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        if self.prims.is_empty() {
            return None;
        }
        let mut best: Option<SurfaceHit> = None;
        let mut hit = RayHit::none();
        self.bvh.ray_traverse(obvhs_ray(ray, tmax), &mut hit, |r, slot| {
            let p = &self.prims[slot];
            match p.shape.intersect(ray, 0.0, r.tmax) {
                Some(h) => {
                    best = Some(SurfaceHit {
                        t: h.t,
                        n: h.n,
                        material: p.material,
                    });
                    h.t
                }
                None => f32::INFINITY,
            }
        });
        best
    }

    fn occluded(&self, ray: &Ray, tmax: f32) -> bool {
        if self.prims.is_empty() {
            return false;
        }
        !self.bvh.ray_traverse_miss(obvhs_ray(ray, tmax), |r, slot| {
            self.prims[slot]
                .shape
                .intersect(ray, 0.0, r.tmax)
                .map_or(f32::INFINITY, |h| h.t)
        })
    }
}
