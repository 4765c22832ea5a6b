//! Numerics of the spinning photon surfaces.
//!
//! * Jacobians: each surface's analytic scaled normal (the f32 function the
//!   kernels use) matches the cross product of central finite differences of
//!   the surface's parameterization, evaluated in f64, over random and
//!   near-degenerate configurations (sin θ → 0, the merge vertex near the
//!   spin axis), up to sign, within 1e-5 relative plus the f32 rounding
//!   bound 256 ε S (S: the size of the tangents' product).
//! * Intersections: the f32 roots match f64 roots computed independently
//!   (textbook quadratics in f64, the hyperboloid through the other
//!   elimination of docs/math/hyperboloids.md) over random and adversarial rays
//!   (grazing and tangent, along the axis, through the apex, parallel to a
//!   generator, planar annuli). Bound: |δs| ≤ 64 ε L / cos, with L the size
//!   of the configuration and cos the cosine between ray and surface normal
//!   (a root moves by δ/cos when the surface moves by δ); roots with
//!   cos < 1e-3 (tangent rays, where two roots merge and f32 may see none)
//!   and roots within the bound of a range end may be missing on either side.
//!   Every configuration is also run scaled by 2^-14 and 2^17.

use glam::DVec3;
use psurf_core::Vec3;
use psurf_core::estimator::{cone, cylinder, disk, hyperboloid, plane, sphere};
use psurf_core::lanes::{V3, splat3, vec3};
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;

const EPS: f64 = f32::EPSILON as f64;

fn v64(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

fn v32(v: DVec3) -> Vec3 {
    v.as_vec3()
}

/// `v` rounded to f32, as one lane.
fn l32(v: DVec3) -> V3<f32> {
    splat3(v32(v))
}

fn basis(n: DVec3) -> (DVec3, DVec3) {
    let t = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let e1 = n.cross(t).normalize();
    (e1, n.cross(e1))
}

/// The direction at cosine `mu` and azimuth `phi` about `a`.
fn dir(a: DVec3, mu: f64, phi: f64) -> DVec3 {
    let (e1, e2) = basis(a);
    let s = (1.0 - mu * mu).max(0.0).sqrt();
    a * mu + (e1 * phi.cos() + e2 * phi.sin()) * s
}

/// Rotation of `v` about unit `a` by `ang`.
fn rot(a: DVec3, ang: f64, v: DVec3) -> DVec3 {
    v * ang.cos() + a.cross(v) * ang.sin() + a * a.dot(v) * (1.0 - ang.cos())
}

/// Central-difference scaled normal ∂f/∂p × ∂f/∂q at (p, q) with steps (hp, hq).
fn fd_normal(f: impl Fn(f64, f64) -> DVec3, p: f64, q: f64, hp: f64, hq: f64) -> DVec3 {
    let dp = (f(p + hp, q) - f(p - hp, q)) / (2.0 * hp);
    let dq = (f(p, q + hq) - f(p, q - hq)) / (2.0 * hq);
    dp.cross(dq)
}

fn random_unit(rng: &mut Rng) -> DVec3 {
    v64(uniform_sphere(rng.uniform2()))
}

/// A cosine: uniform, or within `1e-6` of ±1 for every fourth sample.
fn random_mu(rng: &mut Rng, k: usize) -> f64 {
    match k % 4 {
        0 => 1.0 - 1.0e-6 * (1.0 + rng.uniform() as f64),
        1 => -1.0 + 1.0e-6 * (1.0 + rng.uniform() as f64),
        _ => 2.0 * rng.uniform() as f64 - 1.0,
    }
}

/// Checks `code` against `fd` up to sign; returns the error relative to the tolerance.
fn check_normal(what: &str, seed: u64, k: usize, code: Vec3, fd: DVec3, scale: f64) -> f64 {
    let c = v64(code);
    let err = (c - fd).length().min((c + fd).length());
    let tol = 1.0e-5 * fd.length() + 256.0 * EPS * scale;
    assert!(
        err <= tol && code.is_finite(),
        "{what} (seed {seed}, config {k}): code {code:?} vs finite differences {fd:?}: error {err:e} > {tol:e}"
    );
    err / tol
}

/// One random configuration of the spinning surfaces: axis, x_1, the polar
/// cosine (near ±1 for every other one), azimuth and length.
struct Config {
    a: DVec3,
    x1: DVec3,
    mu: f64,
    phi: f64,
    t: f64,
    w: DVec3,
    hmu: f64,
    sin: f64,
}

fn config(rng: &mut Rng, k: usize) -> Config {
    let a = random_unit(rng);
    let x1 = DVec3::new(rng.uniform() as f64, rng.uniform() as f64, rng.uniform() as f64) * 4.0 - 2.0;
    let mu = random_mu(rng, k);
    let phi = 2.0 * std::f64::consts::PI * rng.uniform() as f64;
    let t = 0.01 + 3.0 * rng.uniform() as f64;
    // Exactly representable inputs, so the f32 code sees the same configuration.
    let (a, x1) = (v64(v32(a)).normalize(), v64(v32(x1)));
    Config {
        a,
        x1,
        mu,
        phi,
        t,
        w: dir(a, mu, phi),
        hmu: 1.0e-3 * (1.0 - mu.abs()).min(1.0e-3),
        sin: (1.0 - mu * mu).sqrt(),
    }
}

/// Runs one kind's check over 400 configurations (seed 2024, the stream
/// from its name: `psurf_tests::name_stream`); `check` returns (the code's
/// scaled normal, the finite differences', the size of the tangents'
/// product).
fn normal_matches(name: &str, stream: u64, check: impl Fn(&mut Rng, &Config) -> (Vec3, DVec3, f64)) {
    let seed = 2024;
    let mut rng = Rng::new(seed, stream);
    let mut worst = 0.0f64;
    for k in 0..400 {
        let cfg = config(&mut rng, k);
        let (code, fd, scale) = check(&mut rng, &cfg);
        worst = worst.max(check_normal(name, seed, k, code, fd, scale));
    }
    eprintln!("{name}: worst error / tolerance {worst:.3}");
}

/// One test per kind, `<kind>_jacobian_matches_finite_differences`.
macro_rules! jacobian_tests {
    ($($test:ident: $name:literal => $check:expr;)*) => {
        $(
            #[test]
            fn $test() {
                normal_matches($name, psurf_tests::name_stream($name), $check);
            }
        )*
    };
}

jacobian_tests! {
    // x_0(t_i, t_j) = x_1 + t_i ω_i + t_j ω_j, the two directions nearly
    // parallel in every other configuration.
    plane_jacobian_matches_finite_differences: "plane" => |rng, c| {
        let tj = 0.5 + rng.uniform() as f64;
        let fd = fd_normal(|ti, tj| c.x1 + c.a * ti + c.w * tj, c.t, tj, 1.0e-6, 1.0e-6);
        (vec3(plane::scaled_normal(l32(c.a), l32(c.w))), fd, 1.0)
    };
    // x_0(μ, φ) = x_1 + t ω(μ, φ).
    sphere_jacobian_matches_finite_differences: "sphere" => |_, c| {
        let fd = fd_normal(|m, p| c.x1 + dir(c.a, m, p) * c.t, c.mu, c.phi, c.hmu, 1.0e-6);
        (vec3(sphere::scaled_normal(c.t as f32, l32(c.w))), fd, c.t * c.t)
    };
    // x_0(φ, t) = x_1 + t ω(μ, φ).
    cone_jacobian_matches_finite_differences: "cone" => |_, c| {
        let fd = fd_normal(|p, s| c.x1 + dir(c.a, c.mu, p) * s, c.phi, c.t, 1.0e-6, 1.0e-6);
        (vec3(cone::scaled_normal(l32(c.a), c.mu as f32, l32(c.w), c.t as f32)), fd, c.t)
    };
    // x_0(μ, t) = x_1 + t ω(μ, φ).
    disk_jacobian_matches_finite_differences: "disk" => |_, c| {
        let fd = fd_normal(|m, s| c.x1 + dir(c.a, m, c.phi) * s, c.mu, c.t, c.hmu, 1.0e-6);
        (vec3(disk::scaled_normal(l32(c.a), l32(c.w), c.t as f32)), fd, c.t / (c.sin * c.sin))
    };
    // x_0(t_2, φ) = x_2 + t_2 ω_2 + t̂_1 ω(μ, φ).
    cylinder_jacobian_matches_finite_differences: "cylinder" => |rng, c| {
        let t2 = 0.5 + rng.uniform() as f64;
        let fd = fd_normal(|s2, p| c.x1 + c.a * s2 + dir(c.a, c.mu, p) * c.t, t2, c.phi, 1.0e-6, 1.0e-6);
        (vec3(cylinder::scaled_normal(l32(c.a), c.mu as f32, l32(c.w), c.t as f32)), fd, c.t)
    };
    // x_0(Δ, t) = p + R_Δ (x_1 - p) + t R_Δ ω_1; every fourth configuration
    // puts x_0 within 1e-3 of the spin axis.
    hyperboloid_jacobian_matches_finite_differences: "hyperboloid" => |rng, c| {
        let (a, x1, w, t) = (c.a, c.x1, c.w, c.t);
        let p = x1 - w * t + random_unit(rng) * 0.7;
        let p = if rng.next_u32() % 4 == 3 {
            let x0 = x1 + w * t;
            x0 - a * (x0 - p).dot(a) + a.cross(w).normalize_or_zero() * 1.0e-3 - a * 0.3
        } else {
            p
        };
        let p = v64(v32(p));
        let w1 = v64(uniform_sphere(rng.uniform2()));
        let x0 = |ang: f64, s: f64| p + rot(a, ang, x1 - p) + rot(a, ang, w1) * s;
        let ang = 0.3;
        let fd = fd_normal(x0, ang, t, 1.0e-6, 1.0e-6);
        let code = vec3(hyperboloid::scaled_normal(l32(a), l32(p), l32(x0(ang, t)), l32(rot(a, ang, w1))));
        (code, fd, (x0(ang, t) - p).length())
    };
}

/// f64 roots of a x² + b x + c = 0 by the textbook formula.
fn roots64(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a.abs() < 1e-300 {
        return if b != 0.0 { vec![-c / b] } else { vec![] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return vec![];
    }
    let r = disc.sqrt();
    vec![(-b - r) / (2.0 * a), (-b + r) / (2.0 * a)]
}

/// One f64 reference root: distance and the cosine to the surface normal there.
#[derive(Clone, Copy)]
struct Root {
    s: f64,
    cos: f64,
    /// Distance of the surface parameter from the end of its range, as a ray distance.
    edge: f64,
    /// Whether the root lies within the ray's and the surface's ranges.
    inside: bool,
}

/// Compares the f32 roots with the f64 ones (all candidates, with whether
/// each is inside the ranges); `dist` is the f64 distance of the ray point at
/// s to the surface. Every f32 root must be finite and lie on the surface
/// (within 64 ε L); every f64 root inside the ranges, unless excused, must
/// have an f32 root within the bound, or one farther along a stretch over
/// which the ray stays that close to the surface (the ray hugs it, so the
/// crossing is not better determined). Returns (matched, excused, worst
/// error / bound).
fn compare(
    what: &str,
    seed: u64,
    k: usize,
    got: &[f32],
    want: &[Root],
    scale: f64,
    dist: impl Fn(f64) -> f64,
) -> (u32, u32, f64) {
    let (mut matched, mut allowed, mut worst) = (0, 0, 0.0f64);
    let on_surface = 64.0 * EPS * scale;
    // Two roots closer than the configuration's size form a nearly double
    // root (a tangent ray, or a ray through a cone's apex), conditioned like
    // a tangent: their "cosine" is at most their gap over the size.
    let mut want: Vec<Root> = want.to_vec();
    let gaps: Vec<f64> = (0..want.len())
        .map(|i| {
            (0..want.len())
                .filter(|&j| j != i)
                .map(|j| (want[j].s - want[i].s).abs())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    for (r, g) in want.iter_mut().zip(gaps) {
        r.cos = r.cos.min(g / scale);
    }
    for &s in got {
        let e = dist(s as f64);
        assert!(
            s.is_finite() && e <= on_surface,
            "{what} (seed {seed}, ray {k}): f32 root {s} is {e:.2e} from the surface (bound {on_surface:.2e}); f64 roots {:?}",
            want.iter().map(|r| (r.s, r.inside)).collect::<Vec<_>>()
        );
    }
    for r in want.iter().filter(|r| r.inside) {
        let b = 64.0 * EPS * scale / r.cos.max(1.0e-3);
        let nearest = got
            .iter()
            .map(|&s| s as f64)
            .min_by(|x, y| (x - r.s).abs().total_cmp(&(y - r.s).abs()));
        match nearest {
            Some(s) if (s - r.s).abs() <= b => {
                matched += 1;
                worst = worst.max((s - r.s).abs() / b);
            }
            Some(s) if (0..=32).all(|q| dist(r.s + (s - r.s) * q as f64 / 32.0) <= 2.0 * on_surface) => matched += 1,
            _ if r.cos < TANGENT_COS || r.edge <= b => allowed += 1,
            e => panic!(
                "{what} (seed {seed}, ray {k}): f64 root {} (cos {:.2e}) has no f32 root within {b:.2e}: got {got:?} (nearest {e:?})",
                r.s, r.cos
            ),
        }
    }
    (matched, allowed, worst)
}

/// Random and adversarial rays at a configuration centred at `c` with axis `a`:
/// (origin, direction).
fn rays(rng: &mut Rng, c: DVec3, a: DVec3, generator: DVec3, k: usize) -> (DVec3, DVec3) {
    let (o, d) = match k % 6 {
        // Along the axis through the apex (centre), both ways.
        0 => (c - a * 5.0, a),
        1 => (c + a * 5.0, -a),
        // Along a generator, passing within 1e-3 of the apex.
        2 => (c - generator * 3.0 + random_unit(rng) * 1.0e-3, generator),
        // From 6 units away towards a random point within 1.5 of the centre.
        _ => {
            let o = c + random_unit(rng) * 6.0;
            let target = c + random_unit(rng) * (1.5 * rng.uniform() as f64);
            (o, (target - o).normalize())
        }
    };
    (v64(v32(o)), v64(v32(d)).normalize())
}

#[test]
fn intersections_match_f64_roots() {
    let seed = 99;
    let mut rng = Rng::new(seed, 3);
    let mut stats = [(0u32, 0u32, 0.0f64); 8];
    let add = |st: &mut (u32, u32, f64), r: (u32, u32, f64)| {
        st.0 += r.0;
        st.1 += r.1;
        st.2 = st.2.max(r.2);
    };
    for k in 0..30000 {
        // The configuration is drawn at unit size and then scaled by a power
        // of two (exactly, so f32 sees the same digits): an absolute epsilon
        // anywhere in the kernels would show at 2^-14 or 2^17.
        let lam = [1.0, 2f64.powi(-14), 2f64.powi(17)][(k / 6) % 3];
        let (s_min, s_max) = ((1.0e-3 * lam) as f32, (100.0 * lam) as f32);
        let in_range = |s: f64| s > s_min as f64 && s < s_max as f64;
        let c = v64(v32(DVec3::new(
            rng.uniform() as f64,
            rng.uniform() as f64,
            rng.uniform() as f64,
        ) * 2.0
            - 1.0));
        let a = v64(v32(random_unit(&mut rng))).normalize();
        let mu = v64(v32(DVec3::splat(random_mu(&mut rng, k / 6)))).x;
        let len = 0.2 + 2.0 * rng.uniform() as f64;
        let generator = dir(a, mu, 1.0);
        let (mut o, d) = rays(&mut rng, c, a, generator, k);

        // Sphere of radius len; every sixth random ray is made nearly tangent.
        if k % 6 == 5 {
            let (e1, _) = basis(d);
            o = v64(v32(
                c + e1 * len * (1.0 + 1.0e-4 * (rng.uniform() as f64 - 0.5)) - d * 3.0
            ));
        }
        let (c, o, len) = (c * lam, o * lam, len * lam);
        let got: Vec<f32> = sphere::intersect(v32(c), len as f32, v32(o), v32(d), s_min, s_max)
            .into_iter()
            .filter(|s| !s.is_nan())
            .collect();
        let v = o - c;
        let want: Vec<Root> = roots64(1.0, 2.0 * d.dot(v), v.length_squared() - len * len)
            .into_iter()
            .map(|s| Root {
                s,
                cos: ((o + d * s - c) / len).dot(d).abs(),
                edge: (s - s_min as f64).abs().min((s - s_max as f64).abs()),
                inside: in_range(s),
            })
            .collect();
        let dist = |s: f64| ((v + d * s).length() - len).abs();
        add(
            &mut stats[(k % 6 < 3 || k % 6 == 5) as usize],
            compare("sphere", seed, k, &got, &want, v.length() + len, dist),
        );

        // Cone: apex c, axis a, cosine mu, slant length len.
        let got: Vec<f32> = cone::intersect(v32(c), v32(a), mu as f32, len as f32, v32(o), v32(d), s_min, s_max)
            .into_iter()
            .filter(|s| !s.is_nan())
            .collect();
        let (da, va) = (d.dot(a), v.dot(a));
        let want: Vec<Root> = roots64(
            da * da - mu * mu,
            2.0 * (va * da - mu * mu * v.dot(d)),
            va * va - mu * mu * v.length_squared(),
        )
        .into_iter()
        .map(|s| {
            let x = v + d * s;
            let t = x.length();
            let grad = (a * x.dot(a) - x * mu * mu).normalize();
            Root {
                s,
                cos: grad.dot(d).abs(),
                edge: (s - s_min as f64).abs().min((len - t).abs()).min(t),
                inside: in_range(s) && x.dot(a) * mu >= 0.0 && t <= len,
            }
        })
        .collect();
        let sin = (1.0 - mu * mu).sqrt();
        let dist = |s: f64| {
            let x = v + d * s;
            let (h, rho) = (x.dot(a), (x - a * x.dot(a)).length());
            if rho * sin + h * mu >= 0.0 {
                (mu * rho - sin * h).abs()
            } else {
                x.length()
            }
        };
        add(
            &mut stats[2 + (k % 6 < 3) as usize],
            compare("cone", seed, k, &got, &want, v.length() + len, dist),
        );

        // Cylinder about (c, a) of radius len·sinθ, heights [0, 2 len].
        let r = len * (1.0 - mu * mu).sqrt();
        let got: Vec<f32> = cylinder::intersect(
            v32(c),
            v32(a),
            r as f32,
            0.0,
            2.0 * len as f32,
            v32(o),
            v32(d),
            s_min,
            s_max,
        )
        .into_iter()
        .filter(|s| !s.is_nan())
        .collect();
        let (vp, dp) = (v - a * v.dot(a), d - a * d.dot(a));
        let want: Vec<Root> = if dp.length_squared() < 1e-24 {
            vec![]
        } else {
            roots64(dp.length_squared(), 2.0 * vp.dot(dp), vp.length_squared() - r * r)
        }
        .into_iter()
        .map(|s| {
            let x = v + d * s;
            let h = x.dot(a);
            Root {
                s,
                cos: (x - a * h).normalize().dot(d).abs(),
                edge: (s - s_min as f64)
                    .abs()
                    .min(h.abs() / d.dot(a).abs())
                    .min((2.0 * len - h).abs() / d.dot(a).abs()),
                inside: in_range(s) && (0.0..=2.0 * len).contains(&h),
            }
        })
        .collect();
        let dist = |s: f64| {
            let x = v + d * s;
            ((x - a * x.dot(a)).length() - r).abs()
        };
        add(
            &mut stats[4 + (k % 6 < 3) as usize],
            compare("cylinder", seed, k, &got, &want, v.length() + len, dist),
        );

        // Hyperboloid: the segment x_1 + t ω_1, t ∈ (0, len], spun about (c, a).
        // Every sixth configuration has ω_1 ⊥ a (a planar annulus) and
        // another sixth a ray at the generator's angle to the axis (degree drop).
        let x1 = v64(v32(c + random_unit(&mut rng) * (0.8 * lam)));
        let w1 = match k % 6 {
            3 => v64(v32(dir(a, 0.0, 2.0))).normalize(),
            _ => v64(v32(random_unit(&mut rng))).normalize(),
        };
        let d = if k % 6 == 4 {
            v64(v32(dir(a, w1.dot(a), 0.5))).normalize()
        } else {
            d
        };
        let got: Vec<f32> = hyperboloid::intersect(
            v32(c),
            v32(a),
            v32(x1),
            v32(w1),
            len as f32,
            v32(o),
            v32(d),
            s_min,
            s_max,
        )
        .into_iter()
        .flatten()
        .map(|h| h.s)
        .collect();
        // Reference: eliminate t = τ0 + τ1 s (needs ω_1·a ≠ 0) and solve
        // |P + t ω_1|² = |Q + s d|² by the textbook formula in f64.
        let (p, q) = (x1 - c, o - c);
        let beta = w1.dot(a);
        let want: Vec<Root> = if beta.abs() < 1e-6 {
            // Annulus: s is fixed by the height; then |Q + s d|² = |P + t ω_1|² in t.
            let s = (p - q).dot(a) / d.dot(a);
            let y = q + d * s;
            roots64(1.0, 2.0 * p.dot(w1), p.length_squared() - y.length_squared())
                .into_iter()
                .map(|t| (s, t))
                .collect::<Vec<_>>()
        } else {
            let tau0 = (q.dot(a) - p.dot(a)) / beta;
            let tau1 = d.dot(a) / beta;
            roots64(
                tau1 * tau1 - 1.0,
                2.0 * (tau0 * tau1 + p.dot(w1) * tau1 - q.dot(d)),
                tau0 * tau0 + 2.0 * tau0 * p.dot(w1) + p.length_squared() - q.length_squared(),
            )
            .into_iter()
            .map(|s| (s, tau0 + tau1 * s))
            .collect()
        }
        .into_iter()
        .map(|(s, t)| {
            let y0 = q + d * s;
            let l = p + w1 * t;
            // The spin taking the line point to the hit, then the normal there.
            let (u, w) = (l - a * l.dot(a), y0 - a * y0.dot(a));
            let ang = a.dot(u.cross(w)).atan2(u.dot(w));
            let n = a.cross(y0).cross(rot(a, ang, w1));
            let speed = (d.dot(a) / beta).abs() + 1.0;
            Root {
                s,
                cos: n.normalize().dot(d).abs(),
                edge: (s - s_min as f64)
                    .abs()
                    .min(t.abs() / speed)
                    .min((len - t).abs() / speed),
                inside: in_range(s) && t > 0.0 && t <= len,
            }
        })
        .collect();
        // Distance to the surface: in the meridian plane, the radius mismatch at
        // the point's height over the slope factor (the height mismatch for an annulus).
        let dist = |s: f64| {
            let y = q + d * s;
            let h = y.dot(a);
            let rho = (y - a * h).length();
            if beta.abs() < 1e-6 {
                return (h - p.dot(a)).abs();
            }
            let l = p + w1 * ((h - p.dot(a)) / beta);
            let lp = l - a * l.dot(a);
            let big_r = lp.length();
            let slope = lp.dot(w1 - a * beta) / (big_r * beta);
            (rho - big_r).abs() / (1.0 + slope * slope).sqrt()
        };
        add(
            &mut stats[6 + (k % 6 < 5) as usize],
            compare("hyperboloid", seed, k, &got, &want, q.length() + p.length() + len, dist),
        );
    }
    // Even entries: random rays; odd: adversarial ones (along the axis,
    // along a generator, and the hyperboloid's degree-drop rays).
    for (q, name) in ["sphere", "cone", "cylinder", "hyperboloid"].iter().enumerate() {
        let (r, adv) = (stats[2 * q], stats[2 * q + 1]);
        eprintln!(
            "{name}: random rays: {} roots matched, {} near-tangent or edge roots excused, worst error / bound {:.3}; \
             adversarial rays: {} matched, {} excused, worst {:.3}",
            r.0, r.1, r.2, adv.0, adv.1, adv.2
        );
        assert!(r.0 > 200, "{name}: too few roots tested ({})", r.0);
        assert!(
            r.1 * 50 < r.0,
            "{name}: too many excused roots ({} of {})",
            r.1,
            r.0 + r.1
        );
    }
}

/// Below this cosine a root counts as near-tangent: it may be missing in f32.
const TANGENT_COS: f64 = 1.0e-2;
