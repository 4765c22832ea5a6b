//! The path tracer's sampling options, each against the path tracer
//! without it.
//!
//! Equiangular sampling at point and spot lights
//! (MIS-combined with free flight), checked against free-flight sampling
//! alone: with a point light, a spot light, and a spot light beside a quad
//! light (where the light picked for the equiangular sample may be one it
//! cannot aim at), in a chromatic HG medium over a floor, in every path
//! class, the two agree within 4 standard errors on the image mean and on
//! each quadrant's mean. Single scattering, where the light's 1/r² peak is
//! the whole integrand, must have a lower standard error with equiangular
//! sampling. The analytic single-scattering references are in
//! `single_scattering.rs`; here the point is the MIS weights on longer
//! paths and at surface vertices.
//!
//! Russian roulette: with a quad light and with a spot light, in every
//! path class at 8 bounces, the image and quadrant means agree with the
//! path tracer without it within 4 standard errors.

use psurf::scene_file::{LoadedScene, load_str};
use psurf_core::pt::{PathClass, PtConfig};
use psurf_tests::render_passes;
use std::path::Path;

const CAMERA: &str = r#""camera": {"position": [0, 1, 3.2], "look_at": [0, 0.9, 0], "up": [0, 1, 0], "fov_deg": 55, "resolution": [16, 16]}"#;
const MEDIUM: &str = r#""medium": {"sigma_s": [0.5, 0.4, 0.3], "sigma_a": 0.1, "phase": {"type": "hg", "g": 0.4}, "bounds": {"min": [-2, 0, -2], "max": [2, 2.5, 2]}}"#;
const FLOOR: &str =
    r#""surfaces": [{"type": "quad", "corner": [-2, 0, -2], "edge_u": [0, 0, 4], "edge_v": [4, 0, 0], "albedo": 0.6}]"#;

fn scene_with(lights: &str) -> LoadedScene {
    let json = format!(r#"{{ {CAMERA}, {MEDIUM}, {FLOOR}, "lights": [{lights}] }}"#);
    load_str("test-scene.json", &json, Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn check_roulette(name: &str, scene: &LoadedScene, seed: u64) {
    for class in [PathClass::Single, PathClass::Medium, PathClass::All] {
        let run = |roulette, s| {
            let pt = PtConfig {
                roulette,
                ..PtConfig::new(class, 8)
            };
            render_passes(scene, pt, 32, 32, s).regions()
        };
        let rr = run(true, seed);
        let plain = run(false, seed + 1000);
        assert!(rr[0].0 > 0.0, "{name}: black image");
        for (r, (a, b)) in rr.iter().zip(plain.iter()).enumerate() {
            let z = (a.0 - b.0) / (a.1 * a.1 + b.1 * b.1).sqrt();
            assert!(
                z.abs() < 4.0,
                "{name} {} (seeds {seed}, {}): region {r}: roulette {:.5} ± {:.5} vs none {:.5} ± {:.5}, z = {z:.2}",
                class.name(),
                seed + 1000,
                a.0,
                a.1,
                b.0,
                b.1
            );
        }
    }
}

#[test]
fn roulette_matches_no_roulette_quad_light() {
    check_roulette("quad", &scene_with(QUAD), 70);
}

#[test]
fn roulette_matches_no_roulette_spot_light() {
    check_roulette("spot", &scene_with(SPOT), 80);
}

fn check(name: &str, scene: &LoadedScene, seed: u64) {
    for class in [PathClass::Single, PathClass::Medium, PathClass::All] {
        let run = |equiangular, s| {
            let pt = PtConfig {
                equiangular,
                ..PtConfig::new(class, 4)
            };
            render_passes(scene, pt, 32, 32, s).regions()
        };
        let eq = run(true, seed);
        let ff = run(false, seed + 1000);
        assert!(eq[0].0 > 0.0, "{name}: black image");
        for (r, (a, b)) in eq.iter().zip(ff.iter()).enumerate() {
            let z = (a.0 - b.0) / (a.1 * a.1 + b.1 * b.1).sqrt();
            assert!(
                z.abs() < 4.0,
                "{name} {} (seeds {seed}, {}): region {r}: equiangular {:.5} ± {:.5} vs free flight {:.5} ± {:.5}, z = {z:.2}",
                class.name(),
                seed + 1000,
                a.0,
                a.1,
                b.0,
                b.1
            );
        }
        eprintln!(
            "{name} {}: s.e. equiangular {:.3e}, free flight {:.3e}",
            class.name(),
            eq[0].1,
            ff[0].1
        );
        if class == PathClass::Single {
            assert!(
                eq[0].1 < ff[0].1,
                "{name} single: equiangular s.e. {} is not below free flight's {}",
                eq[0].1,
                ff[0].1
            );
        }
    }
}

/// Out of the view (above its top edge), close to the rays through the
/// top of the image.
const POINT: &str = r#"{"type": "point", "position": [0.2, 2.2, 1.2], "intensity": 3}"#;
const SPOT: &str =
    r#"{"type": "spot", "position": [0.2, 2.2, 1.2], "direction": [0, -1, -0.4], "intensity": 6, "cone_deg": 30}"#;
const QUAD: &str =
    r#"{"type": "quad", "corner": [-0.5, 2.4, -0.5], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "radiance": 2}"#;

#[test]
fn equiangular_matches_free_flight_point_light() {
    check("point", &scene_with(POINT), 40);
}

#[test]
fn equiangular_matches_free_flight_spot_light() {
    check("spot", &scene_with(SPOT), 50);
}

#[test]
fn equiangular_matches_free_flight_spot_and_quad_lights() {
    check("spot+quad", &scene_with(&format!("{SPOT}, {QUAD}")), 60);
}
