//! (t_i, t_j)-planes: shift the lengths of photon segments i and j (i > j);
//! the merge vertex sweeps the parallelogram x_i + Σ_{k≠i,j} t_k ω_k + a ω_i + b ω_j
//! (docs/math/planes.md). (t_1, t_2) is the 0D photon plane of Bitterli & Jarosz 2017.
//!
//! Survival form: a ∈ [0, min(t̂_i, t_vis)] (the sampled length bounds the
//! transmittance, the visible part bounds occlusion from the unmoved x_i),
//! b ∈ [0, t̂_j]; every moved vertex must lie in the medium and every moved
//! segment is re-connected with a shadow ray. Per hit
//!
//! ```text
//! C = W · S(a) S(b) · ρ(ω_1 · -d) · T_cam(s) / J,   J = |(ω_i × ω_j) · d|,
//! W = β_i⁺ σ_s^i Π_{k<i, k≠j} [T/p](t_k) / N
//! ```
//!
//! with S the chromatic survival correction (1 in gray media).

use super::Build;
use super::mis::PathKey;
use super::mis::ProxyPath;
use super::{EvalContext, Kind, Segment, Shading, Surface, usable};
use crate::geometry::Aabb;
use crate::lanes::{Lane, V3, cross, dot};
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// Hits with J = |(ω_i × ω_j)·d| below this are dropped. J is a sine, and
/// in f32 the determinant of the 3×3 system carries a rounding error of
/// about 1e-7 relative to the edge lengths, so smaller values are noise.
/// For a ray direction spread over the sphere the dropped set has probability
/// O(1e-6), and since the hit probability is ∝ J while the value is ∝ 1/J,
/// it holds an O(1e-6) fraction of the plane's expected value: that is the
/// bias bound. MIS partners (other planes) carry these paths instead.
pub const PLANE_MIN_SIN: f32 = 1.0e-6;

/// A (t_i, t_j)-plane primitive.
#[derive(Clone, Copy, Debug)]
pub struct PlanePrim {
    /// Corner at a = a0, b = 0.
    pub o: Vec3,
    /// Edge along ω_i, of length `len_a`.
    pub e_a: Vec3,
    /// Edge along ω_j, of length `len_b`.
    pub e_b: Vec3,
    /// a at the corner: where the medium starts along segment i.
    pub a0: f32,
    /// Extent of a past `a0`.
    pub len_a: f32,
    /// Extent of b.
    pub len_b: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// The photon path it was built from.
    pub key: PathKey,
}

/// The part of a plane the intersection test reads, kept apart from the
/// rest so that the primitives a ray is tested against stay compact (40 bytes).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct PlaneHot {
    /// Corner.
    pub o: Vec3,
    /// First edge.
    pub e_a: Vec3,
    /// Second edge.
    pub e_b: Vec3,
    /// Determinants at or below this are dropped: [`PLANE_MIN_SIN`] × the edge lengths.
    pub min_det: f32,
}

/// Where a camera ray crosses a plane: `o + u e_a + v e_b = ray.o + s d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneHit {
    /// Parameter along `e_a`, in [0, 1].
    pub u: f32,
    /// Parameter along `e_b`, in [0, 1].
    pub v: f32,
    /// Distance along the camera ray.
    pub s: f32,
    /// `e_a · (d × e_b)`.
    pub det: f32,
}

/// The ray–parallelogram test (Möller–Trumbore without the triangle bound)
/// on the open segment `(s_min, s_max)`.
#[inline(always)]
pub fn intersect(h: &PlaneHot, ray: &crate::geometry::Ray, s_min: f32, s_max: f32) -> Option<PlaneHit> {
    // Computed without early exits: one well-predicted branch at the end is
    // cheaper than three data-dependent ones (most tests miss).
    let d = ray.d;
    let pvec = d.cross(h.e_b);
    let det = h.e_a.dot(pvec);
    let tvec = ray.o - h.o;
    let qvec = tvec.cross(h.e_a);
    let inv = 1.0 / det;
    let u = tvec.dot(pvec) * inv;
    let v = d.dot(qvec) * inv;
    let s = h.e_b.dot(qvec) * inv;
    let ok = (det.abs() > h.min_det) & (0.0..=1.0).contains(&u) & (0.0..=1.0).contains(&v) & (s > s_min) & (s < s_max);
    ok.then_some(PlaneHit { u, v, s, det })
}

impl PlanePrim {
    /// The data the intersection test reads.
    pub fn hot(&self) -> PlaneHot {
        PlaneHot {
            o: self.o,
            e_a: self.e_a,
            e_b: self.e_b,
            min_det: PLANE_MIN_SIN * self.len_a * self.len_b,
        }
    }
}

/// The parallelogram's box.
impl super::Bounded for PlanePrim {
    fn bounds(&self) -> Aabb {
        let c = [
            self.o,
            self.o + self.e_a,
            self.o + self.e_b,
            self.o + self.e_a + self.e_b,
        ];
        c[1..].iter().fold(Aabb::new(c[0], c[0]), |b, p| b.with_point(*p))
    }
}

impl Surface for PlanePrim {
    type Hit = PlaneHit;
    type Hits = [Option<PlaneHit>; 1];

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<PlaneHit>; 1] {
        [intersect(&self.hot(), &seg.ray, seg.s_min, seg.s_max)]
    }

    #[inline]
    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, hit: Self::Hit) -> Rgb {
        let (ctx, seg, rays) = (at.ctx, at.seg, &mut *at.rays);
        shade(ctx, self, hit, seg, rays)
    }
}

/// Builds the (t_i, t_j)-planes of one photon path (`base` = index of its
/// first vertex in the global array) for every merge length in `coverage`.
pub(super) fn build(b: &Build<'_>, i: usize, j: usize, out: &mut Vec<PlanePrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for m in i..path.len() {
        if !coverage.contains(m as u32) {
            continue;
        }
        let xi = &path[m - i];
        if !xi.is_real() {
            continue;
        }
        let a_max = xi.t_hat.min(xi.t_vis);
        let len_b = path[m - j].t_hat;
        if !(a_max > xi.t_enter && a_max.is_finite() && len_b > 0.0 && len_b.is_finite()) {
            continue;
        }
        let mut o = xi.pos + xi.dir * xi.t_enter;
        let mut weight = xi.beta * inv_n;
        for k in 1..i {
            weight *= medium.sigma_s;
            if k != j {
                let v = &path[m - k];
                o += v.dir * v.t_hat;
                weight *= v.seg_weight;
            }
        }
        weight *= medium.sigma_s;
        if !(usable(weight) && o.is_finite()) {
            continue;
        }
        let len_a = a_max - xi.t_enter;
        out.push(PlanePrim {
            o,
            e_a: xi.dir * len_a,
            e_b: path[m - j].dir * len_b,
            a0: xi.t_enter,
            len_a,
            len_b,
            weight,
            key: b.key(m),
        });
    }
}

/// A plane hit prepared for shading: the moved photon chain to re-connect
/// and the contribution before visibility and MIS. Shading is split in three
/// ([`prepare`], the re-connection, [`finish`]) so that the 8-ray packet path
/// re-connects the lanes that hit one plane with packet shadow rays, whose
/// directions the lanes share (the plane's edges and the stored photon
/// directions).
#[derive(Clone, Copy, Debug)]
pub struct PlaneShading {
    /// The merge vertex y_0.
    pub y0: Vec3,
    /// The first moved vertex: x'_{i-1} (i > 2) or x'_1 = y_0 - b ω_1 (i = 2).
    pub start: Vec3,
    /// ω_1, the direction arriving at the merge vertex.
    pub w1: Vec3,
    /// The lengths along ω_i and ω_j.
    pub a: f32,
    /// See `a`.
    pub b: f32,
    /// The contribution before visibility and the MIS weight.
    pub c: Rgb,
}

/// The length of segment `k` of the moved chain: `b` for k = j (read
/// without a vertex lookup, so (t_1, t_i)-planes need none), the stored
/// length otherwise. Segments i-1 … 2 run from x'_{i-1} towards the merge
/// vertex along their stored directions; segment 1 is the last one, into
/// y_0 along [`PlaneShading::w1`].
#[inline]
pub fn moved_length(verts: &[crate::photon::PhotonVertex], p: &PlanePrim, k: usize, j: usize, b: f32) -> f32 {
    if k == j {
        b
    } else {
        verts[p.key.vertex as usize - k].t_hat
    }
}

/// The plane's (i, j), or `None` if its member is not a plane.
#[inline]
pub fn indices<G: SceneGeometry + ?Sized>(ctx: &EvalContext<'_, G>, p: &PlanePrim) -> Option<(usize, usize)> {
    match ctx.set.members[p.key.member as usize] {
        Kind::Plane { i, j } => Some((i as usize, j as usize)),
        _ => None,
    }
}

/// The first step of [`shade`]: where the hit moves the photon chain, and
/// the contribution before visibility and MIS.
#[inline]
pub fn prepare<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    p: &PlanePrim,
    (i, j): (usize, usize),
    hit: PlaneHit,
    seg: &Segment,
) -> PlaneShading {
    let ray = &seg.ray;
    let d = ray.d;
    let PlaneHit { u, v, s, det } = hit;
    let jac = det.abs() / (p.len_a * p.len_b);
    let m = p.key.vertex as usize;
    let verts = ctx.vertices;
    let a = p.a0 + u * p.len_a;
    let b = v * p.len_b;
    let y0 = ray.at(s);

    // ω_1, the direction arriving at the merge vertex: for j = 1 it is the
    // plane's own edge, so (t_1, t_i)-planes need no photon-vertex lookup.
    let w1 = if j == 1 { p.e_b / p.len_b } else { verts[m - 1].dir };
    // The moved chain x'_{i-1} … x'_1 → y0 starts at x'_{i-1}. For i = 2 the
    // chain is the last segment alone, and x'_1 = y0 - b ω_1 needs no vertex lookup.
    let start = if i == 2 {
        y0 - w1 * b
    } else {
        let xi = &verts[m - i];
        xi.pos + xi.dir * a
    };
    let medium = ctx.medium;
    let c = p.weight
        * (medium.phase.eval(w1, -d) / jac)
        * ctx.camera_transmittance(seg, s)
        * medium.survival_weight(a - p.a0)
        * medium.survival_weight(b);
    PlaneShading { y0, start, w1, a, b, c }
}

/// The last step of [`shade`], for a re-connected chain: the MIS weight.
#[inline]
pub fn finish<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    p: &PlanePrim,
    (i, j): (usize, usize),
    sh: &PlaneShading,
    d: Vec3,
) -> Rgb {
    let (a, b) = (sh.a - p.a0, sh.b);
    super::mis::weighted(ctx, p.key, sh.c, sh.y0, d, |z| {
        z.lens[i] = a;
        z.lens[j] = b;
    })
}

/// The contribution of a plane hit (from [`intersect`]) to the radiance
/// arriving along the camera segment: re-connects the moved photon chain,
/// and applies the MIS weight when the set has several members.
pub fn shade<G: SceneGeometry + ?Sized>(
    ctx: &EvalContext<'_, G>,
    p: &PlanePrim,
    hit: PlaneHit,
    seg: &Segment,
    rays: &mut u64,
) -> Rgb {
    let Some(ij) = indices(ctx, p) else {
        return Rgb::ZERO;
    };
    let sh = prepare(ctx, p, ij, hit, seg);
    let verts = ctx.vertices;
    let moved = (2..ij.0).rev().map(|k| {
        let dir = verts[p.key.vertex as usize - k].dir;
        (dir, moved_length(verts, p, k, ij.1, sh.b))
    });
    let len1 = moved_length(verts, p, 1, ij.1, sh.b);
    if !ctx.reconnect(sh.start, moved, sh.y0, sh.w1, len1, rays) {
        return Rgb::ZERO;
    }
    finish(ctx, p, ij, &sh, seg.ray.d)
}

/// The scaled normal ∂x_0/∂t_i × ∂x_0/∂t_j = ω_i × ω_j of the
/// (t_i, t_j)-plane through the directions `wi` and `wj`, over lanes of `L`.
#[inline(always)]
pub fn scaled_normal<L: Lane>(wi: V3<L>, wj: V3<L>) -> V3<L> {
    cross(wi, wj)
}

/// The Jacobian of the (t_i, t_j)-plane on the path `z`, |(ω_i × ω_j) · d|
/// (its MIS proxy's, docs/math/planes.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z, i: usize, j: usize) -> L {
    dot(scaled_normal(z.dir(i), z.dir(j)), z.d()).abs()
}
