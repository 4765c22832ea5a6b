//! `psurf-simd`: the std side of psurf's acceleration.
//!
//! [`scene_bvh::SceneBvh`] implements [`psurf_core::scene::SceneGeometry`]
//! with an obvhs BVH2 over the scene's primitives. The 8-wide camera-ray
//! packets and the BVH over photon-surface bounds live here as well.
#![warn(missing_docs)]

// Rays in 8-wide packets and the lanes they are computed in.
pub mod packet;
pub mod wide_lanes;
// Scene intersection: flat 8-wide for small scenes, BVHs above, and the
// occlusion tests of shadow rays.
pub mod occluders;
pub mod scene_bvh;
pub mod scene_flat;
// Photon primitives: their BVHs and the packet kernels, per family.
pub mod photon_bvh;
pub mod plane_packets;
pub mod spin_packets;
pub mod surface_packets;
