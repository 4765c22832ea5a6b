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
use psurf_tests::{assert_regions_agree, render_passes};
use std::path::Path;

const CAMERA: &str = r#""camera": {"position": [0, 1, 3.2], "look_at": [0, 0.9, 0], "up": [0, 1, 0], "fov_deg": 55, "resolution": [16, 16]}"#;
const MEDIUM: &str = r#""medium": {"sigma_s": [0.5, 0.4, 0.3], "sigma_a": 0.1, "phase": {"type": "hg", "g": 0.4}, "bounds": {"min": [-2, 0, -2], "max": [2, 2.5, 2]}}"#;
const FLOOR: &str =
    r#""surfaces": [{"type": "quad", "corner": [-2, 0, -2], "edge_u": [0, 0, 4], "edge_v": [4, 0, 0], "albedo": 0.6}]"#;

fn scene_with(lights: &str) -> LoadedScene {
    let json = format!(r#"{{ {CAMERA}, {MEDIUM}, {FLOOR}, "lights": [{lights}] }}"#);
    load_str("test-scene.json", &json, Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

/// Renders `scene` in every path class at `bounces` with `variant(pt,
/// true)` and `variant(pt, false)` and asserts that the two agree on the
/// image and its quadrants; returns, per class, the two image means'
/// standard errors.
fn agree(
    name: &str,
    scene: &LoadedScene,
    seed: u64,
    bounces: u32,
    variant: impl Fn(PtConfig, bool) -> PtConfig,
) -> Vec<(PathClass, f64, f64)> {
    [PathClass::Single, PathClass::Medium, PathClass::All]
        .into_iter()
        .map(|class| {
            let pt = PtConfig::new(class, bounces);
            let on = render_passes(scene, variant(pt, true), 32, 32, seed);
            let off = render_passes(scene, variant(pt, false), 32, 32, seed + 1000);
            let what = format!(
                "{name} {} (seeds {seed}, {}): on against off",
                class.name(),
                seed + 1000
            );
            assert_regions_agree(&on, &off, &what);
            (class, on.image_mean().1, off.image_mean().1)
        })
        .collect()
}

fn check_roulette(name: &str, scene: &LoadedScene, seed: u64) {
    agree(name, scene, seed, 8, |pt, roulette| PtConfig { roulette, ..pt });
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
    for (class, se_eq, se_ff) in agree(name, scene, seed, 4, |pt, equiangular| PtConfig { equiangular, ..pt }) {
        eprintln!(
            "{name} {}: s.e. equiangular {se_eq:.3e}, free flight {se_ff:.3e}",
            class.name()
        );
        if class == PathClass::Single {
            assert!(
                se_eq < se_ff,
                "{name} single: equiangular s.e. {se_eq} is not below free flight's {se_ff}"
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
