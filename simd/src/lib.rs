//! `psurf-simd`: the std side of psurf's acceleration.
//!
//! [`scene_bvh::SceneBvh`] implements [`psurf_core::scene::SceneGeometry`]
//! with an obvhs BVH2 over the scene's primitives. The 8-wide camera-ray
//! packets and the BVH over photon-surface bounds live here as well.
#![warn(missing_docs)]

pub mod lanes8;
pub mod occluders;
pub mod packet;
pub mod photon_bvh;
pub mod plane8;
pub mod scene_bvh;
pub mod scene_flat;
pub mod spin8;
pub mod surface8;
