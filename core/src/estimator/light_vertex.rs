//! What the light-vertex estimators (`light-spheres`, `light-cones`) need of
//! the light a photon path starts at: the density with which it samples an
//! emitted direction, and the axis its cones turn about.
//!
//! Every light samples its emission in proportion to what it emits (uniform
//! for point lights, uniform in the cone for spots, cosine-weighted for area
//! lights), so E(ω)/p(ω) is the same for every direction it emits into and a
//! light-vertex estimator that moves the emitted direction to ω* needs only
//! the density at ω*: I(ω*)/p_light = β_l⁺ p(ω*) (0 where the light does not
//! emit).

use crate::Vec3;
use crate::geometry::Shape;
use crate::light::Light;
use crate::math::{INV_PI, PI};
use crate::medium::Medium;
use crate::phase::one_minus_plus_cos;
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
    /// A point on a diffuse area light.
    Area {
        /// Unit normal of the emitting side there.
        normal: Vec3,
    },
}

impl Emitter {
    /// The emitter of `light` at the photon's origin `pos`; `None` for mesh
    /// lights (which triangle emitted is not recorded).
    pub fn at(light: &Light, pos: Vec3) -> Option<Emitter> {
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
            Light::Area(a) => match a.shapes.as_slice() {
                [Shape::Quad { edge_u, edge_v, .. }] => Some(Emitter::Area {
                    normal: edge_u.cross(*edge_v).normalize(),
                }),
                [Shape::Sphere { center, .. }] => Some(Emitter::Area {
                    normal: (pos - *center).normalize(),
                }),
                _ => None,
            },
        }
    }

    /// The solid-angle density with which the light samples the emitted
    /// direction `w` (unit), 0 where it does not emit.
    #[inline]
    pub fn pdf(&self, w: Vec3) -> f32 {
        match *self {
            Emitter::Point => 0.25 * INV_PI,
            Emitter::Spot { axis, one_minus_cos } => {
                if one_minus_plus_cos(w, axis).0 <= one_minus_cos {
                    1.0 / (2.0 * PI * one_minus_cos)
                } else {
                    0.0
                }
            }
            Emitter::Area { normal } => normal.dot(w).max(0.0) * INV_PI,
        }
    }

    /// The axis of the light's cones: about it the emitted direction's
    /// azimuth is uniform and its polar cosine has the density the cones keep.
    #[inline]
    pub fn axis(&self) -> Vec3 {
        match *self {
            Emitter::Point => POINT_AXIS,
            Emitter::Spot { axis, .. } => axis,
            Emitter::Area { normal } => normal,
        }
    }
}

/// Whether every point `light` emits from lies in the medium, so that every
/// flight from it starts in the medium (what the light-vertex estimators
/// need; a light partly outside a medium box would leave some paths out).
pub fn inside(light: &Light, medium: &Medium) -> bool {
    match light {
        Light::Point { position, .. } | Light::Spot { position, .. } => medium.contains(*position),
        Light::Area(a) => match a.shapes.as_slice() {
            [Shape::Quad { corner, edge_u, edge_v }] => [
                *corner,
                *corner + *edge_u,
                *corner + *edge_v,
                *corner + *edge_u + *edge_v,
            ]
            .iter()
            .all(|p| medium.contains(*p)),
            [Shape::Sphere { center, radius }] => [Vec3::X, Vec3::Y, Vec3::Z]
                .iter()
                .all(|a| medium.contains(*center + *a * *radius) && medium.contains(*center - *a * *radius)),
            _ => false,
        },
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
    let emitter = Emitter::at(light, xl.pos)?;
    (xl.t_enter == 0.0 && inside(light, b.medium)).then_some((xl, emitter))
}
