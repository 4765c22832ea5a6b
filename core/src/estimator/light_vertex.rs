//! What the light-vertex estimators (`light-spheres`, `light-cones`, the
//! quad-light planes, `uv-surfaces`) need of the light a photon path starts
//! at: the density with which it samples an emitted direction, the axis its
//! cones turn about, and the shape it was emitted from (photon vertices
//! record the emitting shape of an area light, so every area light works,
//! meshes included: a mesh light picks a triangle in proportion to its area,
//! then a uniform point on it and a cosine direction about its normal).
//!
//! Every light samples its emission in proportion to what it emits (uniform
//! for point lights, uniform in the cone for spots, cosine-weighted for area
//! lights), so E(ω)/p(ω) is the same for every direction it emits into and a
//! light-vertex estimator that moves the emitted direction to ω* needs only
//! the density at ω*: I(ω*)/p_light = β_l⁺ p(ω*) (0 where the light does not
//! emit).

use super::mis::PathKey;
use crate::Rgb;
use crate::Vec3;
use crate::geometry::Shape;
use crate::lanes::{Lane, V3, dot, splat3};
use crate::light::Light;
use crate::math::{INV_PI, PI};
use crate::medium::Medium;
use crate::phase::one_minus_plus_cos_lanes;
use crate::photon::{PhotonVertex, VertexKind};

/// The cone axis at point lights (their emission is uniform, so any axis
/// gives the same density of the polar cosine): the scene's up direction.
pub const POINT_AXIS: Vec3 = Vec3::Y;

/// The emitting end of a photon path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Emitter {
    /// A point light.
    Point,
    /// A spot light.
    Spot {
        /// Unit axis.
        axis: Vec3,
        /// 1 - cos of the half-angle.
        one_minus_cos: f32,
    },
    /// A point on a diffuse sphere light.
    Sphere {
        /// The sphere's centre.
        center: Vec3,
        /// Its radius.
        radius: f32,
        /// Unit normal of the emitting side at the point.
        normal: Vec3,
    },
    /// A point on a diffuse quad light (the light-plane estimators move it
    /// over the quad).
    Quad(QuadLight),
    /// A photon's diffuse bounce off a surface (the Lambertian BSDF samples
    /// the cosine about the normal, as a diffuse emitter does).
    Surface {
        /// Unit normal on the side the photon arrives from.
        normal: Vec3,
    },
    /// A point on a diffuse triangle (of a mesh light).
    Triangle {
        /// The triangle's corners.
        p: [Vec3; 3],
        /// Unit normal of the emitting side.
        normal: Vec3,
    },
}

/// A quad light's parallelogram `corner + u edge_u + v edge_v`, u, v ∈ [0, 1],
/// emitting on the side of `normal` = edge_u × edge_v (normalized).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadLight {
    /// Corner.
    pub corner: Vec3,
    /// First edge.
    pub edge_u: Vec3,
    /// Second edge.
    pub edge_v: Vec3,
    /// Unit normal of the emitting side.
    pub normal: Vec3,
}

impl QuadLight {
    /// The quad with these edges.
    pub fn new(corner: Vec3, edge_u: Vec3, edge_v: Vec3) -> Self {
        QuadLight {
            corner,
            edge_u,
            edge_v,
            normal: edge_u.cross(edge_v).normalize(),
        }
    }

    /// The parameters (u, v) of the point of the quad nearest `p` in the
    /// quad's plane, clamped to [0, 1].
    pub fn params(&self, p: Vec3) -> (f32, f32) {
        let n = self.normal;
        let x = p - self.corner;
        let du = self.edge_v.cross(n);
        let dv = n.cross(self.edge_u);
        let u = x.dot(du) / self.edge_u.dot(du);
        let v = x.dot(dv) / self.edge_v.dot(dv);
        (u.clamp(0.0, 1.0), v.clamp(0.0, 1.0))
    }

    /// An orthonormal basis (û, ŵ) of the quad's plane with û along
    /// `edge_u` and ŵ = n × û, and the quad's corners in it, counter-clockwise
    /// seen from the emitting side.
    fn frame(&self) -> (Vec3, Vec3, [[f32; 2]; 4]) {
        let uh = self.edge_u.normalize();
        let wh = self.normal.cross(uh);
        let lu = self.edge_u.length();
        let (a, b) = (self.edge_v.dot(uh), self.edge_v.dot(wh));
        (uh, wh, [[0.0, 0.0], [lu, 0.0], [lu + a, b], [a, b]])
    }

    /// The chord of the quad through its point `p` in the in-plane
    /// direction of angle `alpha` from `edge_u` (towards `edge_v`): its
    /// start and its vector (length L_α(p)).
    pub fn chord(&self, p: Vec3, alpha: f32) -> (Vec3, Vec3) {
        let (uh, wh, q) = self.frame();
        let (s, c) = crate::math::sin_cos(alpha);
        let x = p - self.corner;
        let (px, py) = (x.dot(uh), x.dot(wh));
        let (mut fwd, mut bwd) = (f32::INFINITY, f32::INFINITY);
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            // Outward normal of edge a → b (counter-clockwise polygon).
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = crate::math::sqrt(ex * ex + ey * ey);
            let (nx, ny) = (ey / len, -ex / len);
            let h = ((a[0] - px) * nx + (a[1] - py) * ny).max(0.0);
            let ne = nx * c + ny * s;
            if ne > 0.0 {
                fwd = fwd.min(h / ne);
            } else if ne < 0.0 {
                bwd = bwd.min(h / -ne);
            }
        }
        let e = uh * c + wh * s;
        (p - e * bwd, e * (fwd + bwd))
    }

    /// (1/π) ∫_0^π L_α(x) |(e_α × ω) · d| dα: the mean over rotations of
    /// the chord length through the quad's point `x` times the Jacobian of
    /// the (u_α, t)-plane in direction e_α, for the emitted direction `w`
    /// and the camera direction `d` (docs/math/light-planes.md#rotations, the exact
    /// balance heuristic over rotations with chord lengths). Closed form in
    /// f64: over the quad's edges as seen from x, the chord's far end lies
    /// on the edge at distance h / cos γ (h the distance from x to the edge's
    /// line, γ the angle from its normal), and J = R |sin(θ + φ₀)|, so each
    /// piece between the zeros of J integrates to h R [sin c γ - cos c ln cos γ],
    /// c = ψ + φ₀. Since J has period π, ∫_0^π L_α J = ∫_0^{2π} r(θ) J(θ).
    pub fn mean_chord_jacobian(&self, x: Vec3, w: Vec3, d: Vec3) -> f32 {
        use crate::math::{atan2_64, ln64, sqrt64};
        use core::f64::consts::PI as PI64;
        let (uh, wh, q) = self.frame();
        let m = w.as_dvec3().cross(d.as_dvec3());
        // J(θ) = |k_c cos θ + k_s sin θ| = R |sin(θ + φ₀)|, R sin φ₀ = k_c, R cos φ₀ = k_s.
        let (kc, ks) = (uh.as_dvec3().dot(m), wh.as_dvec3().dot(m));
        let r = sqrt64(kc * kc + ks * ks);
        if !(r > 0.0 && r.is_finite()) {
            return 0.0;
        }
        let xl = (x - self.corner).as_dvec3();
        let (px, py) = (xl.dot(uh.as_dvec3()), xl.dot(wh.as_dvec3()));
        let v = q.map(|c| (c[0] as f64 - px, c[1] as f64 - py));
        let rad = v.map(|(a, b)| sqrt64(a * a + b * b));
        let lnr = rad.map(ln64);
        // The two directions where J vanishes: ±(k_s, -k_c) / R.
        let zero = (ks / r, -kc / r);
        let mut total = 0.0f64;
        for i in 0..4 {
            let ((ax, ay), (bx, by)) = (v[i], v[(i + 1) % 4]);
            let (ex, ey) = (bx - ax, by - ay);
            let len = sqrt64(ex * ex + ey * ey);
            // Outward normal (the corners run counter-clockwise) and distance.
            let (nx, ny) = (ey / len, -ex / len);
            let h = ax * nx + ay * ny;
            // x on (or, by rounding, outside) this edge's line: r(θ) = 0 on its sector.
            if !(h > 1e-12 * len && rad[i] > 0.0 && rad[(i + 1) % 4] > 0.0) {
                continue;
            }
            // h R sin c and h R cos c, c = ψ + φ₀ (ψ the normal's angle).
            let (hs, hc) = (h * (ny * ks + nx * kc), h * (nx * ks - ny * kc));
            // The integral over a sub-sector from direction p to q: the
            // difference of hs γ - hc ln cos γ (γ from the normal, in
            // (-π/2, π/2)) between its ends, with γ_q - γ_p the angle from p
            // to q (one atan2 per sub-sector, not one per end) and
            // ln cos γ = ln h - ln r at a corner at distance r, ln (n · z) in
            // a zero direction z: ln h cancels between two corners, and
            // enters the difference with z as ln((n · z) / h).
            let piece = |p: (f64, f64), q: (f64, f64), dlncos: f64| {
                let dgamma = atan2_64(p.0 * q.1 - p.1 * q.0, p.0 * q.0 + p.1 * q.1);
                hs * dgamma - hc * dlncos
            };
            let (lnra, lnrb) = (lnr[i], lnr[(i + 1) % 4]);
            // A zero direction strictly inside the sector.
            let inside = |zx: f64, zy: f64| (ax * zy - ay * zx) > 0.0 && (zx * by - zy * bx) > 0.0;
            let cut = [zero, (-zero.0, -zero.1)].into_iter().find(|z| inside(z.0, z.1));
            // J's sign on a sub-sector without zeros, at a direction strictly
            // inside it (the sum of its two unit end directions).
            let j_sign = |p: (f64, f64), q: (f64, f64)| {
                if kc * (p.0 + q.0) + ks * (p.1 + q.1) >= 0.0 {
                    1.0
                } else {
                    -1.0
                }
            };
            let (ra, rb) = (rad[i], rad[(i + 1) % 4]);
            let (ua, ub) = ((ax / ra, ay / ra), (bx / rb, by / rb));
            match cut {
                None => total += j_sign(ua, ub) * piece(ua, ub, lnra - lnrb),
                Some(z) => {
                    // ln cos γ_z - ln h.
                    let mid = ln64((nx * z.0 + ny * z.1) / h);
                    total += j_sign(ua, z) * piece(ua, z, mid + lnra);
                    total += j_sign(z, ub) * piece(z, ub, -lnrb - mid);
                }
            }
        }
        (total / PI64) as f32
    }
}

/// The MIS-weighted contribution of a prepared crossing `m` of a sphere or
/// cone whose x_1 is the emitter's point (light spheres and cones, and
/// their surface forms): the moved last segment and the emitted direction
/// written into the path view.
#[cfg(any(feature = "light-spheres", feature = "light-cones"))]
#[inline]
pub fn weigh_at_emitter<G: crate::scene::SceneGeometry + ?Sized>(
    ctx: &super::EvalContext<'_, G>,
    key: super::mis::PathKey,
    emitter: &Emitter,
    seg: &super::Segment,
    m: super::mis::Moved,
) -> crate::Rgb {
    super::mis::weighted(ctx, key, m.c, m.y0, seg.ray.d, |z| {
        z.set_last(m.w1, m.t1);
        z.set_emitter(emitter, m.w1);
    })
}

/// The terms of an emitter that the MIS proxies at lights and surfaces read
/// ([`super::mis::ProxyPath::emitter`]), formed once per path view (or
/// packet) from the fields of the emitter's own variant only: every field
/// is defined whatever the variant (zeros where it has none). Inlined into
/// the packet weights' member loop, the compiler hoists the loop-invariant
/// arithmetic of match arms and runs it whatever the variant; formed from
/// the enum's payload it read the bytes of other variants (a point light
/// has none), whose subnormal patterns cost a microcode assist per
/// instruction on Intel cores.
#[derive(Clone, Copy, Debug)]
pub struct EmitterTerms<L: Lane> {
    /// The cones' axis ([`Emitter::axis`]): per lane where a crossing moved
    /// the light point over a sphere light (the uv-surfaces), else the
    /// emitter's own.
    pub axis: V3<L>,
    /// The emitted direction's density ([`Emitter::pdf_lanes`] about that axis).
    pub emission: L,
    /// The uv-surface proxy's Jacobian at this emitter and the density it
    /// divides by (`super::uv_surface::emitter_terms`).
    pub uv: (L, L),
    /// The quad of a quad light (zeros elsewhere).
    pub quad: QuadLight,
    /// Whether the emitter is a quad light.
    pub has_quad: bool,
}

impl<L: Lane> EmitterTerms<L> {
    /// The terms of emitter `e` for the emitted direction `w1` and the
    /// camera direction `d`; `normal`: the moved sphere light's normal per
    /// lane, where a uv-surface crossing moved it.
    #[inline(always)]
    pub fn new(e: Emitter, normal: Option<V3<L>>, w1: V3<L>, d: V3<L>) -> Self {
        let zero3 = Vec3::ZERO;
        let quad = e.quad();
        let has_quad = quad.is_some();
        let quad = quad.unwrap_or(QuadLight {
            corner: zero3,
            edge_u: zero3,
            edge_v: zero3,
            normal: zero3,
        });
        let (axis, emission) = match (normal, e) {
            (Some(n), Emitter::Sphere { .. }) => (n, cosine_pdf_lanes(n, w1)),
            _ => (splat3(e.axis()), e.pdf_lanes(w1)),
        };
        #[cfg(feature = "uv-surfaces")]
        let uv = super::uv_surface::emitter_terms(e, axis, emission, d);
        #[cfg(not(feature = "uv-surfaces"))]
        let uv = {
            let _ = d;
            (L::splat(0.0), emission)
        };
        EmitterTerms {
            axis,
            emission,
            uv,
            quad,
            has_quad,
        }
    }
}

impl Emitter {
    /// The emitter of `light` at the photon's origin `pos` on its shape
    /// `shape` (the photon vertex records both); `None` for a shape index out
    /// of range.
    pub fn at(light: &Light, pos: Vec3, shape: u32) -> Option<Emitter> {
        match light {
            Light::Point { .. } => Some(Emitter::Point),
            Light::Spot {
                direction,
                one_minus_cos_cone,
                ..
            } => Some(Emitter::Spot {
                axis: *direction,
                one_minus_cos: *one_minus_cos_cone,
            }),
            Light::Area(a) => match *a.shapes.get(shape as usize)? {
                Shape::Quad { corner, edge_u, edge_v } => Some(Emitter::Quad(QuadLight::new(corner, edge_u, edge_v))),
                Shape::Sphere { center, radius } => Some(Emitter::Sphere {
                    center,
                    radius,
                    normal: (pos - center).normalize(),
                }),
                Shape::Triangle { p } => Some(Emitter::Triangle {
                    p,
                    normal: (p[1] - p[0]).cross(p[2] - p[0]).normalize(),
                }),
            },
        }
    }

    /// The solid-angle density with which the light samples the emitted
    /// direction `w` (unit), 0 where it does not emit.
    #[inline]
    pub fn pdf(&self, w: Vec3) -> f32 {
        self.pdf_lanes(splat3(w))
    }

    /// [`Emitter::pdf`] in lanes of `L` (one formula, two widths). The
    /// arithmetic reads only the axis and the spot's 1 - cos, each taken
    /// from the active variant (defaults elsewhere) before it: inlined into
    /// a loop, the compiler may hoist an arm's arithmetic and run it
    /// whatever the variant, and on the bytes of another variant (a point
    /// light has none) subnormal patterns cost a microcode assist per
    /// instruction on Intel cores (`psurf_simd::spin_packets`'s weights).
    #[inline(always)]
    pub fn pdf_lanes<L: Lane>(&self, w: V3<L>) -> L {
        let zero = L::splat(0.0);
        let axis = splat3(self.axis());
        let one_minus_cos = match *self {
            Emitter::Spot { one_minus_cos, .. } => one_minus_cos,
            _ => 1.0,
        };
        match *self {
            Emitter::Point => L::splat(0.25 * INV_PI),
            Emitter::Spot { .. } => {
                let inside = one_minus_plus_cos_lanes(w, axis).0.le(L::splat(one_minus_cos));
                L::select(inside, L::splat(1.0 / (2.0 * PI * one_minus_cos)), zero)
            }
            Emitter::Sphere { .. } | Emitter::Quad(_) | Emitter::Triangle { .. } | Emitter::Surface { .. } => {
                cosine_pdf_lanes(axis, w)
            }
        }
    }

    /// The quad, for quad lights.
    #[inline]
    pub fn quad(&self) -> Option<QuadLight> {
        match self {
            Emitter::Quad(q) => Some(*q),
            _ => None,
        }
    }

    /// The axis of the light's cones: about it the emitted direction's
    /// azimuth is uniform and its polar cosine has the density the cones keep.
    #[inline]
    pub fn axis(&self) -> Vec3 {
        match *self {
            Emitter::Point => POINT_AXIS,
            Emitter::Spot { axis, .. } => axis,
            Emitter::Sphere { normal, .. }
            | Emitter::Quad(QuadLight { normal, .. })
            | Emitter::Triangle { normal, .. }
            | Emitter::Surface { normal } => normal,
        }
    }
}

/// The density max(n · w, 0) / π of a cosine lobe about the unit normal
/// `n` for the unit direction `w`, in lanes of `L` (0 for NaN): diffuse
/// emitters' [`Emitter::pdf_lanes`].
#[inline(always)]
pub fn cosine_pdf_lanes<L: Lane>(n: V3<L>, w: V3<L>) -> L {
    let zero = L::splat(0.0);
    let c = dot(n, w);
    crate::lanes::max(c, zero) * L::splat(INV_PI)
}

/// Whether every point `light` emits from lies in the medium, so that every
/// flight from it starts in the medium (what the light-vertex estimators
/// need; a light partly outside a medium box would leave some paths out).
pub fn inside(light: &Light, medium: &Medium) -> bool {
    match light {
        Light::Point { position, .. } | Light::Spot { position, .. } => medium.contains(*position),
        // The medium is a box (or everything): convex, so a shape lies in it
        // when its corners (a sphere's extreme points) do.
        Light::Area(a) => a.shapes.iter().all(|shape| match *shape {
            Shape::Quad { corner, edge_u, edge_v } => {
                [corner, corner + edge_u, corner + edge_v, corner + edge_u + edge_v]
                    .iter()
                    .all(|p| medium.contains(*p))
            }
            Shape::Triangle { p } => p.iter().all(|p| medium.contains(*p)),
            Shape::Sphere { center, radius } => [Vec3::X, Vec3::Y, Vec3::Z]
                .iter()
                .all(|a| medium.contains(center + *a * radius) && medium.contains(center - *a * radius)),
        }),
    }
}

/// The vertex that the kinds at lights and surfaces (`light-spheres`,
/// `light-cones`, `surface-spheres`, `surface-cones`) build their primitive
/// about: the path's light vertex or its first surface bounce, with the
/// flight leaving it.
#[derive(Clone, Copy)]
pub(super) struct SpinOrigin {
    /// The vertex.
    pub pos: Vec3,
    /// The direction leaving it.
    pub dir: Vec3,
    /// The flight leaving it.
    pub t_hat: f32,
    /// β⁺ at the vertex and [T/p] of the flight, apart.
    pub beta: (Rgb, Rgb),
    /// What emits at the vertex (the light, or the bounce's Lambertian BSDF).
    pub emitter: Emitter,
    /// The photon path and vertex it was built from.
    pub key: PathKey,
}

impl SpinOrigin {
    /// The light vertex ([`light_vertex`]), or with `surface` the first
    /// surface bounce (`b.bounce`), whose BSDF's cosine density about the
    /// normal stands in for the emission density.
    pub(super) fn of(b: &super::Build<'_>, surface: bool) -> Option<SpinOrigin> {
        let (v, emitter, key) = if surface {
            let v = b.bounce?;
            let at = (v.pos, v.dir, v.t_hat, (v.beta, v.seg_weight));
            (
                at,
                Emitter::Surface { normal: v.normal },
                b.bounce_key(v.after as usize),
            )
        } else {
            let (v, emitter) = light_vertex(b)?;
            ((v.pos, v.dir, v.t_hat, (v.beta, v.seg_weight)), emitter, b.key(1))
        };
        let (pos, dir, t_hat, beta) = v;
        Some(SpinOrigin {
            pos,
            dir,
            t_hat,
            beta,
            emitter,
            key,
        })
    }
}

/// The light vertex of the path being built and its emitter, if the path
/// computes single scattering here: single scattering is in the coverage,
/// the path starts at a light the estimators know ([`Emitter::at`]), and
/// that light lies wholly in the medium ([`inside`]).
pub(super) fn light_vertex<'a>(b: &super::Build<'a>) -> Option<(&'a PhotonVertex, Emitter)> {
    if !b.coverage.contains(1) {
        return None;
    }
    let xl = b.path.first().filter(|v| v.kind == VertexKind::Light)?;
    let light = b.lights.get(xl.light as usize)?;
    let emitter = Emitter::at(light, xl.pos, xl.shape)?;
    (xl.t_enter == 0.0 && inside(light, b.medium)).then_some((xl, emitter))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use glam::DVec2;

    /// Distance from `p` along `e` to the boundary of the convex polygon
    /// `poly` (counter-clockwise), in f64.
    fn exit(poly: &[DVec2; 4], p: DVec2, e: DVec2) -> f64 {
        (0..4)
            .filter_map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % 4]);
                let n = DVec2::new(b.y - a.y, a.x - b.x);
                let ne = n.dot(e);
                (ne > 0.0).then(|| (a - p).dot(n) / ne)
            })
            .fold(f64::INFINITY, f64::min)
    }

    fn random_quad(rng: &mut Rng) -> QuadLight {
        let r = |rng: &mut Rng| Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
        let eu = r(rng);
        // A rectangle half of the time, a skewed parallelogram otherwise.
        let mut ev = r(rng);
        if rng.uniform() < 0.5 {
            ev -= eu * (ev.dot(eu) / eu.length_squared());
        }
        QuadLight::new(r(rng), eu, ev)
    }

    /// The closed-form mean of L_α J_α over rotations against a midpoint
    /// sum over 200 000 angles of chords computed independently in f64, on
    /// random rectangles and parallelograms, at random points, points near
    /// the corners and edges, and the centre.
    #[test]
    fn mean_chord_jacobian_matches_numerical_integration() {
        let mut rng = Rng::new(17, 3);
        let mut worst = 0.0f64;
        for case in 0..60 {
            let q = random_quad(&mut rng);
            let (uh, wh, c) = q.frame();
            let poly = c.map(|c| DVec2::new(c[0] as f64, c[1] as f64));
            let (u, v) = match case % 4 {
                0 => (rng.uniform(), rng.uniform()),
                1 => (1e-4 * rng.uniform(), 1.0 - 1e-4 * rng.uniform()),
                2 => (rng.uniform(), 1e-5),
                _ => (0.5, 0.5),
            };
            let x = q.corner + q.edge_u * u + q.edge_v * v;
            let w = crate::sampling::uniform_sphere(rng.uniform2());
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let got = q.mean_chord_jacobian(x, w, d) as f64;
            let xl = (x - q.corner).as_dvec3();
            let p = DVec2::new(xl.dot(uh.as_dvec3()), xl.dot(wh.as_dvec3()));
            let m = w.as_dvec3().cross(d.as_dvec3());
            let n = 200_000;
            let mut sum = 0.0;
            for k in 0..n {
                let a = (k as f64 + 0.5) / n as f64 * core::f64::consts::PI;
                let e = DVec2::new(a.cos(), a.sin());
                let len = exit(&poly, p, e) + exit(&poly, p, -e);
                let ew = uh.as_dvec3() * e.x + wh.as_dvec3() * e.y;
                sum += len * ew.dot(m).abs();
            }
            let want = sum / n as f64;
            let rel = (got - want).abs() / want.max(1e-30);
            worst = worst.max(rel);
            assert!(
                rel < 2e-4,
                "case {case}: closed form {got}, numerical {want} (u {u}, v {v})"
            );
        }
        assert!(worst > 0.0);
    }

    /// Chords pass through their point, end on the quad's boundary, and
    /// have the length of the f64 chord.
    #[test]
    fn chords_span_the_quad_through_the_point() {
        let mut rng = Rng::new(19, 5);
        for case in 0..200 {
            let q = random_quad(&mut rng);
            let (uh, wh, c) = q.frame();
            let poly = c.map(|c| DVec2::new(c[0] as f64, c[1] as f64));
            let [u, v] = rng.uniform2();
            let x = q.corner + q.edge_u * u + q.edge_v * v;
            let alpha = rng.uniform() * crate::math::PI;
            let (p1, e) = q.chord(x, alpha);
            let xl = (x - q.corner).as_dvec3();
            let p = DVec2::new(xl.dot(uh.as_dvec3()), xl.dot(wh.as_dvec3()));
            let dir = DVec2::new((alpha as f64).cos(), (alpha as f64).sin());
            let want = exit(&poly, p, dir) + exit(&poly, p, -dir);
            let scale = q.edge_u.length().max(q.edge_v.length()) as f64;
            assert!(
                (e.length() as f64 - want).abs() < 1e-5 * scale,
                "case {case}: chord {} vs {want}",
                e.length()
            );
            // The point lies on the chord, and both ends on the boundary.
            let t = (x - p1).dot(e) / e.length_squared();
            assert!((-1e-5..=1.0 + 1e-5).contains(&t), "case {case}: t = {t}");
            assert!((p1 + e * t - x).length() < 1e-5 * scale as f32, "case {case}");
            for end in [p1, p1 + e] {
                let (eu, ev) = q.params(end);
                let on_edge = [eu, 1.0 - eu, ev, 1.0 - ev].iter().any(|s| s.abs() < 1e-4);
                assert!(on_edge, "case {case}: chord end at ({eu}, {ev})");
            }
        }
    }
}
