//! Renders whose photon estimators and path-traced complement take their
//! own sample counts per pass, and renders whose pass sizes a time budget
//! chose from its pilot, converge to the path tracer.

use psurf::render::{Budget, Method, Passes, RenderSettings, render};
use psurf_core::estimator::Combine;
use psurf_core::pt::{PathClass, PtConfig};
use psurf_tests::unbiased::small;
use psurf_tests::{assert_regions_agree, photon_settings, render_passes, render_passes_with, stats_of};
use std::time::Duration;

/// `3-planes` with its complement, `medium` paths of up to 6 vertices on a
/// 16x16 fog room: the complement is single scattering, whose paths now
/// end at their second vertex.
fn split_settings(spp: u32, spp_pt: u32) -> RenderSettings {
    let pt = PtConfig::new(PathClass::Medium, 6);
    let mut s = photon_settings(pt, "3-planes", Combine::Mis, 100, spp);
    if let Method::Photons { only, .. } = &mut s.method {
        *only = false;
    }
    s.spp_pt = Some(spp_pt);
    s
}

#[test]
fn split_renders_agree_with_the_path_tracer() {
    let scene = small("fog-room", "[16, 16]");
    let reference = render_passes(&scene, PtConfig::new(PathClass::Medium, 6), 16, 64, 500);
    for (spp, spp_pt) in [(1, 4), (4, 1)] {
        let seed = 900 + 10 * spp as u64;
        let stats = render_passes_with(&scene, &split_settings(spp, spp_pt), 64, seed);
        assert_regions_agree(
            &stats,
            &reference,
            &format!("3-planes, {spp} spp, complement {spp_pt} spp (seeds {seed}..) vs pt"),
        );
    }
}

/// Renders under a budget that chooses every size: the pilot's passes are
/// not in the image, so independent budgeted renders average to the path
/// tracer's image.
#[test]
fn budgeted_renders_agree_with_the_path_tracer() {
    let scene = small("fog-room", "[16, 16]");
    let reference = render_passes(&scene, PtConfig::new(PathClass::Medium, 6), 16, 64, 700);
    let images: Vec<_> = (0..12u64)
        .map(|k| {
            let s = RenderSettings {
                passes: Passes::Time(Duration::from_millis(300)),
                seed: 3000 + k,
                budget: Budget {
                    choose_photons: true,
                    choose_spp: true,
                    choose_spp_pt: true,
                    ..Budget::default()
                },
                ..split_settings(1, 1)
            };
            let (img, stats) = render(&scene, &s).expect("render");
            assert!(stats.split.is_some(), "seed {}: the budget chose no split", s.seed);
            assert!(stats.passes >= 2, "seed {}: {} passes", s.seed, stats.passes);
            img
        })
        .collect();
    assert_regions_agree(
        &stats_of(&images),
        &reference,
        "3-planes under a 0.3 s budget (seeds 3000..3011) vs pt",
    );
}
