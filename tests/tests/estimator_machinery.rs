#![allow(clippy::needless_range_loop)] // lane loops index several arrays

//! The machinery every photon estimator shares: MIS weights that sum to one,
//! and a photon-primitive BVH that finds every crossing exactly once.

use psurf_core::Vec3;
use psurf_core::estimator::light_vertex::QuadLight;
use psurf_core::estimator::mis::{self, PathView};
use psurf_core::estimator::plane::{self, PlanePrim};
use psurf_core::estimator::{Combine, EstimatorSet, Segment};
use psurf_core::geometry::Ray;
use psurf_core::lanes::{LaneSet, splat3, vec3};
use psurf_core::medium::Medium;
use psurf_core::phase::Phase;
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;
use psurf_simd::photon_bvh::{PHOTON_BUILD, PlaneBvh, PrimBvh};
use psurf_simd::plane_packets::{PlaneBlock, intersect8};

fn random_view(rng: &mut Rng, n: usize) -> PathView {
    let mut z = PathView {
        n,
        depth: n.min(mis::MAX_DEPTH),
        dirs: [Vec3::ZERO; mis::MAX_DEPTH + 1],
        lens: [0.0; mis::MAX_DEPTH + 1],
        x0: Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - 2.0,
        d: uniform_sphere(rng.uniform2()),
        emitter: None,
    };
    for k in 1..=z.depth {
        z.dirs[k] = uniform_sphere(rng.uniform2());
        z.lens[k] = -(1.0 - rng.uniform()).ln() * 2.0;
    }
    // A quad light through the path's light point x_0 - t_1 ω_1, emitting
    // towards ω_1 (the light planes' proxies move the point over it).
    let xl = z.x0 - z.dirs[1] * z.lens[1];
    let (eu, ev) = psurf_core::math::orthonormal_basis(z.dirs[1]);
    let (a, b) = (0.1 + rng.uniform(), 0.1 + rng.uniform());
    let (eu, ev) = (eu * a, ev * b);
    let (fu, fv) = (rng.uniform(), rng.uniform());
    let mut q = QuadLight::new(xl - eu * fu - ev * fv, eu, ev);
    if q.normal.dot(z.dirs[1]) < 0.0 {
        q = QuadLight::new(xl - eu * fu - ev * fv, ev, eu);
    }
    // (Its normal is the cones' axis, its cosine lobe the emission density.)
    z.set_emitter(&psurf_core::estimator::light_vertex::Emitter::Quad(q), z.dirs[1]);
    z
}

#[test]
fn mis_weights_sum_to_one() {
    let media = [
        Medium::new(Vec3::splat(0.4), Vec3::splat(0.1), Phase::Isotropic, None),
        Medium::new(
            Vec3::new(0.1, 1.0, 10.0),
            Vec3::new(0.0, 0.5, 1.0),
            Phase::Isotropic,
            None,
        ),
    ];
    let sets = [
        "3-planes",
        "planes:1,2+planes:1,3",
        "planes:2,3+planes:1,4+planes:3,4",
        "planes:1,2+planes:1,3+planes:2,3+planes:1,4+planes:2,4+planes:3,4",
        "planes:5,6+planes:1,2",
        "cones+spheres",
        "cones+cylinders",
        "3-planes+cones+cylinders",
        "spheres+cones+disks+cylinders+hyperboloids+hyperboloids:3+planes:1,2+planes:2,4",
        "toroids+toroids:1,3+toroids:2,4+spheres+planes:1,2",
        "light-spheres+light-cones",
        "light-spheres+light-cones+3-planes+cones",
        "ut-planes+vt-planes+uv-planes",
        "ua-planes-cmis+uv-planes",
        "ua-planes+ua-planes-smis+ua-planes-cmis",
        "ut-planes+vt-planes+uv-planes+light-spheres+light-cones+3-planes",
        "ua-planes-cmis@0.3+uv-planes@0.7",
        "3-planes@0.25+cones@0.5+cylinders",
        "surface-spheres+surface-cones",
        "surface-spheres+surface-cones@0.5+light-spheres+spheres+3-planes",
    ];
    let seed = 5;
    let mut rng = Rng::new(seed, 0);
    for spec in sets {
        for combine in [Combine::Mis, Combine::Avg] {
            let set = EstimatorSet::parse(spec, combine, 0.1).unwrap();
            for medium in &media {
                for trial in 0..500 {
                    let n = 1 + (rng.next_u32() % 9) as usize;
                    let mut z = random_view(&mut rng, n);
                    // A third of the paths go through a surface bounce.
                    if trial % 3 == 0 {
                        // (Oriented so that the cosine lobe emits ω_1.)
                        let n = uniform_sphere(rng.uniform2());
                        let normal = if n.dot(z.dirs[1]) < 0.0 { -n } else { n };
                        let e = psurf_core::estimator::light_vertex::Emitter::Surface { normal };
                        z.set_emitter(&e, z.dirs[1]);
                    }
                    let applicable: Vec<usize> = set
                        .members
                        .iter()
                        .enumerate()
                        .filter(|(_, k)| k.applies_to(&z))
                        .map(|(m, _)| m)
                        .collect();
                    if applicable.is_empty() {
                        continue;
                    }
                    let weights: Vec<f32> = applicable.iter().map(|&m| mis::weight(&set, m, &z, medium)).collect();
                    let sum: f32 = weights.iter().sum();
                    assert!(
                        weights.iter().all(|w| w.is_finite() && *w >= 0.0) && (sum - 1.0).abs() < 1e-5,
                        "seed {seed}, {spec} {combine:?}, trial {trial}, n = {n}: weights {weights:?} sum to {sum}"
                    );
                    if combine == Combine::Avg {
                        for w in &weights {
                            assert!((w - 1.0 / weights.len() as f32).abs() < 1e-6);
                        }
                    }
                }
            }
        }
    }
}

/// At a point light, a photon emitted along the cone axis gives a needle
/// cone (J = 0): MIS hands the path to the light sphere; and a camera ray
/// tangent to the light sphere hands it to the cone.
#[test]
fn mis_weight_vanishes_where_a_light_cone_or_sphere_is_singular() {
    let set = EstimatorSet::parse("light-spheres+light-cones", Combine::Mis, 0.1).unwrap();
    let medium = Medium::new(Vec3::splat(0.4), Vec3::splat(0.1), Phase::Isotropic, None);
    let mut z = PathView {
        n: 1,
        depth: 1,
        dirs: [Vec3::ZERO; mis::MAX_DEPTH + 1],
        lens: [0.0; mis::MAX_DEPTH + 1],
        x0: Vec3::ZERO,
        d: Vec3::new(0.3, 0.8, 0.5).normalize(),
        emitter: None,
    };
    z.set_emitter(&psurf_core::estimator::light_vertex::Emitter::Point, Vec3::Z);
    z.lens[1] = 1.5;
    // Along the point light's cone axis: the cone degenerates.
    z.dirs[1] = psurf_core::estimator::light_vertex::POINT_AXIS;
    let (ws, wc) = (mis::weight(&set, 0, &z, &medium), mis::weight(&set, 1, &z, &medium));
    assert!(
        wc == 0.0 && (ws - 1.0).abs() < 1e-6,
        "needle cone: sphere {ws}, cone {wc}"
    );
    // A camera ray tangent to the sphere (perpendicular to ω): the sphere's J vanishes.
    z.dirs[1] = Vec3::new(0.0, 0.6, -0.8);
    z.d = Vec3::new(0.5, 0.8, 0.6).normalize();
    let (ws, wc) = (mis::weight(&set, 0, &z, &medium), mis::weight(&set, 1, &z, &medium));
    assert!(
        ws == 0.0 && (wc - 1.0).abs() < 1e-6,
        "tangent sphere: sphere {ws}, cone {wc}"
    );
    // Elsewhere both share it.
    z.d = Vec3::new(0.3, 0.5, 0.812).normalize();
    let (ws, wc) = (mis::weight(&set, 0, &z, &medium), mis::weight(&set, 1, &z, &medium));
    assert!(ws > 0.01 && wc > 0.01 && (ws + wc - 1.0).abs() < 1e-5, "{ws} + {wc}");
}

#[test]
fn mis_weights_survive_underflowing_densities() {
    // In a stiff medium (σ_t t in the thousands) the free-flight densities
    // underflow f32 and the linear proxies are 0/0 or ∞/∞; the weights must
    // still be the balance heuristic, computed here in f64 from the log
    // proxies, whose agreement with the linear ones is checked where both exist.
    let seed = 12;
    let mut rng = Rng::new(seed, 4);
    let moderate = Medium::new(Vec3::splat(0.4), Vec3::splat(0.1), Phase::Isotropic, None);
    let stiff = [
        Medium::new(Vec3::splat(800.0), Vec3::splat(200.0), Phase::Isotropic, None),
        Medium::new(
            Vec3::new(1.0, 300.0, 3000.0),
            Vec3::new(0.0, 50.0, 500.0),
            Phase::HenyeyGreenstein { g: 0.7 },
            None,
        ),
    ];
    let set = EstimatorSet::parse(
        "3-planes+spheres+cones+disks+cylinders+hyperboloids+toroids",
        Combine::Mis,
        0.1,
    )
    .unwrap();
    let mut off_average = 0;
    for trial in 0..300 {
        let z = random_view(&mut rng, 4);
        for k in &set.members {
            let (p, lp) = (k.proxy(&z, &moderate), k.ln_proxy(&z, &moderate));
            if p > 0.0 && p.is_finite() {
                assert!(
                    (p.ln() - lp).abs() <= 1e-4 * lp.abs().max(1.0),
                    "seed {seed}, trial {trial}: {} proxy {p} but ln proxy {lp}",
                    k.name()
                );
            }
        }
        for medium in &stiff {
            let lps: Vec<f64> = set.members.iter().map(|k| k.ln_proxy(&z, medium) as f64).collect();
            for (own, lp_own) in lps.iter().enumerate() {
                let want = 1.0 / lps.iter().map(|lp| (lp - lp_own).exp()).sum::<f64>();
                let got = mis::weight(&set, own, &z, medium) as f64;
                assert!(
                    (got - want).abs() < 1e-4,
                    "seed {seed}, trial {trial}: {} weight {got}, balance heuristic {want}",
                    set.members[own].name()
                );
                off_average += ((got - 1.0 / lps.len() as f64).abs() > 0.01) as u32;
            }
        }
    }
    assert!(
        off_average > 1000,
        "the stiff weights were mostly the plain average ({off_average})"
    );
}

#[test]
fn mis_weight_vanishes_where_a_plane_is_singular() {
    // A camera ray in the span of ω_1, ω_2 makes the (t_1, t_2)-plane
    // singular (J = 0); MIS hands the path to the other planes.
    let set = EstimatorSet::parse("3-planes", Combine::Mis, 0.1).unwrap();
    let medium = Medium::new(Vec3::splat(0.4), Vec3::splat(0.1), Phase::Isotropic, None);
    let mut z = PathView {
        n: 3,
        depth: 3,
        dirs: [Vec3::ZERO; mis::MAX_DEPTH + 1],
        lens: [0.0; mis::MAX_DEPTH + 1],
        x0: Vec3::ZERO,
        d: Vec3::ZERO,
        emitter: None,
    };
    z.dirs[1] = Vec3::X;
    z.dirs[2] = Vec3::Y;
    z.dirs[3] = Vec3::new(0.3, -0.2, 0.93).normalize();
    z.lens[1..4].copy_from_slice(&[0.5, 1.0, 2.0]);
    z.d = Vec3::new(0.6, 0.8, 0.0);
    let w12 = mis::weight(&set, 0, &z, &medium);
    assert!(w12.abs() < 1e-6, "(t1,t2) weight {w12} for a ray in its plane");
    let w_other = mis::weight(&set, 1, &z, &medium) + mis::weight(&set, 2, &z, &medium);
    assert!((w_other - 1.0).abs() < 1e-5);
}

#[test]
fn mis_weight_vanishes_where_a_surface_is_singular() {
    // A camera ray perpendicular to a surface's scaled normal (J = 0) gives
    // that surface no weight against a partner that is not singular there; a
    // random ray does. This checks that each proxy uses its own estimator's
    // Jacobian. The partner is a (t_1, t_2)-plane, except for disks: a disk
    // lies in the plane of ω_1 and ω_2, so it is singular on the same rays.
    use psurf_core::estimator::{cone, cylinder, disk, hyperboloid, sphere, toroid};
    let medium = Medium::new(Vec3::splat(0.4), Vec3::splat(0.1), Phase::Isotropic, None);
    let seed = 8;
    let mut rng = Rng::new(seed, 2);
    let mut carried = 0;
    let trials = 50;
    for trial in 0..trials {
        let mut z = random_view(&mut rng, 4);
        let (w, t1) = (z.dirs, z.lens[1]);
        let v = splat3::<f32>;
        // The toroid spinning at x_i and x_1.
        let toroid_at = |i: usize| {
            vec3(toroid::scaled_normal(
                v(w[i + 1]),
                v(z.pos(i)),
                v(w[2]),
                v(z.pos(1)),
                v(z.x0),
            ))
        };
        let normals = [
            ("spheres", "planes:1,2", vec3(sphere::scaled_normal(t1, v(w[1])))),
            (
                "cones",
                "planes:1,2",
                vec3(cone::scaled_normal(v(w[2]), w[2].dot(w[1]), v(w[1]), t1)),
            ),
            ("disks", "spheres", vec3(disk::scaled_normal(v(w[2]), v(w[1]), t1))),
            (
                "cylinders",
                "planes:1,2",
                vec3(cylinder::scaled_normal(v(w[2]), w[2].dot(w[1]), v(w[1]), t1)),
            ),
            (
                "hyperboloids",
                "planes:1,2",
                vec3(hyperboloid::scaled_normal(v(w[3]), v(z.pos(2)), v(z.x0), v(w[1]))),
            ),
            ("toroids", "planes:1,2", toroid_at(2)),
            ("toroids:1,3", "planes:1,2", toroid_at(3)),
        ];
        for (name, partner, n) in normals {
            let set = EstimatorSet::parse(&format!("{name}+{partner}"), Combine::Mis, 0.1).unwrap();
            z.d = n.cross(uniform_sphere(rng.uniform2())).normalize();
            let singular = mis::weight(&set, 0, &z, &medium);
            assert!(
                singular < 1e-4,
                "seed {seed}, trial {trial}: {name} keeps weight {singular} for a ray along its surface"
            );
            z.d = uniform_sphere(rng.uniform2());
            carried += (mis::weight(&set, 0, &z, &medium) > 1e-3) as u32;
        }
    }
    assert!(
        carried > trials * 7 / 2,
        "the surfaces carried only {carried} of {} random rays",
        trials * 7
    );
}

fn random_plane(rng: &mut Rng) -> PlanePrim {
    psurf_tests::random_plane(rng, 5.0, 3.0)
}

#[test]
fn photon_bvh_finds_every_crossing_exactly_once() {
    let seed = 77;
    let mut rng = Rng::new(seed, 1);
    for &count in &[1usize, 7, 500, 20_000] {
        let prims: Vec<PlanePrim> = (0..count).map(|_| random_plane(&mut rng)).collect();
        let bvh = PrimBvh::new(prims.clone(), psurf_core::estimator::Bounded::bounds, PHOTON_BUILD);
        assert_eq!(bvh.len(), count);
        let hot: Vec<_> = bvh.prims.iter().map(PlanePrim::hot).collect();
        let brute_hot: Vec<_> = prims.iter().map(PlanePrim::hot).collect();
        let mut total_hits = 0;
        for r in 0..300 {
            // Coherent, incoherent and axis-parallel rays, finite segments.
            let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 14.0 - 7.0;
            let d = match r % 3 {
                0 => uniform_sphere(rng.uniform2()),
                1 => [Vec3::X, Vec3::NEG_Y, Vec3::Z][(r / 3) % 3],
                _ => (Vec3::new(1.0, 1e-9, -1e-8) * if r % 2 == 0 { 1.0 } else { -1.0 }).normalize(),
            };
            let seg = Segment {
                ray: Ray::new(o, d),
                s_min: 0.5 * rng.uniform(),
                s_max: 2.0 + 10.0 * rng.uniform(),
                s_enter: 0.0,
            };
            // Brute force: crossings by the exact test over the original list,
            // identified by their hit distance (primitives are random, so distinct).
            let mut expected: Vec<f32> = brute_hot
                .iter()
                .filter_map(|h| plane::intersect(h, &seg.ray, seg.s_min, seg.s_max).map(|x| x.s))
                .collect();
            let mut found = Vec::new();
            bvh.for_each_candidate(&seg, |i| {
                if let Some(x) = plane::intersect(&hot[i], &seg.ray, seg.s_min, seg.s_max) {
                    found.push(x.s);
                }
            });
            expected.sort_by(f32::total_cmp);
            found.sort_by(f32::total_cmp);
            assert_eq!(
                found, expected,
                "seed {seed}, {count} planes, ray {r}: BVH crossings differ from brute force"
            );
            total_hits += found.len();
        }
        if count >= 500 {
            assert!(
                total_hits > 100,
                "too few crossings ({total_hits}) for the test to mean much"
            );
        }
    }
}

/// Rays for lane tests: random, axis-parallel, grazing a plane, with NaN or
/// infinite components, and empty or inverted intervals.
fn special_rays(rng: &mut Rng, planes: &[PlanePrim]) -> Vec<(Ray, f32, f32)> {
    let mut v = Vec::new();
    for i in 0..200 {
        let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 6.0;
        v.push((Ray::new(o, uniform_sphere(rng.uniform2())), 0.0, 20.0));
        let p = &planes[i % planes.len()];
        // Along the plane (grazing) from a point inside it.
        let inside = p.o + p.e_a * 0.5 + p.e_b * 0.5;
        let along = (p.e_a.normalize() + p.e_b.normalize() * 0.3).normalize();
        v.push((Ray::new(inside - along, along), 0.0, 5.0));
        v.push((Ray::new(o, [Vec3::X, Vec3::NEG_Y, Vec3::Z][i % 3]), 0.0, 20.0));
    }
    v.push((Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X), 0.0, 10.0));
    v.push((Ray::new(Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0)), 0.0, 10.0));
    v.push((Ray::new(Vec3::ZERO, Vec3::X), 3.0, 3.0));
    v.push((Ray::new(Vec3::ZERO, Vec3::X), 5.0, 1.0));
    v
}

/// Packet traversal visits, for each lane, exactly the leaves that the
/// single-ray traversal of that lane's segment visits, in the same order:
/// coherent packets (nearby origins and directions), incoherent ones, and
/// packets with infinite components, empty intervals and dead lanes, and
/// lanes with a NaN origin, direction or interval end (which both visit
/// nothing).
#[test]
fn packet_traversal_visits_the_leaves_of_single_ray_traversal() {
    use psurf_simd::packet::RayPacket8;
    let seed = 93;
    let mut rng = Rng::new(seed, 3);
    let prims: Vec<PlanePrim> = (0..3000).map(|_| random_plane(&mut rng)).collect();
    let bvh = PrimBvh::new(prims, psurf_core::estimator::Bounded::bounds, PHOTON_BUILD);
    let special = special_rays(&mut rng, &bvh.prims[..64]);
    let (mut nan_lanes, mut visits) = (0, 0usize);
    for k in 0..600 {
        let mut segs = [None; 8];
        let centre = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0 - 5.0;
        let aim = uniform_sphere(rng.uniform2());
        for (l, seg) in segs.iter_mut().enumerate() {
            let (ray, s_min, s_max) = match k % 3 {
                // Coherent: one origin, directions 0.01 apart.
                0 => {
                    let d = (aim + Vec3::new(l as f32 % 4.0, (l / 4) as f32, 0.0) * 0.01).normalize();
                    (Ray::new(centre, d), 0.0, 15.0)
                }
                // Incoherent: independent random rays.
                1 => {
                    let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 6.0;
                    (Ray::new(o, uniform_sphere(rng.uniform2())), 0.5 * rng.uniform(), 20.0)
                }
                // The special rays, and in one lane a NaN origin, direction
                // or interval end.
                _ if l == k % 8 => {
                    let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 6.0;
                    match k % 4 {
                        0 => (Ray::new(Vec3::new(o.x, f32::NAN, o.z), Vec3::Y), 0.0, 20.0),
                        1 => (Ray::new(o, Vec3::new(f32::NAN, 0.0, 1.0)), 0.0, 20.0),
                        2 => (Ray::new(o, uniform_sphere(rng.uniform2())), 0.0, f32::NAN),
                        _ => (Ray::new(o, uniform_sphere(rng.uniform2())), f32::NAN, 20.0),
                    }
                }
                _ => special[(k * 8 + l) % special.len()],
            };
            if (k + l) % 5 != 4 || l == k % 8 {
                *seg = Some(Segment {
                    ray,
                    s_min,
                    s_max,
                    s_enter: 0.0,
                });
            }
        }
        let pkt = RayPacket8::new(&segs);
        nan_lanes += segs.iter().flatten().filter(|s| s.has_nan()).count();
        let mut got: [Vec<(u32, u32)>; 8] = Default::default();
        bvh.for_each_leaf8(&pkt, |first, count, lanes| {
            for (l, g) in got.iter_mut().enumerate() {
                if lanes.contains(l) {
                    g.push((first, count));
                }
            }
        });
        for l in 0..8 {
            let mut want = Vec::new();
            if let Some(seg) = &segs[l] {
                bvh.for_each_leaf(seg, |first, count| want.push((first, count)));
            }
            visits += want.len();
            assert_eq!(
                got[l], want,
                "seed {seed}, packet {k}, lane {l}: packet and single-ray leaves differ"
            );
        }
    }
    assert!(nan_lanes >= 150, "too few lanes with a NaN ({nan_lanes})");
    assert!(visits > 10_000, "too few leaves visited ({visits})");
}

#[test]
fn plane8_lanes_match_scalar() {
    let seed = 91;
    let mut rng = Rng::new(seed, 2);
    let planes: Vec<PlanePrim> = (0..64).map(|_| random_plane(&mut rng)).collect();
    let rays = special_rays(&mut rng, &planes);
    let mut hits = 0;
    for chunk in planes.chunks(8).chain(std::iter::once(&planes[..5])) {
        let hot: Vec<_> = chunk.iter().map(PlanePrim::hot).collect();
        let blk = PlaneBlock::new(&hot);
        for (k, (ray, s0, s1)) in rays.iter().enumerate() {
            let h8 = intersect8(&blk, ray, *s0, *s1);
            for l in 0..8 {
                let scalar = hot.get(l).and_then(|h| plane::intersect(h, ray, *s0, *s1));
                let lane = h8.mask.contains(l);
                assert_eq!(
                    lane,
                    scalar.is_some(),
                    "seed {seed}, ray {k}, lane {l}: packet {lane} vs scalar {scalar:?}"
                );
                if let Some(x) = scalar {
                    hits += 1;
                    let y = h8.lane(l);
                    // Same operations in the same order, without FMA contraction: equal bits.
                    assert_eq!(
                        (x.u, x.v, x.s, x.det),
                        (y.u, y.v, y.s, y.det),
                        "seed {seed}, ray {k}, lane {l}"
                    );
                }
            }
            assert_eq!(h8.mask.bits() >> hot.len(), 0, "padding lanes must never hit");
        }
    }
    assert!(hits > 50, "too few hits ({hits}) for the test to mean much");
}

#[test]
fn plane_bvh_blocks_find_every_crossing_exactly_once() {
    let seed = 93;
    let mut rng = Rng::new(seed, 3);
    for &count in &[3usize, 100, 5000] {
        let prims: Vec<PlanePrim> = (0..count)
            .map(|k| {
                let mut p = random_plane(&mut rng);
                p.key.vertex = k as u32;
                p
            })
            .collect();
        let bvh = PlaneBvh::new(prims.clone());
        assert!(bvh.lanes() >= count && bvh.lanes().is_multiple_of(8));
        for r in 0..200 {
            let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 14.0 - 7.0;
            let seg = Segment {
                ray: Ray::new(o, uniform_sphere(rng.uniform2())),
                s_min: 0.0,
                s_max: 12.0,
                s_enter: 0.0,
            };
            let mut expected: Vec<u32> = prims
                .iter()
                .filter(|p| plane::intersect(&p.hot(), &seg.ray, seg.s_min, seg.s_max).is_some())
                .map(|p| p.key.vertex)
                .collect();
            let mut found = Vec::new();
            let mut tests = 0;
            bvh.for_each_hit(&seg, &mut tests, |p, _| found.push(p.key.vertex));
            expected.sort();
            found.sort();
            assert_eq!(found, expected, "seed {seed}, {count} planes, ray {r}");
        }
    }
}

#[test]
fn plane_singular_rays_never_give_non_finite_values() {
    // Rays in the span of the plane's two directions (J = 0), and ever closer
    // to it: either no hit, or a hit with 1/J bounded by 1/PLANE_MIN_SIN.
    let seed = 95;
    let mut rng = Rng::new(seed, 4);
    for trial in 0..2000 {
        let p = random_plane(&mut rng);
        let h = p.hot();
        let (wa, wb) = (p.e_a / p.len_a, p.e_b / p.len_b);
        let inside = p.o + p.e_a * rng.uniform() + p.e_b * rng.uniform();
        let along = (wa * (rng.uniform() - 0.5) + wb * (rng.uniform() - 0.5)).normalize();
        let normal = wa.cross(wb).normalize();
        for eps in [0.0f32, 1e-9, 1e-7, 1e-6, 1e-5, 1e-3] {
            let d = (along + normal * eps).normalize();
            let ray = Ray::new(inside - d * 2.0, d);
            if let Some(hit) = plane::intersect(&h, &ray, 0.0, 10.0) {
                let jac = hit.det.abs() / (p.len_a * p.len_b);
                assert!(
                    hit.u.is_finite() && hit.v.is_finite() && hit.s.is_finite(),
                    "seed {seed}, trial {trial}, eps {eps}: {hit:?}"
                );
                assert!(
                    jac >= 0.99 * plane::PLANE_MIN_SIN,
                    "seed {seed}, trial {trial}: J = {jac} below the documented threshold"
                );
            }
        }
    }
}

#[test]
fn occluders_match_scalar_occlusion() {
    use psurf_core::geometry::Shape;
    use psurf_core::scene::{Material, Primitive, SceneGeometry};
    use psurf_simd::occluders::Occluders;
    let seed = 97;
    let mut rng = Rng::new(seed, 5);
    let mut v = || Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - 2.0;
    for count in [1usize, 5, 13, 30, 40] {
        let prims: Vec<Primitive> = (0..count)
            .map(|k| Primitive {
                shape: match k % 3 {
                    0 => Shape::Quad {
                        corner: v(),
                        edge_u: v() * 0.5,
                        edge_v: v() * 0.5,
                    },
                    1 => Shape::Triangle { p: [v(), v(), v()] },
                    _ => Shape::Sphere {
                        center: v(),
                        radius: 0.2,
                    },
                },
                material: Material::Diffuse(Vec3::splat(0.5)),
            })
            .collect();
        let occ = Occluders::new(&prims);
        let mut blocked = 0;
        for r in 0..2000 {
            let o = v();
            let d = (v() + Vec3::new(0.0, 1e-3, 0.0)).normalize();
            let len = 0.1 + 3.0 * (r % 7) as f32 / 7.0;
            let ray = Ray::new(o, d);
            let a = prims[..].occluded(&ray, len);
            assert_eq!(occ.occluded(&ray, len), a, "seed {seed}, {count} occluders, ray {r}");
            blocked += a as u32;
        }
        if count >= 5 {
            assert!(blocked > 20, "{count} occluders: too few blocked rays ({blocked})");
        }
        // Packets of shadow rays with one direction (random and axis-parallel),
        // lane 5 left out of the mask: lane by lane the brute-force answer.
        let mut blocked = 0;
        for r in 0..300 {
            let d = match r % 4 {
                0 => Vec3::X,
                1 => Vec3::NEG_Z,
                _ => (v() + Vec3::new(0.0, 1e-3, 0.0)).normalize(),
            };
            let o: [Vec3; 8] = core::array::from_fn(|_| v());
            let len: [f32; 8] = core::array::from_fn(|l| 0.1 + 3.0 * ((r + l) % 7) as f32 / 7.0);
            let mask = !LaneSet::lane(5);
            let got = occ.occluded_shared(&o, d, &len, mask);
            for l in 0..8 {
                let want = mask.contains(l) && prims[..].occluded(&Ray::new(o[l], d), len[l]);
                assert_eq!(
                    got.contains(l),
                    want,
                    "seed {seed}, {count} occluders, packet {r}, lane {l}"
                );
                blocked += want as u32;
            }
        }
        if count >= 5 {
            assert!(
                blocked > 20,
                "{count} occluders: too few blocked packet lanes ({blocked})"
            );
        }
        // Packets of shadow rays with a direction per lane (random,
        // axis-parallel, rays that end at one shared point, as the
        // re-connections to a cone's apex do, and every 7th packet's lane 7
        // with a NaN direction component, its lane 6 of zero length), lane 2
        // left out of the mask.
        let mut blocked = 0;
        for r in 0..300 {
            let end = v();
            let mut o = [[0.0f32; 8]; 3];
            let mut d = [[0.0f32; 8]; 3];
            let mut len = [0.0f32; 8];
            let mut rays = [Ray::new(Vec3::ZERO, Vec3::X); 8];
            for l in 0..8 {
                let (ol, dl, ll) = match (r + l) % 4 {
                    _ if r % 7 == 0 && l == 7 => (v(), Vec3::new(f32::NAN, 0.6, 0.8), 1.0),
                    _ if r % 7 == 0 && l == 6 => (v(), Vec3::Y, 0.0),
                    0 => (
                        v(),
                        [Vec3::X, Vec3::NEG_Y, Vec3::Z][l % 3],
                        0.1 + 3.0 * (l % 7) as f32 / 7.0,
                    ),
                    1 => (
                        v(),
                        (v() + Vec3::new(0.0, 1e-3, 0.0)).normalize(),
                        0.1 + 3.0 * (l % 5) as f32 / 5.0,
                    ),
                    _ => {
                        let ol = v();
                        let x = end - ol;
                        (ol, x.normalize(), x.length())
                    }
                };
                for c in 0..3 {
                    o[c][l] = ol[c];
                    d[c][l] = dl[c];
                }
                len[l] = ll;
                rays[l] = Ray::new(ol, dl);
            }
            let mask = !LaneSet::lane(2);
            let got = occ.occluded_lanes(&o, &d, &len, mask);
            for l in 0..8 {
                let want = mask.contains(l) && prims[..].occluded(&rays[l], len[l]);
                assert_eq!(
                    got.contains(l),
                    want,
                    "seed {seed}, {count} occluders, per-lane packet {r}, lane {l}"
                );
                if mask.contains(l) {
                    assert_eq!(got.contains(l), occ.occluded(&rays[l], len[l]));
                }
                blocked += want as u32;
            }
        }
        if count >= 5 {
            assert!(
                blocked > 20,
                "{count} occluders: too few blocked per-lane packet lanes ({blocked})"
            );
        }
    }
}

/// Axis-aligned quads and triangles at dyadic coordinates, and axis rays
/// whose shadow segments end exactly on them (t = length), pass exactly
/// along a triangle's hypotenuse (u + v = 1) or a quad's edge (u = 0, v = 1),
/// or end one f32 value either side: here the tests compute exactly, so
/// every lane of every packet form must give the scalar answer at the
/// boundary itself, not only near it.
#[test]
fn occluders_match_scalar_occlusion_on_exact_boundaries() {
    use psurf_core::geometry::Shape;
    use psurf_core::scene::{Material, Primitive, SceneGeometry};
    use psurf_simd::occluders::Occluders;
    let material = Material::Diffuse(Vec3::splat(0.5));
    for count in [1usize, 12, 40] {
        // Unit squares and right triangles at heights z = 1 + k / 4, offset
        // by two units in x so that none shadows another.
        let prims: Vec<Primitive> = (0..count)
            .map(|k| {
                let (x, z) = (k as f32 * 2.0, 1.0 + (k % 4) as f32 * 0.25);
                let shape = if k % 2 == 0 {
                    Shape::Quad {
                        corner: Vec3::new(x, 0.0, z),
                        edge_u: Vec3::X,
                        edge_v: Vec3::Y,
                    }
                } else {
                    Shape::Triangle {
                        p: [Vec3::new(x, 0.0, z), Vec3::new(x + 1.0, 0.0, z), Vec3::new(x, 1.0, z)],
                    }
                };
                Primitive { shape, material }
            })
            .collect();
        let occ = Occluders::new(&prims);
        // Per primitive: rays up the z axis through its inside, its
        // hypotenuse or edge, and its corner, ending short of it, on it and
        // past it.
        let mut rays = Vec::new();
        for k in 0..count {
            let (x, z) = (k as f32 * 2.0, 1.0 + (k % 4) as f32 * 0.25);
            for (px, py) in [
                (0.25, 0.25),
                (0.5, 0.5),
                (0.0, 0.5),
                (0.0, 1.0),
                (1.0, 1.0),
                (0.75, 0.25),
            ] {
                for len in [z.next_down(), z, z.next_up(), 8.0] {
                    rays.push((Vec3::new(x + px, py, 0.0), Vec3::Z, len));
                }
            }
        }
        let (mut blocked, mut open) = (0, 0);
        for (r, chunk) in rays.chunks(8).enumerate() {
            let mut o = [[0.0f32; 8]; 3];
            let mut d = [[0.0f32; 8]; 3];
            let mut len = [0.0f32; 8];
            let mut want = LaneSet::NONE;
            for (l, &(ol, dl, ll)) in chunk.iter().enumerate() {
                for c in 0..3 {
                    o[c][l] = ol[c];
                    d[c][l] = dl[c];
                }
                len[l] = ll;
                let ray = Ray::new(ol, dl);
                let a = prims[..].occluded(&ray, ll);
                assert_eq!(occ.occluded(&ray, ll), a, "{count} occluders, ray {ol} length {ll}");
                if a {
                    want.insert(l);
                }
                (blocked, open) = (blocked + a as u32, open + !a as u32);
            }
            let mask = LaneSet::from_bits((1u32 << chunk.len()) - 1);
            assert_eq!(
                occ.occluded_lanes(&o, &d, &len, mask),
                want,
                "{count} occluders, packet {r}"
            );
            let ol: [Vec3; 8] = core::array::from_fn(|l| Vec3::new(o[0][l], o[1][l], o[2][l]));
            assert_eq!(
                occ.occluded_shared(&ol, Vec3::Z, &len, mask),
                want,
                "{count} occluders, shared-direction packet {r}"
            );
        }
        assert!(
            blocked > 0 && open > 0,
            "{count} occluders: {blocked} blocked, {open} open"
        );
    }
}

#[test]
fn plane_packet_lanes_match_scalar_and_dead_lanes_stay_dead() {
    use psurf_simd::packet::RayPacket8;
    use psurf_simd::plane_packets::intersect_packet;
    let seed = 99;
    let mut rng = Rng::new(seed, 6);
    let planes: Vec<PlanePrim> = (0..200).map(|_| random_plane(&mut rng)).collect();
    let rays = special_rays(&mut rng, &planes);
    let mut hits = 0;
    for (pi, p) in planes.iter().enumerate() {
        let h = p.hot();
        for (ci, chunk) in rays.chunks(8).enumerate() {
            // Every third lane dead.
            let mut segs = [None; 8];
            for (l, (ray, s0, s1)) in chunk.iter().enumerate() {
                if (l + ci) % 3 != 0 {
                    segs[l] = Some(Segment {
                        ray: *ray,
                        s_min: *s0,
                        s_max: *s1,
                        s_enter: 0.0,
                    });
                }
            }
            let pkt = RayPacket8::new(&segs);
            let got = intersect_packet(&h, &pkt);
            for l in 0..8 {
                let lane_hit = got.mask.contains(l);
                match &segs[l] {
                    None => assert!(!lane_hit, "seed {seed}: dead lane {l} reported a hit"),
                    Some(s) => {
                        let want = plane::intersect(&h, &s.ray, s.s_min, s.s_max);
                        assert_eq!(
                            lane_hit,
                            want.is_some(),
                            "seed {seed}, plane {pi}, chunk {ci}, lane {l}"
                        );
                        if let Some(x) = want {
                            hits += 1;
                            let y = got.lane(l);
                            assert_eq!((x.u, x.v, x.s, x.det), (y.u, y.v, y.s, y.det));
                        }
                    }
                }
            }
        }
    }
    assert!(hits > 100, "too few hits ({hits})");
}
