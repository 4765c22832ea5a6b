//! The scene description and the host's geometry interface.

use crate::camera::Camera;
use crate::geometry::{Ray, Shape, ShapeHit};
use crate::lanes::LaneSet;
use crate::light::Light;
use crate::medium::Medium;
use crate::sampling::Discrete;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// What a surface does to light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Two-sided Lambertian reflector with the given albedo.
    Diffuse(Rgb),
    /// Part of area light `light` (its `shape`-th shape): emits from the
    /// front, black and opaque otherwise.
    Emitter {
        /// Index into [`Scene::lights`].
        light: u32,
        /// Index into the light's shapes.
        shape: u32,
    },
}

/// A shape with its material: what the host's intersector stores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// Geometry.
    pub shape: Shape,
    /// Material.
    pub material: Material,
}

/// A ray–scene hit reported by the host.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Distance along the ray.
    pub t: f32,
    /// Unit geometric normal of the front side.
    pub n: Vec3,
    /// Material at the hit.
    pub material: Material,
}

/// Scene intersection, implemented by the host (the CLI with a BVH, or an
/// embedding engine with its own ray tracer). Rays have unit directions.
pub trait SceneGeometry: Sync {
    /// The nearest surface hit with `0 < t < tmax`.
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit>;
    /// Whether any surface is hit with `0 < t < tmax`.
    fn occluded(&self, ray: &Ray, tmax: f32) -> bool {
        self.intersect(ray, tmax).is_some()
    }
    /// The nearest hits with `0 < t < tmax` of up to 8 rays, `rays[l]` for
    /// each lane `l` set in `lanes` (the other lanes `None`). Must agree
    /// with [`SceneGeometry::intersect`] lane by lane; the default calls it.
    fn intersect_lanes(&self, rays: &[Ray; 8], tmax: f32, lanes: LaneSet) -> [Option<SurfaceHit>; 8] {
        intersect_each(self, rays, tmax, lanes)
    }
    /// Up to 8 shadow rays with one direction: for each lane `l` set in
    /// `lanes`, whether the segment from `o[l]` along the unit `d` of length
    /// `tmax[l]` is occluded (lane `l` in the result). Must agree with
    /// [`SceneGeometry::occluded`] lane by lane; the default calls it.
    fn occluded_shared(&self, o: &[Vec3; 8], d: Vec3, tmax: &[f32; 8], lanes: LaneSet) -> LaneSet {
        let mut occ = LaneSet::NONE;
        lanes.for_each(|l| {
            if self.occluded(&Ray::new(o[l], d), tmax[l]) {
                occ.insert(l);
            }
        });
        occ
    }

    /// Up to 8 shadow rays, one per lane: for each lane `l` set in `lanes`,
    /// whether the segment from `o[·][l]` along the unit `d[·][l]` of length
    /// `tmax[l]` is occluded (lane `l` in the result; the vectors are
    /// given component by component). Must agree with
    /// [`SceneGeometry::occluded`] lane by lane; the default calls it.
    fn occluded_lanes(&self, o: &[[f32; 8]; 3], d: &[[f32; 8]; 3], tmax: &[f32; 8], lanes: LaneSet) -> LaneSet {
        let mut occ = LaneSet::NONE;
        lanes.for_each(|l| {
            let at = |v: &[[f32; 8]; 3]| Vec3::new(v[0][l], v[1][l], v[2][l]);
            if self.occluded(&Ray::new(at(o), at(d)), tmax[l]) {
                occ.insert(l);
            }
        });
        occ
    }
}

/// [`SceneGeometry::intersect_lanes`] one ray at a time: `geometry`'s
/// nearest hit of `rays[l]` for each lane `l` of `lanes`.
pub fn intersect_each<G: SceneGeometry + ?Sized>(
    geometry: &G,
    rays: &[Ray; 8],
    tmax: f32,
    lanes: LaneSet,
) -> [Option<SurfaceHit>; 8] {
    let mut out = [None; 8];
    lanes.for_each(|l| out[l] = geometry.intersect(&rays[l], tmax));
    out
}

/// A brute-force [`SceneGeometry`] over a primitive list: the reference the
/// host's accelerated intersector is tested against, and enough for tiny scenes.
impl SceneGeometry for [Primitive] {
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        let mut best: Option<SurfaceHit> = None;
        let mut tmax = tmax;
        for p in self {
            if let Some(ShapeHit { t, n }) = p.shape.intersect(ray, 0.0, tmax) {
                tmax = t;
                best = Some(SurfaceHit {
                    t,
                    n,
                    material: p.material,
                });
            }
        }
        best
    }
}

/// A complete scene: camera, optional medium, lights and surfaces.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The medium, if any.
    pub medium: Option<Medium>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Non-emitting surfaces.
    pub surfaces: Vec<Primitive>,
    /// Power-proportional light selection.
    pub light_distribution: Discrete,
}

impl Scene {
    /// Assembles a scene and its light-selection distribution.
    pub fn new(camera: Camera, medium: Option<Medium>, lights: Vec<Light>, surfaces: Vec<Primitive>) -> Self {
        let powers: Vec<f32> = lights.iter().map(Light::power).collect();
        Scene {
            camera,
            medium,
            light_distribution: Discrete::new(&powers),
            lights,
            surfaces,
        }
    }

    /// Every primitive the host must intersect: the surfaces and the shapes
    /// of the area lights (tagged as emitters).
    pub fn primitives(&self) -> Vec<Primitive> {
        let mut prims = self.surfaces.clone();
        for (li, light) in self.lights.iter().enumerate() {
            if let Light::Area(a) = light {
                prims.extend(a.shapes.iter().enumerate().map(|(si, &shape)| Primitive {
                    shape,
                    material: Material::Emitter {
                        light: li as u32,
                        shape: si as u32,
                    },
                }));
            }
        }
        prims
    }
}
