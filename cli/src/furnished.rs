//! `builtin:fog-furnished`: fog-room furnished with three tessellated,
//! displaced shapes, about 200k triangles in all. A large scene generated in
//! the project (CI reaches no scene collection) for profiling and
//! benchmarking meshes: a bumpy sphere on the short box, a rippled torus on
//! the tall one (both in view) and a fluted vase between them by the back
//! wall (hidden from the camera by the tall box; reached by bounces).

use glam::Vec3;
use psurf_core::geometry::Shape;
use psurf_core::scene::{Material, Primitive};
use std::f32::consts::{PI, TAU};

/// Its name after `builtin:`, and a line for `psurf scenes`.
pub const NAME: &str = "fog-furnished";
/// See [`NAME`].
pub const ABOUT: &str = "fog-room furnished with three tessellated, displaced shapes (201,200 triangles)";

/// The quads of a grid `at(u, v)` over [0, 1]², `nu` × `nv` cells, as
/// triangles of albedo `albedo`.
fn grid(nu: usize, nv: usize, albedo: Vec3, at: impl Fn(f32, f32) -> Vec3, out: &mut Vec<Primitive>) {
    let p = |i: usize, j: usize| at(i as f32 / nu as f32, j as f32 / nv as f32);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                let shape = Shape::Triangle { p: t };
                if shape.area() > 0.0 {
                    out.push(Primitive {
                        shape,
                        material: Material::Diffuse(albedo),
                    });
                }
            }
        }
    }
}

/// The furniture's triangles: 201,200 (a grid of 201,600 less the
/// degenerate ones at the sphere's poles).
pub fn furniture() -> Vec<Primitive> {
    let mut out = Vec::with_capacity(201_600);
    // A bumpy sphere resting on the short box (top at y = 0.6, centred near
    // (0.35, -0.22) in x and z).
    let (c, r) = (Vec3::new(0.35, 0.82, -0.22), 0.2);
    grid(
        200,
        200,
        Vec3::splat(0.75),
        |u, v| {
            let (th, ph) = (PI * u, TAU * v);
            let k = r * (1.0 + 0.06 * (9.0 * th).sin() * (7.0 * ph).cos());
            c + Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * k
        },
        &mut out,
    );
    // A rippled torus lying on the tall box (top at y = 1.2, centred near
    // (-0.35, -0.45)).
    let (c, big, small) = (Vec3::new(-0.35, 1.267, -0.45), 0.18, 0.06);
    grid(
        240,
        120,
        Vec3::new(0.7, 0.5, 0.3),
        |u, v| {
            let (a, b) = (TAU * u, TAU * v);
            let s = small * (1.0 + 0.08 * (24.0 * a).sin());
            let ring = big + s * b.cos();
            c + Vec3::new(ring * a.cos(), s * b.sin(), ring * a.sin())
        },
        &mut out,
    );
    // A fluted vase, a surface of revolution open at the top, on the floor
    // between the boxes, by the back wall.
    let (c, h) = (Vec3::new(0.0, 0.0, -0.87), 0.55);
    grid(
        160,
        200,
        Vec3::new(0.3, 0.5, 0.7),
        |u, v| {
            let (y, a) = (h * u, TAU * v);
            let profile = 0.04 + 0.065 * (PI * (0.15 + 0.8 * u)).sin();
            let rad = profile * (1.0 + 0.05 * (16.0 * a).cos());
            c + Vec3::new(rad * a.cos(), y, rad * a.sin())
        },
        &mut out,
    );
    out
}
