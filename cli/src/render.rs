//! Full-image rendering with rayon.
//!
//! Every camera sample draws its random numbers from its own stream, keyed
//! by (seed, pixel, sample index), and each pixel sums its samples in order,
//! so an image is the same bit for bit whatever the thread count, and a
//! render split into passes equals one long render with the same samples.

use crate::scene_file::LoadedScene;
use psurf_core::Rgb;
use psurf_core::pt::{PathTracer, PtConfig};
use psurf_core::rng::Rng;
use psurf_simd::scene_bvh::SceneBvh;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How long to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// A fixed number of samples per pixel.
    Spp(u32),
    /// Passes of one sample per pixel until the wall time is spent (at least one pass).
    Time(Duration),
}

/// Render settings.
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    /// Path tracer settings.
    pub pt: PtConfig,
    /// Sample budget.
    pub budget: Budget,
    /// Random seed.
    pub seed: u64,
    /// Worker threads; 0 = one per core.
    pub threads: usize,
}

/// A linear RGB float image; row-major, (0, 0) top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// The mean over pixels and channels.
    pub fn mean(&self) -> f64 {
        let s: f64 = self.pixels.iter().flat_map(|p| p.iter()).map(|&v| v as f64).sum();
        s / (3 * self.pixels.len()).max(1) as f64
    }
}

/// What a render did.
#[derive(Clone, Debug)]
pub struct RenderStats {
    /// Samples per pixel.
    pub spp: u64,
    /// Passes run.
    pub passes: u64,
    /// Rays traced (camera, continuation and shadow rays).
    pub rays: u64,
    /// Camera samples whose estimate was not finite (dropped, counted here; expected 0).
    pub non_finite: u64,
    /// Wall time of the sampling (excluding scene set-up).
    pub elapsed: Duration,
    /// Time to build the scene BVH.
    pub setup: Duration,
}

/// Renders an image with the reference path tracer.
pub fn render(scene: &LoadedScene, settings: &RenderSettings) -> Result<(Image, RenderStats), String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| format!("cannot start {} threads: {e}", settings.threads))?;
    pool.install(|| render_in_pool(scene, settings))
}

fn render_in_pool(loaded: &LoadedScene, settings: &RenderSettings) -> Result<(Image, RenderStats), String> {
    let t_setup = Instant::now();
    let scene = &loaded.scene;
    let bvh = SceneBvh::new(&scene.primitives());
    let setup = t_setup.elapsed();
    let pt = PathTracer::new(scene, &bvh, settings.pt);
    let cam = &scene.camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut sum = vec![[0.0f64; 3]; w * h];
    let rays = AtomicU64::new(0);
    let non_finite = AtomicU64::new(0);
    let start = Instant::now();
    let mut spp = 0u64;
    let mut passes = 0u64;
    loop {
        let pass_spp = match settings.budget {
            Budget::Spp(n) => n as u64,
            Budget::Time(_) => 1,
        };
        let (s0, s1) = (spp, spp + pass_spp);
        sum.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let mut local_rays = 0u64;
            let mut local_bad = 0u64;
            for (x, acc) in row.iter_mut().enumerate() {
                let pixel = (y * w + x) as u64;
                for s in s0..s1 {
                    let mut rng = Rng::for_sample(settings.seed, pixel, s);
                    let [jx, jy] = rng.uniform2();
                    let ray = cam.ray(x as f32 + jx, y as f32 + jy);
                    let l: Rgb = pt.radiance(ray, &mut rng, &mut local_rays);
                    if l.is_finite() {
                        for c in 0..3 {
                            acc[c] += l[c] as f64;
                        }
                    } else {
                        local_bad += 1;
                    }
                }
            }
            rays.fetch_add(local_rays, Ordering::Relaxed);
            non_finite.fetch_add(local_bad, Ordering::Relaxed);
        });
        spp = s1;
        passes += 1;
        match settings.budget {
            Budget::Spp(_) => break,
            Budget::Time(t) if start.elapsed() >= t => break,
            Budget::Time(_) => {}
        }
    }
    let elapsed = start.elapsed();
    let inv = 1.0 / spp.max(1) as f64;
    let pixels = sum
        .iter()
        .map(|p| [(p[0] * inv) as f32, (p[1] * inv) as f32, (p[2] * inv) as f32])
        .collect();
    Ok((
        Image {
            width: cam.width,
            height: cam.height,
            pixels,
        },
        RenderStats {
            spp,
            passes,
            rays: rays.into_inner(),
            non_finite: non_finite.into_inner(),
            elapsed,
            setup,
        },
    ))
}
