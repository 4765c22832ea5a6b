//! The path tracer's MIS between light sampling and phase/BSDF sampling,
//! checked against phase/BSDF sampling alone: for quad, sphere and mesh
//! lights, with a floor, in a chromatic HG medium and in every path class,
//! the two agree within 4 standard errors on the image mean and on each
//! quadrant's mean, and MIS has the lower standard error.
//!
//! Light sampling alone is not used as a reference: next to an area light
//! its contribution ~ 1/h² for vertices at height h above the light plane has
//! infinite variance, so pass-based standard errors understate its error
//! and its sample mean is usually low. Direction sampling alone has bounded
//! contributions (at most the throughput times the emitted radiance).

use psurf::scene_file::{LoadedScene, load_str};
use psurf_core::pt::{LightStrategy, PathClass, PtConfig};
use psurf_tests::render_passes;
use std::path::Path;

const CAMERA: &str = r#""camera": {"position": [0, 1, 3.2], "look_at": [0, 0.9, 0], "up": [0, 1, 0], "fov_deg": 55, "resolution": [16, 16]}"#;
const MEDIUM: &str = r#""medium": {"sigma_s": [0.5, 0.4, 0.3], "sigma_a": 0.1, "phase": {"type": "hg", "g": 0.4}, "bounds": {"min": [-2, 0, -2], "max": [2, 2.5, 2]}}"#;
const FLOOR: &str =
    r#""surfaces": [{"type": "quad", "corner": [-2, 0, -2], "edge_u": [0, 0, 4], "edge_v": [4, 0, 0], "albedo": 0.6}]"#;

fn check(name: &str, scene: &LoadedScene, seed: u64) {
    for class in [PathClass::Single, PathClass::Medium, PathClass::All] {
        let run = |strategy, s| {
            let pt = PtConfig {
                strategy,
                ..PtConfig::new(class, 4)
            };
            render_passes(scene, pt, 32, 32, s).regions()
        };
        let mis = run(LightStrategy::Mis, seed);
        let dir = run(LightStrategy::DirectionOnly, seed + 1000);
        assert!(mis[0].0 > 0.0, "{name}: black image");
        for (r, (a, b)) in mis.iter().zip(dir.iter()).enumerate() {
            let z = (a.0 - b.0) / (a.1 * a.1 + b.1 * b.1).sqrt();
            assert!(
                z.abs() < 4.0,
                "{name} {} (seeds {seed}, {}): region {r}: MIS {:.5} ± {:.5} vs direction sampling {:.5} ± {:.5}, z = {z:.2}",
                class.name(),
                seed + 1000,
                a.0,
                a.1,
                b.0,
                b.1
            );
        }
        assert!(
            mis[0].1 < dir[0].1,
            "{name} {}: MIS s.e. {} is not below direction sampling's {}",
            class.name(),
            mis[0].1,
            dir[0].1
        );
    }
}

fn scene_with(light: &str, dir: &Path) -> LoadedScene {
    let json = format!(r#"{{ {CAMERA}, {MEDIUM}, {FLOOR}, "lights": [{light}] }}"#);
    load_str("test-scene.json", &json, dir).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn mis_matches_direction_sampling_quad_light() {
    let light =
        r#"{"type": "quad", "corner": [-0.5, 1.9, -0.5], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "radiance": 4}"#;
    check("quad", &scene_with(light, Path::new(".")), 10);
}

#[test]
fn mis_matches_direction_sampling_sphere_light() {
    let light = r#"{"type": "sphere", "center": [0.3, 1.3, -0.2], "radius": 0.35, "radiance": 3}"#;
    check("sphere", &scene_with(light, Path::new(".")), 20);
}

#[test]
fn mis_matches_direction_sampling_mesh_light() {
    // An octahedron, counter-clockwise seen from outside, so it emits outward,
    // plus a triangle under the ceiling facing up (its emitting side is away
    // from everything, so it only blocks).
    let dir = psurf_tests::scratch("strategies");
    let obj = "v 0.4 1.2 0\nv -0.4 1.2 0\nv 0 1.6 0\nv 0 0.8 0\nv 0 1.2 0.4\nv 0 1.2 -0.4\n\
               f 1 3 5\nf 5 3 2\nf 2 3 6\nf 6 3 1\nf 5 4 1\nf 2 4 5\nf 6 4 2\nf 1 4 6\n\
               v -1 1.9 -1\nv 0 1.9 1\nv 1 1.9 -1\nf 7 8 9\n";
    std::fs::write(dir.join("lamp.obj"), obj).unwrap();
    let scene = scene_with(r#"{"type": "mesh", "file": "lamp.obj", "radiance": 3}"#, &dir);
    assert_eq!(scene.scene.primitives().len(), 1 + 9);
    check("mesh", &scene, 30);
}
