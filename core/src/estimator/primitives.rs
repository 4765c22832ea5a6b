//! The primitives of a photon pass: one vector per primitive type (the
//! table [`for_each_primitive_type`]), built from the photon paths by each
//! member of the set ([`build_primitives`]), and summed along a camera
//! segment without acceleration ([`radiance_all`]).

use super::Surface;
use super::eval::{EvalContext, Segment};
use super::mis;
use super::set::EstimatorSet;
use crate::Rgb;
use crate::medium::Medium;
use crate::photon::{Bounce, PhotonPaths, PhotonVertex};
use crate::pt::LengthSet;
use crate::scene::SceneGeometry;
use alloc::vec::Vec;

/// Calls `$callback!` with every primitive type, one line each: the
/// psurf-core feature that compiles it, the field that holds it, its type
/// and a line of documentation, in the order the radiance sums them.
/// [`Primitives`] and `psurf-simd`'s BVH of them are generated from it.
#[macro_export]
macro_rules! for_each_primitive_type {
    ($callback:ident) => {
        $callback! {
            "planes" planes: $crate::estimator::plane::PlanePrim, "(t_i, t_j)-planes.";
            "beams" beams: $crate::estimator::beam::BeamPrim, "Beams.";
            "points" points: $crate::estimator::point::PointPrim, "Points.";
            "spheres" spheres: $crate::estimator::sphere::SpherePrim, "Spheres.";
            "cones" cones: $crate::estimator::cone::ConePrim, "Cones.";
            "disks" disks: $crate::estimator::disk::DiskPrim, "Disks.";
            "cylinders" cylinders: $crate::estimator::cylinder::CylinderPrim, "Cylinders.";
            "hyperboloids" hyperboloids: $crate::estimator::hyperboloid::HyperboloidPrim, "Hyperboloids.";
            "toroids" toroids: $crate::estimator::toroid::ToroidPrim, "Toroids.";
            "light-spheres" light_spheres: $crate::estimator::light_sphere::LightSpherePrim, "Spheres at lights and surface bounces.";
            "light-cones" light_cones: $crate::estimator::light_cone::LightConePrim, "Cones at lights and surface bounces.";
            "light-planes" light_planes: $crate::estimator::light_plane::LightPlanePrim, "Planes at quad lights.";
            "uv-surfaces" uv_surfaces: $crate::estimator::uv_surface::UvSurfacePrim, "Moved sphere lights.";
            "uv-surfaces" uv_triangles: $crate::estimator::uv_surface::UvTrianglePrim, "Moved triangles of mesh lights.";
        }
    };
}

/// [`Primitives`] and its sums over every type, each field compiled with its feature.
macro_rules! define_primitives {
    ($($feature:literal $field:ident: $ty:ty, $doc:literal;)*) => {
        /// The primitives of one photon pass, by type.
        #[derive(Clone, Debug, Default)]
        pub struct Primitives {
            $(
                #[doc = $doc]
                #[cfg(feature = $feature)]
                pub $field: Vec<$ty>,
            )*
        }

        impl Primitives {
            /// Total count.
            pub fn len(&self) -> usize {
                let mut n = 0;
                $(
                    #[cfg(feature = $feature)]
                    {
                        n += self.$field.len();
                    }
                )*
                n
            }

            /// Bytes of the primitive vectors (their lengths, not capacities).
            pub fn bytes(&self) -> usize {
                let mut n = 0;
                $(
                    #[cfg(feature = $feature)]
                    {
                        n += self.$field.len() * core::mem::size_of::<$ty>();
                    }
                )*
                n
            }
        }

        /// The radiance arriving along a camera segment from every primitive,
        /// testing each one in turn (no acceleration structure). This is the
        /// reference that accelerated evaluation is tested against, and all a host
        /// needs for small photon counts; `psurf-simd` evaluates the same sum through
        /// BVHs and 8-wide kernels.
        pub fn radiance_all<G: SceneGeometry + ?Sized>(
            ctx: &EvalContext<'_, G>,
            prims: &Primitives,
            seg: &Segment,
            rays: &mut u64,
        ) -> Rgb {
            let mut l = Rgb::ZERO;
            $(
                #[cfg(feature = $feature)]
                for p in &prims.$field {
                    l += Surface::eval(p, ctx, seg, rays);
                }
            )*
            let _ = (ctx, seg, &rays);
            l
        }
    };
}

for_each_primitive_type!(define_primitives);

impl Primitives {
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What building the primitives of one set member from one photon path needs.
#[derive(Clone, Copy)]
pub(crate) struct Build<'a> {
    /// The path's vertices.
    pub path: &'a [PhotonVertex],
    /// Index of its first vertex in the global vertex array.
    pub base: usize,
    /// The member being built.
    pub member: u8,
    /// The medium.
    pub medium: &'a Medium,
    /// The merge lengths to build for.
    pub coverage: LengthSet,
    /// 1 / the number of traced paths.
    pub inv_n: f32,
    /// The scene's lights (the light-vertex estimators evaluate emission).
    pub lights: &'a [crate::light::Light],
    /// The kernel radius of beams and points.
    pub radius: f32,
    /// The surface bounce the surface-vertex kinds build from (`None` for
    /// the others, which build from the whole path).
    pub bounce: Option<&'a Bounce>,
}

impl Build<'_> {
    /// The key of the primitive whose merge vertex is `path[m]` (a path of length m).
    #[inline]
    pub fn key(&self, m: usize) -> mis::PathKey {
        mis::PathKey {
            vertex: (self.base + m) as u32,
            member: self.member,
            length: m as u8,
        }
    }

    /// The key of a primitive at the path's surface bounce after vertex
    /// `after` ([`crate::photon::Bounce`]): a path of length `after + 2`, read
    /// one segment deep from `path[after]`.
    #[inline]
    pub fn bounce_key(&self, after: usize) -> mis::PathKey {
        mis::PathKey {
            vertex: (self.base + after + 1) as u32,
            member: self.member,
            length: (after + 2) as u8,
        }
    }
}

/// Builds every primitive of `set` from the photon paths, for merge lengths in `coverage`.
/// Weights are divided by the number of traced paths.
pub fn build_primitives<'p>(
    set: &EstimatorSet,
    paths: &'p PhotonPaths,
    lights: &[crate::light::Light],
    medium: &Medium,
    coverage: LengthSet,
) -> Primitives {
    let mut prims = Primitives::default();
    let inv_n = 1.0 / paths.traced.max(1) as f32;
    // What member `member` builds from stored path `p` (at its surface
    // bounce `bounce`), if the path builds it.
    let build = |p: usize, member: usize, bounce: Option<&'p Bounce>| {
        let path = paths.path(p);
        (!path.is_empty() && set.builds(member, &path[0])).then(|| Build {
            path,
            base: paths.starts[p] as usize,
            member: member as u8,
            medium,
            coverage,
            inv_n: inv_n / set.fractions[member],
            lights,
            radius: set.radius,
            bounce,
        })
    };
    // The surface-vertex kinds build from each path's surface bounce, the
    // others from the whole path.
    let members = |surface: bool| {
        set.members
            .iter()
            .enumerate()
            .filter(move |(_, k)| k.surface_vertex() == surface)
    };
    for bounce in &paths.bounces {
        for (member, kind) in members(true) {
            if let Some(b) = build(bounce.path as usize, member, Some(bounce)) {
                kind.build(&b, &mut prims);
            }
        }
    }
    for p in 0..paths.len() {
        for (member, kind) in members(false) {
            if let Some(b) = build(p, member, None) {
                kind.build(&b, &mut prims);
            }
        }
    }
    prims
}
