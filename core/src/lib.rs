//! `psurf-core`: the `no_std` heart of psurf.
//!
//! It holds everything that does not need an operating system: the math shim
//! ([`math`]), random numbers ([`rng`]) and sampling ([`sampling`]), geometry
//! ([`geometry`]), homogeneous participating media and phase functions
//! ([`medium`], [`phase`]), lights ([`light`]), the pinhole camera
//! ([`camera`]), the scene description ([`scene`]), the reference volumetric
//! path tracer ([`pt`]), the photon pass ([`photon`]) and the photon
//! estimators ([`estimator`]).
//!
//! Core never owns an acceleration structure, a thread or a file. Scene
//! intersection reaches it through the [`scene::SceneGeometry`] trait, which
//! the host implements (the `psurf` CLI with an obvhs BVH; an engine with
//! its own ray tracer). Core allocates only through `alloc`, and the hot
//! calls write into buffers the caller owns ([`photon::trace_path`] fills a
//! caller's `Vec`, evaluation allocates nothing). With `default-features =
//! false` it builds for bare-metal and `wasm32-unknown-unknown` targets.
//!
//! # Embedding: the flow
//!
//! 1. Describe the medium, the lights and the camera ([`scene::Scene`]);
//!    the host's own surfaces stay in the host.
//! 2. Trace photon paths through the host's scene with
//!    [`photon::trace_path`] (scene queries go to the host's [`scene::SceneGeometry`]).
//! 3. Build the photon surfaces of an [`estimator::EstimatorSet`] with
//!    [`estimator::build_primitives`]; [`estimator::EstimatorSet::coverage`]
//!    says which paths they compute.
//! 4. Evaluate camera-ray segments: [`estimator::radiance_all`] (or the
//!    accelerated `psurf_simd::photon_bvh::PhotonBvh`) for the covered paths,
//!    and [`pt::PathTracer`] with the complementary [`pt::PathFilter`] for the rest.
//!
//! ```
//! use psurf_core::camera::Camera;
//! use psurf_core::estimator::{Combine, EstimatorSet, EvalContext, Segment, build_primitives, radiance_all};
//! use psurf_core::geometry::Shape;
//! use psurf_core::light::Light;
//! use psurf_core::medium::Medium;
//! use psurf_core::phase::Phase;
//! use psurf_core::photon::{PhotonConfig, PhotonPaths, trace_path};
//! use psurf_core::pt::{LengthSet, PathClass, PathFilter, PathTracer, PtConfig};
//! use psurf_core::rng::Rng;
//! use psurf_core::scene::{Material, Primitive, Scene, SceneGeometry};
//! use psurf_core::{Rgb, Vec3};
//!
//! // 1. Medium, light, camera. The host's geometry here is a slice of
//! //    primitives (which implements `SceneGeometry` by brute force).
//! let medium = Medium::new(Rgb::splat(0.4), Rgb::splat(0.1), Phase::HenyeyGreenstein { g: 0.3 }, None);
//! let light = Light::Point { position: Vec3::new(0.0, 1.0, 0.0), intensity: Rgb::splat(5.0) };
//! let camera = Camera::new(Vec3::new(0.0, 1.0, 4.0), Vec3::new(0.0, 1.0, 0.0), Vec3::Y, 40.0, 8, 8).unwrap();
//! let floor = [Primitive {
//!     shape: Shape::Quad { corner: Vec3::new(-5.0, 0.0, -5.0), edge_u: Vec3::new(0.0, 0.0, 10.0), edge_v: Vec3::new(10.0, 0.0, 0.0) },
//!     material: Material::Diffuse(Rgb::splat(0.5)),
//! }];
//! let geometry: &[Primitive] = &floor;
//! let scene = Scene::new(camera, Some(medium), vec![light], Vec::new());
//!
//! // 2. Photon paths, into caller-owned buffers.
//! let set = EstimatorSet::parse("3-planes", Combine::Mis, 0.02).unwrap();
//! let max_bounces = 8;
//! let coverage = set.coverage(PathClass::Medium, max_bounces);
//! let cfg = PhotonConfig { max_vertices: max_bounces, virtual_depth: set.virtual_depth(), surface_bounces: false };
//! let (mut paths, mut buf, mut rays) = (PhotonPaths::new(), Vec::new(), 0);
//! for i in 0..200 {
//!     trace_path(&scene, geometry, &cfg, &mut Rng::new(7, i), &mut buf, &mut rays);
//!     paths.push_path(&buf);
//! }
//!
//! // 3. Photon surfaces of the estimator set.
//! let medium = scene.medium.as_ref().unwrap();
//! let prims = build_primitives(&set, &paths, &scene.lights, medium, coverage);
//!
//! // 4. One camera ray: planes for the covered paths, the path tracer for the rest.
//! let ctx = EvalContext { set: &set, medium, vertices: &paths.vertices, geometry };
//! let ray = scene.camera.ray(4.0, 4.0);
//! let t_surf = geometry.intersect(&ray, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
//! let mut l = Segment::in_medium(medium, ray, t_surf)
//!     .map_or(Rgb::ZERO, |seg| radiance_all(&ctx, &prims, &seg, &mut rays));
//! let filter = PathFilter { all_medium: coverage.complement(), surface_first: LengthSet::ALL, other: true, surface_first_min: 0.0 };
//! let pt = PathTracer::new(&scene, geometry, PtConfig { filter, ..PtConfig::new(PathClass::Medium, max_bounces) });
//! l += pt.radiance(ray, &mut Rng::new(7, 1 << 40), &mut rays);
//! assert!(l.is_finite() && l.max_element() > 0.0);
//! ```
//!
//! The `psurf-tests` crate holds a complete example host (its own scene,
//! intersection code and render loop, no obvhs): `cargo run --release -p
//! psurf-tests --example embed_host`.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs, clippy::std_instead_of_core, clippy::alloc_instead_of_core)]
// `!(x > t)` rejects NaN as well as small values, on purpose, throughout.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Numeric loops index several per-segment arrays by the same k.
#![allow(clippy::needless_range_loop)]

extern crate alloc;

pub mod camera;
pub mod equiangular;
pub mod estimator;
pub mod geometry;
pub mod lanes;
pub mod light;
pub mod math;
pub mod medium;
pub mod phase;
pub mod photon;
pub mod pt;
pub mod rng;
pub mod sampling;
pub mod scene;

/// Linear RGB radiometric quantity (radiance, intensity, throughput, coefficients).
pub type Rgb = glam::Vec3;

pub use glam::Vec3;
