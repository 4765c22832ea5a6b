//! Rays, boxes and the analytic shapes psurf scenes are made of.

use crate::Vec3;
use crate::lanes::{Lane, V3, cross, dot, is_finite, sub};
use crate::math::safe_sqrt;

/// A ray `o + t d`; `d` is a unit vector wherever psurf creates one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Unit direction.
    pub d: Vec3,
}

impl Ray {
    /// A ray from origin and direction.
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Ray { o, d }
    }

    /// The point at distance `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box with the given corners.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }

    /// The overlap of `[t0, t1]` along `ray` with the box, or `None`.
    ///
    /// Axis-parallel rays (a zero direction component) are handled exactly:
    /// the slab of that axis either contains the origin or the ray misses.
    #[inline]
    pub fn clip(&self, ray: &Ray, mut t0: f32, mut t1: f32) -> Option<(f32, f32)> {
        for a in 0..3 {
            let (o, d) = (ray.o[a], ray.d[a]);
            if d == 0.0 {
                if o < self.min[a] || o > self.max[a] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d;
            let (mut ta, mut tb) = ((self.min[a] - o) * inv, (self.max[a] - o) * inv);
            if ta > tb {
                core::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }

    /// Whether the point is inside (or on) the box.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The smallest box holding both.
    #[inline]
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb::new(self.min.min(other.min), self.max.max(other.max))
    }

    /// The smallest box holding the box and the point.
    #[inline]
    pub fn with_point(&self, p: Vec3) -> Aabb {
        Aabb::new(self.min.min(p), self.max.max(p))
    }
}

/// A geometric primitive of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The parallelogram `corner + a·edge_u + b·edge_v`, a, b ∈ [0, 1].
    /// Its front side faces `edge_u × edge_v`.
    Quad {
        /// Corner.
        corner: Vec3,
        /// First edge.
        edge_u: Vec3,
        /// Second edge.
        edge_v: Vec3,
    },
    /// A triangle; its front faces `(p1 - p0) × (p2 - p0)` (counter-clockwise seen from the front).
    Triangle {
        /// The three vertices.
        p: [Vec3; 3],
    },
    /// A sphere; its front is the outside.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f32,
    },
}

/// Where a ray hits a shape.
#[derive(Clone, Copy, Debug)]
pub struct ShapeHit {
    /// Distance along the ray.
    pub t: f32,
    /// Unit geometric normal on the front side.
    pub n: Vec3,
}

/// Möller–Trumbore: `(t, a, b)` with `hit = o + t d = p0 + a e1 + b e2`;
/// `None` where the ray is parallel to the plane (or the determinant is not
/// finite). The arithmetic is [`mt_lanes`]'s, so 8-wide scene tests give
/// bit-identical hits.
#[inline]
fn mt(ray: &Ray, p0: Vec3, e1: Vec3, e2: Vec3) -> Option<(f32, f32, f32)> {
    let (det, t, a, b) = mt_lanes::<f32>(ray.o.into(), ray.d.into(), p0.into(), e1.into(), e2.into());
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some((t, a, b))
}

/// Möller–Trumbore over lanes: `(det, t, a, b)` with
/// `o + t d = p0 + a e1 + b e2`, valid where `det` is finite and non-zero.
#[inline(always)]
pub fn mt_lanes<L: Lane>(o: V3<L>, d: V3<L>, p0: V3<L>, e1: V3<L>, e2: V3<L>) -> (L, L, L, L) {
    let pvec = cross(d, e2);
    let det = dot(e1, pvec);
    let inv = L::splat(1.0) / det;
    let tvec = sub(o, p0);
    let a = dot(tvec, pvec) * inv;
    let qvec = cross(tvec, e1);
    let b = dot(d, qvec) * inv;
    let t = dot(e2, qvec) * inv;
    (det, t, a, b)
}

/// Where the lanes of [`mt_lanes`] hit a parallelogram (`triangle` false:
/// `a, b ∈ [0, 1]`) or a triangle (`a, b ≥ 0`, `a + b ≤ 1`) strictly
/// within `(tmin, tmax)`: the tests of [`Shape::intersect`].
#[inline(always)]
pub fn mt_hit_lanes<L: Lane>(det: L, t: L, a: L, b: L, triangle: L::Mask, tmin: L, tmax: L) -> L::Mask {
    let zero = L::splat(0.0);
    let one = L::splat(1.0);
    let valid = !det.eq(zero) & is_finite(det);
    let lim = L::select(triangle, a + b, b);
    valid & a.ge(zero) & a.le(one) & b.ge(zero) & lim.le(one) & t.gt(tmin) & t.lt(tmax)
}

impl Shape {
    /// The nearest hit with `tmin < t < tmax`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, tmin: f32, tmax: f32) -> Option<ShapeHit> {
        match *self {
            Shape::Quad { corner, edge_u, edge_v } => {
                let (t, a, b) = mt(ray, corner, edge_u, edge_v)?;
                ((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) && t > tmin && t < tmax).then(|| ShapeHit {
                    t,
                    n: edge_u.cross(edge_v).normalize(),
                })
            }
            Shape::Triangle { p } => {
                let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
                let (t, a, b) = mt(ray, p[0], e1, e2)?;
                (a >= 0.0 && b >= 0.0 && a + b <= 1.0 && t > tmin && t < tmax).then(|| ShapeHit {
                    t,
                    n: e1.cross(e2).normalize(),
                })
            }
            Shape::Sphere { center, radius } => {
                // Cancellation-free discriminant (Ray Tracing Gems, ch. 7):
                // r² - |oc - (oc·d) d|² instead of b² - (|oc|² - r²).
                let oc = ray.o - center;
                let b = oc.dot(ray.d);
                let h = oc - ray.d * b;
                let disc = radius * radius - h.length_squared();
                if disc < 0.0 {
                    return None;
                }
                let q = -b - safe_sqrt(disc).copysign(b);
                let c = oc.length_squared() - radius * radius;
                let (mut t0, mut t1) = (q, if q != 0.0 { c / q } else { 0.0 });
                if t0 > t1 {
                    core::mem::swap(&mut t0, &mut t1);
                }
                let t = if t0 > tmin {
                    t0
                } else if t1 > tmin {
                    t1
                } else {
                    return None;
                };
                (t < tmax).then(|| ShapeHit {
                    t,
                    n: (ray.at(t) - center).normalize(),
                })
            }
        }
    }

    /// Surface area.
    pub fn area(&self) -> f32 {
        match *self {
            Shape::Quad { edge_u, edge_v, .. } => edge_u.cross(edge_v).length(),
            Shape::Triangle { p } => 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length(),
            Shape::Sphere { radius, .. } => 4.0 * crate::math::PI * radius * radius,
        }
    }

    /// The bounding box.
    pub fn bounds(&self) -> Aabb {
        match *self {
            Shape::Quad { corner, edge_u, edge_v } => {
                let pts = [corner, corner + edge_u, corner + edge_v, corner + edge_u + edge_v];
                let mut b = Aabb::new(pts[0], pts[0]);
                for p in &pts[1..] {
                    b.min = b.min.min(*p);
                    b.max = b.max.max(*p);
                }
                b
            }
            Shape::Triangle { p } => Aabb::new(p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2])),
            Shape::Sphere { center, radius } => Aabb::new(center - Vec3::splat(radius), center + Vec3::splat(radius)),
        }
    }
}
