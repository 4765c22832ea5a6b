//! `--max-bounces` sweep on fog-room: with common random numbers (every
//! sample's stream depends only on seed, pixel and sample index) the image
//! mean grows monotonically with N, and the increments shrink geometrically,
//! at a rate bounded by the largest albedo in the scene (0.8 in the fog,
//! 0.73 on the walls).

use psurf::render::{RenderSettings, render};
use psurf::scene_file::{builtin_text, load_str};
use psurf_core::pt::{PathClass, PtConfig};
use std::path::Path;

fn small_room() -> psurf::scene_file::LoadedScene {
    let text = builtin_text("fog-room").unwrap().replace("[256, 256]", "[24, 24]");
    load_str("builtin:fog-room", &text, Path::new(".")).unwrap()
}

#[test]
fn max_bounces_mean_grows_and_converges() {
    let scene = small_room();
    let seed = 42;
    let means: Vec<f64> = (0..=12)
        .map(|n| {
            let s = RenderSettings {
                threads: 0,
                ..RenderSettings::pt(PtConfig::new(PathClass::All, n), 32, seed)
            };
            render(&scene, &s).unwrap().0.mean()
        })
        .collect();
    eprintln!("means by max-bounces: {means:?}");
    let inc: Vec<f64> = means.windows(2).map(|w| w[1] - w[0]).collect();
    for (n, d) in inc.iter().enumerate() {
        assert!(
            *d > 0.0,
            "seed {seed}: mean did not grow from N = {n} to {}: {means:?}",
            n + 1
        );
    }
    // Geometric tail: the average per-bounce ratio over N = 4..12 stays below
    // the largest albedo (plus noise margin), and the last step is small.
    let ratio = (inc[11] / inc[3]).powf(1.0 / 8.0);
    assert!(
        ratio < 0.85,
        "seed {seed}: tail ratio {ratio} per bounce; increments {inc:?}"
    );
    assert!(
        inc[11] < 0.02 * means[12],
        "seed {seed}: not converged: increments {inc:?}"
    );
}

#[test]
fn medium_class_is_all_minus_surface_and_direct_paths() {
    // Medium ⊂ All: with common random numbers the `medium` image cannot
    // exceed `all` in mean, and single ⊂ medium likewise.
    let scene = small_room();
    let mean = |class| {
        let s = RenderSettings {
            threads: 0,
            ..RenderSettings::pt(PtConfig::new(class, 8), 16, 7)
        };
        render(&scene, &s).unwrap().0.mean()
    };
    let (single, medium, all) = (mean(PathClass::Single), mean(PathClass::Medium), mean(PathClass::All));
    assert!(
        0.0 < single && single < medium && medium < all,
        "single {single}, medium {medium}, all {all}"
    );
}
