//! Numerics of the photon toroid: the scaled normal and the ray–toroid
//! intersection.
//!
//! * The analytic scaled normal matches the cross product of central finite
//!   differences of x_0(φ_i, φ_j) in f64, for adjacent spins (spherical
//!   zones), general ones, nearly parallel axes, tiny circles and merge
//!   vertices near a spin axis, within 1e-5 relative plus 256 ε S.
//! * The f32 intersection kernel matches roots found by an independent f64
//!   method (scanning the circle angle β and bisecting the distance mismatch
//!   of the ray point at the circle point's height), and finds the point a
//!   ray was aimed at, for random, grazing, axis-parallel, through-pivot and
//!   axis-perpendicular rays, at scales 1, 2^-14 and 2^17. Bound:
//!   |δs| ≤ 64 ε (|s| + L) / cos, plus ρ L / cos where the meridian ellipse
//!   is treated as a segment (ρ = |det M| / |M|_F² ≤ TOROID_RANK_TOL, where
//!   rays with cos² < 10 ρ may also lose their crossings), with L
//!   the surface's distance from the pivot and cos the cosine between the ray
//!   and the surface normal. Roots with cos < 1e-3 (tangent rays) or at the
//!   zone's edges (where the two spin tangents are parallel and the
//!   parameterization, not the surface, is singular) may be missing, as may
//!   those of rays that dip less than 1e3 ε (|o| + L) into the surface
//!   (r cos², r the circle's radius: f32 rounding of the ray).
//! * Where the meridian is well conditioned (σ_min(M) ≥ TOROID_LANE_SIGMA),
//!   the f32 lanes with their f64 refinement find every crossing of the
//!   f64 kernel that is not one of a near-tangent pair (two crossings within
//!   1e-2 L), with |δs| ≤ ε (|s| + L) and |δβ| ≤ 4 ε (they are refined in
//!   f64 to the f64 kernel's roots), and nothing else
//!   outside such pairs, over circles from 1e-6 to 1 of their distance from
//!   the pivot, at scales 1, 2^-14 and 2^17.

use glam::DVec3;
use psurf_core::estimator::toroid::TOROID_LANE_SIGMA;
use psurf_core::estimator::toroid::{self, TOROID_RANK_TOL, Toroid, ToroidHit};
use psurf_core::lanes::{splat3, vec3};
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;

const EPS: f64 = f32::EPSILON as f64;

fn random_unit(rng: &mut Rng) -> DVec3 {
    uniform_sphere(rng.uniform2()).as_dvec3().normalize()
}

fn rot(a: DVec3, ang: f64, v: DVec3) -> DVec3 {
    v * ang.cos() + a.cross(v) * ang.sin() + a * a.dot(v) * (1.0 - ang.cos())
}

fn u(rng: &mut Rng) -> f64 {
    rng.uniform() as f64
}

/// Spin vertex x_i with axis a, inner vertex x_j with axis a_j, and the
/// traced merge vertex x_0.
#[derive(Clone, Copy, Debug)]
struct Config {
    xi: DVec3,
    a: DVec3,
    xj: DVec3,
    aj: DVec3,
    x0: DVec3,
}

impl Config {
    /// x_0(α, β): spin by β about (x_j, a_j), then by α about (x_i, a).
    fn at(&self, alpha: f64, beta: f64) -> DVec3 {
        let c = self.xj + rot(self.aj, beta, self.x0 - self.xj);
        self.xi + rot(self.a, alpha, c - self.xi)
    }

    fn scaled(&self, k: f64) -> Config {
        Config {
            xi: self.xi * k,
            xj: self.xj * k,
            x0: self.x0 * k,
            ..*self
        }
    }

    /// The f32 surface, built as the estimator builds it.
    fn shape(&self, zone: bool) -> Toroid {
        let (aj, a) = (self.aj, self.a);
        let center = self.xj + aj * (self.x0 - self.xj).dot(aj);
        let a_in = a - aj * a.dot(aj);
        let e1 = if a_in.length() > 1e-6 {
            a_in.normalize()
        } else {
            aj.any_orthonormal_vector()
        };
        Toroid {
            pivot: self.xi.as_vec3(),
            axis: a.as_vec3(),
            center: center.as_vec3(),
            e1: e1.as_vec3(),
            e2: aj.cross(e1).as_vec3(),
            radius: (self.x0 - center).length() as f32,
            zone,
        }
    }

    /// The scaled normal at the spun point for spin α, and the product of the spin radii.
    fn normal(&self, alpha: f64, y: DVec3) -> (DVec3, f64) {
        let aj = rot(self.a, alpha, self.aj);
        let xj = self.xi + rot(self.a, alpha, self.xj - self.xi);
        let (ti, tj) = (self.a.cross(y - self.xi), aj.cross(y - xj));
        (ti.cross(tj), ti.length() * tj.length())
    }
}

/// Configurations: 0 general, 1 adjacent spins (x_i on the circle's axis:
/// a spherical zone), 2 nearly parallel axes (planar annulus), 3 a tiny
/// circle, 4 the circle near the revolution axis, 5 nearly adjacent.
fn random_config(rng: &mut Rng, kind: usize) -> Config {
    let xi = DVec3::new(u(rng), u(rng), u(rng)) - 0.5;
    let a = random_unit(rng);
    let wi = random_unit(rng);
    let xk = xi + wi * (0.2 + u(rng));
    let w = random_unit(rng);
    let (xj, aj) = match kind {
        1 => (xk, wi),
        5 => (xk + random_unit(rng) * 1e-4, wi),
        _ => (xk + w * (0.2 + u(rng)), w),
    };
    let aj = if kind == 2 {
        (a + random_unit(rng) * 1e-4).normalize()
    } else {
        aj
    };
    let x0 = match kind {
        3 => xj + aj * (0.3 + u(rng)) + random_unit(rng) * 1e-3,
        4 => {
            // Put the circle's centre near the revolution axis.
            let on_axis = xi + a * (u(rng) - 0.5);
            let xj = on_axis - aj * (0.3 + u(rng));
            return Config {
                xi,
                a,
                xj,
                aj,
                x0: xj + aj * (0.3 + u(rng)) + random_unit(rng) * (0.1 + 0.5 * u(rng)),
            };
        }
        _ => xj + random_unit(rng) * (0.2 + u(rng)),
    };
    Config { xi, a, xj, aj, x0 }
}

#[test]
fn toroid_jacobian_matches_finite_differences() {
    let seed = 12;
    let mut rng = Rng::new(seed, 1);
    let mut worst = 0.0f64;
    for k in 0..600 {
        let cfg = random_config(&mut rng, k % 6);
        let (alpha, beta) = (u(&mut rng) * std::f64::consts::TAU, u(&mut rng) * std::f64::consts::TAU);
        let h = 1e-5;
        let dp = (cfg.at(alpha + h, beta) - cfg.at(alpha - h, beta)) / (2.0 * h);
        let dq = (cfg.at(alpha, beta + h) - cfg.at(alpha, beta - h)) / (2.0 * h);
        let fd = dp.cross(dq);
        let y = cfg.at(alpha, beta);
        let aj = rot(cfg.a, alpha, cfg.aj);
        let xj = cfg.xi + rot(cfg.a, alpha, cfg.xj - cfg.xi);
        let l32 = |v: DVec3| splat3::<f32>(v.as_vec3());
        let code = vec3(toroid::scaled_normal(l32(cfg.a), l32(cfg.xi), l32(aj), l32(xj), l32(y))).as_dvec3();
        let size = dp.length() * dq.length();
        let err = (code - fd).length().min((code + fd).length());
        // f32 rounding of the points moves each lever arm by ε times the
        // coordinates' size, not the arm's.
        let rounding = (y.length() + cfg.xi.length()) * dq.length() + dp.length() * (y.length() + xj.length());
        let tol = 1e-5 * size + 16.0 * EPS * rounding;
        worst = worst.max(err / tol);
        assert!(
            err <= tol,
            "seed {seed}, config {k} {cfg:?}: normal {code:?} vs finite differences {fd:?}"
        );
    }
    eprintln!("toroid normal: worst error / tolerance {worst:.3}");
}

/// The crossings of `o + s d`, s in (s_min, s_max), with `t` in f64, found
/// by scanning the circle angle: the ray point at the height of C(β) must
/// have C(β)'s distance from the pivot. `None` where the ray is too close to
/// perpendicular to the axis for this elimination.
fn reference_roots(t: &Toroid, o: DVec3, d: DVec3, s_min: f64, s_max: f64) -> Option<Vec<(f64, f64)>> {
    let (pv, a) = (t.pivot.as_dvec3(), t.axis.as_dvec3());
    let (c, e1, e2, r) = (t.center.as_dvec3(), t.e1.as_dvec3(), t.e2.as_dvec3(), t.radius as f64);
    let q = o - pv;
    let da = d.dot(a);
    if da.abs() < 1e-2 {
        return None;
    }
    let g = |b: f64| {
        let p = c + (e1 * b.cos() + e2 * b.sin()) * r - pv;
        let s = (p.dot(a) - q.dot(a)) / da;
        ((q + d * s).length_squared() - p.length_squared(), s)
    };
    let n = 8_000;
    let mut out = Vec::new();
    let mut prev = g(0.0);
    for k in 1..=n {
        let b1 = k as f64 / n as f64 * std::f64::consts::TAU;
        let cur = g(b1);
        if (prev.0 < 0.0) != (cur.0 < 0.0) {
            let (mut lo, mut hi) = (b1 - std::f64::consts::TAU / n as f64, b1);
            let neg_lo = prev.0 < 0.0;
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if (g(mid).0 < 0.0) == neg_lo {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let b = 0.5 * (lo + hi);
            let s = g(b).1;
            if s > s_min && s < s_max {
                out.push((s, b));
            }
        }
        prev = cur;
    }
    Some(out)
}

/// The spin α carrying circle angle β to the ray point y, the unit normal
/// cosine with `d` and the normalized Jacobian |n| / (spin radii).
fn conditioning(cfg: &Config, t: &Toroid, b: f64, y: DVec3, d: DVec3) -> (f64, f64) {
    let (pv, a) = (cfg.xi, cfg.a);
    let c = t.center.as_dvec3() + (t.e1.as_dvec3() * b.cos() + t.e2.as_dvec3() * b.sin()) * t.radius as f64;
    let (u0, w0) = (c - pv - a * (c - pv).dot(a), y - pv - a * (y - pv).dot(a));
    let alpha = a.dot(u0.cross(w0)).atan2(u0.dot(w0));
    let (n, radii) = cfg.normal(alpha, y);
    ((n.normalize().dot(d)).abs(), n.length() / radii)
}

fn hit_beta(h: &ToroidHit) -> f64 {
    (h.sin as f64).atan2(h.cos as f64)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[test]
fn toroid_intersections_match_f64_roots() {
    let seed = 21;
    let mut rng = Rng::new(seed, 2);
    let (mut compared, mut planted, mut skipped, mut lanes) = (0u32, 0u32, 0u32, 0u32);
    let mut worst = 0.0f64;
    for k in 0..600 {
        let kind = k % 6;
        let base = random_config(&mut rng, kind);
        for (si, &scale) in [1.0, 2f64.powi(-14), 2f64.powi(17)].iter().enumerate() {
            let cfg = base.scaled(scale);
            let t = cfg.shape(kind == 1);
            lanes += t.meridian().quartic().is_some() as u32;
            let l = ((t.center - t.pivot).length() + t.radius) as f64;
            // Rank-1 allowance of the kernel, from the same inputs.
            let rank = {
                let cc = (t.center - t.pivot).as_dvec3();
                let (e1, e2, a, r) = (t.e1.as_dvec3(), t.e2.as_dvec3(), t.axis.as_dvec3(), t.radius as f64);
                let m = [r * e1.dot(a), r * e2.dot(a), 2.0 * r * cc.dot(e1), 2.0 * r * cc.dot(e2)];
                let r_max = cc.length_squared() + r * r + (m[2] * m[2] + m[3] * m[3]).sqrt();
                let m = [m[0] / r_max.sqrt(), m[1] / r_max.sqrt(), m[2] / r_max, m[3] / r_max];
                let ratio = (m[0] * m[3] - m[1] * m[2]).abs() / m.iter().map(|x| x * x).sum::<f64>();
                if kind != 1 && ratio <= TOROID_RANK_TOL {
                    ratio
                } else {
                    0.0
                }
            };
            for ray in 0..10 {
                let (alpha, beta) = (u(&mut rng) * std::f64::consts::TAU, u(&mut rng) * std::f64::consts::TAU);
                let target = cfg.at(alpha, beta);
                let (n, _) = cfg.normal(alpha, target);
                let nn = n.normalize_or_zero();
                let d = match ray {
                    0..=3 => random_unit(&mut rng),
                    // Grazing: nearly in the tangent plane.
                    4 | 5 => {
                        let tang = nn.cross(random_unit(&mut rng)).normalize();
                        (tang + nn * 10f64.powf(-1.0 - 2.0 * u(&mut rng))).normalize()
                    }
                    6 => cfg.a * if u(&mut rng) < 0.5 { 1.0 } else { -1.0 },
                    // Perpendicular to the axis.
                    7 => cfg.a.cross(random_unit(&mut rng)).normalize(),
                    _ => random_unit(&mut rng),
                };
                let s0 = (0.5 + u(&mut rng)) * scale;
                let o = match ray {
                    // Through the pivot.
                    8 => cfg.xi - (target - cfg.xi).normalize() * s0,
                    9 => cfg.xi + (DVec3::new(u(&mut rng), u(&mut rng), u(&mut rng)) - 0.5) * 2.0 * scale - d * s0,
                    _ => target - d * s0,
                };
                let d = if ray == 8 { (target - cfg.xi).normalize() } else { d };
                let (o32, d32) = (o.as_vec3(), d.as_vec3());
                let (o, d) = (o32.as_dvec3(), d32.as_dvec3());
                let (s_min, s_max) = (0.0f32, (4.0 * scale) as f32);
                let got: Vec<ToroidHit> = toroid::intersect(&t.meridian(), o32, d32, s_min, s_max)
                    .into_iter()
                    .flatten()
                    .collect();
                let ctx = format!("seed {seed}, config {k} (kind {kind}, scale #{si}), ray {ray}");
                let bound = |s: f64, cos: f64| (64.0 * EPS * (s.abs() + l) + rank * l) / cos.max(1e-12);
                // Every hit lies on the surface: its circle point has the ray point's height and distance.
                for h in &got {
                    let y = o + d * h.s as f64;
                    let (cos, _) = conditioning(&cfg, &t, hit_beta(h), y, d);
                    let c = t.center.as_dvec3()
                        + (t.e1.as_dvec3() * h.cos as f64 + t.e2.as_dvec3() * h.sin as f64) * t.radius as f64;
                    let (pc, py) = (c - cfg.xi, y - cfg.xi);
                    let dh = (pc.dot(cfg.a) - py.dot(cfg.a)).abs();
                    let dr = (pc.length() - py.length()).abs();
                    let b = bound(h.s as f64, cos) + 1e3 * EPS * l;
                    assert!(
                        dh.min(dr) <= b && dh.max(dr) <= 1e-3 * l,
                        "{ctx}: hit {h:?} is off the surface (height {dh:e}, distance {dr:e}, bound {b:e})"
                    );
                }
                // The aimed-at point is found.
                if ray != 8 && ray != 9 {
                    let (cos, jn) = conditioning(
                        &cfg,
                        &t,
                        {
                            let cc = cfg.xj + rot(cfg.aj, beta, cfg.x0 - cfg.xj);
                            let ctr = t.center.as_dvec3();
                            let rel = cc - ctr;
                            rel.dot(t.e2.as_dvec3()).atan2(rel.dot(t.e1.as_dvec3()))
                        },
                        target,
                        d,
                    );
                    let s_t = (target - o).dot(d);
                    // Rounding the ray to f32 moves it by about ε |o|; a ray
                    // that dips less deep into the surface (r cos², r the
                    // circle's radius) may miss it.
                    let depth = t.radius as f64 * cos * cos;
                    let thin = cos * cos < 10.0 * rank;
                    if cos >= 1e-3 && !thin && jn >= 1e-2 && s_t > 0.0 && depth > 1e3 * EPS * (o.length() + l) {
                        planted += 1;
                        let b = bound(s_t, cos) + 4.0 * EPS * s0;
                        let best = got
                            .iter()
                            .map(|h| (h.s as f64 - s_t).abs())
                            .fold(f64::INFINITY, f64::min);
                        worst = worst.max(best / b);
                        assert!(
                            best <= b,
                            "{ctx}: aimed at s = {s_t} (cos {cos:e}), found {got:?}, bound {b:e}"
                        );
                    }
                }
                // Against the independent f64 roots.
                let Some(want) = reference_roots(&t, o, d, s_min as f64, s_max as f64) else {
                    skipped += 1;
                    continue;
                };
                for &(s, b) in &want {
                    let y = o + d * s;
                    let (cos, jn) = conditioning(&cfg, &t, b, y, d);
                    let bd = bound(s, cos);
                    // A rank-1 meridian may lose the crossings of rays within cos² ~ ρ of tangency.
                    let thin = cos * cos < 10.0 * rank;
                    // f32 rounding of the ray (as for the aimed-at points below).
                    let shallow = t.radius as f64 * cos * cos <= 1e3 * EPS * (o.length() + l);
                    if cos < 1e-3 || thin || shallow || jn < 1e-2 || s - (s_min as f64) < bd || (s_max as f64) - s < bd
                    {
                        continue;
                    }
                    compared += 1;
                    let m = got
                        .iter()
                        .filter(|h| angle_diff(hit_beta(h), b) < 1e-2 + 1e3 * bd / l)
                        .map(|h| (h.s as f64 - s).abs())
                        .fold(f64::INFINITY, f64::min);
                    worst = worst.max(m / bd);
                    assert!(
                        m <= bd,
                        "{ctx}: f64 root s = {s}, β = {b} (cos {cos:e}) not found within {bd:e}: {got:?}; all {want:?} {t:?} o {o32:?} d {d32:?}"
                    );
                }
                for h in &got {
                    let matched = want
                        .iter()
                        .any(|&(s, b)| (h.s as f64 - s).abs() <= bound(s, 1e-3) && angle_diff(hit_beta(h), b) < 0.1);
                    if !matched {
                        let y = o + d * h.s as f64;
                        let (cos, jn) = conditioning(&cfg, &t, hit_beta(h), y, d);
                        assert!(
                            cos < 1e-2 || jn < 1e-1,
                            "{ctx}: hit {h:?} (cos {cos:e}, J/radii {jn:e}) has no f64 root: {want:?}"
                        );
                    }
                }
            }
        }
    }
    eprintln!(
        "toroid intersections: {compared} f64 roots compared, {planted} aimed-at points found, {skipped} rays without reference; {lanes} of 1800 toroids solved in f32 lanes; worst error / bound {worst:.3}"
    );
    assert!(compared > 20_000 && planted > 5000);
    // Both kernels are exercised: f32 lanes (most general toroids) and f64.
    assert!((200..1400).contains(&lanes), "{lanes} toroids in f32 lanes");
}

#[test]
fn f32_quartic_lanes_match_the_f64_kernel() {
    let seed = 5;
    let mut rng = Rng::new(seed, 3);
    let (mut lanes, mut compared) = (0u32, 0u32);
    let (mut worst_s, mut worst_b) = (0.0f64, 0.0f64);
    for k in 0..4000 {
        // Spin radii and circles over several decades.
        let xi = DVec3::new(u(&mut rng), u(&mut rng), u(&mut rng)) - 0.5;
        let a = random_unit(&mut rng);
        let xj = xi + random_unit(&mut rng) * (0.05 + 2.0 * u(&mut rng)).powi(2);
        let aj = random_unit(&mut rng);
        let x0 = xj + random_unit(&mut rng) * (0.01 + u(&mut rng)).powi(3);
        // At three scales in turn (the lanes work in units of L).
        let scale = [1.0, 2f64.powi(-14), 2f64.powi(17)][k % 3];
        let cfg = Config { xi, a, xj, aj, x0 }.scaled(scale);
        let t = cfg.shape(false);
        let m = t.meridian();
        if m.quartic().is_none() {
            continue;
        }
        lanes += 1;
        let m64 = t.meridian_f64();
        let l = ((t.center - t.pivot).length() + t.radius) as f64;
        for ray in 0..20 {
            let (alpha, beta) = (u(&mut rng) * std::f64::consts::TAU, u(&mut rng) * std::f64::consts::TAU);
            let d = random_unit(&mut rng);
            let o = cfg.at(alpha, beta) - d * l * (0.5 + u(&mut rng));
            let (o, d) = (o.as_vec3(), d.as_vec3());
            let got: Vec<ToroidHit> = toroid::intersect(&m, o, d, 0.0, 1e30).into_iter().flatten().collect();
            let want: Vec<ToroidHit> = toroid::intersect(&m64, o, d, 0.0, 1e30).into_iter().flatten().collect();
            let ctx = format!(
                "seed {seed}, toroid {k} (scale {scale:e}), ray {ray}: {t:?} o {o:?} d {d:?}: f32 lanes {got:?}, f64 {want:?}"
            );
            let paired = |hits: &[ToroidHit], h: &ToroidHit| {
                hits.iter().any(|g| g != h && ((g.s - h.s).abs() as f64) < 1e-2 * l)
            };
            for h in want.iter().filter(|h| !paired(&want, h)) {
                compared += 1;
                let near = got.iter().find(|g| ((g.s - h.s).abs() as f64) < 1e-2 * l);
                let Some(g) = near else {
                    panic!("{ctx}: f64 crossing {h:?} not found");
                };
                let ds = (g.s - h.s).abs() as f64 / (EPS * (l + h.s.abs() as f64));
                let db = ((g.sin * h.cos - g.cos * h.sin) as f64).abs() / EPS;
                worst_s = worst_s.max(ds);
                worst_b = worst_b.max(db);
                assert!(ds <= 1.0 && db <= 4.0, "{ctx}: δs {ds:.1} ε (L + s), δβ {db:.1} ε");
            }
            for g in got.iter().filter(|g| !paired(&got, g)) {
                assert!(
                    want.iter().any(|h| ((g.s - h.s).abs() as f64) < 1e-2 * l),
                    "{ctx}: f32 crossing {g:?} has no f64 crossing"
                );
            }
        }
    }
    eprintln!(
        "f32 quartic lanes: {lanes} toroids (σ_min ≥ {TOROID_LANE_SIGMA}), {compared} crossings; worst δs {worst_s:.2} ε (L + s), δβ {worst_b:.1} ε"
    );
    assert!(
        lanes > 1000 && compared > 50_000,
        "{lanes} toroids, {compared} crossings"
    );
}
