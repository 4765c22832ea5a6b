//! Lights: point, spot, and the diffuse area lights (quad, sphere, triangle mesh).
//!
//! Area lights emit constant radiance from their front side and are opaque
//! black surfaces otherwise; the host adds their geometry to the scene
//! (see [`crate::scene::Scene::primitives`]).

use crate::geometry::Shape;
use crate::math::{PI, safe_sqrt};
use crate::sampling::{Discrete, cosine_hemisphere, uniform_cone, uniform_sphere, uniform_triangle};
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// [`Light::lit_interval`] clips to a spot's cone widened by 1e-3 rad: its
/// cosine and sine.
const CLIP_WIDEN_COS: f64 = 0.999_999_500_000_041_7;
const CLIP_WIDEN_SIN: f64 = 0.000_999_999_833_333_341_7;

/// A light source.
#[derive(Clone, Debug)]
pub enum Light {
    /// Isotropic point light of intensity `intensity` (W/sr).
    Point {
        /// Position.
        position: Vec3,
        /// Intensity.
        intensity: Rgb,
    },
    /// A point light that emits `intensity` inside the cone of half-angle
    /// acos(`cos_cone`) about `direction` and nothing outside.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit axis.
        direction: Vec3,
        /// Intensity inside the cone.
        intensity: Rgb,
        /// Cosine of the cone's half-angle.
        cos_cone: f32,
        /// `1 - cos_cone`, kept separately for narrow cones.
        one_minus_cos_cone: f32,
    },
    /// A diffuse area light.
    Area(AreaLight),
}

/// A diffuse emitter: a shape (or a triangle mesh) with constant radiance on its front side.
#[derive(Clone, Debug)]
pub struct AreaLight {
    /// The emitting shapes (one for a quad or sphere, the triangles of a mesh).
    pub shapes: Vec<Shape>,
    /// Area-proportional distribution over `shapes`.
    pub distribution: Discrete,
    /// Each shape's area (by index in `shapes`).
    pub areas: Vec<f32>,
    /// Each flat shape's unit front normal (zero for spheres).
    pub normals: Vec<Vec3>,
    /// Total area.
    pub area: f32,
    /// Emitted radiance.
    pub radiance: Rgb,
}

impl AreaLight {
    /// An area light from its shapes; zero-area shapes never get sampled.
    pub fn new(shapes: Vec<Shape>, radiance: Rgb) -> Self {
        let areas: Vec<f32> = shapes.iter().map(|s| s.area()).collect();
        let distribution = Discrete::new(&areas);
        let area = areas.iter().sum();
        let normals = shapes
            .iter()
            .map(|s| match *s {
                Shape::Quad { edge_u, edge_v, .. } => edge_u.cross(edge_v).normalize(),
                Shape::Triangle { p } => (p[1] - p[0]).cross(p[2] - p[0]).normalize(),
                Shape::Sphere { .. } => Vec3::ZERO,
            })
            .collect();
        AreaLight {
            shapes,
            distribution,
            areas,
            normals,
            area,
            radiance,
        }
    }
}

/// An emitted photon (see [`Light::sample_emission`]).
#[derive(Clone, Copy, Debug)]
pub struct Emission {
    /// Start point.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Surface normal at the origin (zero for point and spot lights).
    pub normal: Vec3,
    /// Emitted quantity over the sampling density.
    pub weight: Rgb,
    /// Whether the origin lies on an emitting surface.
    pub on_surface: bool,
    /// Index of the emitting shape in the area light's `shapes` (0 for
    /// point and spot lights).
    pub shape: u32,
}

/// A light sample for next-event estimation from a point `x`.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from `x` towards the light.
    pub wi: Vec3,
    /// Distance to the sampled point.
    pub dist: f32,
    /// Radiance arriving at `x` along `-wi` (for point and spot lights, intensity / dist²).
    pub li: Rgb,
    /// Solid-angle pdf of the sample (1 for point and spot lights).
    pub pdf: f32,
    /// Whether the light is a delta light (no MIS with direction sampling).
    pub delta: bool,
}

impl Light {
    /// A spot light; `cone_rad` is the half-angle.
    pub fn spot(position: Vec3, direction: Vec3, intensity: Rgb, cone_rad: f32) -> Self {
        let (s, c) = crate::math::sin_cos(cone_rad);
        // 1 - cos = sin² / (1 + cos), exact for tiny cones.
        let omc = s * s / (1.0 + c);
        Light::Spot {
            position,
            direction: direction.normalize(),
            intensity,
            cos_cone: c,
            one_minus_cos_cone: omc,
        }
    }

    /// The position of a point or spot light; `None` for area lights.
    #[inline]
    pub fn point_position(&self) -> Option<Vec3> {
        match self {
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(*position),
            Light::Area(_) => None,
        }
    }

    /// The part of `[t0, t1]` along `ray` that a point or spot light can
    /// illuminate: all of it for a point light, the part inside the cone
    /// (widened by 1e-3 rad) for a spot (the cone is convex up to 90°, so
    /// one interval; wider cones are not clipped); `None` for area lights
    /// or where the segment misses the cone. Computed in f64 from the breakpoints of the cone's
    /// quadratic and of its apex plane, each piece classified at its
    /// midpoint. Equiangular sampling aims at this interval only; a clip
    /// that rounding made a little too narrow costs efficiency, not bias
    /// (free flight alone then has weight 1 at the points it misses).
    pub fn lit_interval(&self, ray: &crate::geometry::Ray, t0: f32, t1: f32) -> Option<(f32, f32)> {
        match self {
            Light::Point { .. } => Some((t0, t1)),
            Light::Spot {
                position,
                direction,
                cos_cone,
                ..
            } if *cos_cone > 0.0 => {
                let f = |v: Vec3| glam::DVec3::new(v.x as f64, v.y as f64, v.z as f64);
                // The cone widened by 1e-3 rad, so that every point
                // the f32 test of `sample_li` finds inside lies inside the
                // interval: a point of the cone left out would be reached by
                // free flight alone, with weight 1 and its 1/r² next to the
                // apex.
                let cos0 = *cos_cone as f64;
                let sin0 = crate::math::sqrt64((1.0 - cos0 * cos0).max(0.0));
                let cos = cos0 * CLIP_WIDEN_COS - sin0 * CLIP_WIDEN_SIN;
                if cos <= 0.0 {
                    return Some((t0, t1));
                }
                let (w, d, a) = (f(ray.o - *position), f(ray.d), f(*direction));
                let c2 = cos * cos;
                let (ad, aw) = (a.dot(d), a.dot(w));
                let qa = ad * ad - c2;
                let qb = aw * ad - c2 * w.dot(d);
                let qc = aw * aw - c2 * w.length_squared();
                // Where the ray crosses the double cone (NaN for no
                // crossing) and the apex plane.
                let [r0, r1] = if qa != 0.0 {
                    crate::math::quadratic_roots64(qa, qb, qc)
                } else {
                    [-qc / (2.0 * qb), f64::NAN]
                };
                let cuts = [r0, r1, -aw / ad];
                let (lo, hi) = (t0 as f64, t1 as f64);
                let mut pts = [lo, hi, lo, lo, lo];
                let mut n = 2;
                for c in cuts {
                    if c > lo && c < hi {
                        pts[n] = c;
                        n += 1;
                    }
                }
                let pts = &mut pts[..n];
                pts.sort_by(|x, y| x.total_cmp(y));
                let inside = |t: f64| {
                    let v = w + d * t;
                    a.dot(v) >= cos * v.length()
                };
                let mut out: Option<(f64, f64)> = None;
                for k in 0..n - 1 {
                    let (x, y) = (pts[k], pts[k + 1]);
                    if !(y > x) {
                        continue;
                    }
                    let mid = if y.is_finite() {
                        0.5 * (x + y)
                    } else {
                        x + 1.0 + x.abs()
                    };
                    if inside(mid) {
                        out = Some(out.map_or((x, y), |(s, _)| (s, y)));
                    }
                }
                out.map(|(x, y)| (x as f32, y as f32)).filter(|(x, y)| y > x)
            }
            Light::Spot { .. } => Some((t0, t1)),
            Light::Area(_) => None,
        }
    }

    /// Total emitted power (channel average), used to pick lights.
    pub fn power(&self) -> f32 {
        let avg = |c: Rgb| (c.x + c.y + c.z) / 3.0;
        match self {
            Light::Point { intensity, .. } => 4.0 * PI * avg(*intensity),
            Light::Spot {
                intensity,
                one_minus_cos_cone,
                ..
            } => 2.0 * PI * one_minus_cos_cone * avg(*intensity),
            Light::Area(a) => PI * a.area * avg(a.radiance),
        }
    }

    /// Samples an emitted photon: origin, direction, and the emitted weight
    /// `E / p` (intensity or radiance·cos over the sampling density, not yet
    /// divided by the light-selection probability). `on_surface` is true for
    /// area lights, whose rays must be offset from the surface.
    pub fn sample_emission(&self, u_pos: [f32; 2], u_dir: [f32; 2], u_pick: f32) -> Option<Emission> {
        match self {
            Light::Point { position, intensity } => Some(Emission {
                origin: *position,
                dir: uniform_sphere(u_dir),
                normal: Vec3::ZERO,
                weight: *intensity * (4.0 * PI),
                on_surface: false,
                shape: 0,
            }),
            Light::Spot {
                position,
                direction,
                intensity,
                one_minus_cos_cone,
                ..
            } => Some(Emission {
                origin: *position,
                dir: uniform_cone(*direction, *one_minus_cos_cone, u_dir),
                normal: Vec3::ZERO,
                weight: *intensity * (2.0 * PI * one_minus_cos_cone),
                on_surface: false,
                shape: 0,
            }),
            Light::Area(a) => {
                let (i, _) = a.distribution.sample(u_pick)?;
                let (origin, normal) = match a.shapes[i] {
                    Shape::Quad { corner, edge_u, edge_v } => (
                        corner + edge_u * u_pos[0] + edge_v * u_pos[1],
                        edge_u.cross(edge_v).normalize(),
                    ),
                    Shape::Triangle { p } => {
                        let (b1, b2) = uniform_triangle(u_pos);
                        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
                        (p[0] + e1 * b1 + e2 * b2, e1.cross(e2).normalize())
                    }
                    Shape::Sphere { center, radius } => {
                        let n = uniform_sphere(u_pos);
                        (center + n * radius, n)
                    }
                };
                // Uniform area (pdf 1/A over the whole light) and cosine
                // direction (pdf cos/π): L cos / (cos / (π A)) = π A L.
                Some(Emission {
                    origin,
                    dir: cosine_hemisphere(normal, u_dir),
                    normal,
                    weight: a.radiance * (PI * a.area),
                    on_surface: true,
                    shape: i as u32,
                })
            }
        }
    }

    /// Samples a point on the light as seen from `x`.
    pub fn sample_li(&self, x: Vec3, u: [f32; 2], u_pick: f32) -> Option<LightSample> {
        match self {
            Light::Point { position, intensity } => {
                let v = *position - x;
                let d2 = v.length_squared();
                let dist = crate::math::sqrt(d2);
                (dist > 0.0).then(|| LightSample {
                    wi: v / dist,
                    dist,
                    li: *intensity / d2,
                    pdf: 1.0,
                    delta: true,
                })
            }
            Light::Spot {
                position,
                direction,
                intensity,
                cos_cone,
                ..
            } => {
                let v = *position - x;
                let d2 = v.length_squared();
                let dist = crate::math::sqrt(d2);
                if dist <= 0.0 {
                    return None;
                }
                let wi = v / dist;
                (direction.dot(-wi) >= *cos_cone).then(|| LightSample {
                    wi,
                    dist,
                    li: *intensity / d2,
                    pdf: 1.0,
                    delta: true,
                })
            }
            Light::Area(a) => {
                let (i, p_shape) = a.distribution.sample(u_pick)?;
                let (point, n, pdf) = match a.shapes[i] {
                    Shape::Sphere { center, radius } => {
                        return sample_sphere_cone(x, center, radius, u, a.radiance);
                    }
                    Shape::Quad { corner, edge_u, edge_v } => (
                        corner + edge_u * u[0] + edge_v * u[1],
                        a.normals[i],
                        p_shape / a.areas[i],
                    ),
                    Shape::Triangle { p } => {
                        let (b1, b2) = uniform_triangle(u);
                        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
                        (p[0] + e1 * b1 + e2 * b2, a.normals[i], p_shape / a.areas[i])
                    }
                };
                let v = point - x;
                let d2 = v.length_squared();
                let dist = crate::math::sqrt(d2);
                if dist <= 0.0 {
                    return None;
                }
                let wi = v / dist;
                let cos_l = n.dot(-wi);
                if cos_l <= 0.0 {
                    return None;
                }
                let pdf_sa = pdf * d2 / cos_l;
                (pdf_sa.is_finite() && pdf_sa > 0.0).then_some(LightSample {
                    wi,
                    dist,
                    li: a.radiance,
                    pdf: pdf_sa,
                    delta: false,
                })
            }
        }
    }

    /// The solid-angle pdf with which [`Light::sample_li`] from `x` would have
    /// produced the point `p` (normal `n`, distance `dist`) on shape `shape`
    /// of this light. Zero for delta lights.
    pub fn pdf_li(&self, x: Vec3, shape: usize, p: Vec3, n: Vec3, dist: f32) -> f32 {
        let Light::Area(a) = self else { return 0.0 };
        match a.shapes[shape] {
            Shape::Sphere { center, radius } => {
                sphere_cone(x, center, radius).map_or(0.0, |omc| 1.0 / (2.0 * PI * omc)) * a.distribution.prob(shape)
            }
            _ => {
                let wi = (p - x) / dist;
                let cos_l = n.dot(-wi).abs();
                let area = a.areas[shape];
                if cos_l <= 0.0 || area <= 0.0 {
                    return 0.0;
                }
                a.distribution.prob(shape) / area * dist * dist / cos_l
            }
        }
    }

    /// Radiance emitted from a point with front normal `n` towards direction `wo`.
    #[inline]
    pub fn emitted(&self, n: Vec3, wo: Vec3) -> Rgb {
        match self {
            Light::Area(a) if n.dot(wo) > 0.0 => a.radiance,
            _ => Rgb::ZERO,
        }
    }
}

/// `1 - cos θ_max` of the cone that a sphere subtends from `x`, or `None` inside it.
fn sphere_cone(x: Vec3, center: Vec3, radius: f32) -> Option<f32> {
    let dc2 = (center - x).length_squared();
    let r2 = radius * radius;
    if dc2 <= r2 {
        return None;
    }
    let sin2 = r2 / dc2;
    let cos = safe_sqrt(1.0 - sin2);
    Some(sin2 / (1.0 + cos))
}

/// Samples the cone of directions from `x` that hit the sphere, uniformly.
fn sample_sphere_cone(x: Vec3, center: Vec3, radius: f32, u: [f32; 2], le: Rgb) -> Option<LightSample> {
    let omc_max = sphere_cone(x, center, radius)?;
    let to_c = center - x;
    let dc = to_c.length();
    let axis = to_c / dc;
    let wi = uniform_cone(axis, omc_max, u);
    // Distance to the near side: dc cos θ - sqrt(r² - dc² sin² θ), with
    // sin² θ from the cross product so that it never cancels.
    let cos = wi.dot(axis);
    let sin2 = wi.cross(axis).length_squared();
    let dist = dc * cos - safe_sqrt(radius * radius - dc * dc * sin2);
    let pdf = 1.0 / (2.0 * PI * omc_max);
    (dist > 0.0 && pdf.is_finite()).then_some(LightSample {
        wi,
        dist,
        li: le,
        pdf,
        delta: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ray;
    use crate::rng::Rng;
    use crate::sampling::uniform_sphere;

    /// A spot's lit interval holds every point of the segment inside the
    /// cone (checked at 2000 points per ray) and no point well outside it,
    /// for rays through, beside, along and from inside cones of 5° to 89°.
    #[test]
    fn spot_lit_interval_is_the_part_inside_the_cone() {
        let mut rng = Rng::new(11, 0);
        let mut clipped = 0;
        for k in 0..3000 {
            let cone = [5.0f32, 25.0, 60.0, 89.0][k % 4].to_radians();
            let axis = uniform_sphere(rng.uniform2());
            let light = Light::spot(Vec3::ZERO, axis, Rgb::ONE, cone);
            let o = (Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * 4.0;
            let d = if k % 7 == 0 {
                axis
            } else {
                uniform_sphere(rng.uniform2())
            };
            let ray = Ray::new(o, d);
            let (t0, t1) = (0.0, if k % 5 == 0 { f32::INFINITY } else { 3.0 });
            let cos = cone.cos();
            let inside = |t: f32| {
                let v = ray.at(t);
                axis.dot(v) >= cos * v.length()
            };
            let got = light.lit_interval(&ray, t0, t1);
            let end = t1.min(50.0);
            for i in 0..2000 {
                let t = t0 + (end - t0) * (i as f32 + 0.5) / 2000.0;
                // Points within 2e-3 (relative) of the cone's surface may
                // fall either way (the interval is that of a cone 1e-3 rad
                // wider).
                let v = ray.at(t);
                let margin = (axis.dot(v) - cos * v.length()).abs() / v.length().max(1e-6);
                if margin < 2e-3 {
                    continue;
                }
                let within = got.is_some_and(|(a, b)| t >= a && t <= b);
                assert_eq!(inside(t), within, "ray {k}: t {t}, interval {got:?}, cone {cone}");
            }
            if got.is_some_and(|(a, b)| a > t0 || b < t1) {
                clipped += 1;
            }
        }
        assert!(clipped > 500, "only {clipped} rays clipped");
        let p = Light::Point {
            position: Vec3::ZERO,
            intensity: Rgb::ONE,
        };
        let ray = Ray::new(Vec3::ONE, Vec3::X);
        assert_eq!(p.lit_interval(&ray, 0.5, 2.0), Some((0.5, 2.0)));
    }
}
