//! The stiff and extreme matrix: every estimator and the `auto` set on small
//! scenes across optical thickness (σ_t from 1e-6 to 1e6), albedo, strongly
//! chromatic media, HG g from -0.99 to 0.99, scene scales from 1e-4 to 1e5
//! (coefficients scaled inversely), cameras at grazing angles, inside the
//! light's plane and on a surface, degenerate lights (tiny and thin quads,
//! spots of 0.1° and 89.9°, a point light on a surface, on the view axis,
//! at the camera and behind it, a sphere light of radius 0.15 and one of
//! 1e-6) and a single photon per pass.
//!
//! For each case and estimator: no panic, every pixel of every pass finite,
//! and the image mean of `--paths medium --only` within 4 standard errors of
//! the path tracer restricted to the same path lengths. The scale cases
//! compare against the path tracer at scale 1, so they check that the image
//! does not change with the scale. A render beyond 4 standard errors is
//! confirmed by an independent run of 8 times the passes, and fails only if
//! that one is beyond 4 as well: the spheres and toroids without MIS have
//! infinite variance (a crossing's 1/J grows as 1/t² for the small
//! surfaces of short flights t, which a ray meets with probability ∝ t²,
//! so the contributions' tail is P(C > c) ∝ c^-3/2), and their pass means
//! fall short of the reference in most runs, by a deficit that shrinks as
//! N^-1/3 (g 0.9 / spheres: 14%, 9%, 6% at 1, 8 and 32 times the passes),
//! with now and then a run beyond 4 of its own standard errors.
//!
//! The README's test command runs every case with `auto` and one other
//! estimator (rotating through those that apply); `PSURF_EXTENSIVE=1` runs every
//! estimator on every case and prints a table of z-scores. By hand,
//! `PSURF_MATRIX_CASE` (a case's exact name) and `PSURF_MATRIX_ESTIMATOR`
//! narrow it and `PSURF_MATRIX_PASSES` multiplies its passes.

use psurf::scene_file::{LoadedScene, load_str};
use psurf_core::estimator::Combine;
use psurf_core::pt::{PathClass, PtConfig};
use psurf_tests::{PassStats, photon_settings, render_passes_with};
use std::path::Path;

/// Every estimator of the matrix besides the `auto` set, which each case
/// runs first as what it resolves to for the case's scene
/// (`light-spheres+light-cones+3-planes`: every case's light lies in the
/// medium box).
/// Estimators that do not apply to a case's scene are skipped.
const ESTIMATORS: [&str; 22] = [
    "light-spheres",
    "light-cones",
    "ut-planes",
    "uv-planes",
    "ua-planes-cmis",
    "ua-planes-smis",
    "ut-planes+vt-planes+uv-planes",
    "uv-surfaces+light-spheres",
    "planes:1,2",
    "planes:1,3",
    "planes:2,3",
    "spheres",
    "cones",
    "disks",
    "cylinders",
    "hyperboloids",
    "toroids",
    "toroids:1,3",
    "cones+spheres",
    "3-planes+cones+cylinders",
    "beams",
    "points",
];

/// The most scattering vertices of the matrix's paths.
const MAX_BOUNCES: u32 = 4;

/// A scene of the matrix, as parameters of [`room`].
#[derive(Clone)]
struct Case {
    name: &'static str,
    /// Length scale: every position and size is multiplied by it, the
    /// coefficients divided by it.
    scale: f64,
    sigma_s: [f64; 3],
    sigma_a: [f64; 3],
    g: f64,
    /// The light's JSON at scale 1 (scaled with the scene by `room`).
    light: Light,
    /// Camera position and look-at point at scale 1.
    camera: ([f64; 3], [f64; 3]),
    photons: u32,
    /// Whether the path-tracer reference is at scale 1 (scale-invariance
    /// cases) instead of the case's own scene.
    reference_at_unit_scale: bool,
    /// Passes multiplier for heavy-tailed cases.
    budget: u32,
    /// Whether the image mean is judged (else finiteness only).
    judge: bool,
}

#[derive(Clone, Copy)]
enum Light {
    /// corner, edge_u, edge_v, radiance.
    Quad([f64; 3], [f64; 3], [f64; 3], f64),
    /// position, intensity at scale 1 (scaled by scale² to keep the image).
    Point([f64; 3], f64),
    /// position, direction, intensity, cone half-angle in degrees.
    Spot([f64; 3], [f64; 3], f64, f64),
    /// Centre, radius, radiance.
    Sphere([f64; 3], f64, f64),
}

const CAMERA: ([f64; 3], [f64; 3]) = ([0.0, 1.0, 0.95], [0.0, 0.9, -1.0]);
const QUAD: Light = Light::Quad([-0.25, 1.98, -0.25], [0.5, 0.0, 0.0], [0.0, 0.0, 0.5], 10.0);

fn base(name: &'static str) -> Case {
    Case {
        name,
        scale: 1.0,
        sigma_s: [0.8; 3],
        sigma_a: [0.2; 3],
        g: 0.0,
        light: QUAD,
        camera: CAMERA,
        photons: 200,
        reference_at_unit_scale: false,
        budget: 1,
        judge: true,
    }
}

fn v(a: [f64; 3], k: f64) -> String {
    format!("[{:e}, {:e}, {:e}]", a[0] * k, a[1] * k, a[2] * k)
}

/// An open room (floor, back wall, ceiling, left wall) of 2 × 2 × 2 units
/// filled with the medium, at 10 × 10 pixels.
fn room(c: &Case, scale: f64) -> LoadedScene {
    let k = scale;
    let light = match c.light {
        Light::Quad(corner, u, w, l) => format!(
            r#"{{"type": "quad", "corner": {}, "edge_u": {}, "edge_v": {}, "radiance": {l:e}}}"#,
            v(corner, k),
            v(u, k),
            v(w, k)
        ),
        Light::Point(p, i) => format!(
            r#"{{"type": "point", "position": {}, "intensity": {:e}}}"#,
            v(p, k),
            i * k * k
        ),
        Light::Spot(p, d, i, cone) => format!(
            r#"{{"type": "spot", "position": {}, "direction": {}, "intensity": {:e}, "cone_deg": {cone}}}"#,
            v(p, k),
            v(d, 1.0),
            i * k * k
        ),
        Light::Sphere(p, r, l) => format!(
            r#"{{"type": "sphere", "center": {}, "radius": {:e}, "radiance": {l:e}}}"#,
            v(p, k),
            r * k
        ),
    };
    let quad = |corner: [f64; 3], u: [f64; 3], w: [f64; 3]| {
        format!(
            r#"{{"type": "quad", "corner": {}, "edge_u": {}, "edge_v": {}, "albedo": 0.6}}"#,
            v(corner, k),
            v(u, k),
            v(w, k)
        )
    };
    let walls = [
        quad([-1.0, 0.0, -1.0], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0]),
        quad([-1.0, 2.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]),
        quad([-1.0, 0.0, -1.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]),
        quad([-1.0, 0.0, -1.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]),
    ];
    let text = format!(
        r#"{{
  "camera": {{"position": {}, "look_at": {}, "up": [0, 1, 0], "fov_deg": 70, "resolution": [10, 10]}},
  "medium": {{"sigma_s": {}, "sigma_a": {}, "phase": {{"type": "hg", "g": {}}},
             "bounds": {{"min": {}, "max": {}}}}},
  "lights": [{light}],
  "surfaces": [{}]
}}"#,
        v(c.camera.0, k),
        v(c.camera.1, k),
        v(c.sigma_s, 1.0 / k),
        v(c.sigma_a, 1.0 / k),
        c.g,
        v([-1.0, 0.0, -1.0], k),
        v([1.0, 2.0, 1.0], k),
        walls.join(", ")
    );
    load_str(c.name, &text, Path::new(".")).unwrap_or_else(|e| panic!("{}: {e}\n{text}", c.name))
}

/// The matrix.
fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (name, st) in [
        ("sigma_t 1e-6", 1e-6),
        ("sigma_t 1e-3", 1e-3),
        ("sigma_t 1e3", 1e3),
        ("sigma_t 1e6", 1e6),
    ] {
        out.push(Case {
            sigma_s: [0.8 * st; 3],
            sigma_a: [0.2 * st; 3],
            ..base(name)
        });
    }
    out.push(Case {
        sigma_s: [1.0; 3],
        sigma_a: [0.0; 3],
        ..base("albedo 1")
    });
    out.push(Case {
        sigma_s: [0.05; 3],
        sigma_a: [0.95; 3],
        ..base("albedo 0.05")
    });
    out.push(Case {
        sigma_s: [0.0; 3],
        sigma_a: [1.0; 3],
        ..base("albedo 0")
    });
    out.push(Case {
        sigma_s: [0.004, 0.4, 4.0],
        sigma_a: [0.001, 0.1, 1.0],
        ..base("chromatic sigma_t x1e3")
    });
    // At |g| = 0.99 every photon estimator is so heavy-tailed that its mean
    // is still rising at 1536 passes (planes:1,2 at g = 0.99: 1.19e-3 at 24
    // passes, 1.47e-3 at 1536, the path tracer 2.25e-3 ± 0.03e-3 at both),
    // so only finiteness is checked there; |g| = 0.9 is judged.
    for (name, g, judge) in [
        ("g -0.99", -0.99, false),
        ("g -0.9", -0.9, true),
        ("g -0.5", -0.5, true),
        ("g 0.5", 0.5, true),
        ("g 0.9", 0.9, true),
        ("g 0.99", 0.99, false),
    ] {
        out.push(Case {
            g,
            budget: if g * g > 0.5 { 4 } else { 1 },
            judge,
            ..base(name)
        });
    }
    for (name, scale) in [
        ("scale 1e-4", 1e-4),
        ("scale 1e-2", 1e-2),
        ("scale 1e2", 1e2),
        ("scale 1e5", 1e5),
    ] {
        out.push(Case {
            scale,
            reference_at_unit_scale: true,
            ..base(name)
        });
    }
    out.push(Case {
        camera: ([-0.6, 1.98, 0.9], [0.6, 1.98, -0.9]),
        ..base("camera in the light's plane")
    });
    out.push(Case {
        camera: ([0.0, 1.97, 0.9], [0.0, 1.99, -0.9]),
        ..base("camera grazing the light")
    });
    out.push(Case {
        camera: ([-0.3, 0.0, 0.9], [0.3, 1.0, -0.9]),
        ..base("camera on the floor")
    });
    out.push(Case {
        camera: ([0.5, 1.0, -0.99], [-0.9, 1.0, -0.999]),
        ..base("camera grazing the back wall")
    });
    out.push(Case {
        light: Light::Quad(
            [0.0, 1.98, 0.0],
            [2e-6, 0.0, 0.0],
            [0.0, 0.0, 2e-6],
            10.0 * 0.25 / 4e-12,
        ),
        ..base("tiny quad light (1e-6)")
    });
    out.push(Case {
        light: Light::Quad([-0.25, 1.98, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 1e-6], 10.0 * 0.5 / 1e-6),
        ..base("thin quad light (0.5 x 1e-6)")
    });
    out.push(Case {
        light: Light::Spot([0.0, 1.9, 0.0], [0.0, -1.0, 0.0], 2e5, 0.1),
        budget: 8,
        ..base("spot light 0.1 deg")
    });
    out.push(Case {
        light: Light::Spot([0.0, 1.9, 0.0], [0.0, -1.0, 0.0], 2.0, 89.9),
        ..base("spot light 89.9 deg")
    });
    out.push(Case {
        light: Light::Point([0.2, 0.0, -0.3], 5.0),
        budget: 4,
        ..base("point light on the floor")
    });
    // Where the path tracer's equiangular sampling is singular: the light
    // on a camera ray's line (in view, whose pixel has infinite variance),
    // at the camera itself (every ray's integral diverges at its origin),
    // and just behind it. The first two are checked for finite pixels only.
    out.push(Case {
        light: Light::Point([0.0, 0.95, -0.025], 0.5),
        judge: false,
        ..base("point light on the view axis")
    });
    out.push(Case {
        light: Light::Point(CAMERA.0, 0.5),
        judge: false,
        ..base("point light at the camera")
    });
    out.push(Case {
        light: Light::Point([0.0, 1.0, 0.99], 0.5),
        budget: 4,
        ..base("point light behind the camera")
    });
    out.push(Case {
        light: Light::Sphere([0.3, 1.5, -0.2], 0.15, 8.0),
        ..base("sphere light")
    });
    out.push(Case {
        light: Light::Sphere([0.3, 1.5, -0.2], 1e-6, 8.0 * (0.15 / 1e-6) * (0.15 / 1e-6)),
        ..base("tiny sphere light (1e-6)")
    });
    out.push(Case {
        photons: 1,
        budget: 16,
        ..base("one photon per pass")
    });
    out
}

/// Passes of each estimator and of the reference (`PSURF_MATRIX_PASSES`
/// multiplies both).
const PASSES: u32 = 24;
/// The passes multiplier of the confirmation run of a render beyond 4
/// standard errors (see [`extreme_matrix`]).
const CONFIRM_FACTOR: u32 = 8;
/// The seed offset of a confirmation run.
const CONFIRM_SEED: u64 = 1_000_000;
const REFERENCE_PASSES: u32 = 24;
const REFERENCE_SPP: u32 = 32;

fn budget_factor() -> u32 {
    std::env::var("PSURF_MATRIX_PASSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

/// Whether the passes resolve the image mean: no pass carries more than a
/// quarter of the sum of the passes' image means, and some pass found
/// something. Where one pass dominates (a rare event: a spot of 0.1° that
/// camera rays seldom cross, HG g = ±0.99), the standard error from the
/// passes is not a standard error and a z-score means nothing at this
/// budget; where every pass is 0 but the other render is not (photon
/// surfaces that need two real scattering vertices in a medium of σ_t L =
/// 1e-6, where a photon path has them once in 10^11), the estimator found
/// nothing to estimate. Such renders are reported, not judged.
fn resolved(s: &PassStats) -> bool {
    let sum: f64 = s.image_means.iter().map(|m| m.abs()).sum();
    let max = s.image_means.iter().fold(0.0f64, |a, m| a.max(m.abs()));
    sum > 0.0 && max <= 0.25 * sum
}

/// The outcome of one estimator on one case.
struct Outcome {
    /// z of the image mean against the restricted path tracer.
    z: f64,
    /// Whether the estimator's and the reference's passes resolve their means.
    resolved: (bool, bool),
}

/// The z-score of `a` against `b` on the image mean (0 when both are
/// exactly 0, as for a medium that does not scatter).
fn z_of(a: &PassStats, b: &PassStats, what: &str) -> f64 {
    let ((ma, sa), (mb, sb)) = (a.image_mean(), b.image_mean());
    let se = (sa * sa + sb * sb).sqrt();
    if std::env::var("PSURF_DEBUG").is_ok() {
        eprintln!("  {what}: {ma:.4e} ± {sa:.2e} vs pt {mb:.4e} ± {sb:.2e}");
    }
    if se == 0.0 {
        assert_eq!(ma, mb, "{what}: identical zero-variance renders must agree");
        0.0
    } else {
        (ma - mb) / se
    }
}

/// Renders `est` on `case` and compares it with the restricted path
/// tracer; panics (with the seed) on a non-finite pixel.
fn run(case: &Case, est: &str, seed: u64) -> Outcome {
    run_with(case, est, seed, 1)
}

/// [`run`] with `factor` times the case's passes (both renders).
fn run_with(case: &Case, est: &str, seed: u64, factor: u32) -> Outcome {
    let pt_cfg = PtConfig::new(PathClass::Medium, MAX_BOUNCES);
    let scene = room(case, case.scale);
    let mut settings = photon_settings(pt_cfg, est, Combine::Mis, case.photons, 1);
    if let psurf::render::Method::Photons { set, .. } = &mut settings.method {
        set.radius = 0.02 * case.scale as f32;
    }
    let stats = render_passes_with(&scene, &settings, PASSES * case.budget * budget_factor() * factor, seed);
    let ref_scene = if case.reference_at_unit_scale {
        room(case, 1.0)
    } else {
        scene
    };
    let mut pt = settings.pt;
    pt.filter = psurf::render::computed_paths(&settings, &ref_scene.scene);
    let reference = render_passes_with(
        &ref_scene,
        &psurf::render::RenderSettings::pt(pt, REFERENCE_SPP, 0),
        REFERENCE_PASSES * case.budget * budget_factor() * factor,
        seed + 50_000,
    );
    let z = z_of(&stats, &reference, &format!("{} / {est}", case.name));
    // Two renders that are exactly 0 in every pass agree (a medium that does
    // not scatter, or extinguishes everything before the camera).
    let both_zero = stats
        .image_means
        .iter()
        .chain(&reference.image_means)
        .all(|m| *m == 0.0);
    Outcome {
        z,
        resolved: if both_zero {
            (true, true)
        } else {
            (resolved(&stats), resolved(&reference))
        },
    }
}

fn extensive() -> bool {
    std::env::var("PSURF_EXTENSIVE").is_ok_and(|v| v == "1")
}

#[test]
fn extreme_matrix() {
    let cases = cases();
    let mut failures = Vec::new();
    let mut table = String::new();
    let (mut judged, mut unresolved, mut unjudged) = (0, 0, 0);
    let only_case = std::env::var("PSURF_MATRIX_CASE").ok();
    let only_est = std::env::var("PSURF_MATRIX_ESTIMATOR").ok();
    for (ci, case) in cases.iter().enumerate() {
        if only_case.as_ref().is_some_and(|c| case.name != c.as_str()) {
            continue;
        }
        let scene = room(case, case.scale);
        let auto = psurf::select::auto_estimators(&scene.scene, PathClass::Medium, MAX_BOUNCES)
            .unwrap_or_else(|| "3-planes".to_owned());
        let applies = |e: &&str| psurf::select::applies(&scene.scene, e, PathClass::Medium, MAX_BOUNCES).is_ok();
        let others: Vec<&str> = ESTIMATORS.into_iter().filter(applies).collect();
        let ests: Vec<&str> = if let Some(e) = &only_est {
            vec![e.as_str()].into_iter().filter(applies).collect()
        } else if extensive() {
            std::iter::once(auto.as_str()).chain(others).collect()
        } else {
            // The rotation runs over the estimators that apply to the case.
            std::iter::once(auto.as_str())
                .chain(others.get(ci % others.len().max(1)).copied())
                .collect()
        };
        table += &format!("{:<32}", case.name);
        for (ei, est) in ests.iter().enumerate() {
            let seed = 1000 * ci as u64 + 100 * ei as u64 + 7;
            let o = run(case, est, seed);
            // Beams and points are biased (kernel radius 0.02 of the scene):
            // only their finiteness is checked.
            let biased = matches!(*est, "beams" | "points");
            let mark = match o.resolved {
                (true, true) => "",
                (false, true) => "~",
                (_, false) => "^",
            };
            table += &format!(" {est}={:+.2}{mark}", o.z);
            if !case.judge {
                unjudged += 1;
            } else if o.resolved != (true, true) {
                unresolved += 1;
            } else if !biased && o.z.abs() >= 4.0 {
                // Confirm with an independent run of CONFIRM_FACTOR times
                // the passes: a bias b that gave z = b / σ ≥ 4 gives
                // about √CONFIRM_FACTOR times that z there, while a rare
                // large sample of an infinite-variance estimator (the
                // spheres' and toroids' 1/t² at t → 0 without MIS) is not
                // repeated. The case fails only if the confirmation does.
                let again = run_with(case, est, seed + CONFIRM_SEED, CONFIRM_FACTOR);
                table += &format!("(confirm {:+.2})", again.z);
                if again.z.abs() >= 4.0 || again.resolved != (true, true) {
                    failures.push(format!(
                        "{} / {est} (seed {seed}): z = {:.2}, confirmed at {CONFIRM_FACTOR}x the passes \
                         (seed {}): z = {:.2}{}",
                        case.name,
                        o.z,
                        seed + CONFIRM_SEED,
                        again.z,
                        if again.resolved == (true, true) {
                            ""
                        } else {
                            " (not resolved)"
                        }
                    ));
                }
            }
            // The auto set must resolve every case whose reference does.
            if case.judge && ei == 0 && only_est.is_none() && o.resolved == (false, true) {
                failures.push(format!("{} / {est} (auto, seed {seed}): not resolved", case.name));
            }
            judged += 1;
        }
        table += "\n";
    }
    eprintln!(
        "{judged} renders; {unjudged} checked for finiteness only (|g| = 0.99, a point light at the camera or on its axis); {unresolved} not resolved at this budget (~: the estimator's passes, ^: the \
         reference's; see `resolved`)"
    );
    eprintln!("image-mean z against the restricted path tracer:\n{table}");
    assert!(
        failures.is_empty(),
        "beyond 4 standard errors:\n{}",
        failures.join("\n")
    );
}

/// The photon BVH (obvhs's BVH2 build, not the CWBVH conversion that
/// failed on the scene BVH for boxes of non-finite area) over primitive
/// boxes at huge scales up to `f32::MAX` and one infinite box: it builds,
/// and its leaves hold every primitive exactly once.
#[test]
fn photon_bvh_builds_over_extreme_boxes() {
    use psurf_core::Vec3;
    use psurf_core::geometry::Aabb;
    use psurf_simd::photon_bvh::{PLANE_BUILD, PrimBvh};
    let leaves_hold_each_once = |bvh: &PrimBvh<u32>, n: usize, what: &str| {
        let mut seen = vec![0u32; n];
        for node in bvh.nodes().iter().filter(|node| node.prim_count > 0) {
            for p in &bvh.prims[node.first_index as usize..(node.first_index + node.prim_count) as usize] {
                seen[*p as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{what}: leaves hold {seen:?}");
    };
    for scale in [1e30f32, 3e38, f32::MAX] {
        let bvh = PrimBvh::new(
            (0..200).collect(),
            |&i| {
                let c = Vec3::new(i as f32 / 200.0, -(i as f32) / 200.0, 0.5) * scale;
                Aabb {
                    min: c - Vec3::splat(scale * 0.01),
                    max: c + Vec3::splat(scale * 0.01),
                }
            },
            PLANE_BUILD,
        );
        leaves_hold_each_once(&bvh, 200, &format!("scale {scale:e}"));
    }
    let bvh = PrimBvh::new(
        (0..50).collect(),
        |&i| {
            let (lo, hi) = if i == 3 {
                (f32::NEG_INFINITY, f32::INFINITY)
            } else {
                (i as f32, i as f32 + 1.0)
            };
            Aabb {
                min: Vec3::splat(lo),
                max: Vec3::splat(hi),
            }
        },
        PLANE_BUILD,
    );
    leaves_hold_each_once(&bvh, 50, "an infinite box");
}
