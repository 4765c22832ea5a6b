//! The example host (its own scene and intersection code, psurf-core for
//! photons, planes and path tracing) agrees with `psurf render` on the same
//! scene: image mean and quadrants within 4 standard errors from
//! independent passes.

use psurf::render::{Method, RenderSettings};
use psurf::scene_file::load_str;
use psurf_core::estimator::{Combine, EstimatorSet};
use psurf_core::pt::{PathClass, PtConfig};
use psurf_tests::embed::{demo, demo_json, render_pass};
use psurf_tests::{assert_regions_agree, render_passes_with, stats_of};
use std::path::Path;

#[test]
fn example_host_agrees_with_psurf_render() {
    let (w, h) = (16, 12);
    let (host, scene) = demo(w, h);
    let (photons, spp, max_bounces, passes) = (800, 2, 6, 64);
    let seed = 300;
    let host_images: Vec<psurf::render::Image> = (0..passes)
        .map(|p| psurf::render::Image {
            width: w,
            height: h,
            pixels: render_pass(&host, &scene, "3-planes", photons, spp, max_bounces, seed + p, 2),
        })
        .collect();
    let a = stats_of(&host_images);

    let loaded = load_str("embed.json", &demo_json(w, h), Path::new(".")).unwrap_or_else(|e| panic!("{e}"));
    let settings = RenderSettings {
        method: Method::Photons {
            set: EstimatorSet::parse("3-planes", Combine::Mis, 0.02).unwrap(),
            photons,
            only: false,
        },
        spp,
        ..RenderSettings::pt(PtConfig::new(PathClass::Medium, max_bounces), spp, 0)
    };
    let b = render_passes_with(&loaded, &settings, passes as u32, seed + 1000);
    assert_regions_agree(&a, &b, &format!("host (seed {seed}) vs psurf (seed {})", seed + 1000));
}
