//! The x86-64-v3 and baseline builds' images agree to rounding (docs/performance.md,
//! "Measured"): the exponentials' polynomial, the quadratics' discriminant
//! and `Lane::mul_add` take FMA only at x86-64-v3, which moves values by an
//! ulp or so, but no crossing may come or go because of it (an FMA in the
//! sphere's discriminant once made near-tangent crossings differ, 1.5% in
//! pixels of a `spheres` render).
//!
//! One binary holds one build, so the check spans two runs: with
//! `PSURF_CROSS_BUILD_DIR` set, each build writes its images under
//! `DIR/<its target>/` and compares them with the other target's images
//! there, where present; with `PSURF_CROSS_BUILD_COMPARE` set too, the
//! other target's images must be there. `.ci/run` sets the first for the
//! x86-64-v3 test run, on a fresh directory, and both for the baseline run
//! after it. Without them the test says so and checks nothing. By hand,
//! start from an empty directory: images an older build of the other
//! target left there would be compared too.

use psurf::output::{read_exr, write_exr};
use psurf::render::{Image, Method, RenderSettings, render};
use psurf::scene_file::{builtin_text, load_str};
use psurf_core::estimator::{Combine, EstimatorSet};
use psurf_core::pt::{PathClass, PtConfig};
use std::path::{Path, PathBuf};

/// Values whose relative difference between the builds exceeds this count
/// as differing beyond rounding (the builds measured at most 6.2e-7).
const ROUNDING: f64 = 1.0e-5;

/// At most this fraction of the channel values may differ beyond rounding:
/// a crossing within an ulp of a range end (a measure-zero event that any
/// rounding can tip) is allowed once in a while, a systematic difference
/// (the FMA case above changed 29% of the values) is not.
const MAX_BEYOND: f64 = 1.0e-3;

/// (set, path class): the path tracer, planes, and every spinning kind of
/// the medium (the quartic toroids among them), beams and the light-vertex
/// spheres and cones.
const CASES: [(&str, PathClass); 8] = [
    ("pt", PathClass::All),
    ("3-planes", PathClass::Medium),
    ("spheres", PathClass::Medium),
    ("cones+cylinders", PathClass::Medium),
    ("disks+hyperboloids", PathClass::Medium),
    ("toroids:1,3", PathClass::Medium),
    ("beams", PathClass::Medium),
    ("light-spheres+light-cones", PathClass::Single),
];

fn render_case(est: &str, class: PathClass) -> Image {
    let text = builtin_text("fog-room").unwrap().replace("[256, 256]", "[64, 48]");
    let scene = load_str("fog-room", &text, Path::new(".")).unwrap();
    let base = RenderSettings::pt(PtConfig::new(class, 6), 1, 2);
    let s = if est == "pt" {
        base
    } else {
        RenderSettings {
            method: Method::Photons {
                set: EstimatorSet::parse(est, Combine::Mis, 0.05).unwrap(),
                photons: 300,
                only: false,
            },
            ..base
        }
    };
    render(&scene, &s).unwrap().0
}

/// (values beyond [`ROUNDING`], largest relative difference).
fn difference(a: &Image, b: &Image) -> (usize, f64) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (mut beyond, mut worst) = (0, 0.0f64);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for (&x, &y) in p.iter().zip(q) {
            assert!(x.is_finite() && y.is_finite(), "non-finite value {x} / {y}");
            let (x, y) = (x as f64, y as f64);
            let rel = (x - y).abs() / x.abs().max(y.abs()).max(1.0e-30);
            worst = worst.max(rel);
            beyond += (rel > ROUNDING) as usize;
        }
    }
    (beyond, worst)
}

#[test]
fn images_agree_across_build_targets() {
    let Some(dir) = std::env::var_os("PSURF_CROSS_BUILD_DIR").map(PathBuf::from) else {
        eprintln!("PSURF_CROSS_BUILD_DIR is not set: nothing compared (see this file's header)");
        return;
    };
    let (tag, other) = if cfg!(target_feature = "fma") {
        ("x86-64-v3", "baseline")
    } else {
        ("baseline", "x86-64-v3")
    };
    std::fs::create_dir_all(dir.join(tag)).unwrap();
    let mut compared = 0;
    for (est, class) in CASES {
        let img = render_case(est, class);
        assert!(img.mean() > 0.0, "{est}: black image");
        let name = format!("{}.exr", est.replace([':', ',', '+'], "_"));
        write_exr(&dir.join(tag).join(&name), &img, None).unwrap();
        let theirs = dir.join(other).join(&name);
        if !theirs.exists() {
            assert!(
                std::env::var_os("PSURF_CROSS_BUILD_COMPARE").is_none(),
                "{est}: no {other} image at {} to compare with",
                theirs.display()
            );
            continue;
        }
        let (beyond, worst) = difference(&img, &read_exr(&theirs).unwrap());
        let values = 3 * img.pixels.len();
        eprintln!("{est}: {beyond} of {values} values differ by more than {ROUNDING:e} relative; largest {worst:.2e}");
        assert!(
            beyond as f64 <= MAX_BEYOND * values as f64,
            "{est}: {beyond} of {values} values differ between the {tag} and {other} builds by more than \
             {ROUNDING:e} relative (largest {worst:.2e}): more than rounding"
        );
        compared += 1;
    }
    if compared == 0 {
        eprintln!(
            "{tag}: images written to {}; no {other} images there yet",
            dir.display()
        );
    }
}
