//! Whole contributions of the sphere and cone kernels, at medium vertices and
//! at lights, in f32 (the kernels' `Surface::eval`) against the same
//! formulas evaluated in f64 from the primitive's fields with textbook
//! quadratics: C = W · [factors] ρ(ω* · -d) T_cam(s*) / J summed over the
//! roots. Random configurations at unit size and scaled by 2^-14 and 2^17
//! (coefficients scaled inversely); rays whose roots have |cos| < 1e-2
//! against the surface normal are skipped (a root's f32 error grows as
//! 1/cos, and the kernels drop |cos| < 1e-6). Bound: 2e-4 relative per
//! configuration, a few hundred ε of the f32 root and phase evaluations.

use glam::DVec3;
use psurf_core::estimator::cone::ConePrim;
use psurf_core::estimator::light_sphere::LightSpherePrim;
use psurf_core::estimator::light_vertex::Emitter;
use psurf_core::estimator::mis::PathKey;
use psurf_core::estimator::sphere::SpherePrim;
use psurf_core::estimator::{Combine, EstimatorSet, EvalContext, Segment, Surface};
use psurf_core::geometry::{Aabb, Ray};
use psurf_core::medium::Medium;
use psurf_core::phase::Phase;
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;
use psurf_core::scene::Primitive;
use psurf_core::{Rgb, Vec3};

const G: f64 = 0.5;
const KEY: PathKey = PathKey {
    vertex: 0,
    member: 0,
    length: 2,
};

fn hg(cos: f64) -> f64 {
    (1.0 - G * G) / (4.0 * std::f64::consts::PI * (1.0 + G * G - 2.0 * G * cos).powf(1.5))
}

/// Real roots of a s² + b s + c (textbook, f64).
fn roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 || a == 0.0 {
        return Vec::new();
    }
    let q = disc.sqrt();
    vec![(-b - q) / (2.0 * a), (-b + q) / (2.0 * a)]
}

fn unit(rng: &mut Rng) -> DVec3 {
    uniform_sphere(rng.uniform2()).as_dvec3().normalize()
}

/// One random configuration: the f32 value, the f64 value, or `None` where
/// a root is too close to tangent.
type Case = Box<dyn Fn(&mut Rng, f64) -> Option<(f64, f64)>>;

fn medium(scale: f64) -> (Medium, f64) {
    let st = 0.5 / scale;
    (
        Medium::new(
            Vec3::splat((0.4 / scale) as f32),
            Vec3::splat((0.1 / scale) as f32),
            Phase::HenyeyGreenstein { g: G as f32 },
            None,
        ),
        st,
    )
}

/// A random sphere (centre, radius) and a ray (origin, unit direction)
/// aimed inside 0.9 of its radius, at scale `k`.
fn sphere_and_ray(rng: &mut Rng, k: f64) -> (DVec3, f64, DVec3, DVec3) {
    let c = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
    let r = (0.2 + rng.uniform() as f64) * k;
    let o = c + unit(rng) * (1.5 + 2.0 * rng.uniform() as f64) * k;
    let d = (c + unit(rng) * r * 0.9 - o).normalize();
    (c, r, o, d)
}

fn eval32(p: &impl Surface, set: &str, m: &Medium, o: DVec3, d: DVec3, s_max: f64) -> f64 {
    let set = EstimatorSet::parse(set, Combine::Mis, 0.1).unwrap();
    let none: &[Primitive] = &[];
    let ctx = EvalContext {
        set: &set,
        medium: m,
        vertices: &[],
        geometry: none,
    };
    let seg = Segment {
        ray: Ray::new(o.as_vec3(), d.as_vec3()),
        s_min: 0.0,
        s_max: s_max as f32,
        s_enter: 0.0,
    };
    let mut rays = 0;
    let l: Rgb = p.eval(&ctx, &seg, &mut rays);
    l.x as f64
}

fn sphere_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let (c, r, o, d) = sphere_and_ray(rng, k);
        let w2 = unit(rng);
        let s_max = 10.0 * k;
        let prim = SpherePrim {
            center: c.as_vec3(),
            radius: r as f32,
            w2: w2.as_vec3(),
            weight: Rgb::ONE,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        // f64 from the prim's (rounded) fields.
        let (c, r, w2) = (
            prim.center.as_dvec3(),
            prim.radius as f64,
            prim.w2.as_dvec3().normalize(),
        );
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let v = o - c;
        let mut want = 0.0;
        for s in roots(1.0, 2.0 * d.dot(v), v.dot(v) - r * r) {
            if !(s > 0.0 && s < s_max) {
                continue;
            }
            let w1 = (o + d * s - c).normalize();
            let cos = w1.dot(d).abs();
            if cos < 1e-2 {
                return None;
            }
            want += hg(w2.dot(w1)) * hg(-w1.dot(d)) / (r * r * cos) * (-st * s).exp();
        }
        Some((eval32(&prim, "spheres", &m, o, d, s_max), want))
    })
}

fn light_sphere_case(spot: bool) -> Case {
    Box::new(move |rng, k| {
        let (m, st) = medium(k);
        let (c, r, o, d) = sphere_and_ray(rng, k);
        let axis = unit(rng);
        let emitter = if spot {
            Emitter::Spot {
                axis: axis.as_vec3(),
                one_minus_cos: 0.6,
            }
        } else {
            Emitter::Point
        };
        let s_max = 10.0 * k;
        let prim = LightSpherePrim {
            center: c.as_vec3(),
            radius: r as f32,
            weight: Rgb::ONE,
            emitter,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        let (c, r) = (prim.center.as_dvec3(), prim.radius as f64);
        let axis = axis.as_vec3().as_dvec3();
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let v = o - c;
        let mut want = 0.0;
        for s in roots(1.0, 2.0 * d.dot(v), v.dot(v) - r * r) {
            if !(s > 0.0 && s < s_max) {
                continue;
            }
            let w = (o + d * s - c).normalize();
            let cos = w.dot(d).abs();
            // Roots near tangency or near the spot's edge are skipped.
            if cos < 1e-2 || (spot && (w.dot(axis) - 0.4).abs() < 1e-3) {
                return None;
            }
            let pdf = if !spot {
                0.25 / std::f64::consts::PI
            } else if w.dot(axis) >= 0.4 {
                1.0 / (2.0 * std::f64::consts::PI * 0.6)
            } else {
                0.0
            };
            want += pdf * hg(-w.dot(d)) / (r * r * cos) * (-st * s).exp();
        }
        Some((eval32(&prim, "light-spheres", &m, o, d, s_max), want))
    })
}

fn cone_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let apex = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let axis = unit(rng);
        let mu = 2.0 * rng.uniform() as f64 - 1.0;
        let len = (0.5 + 2.0 * rng.uniform() as f64) * k;
        let o = apex + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let target = apex + unit(rng) * len * 0.5;
        let d = (target - o).normalize();
        let s_max = 10.0 * k;
        let prim = ConePrim {
            apex: apex.as_vec3(),
            axis: axis.as_vec3(),
            mu: mu as f32,
            len: len as f32,
            weight: Rgb::ONE,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        let (apex, axis, mu, len) = (
            prim.apex.as_dvec3(),
            prim.axis.as_dvec3().normalize(),
            prim.mu as f64,
            prim.len as f64,
        );
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let v = o - apex;
        // ((v + s d)·a)² = μ² |v + s d|², on the nappe (x·a) μ ≥ 0, t ≤ len.
        let (da, va) = (d.dot(axis), v.dot(axis));
        let mut want = 0.0;
        for s in roots(
            da * da - mu * mu,
            2.0 * (va * da - mu * mu * v.dot(d)),
            va * va - mu * mu * v.dot(v),
        ) {
            let x = v + d * s;
            let t = x.length();
            if !(s > 0.0 && s < s_max && x.dot(axis) * mu >= 0.0 && t <= len) {
                continue;
            }
            let w1 = x / t;
            let n = axis - w1 * mu;
            let cos = n.dot(d).abs() / n.length().max(1e-300);
            if cos < 1e-2 || n.length() < 1e-2 || (t - len).abs() < 1e-3 * len {
                return None;
            }
            want += hg(-w1.dot(d)) / (t * n.dot(d).abs()) * (-st * s).exp();
        }
        Some((eval32(&prim, "cones", &m, o, d, s_max), want))
    })
}

#[test]
fn sphere_and_cone_contributions_match_f64() {
    let cases: [(&str, Case); 4] = [
        ("sphere", sphere_case()),
        ("light sphere (point)", light_sphere_case(false)),
        ("light sphere (spot)", light_sphere_case(true)),
        ("cone", cone_case()),
    ];
    let seed = 11;
    for (name, case) in cases {
        let mut rng = Rng::new(seed, 0);
        let (mut worst, mut checked, mut nonzero) = (0.0f64, 0, 0);
        for trial in 0..3000 {
            let k = [1.0, 2f64.powi(-14), 2f64.powi(17)][trial % 3];
            let Some((got, want)) = case(&mut rng, k) else {
                continue;
            };
            checked += 1;
            if want == 0.0 {
                assert_eq!(got, 0.0, "{name} (seed {seed}, trial {trial}): f32 {got}, f64 0");
                continue;
            }
            nonzero += 1;
            let rel = (got - want).abs() / want.abs();
            worst = worst.max(rel);
            assert!(
                rel < 2e-4,
                "{name} (seed {seed}, trial {trial}, scale {k:e}): f32 {got:e}, f64 {want:e}, relative error {rel:e}"
            );
        }
        eprintln!("{name}: {checked} configurations ({nonzero} with hits), worst relative error {worst:.2e}");
        assert!(nonzero > 500, "{name}: too few configurations with hits ({nonzero})");
    }
}
