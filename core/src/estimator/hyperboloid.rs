//! Photon hyperboloids: integrate the azimuth φ_i (i ≥ 2) at the medium
//! vertex x_i, which spins the sub-path x_{i-1} … x_1 rigidly about the axis
//! line (x_i, a_i = ω_{i+1}), and the length t_1 of the last segment; the
//! merge vertex sweeps the surface of revolution of the segment
//! x_1 + t ω_1, t ∈ (0, t̂_1] (survival on t_1), a one-sheet hyperboloid
//! (docs/math/hyperboloids.md). Per root,
//!
//! ```text
//! C = W · S(t_1*) ρ(ω_1* · -d) T_cam(s) / J,   J = |((a × (y_0* - x_i)) × ω_1*) · d|,
//! W = β_1⁺ σ_s / (2π N).
//! ```
//!
//! The spin leaves every relative angle and length unchanged, so β_1⁺ holds
//! (the phase function at x_i depends only on the angle to a_i). The frames
//! of the downstream vertices co-rotate: the rotation is applied to the
//! stored directions themselves, so no frame is ever rebuilt. Every rotated
//! segment x_i → x_{i-1}^Δ → … → x_1^Δ → y_0* is re-connected with a shadow
//! ray and every rotated vertex must lie in the medium.

use super::Build;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::spun_chain::{self, SpunChain};
use super::{Segment, Shading, Surface, circle_bounds, clip_bounds, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, RayLanes, V3, add, cross, dot, is_finite, length, map2, nan, scale, splat3, sub};
use crate::math::{PI, quadratic_roots_lanes, safe_sqrt, spin_apply_lanes, spin_between_lanes};
use crate::medium::Medium;
use crate::photon::{PhotonVertex, VertexKind};
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Hits with J at or below this times the spin radius |a × (y_0* - x_i)| are
/// dropped (grazing hits); the bias bound is that of
/// [`super::plane::PLANE_MIN_SIN`].
pub const HYPERBOLOID_MIN_SIN: f32 = 1.0e-6;

/// Roots whose ray point lies farther than this times the configuration's
/// size from the surface are rejected (see [`intersect`]).
///
/// Whole contributions agree with f64 within 2.5e-4 relative (bound 1e-3)
/// where |n̂ · d| and the spin radius over the size are at least 0.1
/// (`tests/tests/contributions.rs`); the error grows as the inverse of both.
pub const HYPERBOLOID_ROOT_TOL: f32 = 64.0 * f32::EPSILON;

/// A photon hyperboloid.
#[derive(Clone, Copy, Debug)]
pub struct HyperboloidPrim {
    /// x_i, on the spin axis.
    pub pivot: Vec3,
    /// Unit spin axis a_i.
    pub axis: Vec3,
    /// x_1, the start of the revolved segment.
    pub x1: Vec3,
    /// Unit direction ω_1 of the revolved segment.
    pub w1: Vec3,
    /// Its length bound t̂_1.
    pub len: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// Spin vertex index i.
    pub i: u8,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// Camera-ray distance and segment parameter of a crossing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HyperboloidHit {
    /// Distance along the camera ray.
    pub s: f32,
    /// Parameter t of the revolved segment x_1 + t ω_1.
    pub t: f32,
}

/// The crossings of `o + s d` with the revolution of `x1 + t w1`,
/// t ∈ (0, len], about the line (pivot, a), with s in (s_min, s_max).
///
/// A point is on the surface iff it has the same axial height and the same
/// distance from the pivot as some point of the line:
/// (1) α s - β t = γ with α = d·a, β = ω_1·a, γ = (P - Q)·a, and
/// (2) |Q + s d|² = |P + t ω_1|², with P = x_1 - pivot, Q = o - pivot.
/// (1) is solved as (s, t) = (s0, t0) + λ (β, α), which needs no division by
/// β (the revolution of a line perpendicular to the axis is a planar annulus)
/// nor by α; (2) is then A λ² + 2B λ + C = 0 with A = (β - α)(β + α),
/// B = β (U·d) - α (V·ω_1), C = (U - V)·(U + V), U = Q + s0 d, V = P + t0 ω_1,
/// solved by [`crate::math::quadratic_roots`] (A → 0 when the ray makes the generator's
/// angle with the axis: the degree drops and one root goes to infinity).
/// The ray is taken from its point nearest the pivot, and each root is kept
/// only if its point lies within [`HYPERBOLOID_ROOT_TOL`] of the surface.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn intersect(
    pivot: Vec3,
    a: Vec3,
    x1: Vec3,
    w1: Vec3,
    len: f32,
    o: Vec3,
    d: Vec3,
    s_min: f32,
    s_max: f32,
) -> [Option<HyperboloidHit>; 2] {
    let r = intersect_lanes(
        splat3(pivot),
        splat3(a),
        splat3(x1),
        splat3(w1),
        len,
        RayLanes::one(o, d, s_min, s_max),
    );
    r.map(|[s, t]| (!s.is_nan()).then_some(HyperboloidHit { s, t }))
}

/// [`intersect`] in lanes of `L` (the packet kernels' form; one formula):
/// per root `[s, t]`, with s NaN where there is none.
#[inline(always)]
pub fn intersect_lanes<L: Lane>(pivot: V3<L>, a: V3<L>, x1: V3<L>, w1: V3<L>, len: L, ray: RayLanes<L>) -> [[L; 2]; 2] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let zero = L::splat(0.0);
    // Work from the ray's point nearest the pivot (no cancellation for rays from afar).
    let op = sub(o, pivot);
    let s_c = -dot(op, d);
    let p = sub(x1, pivot);
    let q = add(op, scale(d, s_c));
    let (alpha, beta) = (dot(d, a), dot(w1, a));
    let gamma = dot(sub(p, q), a);
    let n2 = alpha * alpha + beta * beta;
    let s0 = gamma * alpha / n2;
    let t0 = -gamma * beta / n2;
    let u = add(q, scale(d, s0));
    let v = add(p, scale(w1, t0));
    let qa = (beta - alpha) * (beta + alpha);
    let qb = beta * dot(u, d) - alpha * dot(v, w1);
    let qc = dot(sub(u, v), add(u, v));
    map2(quadratic_roots_lanes(qa, qb, qc), |lambda| {
        let s = s0 + lambda * beta;
        let t = t0 + lambda * alpha;
        let range = n2.gt(zero) & (s + s_c).gt(s_min) & (s + s_c).lt(s_max) & t.gt(zero) & t.le(len);
        if !L::any(range) {
            return [nan(); 2];
        }
        // Keep the root only if the ray point lies on the surface: at equal
        // heights, the radius mismatch times the cosine of the meridian slope
        // (near-double roots of the squared equation can be far off).
        let (y, l) = (add(q, scale(d, s)), add(p, scale(w1, t)));
        let (yr, lr) = (sub(y, scale(a, dot(y, a))), sub(l, scale(a, dot(l, a))));
        let big_r = length(lr);
        let run = dot(lr, sub(w1, scale(a, beta)));
        let cos_slope = (beta * big_r).abs() / (beta * beta * big_r * big_r + run * run).safe_sqrt();
        let cos_slope = L::select(is_finite(cos_slope), cos_slope, L::splat(1.0));
        let dist = (length(yr) - big_r).abs() * cos_slope;
        let size = length(q) + length(p) + s.abs() + t;
        let ok = range & dist.le(L::splat(HYPERBOLOID_ROOT_TOL) * size);
        [(s + s_c).or_nan(ok), t]
    })
}

/// The scaled normal ∂x_0/∂φ_i × ∂x_0/∂t_1 = (a × (x_0 - x_i)) × ω_1 at
/// the merge vertex `x0` reached along the spun direction `w1`.
/// Over lanes of `L` (one formula, two widths).
#[inline(always)]
pub fn scaled_normal<L: Lane>(axis: V3<L>, pivot: V3<L>, x0: V3<L>, w1: V3<L>) -> V3<L> {
    cross(cross(axis, sub(x0, pivot)), w1)
}

/// A crossing of a hyperboloid in lanes of `L`, before its shadow rays.
#[derive(Clone, Copy, Debug)]
pub struct HyperboloidCrossing<L: Lane> {
    /// The merge vertex y_0*, the spun ω_1*, t_1* = t (t_2 does not move),
    /// the Jacobian, and the lanes that add something before the shadow
    /// rays (not grazing, not on the axis).
    pub at: mis::Crossing<L>,
    /// cos of the spin about a_i that carries x_1 + t ω_1 to y_0*.
    pub cos: L,
    /// Its sin.
    pub sin: L,
}

super::path_origin!(HyperboloidPrim);

impl SpunChain for HyperboloidPrim {
    type Roots<L: Lane> = [L; 2];
    type Crossing<L: Lane> = HyperboloidCrossing<L>;

    fn spin_index(&self) -> usize {
        self.i as usize
    }

    fn pivot(&self) -> Vec3 {
        self.pivot
    }

    /// The crossing `(s, t)` of the camera ray `o + s d`.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, [s, t]: [L; 2]) -> HyperboloidCrossing<L> {
        let y0 = add(o, scale(d, s));
        let pivot = splat3(self.pivot);
        let from = sub(add(splat3(self.x1), scale(splat3(self.w1), t)), pivot);
        let to = sub(y0, pivot);
        let (cos, sin, spun) = spin_between_lanes(self.axis, from, to);
        let w = spin_apply_lanes(self.axis, cos, sin, splat3(self.w1));
        let w1 = scale(w, L::splat(1.0) / length(w));
        let jac = dot(scaled_normal(splat3(self.axis), pivot, y0, w1), d).abs();
        let radius = length(cross(splat3(self.axis), to));
        HyperboloidCrossing {
            at: mis::Crossing::last_moved(y0, (w1, t), jac, spun & jac.gt(L::splat(HYPERBOLOID_MIN_SIN) * radius)),
            cos,
            sin,
        }
    }

    /// The spun ω_1* and the moved t_1* = t.
    #[inline(always)]
    fn moved<L: Lane>(&self, x: &HyperboloidCrossing<L>, _: &[PhotonVertex]) -> mis::Crossing<L> {
        x.at
    }

    /// t_1*: the shadow ray runs the whole moved segment.
    #[inline(always)]
    fn last_len<L: Lane>(&self, m: &mis::Crossing<L>, _: &[PhotonVertex]) -> L {
        m.t1
    }

    /// The spin about a_i applied to `v`.
    #[inline(always)]
    fn spun<L: Lane>(&self, x: &HyperboloidCrossing<L>, _: usize, v: Vec3) -> V3<L> {
        spin_apply_lanes(self.axis, x.cos, x.sin, splat3(v))
    }

    #[inline(always)]
    fn contribution<L: Lane>(
        &self,
        medium: &Medium,
        _: &HyperboloidCrossing<L>,
        m: &mis::Crossing<L>,
        d: V3<L>,
        cam: L,
    ) -> V3<L> {
        mis::moved_length_contribution(self.weight, medium, m, d, cam)
    }
}

super::bounded_by_bbox!(HyperboloidPrim);

impl Surface for HyperboloidPrim {
    type Hit = HyperboloidHit;
    type Hits = [Option<HyperboloidHit>; 2];

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<HyperboloidHit>; 2] {
        let (o, d) = (seg.ray.o, seg.ray.d);
        intersect(
            self.pivot, self.axis, self.x1, self.w1, self.len, o, d, seg.s_min, seg.s_max,
        )
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, hit: Self::Hit) -> Rgb {
        spun_chain::shade(self, at, [hit.s, hit.t], hit.s)
    }
}

/// Hyperboloids spinning about every real medium vertex x_i = `path[k - i]`
/// of one photon path, for merge lengths k in `coverage`.
pub(super) fn build(b: &Build<'_>, i: usize, out: &mut Vec<HyperboloidPrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for k in i + 1..=path.len() {
        if !coverage.contains(k as u32) {
            continue;
        }
        let xi = &path[k - i];
        if xi.kind != VertexKind::Medium {
            continue;
        }
        let x1 = &path[k - 1];
        let axis = path[k - i - 1].dir;
        let len = x1.t_hat;
        let weight = x1.beta * medium.sigma_s * (inv_n / (2.0 * PI));
        if !(positive(len) && usable(weight)) {
            continue;
        }
        // Axial heights are linear along the segment and the distance to the
        // axis is convex, so the box of the two end circles' cylinder bounds it.
        let (p0, p1) = (x1.pos - xi.pos, x1.pos + x1.dir * len - xi.pos);
        let radial = |p: Vec3| safe_sqrt(p.length_squared() - p.dot(axis) * p.dot(axis));
        let r = radial(p0).max(radial(p1));
        let b0 = circle_bounds(xi.pos + axis * p0.dot(axis), axis, r);
        let b1 = circle_bounds(xi.pos + axis * p1.dot(axis), axis, r);
        let Some(bbox) = clip_bounds(b0.union(&b1), medium) else {
            continue;
        };
        out.push(HyperboloidPrim {
            pivot: xi.pos,
            axis,
            x1: x1.pos,
            w1: x1.dir,
            len,
            weight,
            bbox,
            i: i as u8,
            key: b.key(k),
        });
    }
}

/// The Jacobian of photon hyperboloids spinning at x_i on the path `z`
/// (docs/math/hyperboloids.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z, i: usize) -> L {
    dot(scaled_normal(z.dir(i + 1), z.pos(i), z.x0(), z.dir(1)), z.d()).abs()
}
