//! Photon planes against the path tracer on the same path class: every
//! unbiased plane estimator (`planes:1,2`, `planes:1,3`, `planes:2,3`,
//! `3-planes` with MIS and with averaging), rendered with `--paths medium
//! --only` on fog-room and fog-point, agrees with the path tracer restricted
//! to the all-medium path lengths the estimator computes, within 4 standard
//! errors (from independent passes) on the image mean and on each quadrant;
//! and its per-pixel relMSE against a long path-traced reference falls as
//! passes accumulate.

use psurf_core::estimator::Combine;
use psurf_tests::unbiased::{Setup, check, small};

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
