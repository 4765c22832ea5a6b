//! Photon toroids: integrate two azimuths, φ_i at x_i and φ_j at x_j
//! (i > j ≥ 1), each about its phase sample's axis a_k = ω_{k+1}
//! (docs/math/toroids.md). The spin at x_j moves the merge vertex on a circle
//! about the line (x_j, a_j); the spin at x_i then revolves that circle
//! rigidly about the line (x_i, a_i), so the merge vertex sweeps a surface of
//! revolution whose meridian is the circle's image. Per crossing,
//!
//! ```text
//! C = W · ρ(ω_1* · -d) T_cam(s) / J,
//! J = |((a_i × (y_0* - x_i)) × (a_j* × (y_0* - x_j*))) · d|,
//! W = β_1⁺ [T/p](t̂_1) σ_s / (4π² N).
//! ```
//!
//! Every length and every relative angle is unchanged by the spins, so β
//! holds (the phase functions at x_i and x_j depend only on the angles to
//! their axes); the frames of downstream vertices co-rotate because the
//! rotations are applied to the stored directions themselves. Every spun
//! segment x_i → x_{i-1}* → … → x_1* → y_0* is re-connected with a shadow ray.
//!
//! **Adjacent spins (i = j + 1), the default `toroids` = (2, 1).** The
//! circle's axis line (x_j, ω_i) passes through x_i, so every point of the
//! circle has the same distance from x_i, and so has every point of its
//! revolution: the surface is a zone of the sphere about x_i of radius
//! |x_0 - x_i|, between the heights the circle reaches along a_i. Each point
//! of the zone is reached by two spin pairs (the circle crosses each height
//! twice), and the estimator sums both. [`intersect`] solves the zone with
//! the f32 sphere kernel ([`zone_lanes`]), and the planar annulus
//! (a_i ∥ a_j) as the rank-1 case of the quartic's formulation.

use super::Build;
use super::mis::ProxyPath;
use super::mis::{self, PathKey};
use super::spun_chain::{self, SpunChain};
use super::{Segment, Shading, Surface, circle_bounds, clip_bounds, positive, usable};
use crate::geometry::Aabb;
use crate::lanes::{
    Lane, RayLanes, Real, V3, add, cross, dot, dot64, length, map2, max, min, nan, neg, scale, splat3, sub,
};
use crate::math::{
    PI, orthonormal_basis, quadratic_roots_lanes, quadratic_roots64, safe_sqrt, spin_apply_lanes, spin_between_lanes,
    sqrt64,
};
use crate::medium::Medium;
use crate::photon::{PhotonVertex, VertexKind};
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::vec::Vec;
use glam::DVec3;

/// Hits with J at or below this times the product of the two spin radii
/// |a_i × (y_0* - x_i)| |a_j* × (y_0* - x_j*)| are dropped: grazing hits,
/// tangencies (where the two spin tangents are parallel, at the edges of a
/// spherical zone) and merge vertices on a spin axis. The bias bound is that
/// of [`super::plane::PLANE_MIN_SIN`].
pub const TOROID_MIN_SIN: f32 = 1.0e-6;

/// Where |det M| ≤ this × |M|_F² (see [`intersect`]) the meridian ellipse
/// of non-adjacent spins is treated as the segment it degenerates to (rank
/// 1: nearly parallel spin axes, or a circle axis passing within this
/// relative distance of the pivot). The segment moves each crossing by at
/// most ρ L / cos (ρ = |det M| / |M|_F², L the surface's distance from the
/// pivot, cos the cosine to the normal), and rays within cos² ≲ ρ of
/// tangency may lose the pair of crossings through the thin shell: a bias in
/// configurations of measure ~ρ, of relative size ~ρ^½ in them. Adjacent
/// spins are exact zones ([`Toroid::zone`]) and are not affected.
pub const TOROID_RANK_TOL: f64 = 1.0e-5;

/// A root is kept only if the circle point it gives, adj(M) (h - H0, R - R0) / det M,
/// has unit length to within this. It has exactly that at a root; a
/// stationary point of the quartic that only nearly touches zero, on a thin
/// meridian ellipse, does not. The quartic's value near a root carries a
/// relative error of about ε |M|_F² L⁴ / det² (tiny circles far from the
/// pivot: 1e-4 for a circle 1e-3 of its distance), hence the loose bound.
pub const TOROID_CIRCLE_TOL: f64 = 1.0e-2;

/// Meridian ellipses whose smaller singular value σ_min(M) (in units of L
/// and L², see [`intersect`]) is at least this have their roots isolated in
/// f32 lanes ([`quartic_lanes`]), each then refined by Newton steps in f64
/// ([`Meridian::refine`]); thinner ones are solved in f64 throughout. σ_min
/// is the ellipse's half-width (thin meridians are thin shells: nearly
/// parallel spin axes, circles small against their distance from the
/// pivot); the f32 lanes evaluate the quartic to a few ε / σ_min relative
/// near its roots, so well below it they would lose or invent crossings of
/// rays that only dip into the shell. Above it, they find every crossing of
/// the f64 kernel but those of near-tangent pairs, and no other
/// (`tests/tests/toroid_numerics.rs`); at 1e-4 the tests find a spurious
/// crossing (cos 0.02 to the normal, a ray grazing a thin shell).
pub const TOROID_LANE_SIGMA: f64 = 1.0e-3;

/// Where the f64 Newton steps of [`Meridian::refine`] move an f32 root by
/// more than this (in units of L: a root that is not yet in Newton's
/// quadratic range, next to a double root), the f32 root is kept.
pub const REFINE_STEP_MAX: f64 = 1.0e-3;

/// Step (in units of L) at which the f32 lanes' search for a root of the
/// quartic stops: [`Meridian::refine`]'s two f64 Newton steps take it from
/// there to the f64 root.
pub const ROOT_TOL: f32 = 1.0e-5;

/// Iterations of the f32 lanes' safeguarded Newton search per root (a
/// bisection halves the bracket each step; Newton steps converge in a few).
const QUARTIC_ITERS: usize = 64;

/// A crossing is kept only if the revolved circle point lies within this
/// times its distance from the pivot of the camera-ray point (a guard
/// against roots that fail the geometry; rank-1 meridians shift points by at
/// most [`TOROID_RANK_TOL`] of that).
pub const TOROID_REACH_TOL: f32 = 1.0e-3;

/// The geometry of a toroid: a circle (centre, unit normal a_j, radius,
/// in-plane frame e1, e2 = a_j × e1) revolved about the line (pivot, a_i).
#[derive(Clone, Copy, Debug)]
pub struct Toroid {
    /// x_i, on the revolution axis.
    pub pivot: Vec3,
    /// Unit revolution axis a_i.
    pub axis: Vec3,
    /// Centre of the circle.
    pub center: Vec3,
    /// First in-plane unit vector of the circle.
    pub e1: Vec3,
    /// Second in-plane unit vector of the circle.
    pub e2: Vec3,
    /// Radius of the circle.
    pub radius: f32,
    /// Whether the circle's axis passes through the pivot (adjacent spins):
    /// the surface is then exactly a spherical zone, and is intersected as one
    /// (rounding of the inputs would otherwise make it a meridian ellipse of
    /// relative width ~ε).
    pub zone: bool,
}

/// A crossing: the camera-ray distance and the point of the circle
/// (cos β, sin β in the frame e1, e2) that the revolution carried there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToroidHit {
    /// Distance along the camera ray.
    pub s: f32,
    /// cos β.
    pub cos: f32,
    /// sin β.
    pub sin: f32,
}

/// The ray-independent part of a toroid's intersection, in f64 (see
/// [`intersect`]): the pivot and axis, the meridian ellipse's centre
/// (H0, R0) and matrix M in units of L = the surface's largest distance from
/// the pivot, and how the ellipse is solved.
#[derive(Clone, Copy, Debug)]
pub struct Meridian {
    pivot: DVec3,
    axis: DVec3,
    /// L.
    l: f64,
    /// 1 / L.
    inv_l: f64,
    /// H0 / L.
    h0: f64,
    /// R0 / L².
    r0: f64,
    form: Form,
}

#[derive(Clone, Copy, Debug)]
enum Form {
    /// A spherical zone (adjacent spins), intersected in f32 ([`zone_lanes`]).
    Zone(Zone),
    /// A proper ellipse with σ_min(M) ≥ [`TOROID_LANE_SIGMA`], solved in f32 lanes ([`quartic_lanes`]).
    Quartic(Quartic),
    /// A proper ellipse, solved in f64 lanes ([`Meridian::ellipse_lanes`]).
    Ellipse(Ellipse<f64>),
    /// A segment τ k, τ ∈ [-1, 1], reached from the circle point τ m ± (1 - τ²)^½ m⊥.
    Segment { m: [f64; 2], k: [f64; 2] },
    /// Nothing to hit (a degenerate or non-finite toroid).
    Empty,
}

/// A spherical zone (adjacent spins, [`Toroid::zone`]): the sphere about
/// the pivot through the circle, between the heights along the axis that
/// the circle reaches. A point of it at height h is reached from the two
/// circle points of that height.
#[derive(Clone, Copy, Debug)]
pub struct Zone {
    pivot: Vec3,
    axis: Vec3,
    /// The sphere's radius |C(β) - x_i| (the same for every circle point).
    radius: f32,
    /// The height of the circle's centre along the axis.
    h0: f32,
    /// 1 / the circle's height amplitude r |(e1·a, e2·a)|.
    inv_hn: f32,
    /// (e1·a, e2·a) / |(e1·a, e2·a)|: the circle's highest direction.
    m: [f32; 2],
}

/// A meridian ellipse whose roots are isolated in f32 lanes
/// ([`quartic_lanes`]): the pivot, axis and the ellipse (in units of L and
/// L²), each rounded once from the f64 meridian, and the ellipse in f64 for
/// [`Meridian::refine`].
#[derive(Clone, Copy, Debug)]
pub struct Quartic {
    pivot: Vec3,
    axis: Vec3,
    inv_l: f32,
    h0: f32,
    r0: f32,
    /// The ellipse in f32, each term rounded once from `m64`'s.
    m32: Ellipse<f32>,
    /// The ellipse in f64.
    m64: Ellipse<f64>,
}

impl Meridian {
    /// The f32 form of a well-conditioned meridian ellipse.
    pub fn quartic(&self) -> Option<&Quartic> {
        match &self.form {
            Form::Quartic(q) => Some(q),
            _ => None,
        }
    }

    /// The f64 form of a thin meridian ellipse.
    pub fn ellipse(&self) -> Option<&Ellipse<f64>> {
        match &self.form {
            Form::Ellipse(e) => Some(e),
            _ => None,
        }
    }

    /// The spherical zone, for adjacent spins.
    pub fn zone(&self) -> Option<&Zone> {
        match &self.form {
            Form::Zone(z) => Some(z),
            _ => None,
        }
    }

    /// The ball around the pivot that holds the surface (radius L), in f32
    /// (for conservative culling; [`intersect`] tests it exactly).
    pub fn ball(&self) -> (Vec3, f32) {
        (self.pivot.as_vec3(), self.l as f32)
    }
}

impl Toroid {
    /// The meridian the intersection solves against (computed once per toroid).
    pub fn meridian(&self) -> Meridian {
        self.meridian_with(TOROID_LANE_SIGMA)
    }

    /// The meridian with every proper ellipse solved in f64 (the reference
    /// the f32 lanes are tested against).
    pub fn meridian_f64(&self) -> Meridian {
        self.meridian_with(f64::INFINITY)
    }

    /// The meridian with ellipses of σ_min(M) ≥ `lane_sigma` in f32 lanes
    /// ([`TOROID_LANE_SIGMA`] in [`Toroid::meridian`]).
    fn meridian_with(&self, lane_sigma: f64) -> Meridian {
        let (pivot, axis) = (self.pivot.as_dvec3(), self.axis.as_dvec3());
        // Differences in f64, after the conversion: the inputs are exact there.
        let cc = self.center.as_dvec3() - pivot;
        let (e1, e2, r) = (self.e1.as_dvec3(), self.e2.as_dvec3(), self.radius as f64);
        let (h1, h2) = (r * e1.dot(axis), r * e2.dot(axis));
        let (r1, r2) = (2.0 * r * cc.dot(e1), 2.0 * r * cc.dot(e2));
        let r0 = cc.length_squared() + r * r;
        let r_max = r0 + sqrt64(r1 * r1 + r2 * r2);
        let l = sqrt64(r_max);
        let mut m = Meridian {
            pivot,
            axis,
            l,
            inv_l: 1.0 / l,
            h0: 0.0,
            r0: 1.0,
            form: Form::Empty,
        };
        if !(r_max > 0.0 && r_max.is_finite()) {
            return m;
        }
        if self.zone {
            // Once per toroid in f64 from the f32 inputs, rounded once.
            let hn = sqrt64(h1 * h1 + h2 * h2);
            let radius = sqrt64(cc.length_squared() + r * r);
            // A zone whose 1 / amplitude overflows f32 (a circle all but
            // level, hn below ~3e-39) stays empty: dividing by its rounded
            // amplitude put τ far outside [-1, 1], so it had no crossing either.
            let inv_hn = (1.0 / hn) as f32;
            if hn > 0.0 && inv_hn.is_finite() && radius.is_finite() {
                m.form = Form::Zone(Zone {
                    pivot: self.pivot,
                    axis: self.axis,
                    radius: radius as f32,
                    h0: cc.dot(axis) as f32,
                    inv_hn,
                    m: [(h1 / hn) as f32, (h2 / hn) as f32],
                });
            }
            return m;
        }
        let (il, il2) = (m.inv_l, 1.0 / r_max);
        m.h0 = cc.dot(axis) * il;
        m.r0 = r0 * il2;
        let (h1, h2, r1, r2) = (h1 * il, h2 * il, r1 * il2, r2 * il2);
        let det = h1 * r2 - h2 * r1;
        let fro2 = h1 * h1 + h2 * h2 + r1 * r1 + r2 * r2;
        // σ_max² = λ_max(MᵀM), m its eigenvector.
        let (ma, mb, mc) = (h1 * h1 + r1 * r1, h1 * h2 + r1 * r2, h2 * h2 + r2 * r2);
        let lam = 0.5 * (ma + mc) + sqrt64(0.25 * (ma - mc) * (ma - mc) + mb * mb);
        let ellipse = Ellipse::new(h1, h2, r1, r2, det);
        m.form = if det.abs() >= lane_sigma * sqrt64(lam) {
            let f = |x: f64| x as f32;
            Form::Quartic(Quartic {
                pivot: self.pivot,
                axis: self.axis,
                inv_l: f(il),
                h0: f(m.h0),
                r0: f(m.r0),
                m32: ellipse.map(f),
                m64: ellipse,
            })
        } else if det.abs() > TOROID_RANK_TOL * fro2 {
            Form::Ellipse(ellipse)
        } else {
            // Rank 1: M ≈ k mᵀ.
            let (va, vb) = ([mb, lam - ma], [lam - mc, mb]);
            let v = if va[0] * va[0] + va[1] * va[1] >= vb[0] * vb[0] + vb[1] * vb[1] {
                va
            } else {
                vb
            };
            let vn = sqrt64(v[0] * v[0] + v[1] * v[1]);
            if !(vn > 0.0 && lam > 0.0) {
                return m;
            }
            let mv = [v[0] / vn, v[1] / vn];
            Form::Segment {
                m: mv,
                k: [h1 * mv[0] + h2 * mv[1], r1 * mv[0] + r2 * mv[1]],
            }
        };
        m
    }
}

/// The crossings of `o + s d`, s ∈ (s_min, s_max), with the toroid whose
/// [`Meridian`] is `t`, each with the circle point that reaches it (up to four).
///
/// A point p lies on the surface iff some circle point C(β) has the same
/// height h = (· - x_i)·a and squared distance R = |· - x_i|² from the pivot.
/// Both are affine in (cos β, sin β): (h - H0, R - R0) = M (cos β, sin β)
/// with M = [[H1, H2], [R1, R2]], so the meridian is an ellipse in the (h, R)
/// plane. Along the ray, taken from its point q nearest the pivot, h is
/// linear and R = |q|² + s² quadratic in s (a ray with |q| > L misses at
/// once); eliminating β gives the quartic
/// F(s) = |adj(M) (h - H0, R - R0)|² - det(M)², whose leading coefficient is
/// H1² + H2² (it drops when a_i ∥ a_j, and then the next one carries the
/// roots). It is never expanded into coefficients (whose constant term is a
/// difference of products of four lengths, which cancels): its roots are
/// isolated in the composed form ([`isolate_lanes`]), in f32 lanes refined
/// in f64 ([`quartic_lanes`], [`Meridian::refine`]), or, for thin meridian
/// ellipses ([`TOROID_LANE_SIGMA`]), in f64 from the f32 inputs
/// ([`Meridian::ellipse_lanes`]). The circle point is
/// adj(M) (h - H0, R - R0) / det M.
///
/// Adjacent spins are spherical zones, intersected by [`zone_lanes`].
/// Where M has rank 1 otherwise ([`TOROID_RANK_TOL`]; planar annuli)
/// the ellipse is a segment τ k, τ ∈ [-1, 1]: the surface is the quadric
/// k_2 (h - H0) = k_1 (R - R0) (a sphere, or a plane), solved as a quadratic,
/// and each crossing with |τ| ≤ 1 has two circle points, τ m ± (1 - τ²)^½ m⊥
/// (m the unit right singular vector of M).
///
/// Error: the inputs are exact in f64, each root is found (or refined) to
/// f64 accuracy by safeguarded Newton steps, so the returned s is the f32
/// rounding of a root
/// accurate to about 1e-12 L / cos, with L the distance of the surface from
/// the pivot and cos = J over the product of the two spin radii. Tangent rays
/// give a double root, which neither form reports (it would be dropped by
/// [`TOROID_MIN_SIN`]). Each thin meridian's root is in its slot of the
/// result (one per monotone piece of the quartic), as the f32 lanes' are.
#[inline]
pub fn intersect(t: &Meridian, o: Vec3, d: Vec3, s_min: f32, s_max: f32) -> [Option<ToroidHit>; 4] {
    let mut out = [None; 4];
    match &t.form {
        Form::Zone(z) => {
            let h = zone_lanes(z, RayLanes::one(o, d, s_min, s_max));
            for (o, [s, cos, sin]) in out.iter_mut().zip(h) {
                if !s.is_nan() {
                    *o = Some(ToroidHit { s, cos, sin });
                }
            }
            return out;
        }
        Form::Quartic(q) => {
            let x = quartic_lanes(q, RayLanes::one(o, d, s_min, s_max));
            if x.iter().any(|x| !x.is_nan()) {
                out = t.refine(o, d, s_min, s_max, x);
            }
            return out;
        }
        Form::Ellipse(e) => {
            let h = t.ellipse_lanes(e, &t.ray64(o, d), s_min as f64, s_max as f64);
            for (o, [s, cos, sin]) in out.iter_mut().zip(h) {
                let s = s as f32;
                if s > s_min && s < s_max {
                    *o = Some(ToroidHit {
                        s,
                        cos: cos as f32,
                        sin: sin as f32,
                    });
                }
            }
            return out;
        }
        _ => {}
    }
    let Ray64 {
        dn,
        s_c,
        q2,
        u0,
        v0,
        da,
        ..
    } = t.ray64(o, d);
    if matches!(t.form, Form::Empty) || q2 > 1.0 {
        return out;
    }
    let lo = ((s_min as f64 - s_c) * dn / t.l).max(-1.0 - 1e-9);
    let hi = ((s_max as f64 - s_c) * dn / t.l).min(1.0 + 1e-9);
    if !(lo < hi) {
        return out;
    }
    let mut n = 0;
    let mut emit = |x: f64, cb: f64, sb: f64| {
        let s = (s_c + x * t.l / dn) as f32;
        if s > s_min && s < s_max && n < 4 {
            out[n] = Some(ToroidHit {
                s,
                cos: cb as f32,
                sin: sb as f32,
            });
            n += 1;
        }
    };
    match t.form {
        Form::Segment { m, k } => {
            // k_2 U - k_1 V = 0: qa x² + 2 qb x + qc = 0.
            let mut xs = quadratic_roots64(-k[0], 0.5 * k[1] * da, k[1] * u0 - k[0] * v0);
            if xs[0] > xs[1] {
                xs.swap(0, 1);
            }
            let k2 = k[0] * k[0] + k[1] * k[1];
            for (idx, &x) in xs.iter().enumerate() {
                if !(x > lo && x < hi) || (idx == 1 && x == xs[0]) {
                    continue;
                }
                let tau = ((u0 + da * x) * k[0] + (v0 + x * x) * k[1]) / k2;
                if !(tau.abs() <= 1.0) {
                    continue;
                }
                let sq = sqrt64(1.0 - tau * tau);
                for sign in [1.0, -1.0] {
                    emit(x, tau * m[0] - sign * sq * m[1], tau * m[1] + sign * sq * m[0]);
                }
            }
        }
        // Handled above.
        Form::Empty | Form::Zone(_) | Form::Quartic(_) | Form::Ellipse(_) => {}
    }
    out
}

/// The roots of the quartic of [`intersect`] for `o + s d`, s ∈ (s_min,
/// s_max), with a well-conditioned meridian ellipse ([`TOROID_LANE_SIGMA`]),
/// in lanes of `L` (one formula, two widths): up to four values of the
/// ray parameter x of [`intersect`] in increasing order, NaN where there is
/// none, each to be refined in f64 by [`Meridian::refine`] (which also
/// forms its circle point and checks it).
///
/// The quartic of [`intersect`] is never expanded into coefficients: with
/// x the ray parameter of [`intersect`], u = h - H0 = u0 + da x and
/// v = R - R0 = v0 + x², its value g(x) = P² + W² - det² is formed from
/// (P, W) = adj(M) (u, v), whose absolute errors are those of (u, v) (a few
/// ε, from quantities of size 1), where the expanded coefficients' would
/// be ε |M|² (cancelling to det² at the roots). Roots are isolated by the
/// critical points: those of g' = 2 (P P' + W W') lie between the roots of
/// the quadratic g'' (solved in closed form), those of g between the
/// critical points of g', each found by safeguarded Newton steps
/// (`bracketed_lanes`), and each root of g is the one sign change of a
/// monotone piece ([`isolate_lanes`], which the thin meridians' f64 kernel
/// runs too). Tangent rays (double roots) give no crossing (they are
/// dropped by [`TOROID_MIN_SIN`] anyway).
///
/// Error: a few ε / cos in x (ε L / cos along the ray) from the rounding
/// of (u, v); each of the refinement's Newton steps squares it.
#[inline(always)]
pub fn quartic_lanes<L: Lane>(q: &Quartic, ray: RayLanes<L>) -> [L; 4] {
    let RayLanes { o, d, s_min, s_max } = ray;
    let one = L::splat(1.0);
    let op = sub(o, splat3(q.pivot));
    let dd = dot(d, d);
    let dn = dd.sqrt();
    let s_c = -dot(op, d) / dd;
    let il = L::splat(q.inv_l);
    // The ray's point nearest the pivot, in units of L; x = (s - s_c) |d| / L.
    let p = scale(add(op, scale(d, s_c)), il);
    let p2 = dot(p, p);
    let to_x = dn * il;
    let lo = max((s_min - s_c) * to_x, -one);
    let hi = min((s_max - s_c) * to_x, one);
    let live = p2.le(one) & lo.lt(hi);
    if !L::any(live) {
        return [nan(); 4];
    }
    let axis = splat3(q.axis);
    let da = dot(d, axis) / dn;
    let (u0, v0) = (dot(p, axis) - L::splat(q.h0), p2 - L::splat(q.r0));
    isolate_lanes(&q.m32.map(L::splat), [u0, v0, da], lo, hi, live, (ROOT_TOL as f64, 1.0))
}

/// A meridian ellipse's matrix M = ((H1, H2), (R1, R2)) (units of L and
/// L²), its determinant and the sums H1² + H2², R1² + R2², H1 R1 + H2 R2,
/// in lanes of either precision ([`isolate_lanes`]).
#[derive(Clone, Copy, Debug)]
pub struct Ellipse<L> {
    h1: L,
    h2: L,
    r1: L,
    r2: L,
    det: L,
    hs: L,
    rs: L,
    hr: L,
}

impl Ellipse<f64> {
    /// From M's entries.
    fn new(h1: f64, h2: f64, r1: f64, r2: f64, det: f64) -> Self {
        Ellipse {
            h1,
            h2,
            r1,
            r2,
            det,
            hs: h1 * h1 + h2 * h2,
            rs: r1 * r1 + r2 * r2,
            hr: h1 * r1 + h2 * r2,
        }
    }
}

impl<T: Copy> Ellipse<T> {
    /// `f` of every term (rounded to f32, or splat into lanes).
    #[inline(always)]
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> Ellipse<U> {
        Ellipse {
            h1: f(self.h1),
            h2: f(self.h2),
            r1: f(self.r1),
            r2: f(self.r2),
            det: f(self.det),
            hs: f(self.hs),
            rs: f(self.rs),
            hr: f(self.hr),
        }
    }
}

impl<L: Real> Ellipse<L> {
    /// (P, W) = adj(M) (u, v) at the ray parameter x of the ray with terms
    /// (u0, v0, da) (u = u0 + da x, v = v0 + x²; plain products: the f64
    /// refinement's and circle points' form; the isolation forms it in
    /// fused multiply-adds).
    #[inline(always)]
    fn pw(&self, [u0, v0, da]: [L; 3], x: L) -> (L, L) {
        let (u, v) = (u0 + da * x, v0 + x * x);
        (self.r2 * u - self.h2 * v, self.h1 * v - self.r1 * u)
    }
}

/// The roots x ∈ (`lo`, `hi`) of the quartic g(x) = P² + W² - det² of the
/// ray with terms `ray` = (u0, v0, da) against the meridian ellipse `m`
/// (see [`quartic_lanes`]), in the lanes of `live`, in lanes of either
/// precision (f32 lanes: [`quartic_lanes`]; f64 ones: the thin meridians'
/// kernel of [`intersect`]): up to four values of x in increasing order,
/// NaN where there is none, each to a Newton step below `root_tol` =
/// (tol, floor): tol max(|x|, floor) (units of L).
#[inline(always)]
pub fn isolate_lanes<L: Real>(
    m: &Ellipse<L>,
    ray: [L; 3],
    lo: L,
    hi: L,
    live: L::Mask,
    root_tol: (f64, f64),
) -> [L; 4] {
    let (zero, two) = (L::real(0.0), L::real(2.0));
    let [u0, v0, da] = ray;
    let &Ellipse {
        h1,
        h2,
        r1,
        r2,
        det,
        hs,
        hr,
        rs,
    } = m;
    let det2 = det * det;
    // The ray's terms (u0, v0, da) are arguments of g, and r1 da, r2 da are
    // formed in each evaluation: with them captured (formed once), the
    // kernel measured 15% slower scalar and 22% slower in packets
    // (`surface_intersect_*/toroid`, random rays, on the Intel Xeon). g and
    // gd each form (dp, dw) themselves: returned by `pw` instead, the kernel
    // measured 5% slower scalar and up to 10% in packets.
    let pw = |[u0, v0, da]: [L; 3], x: L| {
        let (u, v) = (L::mul_add(da, x, u0), L::mul_add(x, x, v0));
        (L::mul_add(r2, u, -(h2 * v)), L::mul_add(h1, v, -(r1 * u)))
    };
    // g and g'/2; g'/2 and g''/2.
    let g = |r: [L; 3], x: L| {
        let (pp, w) = pw(r, x);
        let (dp, dw) = (r2 * r[2] - two * h2 * x, two * h1 * x - r1 * r[2]);
        (
            L::mul_add(pp, pp, L::mul_add(w, w, -det2)),
            two * L::mul_add(pp, dp, w * dw),
        )
    };
    let gd = |r: [L; 3], x: L| {
        let (pp, w) = pw(r, x);
        let (dp, dw) = (r2 * r[2] - two * h2 * x, two * h1 * x - r1 * r[2]);
        (pp * dp + w * dw, dp * dp + dw * dw - two * h2 * pp + two * h1 * w)
    };
    // g''/2 = 6 Hs x² - 6 HR da x + Rs da² + 2 Hs v0 - 2 HR u0.
    let z = quadratic_roots_lanes(
        L::real(6.0) * hs,
        L::real(-3.0) * hr * da,
        rs * da * da + two * (hs * v0 - hr * u0),
    )
    .map(|z| L::max(L::min(z, hi), lo));
    let (z1, z2) = (L::min(z[0], z[1]), L::max(z[0], z[1]));
    let change = |a: L, b: L| (a.lt(zero) & b.gt(zero)) | (a.gt(zero) & b.lt(zero));
    let ray = [u0, v0, da];
    // The critical points of g: one per monotone piece of g' that changes sign.
    let ends = [lo, z1, z2, hi];
    let e = ends.map(|x| gd(ray, x).0);
    let crit_live: [L::Mask; 3] = core::array::from_fn(|k| live & change(e[k], e[k + 1]));
    let c = bracketed_lanes(
        [lo, z1, z2],
        [z1, z2, hi],
        [e[0], e[1], e[2]],
        [e[1], e[2], e[3]],
        crit_live,
        (4.0 * L::EPSILON, L::MIN_POSITIVE),
        ray,
        gd,
    );
    let c: [L; 3] = core::array::from_fn(|k| L::select(crit_live[k], c[k], ends[k]));
    // The roots of g: one per monotone piece that changes sign.
    let ends = [lo, c[0], c[1], c[2], hi];
    let f = ends.map(|x| g(ray, x).0);
    let root_live: [L::Mask; 4] = core::array::from_fn(|k| live & change(f[k], f[k + 1]));
    let x = bracketed_lanes(
        [lo, c[0], c[1], c[2]],
        [c[0], c[1], c[2], hi],
        [f[0], f[1], f[2], f[3]],
        [f[1], f[2], f[3], f[4]],
        root_live,
        root_tol,
        ray,
        g,
    );
    core::array::from_fn(|k| x[k].or_nan(root_live[k]))
}

/// The ray `o + s d` against a meridian in f64 (in lanes of `L`), from the
/// f32 inputs (exact there): with x = (s - s_c) |d| / L, h - H0 = u0 + da x
/// and R - R0 = v0 + x² (units of L and L²).
pub struct Ray64<L = f64> {
    /// |d|.
    dn: L,
    /// The distance of the ray's point nearest the pivot.
    s_c: L,
    /// That point's squared distance from the pivot over L² (> 1: a miss).
    q2: L,
    u0: L,
    v0: L,
    /// d · a / |d|.
    da: L,
    /// L / |d|: ray distance per unit of x.
    to_s: L,
}

/// One root of [`Meridian::refine_lanes`] per lane: the refined camera-ray
/// distance (f64) and circle point, and whether the circle point passed
/// [`TOROID_CIRCLE_TOL`] (the ray's range is tested by [`Refined::hit`],
/// on the distance rounded to f32).
#[derive(Clone, Copy, Debug)]
pub struct Refined<L: Real> {
    /// The camera-ray distance.
    pub s: L,
    /// cos β of the circle point.
    pub cos: L,
    /// sin β of the circle point.
    pub sin: L,
    /// The root is there and its circle point has unit length.
    pub ok: L::Mask,
}

impl Refined<f64> {
    /// The crossing, where the circle point passed and the distance rounded
    /// to f32 lies in (`s_min`, `s_max`).
    #[inline(always)]
    pub fn hit(self, s_min: f32, s_max: f32) -> Option<ToroidHit> {
        let s = self.s as f32;
        (self.ok && s > s_min && s < s_max).then_some(ToroidHit {
            s,
            cos: self.cos as f32,
            sin: self.sin as f32,
        })
    }
}

impl Meridian {
    /// [`Ray64`] of `o + s d`: for the f64 kernel of [`intersect`] and
    /// [`Meridian::refine`].
    #[inline(always)]
    fn ray64(&self, o: Vec3, d: Vec3) -> Ray64 {
        self.ray64_lanes(o.as_dvec3().to_array(), d.as_dvec3().to_array())
    }

    /// [`Ray64`] in lanes of `L`. One lane division (1 / |d|), as the divider
    /// is the bottleneck of the refinement in lanes (a 4-lane `vdivpd`
    /// takes about twice a scalar one's throughput on the Intel Xeon).
    #[inline(always)]
    pub fn ray64_lanes<L: Real>(&self, o: [L; 3], d: [L; 3]) -> Ray64<L> {
        let (pivot, axis) = (self.pivot.to_array().map(L::real), self.axis.to_array().map(L::real));
        let dn = dot64(d, d).sqrt();
        let inv_dn = L::real(1.0) / dn;
        let op: [L; 3] = core::array::from_fn(|c| o[c] - pivot[c]);
        let s_c = -dot64(op, d) * (inv_dn * inv_dn);
        let il = L::real(self.inv_l);
        let q: [L; 3] = core::array::from_fn(|c| (op[c] + d[c] * s_c) * il);
        let q2 = dot64(q, q);
        Ray64 {
            dn,
            s_c,
            q2,
            u0: dot64(q, axis) - L::real(self.h0),
            v0: q2 - L::real(self.r0),
            da: dot64(d, axis) * inv_dn,
            to_s: L::real(self.l) * inv_dn,
        }
    }

    /// The crossings of the f64 ray `ray` ([`Meridian::ray64_lanes`]) with
    /// the thin meridian ellipse `e` of this meridian, for s ∈ (`s_min`,
    /// `s_max`) widened by 1e-9 L, in lanes of `L` (the scalar kernel of
    /// [`intersect`] and the packets' thin meridians): [`isolate_lanes`] in
    /// f64, each root to a Newton step of 4 ε |x|, then its circle point
    /// (P, W) / det, kept where its length is 1 within [`TOROID_CIRCLE_TOL`]
    /// and normalized. Per root in order (s, cos β, sin β), s NaN where
    /// there is none; the caller tests s, rounded to f32, against the
    /// interval.
    #[inline(always)]
    pub fn ellipse_lanes<L: Real>(&self, e: &Ellipse<f64>, ray: &Ray64<L>, s_min: L, s_max: L) -> [[L; 3]; 4] {
        let (s_c, u0, v0, da) = (ray.s_c, ray.u0, ray.v0, ray.da);
        let one = L::real(1.0);
        let to_x = ray.dn * L::real(self.inv_l);
        let lo = L::max((s_min - s_c) * to_x, L::real(-1.0 - 1e-9));
        let hi = L::min((s_max - s_c) * to_x, L::real(1.0 + 1e-9));
        let live = ray.q2.le(one) & lo.lt(hi);
        let nan = L::real(f64::NAN);
        if !L::any(live) {
            return [[nan; 3]; 4];
        }
        let m = e.map(L::real);
        let xs = isolate_lanes(&m, [u0, v0, da], lo, hi, live, (4.0 * f64::EPSILON, f64::MIN_POSITIVE));
        xs.map(|x| {
            let (pp, w) = m.pw([u0, v0, da], x);
            let (cb, sb) = (pp / m.det, w / m.det);
            let norm = (cb * cb + sb * sb).sqrt();
            let ok = (norm - one).abs().le(L::real(TOROID_CIRCLE_TOL));
            [(s_c + x * ray.to_s).or_nan(ok), cb / norm, sb / norm]
        })
    }

    /// The crossings of `o + s d`, s ∈ (s_min, s_max), at the f32 roots
    /// `xs` of [`quartic_lanes`] (NaN: none): [`Meridian::refine_lanes`]
    /// at one lane.
    #[inline]
    pub fn refine(&self, o: Vec3, d: Vec3, s_min: f32, s_max: f32, xs: [f32; 4]) -> [Option<ToroidHit>; 4] {
        let Form::Quartic(q) = &self.form else {
            return [None; 4];
        };
        let ray = self.ray64(o, d);
        self.refine_lanes(q, &ray, xs.map(f64::from))
            .map(|r| r.hit(s_min, s_max))
    }

    /// Refines the f32 roots `xs` of [`quartic_lanes`] (NaN: none) of the
    /// ray `ray` ([`Meridian::ray64_lanes`], formed once for all four), in
    /// lanes of `L`, each: two Newton steps on the quartic in f64 (its
    /// composed form, P² + W² - det², from the f64 ray as in [`intersect`];
    /// kept where they move x by at most [`REFINE_STEP_MAX`]), then the
    /// circle point (P, W) / det, kept where its length is 1 within
    /// [`TOROID_CIRCLE_TOL`] (|(P, W)| against |det|, and the point as
    /// sign(det) (P, W) / |(P, W)|: one division). Each step squares the
    /// root's relative error, so s and the circle point are those of the f64
    /// kernel to its accuracy (the circle point's conditioning is
    /// ~1 / σ_min(M)). A root no lane has is skipped.
    #[inline(always)]
    pub fn refine_lanes<L: Real>(&self, q: &Quartic, ray: &Ray64<L>, xs: [L; 4]) -> [Refined<L>; 4] {
        let m = q.m64.map(L::real);
        let Ellipse {
            h1, h2, r1, r2, det, ..
        } = m;
        let (det_abs, det_sign) = (L::real(q.m64.det.abs()), L::real(1.0f64.copysign(q.m64.det)));
        let &Ray64 {
            s_c, u0, v0, da, to_s, ..
        } = ray;
        let two = L::real(2.0);
        let pw = |x: L| m.pw([u0, v0, da], x);
        let newton = |x: L| {
            let (pp, w) = pw(x);
            let g = pp * pp + w * w - det * det;
            let dg = two * (pp * (r2 * da - two * h2 * x) + w * (two * h1 * x - r1 * da));
            x - g / dg
        };
        // A loop rather than `array::map`, whose per-root closure the
        // compiler left out of line (twice the time of the loop in the
        // `toroids:1,3` render).
        // No crossing: an all-false mask (the trait has no constant masks).
        let none = xs[0].is_nan() & !xs[0].is_nan();
        let mut out = [Refined {
            s: xs[0],
            cos: xs[0],
            sin: xs[0],
            ok: none,
        }; 4];
        for (hit, &x0) in out.iter_mut().zip(&xs) {
            let have = !x0.is_nan();
            if !L::any(have) {
                continue;
            }
            let x2 = newton(newton(x0));
            let x = L::select((x2 - x0).abs().le(L::real(REFINE_STEP_MAX)), x2, x0);
            let (pp, w) = pw(x);
            let norm = (pp * pp + w * w).sqrt();
            let to_unit = det_sign / norm;
            *hit = Refined {
                s: s_c + x * to_s,
                cos: pp * to_unit,
                sin: w * to_unit,
                ok: have & (norm - det_abs).abs().le(L::real(TOROID_CIRCLE_TOL) * det_abs),
            };
        }
        out
    }
}

/// In each lane of `live[k]`, the root in (`a[k]`, `b[k]`) of `f` (value
/// and derivative, of the lane's ray terms `ray` and x), which changes
/// sign there once (`fa[k]`, `fb[k]` = its values at the ends):
/// safeguarded Newton steps from the secant point, bisecting where a step
/// leaves the bracket, until a Newton step is below `tol` max(|x|, `floor`)
/// (taken if it stays inside the bracket, else x is kept) or the bracket is
/// one ulp wide (bisecting on a
/// converged step that rounding pointed outside was half of all steps of
/// the critical-point searches and their whole tail of 15-30 iterations).
/// The K searches run together (each skipped once no lane needs it: their
/// dependency chains overlap); a lane's value is frozen once its search
/// converges, so each lane is the same at every width.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn bracketed_lanes<L: Real, const K: usize>(
    mut a: [L; K],
    mut b: [L; K],
    fa: [L; K],
    fb: [L; K],
    live: [L::Mask; K],
    (tol, floor): (f64, f64),
    ray: [L; 3],
    f: impl Fn([L; 3], L) -> (L, L),
) -> [L; K] {
    let (zero, half) = (L::real(0.0), L::real(0.5));
    let (eps, tiny) = (L::real(tol), L::real(floor));
    let neg_a = fa.map(|v| v.lt(zero));
    // The secant point to start (the middle where it is not inside).
    let mut x: [L; K] = core::array::from_fn(|k| {
        let sec = a[k] - fa[k] * (b[k] - a[k]) / (fb[k] - fa[k]);
        L::select(sec.gt(a[k]) & sec.lt(b[k]), sec, half * (a[k] + b[k]))
    });
    let mut done = live.map(|m| !m);
    for _ in 0..QUARTIC_ITERS {
        if !done.iter().any(|&m| L::any(!m)) {
            break;
        }
        for k in 0..K {
            if !L::any(!done[k]) {
                continue;
            }
            let (fx, dfx) = f(ray, x[k]);
            let below = fx.lt(zero);
            let toward_a = (below & neg_a[k]) | (!below & !neg_a[k]);
            a[k] = L::select_state(toward_a, x[k], a[k]);
            b[k] = L::select_state(toward_a, b[k], x[k]);
            let newton = x[k] - fx / dfx;
            let inside = newton.gt(a[k]) & newton.lt(b[k]);
            // A step below the tolerance has converged, inside the bracket
            // or not: near the root the rounding of f(x) can point it
            // either way, and x itself is an end of the bracket by now, so
            // bisecting there would throw the search away from the root.
            let small = (newton - x[k]).abs().le(eps * L::max(x[k].abs(), tiny));
            let next = L::select(inside, newton, L::select(small, x[k], half * (a[k] + b[k])));
            let root = fx.eq(zero);
            let conv = root | small | next.eq(a[k]) | next.eq(b[k]);
            x[k] = L::select_state(done[k] | root, x[k], next);
            done[k] = done[k] | conv;
        }
    }
    x
}

/// The crossings of `o + s d`, s ∈ (s_min, s_max), with a spherical zone,
/// in lanes of `L` (one formula, two widths): per crossing (s, cos β,
/// sin β), s NaN where there is none; the sphere's roots in the order of
/// [`super::sphere::intersect_lanes`], each with its two circle points of
/// the ray point's height, τ m ± (1 - τ²)^½ m⊥ (τ = (h - H_0) / |H|).
///
/// Error: the roots are the sphere kernel's (4ε (|o - x_i| + R) / cos);
/// the circle points are exact for the ray point's height to a few ε (|s| +
/// |o - x_i|) / |H|, which is ill-conditioned only at the zone's edges
/// (|τ| → 1, where the two spin tangents are parallel and
/// [`TOROID_MIN_SIN`] drops the crossing).
#[inline(always)]
pub fn zone_lanes<L: Lane>(z: &Zone, ray: RayLanes<L>) -> [[L; 3]; 4] {
    let (o, d) = (ray.o, ray.d);
    let roots = super::sphere::intersect_lanes(splat3(z.pivot), L::splat(z.radius), ray);
    let v = sub(o, splat3(z.pivot));
    let (m0, m1) = (L::splat(z.m[0]), L::splat(z.m[1]));
    let one = L::splat(1.0);
    // The height over the circle's centre at s, (v + s d)·a - h0, from its
    // terms at the origin (one multiply-add per root).
    let axis = splat3(z.axis);
    let (h_o, h_d) = (dot(v, axis) - L::splat(z.h0), dot(d, axis));
    let hits = map2(roots, |s| {
        let tau = L::mul_add(h_d, s, h_o) * L::splat(z.inv_hn);
        let s = s.or_nan(tau.abs().le(one));
        let sq = ((one - tau) * (one + tau)).safe_sqrt();
        let (p0, p1, q0, q1) = (tau * m0, tau * m1, sq * m1, sq * m0);
        [[s, p0 - q0, p1 + q1], [s, p0 + q0, p1 - q1]]
    });
    [hits[0][0], hits[0][1], hits[1][0], hits[1][1]]
}

/// The scaled normal ∂x_0/∂φ_i × ∂x_0/∂φ_j = (a_i × (x_0 - x_i)) × (a_j × (x_0 - x_j))
/// at the merge vertex `x0`, with the axis a_j and the vertex x_j as spun.
/// Over lanes of `L` (one formula, two widths).
#[inline(always)]
pub fn scaled_normal<L: Lane>(axis_i: V3<L>, xi: V3<L>, axis_j: V3<L>, xj: V3<L>, x0: V3<L>) -> V3<L> {
    cross(cross(axis_i, sub(x0, xi)), cross(axis_j, sub(x0, xj)))
}

/// A crossing of a toroid in lanes of `L`, before its shadow rays: the
/// merge vertex and the two spins that carry the stored path onto it.
#[derive(Clone, Copy, Debug)]
pub struct ToroidCrossing<L: Lane> {
    /// The merge vertex y_0* = o + s d.
    pub y0: V3<L>,
    /// The inner spin about a_j by β - β_0 (cos, sin).
    pub inner: [L; 2],
    /// The outer spin about a_i (cos, sin).
    pub outer: [L; 2],
    /// |scaled normal · d|.
    pub jac: L,
    /// The lanes whose crossing adds something before the shadow rays (the
    /// spun circle point is the hit point, not grazing, off both axes).
    pub ok: L::Mask,
}

impl ToroidPrim {
    /// The spun direction ω_k* (1 ≤ k ≤ i) of the stored direction `v`:
    /// the inner spin for k ≤ j, then the outer one, normalized.
    #[inline(always)]
    pub fn spun_lanes<L: Lane>(&self, x: &ToroidCrossing<L>, k: usize, v: Vec3) -> V3<L> {
        let v = splat3(v);
        let v = if k <= self.j as usize {
            spin_apply_lanes(self.axis_j, x.inner[0], x.inner[1], v)
        } else {
            v
        };
        let w = spin_apply_lanes(self.shape.axis, x.outer[0], x.outer[1], v);
        scale(w, L::splat(1.0) / length(w))
    }
}

super::path_origin!(ToroidPrim);

impl SpunChain for ToroidPrim {
    type Roots<L: Lane> = [L; 3];
    type Crossing<L: Lane> = ToroidCrossing<L>;

    fn spin_index(&self) -> usize {
        self.i as usize
    }

    fn pivot(&self) -> Vec3 {
        self.shape.pivot
    }

    /// The crossing at camera-ray distance `s` whose circle point is
    /// (`cos`, `sin`) β.
    #[inline(always)]
    fn crossing<L: Lane>(&self, o: V3<L>, d: V3<L>, [s, cos, sin]: [L; 3]) -> ToroidCrossing<L> {
        let t = &self.shape;
        let y0 = add(o, scale(d, s));
        let pivot = splat3(t.pivot);
        let rad = L::splat(t.radius);
        let on_circle = add(
            splat3(t.center),
            scale(add(scale(splat3(t.e1), cos), scale(splat3(t.e2), sin)), rad),
        );
        let (c0, s0) = (L::splat(self.cos0), L::splat(self.sin0));
        let inner = [cos * c0 + sin * s0, sin * c0 - cos * s0];
        let to = sub(y0, pivot);
        let (oc, os, spun) = spin_between_lanes(t.axis, sub(on_circle, pivot), to);
        // The spun circle point must be the hit point (it is, up to rounding,
        // whenever heights and distances match).
        let reach = length(to);
        let moved = sub(add(pivot, spin_apply_lanes(t.axis, oc, os, sub(on_circle, pivot))), y0);
        let on = length(moved).le(L::splat(TOROID_REACH_TOL) * reach);
        let axis_j = spin_apply_lanes(t.axis, oc, os, splat3(self.axis_j));
        let xj = add(pivot, spin_apply_lanes(t.axis, oc, os, splat3(self.xj - t.pivot)));
        let jac = dot(scaled_normal(splat3(t.axis), splat3(t.pivot), axis_j, xj, y0), d).abs();
        let radii = length(cross(splat3(t.axis), to)) * length(cross(axis_j, sub(y0, xj)));
        ToroidCrossing {
            y0,
            inner,
            outer: [oc, os],
            jac,
            ok: spun & on & jac.gt(L::splat(TOROID_MIN_SIN) * radii),
        }
    }

    /// The spun ω_1*; t_1 does not move (the MIS weights read its stored
    /// length in the medium).
    #[inline(always)]
    fn moved<L: Lane>(&self, x: &ToroidCrossing<L>, verts: &[PhotonVertex]) -> mis::Crossing<L> {
        let m = self.key.vertex as usize;
        let w1 = self.spun_lanes(x, 1, verts[m - 1].dir);
        let t1 = L::splat(mis::PathView::stored_segment(verts, m, 1).1);
        mis::Crossing::last_moved(x.y0, (w1, t1), x.jac, x.ok)
    }

    /// The stored t̂_1: the shadow ray runs back to x_1*.
    #[inline(always)]
    fn last_len<L: Lane>(&self, _: &mis::Crossing<L>, verts: &[PhotonVertex]) -> L {
        L::splat(verts[self.key.vertex as usize - 1].t_hat)
    }

    #[inline(always)]
    fn spun<L: Lane>(&self, x: &ToroidCrossing<L>, k: usize, v: Vec3) -> V3<L> {
        self.spun_lanes(x, k, v)
    }

    #[inline(always)]
    fn contribution<L: Lane>(
        &self,
        medium: &Medium,
        x: &ToroidCrossing<L>,
        m: &mis::Crossing<L>,
        d: V3<L>,
        cam: L,
    ) -> V3<L> {
        mis::crossing_contribution(
            self.weight,
            medium.phase.eval_lanes(m.w1, neg(d)) / x.jac,
            medium,
            cam,
            None,
        )
    }
}

/// A photon toroid.
///
/// Whole contributions agree with f64 within 8e-4 relative (bound 1e-3;
/// `tests/tests/contributions.rs`, (t_1, t_3)-toroids) where |n̂ · d| and
/// both spin radii over the size are at least 0.1.
#[derive(Clone, Copy, Debug)]
pub struct ToroidPrim {
    /// The surface.
    pub shape: Toroid,
    /// Its intersection data ([`Toroid::meridian`]).
    pub meridian: Meridian,
    /// x_j, the inner spin vertex (on the circle's axis).
    pub xj: Vec3,
    /// The inner spin axis a_j (the circle's normal).
    pub axis_j: Vec3,
    /// cos β_0 of the traced merge vertex on the circle.
    pub cos0: f32,
    /// sin β_0.
    pub sin0: f32,
    /// Ray-independent weight W.
    pub weight: Rgb,
    /// Bounds (clipped to the medium box).
    pub bbox: Aabb,
    /// Outer spin vertex index i.
    pub i: u8,
    /// Inner spin vertex index j.
    pub j: u8,
    /// The photon path it was built from.
    pub key: PathKey,
}

super::bounded_by_bbox!(ToroidPrim);

impl Surface for ToroidPrim {
    type Hit = ToroidHit;
    type Hits = [Option<ToroidHit>; 4];

    #[inline]
    fn hits(&self, seg: &Segment) -> [Option<ToroidHit>; 4] {
        intersect(&self.meridian, seg.ray.o, seg.ray.d, seg.s_min, seg.s_max)
    }

    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, hit: Self::Hit) -> Rgb {
        spun_chain::shade(self, at, [hit.s, hit.cos, hit.sin], hit.s)
    }
}

/// Toroids spinning about every real medium vertex x_i = `path[k - i]` and
/// the vertex x_j = `path[k - j]` of one photon path, for merge lengths k in
/// `coverage`.
pub(super) fn build(b: &Build<'_>, i: usize, j: usize, out: &mut Vec<ToroidPrim>) {
    let (path, medium, coverage, inv_n) = (b.path, b.medium, b.coverage, b.inv_n);
    for k in i + 1..=path.len() {
        if !coverage.contains(k as u32) || path[k - i].kind != VertexKind::Medium {
            continue;
        }
        let (xi, xj, x1) = (&path[k - i], &path[k - j], &path[k - 1]);
        let (axis, axis_j) = (path[k - i - 1].dir, path[k - j - 1].dir);
        let len = x1.t_hat;
        let weight = x1.beta * x1.seg_weight * medium.sigma_s * (inv_n / (4.0 * PI * PI));
        if !(positive(len) && usable(weight)) {
            continue;
        }
        let x0 = x1.pos + x1.dir * len;
        let rel = x0 - xj.pos;
        let center = xj.pos + axis_j * rel.dot(axis_j);
        let radial = x0 - center;
        let radius = radial.length();
        // e1 along a_i's part in the circle's plane, so that H2 = 0.
        let a_in = axis - axis_j * axis.dot(axis_j);
        let e1 = if a_in.length_squared() > 1e-12 {
            a_in.normalize()
        } else {
            orthonormal_basis(axis_j).0
        };
        let e2 = axis_j.cross(e1);
        if !(positive(radius) && e2.is_finite()) {
            continue;
        }
        let (cos0, sin0) = (radial.dot(e1) / radius, radial.dot(e2) / radius);
        // Bounds: the circle's heights along a_i span H0 ± r |a_in|, and its
        // distance from the axis is at most that of its centre plus r.
        let cc = center - xi.pos;
        let h0 = cc.dot(axis);
        let h_amp = radius * a_in.length();
        let rho = safe_sqrt(cc.length_squared() - h0 * h0) + radius;
        let b0 = circle_bounds(xi.pos + axis * (h0 - h_amp), axis, rho);
        let b1 = circle_bounds(xi.pos + axis * (h0 + h_amp), axis, rho);
        let Some(bbox) = clip_bounds(b0.union(&b1), medium) else {
            continue;
        };
        let shape = Toroid {
            pivot: xi.pos,
            axis,
            center,
            e1,
            e2,
            radius,
            zone: i == j + 1,
        };
        out.push(ToroidPrim {
            shape,
            meridian: shape.meridian(),
            xj: xj.pos,
            axis_j,
            cos0,
            sin0,
            weight,
            bbox,
            i: i as u8,
            j: j as u8,
            key: b.key(k),
        });
    }
}

/// The Jacobian of photon toroids spinning at x_i and x_j on the path `z`
/// (docs/math/toroids.md#mis-terms).
#[inline(always)]
pub(crate) fn jacobian<L: Lane, Z: ProxyPath<L>>(z: &Z, i: usize, j: usize) -> L {
    let n = scaled_normal(z.dir(i + 1), z.pos(i), z.dir(j + 1), z.pos(j), z.x0());
    dot(n, z.d()).abs()
}
