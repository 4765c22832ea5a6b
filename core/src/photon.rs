//! The photon pass: light paths traced through the medium, stored with what
//! the photon estimators need.
//!
//! Each path is the *continued* chain of the tracer: every segment's length
//! is a free-flight sample t̂ that ignores surfaces (and, once the real path
//! has ended, the medium box), so every stored length is a genuine sample of
//! the exponential and every direction a genuine phase sample. A vertex is
//! `Medium` while the chain from the light up to it is a real, unoccluded
//! path inside the medium; past the first segment that a surface or the
//! medium boundary cuts (t̂ ≥ `t_vis`), vertices are `Virtual`. Estimators
//! only keep unmoved vertices that are real; moved vertices are checked
//! against the medium box and re-connected with shadow rays
//! (docs/math/README.md, "Virtual vertices"). This generalizes the virtual vertex of Bitterli & Jarosz's
//! photon planes to chains of any depth.
//!
//! Weights: `beta` is the tracer weight after sampling the outgoing direction
//! (β⁺: emission over its pdf and the light-selection probability at the
//! light; times σ_s at each scattering vertex, the phase ratio being 1), and
//! `seg_weight` = T/p of the outgoing segment's sampled distance, so that
//! β⁻ of the next vertex is `beta * seg_weight`.

use crate::geometry::Ray;
use crate::math::spawn_offset;
use crate::rng::Rng;
use crate::scene::{Material, Scene, SceneGeometry};
use crate::{Rgb, Vec3};
use alloc::vec::Vec;

/// What a stored vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VertexKind {
    /// The light vertex x_l.
    Light,
    /// A real medium scattering vertex (the chain up to it is a real path).
    Medium,
    /// A vertex of the continued chain past the end of the real path.
    Virtual,
}

/// One vertex of a photon path and its outgoing segment.
#[derive(Clone, Copy, Debug)]
pub struct PhotonVertex {
    /// Position.
    pub pos: Vec3,
    /// Unit direction of the outgoing segment (ω_k).
    pub dir: Vec3,
    /// Sampled (continued) length of the outgoing segment, from `pos`.
    pub t_hat: f32,
    /// For real vertices: distance along `dir` to the first surface or the
    /// medium's exit, whichever is nearer (the part of the segment that is
    /// visible from `pos` and inside the medium). 0 for virtual vertices.
    pub t_vis: f32,
    /// Distance along `dir` at which the medium starts (0 inside it).
    pub t_enter: f32,
    /// β⁺: tracer weight after sampling `dir`.
    pub beta: Rgb,
    /// T/p of the outgoing segment's sampled in-medium length.
    pub seg_weight: Rgb,
    /// Kind.
    pub kind: VertexKind,
    /// Index of the light that emitted the path (in `Scene::lights`), on
    /// every vertex of the path: the light-vertex estimators evaluate its
    /// emission in new directions. Scenes have fewer than 65536 lights
    /// (each mesh light is one light).
    pub light: u16,
    /// Index of the emitting shape within that light (a mesh light's
    /// triangle), on every vertex of the path.
    pub shape: u32,
}

impl PhotonVertex {
    /// Whether the chain up to this vertex is a real path.
    #[inline]
    pub fn is_real(&self) -> bool {
        self.kind != VertexKind::Virtual
    }

    /// β⁻ of the next vertex.
    #[inline]
    pub fn beta_next(&self) -> Rgb {
        self.beta * self.seg_weight
    }
}

/// Photon tracer settings.
#[derive(Clone, Copy, Debug)]
pub struct PhotonConfig {
    /// The most scattering vertices after the light (the `--max-bounces` limit).
    pub max_vertices: u32,
    /// How many virtual vertices to keep past the end of the real path: the
    /// deepest segment index any enabled estimator integrates (2 for (t1,t2)-planes).
    pub virtual_depth: u32,
    /// Record each path's first diffuse bounce off a surface inside the
    /// medium ([`Bounce`]; the surface-vertex estimators use it). Off, the
    /// tracer draws no random numbers for it.
    pub surface_bounces: bool,
}

/// A photon's first bounce off a diffuse surface inside the medium: the
/// real chain up to vertex `after` (the light or a medium vertex) reaches the
/// surface before its sampled flight ends, and a new, cosine-sampled
/// direction and flight leave it. The chain itself goes on past the surface
/// as virtual vertices, unchanged.
#[derive(Clone, Copy, Debug)]
pub struct Bounce {
    /// Index of the stored path.
    pub path: u32,
    /// Index within the path of the vertex whose segment hits the surface.
    pub after: u32,
    /// The surface point x_s.
    pub pos: Vec3,
    /// Unit surface normal on the side the photon arrives from.
    pub normal: Vec3,
    /// Unit direction leaving the surface (cosine-distributed about `normal`).
    pub dir: Vec3,
    /// Sampled flight length from x_s.
    pub t_hat: f32,
    /// β⁺ after the bounce: β_after⁺ · (T/S)(t_s) · ρ_s (the survival weight of the
    /// flight to the surface times the albedo).
    pub beta: Rgb,
    /// T/p of the sampled flight.
    pub seg_weight: Rgb,
}

/// A batch of photon paths, stored flat.
#[derive(Clone, Debug, Default)]
pub struct PhotonPaths {
    /// All vertices; path `p` is `vertices[starts[p]..starts[p + 1]]`.
    pub vertices: Vec<PhotonVertex>,
    /// Start offsets, one per stored path plus a final end offset.
    pub starts: Vec<u32>,
    /// Number of paths traced (the Monte Carlo normalization), including
    /// those that left nothing.
    pub traced: u64,
    /// The stored paths' first surface bounces (with
    /// [`PhotonConfig::surface_bounces`]), in path order.
    pub bounces: Vec<Bounce>,
}

impl PhotonPaths {
    /// An empty batch.
    pub fn new() -> Self {
        PhotonPaths {
            vertices: Vec::new(),
            starts: alloc::vec![0],
            traced: 0,
            bounces: Vec::new(),
        }
    }

    /// Number of stored paths.
    pub fn len(&self) -> usize {
        self.starts.len() - 1
    }

    /// Whether no path is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The vertices of stored path `p`.
    pub fn path(&self, p: usize) -> &[PhotonVertex] {
        &self.vertices[self.starts[p] as usize..self.starts[p + 1] as usize]
    }

    /// Appends one traced path (possibly empty).
    pub fn push_path(&mut self, vertices: &[PhotonVertex]) {
        self.push_path_with(vertices, None);
    }

    /// Appends one traced path and its first surface bounce, if any (its
    /// `path` field is set here).
    pub fn push_path_with(&mut self, vertices: &[PhotonVertex], bounce: Option<Bounce>) {
        self.traced += 1;
        if !vertices.is_empty() {
            if let Some(mut b) = bounce {
                b.path = self.len() as u32;
                self.bounces.push(b);
            }
            self.vertices.extend_from_slice(vertices);
            self.starts.push(self.vertices.len() as u32);
        }
    }

    /// Appends another batch.
    pub fn append(&mut self, other: &PhotonPaths) {
        let base = self.vertices.len() as u32;
        let paths = self.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.starts.extend(other.starts[1..].iter().map(|s| s + base));
        self.traced += other.traced;
        self.bounces.extend(other.bounces.iter().map(|b| Bounce {
            path: b.path + paths,
            ..*b
        }));
    }
}

/// Relative slack with which a surface hit counts as inside the medium box
/// when it lies where the segment leaves the box (walls on the box's faces):
/// the two distances are computed differently and differ by rounding. A
/// surface just outside the box by less than this (relative) is treated as
/// on it; nothing else changes.
pub const BOUNCE_EXIT_TOL: f32 = 1.0e-5;

/// The bounce off the surface hit `h` of the segment from `origin` along
/// `dir` (which starts in the medium at `t_enter`), with albedo `albedo`, of
/// a photon of weight `beta` at chain vertex `m`, from the uniforms `u`; `None`
/// if the new flight does not start in the medium.
#[allow(clippy::too_many_arguments)]
fn surface_bounce(
    medium: &crate::medium::Medium,
    origin: Vec3,
    dir: Vec3,
    h: &crate::scene::SurfaceHit,
    albedo: Rgb,
    beta: Rgb,
    t_enter: f32,
    m: u32,
    u: [f32; 4],
) -> Option<Bounce> {
    let x = origin + dir * h.t;
    let normal = if h.n.dot(dir) < 0.0 { h.n } else { -h.n };
    let beta = beta * medium.survival_weight(h.t - t_enter) * albedo;
    let w = crate::sampling::cosine_hemisphere(normal, [u[0], u[1]]);
    let start = x + normal * spawn_offset(x);
    // The flight must start in the medium (a wall on the medium box's face
    // faces into it).
    let (enter, _) = medium.line_interval(&Ray::new(start, w))?;
    if enter > 0.0 {
        return None;
    }
    let s = medium.sample_distance(u[2], u[3]);
    if !(s.is_finite() && beta.is_finite() && beta.max_element() > 0.0) {
        return None;
    }
    Some(Bounce {
        path: 0,
        after: m,
        pos: x,
        normal,
        dir: w,
        t_hat: s,
        beta,
        seg_weight: medium.distance_weight(s),
    })
}

/// Traces one photon path into `out` (cleared first). Leaves `out` empty if
/// the scene has no medium or no light, or the emission sample failed.
/// `rays` counts the rays traced.
pub fn trace_path<G: SceneGeometry + ?Sized>(
    scene: &Scene,
    geometry: &G,
    cfg: &PhotonConfig,
    rng: &mut Rng,
    out: &mut Vec<PhotonVertex>,
    rays: &mut u64,
) {
    let mut bounce = None;
    trace_path_with(scene, geometry, cfg, rng, out, &mut bounce, rays);
}

/// [`trace_path`], also recording the path's first surface bounce into
/// `bounce` (with [`PhotonConfig::surface_bounces`]; `None` otherwise).
pub fn trace_path_with<G: SceneGeometry + ?Sized>(
    scene: &Scene,
    geometry: &G,
    cfg: &PhotonConfig,
    rng: &mut Rng,
    out: &mut Vec<PhotonVertex>,
    bounce: &mut Option<Bounce>,
    rays: &mut u64,
) {
    out.clear();
    *bounce = None;
    let Some(medium) = scene.medium.as_ref() else { return };
    if medium.sigma_t.max_element() <= 0.0 {
        return;
    }
    let (u_light, u_pick) = (rng.uniform(), rng.uniform());
    let (u_pos, u_dir) = (rng.uniform2(), rng.uniform2());
    let Some((li, p_light)) = scene.light_distribution.sample(u_light) else {
        return;
    };
    let Some(em) = scene.lights[li].sample_emission(u_pos, u_dir, u_pick) else {
        return;
    };
    let mut pos = em.origin;
    let mut dir = em.dir;
    let mut beta = em.weight / p_light;
    let mut kind = VertexKind::Light;
    let mut offset_normal = if em.on_surface { em.normal } else { Vec3::ZERO };
    let mut virtual_count = 0;
    // `m` is the index of the vertex being stored: 0 for the light, then the
    // m-th scattering vertex. The last vertex needs no outgoing segment.
    for m in 0..=cfg.max_vertices {
        if !beta.is_finite() || beta.max_element() <= 0.0 {
            break;
        }
        let last = m == cfg.max_vertices || (kind == VertexKind::Virtual && virtual_count >= cfg.virtual_depth);
        let ray = Ray::new(pos, dir);
        // Where the medium starts along this segment. Real vertices inside
        // the medium and every virtual vertex sample from their own position.
        let (t_enter, t_exit) = if kind == VertexKind::Light {
            match medium.line_interval(&ray) {
                Some(iv) => iv,
                None => break,
            }
        } else {
            (0.0, medium.line_interval(&ray).map_or(0.0, |iv| iv.1))
        };
        let s = medium.sample_distance(rng.uniform(), rng.uniform());
        let t_hat = t_enter + s;
        let u_phase = rng.uniform2();
        let t_vis = if kind == VertexKind::Virtual || last {
            0.0
        } else {
            *rays += 1;
            let origin = pos + offset_normal * spawn_offset(pos);
            let hit = geometry.intersect(&Ray::new(origin, dir), f32::INFINITY);
            let t_hit = hit.map_or(f32::INFINITY, |h| h.t);
            if cfg.surface_bounces {
                let u = [rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform()];
                // The first surface the real chain reaches inside the medium,
                // with room for the bounce and one medium vertex. Walls on
                // the medium box's faces are hit where the segment leaves
                // the box, up to rounding: BOUNCE_EXIT_TOL.
                let inside = |t: f32| t <= t_exit + BOUNCE_EXIT_TOL * t_exit.max(1.0);
                if let Some(h) = hit.filter(|h| bounce.is_none() && h.t < t_hat && inside(h.t) && h.t > t_enter)
                    && let Material::Diffuse(albedo) = h.material
                    && m + 2 <= cfg.max_vertices
                {
                    *bounce = surface_bounce(medium, origin, dir, &h, albedo, beta, t_enter, m, u);
                }
            }
            t_hit.min(t_exit)
        };
        let seg_weight = if s.is_finite() {
            medium.distance_weight(s)
        } else {
            Rgb::ZERO
        };
        out.push(PhotonVertex {
            pos,
            dir,
            t_hat,
            t_vis,
            t_enter,
            beta,
            seg_weight,
            kind,
            light: li as u16,
            shape: em.shape,
        });
        if last || !t_hat.is_finite() {
            break;
        }
        let next_real = kind != VertexKind::Virtual && t_hat < t_vis;
        if !next_real {
            virtual_count += 1;
            if virtual_count > cfg.virtual_depth {
                break;
            }
        }
        pos = ray.at(t_hat);
        beta = beta * seg_weight * medium.sigma_s;
        dir = medium.phase.sample(dir, u_phase);
        kind = if next_real {
            VertexKind::Medium
        } else {
            VertexKind::Virtual
        };
        offset_normal = Vec3::ZERO;
    }
}
