//! Single scattering from a point light, a spot light and a quad light in
//! unbounded fog:
//! the per-pixel means of the path tracer and of photon spheres at the light
//! (`light-spheres`) against a quadrature of the exact integral.
//!
//! Along a camera ray o + s d, with the light at p (intensity I):
//!   L = ∫₀^∞ σ_s ρ(cos) I e^{-σ_t (s + r)} / r² ds,   r = |p - o - s d|.
//! With s = s₀ + h tan θ (h the distance from the light to the ray's line)
//! ds / r² = dθ / h, which removes the 1/r² peak:
//!   L = (σ_s I / h) ∫_{θ_a}^{π/2} ρ(cos) e^{-σ_t (s + r)} dθ.
//! For a spot light the θ range is split where the ray crosses the cone
//! (a quadratic in s), and only the parts inside it are integrated, so the
//! integrand stays smooth on every piece. The pixel value is this averaged
//! over the pixel's square (a 12×12 grid of Gauss–Legendre nodes per pixel;
//! the per-ray radiance is smooth there because the light is outside the
//! view and the crossings move smoothly with the ray).

//!
//! `PSURF_SS_PASSES` (default 64) sets the passes per check, to look at a
//! borderline z-score with more samples by hand.

#![allow(clippy::needless_range_loop)] // channel loops index several arrays

use psurf::render::RenderSettings;
use psurf_core::estimator::Combine;
use psurf_core::pt::{PathClass, PtConfig};
use psurf_tests::{PinholeF64, gauss_legendre, photon_settings, render_passes_with, scene};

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
    /// A spot light's unit axis and cone half-angle in degrees; `None`: a point light.
    spot: Option<([f64; 3], f64)>,
    /// The light is the quad light [`QUAD`] instead.
    quad: bool,
    seed: u64,
}

/// The quad light of the quad cases: corner, edges (emitting along
/// edge_u × edge_v = +x, towards the view, from outside it) and radiance.
const QUAD: ([f64; 3], [f64; 3], [f64; 3], f64) = ([-1.5, -0.3, -0.3], [0.0, 0.6, 0.0], [0.0, 0.0, 0.6], 20.0);

/// The spot light of the spot cases: along the view direction, 40°
/// half-angle, so that every camera ray enters the cone (far along a ray the
/// direction from the light tends to the ray's own) and crosses its edge.
const SPOT: ([f64; 3], f64) = ([0.446_229_8, 0.066_934_5, -0.892_459_6], 40.0);

fn scene_json(c: &Case) -> String {
    let light = match c.spot {
        _ if c.quad => format!(
            r#"{{"type": "quad", "corner": {:?}, "edge_u": {:?}, "edge_v": {:?}, "radiance": {}}}"#,
            QUAD.0, QUAD.1, QUAD.2, QUAD.3
        ),
        None => format!(r#"{{"type": "point", "position": {LIGHT:?}, "intensity": {INTENSITY}}}"#),
        Some((axis, cone)) => format!(
            r#"{{"type": "spot", "position": {LIGHT:?}, "direction": {axis:?}, "intensity": {INTENSITY}, "cone_deg": {cone}}}"#
        ),
    };
    let phase = if c.g == 0.0 {
        r#"{"type": "isotropic"}"#.to_owned()
    } else {
        format!(r#"{{"type": "hg", "g": {}}}"#, c.g)
    };
    format!(
        r#"{{
        "camera": {{"position": {POS:?}, "look_at": {LOOK:?}, "up": [0, 1, 0], "fov_deg": {FOV}, "resolution": [{W}, {H}]}},
        "medium": {{"sigma_s": {:?}, "sigma_a": {:?}, "phase": {phase}}},
        "lights": [{light}]
        }}"#,
        c.sigma_s, c.sigma_a
    )
}

fn hg(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5))
}

/// Single-scattered radiance from the quad light along direction `d` from
/// `POS`, channel `c`: Gauss–Legendre over the distance along the ray (to 40
/// units, where e^{-σ_t s} < 1e-6 here; 192 nodes) and over the quad's two
/// edges (16 × 16 nodes; the light is at least a unit from every camera
/// ray, so the integrand is smooth):
///   L = ∫ σ_s e^{-σ_t s} ∫_A L_e cos θ_l ρ(ω_l · -d) e^{-σ_t r} / r² dA ds.
fn quad_ray_radiance(case: &Case, d: [f64; 3], c: usize) -> f64 {
    let (ss, st) = (case.sigma_s[c], case.sigma_s[c] + case.sigma_a[c]);
    let (corner, eu, ev, le) = QUAD;
    let n = {
        let x = [
            eu[1] * ev[2] - eu[2] * ev[1],
            eu[2] * ev[0] - eu[0] * ev[2],
            eu[0] * ev[1] - eu[1] * ev[0],
        ];
        let l = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        (l, [x[0] / l, x[1] / l, x[2] / l])
    };
    let (area, n) = n;
    let at_s = |s: f64| {
        let x = [POS[0] + s * d[0], POS[1] + s * d[1], POS[2] + s * d[2]];
        let over_quad = |u: f64| {
            gauss_legendre(
                |v: f64| {
                    let y = [
                        corner[0] + u * eu[0] + v * ev[0],
                        corner[1] + u * eu[1] + v * ev[1],
                        corner[2] + u * eu[2] + v * ev[2],
                    ];
                    let w = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
                    let r2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
                    let r = r2.sqrt();
                    let wl = [w[0] / r, w[1] / r, w[2] / r];
                    let cos_l = n[0] * wl[0] + n[1] * wl[1] + n[2] * wl[2];
                    if cos_l <= 0.0 {
                        return 0.0;
                    }
                    let cos = -(wl[0] * d[0] + wl[1] * d[1] + wl[2] * d[2]);
                    cos_l * hg(case.g, cos) * (-st * r).exp() / r2
                },
                0.0,
                1.0,
                2,
            )
        };
        area * gauss_legendre(over_quad, 0.0, 1.0, 2) * (-st * s).exp()
    };
    ss * le * gauss_legendre(at_s, 0.0, 40.0, 24)
}

/// Exact single-scattered radiance along direction `d` from `POS`, channel `c`.
fn ray_radiance(case: &Case, d: [f64; 3], c: usize) -> f64 {
    if case.quad {
        return quad_ray_radiance(case, d, c);
    }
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
    let theta_of = |s: f64| ((s - s0) / h).atan();
    let integral = match case.spot {
        None => gauss_legendre(f, theta_a, std::f64::consts::FRAC_PI_2, 64),
        Some((a, cone)) => {
            // Crossings of the ray s ≥ 0 with the cone (x - p)·a = cos(cone) |x - p|.
            let c2 = cone.to_radians().cos().powi(2);
            let w = [POS[0] - LIGHT[0], POS[1] - LIGHT[1], POS[2] - LIGHT[2]];
            let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
            let (wa, da, wd, ww) = (dot(w, a), dot(d, a), dot(w, d), dot(w, w));
            let qa = da * da - c2;
            let qb = 2.0 * (wa * da - c2 * wd);
            let qc = wa * wa - c2 * ww;
            let mut cuts = vec![0.0];
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 && qa != 0.0 {
                for r in [(-qb - disc.sqrt()) / (2.0 * qa), (-qb + disc.sqrt()) / (2.0 * qa)] {
                    if r > 0.0 {
                        cuts.push(r);
                    }
                }
            }
            cuts.sort_by(f64::total_cmp);
            cuts.push(f64::INFINITY);
            let inside = |s: f64| {
                let x = [w[0] + s * d[0], w[1] + s * d[1], w[2] + s * d[2]];
                let xa = dot(x, a);
                xa > 0.0 && xa * xa >= c2 * dot(x, x)
            };
            let mut sum = 0.0;
            for k in 0..cuts.len() - 1 {
                let (lo, hi) = (cuts[k], cuts[k + 1]);
                let mid = if hi.is_finite() { 0.5 * (lo + hi) } else { lo + 1.0 + lo };
                if inside(mid) {
                    let (t0, t1) = (
                        theta_of(lo),
                        if hi.is_finite() {
                            theta_of(hi)
                        } else {
                            std::f64::consts::FRAC_PI_2
                        },
                    );
                    sum += gauss_legendre(f, t0, t1, 64);
                }
            }
            sum
        }
    };
    ss * INTENSITY / h * integral
}

/// The exact pixel value: the radiance averaged over the pixel's square.
fn pixel_reference(case: &Case, px: u32, py: u32) -> [f64; 3] {
    if case.quad {
        // 4 × 4 Gauss–Legendre rays per pixel: the quad's 5D integral is
        // costlier, and its radiance varies slowly across a pixel.
        let xs = [0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
        let ws = [0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
        let mut nodes = Vec::new();
        for k in 0..2 {
            nodes.push((0.5 - 0.5 * xs[k], 0.5 * ws[k]));
            nodes.push((0.5 + 0.5 * xs[k], 0.5 * ws[k]));
        }
        return pixel_average(case, px, py, &nodes);
    }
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
    pixel_average(case, px, py, &nodes)
}

/// The radiance averaged over pixel (px, py) with the product rule of the
/// 1D nodes `nodes` (position in [0, 1], weight).
fn pixel_average(case: &Case, px: u32, py: u32, nodes: &[(f64, f64)]) -> [f64; 3] {
    let cam = PinholeF64 {
        pos: POS,
        look_at: LOOK,
        up: [0.0, 1.0, 0.0],
        fov_deg: FOV,
        width: W,
        height: H,
    };
    // A gray medium gives every channel the same radiance.
    let gray = case.sigma_s.iter().all(|&v| v == case.sigma_s[0]) && case.sigma_a.iter().all(|&v| v == case.sigma_a[0]);
    let mut out = [0.0; 3];
    for &(u, wu) in nodes {
        for &(v, wv) in nodes {
            let d = cam.dir(px as f64 + u, py as f64 + v);
            if gray {
                let l = ray_radiance(case, d, 0);
                out.iter_mut().for_each(|o| *o += wu * wv * l);
            } else {
                for (c, o) in out.iter_mut().enumerate() {
                    *o += wu * wv * ray_radiance(case, d, c);
                }
            }
        }
    }
    out
}

/// What renders the checked image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Method {
    /// The path tracer (equiangular sampling MIS-combined with free flight
    /// at point and spot lights), 64 spp per pass (256 for the spot and the
    /// quad).
    Pt,
    /// The path tracer with free-flight sampling alone (`--equiangular off`).
    PtFreeFlight,
    /// A photon estimator set `--only` (MIS), 400 photon paths (1600 for
    /// the spot and the quad) times the second field and 4 spp per pass.
    Photons(&'static str, u32),
}

/// The light-vertex estimators at every light.
const LIGHT_VERTEX: [&str; 3] = ["light-spheres", "light-cones", "light-spheres+light-cones"];

/// The light planes at the quad light, alone and in the paper's sets, with
/// a budget factor: the quad's edge_v runs almost along the camera rays, so
/// `vt-planes` are near their singular configuration (ω ∥ the plane's
/// edge × d), and `uv-planes` see the light nearly edge-on.
const LIGHT_PLANES: [(&str, u32); 11] = [
    ("ut-planes", 1),
    ("vt-planes", 16),
    ("uv-planes", 4),
    ("ua-planes", 4),
    ("ua-planes-cmis", 4),
    ("ua-planes-smis", 4),
    ("ut-planes+vt-planes+uv-planes", 1),
    ("ua-planes-cmis+uv-planes", 4),
    // The paper's ratio of rotated to (u, v) primitives, and a member alone
    // on half the photon paths.
    ("ua-planes-cmis@0.3+uv-planes@0.7", 4),
    ("ut-planes@0.5", 4),
    ("ut-planes+vt-planes+uv-planes+light-spheres+light-cones", 1),
];

fn check(case: Case) {
    let refs: Vec<[f64; 3]> = (0..W * H).map(|i| pixel_reference(&case, i % W, i / W)).collect();
    check_with(&case, &refs, Method::Pt, 0);
    if !case.quad {
        check_with(&case, &refs, Method::PtFreeFlight, 100);
    }
    let planes: &[(&str, u32)] = if case.quad { &LIGHT_PLANES } else { &[] };
    let sets = LIGHT_VERTEX.iter().map(|s| (*s, 1)).chain(planes.iter().copied());
    for (k, (spec, budget)) in sets.enumerate() {
        check_with(&case, &refs, Method::Photons(spec, budget), k as u64 + 1);
    }
}

/// Checks `method`'s render of `case` against the exact pixel values `refs`.
fn check_with(case: &Case, refs: &[[f64; 3]], method: Method, index: u64) {
    let sc = scene(&scene_json(case));
    let pt = PtConfig::new(PathClass::Single, 16);
    let passes = std::env::var("PSURF_SS_PASSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    // The spot's images are dimmer (its cone is reached farther along the
    // rays): 4x the samples, so that a 10% error stays visible.
    let k = if case.spot.is_some() || case.quad { 4 } else { 1 };
    let settings = match method {
        Method::Pt => RenderSettings::pt(pt, 64 * k, 0),
        Method::PtFreeFlight => RenderSettings::pt(
            PtConfig {
                equiangular: false,
                ..pt
            },
            64 * k,
            0,
        ),
        Method::Photons(spec, budget) => photon_settings(pt, spec, Combine::Mis, 400 * k * budget, 4),
    };
    let seed = case.seed + index * 1000;
    let stats = render_passes_with(&sc, &settings, passes, seed);
    let label = format!("{} / {method:?}", case.name);
    let mut worst: f64 = 0.0;
    let mut worst_scaled: f64 = 0.0;
    let mut ref_sum = 0.0;
    // Pixels below 1% of the brightest (a spot's cone reached only far
    // along the ray, through thousands of times more extinction) carry too
    // little to test one by one; they count in the image mean.
    let bright = 0.01 * refs.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
    for py in 0..H {
        for px in 0..W {
            let i = (py * W + px) as usize;
            let r = refs[i];
            for c in 0..3 {
                let (m, se) = (stats.mean[i][c], stats.se[i][c]);
                ref_sum += r[c];
                if r[c] < bright {
                    continue;
                }
                assert!(
                    se > 0.0 && se < 0.25 * m,
                    "{label}: pixel ({px},{py}) c{c}: s.e. {se} vs mean {m}"
                );
                let z = (m - r[c]) / se;
                worst = worst.max(z.abs());
                // Power check: a 10% error must be visible to this test.
                worst_scaled = worst_scaled.max(((m - 1.1 * r[c]) / se).abs());
                assert!(
                    z.abs() < 4.0,
                    "{label} (seed {seed}): pixel ({px},{py}) channel {c}: mean {m:.6} ± {se:.6}, exact {:.6}, z = {z:.2}",
                    r[c]
                );
            }
        }
    }
    let ref_mean = ref_sum / (3 * W * H) as f64;
    let (m, se) = stats.image_mean();
    let z = (m - ref_mean) / se;
    assert!(
        z.abs() < 4.0,
        "{label} (seed {seed}): image mean {m} ± {se}, exact {ref_mean}, z = {z:.2}"
    );
    assert!(
        worst_scaled > 4.0,
        "{label}: the test cannot see a 10% error (max z {worst_scaled})"
    );
    eprintln!("{label}: max |z| = {worst:.2}, image mean z = {z:.2}, power {worst_scaled:.1}");
}

#[test]
fn single_scattering_point_light_isotropic() {
    check(Case {
        name: "isotropic",
        sigma_s: [0.3; 3],
        sigma_a: [0.05; 3],
        g: 0.0,
        spot: None,
        quad: false,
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
        spot: None,
        quad: false,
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
        spot: None,
        quad: false,
        seed: 300,
    });
}

#[test]
fn single_scattering_spot_light_isotropic() {
    check(Case {
        name: "spot, isotropic",
        sigma_s: [0.3; 3],
        sigma_a: [0.05; 3],
        g: 0.0,
        spot: Some(SPOT),
        quad: false,
        seed: 400,
    });
}

#[test]
fn single_scattering_spot_light_hg_forward() {
    check(Case {
        name: "spot, hg g=0.7",
        sigma_s: [0.3; 3],
        sigma_a: [0.05; 3],
        g: 0.7,
        spot: Some(SPOT),
        quad: false,
        seed: 500,
    });
}

#[test]
fn single_scattering_quad_light_hg_forward() {
    check(Case {
        name: "quad, hg g=0.5",
        sigma_s: [0.3; 3],
        sigma_a: [0.05; 3],
        g: 0.5,
        spot: None,
        quad: true,
        seed: 600,
    });
}
