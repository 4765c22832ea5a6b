//! Photon planes at quad lights: single scattering from a quad light inside
//! the medium (docs/math/light-planes.md). The light point x_l = c + u e_u + v e_v
//! (uniform over the quad), the cosine-sampled direction ω and the first
//! flight t̂ of a photon path span one parallelogram per estimator:
//!
//! | estimator | kept | integrated | parallelogram | per hit |
//! |---|---|---|---|---|
//! | `ut-planes` | v, ω | u, t | the chord along e_u through x_l, × t̂ ω | W S(t) ρ T_cam / \|(e_u × ω)·d\| |
//! | `vt-planes` | u, ω | v, t | the chord along e_v, × t̂ ω | W S(t) ρ T_cam / \|(e_v × ω)·d\| |
//! | `ua-planes` | offset, ω | along e_α, t | the chord of random angle α, × t̂ ω | W S(t) ρ T_cam / (L_α \|(e_α × ω)·d\|) |
//! | `ua-planes-cmis` | as `ua-planes` | | | W S(t) ρ T_cam / (L_α (2/π) R) |
//! | `ua-planes-smis` | as `ua-planes` | | | W S(t) ρ T_cam / ⟨L_α' \|(e_α' × ω)·d\|⟩_α' |
//! | `uv-planes` | ω, t̂ | u, v | the quad moved by t̂ ω | W (T/p)(t̂) ρ T_cam / \|(e_u × e_v)·d\| |
//!
//! with W = β_l⁺ σ_s / N (β_l⁺ = π A L_e / P_L for every photon of the light),
//! S the chromatic survival correction of the integrated flight, and
//! R = |(ω × d) projected on the light's plane| = sqrt(k₁² + k₂²).
//!
//! **Rotations.** The chord construction (§4.3, item 1): the perpendicular
//! offset of a uniform point has density L_α/A, so each rotated plane alone
//! is unbiased. `ua-planes-cmis` is Deng et al.'s continuous MIS: the
//! Jacobian replaced by its mean over rotations (2/π) R; its weights
//! J_α / ⟨J⟩ average to one over α for every path, so it is unbiased,
//! though, with chord lengths that vary with α, not the balance heuristic.
//! `ua-planes-smis` is the exact balance heuristic over rotations (West et
//! al. 2020): the proxy of rotation α is L_α(x_l*) J_α, and its mean over α
//! has a closed form ([`QuadLight::mean_chord_jacobian`]).
//!
//! **Rotated families in MIS with other estimators.** A rotated plane's
//! contribution is C_α w_α M, with w_α its weight within the family (1,
//! Deng's or the balance heuristic: each averages to one over α) and M =
//! q / (q + Σ_others r) its family's share, where q may be any deterministic
//! function of the path: the sum of the expected contributions is then F
//! for every path. `ua-planes-smis` uses the exact mean ⟨L_α J_α⟩ (the
//! balance heuristic throughout, at the cost of the closed form, in f64, for
//! every hit of every member); `ua-planes` and `ua-planes-cmis` use
//! L̄ (2/π) R with L̄ = π A / P (Cauchy's mean chord of the quad, P its
//! perimeter), which costs a few multiplications and is within a small
//! factor of the exact mean away from the light's corners
//! ([`family_jacobian`]).
//!
//! The rotation angle of a photon path is a hash of its light vertex
//! (position, direction, length: themselves uniform random numbers), so it is
//! uniform on [0, π) and independent of the path in distribution, and the
//! build stays deterministic.
//!
//! One shadow ray y_0* → x_l* per hit. Only single quad lights wholly inside
//! the medium (as for [`super::light_sphere`]): there every flight starts
//! in the medium and its density does not depend on the light point.
//! `uv-planes` are singular where camera rays run parallel to the light
//! (J = A |n · d| → 0) and the chord planes where ω ∥ d; MIS with each other
//! (or with `light-spheres`) covers both.

use super::Build;
use super::light_vertex::{Emitter, QuadLight};
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::plane::{self, PLANE_MIN_SIN, PlaneHit, PlaneHot};
use super::{LightPlane, Segment, Shading, Surface, clip_bounds, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, V3, cross, dot, length_squared, neg, scale, splat3, sub, vec3};
use crate::math::{INV_PI, PI};
use crate::medium::Medium;
use crate::pt::SHADOW_END_EPS;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Deng et al.'s continuous-MIS Jacobian of the rotated planes: the mean
/// over α ∈ [0, π) of |(e_α × ω)·d| for unit in-plane directions e_α, that is
/// (2/π) R with R the norm of the in-plane part of ω × d (docs/math/light-planes.md#rotations).
pub fn cmis_jacobian(q: &QuadLight, w: Vec3, d: Vec3) -> f32 {
    cmis_jacobian_lanes(q, splat3(w), splat3(d))
}

/// [`cmis_jacobian`] in lanes of `L` (the packet shading's form; one formula).
#[inline(always)]
pub fn cmis_jacobian_lanes<L: Lane>(q: &QuadLight, w: V3<L>, d: V3<L>) -> L {
    let m = cross(w, d);
    let n = splat3(q.normal);
    let r = length_squared(sub(m, scale(n, dot(n, m)))).safe_sqrt();
    L::splat(2.0 * INV_PI) * r
}

/// Cauchy's mean chord of the quad, L̄ = π A / P (A its area, P its
/// perimeter): the chord factor of [`family_jacobian`]'s proxy.
#[inline]
fn mean_chord(q: &QuadLight) -> f32 {
    let area = q.edge_u.cross(q.edge_v).length();
    let perimeter = 2.0 * (q.edge_u.length() + q.edge_v.length());
    PI * area / perimeter
}

/// The Jacobian in the MIS proxy of the rotated family `form` (see the
/// module docs): the exact ⟨L_α J_α⟩ for `ua-planes-smis`, else
/// L̄ (2/π) R with Cauchy's mean chord L̄ = π A / P.
pub fn family_jacobian(form: LightPlane, q: &QuadLight, xl: Vec3, w: Vec3, d: Vec3) -> f32 {
    // [`jacobian`]'s rotated forms: every form but the exact mean takes the
    // mean-chord proxy.
    let rotated = if form == LightPlane::UaSmis {
        LightPlane::UaSmis
    } else {
        LightPlane::UaCmis
    };
    jacobian(rotated, q, xl, w, d)
}

/// The Jacobian of light plane `form` on a path with emitted direction `w`
/// from the light point `xl`, camera direction `d`, in the measure of the
/// MIS proxies (the light parameters u, v ∈ [0, 1] and lengths):
/// |(e_u × ω)·d|, |(e_v × ω)·d|, |(e_u × e_v)·d|, or for the rotated
/// families [`family_jacobian`].
pub fn jacobian(form: LightPlane, q: &QuadLight, xl: Vec3, w: Vec3, d: Vec3) -> f32 {
    match jacobian_lanes(form, q, splat3(w), splat3(d)) {
        Some(j) => j,
        None => q.mean_chord_jacobian(xl, w, d),
    }
}

/// [`jacobian`] in lanes of `L` (one formula), for every form but
/// `ua-planes-smis` (`None`: its closed-form mean is formed in f64 per path).
#[inline(always)]
pub fn jacobian_lanes<L: Lane>(form: LightPlane, q: &QuadLight, w: V3<L>, d: V3<L>) -> Option<L> {
    let on = |n: V3<L>| dot(n, d).abs();
    Some(match form {
        LightPlane::Ut => on(cross(splat3(q.edge_u), w)),
        LightPlane::Vt => on(cross(splat3(q.edge_v), w)),
        LightPlane::Uv => on(splat3(q.edge_u.cross(q.edge_v))),
        LightPlane::Ua | LightPlane::UaCmis => L::splat(mean_chord(q)) * cmis_jacobian_lanes(q, w, d),
        LightPlane::UaSmis => return None,
    })
}

/// A photon plane at a quad light.
#[derive(Clone, Copy, Debug)]
pub struct LightPlanePrim {
    /// The parallelogram: a chord of the light and the flight (u along the
    /// chord, v along t̂ ω), or the moved light (`uv-planes`).
    pub hot: PlaneHot,
    /// The emitted direction ω.
    pub dir: Vec3,
    /// The sampled first flight t̂.
    pub t_hat: f32,
    /// The chord length L_α (the rotated families).
    pub chord: f32,
    /// Ray-independent weight: W, or W (T/p)(t̂) for `uv-planes`.
    pub weight: Rgb,
    /// The light.
    pub light: QuadLight,
    /// Which plane.
    pub form: LightPlane,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// The photon path it was built from.
    pub key: PathKey,
}

super::bounded_by_bbox!(LightPlanePrim);

impl Surface for LightPlanePrim {
    type Hit = PlaneHit;
    type Hits = [Option<PlaneHit>; 1];

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<PlaneHit>; 1] {
        [plane::intersect(&self.hot, &seg.ray, seg.s_min, seg.s_max)]
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, hit: Self::Hit) -> Rgb {
        let (ctx, seg, rays) = (at.ctx, at.seg, &mut *at.rays);
        let d = seg.ray.d;
        let y0 = seg.ray.at(hit.s);
        let w = self.dir;
        let t = if self.form == LightPlane::Uv {
            self.t_hat
        } else {
            hit.v * self.t_hat
        };
        let xl = y0 - w * t;
        // |det| = t̂ |(e × ω)·d| for a chord e, |(e_u × e_v)·d| for the moved quad.
        let denom = match self.form {
            LightPlane::Uv => hit.det.abs(),
            LightPlane::Ut | LightPlane::Vt | LightPlane::Ua => hit.det.abs() / self.t_hat,
            LightPlane::UaCmis => self.chord * cmis_jacobian(&self.light, w, d),
            LightPlane::UaSmis => self.light.mean_chord_jacobian(xl, w, d),
        };
        if !(t > 0.0 && denom > 0.0 && ctx.visible(y0, -w, t * (1.0 - SHADOW_END_EPS), rays)) {
            return Rgb::ZERO;
        }
        let medium = ctx.medium;
        let c = vec3(self.contribution(medium, splat3(w), splat3(d), denom, t, hit.s - seg.s_enter));
        let light = self.light;
        mis::weighted(ctx, self.key, c, y0, d, |z| {
            z.set_last(w, t);
            z.set_emitter(&Emitter::Quad(light), w);
        })
    }
}

impl LightPlanePrim {
    /// The contribution before MIS of a crossing with Jacobian `denom`
    /// (|det| / t̂ or its rotation mean), light-to-vertex length `t` and
    /// camera distance `cam` past the medium entry, in lanes of `L` (the
    /// packet shading's form; one formula): W ρ(ω · -d) / denom · T_cam ·
    /// S(t) (S = 1 for `uv-planes`, whose flight is sampled).
    #[inline(always)]
    pub fn contribution<L: Lane>(&self, medium: &Medium, w: V3<L>, d: V3<L>, denom: L, t: L, cam: L) -> V3<L> {
        let q = medium.phase.eval_lanes(w, neg(d)) / denom;
        let flight = (self.form != LightPlane::Uv).then_some(t);
        mis::crossing_contribution(self.weight, q, medium, cam, flight)
    }
}

/// The rotation angle in [0, π) of the photon path whose light vertex is
/// at `pos`, emits along `dir` and flies `t`, for member `member`.
fn rotation(pos: Vec3, dir: Vec3, t: f32, member: u8) -> f32 {
    super::hash_uniform(pos, dir, t, member as u64) * PI
}

/// The plane `form` of one photon path at its quad light, if the light is a
/// single quad inside the medium and single scattering is in `coverage`.
pub(super) fn build(b: &Build<'_>, form: LightPlane, out: &mut Vec<LightPlanePrim>) {
    let (medium, inv_n) = (b.medium, b.inv_n);
    let Some((xl, Emitter::Quad(q))) = super::light_vertex::light_vertex(b) else {
        return;
    };
    let (w, t_hat) = (xl.dir, xl.t_hat);
    let weight = xl.beta * medium.sigma_s * inv_n;
    if !(positive(t_hat) && usable(weight) && q.normal.dot(w) > 0.0) {
        return;
    }
    let (u, v) = q.params(xl.pos);
    let (o, e_a, e_b, chord, weight) = match form {
        LightPlane::Ut => (q.corner + q.edge_v * v, q.edge_u, w * t_hat, 0.0, weight),
        LightPlane::Vt => (q.corner + q.edge_u * u, q.edge_v, w * t_hat, 0.0, weight),
        LightPlane::Uv => (q.corner + w * t_hat, q.edge_u, q.edge_v, 0.0, weight * xl.seg_weight),
        LightPlane::Ua | LightPlane::UaCmis | LightPlane::UaSmis => {
            let alpha = rotation(xl.pos, w, t_hat, b.member);
            let (p1, e) = q.chord(xl.pos, alpha);
            (p1, e, w * t_hat, e.length(), weight)
        }
    };
    let (la, lb) = (e_a.length(), e_b.length());
    if !(positive(la) && positive(lb) && usable(weight)) {
        return;
    }
    let corners = [o + e_a, o + e_b, o + e_a + e_b];
    let bbox = corners.iter().fold(Aabb::new(o, o), |bb, p| bb.with_point(*p));
    let Some(bbox) = clip_bounds(bbox, medium) else {
        return;
    };
    out.push(LightPlanePrim {
        hot: PlaneHot {
            o,
            e_a,
            e_b,
            min_det: PLANE_MIN_SIN * la * lb,
        },
        dir: w,
        t_hat,
        chord,
        weight,
        light: q,
        form,
        bbox,
        key: b.key(1),
    });
}

/// The Jacobian of a light plane on the path `z` ([`jacobian`] at the
/// emitter's quad; 0 elsewhere; NaN for `ua-planes-smis` in lanes that do
/// not form its exact mean), docs/math/light-planes.md#mis-terms.
#[inline(always)]
pub(crate) fn jacobian_of<L: Lane, Z: ProxyPath<L>>(z: &Z, form: LightPlane) -> L {
    match z.emitter() {
        Some(t) if t.has_quad => jacobian_lanes(form, &t.quad, z.dir(1), z.d())
            .or_else(|| z.exact_rotation_mean(&t.quad))
            .unwrap_or(L::splat(f32::NAN)),
        _ => L::splat(0.0),
    }
}
