//! The registry of estimators: every kind once, with its cargo feature, its
//! name, the path lengths it computes, how it builds its primitives and its
//! MIS proxy ([`kinds!`]); and the names `--estimator` parses, with their
//! help ([`NAMES`], [`PATTERNS`]).
//!
//! Adding an estimator kind: a row of the `kinds!` table below (which
//! declares its [`Kind`] variant too), a row of [`NAMES`] (or
//! [`PATTERNS`]), a field of [`super::primitives`]' table where it has a
//! primitive type of its own, and the estimator's own file with its `build`
//! and `jacobian`. Every function the table generates is an exhaustive
//! match, and psurf-simd's packet weights name every kind; a kind whose
//! feature is compiled out still parses to a refusal that names the
//! feature ([`super::EstimatorSet::parse`]).

use super::MAX_PLANE_INDEX;
use super::mis::{Density, ProxyPath};
use super::primitives::{Build, Primitives};
use crate::lanes::Lane;
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

/// [`Kind`] and its `impl` from the registry: one row per kind, its variant
/// (with its documentation) and an arm of every generated function. `build` and `mis` are compiled only with the row's
/// feature; without it the arm is empty (such a kind is refused by
/// [`super::EstimatorSet::parse`] and never reaches them).
macro_rules! kinds {
    ($(
        $(#[doc = $doc:literal])*
        $variant:ident $({ $($(#[doc = $fdoc:literal])* $field:ident: $fty:ty),* $(,)? })? in $feature:literal {
            name: $name:expr,
            lengths: $min:expr, $max:expr;
            virtual_depth: $vd:expr,
            mis_depth: $md:expr,
            surface_vertex: $sv:expr,
            unbiased: $ub:expr,
            build: |$b:ident, $p:ident| $build:expr,
            jacobian: |$z:ident| $jacobian:expr,
            densities: $densities:expr $(,)?
        }
    )*) => {
        /// One estimator.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Kind {
            $(
                $(#[doc = $doc])*
                $variant $({ $($(#[doc = $fdoc])* $field: $fty),* })?,
            )*
        }

        #[allow(unused_variables)]
        impl Kind {
            /// The cargo feature of psurf-core that compiles this estimator's family.
            #[inline]
            pub fn feature(&self) -> &'static str {
                match *self { $(Kind::$variant $({ $($field),* })? => $feature,)* }
            }

            /// Whether this build has its family (see [`Kind::feature`]).
            #[inline]
            pub fn compiled(&self) -> bool {
                match *self { $(Kind::$variant $({ $($field),* })? => cfg!(feature = $feature),)* }
            }

            /// The name `--estimator` takes for it.
            pub fn name(&self) -> String {
                match *self { $(Kind::$variant $({ $($field),* })? => $name,)* }
            }

            /// The shortest path it computes.
            #[inline]
            pub fn min_length(&self) -> u32 {
                match *self { $(Kind::$variant $({ $($field),* })? => $min,)* }
            }

            /// The longest path it computes (before `--max-bounces`).
            #[inline]
            pub fn max_length(&self) -> u32 {
                match *self { $(Kind::$variant $({ $($field),* })? => $max,)* }
            }

            /// How many virtual vertices past the end of the real photon path it uses.
            #[inline]
            pub fn virtual_depth(&self) -> u32 {
                match *self { $(Kind::$variant $({ $($field),* })? => $vd,)* }
            }

            /// How many segments of a found path its MIS proxy reads.
            #[inline]
            pub fn mis_depth(&self) -> usize {
                match *self { $(Kind::$variant $({ $($field),* })? => $md,)* }
            }

            /// Whether it computes paths through a surface vertex (the vertex
            /// before the merge vertex) rather than all-medium paths.
            #[inline]
            pub fn surface_vertex(&self) -> bool {
                match *self { $(Kind::$variant $({ $($field),* })? => $sv,)* }
            }

            /// Whether the estimator is unbiased.
            #[inline]
            pub fn unbiased(&self) -> bool {
                match *self { $(Kind::$variant $({ $($field),* })? => $ub,)* }
            }

            /// Builds its primitives from one photon path (or, for the
            /// surface-vertex kinds, from one surface bounce, `b.bounce`).
            pub(crate) fn build(&self, b: &Build<'_>, prims: &mut Primitives) {
                match *self {
                    $(
                        #[cfg(feature = $feature)]
                        Kind::$variant $({ $($field),* })? => {
                            let ($b, $p) = (b, &mut *prims);
                            $build;
                        }
                        #[cfg(not(feature = $feature))]
                        Kind::$variant $({ $($field),* })? => {}
                    )*
                }
            }

            /// The densities of the two photon dimensions it integrates
            /// (which do not depend on the path).
            #[inline(always)]
            pub fn mis_densities(&self) -> [Density; 2] {
                match *self { $(Kind::$variant $({ $($field),* })? => $densities,)* }
            }

            /// Its Jacobian J_s on the path `z` (the scaled normal its kernels
            /// divide by) and [`Kind::mis_densities`]: the terms of its MIS
            /// proxy ([`super::mis`]), in lanes of `L`, for the scalar and the
            /// packet weights alike.
            #[inline(always)]
            pub fn mis_terms<L: Lane, Z: ProxyPath<L>>(&self, z: &Z) -> (L, [Density; 2]) {
                match *self {
                    $(
                        #[cfg(feature = $feature)]
                        Kind::$variant $({ $($field),* })? => {
                            let $z = z;
                            ($jacobian, $densities)
                        }
                        #[cfg(not(feature = $feature))]
                        Kind::$variant $({ $($field),* })? => (L::splat(0.0), $densities),
                    )*
                }
            }
        }
    };
}

kinds! {
    /// The (t_i, t_j)-plane, i > j ≥ 1; (2, 1) is the 0D photon plane of Bitterli & Jarosz 2017.
    Plane {
        /// Deeper integrated segment.
        i: u8,
        /// Shallower integrated segment.
        j: u8,
    } in "planes" {
        name: format!("planes:{j},{i}"),
        lengths: i as u32, u32::MAX;
        virtual_depth: i as u32,
        mis_depth: i as usize,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::plane::build(b, i as usize, j as usize, &mut p.planes),
        jacobian: |z| super::plane::jacobian(z, i as usize, j as usize),
        densities: [Density::Distance(i as usize), Density::Distance(j as usize)],
    }
    /// Photon spheres: integrate the direction leaving the last medium vertex.
    Sphere in "spheres" {
        name: "spheres".into(),
        lengths: 2, u32::MAX;
        virtual_depth: 0,
        mis_depth: 2,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::sphere::build(b, &mut p.spheres),
        jacobian: |z| super::sphere::jacobian(z),
        densities: [Density::Polar, Density::Azimuth],
    }
    /// Photon cones: integrate the azimuth and length of the last segment.
    Cone in "cones" {
        name: "cones".into(),
        lengths: 2, u32::MAX;
        virtual_depth: 0,
        mis_depth: 2,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::cone::build(b, &mut p.cones),
        jacobian: |z| super::cone::jacobian(z),
        densities: [Density::Azimuth, Density::Distance(1)],
    }
    /// Photon disks: integrate the polar cosine and length of the last segment.
    Disk in "disks" {
        name: "disks".into(),
        lengths: 2, u32::MAX;
        virtual_depth: 0,
        mis_depth: 2,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::disk::build(b, &mut p.disks),
        jacobian: |z| super::disk::jacobian(z),
        densities: [Density::Polar, Density::Distance(1)],
    }
    /// Photon cylinders: integrate the length of segment 2 and the azimuth at x_1.
    Cylinder in "cylinders" {
        name: "cylinders".into(),
        lengths: 2, u32::MAX;
        virtual_depth: 1,
        mis_depth: 2,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::cylinder::build(b, &mut p.cylinders),
        jacobian: |z| super::cylinder::jacobian(z),
        densities: [Density::Distance(2), Density::Azimuth],
    }
    /// Photon hyperboloids: integrate the azimuth at x_i (i ≥ 2) and the length of the last segment.
    Hyperboloid {
        /// The spin vertex.
        i: u8,
    } in "hyperboloids" {
        name: if i == 2 { "hyperboloids".into() } else { format!("hyperboloids:{i}") },
        lengths: i as u32 + 1, u32::MAX;
        virtual_depth: i as u32 - 1,
        mis_depth: i as usize + 1,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::hyperboloid::build(b, i as usize, &mut p.hyperboloids),
        jacobian: |z| super::hyperboloid::jacobian(z, i as usize),
        densities: [Density::Azimuth, Density::Distance(1)],
    }
    /// Photon toroids: integrate the azimuths at x_i and x_j (i > j ≥ 1).
    Toroid {
        /// Outer spin vertex.
        i: u8,
        /// Inner spin vertex.
        j: u8,
    } in "toroids" {
        name: if (i, j) == (2, 1) { "toroids".into() } else { format!("toroids:{j},{i}") },
        lengths: i as u32 + 1, u32::MAX;
        virtual_depth: i as u32 - 1,
        mis_depth: i as usize + 1,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::toroid::build(b, i as usize, j as usize, &mut p.toroids),
        jacobian: |z| super::toroid::jacobian(z, i as usize, j as usize),
        densities: [Density::Azimuth, Density::Azimuth],
    }
    /// Photon spheres at a light: integrate the emitted direction (single
    /// scattering).
    LightSphere in "light-spheres" {
        name: "light-spheres".into(),
        lengths: 1, 1;
        virtual_depth: 0,
        mis_depth: 1,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::light_sphere::build(b, &mut p.light_spheres),
        // The sphere's Jacobian |t̂_1² ω_1 · d|, about the light (x_1 = x_l).
        jacobian: |z| super::sphere::jacobian(z),
        densities: [Density::Emission, Density::Unit],
    }
    /// Photon spheres at a photon's first diffuse bounce off a surface: the
    /// direction leaving the surface is integrated (paths whose vertex
    /// before the merge vertex is that surface, `--paths all`).
    SurfaceSphere in "light-spheres" {
        name: "surface-spheres".into(),
        lengths: 2, u32::MAX;
        virtual_depth: 0,
        mis_depth: 1,
        surface_vertex: true,
        unbiased: true,
        build: |b, p| super::light_sphere::build_surface(b, &mut p.light_spheres),
        // About the bounce (x_1 = x_s).
        jacobian: |z| super::sphere::jacobian(z),
        densities: [Density::Emission, Density::Unit],
    }
    /// Photon cones at a light: integrate the emitted direction's azimuth
    /// about the light's axis and the first flight's length (single
    /// scattering).
    LightCone in "light-cones" {
        name: "light-cones".into(),
        lengths: 1, 1;
        virtual_depth: 0,
        mis_depth: 1,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::light_cone::build(b, &mut p.light_cones),
        jacobian: |z| super::light_cone::jacobian(z),
        densities: [Density::Azimuth, Density::Distance(1)],
    }
    /// Photon cones at a photon's first diffuse bounce: the azimuth about the
    /// surface normal and the flight are integrated.
    SurfaceCone in "light-cones" {
        name: "surface-cones".into(),
        lengths: 2, u32::MAX;
        virtual_depth: 0,
        mis_depth: 1,
        surface_vertex: true,
        unbiased: true,
        build: |b, p| super::light_cone::build_surface(b, &mut p.light_cones),
        jacobian: |z| super::light_cone::jacobian(z),
        densities: [Density::Azimuth, Density::Distance(1)],
    }
    /// Photon planes at a quad light (single scattering).
    LightPlane {
        /// Which plane.
        form: LightPlane,
    } in "light-planes" {
        name: form.name().into(),
        lengths: 1, 1;
        virtual_depth: 0,
        mis_depth: 1,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::light_plane::build(b, form, &mut p.light_planes),
        jacobian: |z| super::light_plane::jacobian_of(z, form),
        // The light parameters u, v ∈ [0, 1] have density 1.
        densities: if form == LightPlane::Uv {
            [Density::Unit, Density::Unit]
        } else {
            [Density::Unit, Density::Distance(1)]
        },
    }
    /// A sphere light moved by the photon's first flight (single scattering).
    UvSurface in "uv-surfaces" {
        name: "uv-surfaces".into(),
        lengths: 1, 1;
        virtual_depth: 0,
        mis_depth: 1,
        surface_vertex: false,
        unbiased: true,
        build: |b, p| super::uv_surface::build(b, &mut p.uv_surfaces, &mut p.uv_triangles),
        jacobian: |z| super::uv_surface::jacobian(z),
        densities: [Density::UvEmitter, Density::Unit],
    }
    /// Photon beams with a 1D box kernel of the set's radius (biased).
    Beam in "beams" {
        name: "beams".into(),
        lengths: 1, u32::MAX;
        virtual_depth: 0,
        mis_depth: 0,
        surface_vertex: false,
        unbiased: false,
        build: |b, p| super::beam::build(b, b.radius, &mut p.beams),
        // Beams and points are never combined (no proxy).
        jacobian: |z| L::splat(0.0),
        densities: [Density::Unit; 2],
    }
    /// Photon points, beam radiance estimate with a 3D box kernel of the set's radius (biased).
    Point in "points" {
        name: "points".into(),
        lengths: 1, u32::MAX;
        virtual_depth: 0,
        mis_depth: 0,
        surface_vertex: false,
        unbiased: false,
        build: |b, p| super::point::build(b, b.radius, &mut p.points),
        jacobian: |z| L::splat(0.0),
        densities: [Density::Unit; 2],
    }
}

/// Which light plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LightPlane {
    /// (u, t)-planes: integrate the position along `edge_u` and the flight.
    Ut,
    /// (v, t)-planes: integrate the position along `edge_v` and the flight.
    Vt,
    /// (u, v)-planes: integrate the position on the light.
    Uv,
    /// (u_α, t)-planes at a random rotation α.
    Ua,
    /// (u_α, t)-planes with Deng et al.'s continuous MIS over rotations.
    UaCmis,
    /// (u_α, t)-planes with the exact balance heuristic over rotations
    /// (chord lengths included).
    UaSmis,
}

impl LightPlane {
    /// Every light plane.
    pub const ALL: [LightPlane; 6] = [
        LightPlane::Ut,
        LightPlane::Vt,
        LightPlane::Uv,
        LightPlane::Ua,
        LightPlane::UaCmis,
        LightPlane::UaSmis,
    ];

    /// The name `--estimator` takes for it.
    pub fn name(&self) -> &'static str {
        match self {
            LightPlane::Ut => "ut-planes",
            LightPlane::Vt => "vt-planes",
            LightPlane::Uv => "uv-planes",
            LightPlane::Ua => "ua-planes",
            LightPlane::UaCmis => "ua-planes-cmis",
            LightPlane::UaSmis => "ua-planes-smis",
        }
    }

    /// Whether it is one of the rotated families.
    pub fn rotated(&self) -> bool {
        matches!(self, LightPlane::Ua | LightPlane::UaCmis | LightPlane::UaSmis)
    }
}

/// A name `--estimator` parses to fixed members.
#[derive(Clone, Copy, Debug)]
pub struct Name {
    /// The name.
    pub name: &'static str,
    /// The members it stands for.
    pub members: &'static [Kind],
    /// One line for `--help` and `psurf estimators`.
    pub help: &'static str,
}

/// A parameterised name (`planes:I,J`).
#[derive(Clone, Copy, Debug)]
pub struct Pattern {
    /// What precedes the parameters, e.g. `planes:`.
    pub prefix: &'static str,
    /// The form as the help writes it, e.g. `planes:I,J`.
    pub usage: &'static str,
    /// One line for `--help` and `psurf estimators`.
    pub help: &'static str,
    /// Parses the whole token (`tok`) from the text after the prefix.
    pub parse: fn(tok: &str, rest: &str) -> Result<Kind, EstimatorError>,
}

/// Every fixed name, in the order the help lists them.
pub const NAMES: &[Name] = &[
    Name {
        name: "planes",
        members: &[Kind::Plane { i: 2, j: 1 }],
        help: "photon planes: integrate t_2 and t_1 (Bitterli & Jarosz's 0D planes)",
    },
    Name {
        name: "3-planes",
        members: &[
            Kind::Plane { i: 2, j: 1 },
            Kind::Plane { i: 3, j: 1 },
            Kind::Plane { i: 3, j: 2 },
        ],
        help: "the (t_1,t_2)-, (t_1,t_3)- and (t_2,t_3)-planes, MIS",
    },
    Name {
        name: "spheres",
        members: &[Kind::Sphere],
        help: "photon spheres: integrate the direction at x_1",
    },
    Name {
        name: "cones",
        members: &[Kind::Cone],
        help: "photon cones: integrate phi_1 and t_1",
    },
    Name {
        name: "disks",
        members: &[Kind::Disk],
        help: "photon disks: integrate cos theta_1 and t_1",
    },
    Name {
        name: "cylinders",
        members: &[Kind::Cylinder],
        help: "photon cylinders: integrate t_2 and phi_1",
    },
    Name {
        name: "hyperboloids",
        members: &[Kind::Hyperboloid { i: 2 }],
        help: "photon hyperboloids: integrate phi_2 and t_1",
    },
    Name {
        name: "toroids",
        members: &[Kind::Toroid { i: 2, j: 1 }],
        help: "photon toroids, adjacent spins: integrate phi_2 and phi_1",
    },
    Name {
        name: "light-spheres",
        members: &[Kind::LightSphere],
        help: "photon spheres at lights (single scattering)",
    },
    Name {
        name: "light-cones",
        members: &[Kind::LightCone],
        help: "photon cones at lights (single scattering)",
    },
    Name {
        name: "ut-planes",
        members: &[Kind::LightPlane { form: LightPlane::Ut }],
        help: "(u,t)-planes at quad lights (single scattering)",
    },
    Name {
        name: "vt-planes",
        members: &[Kind::LightPlane { form: LightPlane::Vt }],
        help: "(v,t)-planes at quad lights (single scattering)",
    },
    Name {
        name: "uv-planes",
        members: &[Kind::LightPlane { form: LightPlane::Uv }],
        help: "(u,v)-planes at quad lights (single scattering)",
    },
    Name {
        name: "ua-planes",
        members: &[Kind::LightPlane { form: LightPlane::Ua }],
        help: "randomly rotated (u_a,t)-planes at quad lights",
    },
    Name {
        name: "ua-planes-cmis",
        members: &[Kind::LightPlane {
            form: LightPlane::UaCmis,
        }],
        help: "(u_a,t)-planes, continuous MIS over rotations (Deng et al.)",
    },
    Name {
        name: "ua-planes-smis",
        members: &[Kind::LightPlane {
            form: LightPlane::UaSmis,
        }],
        help: "(u_a,t)-planes, balance heuristic over rotations with chord lengths",
    },
    Name {
        name: "uv-surfaces",
        members: &[Kind::UvSurface],
        help: "sphere and mesh lights moved by the first flight (single scattering)",
    },
    Name {
        name: "surface-spheres",
        members: &[Kind::SurfaceSphere],
        help: "photon spheres at the first diffuse bounce off a surface (--paths all)",
    },
    Name {
        name: "surface-cones",
        members: &[Kind::SurfaceCone],
        help: "photon cones at the first diffuse bounce off a surface (--paths all)",
    },
    Name {
        name: "beams",
        members: &[Kind::Beam],
        help: "photon beams (biased: kernel radius)",
    },
    Name {
        name: "points",
        members: &[Kind::Point],
        help: "photon points (biased: kernel radius)",
    },
];

/// Every parameterised name.
pub const PATTERNS: &[Pattern] = &[
    Pattern {
        prefix: "planes:",
        usage: "planes:I,J",
        help: "the (t_I, t_J)-planes, I, J in 1..=8",
        parse: parse_plane,
    },
    Pattern {
        prefix: "hyperboloids:",
        usage: "hyperboloids:I",
        help: "photon hyperboloids spinning at x_I, I in 2..=7",
        parse: parse_hyperboloid,
    },
    Pattern {
        prefix: "toroids:",
        usage: "toroids:I,J",
        help: "photon toroids spinning at x_I and x_J, both in 1..=7",
        parse: parse_toroid,
    },
];

/// The members one name (without `@F`) stands for.
pub(crate) fn members_of(tok: &str) -> Result<Vec<Kind>, EstimatorError> {
    if let Some(n) = NAMES.iter().find(|n| n.name == tok) {
        return Ok(n.members.to_vec());
    }
    for p in PATTERNS {
        if let Some(rest) = tok.strip_prefix(p.prefix) {
            return (p.parse)(tok, rest).map(|k| alloc::vec![k]);
        }
    }
    Err(EstimatorError::Unknown { name: tok.into() })
}

/// Every name `--estimator` takes, `pt` and the patterns included, joined by commas.
pub fn names_list() -> String {
    let mut out = String::from("pt");
    let mut names = NAMES.iter().map(|n| n.name).collect::<Vec<_>>();
    // Each pattern right after its family's plain name.
    for p in PATTERNS {
        let family = p.prefix.trim_end_matches(':');
        let at = names.iter().position(|n| *n == family).map_or(names.len(), |i| i + 1);
        names.insert(at, p.usage);
    }
    for n in names {
        out.push_str(", ");
        out.push_str(n);
    }
    out
}

/// `planes:I,J` from the text after the colon.
fn parse_plane(tok: &str, rest: &str) -> Result<Kind, EstimatorError> {
    let nums: Option<Vec<u8>> = rest.split(',').map(|p| p.trim().parse::<u8>().ok()).collect();
    match nums.as_deref() {
        Some([a, b]) if a != b && (1..=MAX_PLANE_INDEX).contains(a) && (1..=MAX_PLANE_INDEX).contains(b) => {
            Ok(Kind::Plane {
                i: *a.max(b),
                j: *a.min(b),
            })
        }
        _ => Err(EstimatorError::BadParameters {
            token: tok.into(),
            expected: format!("planes:I,J with two different integers in 1..={MAX_PLANE_INDEX}"),
        }),
    }
}

/// `hyperboloids:I` from the text after the colon.
fn parse_hyperboloid(tok: &str, rest: &str) -> Result<Kind, EstimatorError> {
    match rest.trim().parse::<u8>() {
        Ok(i) if (2..MAX_PLANE_INDEX).contains(&i) => Ok(Kind::Hyperboloid { i }),
        _ => Err(EstimatorError::BadParameters {
            token: tok.into(),
            expected: format!("hyperboloids:I with an integer I in 2..={}", MAX_PLANE_INDEX - 1),
        }),
    }
}

/// `toroids:I,J` from the text after the colon.
fn parse_toroid(tok: &str, rest: &str) -> Result<Kind, EstimatorError> {
    let nums: Option<Vec<u8>> = rest.split(',').map(|p| p.trim().parse::<u8>().ok()).collect();
    match nums.as_deref() {
        Some([a, b]) if a != b && *a.min(b) >= 1 && *a.max(b) < MAX_PLANE_INDEX => Ok(Kind::Toroid {
            i: *a.max(b),
            j: *a.min(b),
        }),
        _ => Err(EstimatorError::BadParameters {
            token: tok.into(),
            expected: format!("toroids:I,J with two different integers in 1..={}", MAX_PLANE_INDEX - 1),
        }),
    }
}

/// Why an estimator set does not parse ([`super::EstimatorSet::parse`]);
/// displayed as the message the command line prints.
#[derive(Clone, Debug, PartialEq)]
pub enum EstimatorError {
    /// A name no row of [`NAMES`] or [`PATTERNS`] has.
    Unknown {
        /// The name.
        name: String,
    },
    /// A parameterised name whose parameters are out of range.
    BadParameters {
        /// The whole token.
        token: String,
        /// The form and range expected.
        expected: String,
    },
    /// A member whose family this build compiles out.
    NotCompiled {
        /// The name.
        name: String,
        /// The psurf-core feature that compiles it.
        feature: &'static str,
    },
    /// `NAME@F` with F not in (0, 1].
    BadFraction {
        /// The token.
        token: String,
        /// What followed the `@`.
        found: String,
    },
    /// A member given twice with different fractions.
    TwoFractions {
        /// The whole set.
        spec: String,
        /// The member.
        member: String,
    },
    /// More than [`super::MAX_MEMBERS`] distinct members.
    TooManyMembers {
        /// The whole set.
        spec: String,
        /// How many it has.
        count: usize,
    },
    /// Beams or points in a combination.
    BiasedInCombination {
        /// The whole set.
        spec: String,
    },
    /// A kernel radius that is not a positive number.
    BadRadius {
        /// The radius.
        radius: f32,
    },
}

impl core::fmt::Display for EstimatorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EstimatorError::Unknown { name } => write!(
                f,
                "unknown estimator \"{name}\"; expected {}, or a combination a+b",
                names_list()
            ),
            EstimatorError::BadParameters { token, expected } => write!(f, "\"{token}\": expected {expected}"),
            EstimatorError::NotCompiled { name, feature } => write!(
                f,
                "estimator \"{name}\" is not compiled into this build (psurf-core feature `{feature}`)"
            ),
            EstimatorError::BadFraction { token, found } => write!(
                f,
                "\"{token}\": expected NAME@F with a fraction F of photon paths in (0, 1], found \"{found}\""
            ),
            EstimatorError::TwoFractions { spec, member } => {
                write!(f, "\"{spec}\": {member} appears with two fractions")
            }
            EstimatorError::TooManyMembers { spec, count } => write!(
                f,
                "\"{spec}\": {count} distinct members; a set holds at most {}",
                super::MAX_MEMBERS
            ),
            EstimatorError::BiasedInCombination { spec } => write!(
                f,
                "\"{spec}\": beams and points are biased baselines and render alone, not in a combination"
            ),
            EstimatorError::BadRadius { radius } => {
                write!(f, "--radius: expected a positive number, found {radius}")
            }
        }
    }
}

impl core::error::Error for EstimatorError {}

impl From<EstimatorError> for String {
    fn from(e: EstimatorError) -> String {
        alloc::string::ToString::to_string(&e)
    }
}
