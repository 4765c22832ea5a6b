//! The reference volumetric path tracer.
//!
//! Unidirectional path tracing with free-flight distance sampling (throughput-
//! weighted channel choice with the mixture pdf, so chromatic media stay
//! unbiased), next-event estimation to every light, and MIS (power heuristic)
//! between light sampling and phase/BSDF sampling for area lights.
//!
//! In the path classes without surface vertices (`single`, `medium`), where
//! a flight that leaves the medium ends the path, every flight is forced to
//! scatter inside the medium ([`crate::medium::Medium::sample_forced_scatter`])
//! and the branch that passes through is scored at once (the emission it
//! reaches, weighted by the interval's transmittance). Nothing is wasted on
//! flights that leave thin media: with σ_t L = 1e-6, free-flight sampling
//! finds a two-vertex medium path in about one of 10^12 tries. `all` keeps
//! plain free-flight sampling, since a flight that passes continues at a
//! surface there.
//!
//! It computes exactly one [`PathClass`] and at most `max_bounces` scattering
//! vertices (medium or surface), the same convention every estimator in psurf
//! uses, so any estimator can be checked against it on the same path class.

use crate::equiangular::Equiangular;
use crate::geometry::Ray;
use crate::light::Light;
use crate::math::{INV_PI, exp_neg, spawn_offset};
use crate::medium::FreeFlight;
use crate::rng::Rng;
use crate::sampling::{cosine_hemisphere, power_heuristic};
use crate::scene::{Material, Scene, SceneGeometry, SurfaceHit};
use crate::{Rgb, Vec3};

/// Which light transport paths are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PathClass {
    /// light → exactly one medium scattering vertex → camera.
    Single,
    /// Every vertex between light and camera is a medium scattering vertex
    /// (at least one); surfaces only occlude. Directly seen emitters are excluded.
    Medium,
    /// Everything: diffuse surface bounces and directly seen emitters included.
    All,
}

impl PathClass {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PathClass::Single => "single",
            PathClass::Medium => "medium",
            PathClass::All => "all",
        }
    }
}

/// How paths that end on an area light are sampled. `Mis` is the renderer's
/// choice; the two single strategies exist so that tests can check the MIS
/// weights against two independent estimators. Delta lights are always
/// reached by next-event estimation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LightStrategy {
    /// Light sampling and phase/BSDF sampling, power-heuristic MIS.
    #[default]
    Mis,
    /// Light sampling only.
    LightOnly,
    /// Phase/BSDF sampling only.
    DirectionOnly,
}

/// A set of path lengths (numbers of scattering vertices) 1..=127; lengths
/// of 127 and more share the last bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct LengthSet(u128);

impl LengthSet {
    /// The empty set.
    pub const EMPTY: LengthSet = LengthSet(0);
    /// Every length.
    pub const ALL: LengthSet = LengthSet(!0);

    #[inline]
    fn bit(n: u32) -> u128 {
        1u128 << n.min(127)
    }

    /// `lo..=hi`.
    pub fn range(lo: u32, hi: u32) -> Self {
        let mut s = LengthSet::EMPTY;
        for n in lo..=hi.min(127) {
            s.0 |= Self::bit(n);
        }
        s
    }

    /// Whether `n` is in the set.
    #[inline]
    pub fn contains(self, n: u32) -> bool {
        self.0 & Self::bit(n) != 0
    }

    /// Union.
    pub fn union(self, o: Self) -> Self {
        LengthSet(self.0 | o.0)
    }

    /// Intersection.
    pub fn intersect(self, o: Self) -> Self {
        LengthSet(self.0 & o.0)
    }

    /// Complement.
    pub fn complement(self) -> Self {
        LengthSet(!self.0)
    }

    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The largest member within `1..=max`, if any.
    pub fn last(self, max: u32) -> Option<u32> {
        let within = self.intersect(LengthSet::range(1, max));
        (!within.is_empty()).then(|| 127 - within.0.leading_zeros())
    }

    /// The members within `1..=max`, as maximal runs `(lo, hi)`.
    pub fn runs(self, max: u32) -> impl Iterator<Item = (u32, u32)> {
        let mut n = 1;
        core::iter::from_fn(move || {
            while n <= max && !self.contains(n) {
                n += 1;
            }
            if n > max {
                return None;
            }
            let lo = n;
            while n <= max && self.contains(n) {
                n += 1;
            }
            Some((lo, n - 1))
        })
    }
}

/// Which paths of the class the path tracer adds: the photon estimators
/// compute some all-medium paths and the path tracer the rest, so that no
/// path is counted twice or missed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathFilter {
    /// Paths whose scattering vertices are all medium vertices, by length.
    pub all_medium: LengthSet,
    /// Paths through one surface vertex just before the last medium vertex
    /// (seen from the camera: a medium vertex, then a diffuse surface, then
    /// only medium vertices to the light), by length: what the
    /// surface-vertex estimators compute.
    pub surface_first: LengthSet,
    /// Every other path (with a surface vertex, or an emitter seen directly).
    pub other: bool,
    /// The shortest segment between the first medium vertex and the surface
    /// of a `surface_first` path: a path whose surface lies nearer counts
    /// among the `other` paths. The surface-vertex estimators leave those
    /// paths out ([`crate::estimator::surface_first_min`]: their proxies
    /// vanish together at the bounce), so the complement that takes them
    /// sets this to the estimators' value; 0 keeps every such path.
    pub surface_first_min: f32,
}

impl PathFilter {
    /// Every path.
    pub const ALL: PathFilter = PathFilter {
        all_medium: LengthSet::ALL,
        surface_first: LengthSet::ALL,
        other: true,
        surface_first_min: 0.0,
    };

    /// Whether a path of `n` scattering vertices and shape `shape` is included.
    #[inline]
    pub fn includes(&self, shape: PathShape, n: u32) -> bool {
        match shape {
            PathShape::AllMedium if n >= 1 => self.all_medium.contains(n),
            PathShape::SurfaceFirst => self.surface_first.contains(n),
            _ => self.other,
        }
    }
}

/// The kind of a path's vertex sequence, seen from the camera, that
/// [`PathFilter`] tells apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathShape {
    /// Only medium vertices so far.
    AllMedium,
    /// A medium vertex, a surface vertex, then only medium vertices.
    SurfaceFirst,
    /// Anything else.
    Other,
}

impl PathShape {
    /// The shape after the path's `n`-th vertex (counted from the camera),
    /// a surface vertex or not.
    #[inline]
    pub fn then(self, surface: bool, n: u32) -> PathShape {
        match (self, surface) {
            (PathShape::AllMedium, false) | (PathShape::SurfaceFirst, false) => self,
            (PathShape::AllMedium, true) if n == 2 => PathShape::SurfaceFirst,
            _ => PathShape::Other,
        }
    }
}

/// Path tracer settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PtConfig {
    /// The path class to compute.
    pub class: PathClass,
    /// The most scattering vertices (medium or surface) a path may have.
    pub max_bounces: u32,
    /// Sampling of paths that end on area lights.
    pub strategy: LightStrategy,
    /// Which paths of the class are added.
    pub filter: PathFilter,
    /// Equiangular distance sampling towards point and spot lights on every
    /// medium segment, MIS-combined with free-flight sampling
    /// ([`crate::equiangular`]).
    pub equiangular: bool,
    /// Russian roulette on the throughput from the [`ROULETTE_START`]-th
    /// scattering vertex on.
    pub roulette: bool,
}

/// Russian roulette starts at this many scattering vertices: a path always
/// reaches its fifth vertex and the light from it (by next-event
/// estimation); only going on is played for (Mitsuba 3's `rr_depth` is 5
/// too).
pub const ROULETTE_START: u32 = 5;

impl PtConfig {
    /// Settings for a path class and bounce limit, with MIS.
    pub fn new(class: PathClass, max_bounces: u32) -> Self {
        PtConfig {
            class,
            max_bounces,
            strategy: LightStrategy::Mis,
            filter: PathFilter::ALL,
            equiangular: true,
            roulette: true,
        }
    }
}

impl Default for PtConfig {
    fn default() -> Self {
        PtConfig::new(PathClass::All, 16)
    }
}

/// Shadow rays stop this fraction short of the sampled light point, so that
/// the emitter's own surface, or a surface a point or spot light sits on
/// (hit at the full distance up to rounding), does not occlude it. What it
/// costs: an occluder within 1e-4 of the distance in front of the light is
/// missed. Before it applied to point lights too, a point light on a floor
/// was occluded for most shadow rays (the stiff-case matrix found it: the
/// path tracer gave 2e-3 where the photon estimators gave 0.1).
pub const SHADOW_END_EPS: f32 = 1.0e-4;

/// The origin of the last scattering vertex and its direction-sampling pdf,
/// needed to weight emitter hits by MIS.
#[derive(Clone, Copy)]
struct Prev {
    x: Vec3,
    pdf_dir: f32,
}

/// The path tracer over a scene and the host's geometry.
pub struct PathTracer<'a, G: SceneGeometry + ?Sized> {
    /// The scene.
    pub scene: &'a Scene,
    /// The host's intersector.
    pub geometry: &'a G,
    /// Settings.
    pub config: PtConfig,
    /// Whether the scene has point or spot lights (equiangular sampling has
    /// something to aim at).
    point_lights: bool,
}

/// The equiangular strategy of a medium segment: the segment's medium part,
/// the light it picked and its sampler towards that light (`None` for an
/// area light, or a spot whose cone the segment misses).
#[derive(Clone, Copy)]
struct Aimed {
    seg: (f32, f32),
    light: usize,
    sampler: Option<Equiangular>,
}

/// A free-flight vertex on a segment with an equiangular strategy, for the
/// MIS weight of its next-event estimate.
#[derive(Clone, Copy)]
struct FlightSegment {
    ray: Ray,
    aimed: Aimed,
    /// The scattering distance, and its free-flight (or forced) pdf.
    t: f32,
    pdf_flight: f32,
}

impl<'a, G: SceneGeometry + ?Sized> PathTracer<'a, G> {
    /// A path tracer.
    pub fn new(scene: &'a Scene, geometry: &'a G, config: PtConfig) -> Self {
        let point_lights = scene.lights.iter().any(|l| l.point_position().is_some());
        PathTracer {
            scene,
            geometry,
            config,
            point_lights,
        }
    }

    /// Radiance arriving at `ray.o` along `-ray.d`, restricted to the configured
    /// path class. Adds the number of rays traced to `rays`.
    pub fn radiance(&self, ray: Ray, rng: &mut Rng, rays: &mut u64) -> Rgb {
        self.radiance_from(ray, None, rng, rays)
    }

    /// [`PathTracer::radiance`] where the host has already intersected
    /// `ray` with the scene (`first`: its nearest hit, `None` for a miss;
    /// a render that evaluates photon estimators along the same camera ray
    /// traces it once). Not counted in `rays`.
    pub fn radiance_after_hit(&self, ray: Ray, first: Option<SurfaceHit>, rng: &mut Rng, rays: &mut u64) -> Rgb {
        self.radiance_from(ray, Some(first), rng, rays)
    }

    fn radiance_from(&self, mut ray: Ray, mut first: Option<Option<SurfaceHit>>, rng: &mut Rng, rays: &mut u64) -> Rgb {
        let cfg = self.config;
        let scene = self.scene;
        let mut l = Rgb::ZERO;
        let mut beta = Rgb::ONE;
        let mut vertices = 0u32;
        let mut shape = PathShape::AllMedium;
        let mut prev: Option<Prev> = None;
        // Forced scattering where no path of the class has a surface vertex.
        let forced = cfg.class != PathClass::All;
        // Without surface vertices every path is all-medium: past the
        // longest length the filter keeps, nothing more is added, and the
        // path ends (the path-traced complement of photon estimators that
        // compute the long paths stops at the short ones).
        let last = if forced {
            cfg.filter.all_medium.last(cfg.max_bounces).unwrap_or(0)
        } else {
            u32::MAX
        };
        loop {
            let hit = match first.take() {
                Some(h) => h,
                None => {
                    *rays += 1;
                    self.geometry.intersect(&ray, f32::INFINITY)
                }
            };
            let tsurf = hit.map_or(f32::INFINITY, |h| h.t);
            let mut scatter = None;
            let mut flight: Option<FlightSegment> = None;
            if let Some(m) = &scene.medium {
                let part = m.interval(&ray, tsurf);
                // Equiangular sampling of this segment towards a point or
                // spot light, for the next vertex's light: one MIS strategy
                // here, free flight (weighted in next_event) the other.
                let mut aimed: Option<Aimed> = None;
                if let Some(seg) = part.filter(|_| cfg.equiangular && self.point_lights) {
                    let n = vertices + 1;
                    let allowed = n <= cfg.max_bounces
                        && n <= last
                        && (cfg.class != PathClass::Single || n == 1)
                        && cfg.filter.includes(shape.then(false, n), n);
                    let (u_light, u_t) = (rng.uniform(), rng.uniform());
                    if let Some((light, p_sel)) = scene.light_distribution.sample(u_light).filter(|_| allowed) {
                        let sampler = aim(&scene.lights[light], &ray, seg);
                        if let Some(eq) = &sampler {
                            l += beta
                                * self.equiangular_direct(m, &ray, seg, forced, beta, (light, p_sel), eq, u_t, rays);
                        }
                        aimed = Some(Aimed { seg, light, sampler });
                    }
                }
                let mut at = |t: f32, pdf_flight: f32| {
                    flight = aimed.map(|aimed| FlightSegment {
                        ray,
                        aimed,
                        t,
                        pdf_flight,
                    });
                };
                match part {
                    None => {}
                    Some(part) if forced => {
                        // Without surface vertices, the branch that passes
                        // through ends the path where the ray leaves the
                        // medium: it is scored here, and the path goes on
                        // scattering.
                        if let Some(f) = m.sample_forced_scatter(part, beta, rng.uniform(), rng.uniform()) {
                            if let Some(h) = &hit {
                                l += beta * f.pass * self.emitted(h, &ray, prev, vertices, shape);
                            }
                            beta *= f.weight;
                            scatter = Some(f.t);
                            at(f.t, f.pdf);
                        }
                    }
                    Some(part) => match m.sample_free_flight(part, beta, rng.uniform(), rng.uniform()) {
                        FreeFlight::Scatter { t, weight, pdf } => {
                            beta *= weight;
                            scatter = Some(t);
                            at(t, pdf);
                        }
                        FreeFlight::Pass { weight } => beta *= weight,
                    },
                }
            }
            if !beta.is_finite() || beta == Rgb::ZERO {
                break;
            }

            if let Some(t) = scatter {
                vertices += 1;
                if vertices > cfg.max_bounces || vertices > last || (cfg.class == PathClass::Single && vertices > 1) {
                    break;
                }
                let phase = scene
                    .medium
                    .as_ref()
                    .map(|m| m.phase)
                    .unwrap_or(crate::phase::Phase::Isotropic);
                let x = ray.at(t);
                let wi = ray.d;
                shape = shape.then(false, vertices);
                if cfg.filter.includes(shape, vertices) {
                    l += beta
                        * self.next_event(
                            x,
                            x,
                            |w| Rgb::splat(phase.eval(wi, w)),
                            |w| phase.eval(wi, w),
                            flight.as_ref(),
                            rng,
                            rays,
                        );
                } else {
                    // Keep the random stream aligned with unfiltered runs.
                    skip_next_event(rng);
                }
                if cfg.roulette && !self.survives(&mut beta, vertices, rng) {
                    break;
                }
                let wo = phase.sample(wi, rng.uniform2());
                prev = Some(Prev {
                    x,
                    pdf_dir: phase.eval(wi, wo),
                });
                ray = Ray::new(x, wo);
                continue;
            }

            let Some(h) = hit else { break };
            let x = ray.at(h.t);
            match h.material {
                Material::Emitter { .. } => {
                    l += beta * self.emitted(&h, &ray, prev, vertices, shape);
                    break;
                }
                Material::Diffuse(albedo) => {
                    if cfg.class != PathClass::All {
                        break;
                    }
                    vertices += 1;
                    shape = shape.then(true, vertices);
                    // (The ray left the first medium vertex with a unit
                    // direction, so `h.t` is that segment's length.)
                    if shape == PathShape::SurfaceFirst && h.t < cfg.filter.surface_first_min {
                        shape = PathShape::Other;
                    }
                    if vertices > cfg.max_bounces {
                        break;
                    }
                    let n = if h.n.dot(ray.d) < 0.0 { h.n } else { -h.n };
                    let origin = x + n * spawn_offset(x);
                    let f = albedo * INV_PI;
                    if cfg.filter.includes(shape, vertices) {
                        l += beta
                            * self.next_event(
                                x,
                                origin,
                                |w| f * n.dot(w).max(0.0),
                                |w| n.dot(w).max(0.0) * INV_PI,
                                None,
                                rng,
                                rays,
                            );
                    } else {
                        skip_next_event(rng);
                    }
                    beta *= albedo;
                    if cfg.roulette && !self.survives(&mut beta, vertices, rng) {
                        break;
                    }
                    let wo = cosine_hemisphere(n, rng.uniform2());
                    prev = Some(Prev {
                        x,
                        pdf_dir: n.dot(wo).max(0.0) * INV_PI,
                    });
                    ray = Ray::new(origin, wo);
                }
            }
        }
        l
    }

    /// The emission seen along `ray` at its surface hit `h`, if the path so
    /// far (`vertices` scattering vertices, of shape `path`) may end
    /// there, MIS-weighted against next-event estimation from `prev`.
    fn emitted(&self, h: &SurfaceHit, ray: &Ray, prev: Option<Prev>, vertices: u32, path: PathShape) -> Rgb {
        let cfg = self.config;
        let scene = self.scene;
        let Material::Emitter { light, shape } = h.material else {
            return Rgb::ZERO;
        };
        let allowed = match cfg.class {
            PathClass::All => true,
            PathClass::Medium => vertices >= 1,
            PathClass::Single => vertices == 1,
        } && cfg.filter.includes(path, vertices);
        let light_ref = &scene.lights[light as usize];
        let le = light_ref.emitted(h.n, -ray.d);
        if !allowed || le == Rgb::ZERO {
            return Rgb::ZERO;
        }
        let x = ray.at(h.t);
        let w = match (prev, cfg.strategy) {
            (None, _) | (_, LightStrategy::DirectionOnly) => 1.0,
            (Some(_), LightStrategy::LightOnly) => 0.0,
            (Some(p), LightStrategy::Mis) => {
                let dist = (x - p.x).length();
                let p_light =
                    scene.light_distribution.prob(light as usize) * light_ref.pdf_li(p.x, shape as usize, x, h.n, dist);
                power_heuristic(p.pdf_dir, p_light)
            }
        };
        le * w
    }

    /// Next-event estimation from vertex `x` (shadow rays start at `origin`):
    /// one light picked by power, one point on it, MIS against direction
    /// sampling with `pdf_dir`. `f` is the phase function or BSDF·cos.
    /// `flight`: the medium segment whose free flight placed `x`, where
    /// equiangular sampling is the other strategy for point and spot lights.
    #[allow(clippy::too_many_arguments)]
    fn next_event(
        &self,
        x: Vec3,
        origin: Vec3,
        f: impl Fn(Vec3) -> Rgb,
        pdf_dir: impl Fn(Vec3) -> f32,
        flight: Option<&FlightSegment>,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        let scene = self.scene;
        let u_light = rng.uniform();
        let u_pick = rng.uniform();
        let u = rng.uniform2();
        let Some((li, p_sel)) = scene.light_distribution.sample(u_light) else {
            return Rgb::ZERO;
        };
        let light = &scene.lights[li];
        let Some(ls) = light.sample_li(x, u, u_pick) else {
            return Rgb::ZERO;
        };
        let weight_of = |pdf_light: f32| match self.config.strategy {
            _ if ls.delta => match flight {
                Some(fs) => {
                    // The segment's sampler where next-event estimation
                    // picked the same light (always, with one light).
                    let sampler = if fs.aimed.light == li {
                        fs.aimed.sampler
                    } else {
                        aim(light, &fs.ray, fs.aimed.seg)
                    };
                    power_heuristic(fs.pdf_flight, sampler.map_or(0.0, |e| e.pdf(fs.t)))
                }
                None => 1.0,
            },
            LightStrategy::Mis => power_heuristic(pdf_light, pdf_dir(ls.wi)),
            LightStrategy::LightOnly => 1.0,
            LightStrategy::DirectionOnly => 0.0,
        };
        let p_light = p_sel * ls.pdf;
        let w = weight_of(p_light);
        let fv = f(ls.wi);
        if fv == Rgb::ZERO || w == 0.0 {
            return Rgb::ZERO;
        }
        let shadow = Ray::new(origin, ls.wi);
        let dist = (x + ls.wi * ls.dist - origin).length();
        // Every shadow ray stops short of the light: an area light's own
        // surface, and a surface that a point or spot light sits on, are hit
        // at the full distance up to rounding and must not occlude it.
        let tmax = dist * (1.0 - SHADOW_END_EPS);
        *rays += 1;
        if self.geometry.occluded(&shadow, tmax) {
            return Rgb::ZERO;
        }
        let tr = scene
            .medium
            .as_ref()
            .map_or(Rgb::ONE, |m| m.transmittance(&shadow, dist));
        fv * ls.li * tr * (w / p_light)
    }
}

impl<G: SceneGeometry + ?Sized> PathTracer<'_, G> {
    /// The light scattered once towards the ray from the point or spot
    /// light `picked` (its index and selection probability) along the
    /// medium part `seg` of `ray`, by one sample of `eq` (MIS-weighted
    /// against the free flight that `beta` and `forced` describe).
    #[allow(clippy::too_many_arguments)]
    fn equiangular_direct(
        &self,
        m: &crate::medium::Medium,
        ray: &Ray,
        seg: (f32, f32),
        forced: bool,
        beta: Rgb,
        picked: (usize, f32),
        eq: &Equiangular,
        u: f32,
        rays: &mut u64,
    ) -> Rgb {
        let (light, p_sel) = (&self.scene.lights[picked.0], picked.1);
        let (t, pdf_eq) = eq.sample(u);
        if !(pdf_eq > 0.0) {
            return Rgb::ZERO;
        }
        let x = ray.at(t);
        let Some(ls) = light.sample_li(x, [0.0; 2], 0.0) else {
            return Rgb::ZERO;
        };
        let w = power_heuristic(pdf_eq, m.flight_pdf(seg.0, seg.1, beta, forced, t));
        let rho = m.phase.eval(ray.d, ls.wi);
        if w == 0.0 || rho == 0.0 {
            return Rgb::ZERO;
        }
        let shadow = Ray::new(x, ls.wi);
        *rays += 1;
        if self.geometry.occluded(&shadow, ls.dist * (1.0 - SHADOW_END_EPS)) {
            return Rgb::ZERO;
        }
        let tr = m.transmittance(&shadow, ls.dist) * exp_neg(m.sigma_t * (t - seg.0));
        let v = m.sigma_s * tr * ls.li * (rho * w / (p_sel * pdf_eq));
        // A light within rounding of the ray (its radiance there is
        // infinite in truth) can overflow; such a sample is dropped.
        if v.is_finite() { v } else { Rgb::ZERO }
    }

    /// Russian roulette after the `vertices`-th scattering vertex: from
    /// [`ROULETTE_START`] on, the path survives with probability
    /// min(1, max channel of `beta`), which then divides `beta`. Unbiased;
    /// `max_bounces` still bounds the path.
    #[inline]
    fn survives(&self, beta: &mut Rgb, vertices: u32, rng: &mut Rng) -> bool {
        if vertices < ROULETTE_START {
            return true;
        }
        let q = beta.max_element().min(1.0);
        // Drawn whatever q is, so that the stream stays aligned.
        let u = rng.uniform();
        if q >= 1.0 {
            return true;
        }
        if !(u < q) {
            return false;
        }
        *beta /= q;
        true
    }
}

/// The equiangular sampler of the medium segment `seg` of `ray` towards a
/// point or spot light, over the part the light can illuminate
/// ([`Light::lit_interval`]: a spot's cone); `None` for area lights. The
/// same in sampling and in the free-flight vertex's MIS weight.
#[inline]
fn aim(light: &Light, ray: &Ray, seg: (f32, f32)) -> Option<Equiangular> {
    let c = light.point_position()?;
    let (a, b) = light.lit_interval(ray, seg.0, seg.1)?;
    Equiangular::new(ray, a, b, c)
}

/// Consumes the random numbers of one [`PathTracer::next_event`] call.
#[inline]
fn skip_next_event(rng: &mut Rng) {
    for _ in 0..4 {
        rng.uniform();
    }
}

#[cfg(test)]
mod tests {
    use super::LengthSet;

    #[test]
    fn last_length_within_the_bound() {
        assert_eq!(LengthSet::EMPTY.last(16), None);
        assert_eq!(LengthSet::range(1, 1).last(16), Some(1));
        assert_eq!(LengthSet::range(3, 6).last(16), Some(6));
        assert_eq!(LengthSet::range(3, 6).last(4), Some(4));
        assert_eq!(LengthSet::range(3, 6).last(2), None);
        assert_eq!(LengthSet::ALL.last(127), Some(127));
        assert_eq!(LengthSet::range(2, 127).complement().last(16), Some(1));
    }
}
