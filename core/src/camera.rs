//! The pinhole camera.

use crate::Vec3;
use crate::geometry::Ray;
use crate::math::tan;

/// A pinhole camera. Pixel (0, 0) is the top-left; image coordinates run
/// over `[0, width) × [0, height)` and a pixel's value is the average over
/// its square (a box filter on the image plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    tan_half: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// What it was made from ([`Camera::new`]'s look-at point, up vector and
    /// field of view), so that a scene written out reads back bit for bit.
    given: (Vec3, Vec3, f32),
}

impl Camera {
    /// A camera at `position` looking at `look_at`; `fov_deg` is the full
    /// vertical field of view. Returns `None` if the view direction is zero
    /// or parallel to `up`.
    pub fn new(position: Vec3, look_at: Vec3, up: Vec3, fov_deg: f32, width: u32, height: u32) -> Option<Self> {
        let up_given = up;
        let forward = (look_at - position).try_normalize()?;
        let right = forward.cross(up).try_normalize()?;
        let up = right.cross(forward);
        Some(Camera {
            position,
            forward,
            right,
            up,
            tan_half: tan(0.5 * fov_deg.to_radians()),
            width,
            height,
            given: (look_at, up_given, fov_deg),
        })
    }

    /// The primary ray through image position `(x, y)` (continuous pixel coordinates).
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let aspect = self.width as f32 / self.height as f32;
        let sx = (2.0 * x / self.width as f32 - 1.0) * self.tan_half * aspect;
        let sy = (1.0 - 2.0 * y / self.height as f32) * self.tan_half;
        Ray::new(
            self.position,
            (self.forward + self.right * sx + self.up * sy).normalize(),
        )
    }

    /// The unit view direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// The unit up direction of the image (orthogonal to [`Camera::forward`]).
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// The full vertical field of view in degrees, as given to [`Camera::new`].
    pub fn fov_deg(&self) -> f32 {
        self.given.2
    }

    /// The point it looks at and the up vector, as given to [`Camera::new`].
    pub fn look_at_and_up(&self) -> (Vec3, Vec3) {
        (self.given.0, self.given.1)
    }
}
