//! Photon planes at quad lights: their Jacobians against finite differences
//! of the maps they integrate, in f64; Deng et al.'s continuous-MIS
//! Jacobian against numerical integration over the rotation angle; and on
//! `fog-room --paths single` the MIS combinations against their members at
//! equal photon count, with `uv-planes`' singular band where camera rays run
//! parallel to the light. Unbiasedness against an exact quadrature is in
//! `single_scattering.rs`.

use glam::DVec3;
use psurf_core::Vec3;
use psurf_core::estimator::light_plane::{cmis_jacobian, jacobian};
use psurf_core::estimator::light_vertex::QuadLight;
use psurf_core::estimator::{Combine, LightPlane};
use psurf_core::pt::{PathClass, PtConfig};
use psurf_core::rng::Rng;
use psurf_core::sampling::uniform_sphere;
use psurf_tests::unbiased::small_with;
use psurf_tests::{photon_settings, render_passes_with};

fn random_quad(rng: &mut Rng) -> QuadLight {
    let mut r = || Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
    let (c, eu, ev) = (r(), r(), r());
    QuadLight::new(c, eu, ev)
}

/// |det| of the 3×3 Jacobian of `g` at `p` by central differences (f64).
fn fd_det(g: impl Fn(DVec3) -> DVec3, p: DVec3) -> f64 {
    let h = 1e-6;
    let col = |e: DVec3| (g(p + e * h) - g(p - e * h)) / (2.0 * h);
    let (a, b, c) = (col(DVec3::X), col(DVec3::Y), col(DVec3::Z));
    a.dot(b.cross(c)).abs()
}

/// The merge vertex minus the camera point, as a function of the
/// integrated parameters: the light point `xl(a)` moved along ω by t, minus
/// o + s d.
fn offset(xl: impl Fn(f64) -> DVec3, w: DVec3, d: DVec3) -> impl Fn(DVec3) -> DVec3 {
    move |p: DVec3| xl(p.x) + w * p.y - d * p.z
}

/// Each light plane's Jacobian (in the light's parameters u, v ∈ [0, 1] and
/// lengths, as the MIS proxies use it) equals |det| of the finite-difference
/// Jacobian of the map from its integrated dimensions to the merge vertex:
/// (u, t, s), (v, t, s), (u, v, s), and for `ua-planes-smis` the mean over
/// 4096 rotations of the chord map (position along the chord in [0, 1], t,
/// s); for `ua-planes` and `ua-planes-cmis`, whose family proxy uses
/// Cauchy's mean chord π A / P, that times the mean over rotations of the
/// unit-chord map's.
#[test]
fn light_plane_jacobians_match_finite_differences() {
    let mut rng = Rng::new(23, 1);
    let mut worst = 0.0f64;
    for case in 0..40 {
        let q = random_quad(&mut rng);
        let [u, v] = rng.uniform2();
        let xl = q.corner + q.edge_u * u + q.edge_v * v;
        let mut w = uniform_sphere(rng.uniform2());
        if w.dot(q.normal) < 0.0 {
            w = -w;
        }
        let d = uniform_sphere(rng.uniform2());
        let (c, eu, ev) = (q.corner.as_dvec3(), q.edge_u.as_dvec3(), q.edge_v.as_dvec3());
        let (w64, d64) = (w.as_dvec3(), d.as_dvec3());
        let (u64_, v64) = (u as f64, v as f64);
        let p = DVec3::new(0.3, 0.7, 1.1);
        let want_ut = fd_det(offset(|a| c + eu * a + ev * v64, w64, d64), p);
        let want_vt = fd_det(offset(|a| c + eu * u64_ + ev * a, w64, d64), p);
        // (u, v, s) with the flight fixed.
        let want_uv = fd_det(move |p: DVec3| c + eu * p.x + ev * p.y + w64 * 0.7 - d64 * p.z, p);
        let n = 4096;
        let (mut sum, mut sum_unit) = (0.0, 0.0);
        for k in 0..n {
            let alpha = (k as f32 + 0.5) / n as f32 * std::f32::consts::PI;
            let (p1, e) = q.chord(xl, alpha);
            let (p1, e) = (p1.as_dvec3(), e.as_dvec3());
            sum += fd_det(offset(move |a| p1 + e * a, w64, d64), p);
            let e = e.normalize();
            sum_unit += fd_det(offset(move |a| p1 + e * a, w64, d64), p);
        }
        let want_smis = sum / n as f64;
        // Cauchy's mean chord π A / P times the mean unit-chord Jacobian.
        let mean_chord = std::f64::consts::PI * eu.cross(ev).length() / (2.0 * (eu.length() + ev.length()));
        let want_ua = mean_chord * sum_unit / n as f64;
        for (form, want) in [
            (LightPlane::Ut, want_ut),
            (LightPlane::Vt, want_vt),
            (LightPlane::Uv, want_uv),
            (LightPlane::Ua, want_ua),
            (LightPlane::UaCmis, want_ua),
            (LightPlane::UaSmis, want_smis),
        ] {
            let got = jacobian(form, &q, xl, w, d) as f64;
            let scale = eu.length() * ev.length().max(1.0);
            let err = (got - want).abs() / (want.abs() + 1e-3 * scale);
            worst = worst.max(err);
            // The rotated mean is a 4096-point midpoint sum of a kinked
            // integrand: 1e-3; the others are exact maps, f32 against f64.
            let tol = if form.rotated() { 1e-3 } else { 1e-4 };
            assert!(
                err < tol,
                "case {case} {}: Jacobian {got}, finite differences {want}",
                form.name()
            );
        }
    }
    eprintln!("worst relative error {worst:.2e}");
}

/// (2/π) sqrt(k₁² + k₂²) is the mean over α ∈ [0, π) of |(e_α × ω)·d| for
/// unit in-plane e_α: checked against a 100 000-point midpoint sum, also
/// where ω and d are nearly parallel and where both lie nearly in the
/// light's plane (the continuous-MIS Jacobian's only zeros).
#[test]
fn continuous_mis_jacobian_is_the_mean_over_rotations() {
    let mut rng = Rng::new(29, 2);
    for case in 0..40 {
        let q = random_quad(&mut rng);
        let mut w = uniform_sphere(rng.uniform2());
        let mut d = uniform_sphere(rng.uniform2());
        match case % 4 {
            1 => d = (w + uniform_sphere(rng.uniform2()) * 1e-3).normalize(),
            2 => {
                w = (w - q.normal * q.normal.dot(w) + q.normal * 1e-3).normalize();
                d = (d - q.normal * q.normal.dot(d)).normalize();
            }
            _ => {}
        }
        let uh = q.edge_u.normalize().as_dvec3();
        let wh = q.normal.cross(q.edge_u.normalize()).as_dvec3();
        let m = w.as_dvec3().cross(d.as_dvec3());
        let n = 100_000;
        let sum: f64 = (0..n)
            .map(|k| {
                let a = (k as f64 + 0.5) / n as f64 * std::f64::consts::PI;
                (uh * a.cos() + wh * a.sin()).dot(m).abs()
            })
            .sum();
        let want = sum / n as f64;
        let got = cmis_jacobian(&q, w, d) as f64;
        assert!(
            (got - want).abs() <= 1e-4 * want + 1e-9,
            "case {case}: (2/π) R = {got}, numerical mean {want}"
        );
    }
}

/// Expected relMSE from the variance between passes: the mean over pixels
/// and channels of s² / (n (m² + 0.01)) (the estimators are unbiased:
/// `single_scattering.rs`), per row of a 16-wide image and overall.
fn own_rel_mse(stats: &psurf_tests::PassStats) -> (f64, Vec<f64>) {
    let per_pixel: Vec<f64> = stats
        .mean
        .iter()
        .zip(&stats.se)
        .map(|(m, se)| (0..3).map(|c| se[c] * se[c] / (m[c] * m[c] + 0.01)).sum::<f64>() / 3.0)
        .collect();
    let rows = per_pixel.chunks(16).map(|r| r.iter().sum::<f64>() / 16.0).collect();
    (per_pixel.iter().sum::<f64>() / per_pixel.len() as f64, rows)
}

/// On `fog-room --paths single` with the light turned 45° about the
/// vertical (so that neither edge runs along the view; with the built-in
/// light, `edge_u` is across the view and `ut-planes` alone are within 3%
/// of the combinations, measured), the camera looking horizontally, so
/// that camera rays in the middle rows run parallel to the light: at equal
/// photon paths the MIS combinations `ut-planes+vt-planes+uv-planes` and
/// `ua-planes-cmis+uv-planes` have lower error than each of their members
/// alone, `uv-planes`' worst rows are those at the horizon, and there the
/// combinations' error is a fraction of its own.
#[test]
fn light_plane_combinations_beat_their_members() {
    let scene = small_with("fog-room", "[16, 16]", |t| {
        let old = r#""corner": [-0.25, 1.98, -0.25],
      "edge_u": [0.5, 0, 0],
      "edge_v": [0, 0, 0.5],"#;
        assert!(t.contains(old), "fog-room's light");
        t.replace(
            old,
            r#""corner": [0, 1.98, -0.353553],
      "edge_u": [0.353553, 0, 0.353553],
      "edge_v": [-0.353553, 0, 0.353553],"#,
        )
    });
    let pt = PtConfig::new(PathClass::Single, 6);
    let (photons, spp, passes) = (400, 2, 128);
    let sets = [
        "uv-planes",
        "ut-planes",
        "vt-planes",
        "ua-planes-cmis",
        "ut-planes+vt-planes+uv-planes",
        "ua-planes-cmis+uv-planes",
    ];
    let mut err = std::collections::HashMap::new();
    let mut rows = std::collections::HashMap::new();
    for (k, spec) in sets.iter().enumerate() {
        let seed = 300 + k as u64;
        let settings = photon_settings(pt, spec, Combine::Mis, photons, spp);
        let stats = render_passes_with(&scene, &settings, passes, seed);
        let (e, row) = own_rel_mse(&stats);
        eprintln!("{spec} (seed {seed}): relMSE {e:.3e}, per row {row:?}");
        err.insert(*spec, e);
        rows.insert(*spec, row);
    }
    for (combo, members) in [
        (
            "ut-planes+vt-planes+uv-planes",
            &["ut-planes", "vt-planes", "uv-planes"][..],
        ),
        ("ua-planes-cmis+uv-planes", &["ua-planes-cmis", "uv-planes"][..]),
    ] {
        for m in members {
            assert!(
                err[combo] < err[m],
                "{combo}: relMSE {} not below {m}'s {}",
                err[combo],
                err[m]
            );
        }
    }
    // The horizon lies between rows 7 and 8 of 16.
    let uv = &rows["uv-planes"];
    let worst = (0..16).max_by(|&a, &b| uv[a].total_cmp(&uv[b])).unwrap();
    assert!((6..=9).contains(&worst), "uv-planes' worst row is {worst}: {uv:?}");
    for combo in ["ut-planes+vt-planes+uv-planes", "ua-planes-cmis+uv-planes"] {
        assert!(
            rows[combo][worst] < 0.25 * uv[worst],
            "{combo}: row {worst} relMSE {} vs uv-planes' {}",
            rows[combo][worst],
            uv[worst]
        );
    }
}

/// uv-surfaces' Jacobian |n* · d| (in the area measure of the light): the
/// finite-difference Jacobian of (θ, φ, s) ↦ x_l(θ, φ) + t̂ ω - (o + s d)
/// on a sphere light, divided by the area element R² sin θ, and of
/// (a, b, s) on a triangle, divided by twice its area.
#[test]
fn uv_surface_jacobian_matches_finite_differences() {
    let mut rng = Rng::new(31, 4);
    for case in 0..40 {
        let c = (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0).as_dvec3();
        let r = 0.2 + rng.uniform() as f64;
        let (w, d) = (
            uniform_sphere(rng.uniform2()).as_dvec3(),
            uniform_sphere(rng.uniform2()).as_dvec3(),
        );
        let t = 0.7;
        let (th, ph) = (
            0.2 + 2.7 * rng.uniform() as f64,
            std::f64::consts::TAU * rng.uniform() as f64,
        );
        let x = move |p: DVec3| {
            let n = DVec3::new(p.x.sin() * p.y.cos(), p.x.sin() * p.y.sin(), p.x.cos());
            c + n * r + w * t - d * p.z
        };
        let n = DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
        let want = fd_det(x, DVec3::new(th, ph, 0.5)) / (r * r * th.sin());
        let got = n.dot(d).abs();
        assert!(
            (got - want).abs() < 1e-5 * (1.0 + want),
            "case {case} (sphere): |n·d| {got}, finite differences {want}"
        );
        let p = [0, 1, 2].map(|_| (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0).as_dvec3());
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let tri = move |q: DVec3| p[0] + e1 * q.x + e2 * q.y + w * t - d * q.z;
        let want = fd_det(tri, DVec3::new(0.2, 0.3, 0.5)) / e1.cross(e2).length();
        let got = e1.cross(e2).normalize().dot(d).abs();
        assert!(
            (got - want).abs() < 1e-5 * (1.0 + want),
            "case {case} (triangle): |n·d| {got}, finite differences {want}"
        );
    }
}
