//! Single scattering from a point light in unbounded fog: the path tracer's
//! per-pixel means against a quadrature of the exact integral.
//!
//! Along a camera ray o + s d, with the light at p (intensity I):
//!   L = ∫₀^∞ σ_s ρ(cos) I e^{-σ_t (s + r)} / r² ds,   r = |p - o - s d|.
//! With s = s₀ + h tan θ (h the distance from the light to the ray's line)
//! ds / r² = dθ / h, which removes the 1/r² peak:
//!   L = (σ_s I / h) ∫_{θ_a}^{π/2} ρ(cos) e^{-σ_t (s + r)} dθ.
//! The pixel value is this averaged over the pixel's square (a 12×12 grid of
//! Gauss–Legendre nodes per pixel; the integrand is smooth there because the
//! light is outside the view).

#![allow(clippy::needless_range_loop)] // channel loops index several arrays

use psurf_core::pt::{PathClass, PtConfig};
use psurf_tests::{PinholeF64, gauss_legendre, render_passes, scene};

const POS: [f64; 3] = [0.0, 0.0, 4.0];
const LOOK: [f64; 3] = [2.0, 0.3, 0.0];
const FOV: f64 = 40.0;
const W: u32 = 8;
const H: u32 = 6;
const LIGHT: [f64; 3] = [0.0, 0.0, 0.0];
const INTENSITY: f64 = 10.0;

struct Case {
    name: &'static str,
    sigma_s: [f64; 3],
    sigma_a: [f64; 3],
    g: f64,
    seed: u64,
}

fn scene_json(c: &Case) -> String {
    let phase = if c.g == 0.0 {
        r#"{"type": "isotropic"}"#.to_owned()
    } else {
        format!(r#"{{"type": "hg", "g": {}}}"#, c.g)
    };
    format!(
        r#"{{
        "camera": {{"position": {POS:?}, "look_at": {LOOK:?}, "up": [0, 1, 0], "fov_deg": {FOV}, "resolution": [{W}, {H}]}},
        "medium": {{"sigma_s": {:?}, "sigma_a": {:?}, "phase": {phase}}},
        "lights": [{{"type": "point", "position": {LIGHT:?}, "intensity": {INTENSITY}}}]
        }}"#,
        c.sigma_s, c.sigma_a
    )
}

fn hg(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5))
}

/// Exact single-scattered radiance along direction `d` from `POS`, channel `c`.
fn ray_radiance(case: &Case, d: [f64; 3], c: usize) -> f64 {
    let (ss, st) = (case.sigma_s[c], case.sigma_s[c] + case.sigma_a[c]);
    let v = [LIGHT[0] - POS[0], LIGHT[1] - POS[1], LIGHT[2] - POS[2]];
    let s0 = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
    let perp = [v[0] - s0 * d[0], v[1] - s0 * d[1], v[2] - s0 * d[2]];
    let h = (perp[0] * perp[0] + perp[1] * perp[1] + perp[2] * perp[2]).sqrt();
    let theta_a = (-s0 / h).atan();
    let f = |theta: f64| {
        let s = s0 + h * theta.tan();
        let r = h / theta.cos();
        // Light propagates from the light to x, then towards the camera (-d).
        let x = [POS[0] + s * d[0], POS[1] + s * d[1], POS[2] + s * d[2]];
        let wi = [(x[0] - LIGHT[0]) / r, (x[1] - LIGHT[1]) / r, (x[2] - LIGHT[2]) / r];
        let cos = -(wi[0] * d[0] + wi[1] * d[1] + wi[2] * d[2]);
        let e = (-st * (s + r)).exp();
        if e == 0.0 { 0.0 } else { hg(case.g, cos) * e }
    };
    ss * INTENSITY / h * gauss_legendre(f, theta_a, std::f64::consts::FRAC_PI_2, 64)
}

/// The exact pixel value: the radiance averaged over the pixel's square.
fn pixel_reference(case: &Case, px: u32, py: u32) -> [f64; 3] {
    const N: usize = 12;
    // Gauss–Legendre nodes on [0, 1] for the pixel footprint (6 per half).
    let nodes: Vec<(f64, f64)> = {
        let mut v = Vec::new();
        let xs = [
            0.125_233_408_511_468_9,
            0.367_831_498_998_180_2,
            0.587_317_954_286_617_4,
            0.769_902_674_194_304_7,
            0.904_117_256_370_474_9,
            0.981_560_634_246_719_3,
        ];
        let ws = [
            0.249_147_045_813_402_8,
            0.233_492_536_538_354_8,
            0.203_167_426_723_065_9,
            0.160_078_328_543_346_2,
            0.106_939_325_995_318_4,
            0.047_175_336_386_511_8,
        ];
        for k in 0..6 {
            v.push((0.5 - 0.5 * xs[k], 0.5 * ws[k]));
            v.push((0.5 + 0.5 * xs[k], 0.5 * ws[k]));
        }
        v
    };
    assert_eq!(nodes.len(), N);
    let cam = PinholeF64 {
        pos: POS,
        look_at: LOOK,
        up: [0.0, 1.0, 0.0],
        fov_deg: FOV,
        width: W,
        height: H,
    };
    let mut out = [0.0; 3];
    for &(u, wu) in &nodes {
        for &(v, wv) in &nodes {
            let d = cam.dir(px as f64 + u, py as f64 + v);
            for (c, o) in out.iter_mut().enumerate() {
                *o += wu * wv * ray_radiance(case, d, c);
            }
        }
    }
    out
}

fn check(case: Case) {
    let sc = scene(&scene_json(&case));
    let pt = PtConfig::new(PathClass::Single, 16);
    let passes = 64;
    let stats = render_passes(&sc, pt, 64, passes, case.seed);
    let mut worst: f64 = 0.0;
    let mut worst_scaled: f64 = 0.0;
    let mut ref_sum = 0.0;
    for py in 0..H {
        for px in 0..W {
            let i = (py * W + px) as usize;
            let r = pixel_reference(&case, px, py);
            for c in 0..3 {
                let (m, se) = (stats.mean[i][c], stats.se[i][c]);
                assert!(
                    se > 0.0 && se < 0.25 * m,
                    "{}: pixel ({px},{py}) c{c}: s.e. {se} vs mean {m}",
                    case.name
                );
                let z = (m - r[c]) / se;
                worst = worst.max(z.abs());
                // Power check: a 10% error must be visible to this test.
                worst_scaled = worst_scaled.max(((m - 1.1 * r[c]) / se).abs());
                assert!(
                    z.abs() < 4.0,
                    "{} (seed {}): pixel ({px},{py}) channel {c}: mean {m:.6} ± {se:.6}, exact {:.6}, z = {z:.2}",
                    case.name,
                    case.seed,
                    r[c]
                );
                ref_sum += r[c];
            }
        }
    }
    let ref_mean = ref_sum / (3 * W * H) as f64;
    let (m, se) = stats.image_mean();
    let z = (m - ref_mean) / se;
    assert!(
        z.abs() < 4.0,
        "{} (seed {}): image mean {m} ± {se}, exact {ref_mean}, z = {z:.2}",
        case.name,
        case.seed
    );
    assert!(
        worst_scaled > 4.0,
        "{}: the test cannot see a 10% error (max z {worst_scaled})",
        case.name
    );
    eprintln!("{}: max |z| = {worst:.2}, image mean z = {z:.2}", case.name);
}

#[test]
fn single_scattering_point_light_isotropic() {
    check(Case {
        name: "isotropic",
        sigma_s: [0.3; 3],
        sigma_a: [0.05; 3],
        g: 0.0,
        seed: 100,
    });
}

#[test]
fn single_scattering_point_light_hg_forward() {
    check(Case {
        name: "hg g=0.7",
        sigma_s: [0.3; 3],
        sigma_a: [0.05; 3],
        g: 0.7,
        seed: 200,
    });
}

#[test]
fn single_scattering_point_light_chromatic() {
    check(Case {
        name: "chromatic",
        sigma_s: [0.2, 0.4, 0.8],
        sigma_a: [0.05, 0.1, 0.02],
        g: 0.3,
        seed: 300,
    });
}
