//! Photon beams and photon points are biased baselines: their bias (measured
//! per pixel against a long path-traced reference restricted to the same
//! paths) shrinks as the kernel radius shrinks.

use psurf::render::{Method, RenderSettings, coverage};
use psurf::scene_file::{LoadedScene, builtin_text, load_str};
use psurf_core::estimator::{Combine, EstimatorSet};
use psurf_core::pt::{PathClass, PathFilter, PtConfig};
use psurf_tests::{PassStats, render_passes_with};
use std::path::Path;

fn scene() -> LoadedScene {
    let text = builtin_text("fog-point").unwrap().replace("[256, 256]", "[16, 16]");
    load_str("fog-point", &text, Path::new(".")).unwrap()
}

/// Mean over pixels and channels of the squared bias (mean - ref)², less the
/// variance of both means, normalized by (ref² + 0.01): an unbiased estimate
/// of the relative squared bias.
fn squared_bias(est: &PassStats, reference: &PassStats) -> (f64, f64) {
    let mut acc = Vec::new();
    for i in 0..est.mean.len() {
        for c in 0..3 {
            let r = reference.mean[i][c];
            let b2 = (est.mean[i][c] - r).powi(2) - est.se[i][c].powi(2) - reference.se[i][c].powi(2);
            acc.push(b2 / (r * r + 0.01));
        }
    }
    psurf_tests::mean_se(&acc)
}

fn check(estimator: &str, radii: [f32; 2], seed: u64) {
    let scene = scene();
    let pt = PtConfig::new(PathClass::Medium, 4);
    let settings = |r| RenderSettings {
        method: Method::Photons {
            set: EstimatorSet::parse(estimator, Combine::Mis, r).unwrap(),
            photons: 4000,
            only: true,
        },
        spp: 2,
        ..RenderSettings::pt(pt, 2, 0)
    };
    let mut pt_ref = pt;
    pt_ref.filter = PathFilter {
        all_medium: coverage(&settings(radii[0])),
        surface_first: psurf_core::pt::LengthSet::EMPTY,
        other: false,
        surface_first_min: 0.0,
    };
    let reference = render_passes_with(&scene, &RenderSettings::pt(pt_ref, 256, 0), 128, seed + 1000);
    let b: Vec<(f64, f64)> = radii
        .iter()
        .map(|&r| {
            let s = render_passes_with(&scene, &settings(r), 48, seed);
            squared_bias(&s, &reference)
        })
        .collect();
    eprintln!(
        "{estimator}: relative squared bias at r = {}: {:.3e} ± {:.1e}; at r = {}: {:.3e} ± {:.1e}",
        radii[0], b[0].0, b[0].1, radii[1], b[1].0, b[1].1
    );
    assert!(
        b[0].0 > 4.0 * b[0].1,
        "{estimator} (seed {seed}): the bias at r = {} is not measurable: {:?}",
        radii[0],
        b[0]
    );
    assert!(
        b[1].0 < 0.5 * b[0].0,
        "{estimator} (seed {seed}): bias did not shrink with the radius: {b:?}"
    );
}

#[test]
fn beam_bias_shrinks_with_radius() {
    check("beams", [0.3, 0.05], 3);
}

#[test]
fn point_bias_shrinks_with_radius() {
    check("points", [0.4, 0.1], 4);
}
