//! Whole contributions of the sphere, cone, disk, cylinder, hyperboloid and toroid kernels, the
//! (t_1, t_2)-plane, the light spheres and cones, the quad-light planes,
//! uv-surfaces, and the biased beams and points, in f32 (the kernels' `Surface::eval`) against the same
//! formulas evaluated in f64 from the primitive's fields with textbook
//! quadratics: C = W · [factors] ρ(ω* · -d) T_cam(s*) / J summed over the
//! roots. Random configurations at unit size and scaled by 2^-14 and 2^17
//! (coefficients scaled inversely); rays whose roots have |cos| < 1e-2
//! against the surface normal are skipped (a root's f32 error grows as
//! 1/cos, and the kernels drop |cos| < 1e-6), and so are planes crossed at
//! |det| < 1e-2 of their edge lengths or within 1e-4 of an edge, and
//! uv-surface crossings whose emission cosine is below 1e-2 (the value is ∝
//! that cosine, whose f32 error is that of the normal). Bound: 2e-4 relative per
//! configuration, a few hundred ε of the f32 root and phase evaluations.

use glam::DVec3;
use psurf_core::estimator::LightPlane;
use psurf_core::estimator::beam::BeamPrim;
use psurf_core::estimator::cone::ConePrim;
use psurf_core::estimator::cylinder::CylinderPrim;
use psurf_core::estimator::disk::DiskPrim;
use psurf_core::estimator::hyperboloid::HyperboloidPrim;
use psurf_core::estimator::light_cone::LightConePrim;
use psurf_core::estimator::light_plane::LightPlanePrim;
use psurf_core::estimator::light_sphere::LightSpherePrim;
use psurf_core::estimator::light_vertex::{Emitter, QuadLight};
use psurf_core::estimator::mis::PathKey;
use psurf_core::estimator::plane::{self, PlanePrim};
use psurf_core::estimator::plane::{PLANE_MIN_SIN, PlaneHot};
use psurf_core::estimator::point::PointPrim;
use psurf_core::estimator::sphere::SpherePrim;
use psurf_core::estimator::uv_surface::UvSurfacePrim;
use psurf_core::estimator::{Combine, EstimatorSet, EvalContext, Segment, Surface};
use psurf_core::geometry::{Aabb, Ray};
use psurf_core::medium::Medium;
use psurf_core::phase::Phase;
use psurf_core::photon::{PhotonVertex, VertexKind};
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
    eval32_with(p, set, m, &[], o, d, s_max)
}

/// `p`'s f32 value (first channel) on the segment (0, s_max) of `o + s d`,
/// in a one-member set with the photon vertices `vertices` and no occluders.
fn eval32_with(
    p: &impl Surface,
    set: &str,
    m: &Medium,
    vertices: &[PhotonVertex],
    o: DVec3,
    d: DVec3,
    s_max: f64,
) -> f64 {
    in_context(set, m, vertices, o, d, s_max, |ctx, seg, rays| {
        p.eval(ctx, seg, rays).x as f64
    })
}

/// Runs `f` with an evaluation context (the one-member set `set`, `m`,
/// `vertices`, no occluders) and the segment (0, s_max) of `o + s d`.
fn in_context<R>(
    set: &str,
    m: &Medium,
    vertices: &[PhotonVertex],
    o: DVec3,
    d: DVec3,
    s_max: f64,
    f: impl FnOnce(&EvalContext<'_, [Primitive]>, &Segment, &mut u64) -> R,
) -> R {
    let set = EstimatorSet::parse(set, Combine::Mis, 0.1).unwrap();
    let none: &[Primitive] = &[];
    let ctx = EvalContext {
        set: &set,
        medium: m,
        vertices,
        geometry: none,
    };
    let seg = Segment {
        ray: Ray::new(o.as_vec3(), d.as_vec3()),
        s_min: 0.0,
        s_max: s_max as f32,
        s_enter: 0.0,
    };
    let mut rays = 0;
    f(&ctx, &seg, &mut rays)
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

/// A random cone (apex, axis, cosine, slant length) and a ray aimed at it,
/// at scale `k`.
fn cone_and_ray(rng: &mut Rng, k: f64) -> (DVec3, DVec3, f64, f64, DVec3, DVec3) {
    let apex = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
    let axis = unit(rng);
    let mu = 2.0 * rng.uniform() as f64 - 1.0;
    let len = (0.5 + 2.0 * rng.uniform() as f64) * k;
    let o = apex + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
    let d = (apex + unit(rng) * len * 0.5 - o).normalize();
    (apex, axis, mu, len, o, d)
}

/// The cone's f64 value: Σ over crossings of ρ(ω · -d) T_cam / (t |(a - μ ω)·d|)
/// from the prim's (rounded) fields; `None` near tangency, the rim or a needle.
#[allow(clippy::too_many_arguments)]
fn cone_reference(apex: Vec3, axis: Vec3, mu: f32, len: f32, o: DVec3, d: DVec3, s_max: f64, st: f64) -> Option<f64> {
    let (apex, axis, mu, len) = (apex.as_dvec3(), axis.as_dvec3().normalize(), mu as f64, len as f64);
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
    Some(want)
}

fn cone_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let (apex, axis, mu, len, o, d) = cone_and_ray(rng, k);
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
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let want = cone_reference(prim.apex, prim.axis, prim.mu, prim.len, o, d, s_max, st)?;
        Some((eval32(&prim, "cones", &m, o, d, s_max), want))
    })
}

/// A light cone at a point light: the cone kernel with the survival form
/// and weight of the light cones (W = 1 here).
fn light_cone_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let (apex, axis, mu, len, o, d) = cone_and_ray(rng, k);
        let s_max = 10.0 * k;
        let prim = LightConePrim {
            apex: apex.as_vec3(),
            axis: axis.as_vec3(),
            mu: mu as f32,
            len: len as f32,
            near: 0.0,
            weight: Rgb::ONE,
            emitter: Emitter::Point,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let want = cone_reference(prim.apex, prim.axis, prim.mu, prim.len, o, d, s_max, st)?;
        Some((eval32(&prim, "light-cones", &m, o, d, s_max), want))
    })
}

/// Where the line `org + s d` crosses the plane `o + a e_a + b e_b`, in f64
/// by Cramer's rule: (a, b, s); `None` where the test skips the
/// configuration (|det| below 1e-2 of the edge lengths, or a or b within
/// 1e-4 of an edge).
fn parallelogram_crossing(o: DVec3, ea: DVec3, eb: DVec3, org: DVec3, d: DVec3) -> Option<(f64, f64, f64)> {
    let det = ea.dot(d.cross(eb));
    if det.abs() < 1e-2 * ea.length() * eb.length() {
        return None;
    }
    let tv = org - o;
    let a = tv.dot(d.cross(eb)) / det;
    let qv = tv.cross(ea);
    let b = d.dot(qv) / det;
    let s = eb.dot(qv) / det;
    (![a, 1.0 - a, b, 1.0 - b].iter().any(|x| x.abs() < 1e-4)).then_some((a, b, s))
}

/// (1/π) ∫_0^π L_α(x) |(e_α × ω)·d| dα by a 20 000-angle midpoint sum of
/// f64 chords of the quad (corner, edges) through x.
fn mean_chord_jacobian64(c: DVec3, eu: DVec3, ev: DVec3, x: DVec3, w: DVec3, d: DVec3) -> f64 {
    let n = eu.cross(ev).normalize();
    let uh = eu.normalize();
    let wh = n.cross(uh);
    let corners = [c, c + eu, c + eu + ev, c + ev];
    let m = w.cross(d);
    let steps = 20_000;
    let mut sum = 0.0;
    for k in 0..steps {
        let a = (k as f64 + 0.5) / steps as f64 * std::f64::consts::PI;
        let e = uh * a.cos() + wh * a.sin();
        // Distance from x along ±e to the boundary: the nearest edge line in
        // front, over the edges' outward in-plane normals.
        let exit = |e: DVec3| {
            (0..4)
                .filter_map(|i| {
                    let (p, q) = (corners[i], corners[(i + 1) % 4]);
                    let out = (q - p).cross(n).normalize();
                    let ne = out.dot(e);
                    (ne > 0.0).then(|| (p - x).dot(out) / ne)
                })
                .fold(f64::INFINITY, f64::min)
        };
        sum += (exit(e) + exit(-e)) * e.dot(m).abs();
    }
    sum / steps as f64
}

/// A quad-light plane of form `form` built as `light_plane::build` does, and
/// a ray aimed at it; f64: the ray–parallelogram crossing by Cramer's rule
/// and the estimator's denominator from the quad (for `ua-planes-smis` the
/// mean over rotations by numerical integration).
fn light_plane_case(form: LightPlane) -> Case {
    Box::new(move |rng, k| {
        let (m, st) = medium(k);
        let corner = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let eu = unit(rng) * (0.3 + rng.uniform() as f64) * k;
        let ev = {
            let v = unit(rng);
            (v - eu * (v.dot(eu) / eu.length_squared())).normalize() * (0.3 + rng.uniform() as f64) * k
        };
        let q = QuadLight::new(corner.as_vec3(), eu.as_vec3(), ev.as_vec3());
        let mut w = unit(rng);
        if w.dot(q.normal.as_dvec3()) < 0.0 {
            w = -w;
        }
        let w32 = w.as_vec3();
        let t_hat = (0.5 + 2.0 * rng.uniform() as f64) * k;
        let [u, v] = rng.uniform2();
        let xl = q.corner + q.edge_u * u + q.edge_v * v;
        let (o, e_a, e_b, chord) = match form {
            LightPlane::Ut => (q.corner + q.edge_v * v, q.edge_u, w32 * t_hat as f32, 0.0),
            LightPlane::Uv => (q.corner + w32 * t_hat as f32, q.edge_u, q.edge_v, 0.0),
            _ => {
                let (p1, e) = q.chord(xl, rng.uniform() * std::f32::consts::PI);
                (p1, e, w32 * t_hat as f32, e.length())
            }
        };
        let prim = LightPlanePrim {
            hot: PlaneHot {
                o,
                e_a,
                e_b,
                min_det: PLANE_MIN_SIN * e_a.length() * e_b.length(),
            },
            dir: w32,
            t_hat: t_hat as f32,
            chord,
            weight: Rgb::ONE,
            light: q,
            form,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        // A ray from outside through a random point of the parallelogram.
        let (o64, ea, eb) = (o.as_dvec3(), e_a.as_dvec3(), e_b.as_dvec3());
        let target = o64 + ea * rng.uniform() as f64 + eb * rng.uniform() as f64;
        let org = target + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let (org, d) = (
            org.as_vec3().as_dvec3(),
            (target - org).normalize().as_vec3().as_dvec3().normalize(),
        );
        let s_max = 10.0 * k;
        // o + a e_a + b e_b = org + s d.
        let (a, b, s) = parallelogram_crossing(o64, ea, eb, org, d)?;
        let mut want = 0.0;
        if (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) && s > 0.0 && s < s_max {
            let (c, eu, ev, w) = (
                q.corner.as_dvec3(),
                q.edge_u.as_dvec3(),
                q.edge_v.as_dvec3(),
                w32.as_dvec3(),
            );
            let y = org + d * s;
            let t = if form == LightPlane::Uv {
                t_hat as f32 as f64
            } else {
                b * t_hat as f32 as f64
            };
            let x = y - w * t;
            let denom = match form {
                LightPlane::Ut => eu.cross(w).dot(d).abs(),
                LightPlane::Uv => eu.cross(ev).dot(d).abs(),
                LightPlane::Ua => ea.cross(w).dot(d).abs(),
                LightPlane::UaCmis => {
                    let mm = w.cross(d);
                    let n = eu.cross(ev).normalize();
                    chord as f64 * 2.0 / std::f64::consts::PI * (mm - n * n.dot(mm)).length()
                }
                _ => mean_chord_jacobian64(c, eu, ev, x, w, d),
            };
            want = hg(-w.dot(d)) / denom * (-st * s).exp();
        }
        Some((eval32(&prim, form.name(), &m, org, d, s_max), want))
    })
}

/// A uv-surface: the sphere light moved by t̂ ω; only crossings where the
/// moved point emits into ω count.
fn uv_surface_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let (c, r, o, d) = sphere_and_ray(rng, k);
        let w = unit(rng);
        let t_hat = (0.5 + rng.uniform() as f64) * k;
        let s_max = 10.0 * k;
        let prim = UvSurfacePrim {
            light_center: (c - w * t_hat).as_vec3(),
            radius: r as f32,
            dir: w.as_vec3(),
            t_hat: t_hat as f32,
            weight: Rgb::ONE,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        let (c, r, w) = (prim.center().as_dvec3(), prim.radius as f64, prim.dir.as_dvec3());
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let v = o - c;
        let mut want = 0.0;
        for s in roots(1.0, 2.0 * d.dot(v), v.dot(v) - r * r) {
            if !(s > 0.0 && s < s_max) {
                continue;
            }
            let n = (o + d * s - c).normalize();
            let (cos, jac) = (n.dot(w), n.dot(d).abs());
            if jac < 1e-2 || cos.abs() < 1e-2 {
                return None;
            }
            if cos > 0.0 {
                want += cos * hg(-w.dot(d)) / jac * (-st * s).exp();
            }
        }
        Some((eval32(&prim, "uv-surfaces", &m, o, d, s_max), want))
    })
}

/// A half-disk of centre x_1, axis ω_2 and radius t̂_1 (W = 1):
/// C = ρ(ω_2 · ω_1) ρ(ω_1 · -d) T_cam / (t_1 |(ω_2 × ω_1)·d| / sin² θ_1).
fn disk_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let (c, r, o, _) = sphere_and_ray(rng, k);
        let axis = unit(rng);
        let w1 = unit(rng);
        let normal = axis.cross(w1).normalize();
        let e_phi = normal.cross(axis).normalize();
        let prim = DiskPrim {
            center: c.as_vec3(),
            axis: axis.as_vec3(),
            e_phi: e_phi.as_vec3(),
            normal: normal.as_vec3(),
            radius: r as f32,
            weight: Rgb::ONE,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        // Aim at a point of the half-disk.
        let (c, axis, e_phi, normal, r) = (
            prim.center.as_dvec3(),
            prim.axis.as_dvec3(),
            prim.e_phi.as_dvec3(),
            prim.normal.as_dvec3(),
            prim.radius as f64,
        );
        let (ra, rb) = (rng.uniform() as f64, 2.0 * rng.uniform() as f64 - 1.0);
        let target = c + (e_phi * ra + axis * rb).normalize() * r * rng.uniform() as f64;
        let d = (target - o).normalize();
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let s_max = 10.0 * k;
        // The hit's f32 error along the plane is ε |o - c| / |n·d|, and the
        // direction x / t_1 divides it by t_1 and the Jacobian's sin² θ
        // multiplies it: configurations with |n·d| < 0.1, t_1 < 0.1 r or
        // sin θ < 0.1 are skipped.
        if normal.dot(d).abs() < 0.1 {
            return None;
        }
        let s = (c - o).dot(normal) / d.dot(normal);
        let x = o + d * s - c;
        let t1 = x.length();
        let mut want = 0.0;
        if s > 0.0 && s < s_max && x.dot(e_phi) >= 0.0 && t1 <= r {
            if (t1 - r).abs() < 1e-4 * r || x.dot(e_phi).abs() < 1e-4 * r || t1 < 0.1 * r {
                return None;
            }
            let w = x / t1;
            let cr = axis.cross(w);
            if cr.length() < 0.1 {
                return None;
            }
            let jac = t1 * cr.dot(d).abs() / cr.length_squared();
            want = hg(axis.dot(w)) * hg(-w.dot(d)) / jac * (-st * s).exp();
        }
        Some((eval32(&prim, "disks", &m, o, d, s_max), want))
    })
}

/// A cylinder about the segment x_2 + t_2 ω_2, t_2 ∈ [0, t_max], at polar
/// cosine μ and slant t̂_1 (W = 1): C = ρ(ω_1 · -d) T_cam / (t̂_1 |(ω_1 - μ ω_2)·d|).
fn cylinder_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let base = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let axis = unit(rng);
        let mu = 2.0 * rng.uniform() as f64 - 1.0;
        let len1 = (0.3 + rng.uniform() as f64) * k;
        let t2_max = (0.5 + 2.0 * rng.uniform() as f64) * k;
        let prim = CylinderPrim {
            base: base.as_vec3(),
            axis: axis.as_vec3(),
            mu: mu as f32,
            len1: len1 as f32,
            radius: (len1 * (1.0 - mu * mu).sqrt()) as f32,
            t2_min: 0.0,
            t2_max: t2_max as f32,
            weight: Rgb::ONE,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            key: KEY,
        };
        let (p, a, mu, len1, r, t2_max) = (
            prim.base.as_dvec3(),
            prim.axis.as_dvec3().normalize(),
            prim.mu as f64,
            prim.len1 as f64,
            prim.radius as f64,
            prim.t2_max as f64,
        );
        let target = p + a * (t2_max * rng.uniform() as f64 + len1 * mu) + unit(rng) * r * 0.5;
        let o = target + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let d = (target - o).normalize();
        let (o, d) = (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3().normalize());
        let s_max = 10.0 * k;
        let v = o - p;
        let (vp, dp) = (v - a * v.dot(a), d - a * d.dot(a));
        let mut want = 0.0;
        for s in roots(dp.dot(dp), 2.0 * vp.dot(dp), vp.dot(vp) - r * r) {
            let x = v + d * s;
            let h = x.dot(a);
            let t2 = h - len1 * mu;
            if !(s > 0.0 && s < s_max && t2 >= 0.0 && t2 <= t2_max) {
                continue;
            }
            if t2.abs() < 1e-4 * k || (t2 - t2_max).abs() < 1e-4 * k {
                return None;
            }
            let w1 = (x - a * t2) / len1;
            let n = w1 - a * mu;
            if n.length() < 1e-2 || n.dot(d).abs() < 1e-2 * n.length() {
                return None;
            }
            want += hg(-w1.dot(d)) / (len1 * n.dot(d).abs()) * (-st * s).exp();
        }
        Some((eval32(&prim, "cylinders", &m, o, d, s_max), want))
    })
}

/// A (t_1, t_2)-plane: the corner x_2 and edges t̂_2 ω_2, t̂_1 ω_1 (W = 1):
/// C = ρ(ω_1 · -d) T_cam / |(ω_2 × ω_1)·d| (the plane shade needs no photon
/// vertex for i = 2, j = 1).
fn plane_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let o0 = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let (w2, w1) = (unit(rng), unit(rng));
        let (la, lb) = ((0.3 + rng.uniform() as f64) * k, (0.3 + rng.uniform() as f64) * k);
        let prim = PlanePrim {
            o: o0.as_vec3(),
            e_a: (w2 * la).as_vec3(),
            e_b: (w1 * lb).as_vec3(),
            a0: 0.0,
            len_a: la as f32,
            len_b: lb as f32,
            weight: Rgb::ONE,
            key: KEY,
        };
        let (o64, ea, eb) = (prim.o.as_dvec3(), prim.e_a.as_dvec3(), prim.e_b.as_dvec3());
        let target = o64 + ea * rng.uniform() as f64 + eb * rng.uniform() as f64;
        let org = target + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let (org, d) = (
            org.as_vec3().as_dvec3(),
            (target - org).normalize().as_vec3().as_dvec3().normalize(),
        );
        let s_max = 10.0 * k;
        let (a, b, s) = parallelogram_crossing(o64, ea, eb, org, d)?;
        let mut want = 0.0;
        if (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) && s > 0.0 && s < s_max {
            let (e2, e1) = (ea.normalize(), eb.normalize());
            want = hg(-e1.dot(d)) / e2.cross(e1).dot(d).abs() * (-st * s).exp();
        }
        let got = in_context("planes", &m, &[], org, d, s_max, |ctx, seg, rays| {
            plane::intersect(&prim.hot(), &seg.ray, seg.s_min, seg.s_max)
                .map_or(0.0, |hit| plane::shade(ctx, &prim, hit, seg, rays).x as f64)
        });
        Some((got, want))
    })
}

/// A beam p0 + v ω, v ∈ [0, len], with a 1D kernel of radius r (W = 1):
/// C = ρ(ω · -d) T_cam(s) / sin θ where the lines pass within r, at the
/// closest approach; configurations within 1e-3 of the kernel's or the
/// beam's ends, or with sin θ < 1e-2, are skipped.
fn beam_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let p0 = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let w = unit(rng);
        let len = (0.5 + rng.uniform() as f64) * k;
        let radius = 0.1 * k;
        let prim = BeamPrim {
            p0: p0.as_vec3(),
            dir: w.as_vec3(),
            len: len as f32,
            radius: radius as f32,
            weight: Rgb::ONE,
        };
        let (p0, w, len, r) = (
            prim.p0.as_dvec3(),
            prim.dir.as_dvec3().normalize(),
            prim.len as f64,
            prim.radius as f64,
        );
        let target = p0 + w * len * rng.uniform() as f64 + unit(rng) * r * 1.2 * rng.uniform() as f64;
        let o = target + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let (o, d) = (
            o.as_vec3().as_dvec3(),
            (target - o).normalize().as_vec3().as_dvec3().normalize(),
        );
        let s_max = 10.0 * k;
        let (cos, sin2) = (d.dot(w), d.cross(w).length_squared());
        if sin2 < 1e-4 {
            return None;
        }
        let w0 = o - p0;
        let s = (cos * w.dot(w0) - d.dot(w0)) / sin2;
        let v = (w.dot(w0) - cos * d.dot(w0)) / sin2;
        let sep = (w0 + d * s - w * v).length();
        if (sep - r).abs() < 1e-3 * r || v.abs() < 1e-3 * len || (v - len).abs() < 1e-3 * len {
            return None;
        }
        let want = if v >= 0.0 && v <= len && s > 0.0 && s < s_max && sep <= r {
            hg(-w.dot(d)) / sin2.sqrt() * (-st * s).exp()
        } else {
            0.0
        };
        let seg = Segment {
            ray: Ray::new(o.as_vec3(), d.as_vec3()),
            s_min: 0.0,
            s_max: s_max as f32,
            s_enter: 0.0,
        };
        let got = prim.crossing(&seg).map_or(0.0, |h| prim.shade_in(&m, &seg, h).x as f64);
        Some((got, want))
    })
}

/// A point with a 3D box kernel of radius r (W = 1): C = ρ(ω_in · -d)
/// ∫ T_cam over the chord of the ball; rays within 1e-3 r of the ball's
/// silhouette are skipped.
fn point_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let (c, _, o, _) = sphere_and_ray(rng, k);
        let w = unit(rng);
        let radius = 0.2 * k;
        let prim = PointPrim {
            pos: c.as_vec3(),
            dir_in: w.as_vec3(),
            radius: radius as f32,
            weight: Rgb::ONE,
        };
        let (c, w, r) = (
            prim.pos.as_dvec3(),
            prim.dir_in.as_dvec3().normalize(),
            prim.radius as f64,
        );
        let target = c + unit(rng) * r * 1.1 * rng.uniform() as f64;
        let (o, d) = (
            o.as_vec3().as_dvec3(),
            (target - o).normalize().as_vec3().as_dvec3().normalize(),
        );
        let v = c - o;
        let sm = v.dot(d);
        let h = (v - d * sm).length();
        if (h - r).abs() < 1e-3 * r {
            return None;
        }
        let want = if h < r {
            let half = (r * r - h * h).sqrt();
            let (sa, sb) = ((sm - half).max(0.0), sm + half);
            hg(-w.dot(d)) * ((-st * sa).exp() - (-st * sb).exp()) / st
        } else {
            0.0
        };
        let seg = Segment {
            ray: Ray::new(o.as_vec3(), d.as_vec3()),
            s_min: 0.0,
            s_max: (100.0 * k) as f32,
            s_enter: 0.0,
        };
        let got = prim.crossing(&seg).map_or(0.0, |h| prim.shade_in(&m, &seg, h).x as f64);
        Some((got, want))
    })
}

/// A hyperboloid spinning the segment x_1 + t ω_1, t ∈ (0, t̂_1], about the
/// axis line (x_2, a) (W = 1; the chain x_2 → x_1 is one stored vertex):
/// in f64 the ray's crossings with the surface of revolution (matching the
/// axial height gives t, matching the radius a quadratic in s), the spun ω_1
/// and J = |((a × (y_0 - x_2)) × ω_1*)·d|, C = ρ(ω_1* · -d) T_cam / J.
fn hyperboloid_case() -> Case {
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let pivot = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let axis = unit(rng);
        let x1 = pivot + unit(rng) * (0.3 + rng.uniform() as f64) * k;
        let w1 = unit(rng);
        let len = (0.5 + rng.uniform() as f64) * k;
        let prim = HyperboloidPrim {
            pivot: pivot.as_vec3(),
            axis: axis.as_vec3(),
            x1: x1.as_vec3(),
            w1: w1.as_vec3(),
            len: len as f32,
            weight: Rgb::ONE,
            bbox: Aabb::new(Vec3::splat(-1e30), Vec3::splat(1e30)),
            i: 2,
            key: PathKey {
                vertex: 2,
                member: 0,
                length: 3,
            },
        };
        let (p, a, x1, w1, len) = (
            prim.pivot.as_dvec3(),
            prim.axis.as_dvec3().normalize(),
            prim.x1.as_dvec3(),
            prim.w1.as_dvec3().normalize(),
            prim.len as f64,
        );
        // Aim at a spun point of the segment.
        let t0 = len * (0.1 + 0.8 * rng.uniform() as f64);
        let q0 = x1 + w1 * t0 - p;
        let ang = std::f64::consts::TAU * rng.uniform() as f64;
        let spin = |v: DVec3| {
            // Rodrigues' rotation about a by ang.
            v * ang.cos() + a.cross(v) * ang.sin() + a * a.dot(v) * (1.0 - ang.cos())
        };
        let target = p + spin(q0);
        let o = target + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let (o, d) = (
            o.as_vec3().as_dvec3(),
            (target - o).normalize().as_vec3().as_dvec3().normalize(),
        );
        let s_max = 10.0 * k;
        let wa = w1.dot(a);
        if wa.abs() < 0.1 {
            return None;
        }
        // Height along the axis: h(s) = (o + s d - p)·a = h0 + s da; on the
        // surface, t = (h - (x1 - p)·a) / (ω_1·a) and the squared radius of the
        // ray point equals that of x_1 + t ω_1.
        let (v, q1) = (o - p, x1 - p);
        let (h0, da) = (v.dot(a), d.dot(a));
        let (c0, c1) = ((h0 - q1.dot(a)) / wa, da / wa); // t = c0 + c1 s
        let rad2 = |x: DVec3| x.length_squared() - x.dot(a).powi(2);
        // ρ²_ray(s) - ρ²_seg(t(s)) as a quadratic: sample at three points.
        let f = |s: f64| rad2(v + d * s) - rad2(q1 + w1 * (c0 + c1 * s));
        let (f0, f1, f2) = (f(0.0), f(k), f(2.0 * k));
        let qa = (f2 - 2.0 * f1 + f0) / (2.0 * k * k);
        let qb = (f1 - f0) / k - qa * k;
        let mut want = 0.0;
        for s in roots(qa, qb, f0) {
            let t = c0 + c1 * s;
            if !(s > 0.0 && s < s_max && t > 0.0 && t <= len) {
                continue;
            }
            if t < 1e-3 * len || (t - len).abs() < 1e-3 * len {
                return None;
            }
            let y = o + d * s;
            // The spin taking the segment point to y, applied to ω_1.
            let (from, to) = (q1 + w1 * t, y - p);
            let (fp, tp) = (from - a * from.dot(a), to - a * to.dot(a));
            if fp.length() < 0.1 * k {
                return None;
            }
            let (cos, sin) = (
                fp.dot(tp) / (fp.length() * tp.length()),
                a.dot(fp.cross(tp)) / (fp.length() * tp.length()),
            );
            let w = w1 * cos + a.cross(w1) * sin + a * a.dot(w1) * (1.0 - cos);
            let n = a.cross(y - p).cross(w);
            // The root's f32 error grows as 1/|n̂·d| and the spun direction's
            // as 1/(spin radius): both kept above 0.1 (of the scale).
            if n.dot(d).abs() < 0.1 * n.length() || n.length() < 1e-2 * k {
                return None;
            }
            want += hg(-w.dot(d)) / n.dot(d).abs() * (-st * s).exp();
        }
        // The stored chain: x_2 = pivot with its segment to x_1.
        let seg2 = x1 - p;
        let v2 = PhotonVertex {
            pos: prim.pivot,
            dir: seg2.normalize().as_vec3(),
            t_hat: seg2.length() as f32,
            t_vis: seg2.length() as f32,
            t_enter: 0.0,
            beta: Rgb::ONE,
            seg_weight: Rgb::ONE,
            kind: VertexKind::Medium,
            light: 0,
            shape: 0,
        };
        let verts = [v2, v2, v2];
        Some((eval32_with(&prim, "hyperboloids", &m, &verts, o, d, s_max), want))
    })
}

/// The hyperboloid's bound is 1e-3: its f32 quadratic is formed from
/// differences of squared radii about the axis, whose rounding grows with
/// the square of the configuration's extent over the spin radius (the
/// kernel's own root tolerance, `HYPERBOLOID_ROOT_TOL`, is 64 ε of the size).
/// Rodrigues' rotation of `v` about the unit `a` by the angle of (cos, sin).
fn rotate(a: DVec3, cos: f64, sin: f64, v: DVec3) -> DVec3 {
    v * cos + a.cross(v) * sin + a * a.dot(v) * (1.0 - cos)
}

/// A (t_1, t_3)-toroid (spins at x_3 about ω_4 and at x_1 about ω_2: the
/// general quartic), built by `build_primitives` from a hand-made photon
/// path, against f64: the crossings by a scan over the circle angle β (the
/// ray point at the height of the circle point C(β) about the pivot must
/// have its distance from the pivot), the inner spin by β - β_0 and the outer
/// spin taking C(β) to the hit, J = |((a × (y - x_3)) × (a_j* × (y - x_1*)))·d|
/// and C = W ρ(ω_1* · -d) T_cam / J.
fn toroid_case() -> Case {
    use psurf_core::estimator::build_primitives;
    use psurf_core::photon::PhotonPaths;
    use psurf_core::pt::LengthSet;
    Box::new(|rng, k| {
        let (m, st) = medium(k);
        let p3 = (DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 2.0 - 1.0) * k;
        let w = [unit(rng), unit(rng), unit(rng), unit(rng)]; // ω_4, ω_3, ω_2, ω_1
        let t = [
            0.0,
            (0.3 + rng.uniform() as f64) * k,
            (0.3 + rng.uniform() as f64) * k,
            (0.3 + rng.uniform() as f64) * k,
        ];
        let light = p3 - w[0] * k;
        let vertex = |pos: DVec3, dir: DVec3, len: f64, kind| PhotonVertex {
            pos: pos.as_vec3(),
            dir: dir.as_vec3(),
            t_hat: len as f32,
            t_vis: len as f32,
            t_enter: 0.0,
            beta: Rgb::ONE,
            seg_weight: Rgb::ONE,
            kind,
            light: 0,
            shape: 0,
        };
        let x2 = p3 + w[1] * t[1];
        let x1 = x2 + w[2] * t[2];
        let mut paths = PhotonPaths::new();
        paths.push_path(&[
            vertex(light, w[0], k, VertexKind::Light),
            vertex(p3, w[1], t[1], VertexKind::Medium),
            vertex(x2, w[2], t[2], VertexKind::Medium),
            vertex(x1, w[3], t[3], VertexKind::Medium),
        ]);
        let set = EstimatorSet::parse("toroids:1,3", Combine::Mis, 0.1).unwrap();
        let prims = build_primitives(&set, &paths, &[], &m, LengthSet::range(1, 8));
        let prim = *prims.toroids.first()?;
        let sh = &prim.shape;
        let (pv, a) = (sh.pivot.as_dvec3(), sh.axis.as_dvec3().normalize());
        let (c, e1, e2, r) = (
            sh.center.as_dvec3(),
            sh.e1.as_dvec3(),
            sh.e2.as_dvec3(),
            sh.radius as f64,
        );
        let (aj, xj) = (prim.axis_j.as_dvec3().normalize(), prim.xj.as_dvec3());
        let circle = |b: f64| c + (e1 * b.cos() + e2 * b.sin()) * r;
        // Aim at a random point of the surface.
        let (alpha, beta) = (
            std::f64::consts::TAU * rng.uniform() as f64,
            std::f64::consts::TAU * rng.uniform() as f64,
        );
        let target = pv + rotate(a, alpha.cos(), alpha.sin(), circle(beta) - pv);
        let o = target + unit(rng) * (1.0 + 2.0 * rng.uniform() as f64) * k;
        let (o, d) = (
            o.as_vec3().as_dvec3(),
            (target - o).normalize().as_vec3().as_dvec3().normalize(),
        );
        let s_max = 10.0 * k;
        let (q, da) = (o - pv, d.dot(a));
        if da.abs() < 0.1 {
            return None;
        }
        let g = |b: f64| {
            let pb = circle(b) - pv;
            let s = (pb.dot(a) - q.dot(a)) / da;
            ((q + d * s).length_squared() - pb.length_squared(), s)
        };
        let n = 20_000;
        let mut crossings = Vec::new();
        let mut prev = g(0.0);
        for step in 1..=n {
            let b1 = step as f64 / n as f64 * std::f64::consts::TAU;
            let cur = g(b1);
            if (prev.0 < 0.0) != (cur.0 < 0.0) {
                let (mut lo, mut hi) = (b1 - std::f64::consts::TAU / n as f64, b1);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if (g(mid).0 < 0.0) == (prev.0 < 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                crossings.push(0.5 * (lo + hi));
            }
            prev = cur;
        }
        let w1 = paths.vertices[3].dir.as_dvec3().normalize();
        let b0 = (prim.sin0 as f64).atan2(prim.cos0 as f64);
        let mut want = 0.0;
        for b in crossings {
            let s = g(b).1;
            if !(s > 0.0 && s < s_max) {
                continue;
            }
            let y = o + d * s;
            let (from, to) = (circle(b) - pv, y - pv);
            let (fp, tp) = (from - a * from.dot(a), to - a * to.dot(a));
            if fp.length() < 0.1 * k {
                return None;
            }
            let (cos, sin) = (
                fp.dot(tp) / (fp.length() * tp.length()),
                a.dot(fp.cross(tp)) / (fp.length() * tp.length()),
            );
            let inner = rotate(aj, (b - b0).cos(), (b - b0).sin(), w1);
            let w1s = rotate(a, cos, sin, inner);
            let (ajs, xjs) = (rotate(a, cos, sin, aj), pv + rotate(a, cos, sin, xj - pv));
            let (ti, tj) = (a.cross(y - pv), ajs.cross(y - xjs));
            let nrm = ti.cross(tj);
            if ti.length() < 0.1 * k || tj.length() < 0.1 * k || nrm.dot(d).abs() < 0.1 * nrm.length() {
                return None;
            }
            want += prim.weight.x as f64 * hg(-w1s.dot(d)) / nrm.dot(d).abs() * (-st * s).exp();
        }
        Some((
            eval32_with(&prim, "toroids:1,3", &m, &paths.vertices, o, d, s_max),
            want,
        ))
    })
}

/// One test per kind, `<kind>_contribution_matches_f64`, each checking its
/// case with [`check_case`] within its bound (so `cargo test cone` runs the
/// cone's).
macro_rules! contribution_tests {
    ($($test:ident: $name:literal => $case:expr, $bound:expr;)*) => {
        $(
            #[test]
            fn $test() {
                check_case($name, $case, $bound);
            }
        )*
    };
}

// The toroid's and hyperboloid's bound is 1e-3: the toroid's quartic is
// formed in f64 from f32 inputs, and the spun directions carry the f32
// rounding of the hit over the spin radii (both kept above 0.1 of the size
// here); the others' 2e-4.
contribution_tests! {
    toroid_contribution_matches_f64: "toroid (t_1, t_3)" => toroid_case(), 1e-3;
    hyperboloid_contribution_matches_f64: "hyperboloid" => hyperboloid_case(), 1e-3;
    disk_contribution_matches_f64: "disk" => disk_case(), 2e-4;
    cylinder_contribution_matches_f64: "cylinder" => cylinder_case(), 2e-4;
    plane_contribution_matches_f64: "plane (t_1, t_2)" => plane_case(), 2e-4;
    beam_contribution_matches_f64: "beam" => beam_case(), 2e-4;
    point_contribution_matches_f64: "point" => point_case(), 2e-4;
    sphere_contribution_matches_f64: "sphere" => sphere_case(), 2e-4;
    light_sphere_point_contribution_matches_f64: "light sphere (point)" => light_sphere_case(false), 2e-4;
    light_sphere_spot_contribution_matches_f64: "light sphere (spot)" => light_sphere_case(true), 2e-4;
    cone_contribution_matches_f64: "cone" => cone_case(), 2e-4;
    light_cone_contribution_matches_f64: "light cone" => light_cone_case(), 2e-4;
    ut_planes_contribution_matches_f64: "ut-planes" => light_plane_case(LightPlane::Ut), 2e-4;
    uv_planes_contribution_matches_f64: "uv-planes" => light_plane_case(LightPlane::Uv), 2e-4;
    ua_planes_contribution_matches_f64: "ua-planes" => light_plane_case(LightPlane::Ua), 2e-4;
    ua_planes_cmis_contribution_matches_f64: "ua-planes-cmis" => light_plane_case(LightPlane::UaCmis), 2e-4;
    ua_planes_smis_contribution_matches_f64: "ua-planes-smis" => light_plane_case(LightPlane::UaSmis), 2e-4;
    uv_surface_contribution_matches_f64: "uv-surfaces" => uv_surface_case(), 2e-4;
}

/// Checks one kind's f32 contributions against its f64 reference over 3000
/// configurations at three scales, within the relative `bound`.
fn check_case(name: &str, case: Case, bound: f64) {
    let seed = 11;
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
            rel < bound,
            "{name} (seed {seed}, trial {trial}, scale {k:e}): f32 {got:e}, f64 {want:e}, relative error {rel:e}"
        );
    }
    eprintln!("{name}: {checked} configurations ({nonzero} with hits), worst relative error {worst:.2e}");
    assert!(nonzero > 500, "{name}: too few configurations with hits ({nonzero})");
}
