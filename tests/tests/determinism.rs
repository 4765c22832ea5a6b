//! The image is the same bit for bit whatever the thread count.

use psurf::render::{RenderSettings, render};
use psurf::scene_file::{builtin_text, load_str};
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
    use psurf::render::Method;
    use psurf_core::estimator::{Combine, EstimatorSet};
    // 18x10: tiles of 4x2 with partial tiles at the right edge.
    let text = builtin_text("fog-room").unwrap().replace("[256, 256]", "[18, 10]");
    let scene = load_str("fog-room", &text, Path::new(".")).unwrap();
    let cases: [(&str, PathClass); 14] = [
        ("planes", PathClass::Medium),
        // Weighed in lanes (psurf_simd::spin8), with plane members and fractions.
        ("cones+cylinders+planes", PathClass::Medium),
        ("cones@0.5+cylinders", PathClass::Medium),
        ("spheres+cones+planes", PathClass::Medium),
        ("3-planes", PathClass::Medium),
        ("beams", PathClass::Medium),
        ("points", PathClass::Medium),
        ("spheres+disks+cylinders", PathClass::Medium),
        ("cones+hyperboloids", PathClass::Medium),
        ("toroids", PathClass::Medium),
        ("light-spheres+light-cones", PathClass::Single),
        ("ut-planes+uv-planes+ua-planes-cmis", PathClass::Single),
        ("ua-planes-smis+vt-planes", PathClass::Single),
        ("surface-spheres+surface-cones+light-spheres", PathClass::All),
    ];
    for (est, class) in cases {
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
            render(&scene, &s).unwrap().0
        };
        let (a, b) = (img(true), img(false));
        assert!(a.mean() > 0.0);
        assert_eq!(a, b, "{est}: packet and scalar images differ");
    }
}
