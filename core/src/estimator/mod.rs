//! Photon estimators: which exist, which paths each computes, the primitives
//! built from photon paths, and their evaluation on camera-ray segments with
//! MIS between the members of a set (docs/math/README.md, mis.md, baselines.md).
//!
//! An [`EstimatorSet`] is parsed from names such as `planes`, `planes:1,3`,
//! `3-planes`, `beams`, `points` joined by `+`. The members of a set that
//! holds more than one unbiased estimator are combined by the balance
//! heuristic with each estimator's value as its pdf proxy (`mis`), or by the
//! plain average over the members that can produce a path (`avg`).
//!
//! Every estimator merges on the first segment of the camera path, so it
//! computes all-medium paths of some lengths (numbers of scattering
//! vertices); [`EstimatorSet::coverage`] says which, and the path tracer
//! computes the rest of the path class ([`crate::pt::PathFilter`]).
//!
//! Each family (planes, spheres, cones, disks, cylinders, hyperboloids,
//! toroids, beams, points, light-spheres, light-cones, light-planes,
//! uv-surfaces) is a
//! cargo feature of psurf-core, all on by default; an engine that needs only some compiles out the rest, and
//! [`EstimatorSet::parse`] refuses members of a family compiled out.

// In a build with only some families, helpers shared by the others are unused.
#![cfg_attr(not(feature = "all-estimators"), allow(dead_code, unused_imports, unused_macros))]

#[cfg(feature = "beams")]
pub mod beam;
#[cfg(feature = "cones")]
pub mod cone;
#[cfg(feature = "cylinders")]
pub mod cylinder;
#[cfg(feature = "disks")]
pub mod disk;
#[cfg(feature = "hyperboloids")]
pub mod hyperboloid;
#[cfg(feature = "light-cones")]
pub mod light_cone;
#[cfg(feature = "light-planes")]
pub mod light_plane;
#[cfg(feature = "light-spheres")]
pub mod light_sphere;
pub mod light_vertex;
pub mod mis;
#[cfg(feature = "planes")]
pub mod plane;
#[cfg(feature = "points")]
pub mod point;
#[cfg(feature = "spheres")]
pub mod sphere;
#[cfg(any(feature = "hyperboloids", feature = "toroids"))]
pub mod spun_chain;
#[cfg(feature = "toroids")]
pub mod toroid;
#[cfg(feature = "uv-surfaces")]
pub mod uv_surface;

mod eval;
mod primitives;
mod registry;
mod set;

pub use eval::{EvalContext, Segment, Shading};
pub(crate) use primitives::Build;
pub use primitives::{Primitives, build_primitives, radiance_all};
pub use registry::{EstimatorError, Kind, LightPlane, NAMES, Name, PATTERNS, Pattern, names_list};
pub(crate) use set::hash_uniform;
pub use set::{Combine, EstimatorSet, MAX_MEMBERS, MAX_PLANE_INDEX};

use crate::geometry::Aabb;
use crate::math::safe_sqrt;
use crate::medium::Medium;
use crate::photon::{PhotonVertex, VertexKind};
use crate::pt::LengthSet;
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};

/// A primitive's bounding box (within the medium), what the photon BVH is
/// built over. Most kinds store it (`bounded_by_bbox!`).
pub trait Bounded {
    /// The box.
    fn bounds(&self) -> Aabb;
}

/// [`Bounded`] for primitives that store their box in a `bbox` field.
macro_rules! bounded_by_bbox {
    ($($prim:ty),+) => {
        $(impl $crate::estimator::Bounded for $prim {
            #[inline]
            fn bounds(&self) -> $crate::geometry::Aabb {
                self.bbox
            }
        })+
    };
}
pub(crate) use bounded_by_bbox;

/// A photon surface primitive: its bounds, its crossings with a camera
/// segment, and the contribution of each (shadow rays, MIS weight).
pub trait Surface: Bounded + Copy + Send + Sync {
    /// What a crossing carries from the intersection test to shading.
    type Hit: Copy;
    /// The crossings of one segment: a fixed array of options (two for the
    /// quadrics, four for the quartic toroids).
    type Hits: IntoIterator<Item = Option<Self::Hit>>;
    /// The crossings of the segment's open interval.
    fn hits(&self, seg: &Segment) -> Self::Hits;
    /// The radiance one crossing of the segment `at` shades adds (its shadow
    /// rays counted in `at.rays`).
    fn shade<G: SceneGeometry + ?Sized>(&self, at: &mut Shading<'_, G>, hit: Self::Hit) -> Rgb;
    /// The radiance all crossings add.
    #[inline]
    fn eval<G: SceneGeometry + ?Sized>(&self, ctx: &EvalContext<'_, G>, seg: &Segment, rays: &mut u64) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut at = Shading { ctx, seg, rays };
        for h in self.hits(seg).into_iter().flatten() {
            l += self.shade(&mut at, h);
        }
        l
    }
}

/// `Surface` for the kernel-radius baselines (beams, points): one crossing
/// (`crossing`), shaded by `shade_in` with the medium alone (their
/// [`Bounded`] impls compute their boxes).
macro_rules! kernel_surface {
    ($prim:ty, $hit:ty) => {
        impl $crate::estimator::Surface for $prim {
            type Hit = $hit;
            type Hits = [Option<$hit>; 1];

            #[inline]
            fn hits(&self, seg: &$crate::estimator::Segment) -> [Option<$hit>; 1] {
                [self.crossing(seg)]
            }

            #[inline]
            fn shade<G: $crate::scene::SceneGeometry + ?Sized>(
                &self,
                at: &mut $crate::estimator::Shading<'_, G>,
                h: $hit,
            ) -> $crate::Rgb {
                self.shade_in(at.ctx.medium, at.seg, h)
            }
        }
    };
}
pub(crate) use kernel_surface;

/// [`mis::PathOrigin`] from a primitive's `key` field (and with
/// `at_emitter`, its `emitter` field).
macro_rules! path_origin {
    ($prim:ty) => {
        impl $crate::estimator::mis::PathOrigin for $prim {
            fn path_key(&self) -> $crate::estimator::mis::PathKey {
                self.key
            }
        }
    };
    ($prim:ty, at_emitter) => {
        impl $crate::estimator::mis::PathOrigin for $prim {
            fn path_key(&self) -> $crate::estimator::mis::PathKey {
                self.key
            }

            fn emitter(&self) -> Option<$crate::estimator::light_vertex::Emitter> {
                Some(self.emitter)
            }
        }
    };
}
pub(crate) use path_origin;

/// `Surface` for a [`mis::Spinning`] kind: its crossings are the two
/// NaN-coded roots `$roots` (an expression of the primitive `$p` and the
/// segment `$seg`), each shaded by [`mis::Spinning::shade_crossing`]; its
/// bounds are its `bbox`; [`mis::PathOrigin`] is its `key` (and with
/// `at_emitter`, its `emitter`).
macro_rules! spinning_surface {
    ($prim:ty, |$p:ident, $seg:ident| $roots:expr) => {
        $crate::estimator::path_origin!($prim);
        $crate::estimator::spinning_surface!(@surface $prim, |$p, $seg| $roots);
    };
    ($prim:ty, at_emitter, |$p:ident, $seg:ident| $roots:expr) => {
        $crate::estimator::path_origin!($prim, at_emitter);
        $crate::estimator::spinning_surface!(@surface $prim, |$p, $seg| $roots);
    };
    (@surface $prim:ty, |$p:ident, $seg:ident| $roots:expr) => {
        $crate::estimator::bounded_by_bbox!($prim);

        impl $crate::estimator::Surface for $prim {
            type Hit = f32;
            type Hits = [Option<f32>; 2];

            #[inline]
            fn hits(&self, $seg: &$crate::estimator::Segment) -> [Option<f32>; 2] {
                let $p = self;
                $crate::estimator::roots($roots)
            }

            fn shade<G: $crate::scene::SceneGeometry + ?Sized>(
                &self,
                at: &mut $crate::estimator::Shading<'_, G>,
                s: f32,
            ) -> $crate::Rgb {
                $crate::estimator::mis::Spinning::shade_crossing(self, at.ctx, at.seg, s, at.rays)
            }
        }
    };
}
pub(crate) use spinning_surface;

/// NaN-coded roots (as the intersection kernels return them) as options.
#[inline]
pub(crate) fn roots(r: [f32; 2]) -> [Option<f32>; 2] {
    r.map(|s| (!s.is_nan()).then_some(s))
}

/// The fraction of the medium's length scale below which
/// [`surface_first_min`] leaves paths to the path tracer.
pub const SURFACE_FIRST_MIN_FRACTION: f32 = 0.02;

/// The shortest segment from a photon's surface bounce to the merge vertex
/// that the surface-vertex estimators (`surface-spheres`, `surface-cones`)
/// compute: 2% of the shorter of the mean free path (of the densest
/// channel) and the medium box's shortest side. Shorter segments are left to
/// the path tracer ([`crate::pt::PathFilter::surface_first_min`]).
///
/// Why: both proxies vanish at the bounce (a cone's J = t* |(a - μ ω*) · d|,
/// a sphere's J = t̂² |ω* · d|), so MIS between them cannot keep a crossing
/// at t* from the bounce from weighing about 1 / t*, while the transport
/// there is bounded (a diffuse surface). A camera ray passes within t* of
/// a bounce with a probability of order t*², so the second moment grows as
/// ln(1 / t*): a tail of rare fireflies (fog-room `all`: one crossing at
/// t* = 3e-5 gave 96% of a 30-s render's relMSE). The path tracer samples
/// those paths with bounded weights, at no extra cost, since it traces them
/// anyway (docs/math/light-vertex.md#singular-cases).
pub fn surface_first_min(medium: &Medium) -> f32 {
    let mfp = 1.0 / medium.sigma_t.max_element();
    let side = medium.bounds.map_or(f32::INFINITY, |b| {
        let e = b.max - b.min;
        e.min_element()
    });
    let scale = mfp.min(side);
    if scale.is_finite() {
        SURFACE_FIRST_MIN_FRACTION * scale
    } else {
        0.0
    }
}

/// `b` cut to the medium's box (all of `b` in an unbounded medium); `None` if
/// they do not overlap or `b` is not finite.
pub(crate) fn clip_bounds(b: Aabb, medium: &Medium) -> Option<Aabb> {
    let b = match &medium.bounds {
        None => b,
        Some(m) => Aabb::new(b.min.max(m.min), b.max.min(m.max)),
    };
    (b.min.is_finite() && b.max.is_finite() && b.min.cmple(b.max).all()).then_some(b)
}

/// The box of a circle of centre `c`, unit normal `n` and radius `r`.
pub(crate) fn circle_bounds(c: Vec3, n: Vec3, r: f32) -> Aabb {
    let e = Vec3::new(
        safe_sqrt(1.0 - n.x * n.x),
        safe_sqrt(1.0 - n.y * n.y),
        safe_sqrt(1.0 - n.z * n.z),
    ) * r;
    Aabb::new(c - e, c + e)
}

/// Whether a primitive weight can contribute: finite, and positive in some channel.
#[inline]
pub(crate) fn usable(weight: Rgb) -> bool {
    weight.is_finite() && weight.max_element() > 0.0
}

/// Whether a length is positive and finite.
#[inline]
pub(crate) fn positive(x: f32) -> bool {
    x > 0.0 && x.is_finite()
}

/// The indices k of the real medium vertices x_1 = `path[k]` of one photon
/// path whose merge length k + 1 is in `coverage`: where the estimators that
/// integrate the last segment's direction or length (spheres, cones, disks)
/// build their primitives.
pub(crate) fn last_medium_vertices(path: &[PhotonVertex], coverage: LengthSet) -> impl Iterator<Item = usize> + '_ {
    (1..path.len()).filter(move |&k| path[k].kind == VertexKind::Medium && coverage.contains(k as u32 + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `NAME@F` sets a member's fraction of photon paths; bad fractions and
    /// a member with two fractions are refused; names round-trip.
    #[cfg(feature = "planes")]
    #[test]
    fn fractions_parse_and_round_trip() {
        let set = EstimatorSet::parse("planes@0.3+planes:1,3", Combine::Mis, 0.1).unwrap();
        assert_eq!(set.fractions, [0.3, 1.0]);
        assert_eq!(set.name(), "planes:1,2@0.3+planes:1,3");
        let again = EstimatorSet::parse(&set.name(), Combine::Mis, 0.1).unwrap();
        assert_eq!(again, set);
        let set = EstimatorSet::parse("3-planes@0.5", Combine::Mis, 0.1).unwrap();
        assert_eq!(set.fractions, [0.5; 3]);
        for bad in [
            "planes@0",
            "planes@1.5",
            "planes@x",
            "planes@",
            "planes@-0.2",
            "planes@NaN",
        ] {
            let e = EstimatorSet::parse(bad, Combine::Mis, 0.1).unwrap_err();
            assert!(matches!(e, EstimatorError::BadFraction { .. }), "{bad}: {e}");
        }
        let e = EstimatorSet::parse("planes@0.5+planes:1,2@0.4", Combine::Mis, 0.1).unwrap_err();
        assert!(
            matches!(&e, EstimatorError::TwoFractions { member, .. } if member == "planes:1,2"),
            "{e}"
        );
    }

    /// A set of more than [`MAX_MEMBERS`] distinct members is refused.
    #[cfg(feature = "all-estimators")]
    #[test]
    fn sets_of_more_than_64_members_are_refused() {
        let mut names = alloc::vec::Vec::new();
        for i in 1..=8 {
            for j in 1..i {
                names.push(alloc::format!("planes:{i},{j}"));
            }
        }
        for i in 2..=7 {
            names.push(alloc::format!("hyperboloids:{i}"));
            for j in 1..i {
                names.push(alloc::format!("toroids:{j},{i}"));
            }
        }
        for n in [
            "spheres",
            "cones",
            "disks",
            "cylinders",
            "light-spheres",
            "light-cones",
            "ut-planes",
            "vt-planes",
            "uv-planes",
        ] {
            names.push(n.into());
        }
        assert_eq!(names.len(), 64);
        let spec = names.join("+");
        assert_eq!(EstimatorSet::parse(&spec, Combine::Mis, 0.1).unwrap().members.len(), 64);
        let e = EstimatorSet::parse(&alloc::format!("{spec}+ua-planes"), Combine::Mis, 0.1).unwrap_err();
        assert!(matches!(e, EstimatorError::TooManyMembers { count: 65, .. }), "{e}");
        assert!(
            e.to_string().contains("65 distinct members; a set holds at most 64"),
            "{e}"
        );
    }

    /// A build parses exactly the families it compiles, and names the
    /// feature of the others (run with `--no-default-features --features
    /// std,planes` too: CI does).
    #[test]
    fn families_compiled_out_are_refused_by_name() {
        let all = [
            "planes",
            "3-planes",
            "spheres",
            "cones",
            "disks",
            "cylinders",
            "hyperboloids",
            "toroids",
            "beams",
            "points",
            "light-spheres",
            "light-cones",
            "ut-planes",
            "ua-planes-cmis",
            "uv-surfaces",
        ];
        for name in all {
            let kinds = match EstimatorSet::parse(name, Combine::Mis, 0.1) {
                Ok(set) => set.members,
                Err(e) => {
                    assert!(matches!(e, EstimatorError::NotCompiled { .. }), "{name}: {e}");
                    continue;
                }
            };
            assert!(kinds.iter().all(Kind::compiled), "{name}: parsed but not compiled");
        }
        let refused = all
            .iter()
            .filter(|n| EstimatorSet::parse(n, Combine::Mis, 0.1).is_err())
            .count();
        let compiled = [
            cfg!(feature = "planes"),
            cfg!(feature = "planes"),
            cfg!(feature = "spheres"),
            cfg!(feature = "cones"),
            cfg!(feature = "disks"),
            cfg!(feature = "cylinders"),
            cfg!(feature = "hyperboloids"),
            cfg!(feature = "toroids"),
            cfg!(feature = "beams"),
            cfg!(feature = "points"),
            cfg!(feature = "light-spheres"),
            cfg!(feature = "light-cones"),
            cfg!(feature = "light-planes"),
            cfg!(feature = "light-planes"),
            cfg!(feature = "uv-surfaces"),
        ];
        assert_eq!(refused, compiled.iter().filter(|c| !**c).count());
    }
}
