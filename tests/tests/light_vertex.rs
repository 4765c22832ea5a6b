//! The light-vertex estimators at area lights: `light-spheres`,
//! `light-cones` and their MIS combination (and at the sphere light
//! `uv-surfaces`, alone and with both) on `fog-room` (a quad light under
//! the ceiling, inside the medium) and on a room lit by a sphere light,
//! isotropic and with HG g = 0.8, against the path tracer restricted to single
//! scattering (`--paths medium --only`: these estimators compute exactly the
//! paths of one scattering vertex) within 4 standard errors on the image
//! mean and each quadrant. Point and spot lights are checked against an
//! exact quadrature in `single_scattering.rs`.

use psurf_core::estimator::Combine;
use psurf_tests::unbiased::{Setup, check, small, small_with};
use psurf_tests::with_light;

const SETS: [(&str, Combine); 4] = [
    ("light-spheres", Combine::Mis),
    ("light-cones", Combine::Mis),
    ("light-spheres+light-cones", Combine::Mis),
    ("light-spheres+light-cones", Combine::Avg),
];

#[test]
fn light_vertex_estimators_at_a_quad_light() {
    let setup = Setup {
        scene: small("fog-room", "[16, 16]"),
        photons: 300,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    };
    check("fog-room", &setup, &SETS, 61);
}

#[test]
fn light_vertex_estimators_at_a_quad_light_forward_scattering() {
    let setup = Setup {
        scene: small_with("fog-room", "[16, 16]", |t| {
            t.replace(r#""type": "isotropic""#, r#""type": "hg", "g": 0.8"#)
        }),
        photons: 300,
        spp: 2,
        passes: 128,
        reference_spp: 64,
    };
    check("fog-room g=0.8", &setup, &SETS, 67);
}

#[test]
fn light_vertex_estimators_at_a_sphere_light() {
    // fog-room with its quad light replaced by a sphere light in the fog.
    let setup = Setup {
        scene: small_with("fog-room", "[16, 16]", |t| {
            with_light(
                &t,
                r#"{"type": "sphere", "center": [0.3, 1.5, -0.2], "radius": 0.15, "radiance": 8}"#,
            )
        }),
        photons: 300,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    };
    let sets = [
        SETS[0],
        SETS[1],
        SETS[2],
        SETS[3],
        ("uv-surfaces", Combine::Mis),
        ("uv-surfaces+light-spheres+light-cones", Combine::Mis),
        ("uv-surfaces+light-spheres+light-cones", Combine::Avg),
    ];
    check("sphere light", &setup, &sets, 71);
}

/// fog-room lit by a mesh light in the fog: the lower half of an
/// octahedron (four triangles facing out and down), so the photons' recorded
/// triangles have four normals. The light-vertex estimators, `uv-surfaces`
/// (per triangle) and their combinations against the restricted path tracer.
#[test]
fn light_vertex_estimators_at_a_mesh_light() {
    let dir = psurf_tests::scratch("mesh-light");
    let obj = dir.join("lamp.obj");
    let (cx, cy, cz, r) = (0.2, 1.5, -0.2, 0.2);
    std::fs::write(
        &obj,
        format!(
            "v {cx} {} {cz}\nv {} {cy} {cz}\nv {cx} {cy} {}\nv {} {cy} {cz}\nv {cx} {cy} {}\nf 1 2 3\nf 1 3 4\nf 1 4 5\nf 1 5 2\n",
            cy - r,
            cx + r,
            cz + r,
            cx - r,
            cz - r
        ),
    )
    .unwrap();
    let setup = Setup {
        scene: small_with("fog-room", "[16, 16]", |t| {
            with_light(
                &t,
                &format!(
                    r#"{{"type": "mesh", "file": {:?}, "radiance": 8}}"#,
                    obj.to_str().unwrap()
                ),
            )
        }),
        photons: 300,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    };
    let sets = [
        ("light-spheres", Combine::Mis),
        ("light-cones", Combine::Mis),
        ("uv-surfaces", Combine::Mis),
        ("uv-surfaces+light-spheres+light-cones", Combine::Mis),
    ];
    check("mesh light", &setup, &sets, 73);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Photon spheres and cones at the photons' first diffuse bounce off a
/// surface (`surface-spheres`, `surface-cones`, their MIS and average) on
/// fog-room `--paths all` (walls, floor and ceiling inside the medium box),
/// against the path tracer restricted to the same paths: a medium vertex
/// seen from the camera, then a surface, then only medium vertices to the
/// light (and with light spheres, single scattering too). Within 4
/// standard errors on the image mean and each quadrant.
#[test]
fn surface_vertex_estimators_match_the_path_tracer() {
    use psurf_core::pt::{PathClass, PtConfig};
    use psurf_tests::unbiased::restricted_pt;
    use psurf_tests::{assert_regions_agree, photon_settings, render_passes_with};
    let scene = small("fog-room", "[16, 16]");
    let pt = PtConfig::new(PathClass::All, 4);
    let reference = {
        let s = photon_settings(pt, "surface-spheres", Combine::Mis, 300, 2);
        assert!(psurf::render::coverage(&s).is_empty());
        assert!(!psurf::render::surface_coverage(&s).is_empty());
        restricted_pt(&scene, &s, 64, 256, 79)
    };
    for (k, (spec, combine)) in [
        ("surface-spheres", Combine::Mis),
        ("surface-cones", Combine::Mis),
        ("surface-spheres+surface-cones", Combine::Mis),
        ("surface-spheres+surface-cones", Combine::Avg),
        ("surface-spheres+surface-cones+light-spheres", Combine::Mis),
    ]
    .iter()
    .enumerate()
    {
        let seed = 800 + 100 * k as u64;
        let settings = photon_settings(pt, spec, *combine, 300, 2);
        let stats = render_passes_with(&scene, &settings, 32, seed);
        // With light spheres the set also computes single scattering (paths
        // of another shape, so MIS leaves the two classes apart): its
        // reference is restricted to both.
        let with_single;
        let reference = if spec.contains("light-spheres") {
            with_single = restricted_pt(&scene, &settings, 64, 256, 83);
            &with_single
        } else {
            &reference
        };
        assert_regions_agree(
            &stats,
            reference,
            &format!("{spec} {combine:?} (seed {seed}) vs restricted pt"),
        );
    }
    // The estimators plus the path tracer's complement are the whole `all`
    // class: the path tracer leaves out exactly the paths through a surface
    // bounce that the estimators compute.
    // (64 passes of 8 spp: the path tracer's part holds the directly lit
    // surfaces, heavy-tailed at a few samples, so that 32 passes of 2 spp
    // underestimate its standard error.)
    let mut settings = photon_settings(pt, "surface-spheres+surface-cones", Combine::Mis, 300, 8);
    if let psurf::render::Method::Photons { only, .. } = &mut settings.method {
        *only = false;
    }
    let both = render_passes_with(&scene, &settings, 64, 1300);
    let full = psurf_tests::render_passes(&scene, pt, 64, 128, 1400);
    assert_regions_agree(&both, &full, "surface-spheres+surface-cones + pt complement vs pt");
}

/// The surface-vertex estimators compute no crossing nearer a photon's
/// bounce than `surface_first_min` (where both their proxies vanish and a
/// crossing weighs about 1 / t*): on fog-room's photon paths every surface
/// cone carries that bound and rejects a point on itself just inside it
/// and accepts one just outside, and no surface sphere is smaller.
#[test]
fn surface_vertex_estimators_stop_short_of_the_bounce() {
    use psurf_core::estimator::mis::Spinning;
    use psurf_core::estimator::{EstimatorSet, build_primitives, surface_first_min};
    use psurf_core::lanes::Lane;
    use psurf_core::photon::{PhotonConfig, PhotonPaths, trace_path_with};
    use psurf_core::pt::LengthSet;
    use psurf_core::rng::Rng;
    let scene = small("fog-room", "[16, 16]");
    let s = &scene.scene;
    let medium = s.medium.as_ref().unwrap();
    let near = surface_first_min(medium);
    // 2% of the 2-unit box (fog-room's mean free path is 2 too).
    assert!((near - 0.04).abs() < 1e-6, "surface_first_min {near}");
    let set = EstimatorSet::parse("surface-spheres+surface-cones", Combine::Mis, 0.1).unwrap();
    let cfg = PhotonConfig {
        max_vertices: 4,
        virtual_depth: set.virtual_depth(),
        surface_bounces: true,
    };
    let mut paths = PhotonPaths::new();
    let (mut buf, mut bounce, mut rays) = (Vec::new(), None, 0u64);
    for p in 0..4000u64 {
        let mut rng = Rng::new(91, p);
        trace_path_with(s, &*scene.setup().bvh, &cfg, &mut rng, &mut buf, &mut bounce, &mut rays);
        paths.push_path_with(&buf, bounce);
    }
    let prims = build_primitives(&set, &paths, &s.lights, medium, LengthSet::range(2, 4));
    assert!(prims.light_cones.len() > 100 && prims.light_spheres.len() > 100);
    assert!(prims.light_spheres.iter().all(|p| p.radius >= near));
    let mut checked = 0;
    for c in &prims.light_cones {
        assert_eq!(c.near, near);
        // A point of the cone at distance t from the apex, seen along a ray
        // across the cone's surface (perpendicular to the generator).
        let u = c.axis.any_orthonormal_vector();
        let sin = (1.0 - c.mu * c.mu).max(0.0).sqrt();
        let g = c.axis * c.mu + u * sin;
        if sin < 0.2 || c.len < 2.0 * near {
            continue;
        }
        let normal = (c.axis - g * c.mu).normalize();
        for (t, want) in [(0.5 * near, false), (1.5 * near, true)] {
            let y = c.apex + g * t;
            let o = y - normal * 0.5;
            let x = c.crossing::<f32>([o.x, o.y, o.z], [normal.x, normal.y, normal.z], 0.5);
            assert_eq!(<f32 as Lane>::any(x.ok), want, "t = {t}, near = {near}, cone {c:?}");
        }
        checked += 1;
    }
    assert!(checked > 50, "{checked} cones checked");
}

/// The path tracer's `surface_first_min` moves the surface-first paths whose
/// bounce lies nearer their first medium vertex among the other paths, and
/// nothing else: with the same seed, the surface-first part and the rest
/// add up to the unfiltered render sample by sample, whatever the bound
/// (the filter draws the same random numbers), the surface-first part
/// shrinks as the bound grows, and an unbounded one leaves it nothing.
#[test]
fn surface_first_min_moves_near_bounces_to_the_other_paths() {
    use psurf_core::pt::{LengthSet, PathClass, PathFilter, PtConfig};
    use psurf_tests::render_passes;
    let scene = small("fog-room", "[8, 8]");
    let pt = PtConfig::new(PathClass::All, 4);
    let with = |filter| {
        render_passes(&scene, PtConfig { filter, ..pt }, 16, 1, 61)
            .images
            .remove(0)
    };
    let sum = |im: &psurf::render::Image| im.pixels.iter().flatten().map(|&v| v as f64).sum::<f64>();
    let full = with(PathFilter::ALL);
    let mut last = f64::INFINITY;
    for min in [0.0, 0.1, 0.4, f32::INFINITY] {
        let first = with(PathFilter {
            all_medium: LengthSet::EMPTY,
            surface_first: LengthSet::ALL,
            other: false,
            surface_first_min: min,
        });
        let rest = with(PathFilter {
            all_medium: LengthSet::ALL,
            surface_first: LengthSet::EMPTY,
            other: true,
            surface_first_min: min,
        });
        for ((a, b), f) in first.pixels.iter().zip(&rest.pixels).zip(&full.pixels) {
            for c in 0..3 {
                let want = f[c] as f64;
                assert!(
                    (a[c] as f64 + b[c] as f64 - want).abs() <= 1e-5 * want.abs().max(1e-3),
                    "min {min}: {} + {} against {want} (seed 61)",
                    a[c],
                    b[c]
                );
            }
        }
        let s = sum(&first);
        assert!(
            s < last,
            "min {min}: surface-first part {s}, {last} at the smaller bound"
        );
        if min.is_infinite() {
            assert_eq!(s, 0.0);
        }
        last = s;
    }
}
