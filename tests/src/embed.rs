//! An example host: a tiny engine with its own scene representation, its
//! own intersection code and its own threads, embedding `psurf-core` to
//! render fog with photon surfaces (no obvhs, no psurf CLI code).
//!
//! The scene is a few diffuse spheres above a rectangular floor in a box of
//! fog lit by a point light. [`HostScene`] answers psurf's scene queries by
//! implementing [`SceneGeometry`]; [`render_pass`] runs one pass: photon
//! paths, photon primitives, then per pixel the photon estimate for the
//! paths the estimators cover plus the path tracer for the rest.

use psurf_core::camera::Camera;
use psurf_core::estimator::{Combine, EstimatorSet, EvalContext, Segment, build_primitives, radiance_all};
use psurf_core::geometry::{Aabb, Ray};
use psurf_core::light::Light;
use psurf_core::medium::Medium;
use psurf_core::phase::Phase;
use psurf_core::photon::{PhotonConfig, PhotonPaths, trace_path};
use psurf_core::pt::{PathClass, PathFilter, PathTracer, PtConfig};
use psurf_core::rng::Rng;
use psurf_core::scene::{Material, Scene, SceneGeometry, SurfaceHit};
use psurf_core::{Rgb, Vec3};

/// A diffuse sphere of the host.
#[derive(Clone, Copy, Debug)]
pub struct Ball {
    /// Centre.
    pub center: Vec3,
    /// Radius.
    pub radius: f32,
    /// Albedo.
    pub albedo: f32,
}

/// The host's scene: spheres and a horizontal floor rectangle.
#[derive(Clone, Debug)]
pub struct HostScene {
    /// Spheres.
    pub balls: Vec<Ball>,
    /// Floor height.
    pub floor_y: f32,
    /// Floor extent: x and z in [-floor_half, floor_half].
    pub floor_half: f32,
    /// Floor albedo.
    pub floor_albedo: f32,
}

impl SceneGeometry for HostScene {
    fn intersect(&self, ray: &Ray, tmax: f32) -> Option<SurfaceHit> {
        let mut best: Option<SurfaceHit> = None;
        let mut tmax = tmax;
        // Spheres, solved in f64 (the host's own choice).
        for b in &self.balls {
            let oc = (ray.o - b.center).as_dvec3();
            let d = ray.d.as_dvec3();
            let bq = oc.dot(d);
            let c = oc.length_squared() - (b.radius as f64).powi(2);
            let disc = bq * bq - c;
            if disc < 0.0 {
                continue;
            }
            let sq = disc.sqrt();
            for t in [-bq - sq, -bq + sq] {
                let t = t as f32;
                if t > 1e-4 && t < tmax {
                    tmax = t;
                    best = Some(SurfaceHit {
                        t,
                        n: (ray.at(t) - b.center).normalize(),
                        material: Material::Diffuse(Rgb::splat(b.albedo)),
                    });
                    break;
                }
            }
        }
        // The floor: the plane y = floor_y inside the rectangle.
        if ray.d.y != 0.0 {
            let t = (self.floor_y - ray.o.y) / ray.d.y;
            let p = ray.at(t);
            if t > 1e-4 && t < tmax && p.x.abs() <= self.floor_half && p.z.abs() <= self.floor_half {
                best = Some(SurfaceHit {
                    t,
                    n: Vec3::Y,
                    material: Material::Diffuse(Rgb::splat(self.floor_albedo)),
                });
            }
        }
        best
    }
}

/// The test scene: the host geometry, and what psurf needs to know of the
/// rest (camera, medium, light).
pub fn demo(width: u32, height: u32) -> (HostScene, Scene) {
    let host = HostScene {
        balls: vec![
            Ball {
                center: Vec3::new(-0.5, 0.45, 0.0),
                radius: 0.45,
                albedo: 0.7,
            },
            Ball {
                center: Vec3::new(0.6, 0.3, 0.4),
                radius: 0.3,
                albedo: 0.5,
            },
        ],
        floor_y: 0.0,
        floor_half: 2.0,
        floor_albedo: 0.6,
    };
    let medium = Medium::new(
        Rgb::new(0.5, 0.4, 0.3),
        Rgb::splat(0.05),
        Phase::HenyeyGreenstein { g: 0.4 },
        Some(Aabb::new(Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 2.0, 2.0))),
    );
    let light = Light::Point {
        position: Vec3::new(0.2, 1.95, 1.6),
        intensity: Rgb::splat(6.0),
    };
    let camera = Camera::new(
        Vec3::new(0.0, 1.0, 3.5),
        Vec3::new(0.0, 0.6, 0.0),
        Vec3::Y,
        50.0,
        width,
        height,
    )
    .unwrap();
    (host, Scene::new(camera, Some(medium), vec![light], Vec::new()))
}

/// The same scene as a psurf scene file, for comparing with `psurf render`.
pub fn demo_json(width: u32, height: u32) -> String {
    let (host, _) = demo(width, height);
    let balls: Vec<String> = host
        .balls
        .iter()
        .map(|b| {
            format!(
                r#"{{"type": "sphere", "center": [{}, {}, {}], "radius": {}, "albedo": {}}}"#,
                b.center.x, b.center.y, b.center.z, b.radius, b.albedo
            )
        })
        .collect();
    let h = host.floor_half;
    format!(
        r#"{{
  "camera": {{"position": [0, 1, 3.5], "look_at": [0, 0.6, 0], "up": [0, 1, 0], "fov_deg": 50, "resolution": [{width}, {height}]}},
  "medium": {{"sigma_s": [0.5, 0.4, 0.3], "sigma_a": 0.05, "phase": {{"type": "hg", "g": 0.4}}, "bounds": {{"min": [-2, 0, -2], "max": [2, 2, 2]}}}},
  "lights": [{{"type": "point", "position": [0.2, 1.95, 1.6], "intensity": 6}}],
  "surfaces": [{}, {{"type": "quad", "corner": [{}, {}, {}], "edge_u": [0, 0, {}], "edge_v": [{}, 0, 0], "albedo": {}}}]
}}"#,
        balls.join(", "),
        -h,
        host.floor_y,
        -h,
        2.0 * h,
        2.0 * h,
        host.floor_albedo
    )
}

/// One pass of the host's renderer: `photons` photon paths, `spp` samples per
/// pixel, `estimator` for the paths it covers and the path tracer for the
/// rest of `--paths medium` with `max_bounces`. Rows are split over `threads`
/// std threads. Returns the image (row-major RGB).
#[allow(clippy::too_many_arguments)]
pub fn render_pass(
    host: &HostScene,
    scene: &Scene,
    estimator: &str,
    photons: u32,
    spp: u32,
    max_bounces: u32,
    seed: u64,
    threads: usize,
) -> Vec<[f32; 3]> {
    let set = EstimatorSet::parse(estimator, Combine::Mis, 0.02).expect("estimator");
    let class = PathClass::Medium;
    let coverage = set.coverage(class, max_bounces);
    let cfg = PhotonConfig {
        max_vertices: max_bounces,
        virtual_depth: set.virtual_depth(),
        surface_bounces: false,
    };
    // Photon pass (single-threaded here; a host may split it any way).
    let mut paths = PhotonPaths::new();
    let mut buf = Vec::new();
    let mut rays = 0;
    for i in 0..photons {
        let mut rng = Rng::new(seed ^ 0x5151_0000_0000, i as u64);
        trace_path(scene, host, &cfg, &mut rng, &mut buf, &mut rays);
        paths.push_path(&buf);
    }
    let medium = scene.medium.as_ref().expect("a medium");
    let prims = build_primitives(&set, &paths, &scene.lights, medium, coverage);
    let ctx = EvalContext {
        set: &set,
        medium,
        vertices: &paths.vertices,
        geometry: host,
    };
    let pt = PathTracer::new(
        scene,
        host,
        PtConfig {
            filter: PathFilter {
                all_medium: coverage.complement(),
                surface_first: psurf_core::pt::LengthSet::ALL,
                other: true,
                surface_first_min: 0.0,
            },
            ..PtConfig::new(class, max_bounces)
        },
    );
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut image = vec![[0.0f32; 3]; w * h];
    let rows_per = h.div_ceil(threads.max(1));
    std::thread::scope(|s| {
        for (chunk, rows) in image.chunks_mut(rows_per * w).enumerate() {
            let (ctx, pt, prims) = (&ctx, &pt, &prims);
            s.spawn(move || {
                let mut rays = 0;
                for (k, px) in rows.iter_mut().enumerate() {
                    let (x, y) = (k % w, chunk * rows_per + k / w);
                    let mut acc = Rgb::ZERO;
                    for sample in 0..spp {
                        let mut rng = Rng::new(seed, ((y * w + x) as u64) << 20 | sample as u64);
                        let ray = scene.camera.ray(x as f32 + rng.uniform(), y as f32 + rng.uniform());
                        let t_surf = host.intersect(&ray, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
                        if let Some(seg) = Segment::in_medium(medium, ray, t_surf) {
                            acc += radiance_all(ctx, prims, &seg, &mut rays);
                        }
                        acc += pt.radiance(ray, &mut rng, &mut rays);
                    }
                    *px = (acc / spp as f32).to_array();
                }
            });
        }
    });
    image
}
