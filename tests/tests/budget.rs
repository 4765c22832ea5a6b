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

/// The paired pilots of `auto`'s fractions round: one set at three member
/// fractions takes the same pass sizes, pass count and streams, so the
/// path-traced complement's samples (the same paths: its lengths do not
/// depend on fractions) are the same to the bit, and only the photon part
/// differs, where the fractions change which photon paths build what.
#[test]
fn paired_pilots_share_their_samples() {
    use psurf::budget::run_paired_pilots;
    use psurf::render::Renderer;
    let scene = small("fog-room", "[32, 32]");
    let settings: Vec<RenderSettings> = [
        "3-planes+spheres",
        "planes:1,2@0.5+planes:1,3@0.5+planes:2,3@0.5+spheres",
        "3-planes+spheres@0.5",
    ]
    .iter()
    .map(|spec| {
        let mut s = photon_settings(PtConfig::new(PathClass::Medium, 6), spec, Combine::Mis, 100, 1);
        if let Method::Photons { only, .. } = &mut s.method {
            *only = false;
        }
        s.seed = 41;
        s
    })
    .collect();
    let setup = scene.setup();
    let rs: Vec<Renderer> = settings.iter().map(|s| Renderer::new(&scene, s, setup)).collect();
    let pilots = run_paired_pilots(&rs, &settings[0], 0.6, 4096);
    assert_eq!(pilots.len(), 3);
    let base = &pilots[0];
    assert!(base.passes >= 3, "seed 41: {} variance passes", base.passes);
    for (i, p) in pilots.iter().enumerate().skip(1) {
        assert_eq!((p.size, p.passes), (base.size, base.passes), "pilot {i} (seed 41)");
        let pt_part = |p: &psurf::budget::Pilot| p.var.iter().map(|v| v[2]).collect::<Vec<_>>();
        assert!(
            pt_part(p) == pt_part(base),
            "pilot {i}: the complement's samples differ (seed 41)"
        );
        let photon_part = |p: &psurf::budget::Pilot| p.var.iter().map(|v| v[1]).collect::<Vec<_>>();
        assert!(
            photon_part(p) != photon_part(base),
            "pilot {i}: the photon part did not change (seed 41)"
        );
    }
}

/// Where fog-room's `all` variance is (docs/budget.md, "Where fog-room's
/// `all` variance is"): the path tracer restricted to path shapes, each
/// shape's variance per camera sample as relMSE of the whole image's mean.
/// A diagnostic run by hand (`cargo test --release -p psurf-tests --test
/// budget -- --ignored --nocapture variance_by_path_shape`); it checks that
/// the complement of a set and what the set computes add up to the whole in
/// the mean (to rounding: the same samples split by shape), and loosely in
/// the variance (the two parts of one sample are correlated, of either
/// sign, so their variances sum to the whole's only within a few percent:
/// 1.015 against 1.023 here).
#[test]
#[ignore]
fn variance_by_path_shape() {
    use psurf_core::pt::{LengthSet, PathFilter};
    let scene = small("fog-room", "[64, 64]");
    let pt = PtConfig::new(PathClass::All, 8);
    let (spp, passes) = (4u32, 48u32);
    let render = |filter| render_passes(&scene, PtConfig { filter, ..pt }, spp, passes, 5);
    let full = render(PathFilter::ALL);
    let per_sample = |st: &psurf_tests::PassStats| {
        let mut acc = 0.0;
        for (se, m) in st.se.iter().zip(&full.mean) {
            for c in 0..3 {
                acc += se[c] * se[c] * (passes * spp) as f64 / (m[c] * m[c] + 0.01);
            }
        }
        acc / (3 * st.se.len()) as f64
    };
    let settings = photon_settings(pt, "3-planes+spheres+surface-spheres+surface-cones", Combine::Mis, 1, 1);
    let computed = psurf::render::computed_paths(&settings, &scene.scene);
    let complement = PathFilter {
        all_medium: computed.all_medium.complement(),
        surface_first: computed.surface_first.complement(),
        other: true,
        ..computed
    };
    let shapes = [
        ("complement of 3-planes+spheres+surface-*", complement),
        ("what that set computes", computed),
        (
            "single scattering",
            PathFilter {
                all_medium: LengthSet::range(1, 1),
                surface_first: LengthSet::EMPTY,
                other: false,
                surface_first_min: 0.0,
            },
        ),
        (
            "no estimator's shape",
            PathFilter {
                all_medium: LengthSet::EMPTY,
                surface_first: LengthSet::EMPTY,
                other: true,
                surface_first_min: 0.0,
            },
        ),
    ];
    let v_full = per_sample(&full);
    println!(
        "every path: variance per sample {v_full:.4e}, image mean {:.5}",
        full.image_mean().0
    );
    let mut parts = Vec::new();
    for (name, f) in shapes {
        let st = render(f);
        let v = per_sample(&st);
        println!(
            "{name:45} {v:.4e} ({:.0}% of every path's), image mean {:.5}",
            100.0 * v / v_full,
            st.image_mean().0
        );
        parts.push((st.image_mean().0, v));
    }
    let ((m_c, v_c), (m_k, v_k)) = (parts[0], parts[1]);
    let m = full.image_mean().0;
    assert!((m_c + m_k - m).abs() < 1e-5 * m, "means {m_c} + {m_k} against {m}");
    assert!(
        v_c + v_k <= 1.05 * v_full && v_c < v_full,
        "variances {v_c} + {v_k} against {v_full}"
    );
}
