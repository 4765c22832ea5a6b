//! One formula, two widths: the arithmetic the intersection kernels are
//! written in, so that the scalar kernels in core and the 8-wide packet
//! kernels of `psurf-simd` run the same operations in the same order (and
//! give bit-identical lanes). [`Lane`] is implemented here for `f32`;
//! `psurf-simd` implements it for its 8-wide type.

use core::ops::{Add, BitAnd, Div, Mul, Neg, Sub};

/// A number type the kernels compute in: one value, or one per lane.
pub trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Per-lane booleans.
    type Mask: Copy + BitAnd<Output = Self::Mask>;
    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// √max(x, 0) ([`crate::math::safe_sqrt`]).
    fn safe_sqrt(self) -> Self;
    /// √x.
    fn sqrt(self) -> Self;
    /// `self` with the sign of `s`.
    fn copysign(self, s: Self) -> Self;
    /// `self > o`, false for NaN.
    fn gt(self, o: Self) -> Self::Mask;
    /// `self < o`, false for NaN.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self >= o`, false for NaN.
    fn ge(self, o: Self) -> Self::Mask;
    /// `self <= o`, false for NaN.
    fn le(self, o: Self) -> Self::Mask;
    /// Per lane, `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Lane for f32 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        x
    }
    #[inline(always)]
    fn safe_sqrt(self) -> Self {
        crate::math::safe_sqrt(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        crate::math::sqrt(self)
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        f32::copysign(self, s)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

/// A 3-vector of lanes.
pub type V3<L> = [L; 3];

/// `a - b`.
#[inline(always)]
pub fn sub<L: Lane>(a: V3<L>, b: V3<L>) -> V3<L> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline(always)]
pub fn add<L: Lane>(a: V3<L>, b: V3<L>) -> V3<L> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a * k`.
#[inline(always)]
pub fn scale<L: Lane>(a: V3<L>, k: L) -> V3<L> {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// `a · b`, summed left to right as glam's `Vec3::dot`.
#[inline(always)]
pub fn dot<L: Lane>(a: V3<L>, b: V3<L>) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`, in the operand order of glam's `Vec3::cross`.
#[inline(always)]
pub fn cross<L: Lane>(a: V3<L>, b: V3<L>) -> V3<L> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A glam vector as lanes of `L` (every lane the same).
#[inline(always)]
pub fn splat3<L: Lane>(v: crate::Vec3) -> V3<L> {
    [L::splat(v.x), L::splat(v.y), L::splat(v.z)]
}
