//! Kernel benchmarks: phase sampling, free-flight sampling, and whole path
//! tracer samples on the built-in scenes.
//!
//! `cargo bench -p psurf-benches --bench kernels`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use psurf::scene_file::load;
use psurf_core::Vec3;
use psurf_core::estimator::plane::{self, PlanePrim};
use psurf_core::geometry::Ray;
use psurf_core::phase::Phase;
use psurf_core::pt::{PathClass, PathTracer, PtConfig};
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;
use psurf_simd::photon_bvh::{PHOTON_BUILD, PrimBvh};
use psurf_simd::plane8::{PlaneBlock, intersect8};
use psurf_simd::scene_bvh::SceneBvh;
use std::hint::black_box;

const N: usize = 1 << 13;

fn phase(c: &mut Criterion) {
    let mut g = c.benchmark_group("phase");
    g.throughput(Throughput::Elements(N as u64));
    let mut rng = Rng::new(1, 1);
    let us: Vec<[f32; 2]> = (0..N).map(|_| rng.uniform2()).collect();
    let hg = Phase::HenyeyGreenstein { g: 0.7 };
    let wi = Vec3::new(0.2, 0.3, -0.9).normalize();
    g.bench_function("hg_sample_eval", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for u in &us {
                let wo = hg.sample(black_box(wi), *u);
                acc += hg.eval(wi, wo);
            }
            acc
        })
    });
    g.finish();
}

fn path_tracer(c: &mut Criterion) {
    let mut g = c.benchmark_group("pt_sample");
    for (scene, class) in [
        ("builtin:fog-room", PathClass::All),
        ("builtin:fog-room", PathClass::Medium),
        ("builtin:fog-point", PathClass::Single),
    ] {
        let loaded = load(scene).unwrap();
        let bvh = SceneBvh::new(&loaded.scene.primitives());
        let pt = PathTracer::new(&loaded.scene, &bvh, PtConfig::new(class, 16));
        let cam = loaded.scene.camera;
        let rays: Vec<Ray> = (0..1024)
            .map(|i| cam.ray((i % 32) as f32 * 8.0 + 0.5, (i / 32) as f32 * 8.0 + 0.5))
            .collect();
        g.throughput(Throughput::Elements(rays.len() as u64));
        g.bench_function(
            format!("{}/{}", scene.trim_start_matches("builtin:"), class.name()),
            |b| {
                let mut seed = 0;
                b.iter(|| {
                    seed += 1;
                    let mut n = 0;
                    let mut acc = Vec3::ZERO;
                    for (i, r) in rays.iter().enumerate() {
                        let mut rng = Rng::for_sample(seed, i as u64, 0);
                        acc += pt.radiance(*r, &mut rng, &mut n);
                    }
                    black_box(acc)
                })
            },
        );
    }
    g.finish();
}

fn random_planes(n: usize, seed: u64) -> Vec<PlanePrim> {
    let mut rng = Rng::new(seed, 0);
    (0..n).map(|_| psurf_tests::random_plane(&mut rng, 1.0, 1.0)).collect()
}

fn planes(c: &mut Criterion) {
    let mut g = c.benchmark_group("plane");
    let prims = random_planes(N, 3);
    let hot: Vec<_> = prims.iter().map(PlanePrim::hot).collect();
    let mut rng = Rng::new(4, 0);
    let rays: Vec<Ray> = (0..64)
        .map(|_| {
            Ray::new(
                Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5,
                uniform_sphere(rng.uniform2()),
            )
        })
        .collect();
    g.throughput(Throughput::Elements((N * rays.len()) as u64));
    g.bench_function("intersect_scalar", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for r in &rays {
                for h in &hot {
                    hits += plane::intersect(black_box(h), r, 0.0, 4.0).is_some() as u32;
                }
            }
            hits
        })
    });
    let blocks: Vec<PlaneBlock> = hot.chunks(8).map(PlaneBlock::new).collect();
    g.bench_function("intersect_8wide", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for r in &rays {
                for blk in &blocks {
                    hits += intersect8(black_box(blk), r, 0.0, 4.0).mask.count_ones();
                }
            }
            hits
        })
    });
    g.finish();

    let mut g = c.benchmark_group("photon_bvh");
    g.sample_size(10);
    for n in [100_000usize, 1_000_000] {
        let prims = random_planes(n, 5);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("build_planes_{n}"), |b| {
            b.iter(|| PrimBvh::new(black_box(prims.clone()), PlanePrim::bounds, PHOTON_BUILD).len())
        });
    }
    g.finish();
}

criterion_group!(benches, phase, path_tracer, planes);
criterion_main!(benches);
