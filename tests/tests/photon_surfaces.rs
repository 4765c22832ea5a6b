//! The spinning photon surfaces against the path tracer on the same path
//! class: spheres, cones, disks, cylinders, hyperboloids and toroids alone, and the
//! combinations of the paper's Table 1 (cones+spheres, cones+cylinders,
//! 3-planes+cones+cylinders) with MIS and with averaging, rendered with
//! `--paths medium --only` on fog-room and fog-point, isotropic and with a
//! Henyey–Greenstein phase function of g = 0.8, agree with the path tracer
//! restricted to the all-medium path lengths the estimator computes within
//! 4 standard errors on the image mean and on each quadrant, and converge.
//! Every estimator and Table 1 set is checked at both phase functions.

use psurf::scene_file::LoadedScene;
use psurf_core::estimator::Combine;
use psurf_tests::unbiased::{Setup, check, small, small_with};

const SINGLE: [(&str, Combine); 5] = [
    ("spheres", Combine::Mis),
    ("cones", Combine::Mis),
    ("disks", Combine::Mis),
    ("cylinders", Combine::Mis),
    ("hyperboloids", Combine::Mis),
];

const TABLE1: [(&str, Combine); 4] = [
    ("cones+spheres", Combine::Mis),
    ("cones+cylinders", Combine::Mis),
    ("3-planes+cones+cylinders", Combine::Mis),
    ("3-planes+cones+cylinders", Combine::Avg),
];

fn fog_room() -> Setup {
    Setup {
        scene: small("fog-room", "[16, 16]"),
        photons: 600,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    }
}

#[test]
fn single_surfaces_match_path_tracer_fog_room() {
    check("fog-room", &fog_room(), &SINGLE, 31);
}

#[test]
fn table1_sets_match_path_tracer_fog_room() {
    check("fog-room", &fog_room(), &TABLE1, 37);
}

#[test]
fn surfaces_match_path_tracer_fog_point() {
    let setup = Setup {
        scene: small("fog-point", "[16, 16]"),
        photons: 300,
        spp: 2,
        passes: 32,
        reference_spp: 256,
    };
    check(
        "fog-point",
        &setup,
        &[
            SINGLE[0],
            SINGLE[1],
            SINGLE[2],
            SINGLE[3],
            SINGLE[4],
            TABLE1[0],
            TABLE1[1],
            TABLE1[2],
            ("toroids", Combine::Mis),
            ("toroids:1,3", Combine::Mis),
        ],
        41,
    );
}

fn forward_scattering_fog_room() -> LoadedScene {
    small_with("fog-room", "[16, 16]", |t| {
        t.replace(r#""type": "isotropic""#, r#""type": "hg", "g": 0.8"#)
    })
}

/// Cones, cylinders, the MIS sets with them, and toroids at g = 0.8.
#[test]
fn surfaces_match_path_tracer_forward_scattering() {
    let setup = Setup {
        scene: forward_scattering_fog_room(),
        photons: 600,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    };
    check(
        "fog-room g=0.8",
        &setup,
        &[SINGLE[1], SINGLE[3], TABLE1[0], TABLE1[2], ("toroids", Combine::Mis)],
        43,
    );
}

/// Spheres, disks, hyperboloids, cones+cylinders, 3-planes and the averaged
/// 3-planes+cones+cylinders at g = 0.8, with 16x the passes of the other
/// checks. At g = 0.8 these estimators are heavy-tailed: one pass's image
/// mean reaches 5 to 25 times the average (a grazing hit on a surface where
/// the phase-function factor is large; disks evaluate the phase function at
/// x_1 instead of sampling it, docs/math/disks.md). With 32 passes most runs
/// miss those rare values, so the standard error is underestimated and z
/// leans negative (z = -4.8 on a quadrant for hyperboloids on one seed).
/// With 512 passes, 10 independent runs each of spheres, disks and
/// hyperboloids (150 region tests) had two beyond 4 standard errors (-4.3
/// and -4.2), which is the heavy tail and not a bias: at 32768 passes
/// (8x8 pixels, independent seeds) hyperboloids agree with a 32768-pass
/// reference to -0.3 % (z = -0.6), cones to -0.1 % (z = -0.3), and spheres
/// and disks with 4096-pass references at z = 0.9 and 0.5.
#[test]
fn heavy_tailed_surfaces_match_path_tracer_forward_scattering() {
    let setup = Setup {
        scene: forward_scattering_fog_room(),
        photons: 600,
        spp: 2,
        passes: 512,
        reference_spp: 256,
    };
    check(
        "fog-room g=0.8",
        &setup,
        &[
            SINGLE[0],
            SINGLE[2],
            SINGLE[4],
            TABLE1[1],
            ("3-planes", Combine::Mis),
            TABLE1[3],
        ],
        53,
    );
}

/// Toroids: the adjacent (2,1) zone of a sphere, and (3,1) and (3,2), alone
/// and as an MIS partner of spheres and 3-planes.
#[test]
fn toroids_match_path_tracer_fog_room() {
    let setup = Setup {
        scene: small("fog-room", "[16, 16]"),
        photons: 300,
        spp: 2,
        passes: 32,
        reference_spp: 64,
    };
    check(
        "fog-room",
        &setup,
        &[
            ("toroids", Combine::Mis),
            ("toroids:1,3", Combine::Mis),
            ("toroids:2,3", Combine::Mis),
            ("toroids+spheres+3-planes", Combine::Mis),
        ],
        47,
    );
}
