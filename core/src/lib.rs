//! `psurf-core`: the `no_std` heart of psurf.
//!
//! It holds everything that does not need an operating system: the math shim
//! ([`math`]), random numbers ([`rng`]) and sampling ([`sampling`]), geometry
//! ([`geometry`]), homogeneous participating media and phase functions
//! ([`medium`], [`phase`]), lights ([`light`]), the pinhole camera
//! ([`camera`]), the scene description ([`scene`]) and the reference
//! volumetric path tracer ([`pt`]).
//!
//! Core never owns an acceleration structure. Scene intersection reaches it
//! through the [`scene::SceneGeometry`] trait, which the host implements (the
//! `psurf` CLI does so with an obvhs BVH; an embedding engine uses its own).
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs, clippy::std_instead_of_core, clippy::alloc_instead_of_core)]
// `!(x > t)` rejects NaN as well as small values, on purpose, throughout.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Numeric loops index several per-segment arrays by the same k.
#![allow(clippy::needless_range_loop)]

extern crate alloc;

pub mod camera;
pub mod estimator;
pub mod geometry;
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
