//! An estimator set: its members, their fractions of photon paths, how
//! they combine, and the path lengths it computes.

use super::registry::{EstimatorError, Kind, members_of};
use crate::Vec3;
use crate::photon::PhotonVertex;
use crate::pt::{LengthSet, PathClass};
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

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
    pub fn parse(spec: &str, combine: Combine, radius: f32) -> Result<Self, EstimatorError> {
        let mut members = Vec::new();
        let mut fractions = Vec::new();
        for tok in spec.split('+') {
            let (tok, fraction) = match tok.trim().split_once('@') {
                None => (tok.trim(), 1.0),
                Some((name, f)) => match f.trim().parse::<f32>() {
                    Ok(f) if f > 0.0 && f <= 1.0 => (name.trim(), f),
                    _ => {
                        return Err(EstimatorError::BadFraction {
                            token: tok.trim().into(),
                            found: f.into(),
                        });
                    }
                },
            };
            let add = members_of(tok)?;
            for k in add {
                if !k.compiled() {
                    return Err(EstimatorError::NotCompiled {
                        name: tok.into(),
                        feature: k.feature(),
                    });
                }
                match members.iter().position(|m| *m == k) {
                    None => {
                        members.push(k);
                        fractions.push(fraction);
                    }
                    Some(i) if fractions[i] != fraction => {
                        return Err(EstimatorError::TwoFractions {
                            spec: spec.into(),
                            member: k.name(),
                        });
                    }
                    Some(_) => {}
                }
            }
        }
        if members.len() > MAX_MEMBERS {
            return Err(EstimatorError::TooManyMembers {
                spec: spec.into(),
                count: members.len(),
            });
        }
        if members.len() > 1 && members.iter().any(|k| !k.unbiased()) {
            return Err(EstimatorError::BiasedInCombination { spec: spec.into() });
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(EstimatorError::BadRadius { radius });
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

/// A uniform number in [0, 1) from the bits of a photon vertex and a salt.
pub(crate) fn hash_uniform(pos: Vec3, dir: Vec3, t: f32, salt: u64) -> f32 {
    use crate::rng::mix64;
    let bits = |v: Vec3| ((v.x.to_bits() as u64) << 32 | v.y.to_bits() as u64) ^ mix64(v.z.to_bits() as u64);
    let h = mix64(bits(pos) ^ mix64(bits(dir) ^ mix64(((t.to_bits() as u64) << 16) ^ salt)));
    (h >> 40) as f32 * (1.0 / 16_777_216.0)
}
