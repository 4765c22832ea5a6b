//! The `psurf` command line as a library: scene files, rendering, output.
//! `main.rs` is a thin argument parser over this.
#![warn(missing_docs)]

pub mod budget;
pub mod compare;
pub mod convert;
pub mod furnished;
pub mod json;
pub mod mitsuba;
pub mod output;
mod ply;
pub mod render;
pub mod scene_file;
pub mod select;

pub use json::SceneError;
