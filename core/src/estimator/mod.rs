//! Photon estimators: which exist, which paths each computes, the primitives
//! built from photon paths, and their evaluation on camera-ray segments with
//! MIS between the members of a set (estimators.md §3, §5, §6).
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
#![cfg_attr(not(feature = "all-estimators"), allow(dead_code, unused_imports))]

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
#[cfg(any(
    feature = "light-spheres",
    feature = "light-cones",
    feature = "light-planes",
    feature = "uv-surfaces"
))]
pub mod light_vertex;
pub mod mis;
#[cfg(feature = "planes")]
pub mod plane;
#[cfg(feature = "points")]
pub mod point;
#[cfg(feature = "spheres")]
pub mod sphere;
#[cfg(feature = "toroids")]
pub mod toroid;
#[cfg(feature = "uv-surfaces")]
pub mod uv_surface;

use crate::geometry::{Aabb, Ray};
use crate::math::safe_sqrt;
use crate::medium::Medium;
use crate::photon::{PhotonPaths, PhotonVertex, VertexKind};
use crate::pt::{LengthSet, PathClass};
use crate::scene::SceneGeometry;
use crate::{Rgb, Vec3};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

/// One estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// The (t_i, t_j)-plane, i > j ≥ 1; (2, 1) is the 0D photon plane of Bitterli & Jarosz 2017.
    Plane {
        /// Deeper integrated segment.
        i: u8,
        /// Shallower integrated segment.
        j: u8,
    },
    /// Photon spheres: integrate the direction leaving the last medium vertex.
    Sphere,
    /// Photon spheres at a light: integrate the emitted direction (single
    /// scattering).
    LightSphere,
    /// Photon cones at a light: integrate the emitted direction's azimuth
    /// about the light's axis and the first flight's length (single
    /// scattering).
    LightCone,
    /// Photon planes at a quad light (single scattering).
    LightPlane(LightPlane),
    /// A sphere light moved by the photon's first flight (single scattering).
    UvSurface,
    /// Photon spheres at a photon's first diffuse bounce off a surface: the
    /// direction leaving the surface is integrated (paths whose vertex
    /// before the merge vertex is that surface, `--paths all`).
    SurfaceSphere,
    /// Photon cones at a photon's first diffuse bounce: the azimuth about the
    /// surface normal and the flight are integrated.
    SurfaceCone,
    /// Photon cones: integrate the azimuth and length of the last segment.
    Cone,
    /// Photon disks: integrate the polar cosine and length of the last segment.
    Disk,
    /// Photon cylinders: integrate the length of segment 2 and the azimuth at x_1.
    Cylinder,
    /// Photon hyperboloids: integrate the azimuth at x_i (i ≥ 2) and the length of the last segment.
    Hyperboloid {
        /// The spin vertex.
        i: u8,
    },
    /// Photon toroids: integrate the azimuths at x_i and x_j (i > j ≥ 1).
    Toroid {
        /// Outer spin vertex.
        i: u8,
        /// Inner spin vertex.
        j: u8,
    },
    /// Photon beams with a 1D box kernel of the set's radius (biased).
    Beam,
    /// Photon points, beam radiance estimate with a 3D box kernel of the set's radius (biased).
    Point,
}

impl Kind {
    /// The cargo feature of psurf-core that compiles this estimator's family.
    pub fn feature(&self) -> &'static str {
        match self {
            Kind::Plane { .. } => "planes",
            Kind::Sphere => "spheres",
            Kind::Cone => "cones",
            Kind::Disk => "disks",
            Kind::Cylinder => "cylinders",
            Kind::Hyperboloid { .. } => "hyperboloids",
            Kind::Toroid { .. } => "toroids",
            Kind::Beam => "beams",
            Kind::Point => "points",
            Kind::LightSphere => "light-spheres",
            Kind::LightCone => "light-cones",
            Kind::LightPlane(_) => "light-planes",
            Kind::UvSurface => "uv-surfaces",
            Kind::SurfaceSphere => "light-spheres",
            Kind::SurfaceCone => "light-cones",
        }
    }

    /// Whether this build has its family (see [`Kind::feature`]).
    pub fn compiled(&self) -> bool {
        match self {
            Kind::Plane { .. } => cfg!(feature = "planes"),
            Kind::Sphere => cfg!(feature = "spheres"),
            Kind::Cone => cfg!(feature = "cones"),
            Kind::Disk => cfg!(feature = "disks"),
            Kind::Cylinder => cfg!(feature = "cylinders"),
            Kind::Hyperboloid { .. } => cfg!(feature = "hyperboloids"),
            Kind::Toroid { .. } => cfg!(feature = "toroids"),
            Kind::Beam => cfg!(feature = "beams"),
            Kind::Point => cfg!(feature = "points"),
            Kind::LightSphere => cfg!(feature = "light-spheres"),
            Kind::LightCone => cfg!(feature = "light-cones"),
            Kind::LightPlane(_) => cfg!(feature = "light-planes"),
            Kind::UvSurface => cfg!(feature = "uv-surfaces"),
            Kind::SurfaceSphere => cfg!(feature = "light-spheres"),
            Kind::SurfaceCone => cfg!(feature = "light-cones"),
        }
    }

    /// The name `--estimator` takes for it.
    pub fn name(&self) -> String {
        match self {
            Kind::Plane { i, j } => format!("planes:{j},{i}"),
            Kind::Sphere => "spheres".into(),
            Kind::Cone => "cones".into(),
            Kind::Disk => "disks".into(),
            Kind::Cylinder => "cylinders".into(),
            Kind::Hyperboloid { i: 2 } => "hyperboloids".into(),
            Kind::Hyperboloid { i } => format!("hyperboloids:{i}"),
            Kind::Toroid { i: 2, j: 1 } => "toroids".into(),
            Kind::Toroid { i, j } => format!("toroids:{j},{i}"),
            Kind::Beam => "beams".into(),
            Kind::Point => "points".into(),
            Kind::LightSphere => "light-spheres".into(),
            Kind::LightCone => "light-cones".into(),
            Kind::LightPlane(p) => p.name().into(),
            Kind::UvSurface => "uv-surfaces".into(),
            Kind::SurfaceSphere => "surface-spheres".into(),
            Kind::SurfaceCone => "surface-cones".into(),
        }
    }

    /// Whether it computes paths through a surface vertex (the vertex
    /// before the merge vertex) rather than all-medium paths.
    pub fn surface_vertex(&self) -> bool {
        matches!(self, Kind::SurfaceSphere | Kind::SurfaceCone)
    }

    /// Whether the estimator is unbiased.
    pub fn unbiased(&self) -> bool {
        !matches!(self, Kind::Beam | Kind::Point)
    }

    /// The shortest path it computes.
    pub fn min_length(&self) -> u32 {
        match self {
            Kind::Plane { i, .. } => *i as u32,
            Kind::Sphere | Kind::Cone | Kind::Disk | Kind::Cylinder | Kind::SurfaceSphere | Kind::SurfaceCone => 2,
            Kind::Hyperboloid { i } | Kind::Toroid { i, .. } => *i as u32 + 1,
            Kind::Beam | Kind::Point | Kind::LightSphere | Kind::LightCone | Kind::LightPlane(_) | Kind::UvSurface => 1,
        }
    }

    /// The longest path it computes (before `--max-bounces`).
    pub fn max_length(&self) -> u32 {
        match self {
            Kind::LightSphere | Kind::LightCone | Kind::LightPlane(_) | Kind::UvSurface => 1,
            _ => u32::MAX,
        }
    }

    /// How many virtual vertices past the end of the real photon path it uses.
    pub fn virtual_depth(&self) -> u32 {
        match self {
            Kind::Plane { i, .. } => *i as u32,
            Kind::Cylinder => 1,
            Kind::Hyperboloid { i } | Kind::Toroid { i, .. } => *i as u32 - 1,
            Kind::Sphere
            | Kind::Cone
            | Kind::Disk
            | Kind::Beam
            | Kind::Point
            | Kind::LightSphere
            | Kind::LightCone
            | Kind::LightPlane(_)
            | Kind::UvSurface
            | Kind::SurfaceSphere
            | Kind::SurfaceCone => 0,
        }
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

/// How the members of a set are combined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// Balance heuristic with the estimator values as pdf proxies.
    Mis,
    /// Plain average over the members that can produce the path.
    Avg,
}

/// A set of estimators and how they combine.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorSet {
    /// Members, without duplicates.
    pub members: Vec<Kind>,
    /// Per member, the fraction f ∈ (0, 1] of photon paths that build its
    /// primitives (`name@f`; 1 by default): each path builds them with
    /// probability f, independently per member, and weighs them by 1/f; MIS
    /// counts member j's primitives as f_j per path (the balance heuristic
    /// with n_j ∝ f_j). This sets the ratio of primitives between members at
    /// a given total.
    pub fractions: Vec<f32>,
    /// Combination rule.
    pub combine: Combine,
    /// Kernel radius of beams and points.
    pub radius: f32,
}

/// The most members a set holds (MIS keeps which apply to a path in a `u64`).
pub const MAX_MEMBERS: usize = 64;

/// The deepest plane index a set may use (paths store a few more vertices per level).
pub const MAX_PLANE_INDEX: u8 = 8;

impl EstimatorSet {
    /// Parses `a+b+c`. Members are `planes` (= `planes:1,2`), `planes:I,J`
    /// (any order, I ≠ J, both in 1..=8), `3-planes` (= `planes:1,2+planes:1,3+planes:2,3`),
    /// `spheres`, `cones`, `disks`, `cylinders`, `hyperboloids` (= `hyperboloids:2`),
    /// `hyperboloids:I` (I in 2..=7), `toroids` (= `toroids:1,2`), `toroids:I,J`
    /// (any order, I ≠ J, the larger in 2..=7), `light-spheres`, `light-cones`,
    /// `ut-planes`, `vt-planes`, `uv-planes`, `ua-planes`, `ua-planes-cmis`,
    /// `ua-planes-smis`, `uv-surfaces`, `surface-spheres`, `surface-cones`, `beams`, `points`, each optionally followed by
    /// `@f`, the fraction of photon paths that build it (see
    /// [`EstimatorSet::fractions`]). Biased estimators cannot be combined with others.
    pub fn parse(spec: &str, combine: Combine, radius: f32) -> Result<Self, String> {
        let mut members = Vec::new();
        let mut fractions = Vec::new();
        for tok in spec.split('+') {
            let (tok, fraction) = match tok.trim().split_once('@') {
                None => (tok.trim(), 1.0),
                Some((name, f)) => match f.trim().parse::<f32>() {
                    Ok(f) if f > 0.0 && f <= 1.0 => (name.trim(), f),
                    _ => {
                        return Err(format!(
                            "\"{}\": expected NAME@F with a fraction F of photon paths in (0, 1], found \"{f}\"",
                            tok.trim()
                        ));
                    }
                },
            };
            let add: Vec<Kind> = match tok {
                "planes" => alloc::vec![Kind::Plane { i: 2, j: 1 }],
                "3-planes" => alloc::vec![
                    Kind::Plane { i: 2, j: 1 },
                    Kind::Plane { i: 3, j: 1 },
                    Kind::Plane { i: 3, j: 2 }
                ],
                "spheres" => alloc::vec![Kind::Sphere],
                "cones" => alloc::vec![Kind::Cone],
                "disks" => alloc::vec![Kind::Disk],
                "cylinders" => alloc::vec![Kind::Cylinder],
                "hyperboloids" => alloc::vec![Kind::Hyperboloid { i: 2 }],
                "toroids" => alloc::vec![Kind::Toroid { i: 2, j: 1 }],
                "beams" => alloc::vec![Kind::Beam],
                "points" => alloc::vec![Kind::Point],
                "light-spheres" => alloc::vec![Kind::LightSphere],
                "light-cones" => alloc::vec![Kind::LightCone],
                "uv-surfaces" => alloc::vec![Kind::UvSurface],
                "surface-spheres" => alloc::vec![Kind::SurfaceSphere],
                "surface-cones" => alloc::vec![Kind::SurfaceCone],
                _ => {
                    if let Some(p) = LightPlane::ALL.iter().find(|p| p.name() == tok) {
                        alloc::vec![Kind::LightPlane(*p)]
                    } else if let Some(rest) = tok.strip_prefix("hyperboloids:") {
                        alloc::vec![parse_hyperboloid(tok, rest)?]
                    } else if let Some(rest) = tok.strip_prefix("planes:") {
                        alloc::vec![parse_plane(tok, rest)?]
                    } else if let Some(rest) = tok.strip_prefix("toroids:") {
                        alloc::vec![parse_toroid(tok, rest)?]
                    } else {
                        return Err(format!(
                            "unknown estimator \"{tok}\"; expected pt, planes, planes:I,J, 3-planes, spheres, cones, disks, cylinders, hyperboloids, hyperboloids:I, toroids, toroids:I,J, light-spheres, light-cones, ut-planes, vt-planes, uv-planes, ua-planes, ua-planes-cmis, ua-planes-smis, uv-surfaces, surface-spheres, surface-cones, beams, points, or a combination a+b"
                        ));
                    }
                }
            };
            for k in add {
                if !k.compiled() {
                    return Err(format!(
                        "estimator \"{tok}\" is not compiled into this build (psurf-core feature `{}`)",
                        k.feature()
                    ));
                }
                match members.iter().position(|m| *m == k) {
                    None => {
                        members.push(k);
                        fractions.push(fraction);
                    }
                    Some(i) if fractions[i] != fraction => {
                        return Err(format!("\"{spec}\": {} appears with two fractions", k.name()));
                    }
                    Some(_) => {}
                }
            }
        }
        if members.len() > MAX_MEMBERS {
            return Err(format!(
                "\"{spec}\": {} distinct members; a set holds at most {MAX_MEMBERS}",
                members.len()
            ));
        }
        if members.len() > 1 && members.iter().any(|k| !k.unbiased()) {
            return Err(format!(
                "\"{spec}\": beams and points are biased baselines and render alone, not in a combination"
            ));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(format!("--radius: expected a positive number, found {radius}"));
        }
        Ok(EstimatorSet {
            members,
            fractions,
            combine,
            radius,
        })
    }

    /// The display name, e.g. `planes:1,2+planes:1,3` or `ua-planes-cmis@0.3+uv-planes@0.7`.
    pub fn name(&self) -> String {
        self.members
            .iter()
            .zip(&self.fractions)
            .map(|(k, f)| {
                if *f == 1.0 {
                    k.name()
                } else {
                    format!("{}@{f}", k.name())
                }
            })
            .collect::<Vec<_>>()
            .join("+")
    }

    /// Whether photon path `path` (its first vertex) builds member `member`'s
    /// primitives: always at fraction 1, otherwise with probability f from a
    /// hash of the vertex (uniform and independent of the path in
    /// distribution, and deterministic).
    pub fn builds(&self, member: usize, path: &PhotonVertex) -> bool {
        let f = self.fractions[member];
        f >= 1.0 || hash_uniform(path.pos, path.dir, path.t_hat, 0x9e37 + member as u64) < f
    }

    /// The all-medium path lengths the set computes within `class` and `max_bounces`.
    pub fn coverage(&self, class: PathClass, max_bounces: u32) -> LengthSet {
        let class_lengths = match class {
            PathClass::Single => LengthSet::range(1, 1),
            PathClass::Medium | PathClass::All => LengthSet::range(1, max_bounces),
        };
        self.members
            .iter()
            .filter(|k| !k.surface_vertex())
            .fold(LengthSet::EMPTY, |s, k| {
                s.union(LengthSet::range(k.min_length(), k.max_length().min(max_bounces)))
            })
            .intersect(class_lengths)
    }

    /// The lengths of the paths through a surface vertex (light → medium
    /// vertices → surface → merge vertex) the set computes: with a
    /// surface-vertex member, every length from 2 to `max_bounces` in the
    /// `all` class.
    pub fn surface_coverage(&self, class: PathClass, max_bounces: u32) -> LengthSet {
        if class == PathClass::All && self.members.iter().any(Kind::surface_vertex) {
            LengthSet::range(2, max_bounces)
        } else {
            LengthSet::EMPTY
        }
    }

    /// Virtual vertices the photon tracer must keep.
    pub fn virtual_depth(&self) -> u32 {
        self.members.iter().map(Kind::virtual_depth).max().unwrap_or(0)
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

/// A uniform number in [0, 1) from the bits of a photon vertex and a salt.
pub(crate) fn hash_uniform(pos: Vec3, dir: Vec3, t: f32, salt: u64) -> f32 {
    use crate::rng::mix64;
    let bits = |v: Vec3| ((v.x.to_bits() as u64) << 32 | v.y.to_bits() as u64) ^ mix64(v.z.to_bits() as u64);
    let h = mix64(bits(pos) ^ mix64(bits(dir) ^ mix64(((t.to_bits() as u64) << 16) ^ salt)));
    (h >> 40) as f32 * (1.0 / 16_777_216.0)
}

/// `planes:I,J` from the text after the colon.
fn parse_plane(tok: &str, rest: &str) -> Result<Kind, String> {
    let nums: Option<Vec<u8>> = rest.split(',').map(|p| p.trim().parse::<u8>().ok()).collect();
    match nums.as_deref() {
        Some([a, b]) if a != b && (1..=MAX_PLANE_INDEX).contains(a) && (1..=MAX_PLANE_INDEX).contains(b) => {
            Ok(Kind::Plane {
                i: *a.max(b),
                j: *a.min(b),
            })
        }
        _ => Err(format!(
            "\"{tok}\": expected planes:I,J with two different integers in 1..={MAX_PLANE_INDEX}"
        )),
    }
}

/// `hyperboloids:I` from the text after the colon.
fn parse_hyperboloid(tok: &str, rest: &str) -> Result<Kind, String> {
    match rest.trim().parse::<u8>() {
        Ok(i) if (2..MAX_PLANE_INDEX).contains(&i) => Ok(Kind::Hyperboloid { i }),
        _ => Err(format!(
            "\"{tok}\": expected hyperboloids:I with an integer I in 2..={}",
            MAX_PLANE_INDEX - 1
        )),
    }
}

/// `toroids:I,J` from the text after the colon.
fn parse_toroid(tok: &str, rest: &str) -> Result<Kind, String> {
    let nums: Option<Vec<u8>> = rest.split(',').map(|p| p.trim().parse::<u8>().ok()).collect();
    match nums.as_deref() {
        Some([a, b]) if a != b && *a.min(b) >= 1 && *a.max(b) < MAX_PLANE_INDEX => Ok(Kind::Toroid {
            i: *a.max(b),
            j: *a.min(b),
        }),
        _ => Err(format!(
            "\"{tok}\": expected toroids:I,J with two different integers in 1..={}",
            MAX_PLANE_INDEX - 1
        )),
    }
}

/// A photon surface primitive: its bounds, its crossings with a camera
/// segment, and the contribution of each (shadow rays, MIS weight).
pub trait Surface: Copy + Send + Sync {
    /// What a crossing carries from the intersection test to shading.
    type Hit: Copy;
    /// The crossings of one segment: a fixed array of options (two for the
    /// quadrics, four for the quartic toroids).
    type Hits: IntoIterator<Item = Option<Self::Hit>>;
    /// Bounding box (within the medium).
    fn bounds(&self) -> Aabb;
    /// The crossings of the segment's open interval.
    fn hits(&self, seg: &Segment) -> Self::Hits;
    /// The radiance one crossing adds; `rays` counts shadow rays.
    fn shade<G: SceneGeometry + ?Sized>(
        &self,
        ctx: &EvalContext<'_, G>,
        seg: &Segment,
        hit: Self::Hit,
        rays: &mut u64,
    ) -> Rgb;
    /// The radiance all crossings add.
    #[inline]
    fn eval<G: SceneGeometry + ?Sized>(&self, ctx: &EvalContext<'_, G>, seg: &Segment, rays: &mut u64) -> Rgb {
        let mut l = Rgb::ZERO;
        for h in self.hits(seg).into_iter().flatten() {
            l += self.shade(ctx, seg, h, rays);
        }
        l
    }
}

/// `Surface` for the kernel-radius baselines (beams, points): one crossing
/// (`crossing`), shaded by `shade_in` with the medium alone, bounded by the
/// inherent `bounds`.
#[cfg(any(feature = "beams", feature = "points"))]
macro_rules! kernel_surface {
    ($prim:ty, $hit:ty) => {
        impl $crate::estimator::Surface for $prim {
            type Hit = $hit;
            type Hits = [Option<$hit>; 1];

            fn bounds(&self) -> $crate::geometry::Aabb {
                <$prim>::bounds(self)
            }

            #[inline]
            fn hits(&self, seg: &$crate::estimator::Segment) -> [Option<$hit>; 1] {
                [self.crossing(seg)]
            }

            #[inline]
            fn shade<G: $crate::scene::SceneGeometry + ?Sized>(
                &self,
                ctx: &$crate::estimator::EvalContext<'_, G>,
                seg: &$crate::estimator::Segment,
                h: $hit,
                _: &mut u64,
            ) -> $crate::Rgb {
                self.shade_in(ctx.medium, seg, h)
            }
        }
    };
}
#[cfg(any(feature = "beams", feature = "points"))]
pub(crate) use kernel_surface;

/// NaN-coded roots (as the intersection kernels return them) as options.
#[inline]
pub(crate) fn roots(r: [f32; 2]) -> [Option<f32>; 2] {
    r.map(|s| (!s.is_nan()).then_some(s))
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

/// The primitives of one photon pass, by type.
#[derive(Clone, Debug, Default)]
pub struct Primitives {
    /// (t_i, t_j)-planes.
    #[cfg(feature = "planes")]
    pub planes: Vec<plane::PlanePrim>,
    /// Beams.
    #[cfg(feature = "beams")]
    pub beams: Vec<beam::BeamPrim>,
    /// Points.
    #[cfg(feature = "points")]
    pub points: Vec<point::PointPrim>,
    /// Spheres.
    #[cfg(feature = "spheres")]
    pub spheres: Vec<sphere::SpherePrim>,
    /// Cones.
    #[cfg(feature = "cones")]
    pub cones: Vec<cone::ConePrim>,
    /// Disks.
    #[cfg(feature = "disks")]
    pub disks: Vec<disk::DiskPrim>,
    /// Cylinders.
    #[cfg(feature = "cylinders")]
    pub cylinders: Vec<cylinder::CylinderPrim>,
    /// Hyperboloids.
    #[cfg(feature = "hyperboloids")]
    pub hyperboloids: Vec<hyperboloid::HyperboloidPrim>,
    /// Toroids.
    #[cfg(feature = "toroids")]
    pub toroids: Vec<toroid::ToroidPrim>,
    /// Spheres at lights.
    #[cfg(feature = "light-spheres")]
    pub light_spheres: Vec<light_sphere::LightSpherePrim>,
    /// Cones at lights.
    #[cfg(feature = "light-cones")]
    pub light_cones: Vec<light_cone::LightConePrim>,
    /// Planes at quad lights.
    #[cfg(feature = "light-planes")]
    pub light_planes: Vec<light_plane::LightPlanePrim>,
    /// Moved sphere lights.
    #[cfg(feature = "uv-surfaces")]
    pub uv_surfaces: Vec<uv_surface::UvSurfacePrim>,
    /// Moved triangles of mesh lights.
    #[cfg(feature = "uv-surfaces")]
    pub uv_triangles: Vec<uv_surface::UvTrianglePrim>,
}

impl Primitives {
    /// Total count.
    pub fn len(&self) -> usize {
        let mut n = 0;
        #[cfg(feature = "planes")]
        {
            n += self.planes.len();
        }
        #[cfg(feature = "beams")]
        {
            n += self.beams.len();
        }
        #[cfg(feature = "points")]
        {
            n += self.points.len();
        }
        #[cfg(feature = "spheres")]
        {
            n += self.spheres.len();
        }
        #[cfg(feature = "cones")]
        {
            n += self.cones.len();
        }
        #[cfg(feature = "disks")]
        {
            n += self.disks.len();
        }
        #[cfg(feature = "cylinders")]
        {
            n += self.cylinders.len();
        }
        #[cfg(feature = "hyperboloids")]
        {
            n += self.hyperboloids.len();
        }
        #[cfg(feature = "toroids")]
        {
            n += self.toroids.len();
        }
        #[cfg(feature = "light-spheres")]
        {
            n += self.light_spheres.len();
        }
        #[cfg(feature = "light-cones")]
        {
            n += self.light_cones.len();
        }
        #[cfg(feature = "light-planes")]
        {
            n += self.light_planes.len();
        }
        #[cfg(feature = "uv-surfaces")]
        {
            n += self.uv_surfaces.len() + self.uv_triangles.len();
        }
        n
    }

    /// Bytes of the primitive vectors (their lengths, not capacities).
    pub fn bytes(&self) -> usize {
        let mut n = 0;
        #[cfg(feature = "planes")]
        {
            n += self.planes.len() * core::mem::size_of::<plane::PlanePrim>();
        }
        #[cfg(feature = "beams")]
        {
            n += self.beams.len() * core::mem::size_of::<beam::BeamPrim>();
        }
        #[cfg(feature = "points")]
        {
            n += self.points.len() * core::mem::size_of::<point::PointPrim>();
        }
        #[cfg(feature = "spheres")]
        {
            n += self.spheres.len() * core::mem::size_of::<sphere::SpherePrim>();
        }
        #[cfg(feature = "cones")]
        {
            n += self.cones.len() * core::mem::size_of::<cone::ConePrim>();
        }
        #[cfg(feature = "disks")]
        {
            n += self.disks.len() * core::mem::size_of::<disk::DiskPrim>();
        }
        #[cfg(feature = "cylinders")]
        {
            n += self.cylinders.len() * core::mem::size_of::<cylinder::CylinderPrim>();
        }
        #[cfg(feature = "hyperboloids")]
        {
            n += self.hyperboloids.len() * core::mem::size_of::<hyperboloid::HyperboloidPrim>();
        }
        #[cfg(feature = "toroids")]
        {
            n += self.toroids.len() * core::mem::size_of::<toroid::ToroidPrim>();
        }
        #[cfg(feature = "light-spheres")]
        {
            n += self.light_spheres.len() * core::mem::size_of::<light_sphere::LightSpherePrim>();
        }
        #[cfg(feature = "light-cones")]
        {
            n += self.light_cones.len() * core::mem::size_of::<light_cone::LightConePrim>();
        }
        #[cfg(feature = "light-planes")]
        {
            n += self.light_planes.len() * core::mem::size_of::<light_plane::LightPlanePrim>();
        }
        #[cfg(feature = "uv-surfaces")]
        {
            n += self.uv_surfaces.len() * core::mem::size_of::<uv_surface::UvSurfacePrim>();
            n += self.uv_triangles.len() * core::mem::size_of::<uv_surface::UvTrianglePrim>();
        }
        n
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Builds every primitive of `set` from the photon paths, for merge lengths in `coverage`.
/// Weights are divided by the number of traced paths.
pub fn build_primitives(
    set: &EstimatorSet,
    paths: &PhotonPaths,
    lights: &[crate::light::Light],
    medium: &Medium,
    coverage: LengthSet,
) -> Primitives {
    let mut prims = Primitives::default();
    let inv_n = 1.0 / paths.traced.max(1) as f32;
    // What member `member` builds from stored path `p`, if the path builds it.
    let build = |p: usize, member: usize| {
        let path = paths.path(p);
        (!path.is_empty() && set.builds(member, &path[0])).then(|| Build {
            path,
            base: paths.starts[p] as usize,
            member: member as u8,
            medium,
            coverage,
            inv_n: inv_n / set.fractions[member],
            lights,
        })
    };
    #[cfg(any(feature = "light-spheres", feature = "light-cones"))]
    for bounce in &paths.bounces {
        for (member, kind) in set.members.iter().enumerate() {
            let Some(b) = build(bounce.path as usize, member).filter(|_| kind.surface_vertex()) else {
                continue;
            };
            match *kind {
                #[cfg(feature = "light-spheres")]
                Kind::SurfaceSphere => light_sphere::build_surface(&b, bounce, &mut prims.light_spheres),
                #[cfg(feature = "light-cones")]
                Kind::SurfaceCone => light_cone::build_surface(&b, bounce, &mut prims.light_cones),
                #[allow(unreachable_patterns)]
                _ => {}
            }
        }
    }
    for p in 0..paths.len() {
        for (member, kind) in set.members.iter().enumerate() {
            let Some(b) = build(p, member) else {
                continue;
            };
            match *kind {
                #[cfg(feature = "planes")]
                Kind::Plane { i, j } => plane::build(&b, i as usize, j as usize, &mut prims.planes),
                #[cfg(feature = "spheres")]
                Kind::Sphere => sphere::build(&b, &mut prims.spheres),
                #[cfg(feature = "cones")]
                Kind::Cone => cone::build(&b, &mut prims.cones),
                #[cfg(feature = "disks")]
                Kind::Disk => disk::build(&b, &mut prims.disks),
                #[cfg(feature = "cylinders")]
                Kind::Cylinder => cylinder::build(&b, &mut prims.cylinders),
                #[cfg(feature = "hyperboloids")]
                Kind::Hyperboloid { i } => hyperboloid::build(&b, i as usize, &mut prims.hyperboloids),
                #[cfg(feature = "toroids")]
                Kind::Toroid { i, j } => toroid::build(&b, i as usize, j as usize, &mut prims.toroids),
                #[cfg(feature = "beams")]
                Kind::Beam => beam::build(&b, set.radius, &mut prims.beams),
                #[cfg(feature = "points")]
                Kind::Point => point::build(&b, set.radius, &mut prims.points),
                #[cfg(feature = "light-spheres")]
                Kind::LightSphere => light_sphere::build(&b, &mut prims.light_spheres),
                #[cfg(feature = "light-cones")]
                Kind::LightCone => light_cone::build(&b, &mut prims.light_cones),
                #[cfg(feature = "light-planes")]
                Kind::LightPlane(p) => light_plane::build(&b, p, &mut prims.light_planes),
                #[cfg(feature = "uv-surfaces")]
                Kind::UvSurface => uv_surface::build(&b, &mut prims.uv_surfaces, &mut prims.uv_triangles),
                // Members whose family is compiled out are refused by
                // `EstimatorSet::parse`.
                #[allow(unreachable_patterns)]
                _ => {}
            }
        }
    }
    prims
}

/// What evaluating a primitive on a camera segment needs.
pub struct EvalContext<'a, G: SceneGeometry + ?Sized> {
    /// The estimator set.
    pub set: &'a EstimatorSet,
    /// The medium.
    pub medium: &'a Medium,
    /// All photon vertices (primitives refer to them by index).
    pub vertices: &'a [PhotonVertex],
    /// Scene geometry, for shadow rays of moved photon segments.
    pub geometry: &'a G,
}

/// A camera-ray segment in the medium: `ray.o + s ray.d`, `s ∈ (s_min, s_max)`;
/// the medium starts at `s_enter` along the ray (for transmittance).
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    /// The camera ray (unit direction).
    pub ray: Ray,
    /// Start of the medium interval.
    pub s_min: f32,
    /// End of the medium interval (at most the first surface).
    pub s_max: f32,
    /// Where the medium starts along the ray.
    pub s_enter: f32,
}

impl Segment {
    /// Whether the ray's origin or direction or the interval's ends hold a
    /// NaN (such a segment crosses nothing; the traversals skip it).
    #[inline]
    pub fn has_nan(&self) -> bool {
        self.ray.o.is_nan() || self.ray.d.is_nan() || self.s_min.is_nan() || self.s_max.is_nan()
    }

    /// The part of the camera ray `[0, t_surf)` that lies in the medium, or
    /// `None` if it misses the medium.
    #[inline]
    pub fn in_medium(medium: &Medium, ray: Ray, t_surf: f32) -> Option<Segment> {
        medium.interval(&ray, t_surf).map(|(s_min, s_max)| Segment {
            ray,
            s_min,
            s_max,
            s_enter: s_min,
        })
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
    #[cfg(feature = "planes")]
    for p in &prims.planes {
        if let Some(hit) = plane::intersect(&p.hot(), &seg.ray, seg.s_min, seg.s_max) {
            l += plane::shade(ctx, p, hit, seg, rays);
        }
    }
    #[cfg(feature = "beams")]
    for b in &prims.beams {
        l += b.eval(ctx.medium, seg);
    }
    #[cfg(feature = "points")]
    for p in &prims.points {
        l += p.eval(ctx.medium, seg);
    }
    #[cfg(feature = "spheres")]
    {
        l += eval_each(ctx, &prims.spheres, seg, rays);
    }
    #[cfg(feature = "cones")]
    {
        l += eval_each(ctx, &prims.cones, seg, rays);
    }
    #[cfg(feature = "disks")]
    {
        l += eval_each(ctx, &prims.disks, seg, rays);
    }
    #[cfg(feature = "cylinders")]
    {
        l += eval_each(ctx, &prims.cylinders, seg, rays);
    }
    #[cfg(feature = "hyperboloids")]
    {
        l += eval_each(ctx, &prims.hyperboloids, seg, rays);
    }
    #[cfg(feature = "toroids")]
    {
        l += eval_each(ctx, &prims.toroids, seg, rays);
    }
    #[cfg(feature = "light-spheres")]
    {
        l += eval_each(ctx, &prims.light_spheres, seg, rays);
    }
    #[cfg(feature = "light-cones")]
    {
        l += eval_each(ctx, &prims.light_cones, seg, rays);
    }
    #[cfg(feature = "light-planes")]
    {
        l += eval_each(ctx, &prims.light_planes, seg, rays);
    }
    #[cfg(feature = "uv-surfaces")]
    {
        l += eval_each(ctx, &prims.uv_surfaces, seg, rays);
        l += eval_each(ctx, &prims.uv_triangles, seg, rays);
    }
    let _ = (ctx, seg, &rays);
    l
}

fn eval_each<G: SceneGeometry + ?Sized, P: Surface>(
    ctx: &EvalContext<'_, G>,
    prims: &[P],
    seg: &Segment,
    rays: &mut u64,
) -> Rgb {
    let mut l = Rgb::ZERO;
    for p in prims {
        l += p.eval(ctx, seg, rays);
    }
    l
}

impl<G: SceneGeometry + ?Sized> EvalContext<'_, G> {
    /// Camera-segment transmittance from the medium entry to `s`.
    #[inline]
    pub fn camera_transmittance(&self, seg: &Segment, s: f32) -> Rgb {
        // `mis::camera_transmittance_lanes`' formula (NaN or negative: no
        // medium length) with the scalar exp: only the planes call it, lane
        // by lane in both paths, so no lane form has to match it bit for bit.
        self.medium.transmittance_along(crate::lanes::max(s - seg.s_enter, 0.0))
    }

    /// Whether the open segment from `p` along unit `dir` of length `len` is unoccluded.
    #[inline]
    pub fn visible(&self, p: Vec3, dir: Vec3, len: f32, rays: &mut u64) -> bool {
        *rays += 1;
        !self.geometry.occluded(&Ray::new(p, dir), len)
    }

    /// Whether a moved photon chain is a real path: `start` lies in the
    /// medium; from it, each segment (unit direction, length) of `segs` ends
    /// in the medium and is unoccluded; and the last segment, of unit
    /// direction `w1` and length `len1`, reaches the merge vertex `y0`
    /// unoccluded (traced back from `y0`, which is exact at the hit point).
    #[inline]
    pub fn reconnect(
        &self,
        start: Vec3,
        segs: impl Iterator<Item = (Vec3, f32)>,
        y0: Vec3,
        w1: Vec3,
        len1: f32,
        rays: &mut u64,
    ) -> bool {
        if !self.medium.contains(start) {
            return false;
        }
        let mut x = start;
        for (w, len) in segs {
            let next = x + w * len;
            if !self.medium.contains(next) || !self.visible(x, w, len, rays) {
                return false;
            }
            x = next;
        }
        self.visible(y0, -w1, len1, rays)
    }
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
            assert!(e.contains("fraction F of photon paths in (0, 1]"), "{bad}: {e}");
        }
        let e = EstimatorSet::parse("planes@0.5+planes:1,2@0.4", Combine::Mis, 0.1).unwrap_err();
        assert!(e.contains("two fractions"), "{e}");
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
        assert!(e.contains("65 distinct members; a set holds at most 64"), "{e}");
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
                    assert!(e.contains("not compiled into this build"), "{name}: {e}");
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
