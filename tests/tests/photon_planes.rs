//! Photon planes against the path tracer on the same path class: every
//! unbiased plane estimator (`planes:1,2`, `planes:1,3`, `planes:2,3`,
//! `3-planes` with MIS and with averaging), rendered with `--paths medium
//! --only` on fog-room and fog-point, agrees with the path tracer restricted
//! to the all-medium path lengths the estimator computes, within 4 standard
//! errors (from independent passes) on the image mean and on each quadrant;
//! and its per-pixel relMSE against a long path-traced reference falls as
//! passes accumulate.

use psurf::render::{RenderSettings, coverage};
use psurf::scene_file::{LoadedScene, builtin_text, load_str};
use psurf_core::estimator::Combine;
use psurf_core::pt::{PathClass, PathFilter, PtConfig};
use psurf_tests::{PassStats, assert_regions_agree, photon_settings, render_passes_with};
use std::path::Path;

const MAX_BOUNCES: u32 = 6;

fn small(name: &str, res: &str) -> LoadedScene {
    let text = builtin_text(name).unwrap().replace("[256, 256]", res);
    load_str(name, &text, Path::new(".")).unwrap()
}

/// relMSE of `mean` against the reference: mean over pixels and channels of
/// (x - r)² / (r² + 0.01).
fn rel_mse(mean: &[[f64; 3]], reference: &PassStats) -> f64 {
    let mut acc = 0.0;
    for (x, r) in mean.iter().zip(&reference.mean) {
        for c in 0..3 {
            acc += (x[c] - r[c]).powi(2) / (r[c] * r[c] + 0.01);
        }
    }
    acc / (3 * mean.len()) as f64
}

/// The per-pixel mean of the first `n` passes.
fn prefix_mean(stats: &PassStats, n: usize) -> Vec<[f64; 3]> {
    let mut out = vec![[0.0; 3]; stats.mean.len()];
    for im in &stats.images[..n] {
        for (o, p) in out.iter_mut().zip(&im.pixels) {
            for c in 0..3 {
                o[c] += p[c] as f64 / n as f64;
            }
        }
    }
    out
}

/// The path tracer restricted to the paths `settings`' estimators compute.
fn restricted_pt(scene: &LoadedScene, settings: &RenderSettings, spp: u32, passes: u32, seed: u64) -> PassStats {
    let mut pt = settings.pt;
    pt.filter = PathFilter {
        all_medium: coverage(settings),
        other: false,
    };
    render_passes_with(scene, &RenderSettings::pt(pt, spp, 0), passes, seed)
}

struct Setup {
    scene: LoadedScene,
    photons: u32,
    spp: u32,
    passes: u32,
    /// Samples per pixel per pass of the path-traced reference (256 passes).
    reference_spp: u32,
}

fn check(label: &str, setup: &Setup, estimators: &[(&str, Combine)], seed: u64) {
    let pt_cfg = PtConfig::new(PathClass::Medium, MAX_BOUNCES);
    let mut reference_cache: Vec<(psurf_core::pt::LengthSet, PassStats)> = Vec::new();
    for (k, (est, combine)) in estimators.iter().enumerate() {
        let settings = photon_settings(pt_cfg, est, *combine, setup.photons, setup.spp);
        let cov = coverage(&settings);
        if !reference_cache.iter().any(|(c, _)| *c == cov) {
            let r = restricted_pt(
                &setup.scene,
                &settings,
                setup.reference_spp,
                256,
                seed + 7000 + k as u64,
            );
            reference_cache.push((cov, r));
        }
        let reference = &reference_cache.iter().find(|(c, _)| *c == cov).unwrap().1;
        let s = seed + 100 * k as u64;
        let stats = render_passes_with(&setup.scene, &settings, setup.passes, s);
        assert_regions_agree(
            &stats,
            reference,
            &format!("{label} {est} {combine:?} (seed {s}) vs restricted pt"),
        );
        // Convergence: with 16x the passes, the error to the reference must
        // fall clearly (the reference's own noise sets a floor: about half of
        // the 2-pass error for 3-planes on fog-point).
        let e2 = rel_mse(&prefix_mean(&stats, 2), reference);
        let e_all = rel_mse(&stats.mean, reference);
        eprintln!(
            "{label} {est}: relMSE after 2 passes {e2:.3e}, after {} passes {e_all:.3e}",
            setup.passes
        );
        assert!(e_all < 0.75 * e2, "{label} {est}: relMSE did not fall: {e2} -> {e_all}");
    }
}

const ALL: [(&str, Combine); 5] = [
    ("planes:1,2", Combine::Mis),
    ("planes:1,3", Combine::Mis),
    ("planes:2,3", Combine::Mis),
    ("3-planes", Combine::Mis),
    ("3-planes", Combine::Avg),
];

#[test]
fn planes_match_path_tracer_fog_room() {
    let setup = Setup {
        scene: small("fog-room", "[16, 16]"),
        photons: 1500,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    };
    check("fog-room", &setup, &ALL, 11);
}

#[test]
fn planes_match_path_tracer_fog_point() {
    let setup = Setup {
        scene: small("fog-point", "[16, 16]"),
        photons: 500,
        spp: 2,
        passes: 32,
        // The point light is in view: the path tracer's next-event estimate
        // near it is heavy-tailed, so its reference needs more samples.
        reference_spp: 256,
    };
    check("fog-point", &setup, &ALL, 23);
}
