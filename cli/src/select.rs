//! Which estimators apply to a scene and path class, and the set that
//! `--estimator auto` picks.
//!
//! Every photon estimator needs a scattering medium. The medium-vertex ones
//! need paths with enough all-medium vertices; `light-spheres` and
//! `light-cones` compute single scattering from point, spot, quad and sphere
//! lights wholly inside the medium, and the light planes (`ut-planes`,
//! `vt-planes`, `uv-planes`, the rotated `ua-planes*`) from quad lights
//! wholly inside it, `uv-surfaces` from sphere and mesh lights wholly inside
//! it, and `surface-spheres` and `surface-cones` the paths through a photon's
//! first diffuse bounce, in the `all` class. The
//! biased baselines (beams, points) apply but are never picked. `auto` is
//! the MIS combination of `light-spheres` and `light-cones` (each covers the
//! other's singular configurations), where such a light is inside the
//! medium and single scattering is in the class, and the
//! (t_i, t_j)-planes that compute some path of the class: on `fog-room` (the
//! Table 1 analogue in docs/performance.md) `3-planes` has the lowest relMSE at equal
//! time of the unbiased sets, with `planes:1,2` alone as close as the
//! reference allows, and it covers the planes' own singular configurations by
//! MIS, except at two vertices, where only the (t_1, t_2)-planes apply:
//! there `spheres` join as their MIS partner (measured on fog-room, `medium`,
//! 20 s: the share of the relMSE in the top 0.1% of pixels falls from 13%
//! to 2%, and the relMSE from 7.2e-5 to 6.8e-5). Without a scattering
//! medium, or when nothing applies, `auto` is the path tracer and no photon
//! pass runs. Under a budget of 20 s or more, `auto` measures its
//! candidates instead ([`auto_candidates`], `crate::budget`).

use psurf_core::Vec3;
use psurf_core::estimator::light_vertex;
use psurf_core::estimator::{Combine, EstimatorError, EstimatorSet, Kind};
use psurf_core::light::Light;
use psurf_core::pt::PathClass;
use psurf_core::scene::Scene;

/// What `psurf estimators` lists besides psurf-core's names
/// ([`psurf_core::estimator::NAMES`]): members of the parameterised
/// families and combinations.
const EXAMPLES: [(&str, &str); 7] = [
    ("planes:1,3", "(t_1, t_3)-planes"),
    ("planes:2,3", "(t_2, t_3)-planes"),
    ("toroids:1,3", "photon toroids (phi_3, phi_1)"),
    ("ut-planes+vt-planes+uv-planes", "the three quad-light planes, MIS"),
    ("surface-spheres+surface-cones", "both, MIS"),
    ("3-planes+cones+cylinders", "the paper's Table 1 set, MIS"),
    (
        "light-spheres+light-cones",
        "both, MIS: each covers the other's singular cases",
    ),
];

/// Every estimator `psurf estimators` lists, in order, with a description:
/// each of psurf-core's names, then members of the parameterised families and combinations.
pub fn catalogue() -> Vec<(&'static str, &'static str)> {
    psurf_core::estimator::NAMES
        .iter()
        .map(|n| (n.name, n.help))
        .chain(EXAMPLES)
        .collect()
}

/// The long help of `--estimator`: every name and pattern with its line.
pub fn estimator_help() -> String {
    use psurf_core::estimator::{NAMES, PATTERNS};
    let mut out = String::from(
        "Estimator: auto (measured under --time of 20 s or more, else a pick measured earlier or the rules of \
         `psurf estimators`), pt (the reference path tracer), or one of the names below, or a combination a+b+c of \
         them (their MIS; e.g. cones+cylinders, ua-planes-cmis+uv-planes), each optionally NAME@F: the fraction F \
         of photon paths that build it.\n",
    );
    for n in NAMES {
        out += &format!("\n  {:<16} {}", n.name, n.help);
    }
    for p in PATTERNS {
        out += &format!("\n  {:<16} {}", p.usage, p.help);
    }
    out
}

/// The planes `auto` combines.
const AUTO_MEMBERS: [&str; 3] = ["planes:1,2", "planes:1,3", "planes:2,3"];

/// Why an estimator does not apply to a scene and path class.
#[derive(Clone, Debug, PartialEq)]
pub enum NotApplicable {
    /// The scene has no medium.
    NoMedium,
    /// The medium does not scatter.
    NotScattering,
    /// The estimator string does not parse.
    Estimator(EstimatorError),
    /// A quad-light plane without a quad light inside the medium.
    NoQuadLight,
    /// A uv-surface without a sphere or mesh light inside the medium.
    NoSphereOrMeshLight,
    /// A light sphere or cone without a light inside the medium.
    NoLightInside,
    /// Surface-vertex estimators with `--max-bounces` below 2.
    SurfaceBelowTwoBounces,
    /// Surface-vertex estimators outside the `all` class.
    SurfaceOutsideAll,
    /// Every member's paths are longer than the class allows.
    TooShort {
        /// The fewest scattering vertices a member computes.
        shortest: u32,
        /// The path class.
        class: PathClass,
        /// The bounce limit.
        max_bounces: u32,
    },
}

impl core::fmt::Display for NotApplicable {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            NotApplicable::NoMedium => write!(f, "the scene has no medium"),
            NotApplicable::NotScattering => write!(f, "the medium does not scatter (sigma_s = 0)"),
            NotApplicable::Estimator(e) => write!(f, "{e}"),
            NotApplicable::NoQuadLight => write!(f, "needs a quad light wholly inside the medium"),
            NotApplicable::NoSphereOrMeshLight => write!(f, "needs a sphere or mesh light wholly inside the medium"),
            NotApplicable::NoLightInside => write!(f, "needs a light wholly inside the medium"),
            NotApplicable::SurfaceBelowTwoBounces => write!(
                f,
                "computes paths through a surface and a medium vertex; --max-bounces is below 2"
            ),
            NotApplicable::SurfaceOutsideAll => {
                write!(f, "computes paths through a surface vertex: only in the `all` class")
            }
            NotApplicable::TooShort {
                shortest,
                class: PathClass::Single,
                ..
            } => write!(
                f,
                "computes paths of at least {shortest} scattering vertices; single scattering has one"
            ),
            NotApplicable::TooShort {
                shortest, max_bounces, ..
            } => write!(
                f,
                "computes paths of at least {shortest} scattering vertices; --max-bounces is {max_bounces}"
            ),
        }
    }
}

impl std::error::Error for NotApplicable {}

impl From<EstimatorError> for NotApplicable {
    fn from(e: EstimatorError) -> Self {
        NotApplicable::Estimator(e)
    }
}

/// Why no photon estimator applies to the scene at all, if so.
fn no_medium(scene: &Scene) -> Option<NotApplicable> {
    match &scene.medium {
        None => Some(NotApplicable::NoMedium),
        Some(m) if m.sigma_s.max_element() <= 0.0 => Some(NotApplicable::NotScattering),
        Some(_) => None,
    }
}

/// Whether estimator `spec` applies to `scene` for `class` and
/// `max_bounces`: `Ok(())`, or why not.
pub fn applies(scene: &Scene, spec: &str, class: PathClass, max_bounces: u32) -> Result<(), NotApplicable> {
    if let Some(why) = no_medium(scene) {
        return Err(why);
    }
    let set = EstimatorSet::parse(spec, Combine::Mis, 1.0)?;
    // Whether some light wholly inside the medium has an emitter that `want` accepts.
    let has = |want: fn(&light_vertex::Emitter) -> bool| {
        scene.medium.as_ref().is_some_and(|m| {
            scene.lights.iter().any(|l| {
                let shapes = match l {
                    Light::Area(a) => a.shapes.len() as u32,
                    _ => 1,
                };
                light_vertex::inside(l, m)
                    && (0..shapes).any(|i| light_vertex::Emitter::at(l, Vec3::ZERO, i).is_some_and(|e| want(&e)))
            })
        })
    };
    if set.members.iter().any(|k| matches!(k, Kind::LightPlane { .. })) && !has(|e| e.quad().is_some()) {
        return Err(NotApplicable::NoQuadLight);
    }
    if set.members.contains(&Kind::UvSurface)
        && !has(|e| {
            matches!(
                e,
                light_vertex::Emitter::Sphere { .. } | light_vertex::Emitter::Triangle { .. }
            )
        })
    {
        return Err(NotApplicable::NoSphereOrMeshLight);
    }
    if set
        .members
        .iter()
        .any(|k| matches!(k, Kind::LightSphere | Kind::LightCone))
    {
        let has = scene
            .medium
            .as_ref()
            .is_some_and(|m| scene.lights.iter().any(|l| light_vertex::inside(l, m)));
        if !has {
            return Err(NotApplicable::NoLightInside);
        }
    }
    if set.members.iter().all(Kind::surface_vertex) {
        return if set.surface_coverage(class, max_bounces).is_empty() {
            Err(match class {
                PathClass::All => NotApplicable::SurfaceBelowTwoBounces,
                _ => NotApplicable::SurfaceOutsideAll,
            })
        } else {
            Ok(())
        };
    }
    if set.coverage(class, max_bounces).is_empty() {
        let shortest = set.members.iter().map(|k| k.min_length()).min().unwrap_or(1);
        return Err(NotApplicable::TooShort {
            shortest,
            class,
            max_bounces,
        });
    }
    Ok(())
}

/// The estimator set `--estimator auto` picks, as an `--estimator` string;
/// `None`: the path tracer (no photon estimator applies).
pub fn auto_estimators(scene: &Scene, class: PathClass, max_bounces: u32) -> Option<String> {
    let planes: Vec<&str> = AUTO_MEMBERS
        .iter()
        .copied()
        .filter(|m| applies(scene, m, class, max_bounces).is_ok())
        .collect();
    let mut members = Vec::new();
    if applies(scene, "light-spheres", class, max_bounces).is_ok() {
        members.push("light-spheres+light-cones".to_owned());
    }
    match planes.len() {
        0 => {}
        3 => members.push("3-planes".to_owned()),
        _ => members.push(planes.join("+")),
    }
    // Paths of two vertices have only the (t_1, t_2)-planes among the
    // planes, and no MIS partner for the configurations where a camera ray
    // lies in a photon's plane (the contribution diverges as 1 / sin of the
    // angle: infinite variance, the streaks of one photon path). Photon
    // spheres, the cheapest surface of that length, cover them.
    if planes.contains(&"planes:1,2") && applies(scene, "spheres", class, max_bounces).is_ok() {
        members.push("spheres".to_owned());
    }
    // In `all`, the paths through a photon's first diffuse bounce: beside
    // the planes they take a part of the complement's variance (fog-room,
    // 20 s, three seeds: 0.63-0.65x the path tracer's relMSE, against
    // 0.69-0.77x for the planes alone; docs/budget.md).
    if !members.is_empty() && applies(scene, "surface-spheres+surface-cones", class, max_bounces).is_ok() {
        members.push("surface-spheres+surface-cones".to_owned());
    }
    if members.is_empty() {
        None
    } else {
        Some(members.join("+"))
    }
}

/// The candidates a measured `auto` runs pilots of, as `--estimator`
/// strings: the path tracer; the rule-based pick; the light-vertex
/// estimators and the quad-light planes where single scattering is in the
/// class; the plane sets, each with `spheres`; the spinning set
/// `cones+cylinders`; the surface-vertex estimators in `all`, alone and
/// beside the planes. Only those that apply, each once.
pub fn auto_candidates(scene: &Scene, class: PathClass, max_bounces: u32) -> Vec<String> {
    let mut out = vec!["pt".to_owned()];
    if let Some(rule) = auto_estimators(scene, class, max_bounces) {
        out.push(rule);
    }
    // The plane sets always with `spheres`: at two vertices the planes alone
    // have no MIS partner, and a pilot of a few passes cannot see the streaks
    // that makes (fog-room `all`, seed 1: `planes:1,2+surface-spheres+
    // surface-cones` picked, 1.32x the path tracer's relMSE, 49% of it in the
    // top 0.1% of pixels).
    for spec in [
        "light-spheres+light-cones",
        "ut-planes",
        "planes:1,2+spheres",
        "3-planes+spheres",
        "cones+cylinders",
        "surface-spheres+surface-cones",
        "planes:1,2+spheres+surface-spheres+surface-cones",
        "3-planes+spheres+surface-spheres+surface-cones",
    ] {
        // (Outside `all` the surface-vertex members compute nothing: such a
        // set would be its plane set again.)
        let has_surface_members =
            EstimatorSet::parse(spec, Combine::Mis, 1.0).is_ok_and(|set| set.members.iter().any(Kind::surface_vertex));
        if (class == PathClass::All || !has_surface_members)
            && applies(scene, spec, class, max_bounces).is_ok()
            && !out.iter().any(|o| o == spec)
        {
            out.push(spec.to_owned());
        }
    }
    out
}

/// How much a round of [`fraction_variants`] scales a family's fractions by.
pub const FRACTION_STEP: f32 = 0.5;

/// The variants of `spec` that a measured `auto` tries after picking it:
/// for each estimator family in the set (the (t_i, t_j)-planes are one
/// family, the hyperboloids and the toroids one each, every other kind its
/// own), the set with that family's members at [`FRACTION_STEP`] times
/// their fraction, so that they build primitives on fewer photon paths and
/// the others on relatively more. None for a set of one family (scaling
/// every fraction alike is what the split's photon count already chooses),
/// nor for the path tracer. Fractions below 1/64 are not tried.
pub fn fraction_variants(spec: &str) -> Vec<String> {
    let Ok(set) = EstimatorSet::parse(spec, Combine::Mis, 1.0) else {
        return Vec::new();
    };
    let family = |k: &Kind| core::mem::discriminant(k);
    let mut families = Vec::new();
    for k in &set.members {
        if !families.contains(&family(k)) {
            families.push(family(k));
        }
    }
    if families.len() < 2 {
        return Vec::new();
    }
    families
        .iter()
        .filter_map(|f| {
            let mut v = set.clone();
            for (k, frac) in v.members.iter().zip(v.fractions.iter_mut()) {
                if family(k) == *f {
                    *frac *= FRACTION_STEP;
                    if *frac < 1.0 / 64.0 {
                        return None;
                    }
                }
            }
            Some(v.name())
        })
        .collect()
}

/// The table `psurf estimators` prints.
pub fn estimators_table(scene: &Scene, class: PathClass, max_bounces: u32) -> String {
    let auto = auto_estimators(scene, class, max_bounces);
    let mut out = format!(
        "estimators for `{}` paths, at most {max_bounces} scattering vertices\n",
        class.name()
    );
    out += &format!("{:<30} {:<8} {}\n", "estimator", "applies", "notes");
    out += &format!(
        "{:<30} {:<8} {}\n",
        "pt", "yes", "volumetric path tracing, the reference; every path class"
    );
    let auto_has = |m: &str| auto.as_deref().is_some_and(|a| a.split('+').any(|x| x == m));
    for (spec, about) in catalogue() {
        let applies = applies(scene, spec, class, max_bounces);
        // (`planes` is `planes:1,2`, one of auto's planes.)
        let in_auto = (AUTO_MEMBERS.contains(&spec)
            || spec == "planes"
            || spec == "light-spheres"
            || spec == "light-cones"
            || (spec == "spheres" && auto_has("spheres"))
            || (spec.starts_with("surface-") && auto_has(spec)))
            && applies.is_ok();
        let (yes, note) = match applies {
            Ok(()) if in_auto => ("yes", format!("{about}; in auto")),
            Ok(()) => ("yes", about.to_owned()),
            Err(why) => ("no", why.to_string()),
        };
        out += &format!("{spec:<30} {yes:<8} {note}\n");
    }
    out += &format!(
        "auto = {}\n",
        match &auto {
            Some(s) => format!("{s} (MIS)"),
            None => "pt (no photon estimator applies; no photon pass)".to_owned(),
        }
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each family of a set at half its fraction, one variant per family;
    /// none for one family, the path tracer or a name that does not parse;
    /// none below a fraction of 1/64.
    #[test]
    fn fraction_variants_halve_one_family_each() {
        assert_eq!(
            fraction_variants("3-planes+spheres"),
            [
                "planes:1,2@0.5+planes:1,3@0.5+planes:2,3@0.5+spheres",
                "planes:1,2+planes:1,3+planes:2,3+spheres@0.5"
            ]
        );
        assert_eq!(
            fraction_variants("light-spheres+light-cones@0.5"),
            ["light-spheres@0.5+light-cones@0.5", "light-spheres+light-cones@0.25"]
        );
        // One family: nothing to trade; and the path tracer, and bad names.
        assert!(fraction_variants("3-planes").is_empty());
        assert!(fraction_variants("pt").is_empty());
        assert!(fraction_variants("nonsense+spheres").is_empty());
        // Each variant parses back to the same members.
        for v in fraction_variants("light-spheres+light-cones+3-planes+spheres") {
            let set = EstimatorSet::parse(&v, Combine::Mis, 1.0).unwrap();
            assert_eq!(set.members.len(), 6, "{v}");
        }
        assert_eq!(
            fraction_variants("ut-planes+spheres@0.02"),
            ["ut-planes@0.5+spheres@0.02"]
        );
    }

    /// The measured `auto`'s candidates on fog-room: the surface-vertex
    /// members only in `all` (elsewhere they would repeat a plane set), and
    /// each candidate once.
    #[test]
    fn candidates_have_surface_members_only_in_all() {
        let loaded = crate::scene_file::load("builtin:fog-room").unwrap();
        for class in [PathClass::Single, PathClass::Medium, PathClass::All] {
            let c = auto_candidates(&loaded.scene, class, 8);
            let surface = c.iter().filter(|s| s.contains("surface-")).count();
            assert_eq!(surface > 0, class == PathClass::All, "{class:?}: {c:?}");
            for (i, s) in c.iter().enumerate() {
                assert!(!c[i + 1..].contains(s), "{class:?}: {s} twice in {c:?}");
            }
            assert_eq!(c[0], "pt");
        }
    }
}
