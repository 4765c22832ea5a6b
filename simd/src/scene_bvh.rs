//! Scene intersection: an obvhs BVH2, or for small scenes the flat 8-wide
//! layout of [`crate::scene_flat`].

use crate::scene_flat::{FLAT_MAX_PRIMITIVES, FlatScene};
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

/// Scene intersection over the primitives: a BVH2 (primitives reordered so
/// that BVH slots index them directly), or the flat layout.
pub struct SceneBvh {
    bvh: Bvh2,
    flat: Option<FlatScene>,
    prims: Vec<Primitive>,
}

/// How [`SceneBvh`] lays out the primitives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneLayout {
    /// Flat up to [`FLAT_MAX_PRIMITIVES`] primitives, else a BVH2.
    Auto,
    /// Always a BVH2.
    Bvh2,
    /// Always flat (every primitive tested for every ray).
    Flat,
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
    /// Builds the scene's intersector ([`SceneLayout::Auto`]).
    pub fn new(prims: &[Primitive]) -> Self {
        Self::with_layout(prims, SceneLayout::Auto)
    }

    /// Builds the scene's intersector in `layout`.
    pub fn with_layout(prims: &[Primitive], layout: SceneLayout) -> Self {
        let flat = match layout {
            SceneLayout::Auto => prims.len() <= FLAT_MAX_PRIMITIVES,
            SceneLayout::Bvh2 => false,
            SceneLayout::Flat => true,
        };
        if prims.is_empty() || flat {
            return SceneBvh {
                bvh: Bvh2::default(),
                flat: (!prims.is_empty()).then(|| FlatScene::new(prims)),
                prims: prims.to_vec(),
            };
        }
        let boxes: Vec<OAabb> = prims.iter().map(to_oaabb).collect();
        let mut time = core::time::Duration::default();
        let bvh = build_bvh2(&boxes, BvhBuildParams::medium_build(), &mut time);
        let prims = bvh.primitive_indices.iter().map(|&i| prims[i as usize]).collect();
        SceneBvh { bvh, flat: None, prims }
    }

    /// Whether the flat layout is in use.
    pub fn is_flat(&self) -> bool {
        self.flat.is_some()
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

    /// The primitives, in BVH order (as given, when flat).
    pub fn primitives(&self) -> &[Primitive] {
        &self.prims
    }
}

impl SceneGeometry for SceneBvh {
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        if self.prims.is_empty() {
            return None;
        }
        if let Some(f) = &self.flat {
            return f.intersect(&self.prims, ray, tmax);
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
        if let Some(f) = &self.flat {
            return f.occluded(&self.prims, ray, tmax);
        }
        !self.bvh.ray_traverse_miss(obvhs_ray(ray, tmax), |r, slot| {
            self.prims[slot]
                .shape
                .intersect(ray, 0.0, r.tmax)
                .map_or(f32::INFINITY, |h| h.t)
        })
    }
}
