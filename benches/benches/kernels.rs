//! Kernel benchmarks: phase sampling, free-flight sampling, whole path
//! tracer samples on the built-in scenes, every photon primitive's scalar
//! kernel beside its 8-ray packet kernel (on synthetic rays, and on the
//! tests a fog-room render runs: `render_leaves`), scene intersection flat
//! and by BVH2 (`scene_intersect`), BVH traversal and build.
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
use psurf_simd::plane_packets::{PlaneBlock, intersect8};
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
        ("builtin:fog-spot", PathClass::All),
        ("builtin:fog-spot", PathClass::Medium),
        ("builtin:fog-point", PathClass::Single),
    ] {
        let loaded = load(scene).unwrap();
        let bvh = SceneBvh::new(&loaded.scene.primitives());
        let pt = PathTracer::new(&loaded.scene, &bvh, PtConfig::new(class, 8));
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

/// Closest-hit and occlusion queries of the scene intersector, flat against
/// BVH2 and CWBVH (and for large scenes the hybrid layout, the walls flat
/// and the rest in the CWBVH): on fog-room's 19 quads and on the same room furnished
/// with 201k triangles (`builtin:fog-furnished`; the same rays, from inside
/// the room), on
/// random quads in the unit cube (16 to 128 of them), to place
/// `FLAT_MAX_PRIMITIVES`, and on a 205k-triangle mesh (rays from inside).
fn scene_intersect(c: &mut Criterion) {
    use psurf_core::scene::{Material, Primitive, SceneGeometry};
    use psurf_simd::scene_bvh::SceneLayout;
    let mut g = c.benchmark_group("scene_intersect");
    let mut rng = Rng::new(3, 0);
    let room = load("builtin:fog-room").unwrap().scene.primitives();
    let room_rays: Vec<Ray> = (0..1024)
        .map(|_| {
            Ray::new(
                Vec3::new(
                    rng.uniform() * 1.8 - 0.9,
                    rng.uniform() * 1.8 + 0.1,
                    rng.uniform() * 1.8 - 0.9,
                ),
                uniform_sphere(rng.uniform2()),
            )
        })
        .collect();
    // The same rays through fog-room furnished with 201k triangles.
    let furnished = load("builtin:fog-furnished").unwrap().scene.primitives();
    let mut cases = vec![
        ("fog-room".to_owned(), room, room_rays.clone()),
        ("fog-furnished".to_owned(), furnished, room_rays),
    ];
    for n in [16, 32, 48, 64, 128] {
        let prims: Vec<Primitive> = (0..n)
            .map(|_| Primitive {
                shape: psurf_core::geometry::Shape::Quad {
                    corner: Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5,
                    edge_u: (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 0.4,
                    edge_v: (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 0.4,
                },
                material: Material::Diffuse(Vec3::splat(0.5)),
            })
            .collect();
        cases.push((format!("quads{n}"), prims, unit_cube_rays(&mut rng, 1024)));
    }
    // A bumpy sphere of 2 x 320 x 320 triangles (205k), rays from inside.
    let (nu, nv) = (320usize, 320usize);
    let at = |i: usize, j: usize| {
        let (th, ph) = (
            std::f32::consts::PI * i as f32 / nu as f32,
            2.0 * std::f32::consts::PI * j as f32 / nv as f32,
        );
        let r = 1.0 + 0.05 * (7.0 * th).sin() * (5.0 * ph).cos();
        Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * r
    };
    let mut mesh = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            for p in [[a, b, c], [a, c, d]] {
                mesh.push(Primitive {
                    shape: psurf_core::geometry::Shape::Triangle { p },
                    material: Material::Diffuse(Vec3::splat(0.5)),
                });
            }
        }
    }
    let mesh_rays: Vec<Ray> = (0..1024)
        .map(|_| {
            Ray::new(
                (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 1.2,
                uniform_sphere(rng.uniform2()),
            )
        })
        .collect();
    cases.push(("mesh205k".to_owned(), mesh, mesh_rays));
    for (name, prims, rays) in &cases {
        g.throughput(Throughput::Elements(rays.len() as u64));
        let layouts: &[(SceneLayout, &str)] = if prims.len() > 1000 {
            &[
                (SceneLayout::Bvh2, "bvh2"),
                (SceneLayout::CwBvh, "cwbvh"),
                (SceneLayout::Hybrid, "hybrid"),
            ]
        } else {
            &[
                (SceneLayout::Flat, "flat"),
                (SceneLayout::Bvh2, "bvh2"),
                (SceneLayout::CwBvh, "cwbvh"),
            ]
        };
        for &(layout, lname) in layouts {
            let geo = SceneBvh::with_layout(prims, layout);
            g.bench_function(format!("{name}/closest_{lname}"), |b| {
                b.iter(|| {
                    let mut acc = 0.0f32;
                    for r in rays {
                        acc += geo.intersect(black_box(r), f32::INFINITY).map_or(0.0, |h| h.t);
                    }
                    acc
                })
            });
            g.bench_function(format!("{name}/occluded_{lname}"), |b| {
                b.iter(|| rays.iter().filter(|r| geo.occluded(black_box(r), 0.5)).count())
            });
        }
    }
    // Fog-room's camera rays in the render's 4×2 tiles (128 tiles spread
    // over the image), to their first hit one at a time and as packets
    // (`intersect_lanes`, what a render runs).
    let loaded = load("builtin:fog-room").unwrap();
    let cam = &loaded.scene.camera;
    let tiles: Vec<[Ray; 8]> = (0..128usize)
        .map(|i| {
            let (x0, y0) = (16 * (i % 16), 32 * (i / 16));
            core::array::from_fn(|k| cam.ray((x0 + k % 4) as f32 + 0.5, (y0 + k / 4) as f32 + 0.5))
        })
        .collect();
    let geo = SceneBvh::new(&loaded.scene.primitives());
    g.throughput(Throughput::Elements(8 * tiles.len() as u64));
    g.bench_function("fog-room/camera_rays_one_by_one", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for r in tiles.iter().flatten() {
                acc += geo.intersect(black_box(r), f32::INFINITY).map_or(0.0, |h| h.t);
            }
            acc
        })
    });
    g.bench_function("fog-room/camera_rays_packets", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for t in &tiles {
                let hits = geo.intersect_lanes(black_box(t), f32::INFINITY, psurf_core::lanes::LaneSet::ALL);
                acc += hits.iter().map(|h| h.map_or(0.0, |h| h.t)).sum::<f32>();
            }
            acc
        })
    });
    g.finish();
}

fn random_planes(n: usize, seed: u64) -> Vec<PlanePrim> {
    let mut rng = Rng::new(seed, 0);
    (0..n).map(|_| psurf_tests::random_plane(&mut rng, 1.0, 1.0)).collect()
}

/// `n` rays from points of the unit cube about the origin, in uniform directions.
fn unit_cube_rays(rng: &mut Rng, n: usize) -> Vec<Ray> {
    (0..n)
        .map(|_| {
            Ray::new(
                Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5,
                uniform_sphere(rng.uniform2()),
            )
        })
        .collect()
}

fn planes(c: &mut Criterion) {
    let mut g = c.benchmark_group("plane");
    let prims = random_planes(N, 3);
    let hot: Vec<_> = prims.iter().map(PlanePrim::hot).collect();
    let mut rng = Rng::new(4, 0);
    let rays = unit_cube_rays(&mut rng, 64);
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
                    hits += intersect8(black_box(blk), r, 0.0, 4.0).mask.count();
                }
            }
            hits
        })
    });
    // One plane against an 8-ray packet (the render's packet path).
    let packets: Vec<psurf_simd::packet::RayPacket8> = rays
        .chunks(8)
        .map(|c| {
            psurf_simd::packet::RayPacket8::new(&core::array::from_fn(|l| {
                Some(psurf_core::estimator::Segment {
                    ray: c[l],
                    s_min: 0.0,
                    s_max: 4.0,
                    s_enter: 0.0,
                })
            }))
        })
        .collect();
    g.bench_function("intersect_packet", |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for p in &packets {
                for h in &hot {
                    hits += psurf_simd::plane_packets::intersect_packet(black_box(h), p)
                        .mask
                        .count();
                }
            }
            hits
        })
    });
    g.finish();

    let mut g = c.benchmark_group("photon_bvh");
    g.sample_size(10);
    for n in [100_000usize, 1_000_000, 10_000_000] {
        let prims = random_planes(n, 5);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("build_planes_{n}"), |b| {
            b.iter(|| {
                PrimBvh::new(
                    black_box(prims.clone()),
                    psurf_core::estimator::Bounded::bounds,
                    PHOTON_BUILD,
                )
                .len()
            })
        });
    }
    g.finish();
}

/// BVH traversal of 100k planes: 8 rays one at a time (`for_each_leaf`)
/// against the 8 as a packet (`for_each_leaf8`), for coherent packets (the
/// rays of a 4×2 pixel tile from one eye) and random ones (rays from the unit
/// cube in uniform directions). Counts leaf visits per lane.
fn traversal(c: &mut Criterion) {
    use psurf_core::estimator::Segment;
    use psurf_simd::packet::RayPacket8;
    let bvh = PrimBvh::new(
        random_planes(100_000, 9),
        psurf_core::estimator::Bounded::bounds,
        PHOTON_BUILD,
    );
    let seg = |r: Ray| Segment {
        ray: r,
        s_min: 0.0,
        s_max: 8.0,
        s_enter: 0.0,
    };
    let mut rng = Rng::new(10, 0);
    let coherent: Vec<[Option<Segment>; 8]> = (0..256)
        .map(|_| {
            let eye = Vec3::new(rng.uniform(), rng.uniform(), 4.0) - Vec3::new(0.5, 0.5, 0.0);
            let dir = (Vec3::new(rng.uniform(), rng.uniform(), 0.0) - 0.5 - eye).normalize();
            core::array::from_fn(|l| {
                let off = Vec3::new((l % 4) as f32, (l / 4) as f32, 0.0) * 2e-3;
                Some(seg(Ray::new(eye, (dir + off).normalize())))
            })
        })
        .collect();
    let random: Vec<[Option<Segment>; 8]> = (0..256)
        .map(|_| {
            let rays = unit_cube_rays(&mut rng, 8);
            core::array::from_fn(|l| Some(seg(rays[l])))
        })
        .collect();
    let mut g = c.benchmark_group("traversal");
    for (name, packets) in [("coherent", &coherent), ("random", &random)] {
        g.throughput(Throughput::Elements((packets.len() * 8) as u64));
        g.bench_function(format!("{name}_single"), |b| {
            b.iter(|| {
                let mut visits = 0u64;
                for p in packets.iter() {
                    for s in p.iter().flatten() {
                        bvh.for_each_leaf(black_box(s), |_, n| visits += n as u64);
                    }
                }
                visits
            })
        });
        let pkts: Vec<RayPacket8> = packets.iter().map(RayPacket8::new).collect();
        g.bench_function(format!("{name}_packet"), |b| {
            b.iter(|| {
                let mut visits = 0u64;
                for p in &pkts {
                    bvh.for_each_leaf8(black_box(p), |_, n, lanes| visits += n as u64 * lanes.count() as u64);
                }
                visits
            })
        });
    }
    g.finish();
}

/// `n` rays (a multiple of 8) in coherent groups of 8, as a 4×2 pixel tile
/// of camera rays: one origin in the unit cube about the origin and a
/// uniform central direction per group, the lanes 0.004 rad apart (a pixel
/// of a 60° camera 256 pixels wide).
fn coherent_rays(rng: &mut Rng, n: usize) -> Vec<Ray> {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n / 8 {
        let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
        let w = uniform_sphere(rng.uniform2());
        let (u, v) = w.any_orthonormal_pair();
        for l in 0..8 {
            let (x, y) = ((l % 4) as f32 - 1.5, (l / 4) as f32 - 0.5);
            out.push(Ray::new(o, (w + (u * x + v * y) * 0.004).normalize()));
        }
    }
    out
}

/// Ray–surface tests of every photon-surface kind, scalar and in packets:
/// random configurations of unit size, rays from inside the unit cube, as
/// independent random rays and as coherent tiles ([`coherent_rays`]).
fn surfaces(c: &mut Criterion) {
    surfaces_with::<false>(c);
    surfaces_with::<true>(c);
}

/// Primitives of each kind [`surfaces`] tests.
const SURFACE_PRIMS: usize = 1 << 11;

/// What [`surfaces`] tests: [`SURFACE_PRIMS`] random primitives of each
/// kind (from shared random points, directions and cone angles) and 64 rays.
struct SurfaceInputs {
    pts: Vec<[Vec3; 3]>,
    dirs: Vec<[Vec3; 2]>,
    mu: Vec<f32>,
    rays: Vec<Ray>,
    disks: Vec<psurf_core::estimator::disk::DiskPrim>,
    /// The toroids' meridians in f32 and in f64 (the scalar kernels)...
    toroids: Vec<psurf_core::estimator::toroid::Meridian>,
    toroids64: Vec<psurf_core::estimator::toroid::Meridian>,
    /// ... and as primitives (the packet kernels).
    toroid_prims: Vec<psurf_core::estimator::toroid::ToroidPrim>,
    toroid_prims64: Vec<psurf_core::estimator::toroid::ToroidPrim>,
    zone_kernels: Vec<psurf_core::estimator::toroid::Zone>,
    beams: Vec<psurf_core::estimator::beam::BeamPrim>,
    points: Vec<psurf_core::estimator::point::PointPrim>,
}

impl SurfaceInputs {
    /// Random rays through the unit cube, or (`coherent`) 8-ray packets of
    /// nearby rays.
    fn new(coherent: bool) -> Self {
        use psurf_core::estimator::{beam, disk, point, toroid};
        const M: usize = SURFACE_PRIMS;
        let mut rng = Rng::new(6, 0);
        let mut p3 = || Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
        let pts: Vec<[Vec3; 3]> = (0..M).map(|_| [p3(), p3(), p3()]).collect();
        let mut rng = Rng::new(7, 0);
        let dirs: Vec<[Vec3; 2]> = (0..M)
            .map(|_| [uniform_sphere(rng.uniform2()), uniform_sphere(rng.uniform2())])
            .collect();
        let mu: Vec<f32> = (0..M).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let rays = unit_cube_rays(&mut rng, 64);
        let rays = if coherent {
            coherent_rays(&mut Rng::new(8, 0), 64)
        } else {
            rays
        };
        let disks: Vec<disk::DiskPrim> = (0..M)
            .map(|i| {
                let [a, w] = dirs[i];
                let normal = a.cross(w).normalize();
                disk::DiskPrim {
                    center: pts[i][0],
                    axis: a,
                    e_phi: normal.cross(a),
                    normal,
                    radius: 0.5,
                    weight: Vec3::ONE,
                    bbox: psurf_core::geometry::Aabb::new(Vec3::ZERO, Vec3::ZERO),
                    key: psurf_core::estimator::mis::PathKey {
                        vertex: 0,
                        member: 0,
                        length: 2,
                    },
                }
            })
            .collect();
        // Toroids of non-adjacent spins (the quartic) and of adjacent ones (zones).
        let toroids: Vec<toroid::Toroid> = (0..M)
            .map(|i| {
                let [a, aj] = dirs[i];
                let center = pts[i][1];
                let a_in = a - aj * a.dot(aj);
                let e1 = a_in.normalize();
                toroid::Toroid {
                    pivot: pts[i][0],
                    axis: a,
                    center,
                    e1,
                    e2: aj.cross(e1),
                    radius: 0.3,
                    zone: false,
                }
            })
            .collect();
        let zones: Vec<toroid::Toroid> = toroids
            .iter()
            .map(|t| {
                // Put the pivot on the circle's axis.
                let aj = t.e1.cross(t.e2);
                toroid::Toroid {
                    pivot: t.center - aj * 0.4,
                    zone: true,
                    ..*t
                }
            })
            .collect();
        let toroid_prims: Vec<toroid::ToroidPrim> = toroids
            .iter()
            .map(|t| toroid::ToroidPrim {
                shape: *t,
                meridian: t.meridian(),
                xj: t.center,
                axis_j: t.e1.cross(t.e2),
                cos0: 1.0,
                sin0: 0.0,
                weight: Vec3::ONE,
                bbox: psurf_core::geometry::Aabb::new(Vec3::ZERO, Vec3::ZERO),
                i: 3,
                j: 2,
                key: psurf_core::estimator::mis::PathKey {
                    vertex: 0,
                    member: 0,
                    length: 3,
                },
            })
            .collect();
        // The same toroids solved in f64 throughout (the kernel of thin meridians).
        let toroid_prims64: Vec<toroid::ToroidPrim> = toroid_prims
            .iter()
            .map(|t| toroid::ToroidPrim {
                meridian: t.shape.meridian_f64(),
                ..*t
            })
            .collect();
        let toroids64: Vec<toroid::Meridian> = toroids.iter().map(toroid::Toroid::meridian_f64).collect();
        let toroids: Vec<toroid::Meridian> = toroids.iter().map(toroid::Toroid::meridian).collect();
        // `toroid` measures the f32 lanes: most of these meridians are well conditioned.
        assert!(toroids.iter().filter(|m| m.quartic().is_some()).count() >= M * 3 / 4);
        // Beams (kernel radius 0.05) and points (0.1).
        let beams: Vec<beam::BeamPrim> = (0..M)
            .map(|i| beam::BeamPrim {
                p0: pts[i][0],
                dir: dirs[i][0],
                len: 0.7,
                radius: 0.05,
                weight: Vec3::ONE,
            })
            .collect();
        let points: Vec<point::PointPrim> = (0..M)
            .map(|i| point::PointPrim {
                pos: pts[i][0],
                dir_in: dirs[i][0],
                radius: 0.1,
                weight: Vec3::ONE,
            })
            .collect();
        let zones: Vec<toroid::Meridian> = zones.iter().map(toroid::Toroid::meridian).collect();
        let zone_kernels: Vec<toroid::Zone> = zones.iter().filter_map(|m| m.zone().copied()).collect();
        assert_eq!(zone_kernels.len(), M);
        SurfaceInputs {
            pts,
            dirs,
            mu,
            rays,
            disks,
            toroids,
            toroids64,
            toroid_prims,
            toroid_prims64,
            zone_kernels,
            beams,
            points,
        }
    }
}

/// The segment of `r` over [0, 4] that [`surfaces`] tests.
fn full_segment(r: &Ray) -> psurf_core::estimator::Segment {
    psurf_core::estimator::Segment {
        ray: *r,
        s_min: 0.0,
        s_max: 4.0,
        s_enter: 0.0,
    }
}

/// [`surfaces`] for one kind of ray set; the groups are named
/// `surface_intersect_{scalar,packet}` (random rays) and
/// `surface_intersect_{scalar,packet}_coherent`.
fn surfaces_with<const COHERENT: bool>(c: &mut Criterion) {
    let suffix = if COHERENT { "_coherent" } else { "" };
    let inputs = SurfaceInputs::new(COHERENT);
    scalar_surfaces(c, &inputs, suffix);
    packet_surfaces(c, &inputs, suffix);
}

/// The `surface_intersect_scalar` group: psurf-core's scalar kernels, one
/// ray against one primitive per call.
fn scalar_surfaces(c: &mut Criterion, inputs: &SurfaceInputs, suffix: &str) {
    use psurf_core::estimator::{cone, cylinder, disk, hyperboloid, sphere, toroid, uv_surface};
    use psurf_core::lanes::{RayLanes, splat3};
    const M: usize = SURFACE_PRIMS;
    let SurfaceInputs {
        pts,
        dirs,
        mu,
        rays,
        disks,
        toroids,
        toroids64,
        zone_kernels,
        beams,
        points,
        ..
    } = inputs;
    let mut g = c.benchmark_group(format!("surface_intersect_scalar{suffix}"));
    g.throughput(Throughput::Elements((M * rays.len()) as u64));
    // Monomorphized per kernel (no indirect call per test).
    // One test at a time: the primitive index passes through `black_box`,
    // so the compiler cannot turn the loop over primitives into vector code
    // (which it does for the simpler kernels, making the "scalar" figure a
    // one-ray-against-8-primitives one), while what depends on the ray alone
    // may stay in registers, as in the render's leaf loops.
    fn count_all(rays: &[Ray], m: usize, f: impl Fn(usize, &Ray) -> u32) -> u32 {
        let rays = black_box(rays);
        let mut hits = 0u32;
        for r in rays {
            for i in 0..m {
                hits += f(black_box(i), r);
            }
        }
        hits
    }
    let n = |r: [f32; 2]| r.iter().filter(|s| !s.is_nan()).count() as u32;
    g.bench_function("sphere", |b| {
        b.iter(|| count_all(rays, M, |i, r| n(sphere::intersect(pts[i][0], 0.5, r.o, r.d, 0.0, 4.0))))
    });
    g.bench_function("cone", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                n(cone::intersect(pts[i][0], dirs[i][0], mu[i], 0.7, r.o, r.d, 0.0, 4.0))
            })
        })
    });
    g.bench_function("disk", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                (!disk::intersect(&disks[i], r.o, r.d, 0.0, 4.0).is_nan()) as u32
            })
        })
    });
    g.bench_function("cylinder", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                n(cylinder::intersect(
                    pts[i][0], dirs[i][0], 0.3, 0.0, 0.8, r.o, r.d, 0.0, 4.0,
                ))
            })
        })
    });
    g.bench_function("hyperboloid", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                let h = hyperboloid::intersect(pts[i][0], dirs[i][0], pts[i][1], dirs[i][1], 0.7, r.o, r.d, 0.0, 4.0);
                h.iter().flatten().count() as u32
            })
        })
    });
    g.bench_function("toroid", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                let h = toroid::intersect(&toroids[i], r.o, r.d, 0.0, 4.0);
                h.iter().flatten().count() as u32
            })
        })
    });
    g.bench_function("toroid_f64", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                let h = toroid::intersect(&toroids64[i], r.o, r.d, 0.0, 4.0);
                h.iter().flatten().count() as u32
            })
        })
    });
    g.bench_function("toroid_zone", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                let h = toroid::zone_lanes(&zone_kernels[i], RayLanes::one(r.o, r.d, 0.0, 4.0));
                h.iter().filter(|[s, _, _]| !s.is_nan()).count() as u32
            })
        })
    });
    g.bench_function("beam", |b| {
        b.iter(|| count_all(rays, M, |i, r| beams[i].crossing(&full_segment(r)).is_some() as u32))
    });
    g.bench_function("point", |b| {
        b.iter(|| count_all(rays, M, |i, r| points[i].crossing(&full_segment(r)).is_some() as u32))
    });
    g.bench_function("uv_triangle", |b| {
        b.iter(|| {
            count_all(rays, M, |i, r| {
                let [p0, p1, p2] = pts[i];
                let s = uv_surface::triangle_lanes(
                    splat3(p0),
                    splat3(p1 - p0),
                    splat3(p2 - p0),
                    RayLanes::one(r.o, r.d, 0.0, 4.0),
                );
                (!s.is_nan()) as u32
            })
        })
    });
    g.finish();
}

/// The `surface_intersect_packet` group: the same kernels over 8-ray
/// packets (psurf-core's formulas in F8 lanes), one primitive against 8
/// rays per call.
fn packet_surfaces(c: &mut Criterion, inputs: &SurfaceInputs, suffix: &str) {
    use psurf_core::estimator::{beam, cone, cylinder, disk, hyperboloid, point, sphere, toroid, uv_surface};
    use psurf_core::lanes::{Lane, splat3};
    use psurf_simd::packet::RayPacket8;
    use psurf_simd::surface_packets::toroid_hits8;
    use psurf_simd::wide_lanes::F8;
    const M: usize = SURFACE_PRIMS;
    let SurfaceInputs {
        pts,
        dirs,
        mu,
        rays,
        disks,
        toroid_prims,
        toroid_prims64,
        zone_kernels,
        beams,
        points,
        ..
    } = inputs;

    let seg_packets: Vec<[Option<psurf_core::estimator::Segment>; 8]> = rays
        .chunks(8)
        .map(|c| {
            let mut segs = [None; 8];
            for (l, r) in c.iter().enumerate() {
                segs[l] = Some(full_segment(r));
            }
            segs
        })
        .collect();
    let packets: Vec<RayPacket8> = seg_packets.iter().map(RayPacket8::new).collect();
    let mut g = c.benchmark_group(format!("surface_intersect_packet{suffix}"));
    g.throughput(Throughput::Elements((M * rays.len()) as u64));
    fn count_all8(packets: &[RayPacket8], m: usize, f: impl Fn(usize, &RayPacket8) -> u32) -> u32 {
        let packets = black_box(packets);
        let mut hits = 0u32;
        for p in packets {
            for i in 0..m {
                hits += f(black_box(i), p);
            }
        }
        hits
    }
    let n8 = |r: [F8; 2]| {
        r.iter()
            .map(|x| 8 - x.0.is_nan().to_bitmask().count_ones())
            .sum::<u32>()
    };
    g.bench_function("sphere", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                n8(sphere::intersect_lanes(
                    splat3::<F8>(pts[i][0]),
                    F8::splat(0.5),
                    p.lanes(),
                ))
            })
        })
    });
    g.bench_function("disk", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                let d = &disks[i];
                let s = disk::intersect_lanes(
                    splat3::<F8>(d.center),
                    splat3(d.normal),
                    splat3(d.e_phi),
                    F8::splat(d.radius),
                    p.lanes(),
                );
                n8([s, F8::splat(f32::NAN)])
            })
        })
    });
    g.bench_function("cylinder", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                n8(cylinder::intersect_lanes(
                    splat3::<F8>(pts[i][0]),
                    splat3(dirs[i][0]),
                    F8::splat(0.3),
                    F8::splat(0.0),
                    F8::splat(0.8),
                    p.lanes(),
                ))
            })
        })
    });
    g.bench_function("cone", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                n8(cone::intersect_lanes(
                    splat3::<F8>(pts[i][0]),
                    splat3(dirs[i][0]),
                    F8::splat(mu[i]),
                    F8::splat(0.7),
                    p.lanes(),
                ))
            })
        })
    });
    g.bench_function("hyperboloid", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                let r = hyperboloid::intersect_lanes(
                    splat3::<F8>(pts[i][0]),
                    splat3(dirs[i][0]),
                    splat3(pts[i][1]),
                    splat3(dirs[i][1]),
                    F8::splat(0.7),
                    p.lanes(),
                );
                n8([r[0][0], r[1][0]])
            })
        })
    });
    // Toroids (`toroid_hits8`, the lanes the render shades): roots isolated
    // in f32 lanes and refined in 8 f64 lanes, the two halves side by side
    // (well-conditioned meridians), or the 8-lane ball test, then the f64
    // isolation in 8 f64 lanes (`toroid_f64`: the same toroids in f64).
    for (name, prims) in [("toroid", toroid_prims), ("toroid_f64", toroid_prims64)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut hits = 0u32;
                for (p, segs) in black_box(&packets).iter().zip(&seg_packets) {
                    for t in prims {
                        let h = toroid_hits8(t, p, segs, p.live);
                        hits += h
                            .iter()
                            .map(|[s, _, _]| 8 - s.0.is_nan().to_bitmask().count_ones())
                            .sum::<u32>();
                    }
                }
                hits
            })
        });
    }
    // Zones (adjacent spins): the zone kernel in lanes.
    g.bench_function("toroid_zone", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                let h = toroid::zone_lanes(&zone_kernels[i], p.lanes());
                h.iter()
                    .map(|[s, _, _]| 8 - s.0.is_nan().to_bitmask().count_ones())
                    .sum::<u32>()
            })
        })
    });
    g.bench_function("beam", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                let r = beam::closest_lanes(
                    splat3::<F8>(beams[i].p0),
                    splat3(beams[i].dir),
                    F8::splat(beams[i].len),
                    F8::splat(beams[i].radius),
                    p.lanes(),
                );
                // One chord per lane: count its lanes (no second, all-NaN root).
                8 - r[0].0.is_nan().to_bitmask().count_ones()
            })
        })
    });
    g.bench_function("point", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                let r = point::chord_lanes(splat3::<F8>(points[i].pos), F8::splat(points[i].radius), p.lanes());
                // One chord per lane: count its lanes (no second, all-NaN root).
                8 - r[0].0.is_nan().to_bitmask().count_ones()
            })
        })
    });
    g.bench_function("uv_triangle", |b| {
        b.iter(|| {
            count_all8(&packets, M, |i, p| {
                let [p0, p1, p2] = pts[i];
                let s = uv_surface::triangle_lanes(splat3::<F8>(p0), splat3(p1 - p0), splat3(p2 - p0), p.lanes());
                n8([s, F8::splat(f32::NAN)])
            })
        })
    });
    g.finish();
}

/// Photon paths traced for [`render_leaves`].
const LEAF_PHOTONS: u64 = 1000;

/// One surface kind of [`render_leaves`]: its ray–primitive tests, and the
/// two ways of running them.
struct LeafCase {
    name: String,
    tests: u64,
    scalar: Box<dyn Fn() -> usize>,
    packet: Box<dyn Fn() -> usize>,
}

/// The (primitive, packet, lanes) triples the packet walk of a BVH of
/// `prims` reaches (lanes: those whose rays reach the primitive's leaf,
/// which are the rays whose own walk tests it), and the two ways of testing
/// them: each lane with the scalar kernel (`Surface::hits`, what
/// `--no-simd` runs), or the primitive against the packet
/// (`PacketSurface::count8`: the 8-lane test `eval8` runs). Both count the
/// crossings, and must agree.
fn leaf_case<P: psurf_simd::surface_packets::PacketSurface + 'static>(
    name: String,
    prims: Vec<P>,
    segs: &std::rc::Rc<Vec<[Option<psurf_core::estimator::Segment>; 8]>>,
    pkts: &std::rc::Rc<Vec<psurf_simd::packet::RayPacket8>>,
) -> LeafCase {
    let bvh = std::rc::Rc::new(PrimBvh::surfaces(prims));
    let mut pairs = Vec::new();
    for (k, pkt) in pkts.iter().enumerate() {
        bvh.for_each_leaf8(pkt, |first, count, lanes| {
            pairs.extend((first..first + count).map(|i| (i, k as u32, lanes)));
        });
    }
    let tests = pairs.iter().map(|p| p.2.count() as u64).sum();
    println!(
        "render_leaves: {name}: {} primitives, {} primitive-packet tests, {tests} ray-primitive tests",
        bvh.len(),
        pairs.len()
    );
    let pairs = std::rc::Rc::new(pairs);
    let (b, p, s) = (bvh.clone(), pairs.clone(), segs.clone());
    let scalar: Box<dyn Fn() -> usize> = Box::new(move || {
        let mut n = 0;
        for &(i, k, lanes) in black_box(&p).iter() {
            let prim = &b.prims[i as usize];
            lanes.for_each(|l| {
                if let Some(seg) = &s[k as usize][l] {
                    n += prim.hits(seg).into_iter().flatten().count();
                }
            });
        }
        n
    });
    let (s, k8) = (segs.clone(), pkts.clone());
    let packet: Box<dyn Fn() -> usize> = Box::new(move || {
        let mut n = 0;
        for &(i, k, lanes) in black_box(&pairs).iter() {
            n += bvh.prims[i as usize].count8(&k8[k as usize], &s[k as usize], lanes) as usize;
        }
        n
    });
    assert_eq!(scalar(), packet(), "render_leaves: {name}: the two tests' crossings");
    LeafCase {
        name,
        tests,
        scalar,
        packet,
    }
}

/// The crossing tests of a render: a built-in scene's camera rays through
/// pixel centres, in the render's 4×2 tiles (one packet each; every fourth
/// tile across and down), against the primitives of each surface kind as a
/// render builds them from [`LEAF_PHOTONS`] photon paths (`--paths all`, 16
/// bounces), each packet walked through that kind's BVH. Each kind's
/// (primitive, packet, lanes) triples are tested with the scalar kernel lane
/// by lane and with the packet kernel (`render_leaves_{scalar,packet}`,
/// named scene/kind; elements: ray–primitive tests, the render's own
/// count). `toroids:1,3` (non-adjacent spins) is the quartic, with its thin
/// meridians; `toroids` (adjacent spins) are spherical zones. Two scenes:
/// fog-room (a quad light in a closed room) and fog-spot (a spot light over
/// a floor, whose photons start in the spot's cone); the set-up prints how
/// many tests each kind has.
fn render_leaves(c: &mut Criterion) {
    let cases: Vec<LeafCase> = ["fog-room", "fog-spot"].into_iter().flat_map(leaf_cases).collect();
    for (suffix, packet) in [("scalar", false), ("packet", true)] {
        let mut g = c.benchmark_group(format!("render_leaves_{suffix}"));
        g.sample_size(10);
        for case in &cases {
            g.throughput(Throughput::Elements(case.tests));
            let run = if packet { &case.packet } else { &case.scalar };
            g.bench_function(&case.name, |b| b.iter(run));
        }
        g.finish();
    }
}

/// The cases of [`render_leaves`] on the built-in scene `name` (kinds the
/// scene builds no primitive of are left out).
fn leaf_cases(name: &str) -> Vec<LeafCase> {
    use psurf_core::estimator::{Combine, EstimatorSet, Primitives, Segment, build_primitives};
    use psurf_core::photon::{PhotonConfig, PhotonPaths, trace_path_with};
    use psurf_core::scene::SceneGeometry;
    use psurf_simd::packet::RayPacket8;
    use std::rc::Rc;
    let loaded = load(&format!("builtin:{name}")).unwrap();
    let scene = &loaded.scene;
    let bvh = SceneBvh::new(&scene.primitives());
    let medium = scene.medium.as_ref().expect("the scene has a medium");
    let cam = scene.camera;
    let mut segs = Vec::new();
    // Every fourth tile across and down: fog-room's surfaces are large (most
    // of them reach most pixels), so this is some 300k primitive-packet tests.
    for ty in (0..cam.height as usize / 2).step_by(4) {
        for tx in (0..cam.width as usize / 4).step_by(4) {
            segs.push(core::array::from_fn(|l| {
                let ray = cam.ray((tx * 4 + l % 4) as f32 + 0.5, (ty * 2 + l / 4) as f32 + 0.5);
                let t = bvh.intersect(&ray, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
                Segment::in_medium(medium, ray, t)
            }));
        }
    }
    let pkts = Rc::new(segs.iter().map(RayPacket8::new).collect::<Vec<_>>());
    let segs: Rc<Vec<[Option<Segment>; 8]>> = Rc::new(segs);
    let built = |spec: &str| -> Primitives {
        let set = EstimatorSet::parse(spec, Combine::Mis, 0.02).unwrap();
        let cfg = PhotonConfig {
            max_vertices: 16,
            virtual_depth: set.virtual_depth(),
            surface_bounces: false,
        };
        let (mut paths, mut buf, mut bounce, mut rays) = (PhotonPaths::new(), Vec::new(), None, 0);
        for p in 0..LEAF_PHOTONS {
            let mut rng = Rng::new(11, p);
            trace_path_with(scene, &bvh, &cfg, &mut rng, &mut buf, &mut bounce, &mut rays);
            paths.push_path_with(&buf, bounce);
        }
        build_primitives(&set, &paths, &scene.lights, medium, set.coverage(PathClass::All, 16))
    };
    let quartic = built("toroids:1,3").toroids;
    let forms =
        |f: fn(&psurf_core::estimator::toroid::Meridian) -> bool| quartic.iter().filter(|t| f(&t.meridian)).count();
    println!(
        "render_leaves: {name}: toroids:1,3 has {} primitives: {} quartic, {} thin meridians",
        quartic.len(),
        forms(|m| m.quartic().is_some()),
        forms(|m| m.ellipse().is_some()),
    );
    let id = |kind: &str| format!("{name}/{kind}");
    [
        leaf_case(id("spheres"), built("spheres").spheres, &segs, &pkts),
        leaf_case(id("cones"), built("cones").cones, &segs, &pkts),
        leaf_case(id("disks"), built("disks").disks, &segs, &pkts),
        leaf_case(id("cylinders"), built("cylinders").cylinders, &segs, &pkts),
        leaf_case(id("hyperboloids"), built("hyperboloids").hyperboloids, &segs, &pkts),
        leaf_case(id("toroids"), built("toroids").toroids, &segs, &pkts),
        leaf_case(id("toroids_1_3"), quartic, &segs, &pkts),
        leaf_case(id("light_spheres"), built("light-spheres").light_spheres, &segs, &pkts),
        leaf_case(id("light_cones"), built("light-cones").light_cones, &segs, &pkts),
        leaf_case(id("ut_planes"), built("ut-planes").light_planes, &segs, &pkts),
        leaf_case(id("beams"), built("beams").beams, &segs, &pkts),
        leaf_case(id("points"), built("points").points, &segs, &pkts),
    ]
    .into_iter()
    .filter(|c| c.tests > 0)
    .collect()
}

criterion_group!(
    benches,
    phase,
    path_tracer,
    scene_intersect,
    planes,
    traversal,
    surfaces,
    render_leaves
);
criterion_main!(benches);
