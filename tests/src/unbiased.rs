//! Unbiasedness checks of photon estimators against the path tracer
//! restricted to the same path lengths, shared by the estimator tests.

use crate::{PassStats, assert_regions_agree, photon_settings, render_passes_with};
use psurf::render::{RenderSettings, coverage};
use psurf::scene_file::{LoadedScene, builtin_text, load_str};
use psurf_core::estimator::Combine;
use psurf_core::pt::{PathClass, PtConfig};
use std::path::Path;

/// The most scattering vertices of the checked paths.
pub const MAX_BOUNCES: u32 = 6;

/// A built-in scene at a smaller resolution (e.g. `"[16, 16]"`), with
/// `edit` applied to its JSON text.
pub fn small_with(name: &str, res: &str, edit: impl Fn(String) -> String) -> LoadedScene {
    let text = edit(builtin_text(name).unwrap().replace("[256, 256]", res));
    load_str(name, &text, Path::new(".")).unwrap()
}

/// A built-in scene at a smaller resolution.
pub fn small(name: &str, res: &str) -> LoadedScene {
    small_with(name, res, |t| t)
}

/// relMSE of `mean` against the reference: mean over pixels and channels of
/// (x - r)² / (r² + 0.01).
pub fn rel_mse(mean: &[[f64; 3]], reference: &PassStats) -> f64 {
    let mut acc = 0.0;
    for (x, r) in mean.iter().zip(&reference.mean) {
        for c in 0..3 {
            acc += (x[c] - r[c]).powi(2) / (r[c] * r[c] + 0.01);
        }
    }
    acc / (3 * mean.len()) as f64
}

/// The mean relMSE against `reference` of the 2-pass means of the disjoint
/// pairs of passes (0, 1), (2, 3), …
pub fn pair_rel_mse(stats: &PassStats, reference: &PassStats) -> f64 {
    let pairs = stats.images.len() / 2;
    assert!(pairs > 0, "pair_rel_mse needs at least two passes");
    let mut acc = 0.0;
    for k in 0..pairs {
        let mean: Vec<[f64; 3]> = stats.images[2 * k]
            .pixels
            .iter()
            .zip(&stats.images[2 * k + 1].pixels)
            .map(|(a, b)| core::array::from_fn(|c| 0.5 * (a[c] as f64 + b[c] as f64)))
            .collect();
        acc += rel_mse(&mean, reference);
    }
    acc / pairs as f64
}

/// The path tracer restricted to the paths `settings`' estimators compute.
pub fn restricted_pt(scene: &LoadedScene, settings: &RenderSettings, spp: u32, passes: u32, seed: u64) -> PassStats {
    let mut pt = settings.pt;
    pt.filter = psurf::render::computed_paths(settings, &scene.scene);
    render_passes_with(scene, &RenderSettings::pt(pt, spp, 0), passes, seed)
}

/// What one unbiasedness check renders.
pub struct Setup {
    /// The scene.
    pub scene: LoadedScene,
    /// Photon paths per pass.
    pub photons: u32,
    /// Camera samples per pixel per pass.
    pub spp: u32,
    /// Independent passes.
    pub passes: u32,
    /// Samples per pixel per pass of the path-traced reference (256 passes).
    pub reference_spp: u32,
}

/// Each estimator of `estimators`, rendered with `--paths medium --only`,
/// agrees with the path tracer restricted to its coverage within 4 standard
/// errors on the image mean and each quadrant, and its relMSE against that
/// reference falls as passes accumulate.
pub fn check(label: &str, setup: &Setup, estimators: &[(&str, Combine)], seed: u64) {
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
        // the 2-pass error for 3-planes on fog-point). The 2-pass error is the
        // mean over all disjoint pairs of passes, not the first pair alone: a
        // rare large value (heavy-tailed estimators at g = 0.8) then weighs
        // on both sides alike instead of deciding the check.
        let e2 = pair_rel_mse(&stats, reference);
        let e_all = rel_mse(&stats.mean, reference);
        eprintln!(
            "{label} {est}: relMSE of 2 passes (mean over pairs) {e2:.3e}, of {} passes {e_all:.3e}",
            setup.passes
        );
        assert!(e_all < 0.75 * e2, "{label} {est}: relMSE did not fall: {e2} -> {e_all}");
    }
}
