//! The image is the same bit for bit whatever the thread count.

use psurf::render::{Image, Method, RenderSettings, render};
use psurf::scene_file::{LoadedScene, builtin_text, load_str};
use psurf_core::estimator::{Combine, EstimatorSet};
use psurf_core::pt::{PathClass, PtConfig};
use std::path::Path;

#[test]
fn image_is_identical_across_thread_counts() {
    for name in ["fog-room", "fog-spot"] {
        let text = builtin_text(name).unwrap().replace("[256, 256]", "[40, 30]");
        let scene = load_str(name, &text, Path::new(".")).unwrap();
        let img = |threads| {
            let s = RenderSettings {
                threads,
                ..RenderSettings::pt(PtConfig::new(PathClass::All, 16), 4, 9)
            };
            render(&scene, &s).unwrap().0
        };
        let (a, b, c) = (img(1), img(2), img(3));
        assert!(a.mean() > 0.0);
        assert_eq!(a, b, "{name}: 1 vs 2 threads");
        assert_eq!(a, c, "{name}: 1 vs 3 threads");
        // A different seed must change it (the comparison is not vacuous).
        let s = RenderSettings {
            threads: 2,
            ..RenderSettings::pt(PtConfig::default(), 4, 10)
        };
        assert_ne!(a, render(&scene, &s).unwrap().0, "{name}: seed has no effect");
    }
}

#[test]
fn packets_and_single_rays_give_the_same_image() {
    let text = small_builtin("fog-room");
    let scene = load_str("fog-room", &text, Path::new(".")).unwrap();
    let cases: [(&str, PathClass); 20] = [
        ("planes", PathClass::Medium),
        // Weighed in lanes with every kind at medium vertices: planes of
        // deeper segments, hyperboloids at x_3, toroids (zones and quartic)
        // among other kinds and as crossings of their own.
        ("3-planes+cones+cylinders", PathClass::Medium),
        ("cones+hyperboloids:3", PathClass::Medium),
        ("cones+toroids", PathClass::Medium),
        ("toroids:1,3+spheres+planes:2,3", PathClass::Medium),
        // Weighed in lanes (psurf_simd::spin_packets), with plane members and fractions.
        ("cones+cylinders+planes", PathClass::Medium),
        ("cones@0.5+cylinders", PathClass::Medium),
        ("spheres+cones+planes", PathClass::Medium),
        ("3-planes", PathClass::Medium),
        ("beams", PathClass::Medium),
        ("points", PathClass::Medium),
        ("spheres+disks+cylinders", PathClass::Medium),
        ("cones+hyperboloids", PathClass::Medium),
        ("toroids", PathClass::Medium),
        // The quartic (non-adjacent spins), solved lane by lane.
        ("toroids:1,3", PathClass::Medium),
        ("light-spheres+light-cones", PathClass::Single),
        ("ut-planes+uv-planes+ua-planes-cmis", PathClass::Single),
        ("ua-planes-smis+vt-planes", PathClass::Single),
        // Light planes weighed in lanes with the light spheres and cones.
        ("light-spheres+light-cones+ut-planes+ua-planes", PathClass::Single),
        ("surface-spheres+surface-cones+light-spheres", PathClass::All),
    ];
    for (est, class) in cases {
        let (a, b) = packet_and_scalar(&scene, est, class);
        assert!(a.mean() > 0.0);
        assert_eq!(a, b, "{est}: packet and scalar images differ");
    }
}

/// The path tracer's images with the camera rays' first hits traced in
/// 8-ray packets and ray by ray (`--no-simd`) are the same, in every path
/// class, at a quad light (with a partial tile at the right edge), point
/// and spot lights (equiangular sampling) and a sphere light (the flat
/// layout's spheres ray by ray), with and without roulette.
#[test]
fn path_tracer_packets_and_single_rays_give_the_same_image() {
    let mut scenes = vec![("fog-room", small_builtin("fog-room"))];
    for name in ["fog-point", "fog-spot"] {
        scenes.push((name, small_builtin(name)));
    }
    let sphere = fog_room_lit_by(r#"{"type": "sphere", "center": [0.3, 1.5, -0.2], "radius": 0.15, "radiance": 8}"#);
    scenes.push(("sphere light", sphere));
    for (name, text) in &scenes {
        let scene = load_str(name, text, Path::new(".")).unwrap();
        for class in [PathClass::All, PathClass::Medium, PathClass::Single] {
            for roulette in [true, false] {
                let img = |simd| {
                    let mut pt = PtConfig::new(class, 6);
                    pt.roulette = roulette;
                    let s = RenderSettings {
                        simd,
                        ..RenderSettings::pt(pt, 3, 11)
                    };
                    render(&scene, &s).unwrap().0
                };
                let (a, b) = (img(true), img(false));
                assert!(a.mean() > 0.0, "{name} {class:?}: black image");
                assert_eq!(
                    a, b,
                    "{name}, {class:?}, roulette {roulette}: packet and single-ray images differ"
                );
            }
        }
    }
}

/// The built-in scene `name` at 18×10 (tiles of 4×2 with partial tiles at
/// the right edge).
fn small_builtin(name: &str) -> String {
    let text = builtin_text(name).unwrap().replace("[256, 256]", "[18, 10]");
    assert!(text.contains("[18, 10]"), "{name}: the resolution was not replaced");
    text
}

/// `est`'s image of `scene` (300 photon paths, 2 passes of 4 spp, at most
/// 6 scattering vertices of `class`) rendered with packets and with single
/// rays.
fn packet_and_scalar(scene: &LoadedScene, est: &str, class: PathClass) -> (Image, Image) {
    let img = |simd| {
        let s = RenderSettings {
            method: Method::Photons {
                set: EstimatorSet::parse(est, Combine::Mis, 0.05).unwrap(),
                photons: 300,
                only: false,
            },
            simd,
            ..RenderSettings::pt(PtConfig::new(class, 6), 2, 4)
        };
        render(scene, &s).unwrap().0
    };
    (img(true), img(false))
}

/// The same in a chromatic medium with an HG phase function (the
/// per-channel survival and free-flight densities in lanes), and with more
/// surfaces in the medium than the brute-force occluders take (shadow-ray
/// packets through the BVH).
#[test]
fn packets_and_single_rays_agree_in_chromatic_fog_and_many_occluders() {
    let base = small_builtin("fog-room");
    let chromatic = base
        .replace("\"sigma_s\": 0.4", "\"sigma_s\": [0.25, 0.4, 0.7]")
        .replace("\"type\": \"isotropic\"", "\"type\": \"hg\", \"g\": 0.3");
    assert_ne!(chromatic, base, "the medium was not replaced");
    // 40 small floating quads: more than `occluders::BRUTE_FORCE_MAX` flat shapes.
    let quads: Vec<String> = (0..40)
        .map(|k| {
            let (x, y, z) = (-0.8 + 0.04 * k as f32, 0.3 + 0.035 * k as f32, -0.5 + 0.02 * (k % 7) as f32);
            format!(
                r#"{{"type": "quad", "corner": [{x}, {y}, {z}], "edge_u": [0.08, 0, 0], "edge_v": [0, 0.02, 0.08], "albedo": [0.5, 0.5, 0.5]}}"#
            )
        })
        .collect();
    let many = chromatic.replacen("\"surfaces\": [", &format!("\"surfaces\": [{},", quads.join(",")), 1);
    assert_ne!(many, chromatic, "the quads were not added");
    for (name, text) in [("chromatic", &chromatic), ("many occluders", &many)] {
        let scene = load_str("fog-room", text, Path::new(".")).unwrap();
        for est in [
            "cones+cylinders+planes",
            "spheres+disks+cylinders",
            "cones+hyperboloids",
            "cones+toroids:1,3",
            "3-planes",
            "beams",
            "points",
        ] {
            let (a, b) = packet_and_scalar(&scene, est, PathClass::Medium);
            assert!(a.mean() > 0.0);
            assert_eq!(a, b, "{name}, {est}: packet and scalar images differ");
        }
        // The quad-light planes: chromatic survival weights, HG phase and
        // shadow-ray packets to the light point.
        for est in [
            "ut-planes+uv-planes+ua-planes-cmis",
            "light-spheres+vt-planes+ua-planes-smis",
        ] {
            let (a, b) = packet_and_scalar(&scene, est, PathClass::Single);
            assert!(a.mean() > 0.0);
            assert_eq!(a, b, "{name}, {est}: packet and scalar images differ");
        }
    }
}

/// The medium-vertex kinds, packets against single rays, in fog-spot's fog
/// box seen from outside it: each lane's transmittance starts where its
/// camera ray enters the box (`RayPacket8::s_enter`), not at its origin.
#[test]
fn packets_and_single_rays_agree_in_a_fog_box_seen_from_outside() {
    let scene = load_str("fog-spot", &small_builtin("fog-spot"), Path::new(".")).unwrap();
    for est in [
        "cones+cylinders+planes",
        "spheres+disks",
        "cones+hyperboloids",
        "cones+toroids:1,3",
        "beams",
        "points",
    ] {
        let (a, b) = packet_and_scalar(&scene, est, PathClass::Medium);
        assert!(a.mean() > 0.0, "{est}: black image");
        assert_eq!(a, b, "{est}: packet and scalar images differ");
    }
}

/// fog-room (18×10) with its quad light replaced by `light` (JSON).
fn fog_room_lit_by(light: &str) -> String {
    psurf_tests::with_light(&small_builtin("fog-room"), light)
}

/// The uv-surfaces (moved sphere lights, and moved triangles of a mesh
/// light) and their MIS with the light spheres and cones, packets against
/// single rays, at a sphere light and at a mesh light in the fog.
#[test]
fn packets_and_single_rays_agree_at_sphere_and_mesh_lights() {
    let dir = psurf_tests::scratch("determinism");
    let obj = dir.join("lamp.obj");
    // The lower half of an octahedron: four triangles facing out and down.
    std::fs::write(
        &obj,
        "v 0.2 1.3 -0.2\nv 0.4 1.5 -0.2\nv 0.2 1.5 0\nv 0 1.5 -0.2\nv 0.2 1.5 -0.4\nf 1 2 3\nf 1 3 4\nf 1 4 5\nf 1 5 2\n",
    )
    .unwrap();
    let lights = [
        (
            "sphere light",
            r#"{"type": "sphere", "center": [0.3, 1.5, -0.2], "radius": 0.15, "radiance": 8}"#.to_string(),
        ),
        (
            "mesh light",
            format!(
                r#"{{"type": "mesh", "file": {:?}, "radiance": 8}}"#,
                obj.to_str().unwrap()
            ),
        ),
    ];
    for (name, light) in lights {
        let scene = load_str("fog-room", &fog_room_lit_by(&light), Path::new(".")).unwrap();
        for est in ["uv-surfaces", "uv-surfaces+light-spheres+light-cones"] {
            let (a, b) = packet_and_scalar(&scene, est, PathClass::Single);
            assert!(a.mean() > 0.0, "{name}, {est}: black image");
            assert_eq!(a, b, "{name}, {est}: packet and scalar images differ");
        }
    }
}

/// The light spheres and cones (and their MIS with medium estimators) at a
/// point light and at a spot light, packets against single rays: the lane
/// weights' emitter terms there come from lights without a normal.
#[test]
fn packets_and_single_rays_agree_at_point_and_spot_lights() {
    for name in ["fog-point", "fog-spot"] {
        let text = small_builtin(name);
        let scene = load_str(name, &text, Path::new(".")).unwrap();
        for (est, class) in [
            ("light-spheres+light-cones", PathClass::Single),
            ("light-spheres+light-cones+3-planes", PathClass::Medium),
        ] {
            let (a, b) = packet_and_scalar(&scene, est, class);
            assert!(a.mean() > 0.0, "{name}, {est}: black image");
            assert_eq!(a, b, "{name}, {est}: packet and scalar images differ");
        }
    }
}
