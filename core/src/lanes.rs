//! One formula, two widths: the arithmetic the intersection kernels are
//! written in, so that the scalar kernels in core and the 8-wide packet
//! kernels of `psurf-simd` run the same operations in the same order (and
//! give bit-identical lanes). [`Lane`] is implemented here for `f32`;
//! `psurf-simd` implements it for its 8-wide type.

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// The arithmetic of every lane type ([`Lane`], [`Real`]).
pub trait LaneArith:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
}

impl<T> LaneArith for T where
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<Output = T> + Div<Output = T> + Neg<Output = T>
{
}

/// Per-lane booleans of every lane type.
pub trait LaneMask:
    Copy + core::fmt::Debug + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self>
{
}

impl<T> LaneMask for T where T: Copy + core::fmt::Debug + BitAnd<Output = T> + BitOr<Output = T> + Not<Output = T> {}

/// A number type the kernels compute in: one value, or one per lane.
pub trait Lane: LaneArith {
    /// Per-lane booleans.
    type Mask: LaneMask;
    /// Every lane `x`.
    fn splat(x: f32) -> Self;
    /// √max(x, 0) ([`crate::math::safe_sqrt`]).
    fn safe_sqrt(self) -> Self;
    /// √x.
    fn sqrt(self) -> Self;
    /// `self` with the sign of `s`.
    fn copysign(self, s: Self) -> Self;
    /// |self|.
    fn abs(self) -> Self;
    /// `a b - c d` without cancellation: the discriminant of
    /// [`crate::math::quadratic_roots`]. With FMA (x86-64-v3) Kahan's
    /// algorithm, w = c d, e = fma(-c, d, w) (the rounding error of w,
    /// exact), fma(a, b, -w) + e, within 1.5 ulp of the exact value
    /// (Jeannerod, Louvet and Muller 2013); without it, in f64 from the f32
    /// operands (both products exact, one rounding in the difference)
    /// rounded to f32. Every width takes the same form in a build, so the
    /// lanes stay bit-identical to the scalar form. The FMA form is NaN
    /// where a product overflows f32 (∞ - ∞), where the f64 form rounds the
    /// difference; the quadratics then report no root. The cone's and the
    /// hyperboloid's products are of the order of |x|² for scene distances
    /// |x| (1e10 at the extreme matrix's scale 1e5; the toroid's are in
    /// units of its size), so this needs distances near 1e19.
    fn diff_of_products(a: Self, b: Self, c: Self, d: Self) -> Self;
    /// `a b + c`: with FMA (x86-64-v3) in one rounding, else two; every
    /// width takes the same form in a build, so the lanes stay bit-identical
    /// to the scalar form (the polynomial of [`crate::math::exp_lanes`]).
    fn mul_add(a: Self, b: Self, c: Self) -> Self;
    /// `self == o`, false for NaN.
    fn eq(self, o: Self) -> Self::Mask;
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
    /// [`Lane::select`] for a search's state kept in an array indexed by a
    /// loop variable (`a[k] = select(m, x, a[k])`). The 8-wide form is the
    /// bitwise select there: with the variable blend of its `select`, the
    /// compiler turns such an update into a masked store (`vmaskmovps`),
    /// which on AMD cores costs more than the blend saves (measured in
    /// `bracketed_lanes`, the toroid's root search: 15% slower).
    #[inline(always)]
    fn select_state(m: Self::Mask, a: Self, b: Self) -> Self {
        Self::select(m, a, b)
    }
    /// Per lane, `self` where `m`, else NaN: the kernels' "no root" (the
    /// NaN's bits are unspecified). The 8-wide form is `self | !m` (a mask
    /// lane is all ones or all zeros, and all ones is a NaN), two logic
    /// operations instead of a variable blend.
    #[inline(always)]
    fn or_nan(self, m: Self::Mask) -> Self {
        Self::select(m, self, Self::splat(f32::NAN))
    }
    /// Per lane, `self` where `lo < self < hi`, else NaN (also where any of
    /// them is NaN): the kernels' interval test of a root. The 8-wide form
    /// with AVX forms the complement in two unordered compares
    /// (`!(self > lo)`, `!(self < hi)`) and ors it into `self`.
    #[inline(always)]
    fn within(self, lo: Self, hi: Self) -> Self {
        self.or_nan(self.gt(lo) & self.lt(hi))
    }
    /// Whether any lane of `m` is true (kernels skip work no lane needs).
    fn any(m: Self::Mask) -> bool;
    /// 2^n for each lane's integral n in [-126, 127] (exact: the exponent
    /// field set from n), 0 for n = -127; [`crate::math::exp_lanes`]' scaling.
    fn pow2i(self) -> Self;
    /// [`max`]: `select(a > b, a, b)`. The 8-wide form is x86's `maxps`,
    /// which is that select bit for bit (NaN and ±0 included) in one
    /// instruction instead of a compare and a variable blend.
    #[inline(always)]
    fn max_sel(a: Self, b: Self) -> Self {
        Self::select(a.gt(b), a, b)
    }
    /// [`min`]: `select(a < b, a, b)` (`minps` in the 8-wide form).
    #[inline(always)]
    fn min_sel(a: Self, b: Self) -> Self {
        Self::select(a.lt(b), a, b)
    }
}

/// `a b + c` with one rounding (the FMA instruction), for
/// [`Lane::diff_of_products`] and [`Lane::mul_add`] of the scalar lane.
/// (core has no `f32::mul_add`, and libm's `fmaf` dispatches at run time
/// through a function pointer.)
#[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
#[inline(always)]
#[allow(unsafe_code)]
fn fma32(a: f32, b: f32, c: f32) -> f32 {
    use core::arch::x86_64::{_mm_cvtss_f32, _mm_fmadd_ss, _mm_set_ss};
    // SAFETY: the intrinsics need SSE and FMA, which this build enables for
    // every CPU it runs on (the cfg above: the target features of the
    // build, not of a run-time check).
    unsafe { _mm_cvtss_f32(_mm_fmadd_ss(_mm_set_ss(a), _mm_set_ss(b), _mm_set_ss(c))) }
}

/// The comparisons of a one-value lane type (`f32` as [`Lane`], `f64` as
/// [`Real`]): IEEE's, false where either side is NaN.
macro_rules! scalar_compares {
    () => {
        #[inline(always)]
        fn eq(self, o: Self) -> bool {
            self == o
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
    };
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
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn diff_of_products(a: f32, b: f32, c: f32, d: f32) -> f32 {
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            let w = c * d;
            fma32(a, b, -w) + fma32(-c, d, w)
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            ((a as f64) * (b as f64) - (c as f64) * (d as f64)) as f32
        }
    }
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            fma32(a, b, c)
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            a * b + c
        }
    }
    scalar_compares!();
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn pow2i(self) -> Self {
        f32::from_bits(((self as i32 + 127) as u32) << 23)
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

/// A ray segment in lanes of `L`, the input of every intersection kernel:
/// `o + s d` (unit `d`) for `s` in the open interval (`s_min`, `s_max`).
#[derive(Clone, Copy, Debug)]
pub struct RayLanes<L> {
    /// Origins.
    pub o: V3<L>,
    /// Unit directions.
    pub d: V3<L>,
    /// Interval starts.
    pub s_min: L,
    /// Interval ends.
    pub s_max: L,
}

impl RayLanes<f32> {
    /// The scalar kernels' ray: one lane.
    #[inline(always)]
    pub fn one(o: crate::Vec3, d: crate::Vec3, s_min: f32, s_max: f32) -> Self {
        RayLanes {
            o: splat3(o),
            d: splat3(d),
            s_min,
            s_max,
        }
    }
}

/// A glam vector as lanes of `L` (every lane the same).
#[inline(always)]
pub fn splat3<L: Lane>(v: crate::Vec3) -> V3<L> {
    [L::splat(v.x), L::splat(v.y), L::splat(v.z)]
}

/// |a|² as `dot(a, a)`.
#[inline(always)]
pub fn length_squared<L: Lane>(a: V3<L>) -> L {
    dot(a, a)
}

/// |a| (glam's `Vec3::length`: the square root of `dot(a, a)`).
#[inline(always)]
pub fn length<L: Lane>(a: V3<L>) -> L {
    dot(a, a).sqrt()
}

/// Whether `x` is finite (neither infinite nor NaN).
#[inline(always)]
pub fn is_finite<L: Lane>(x: L) -> L::Mask {
    // |x| < ∞ is false for NaN and both infinities.
    x.abs().lt(L::splat(f32::INFINITY))
}

/// `select(a > b, a, b)`: the larger of `a` and `b`; `b` where `a` is NaN
/// (a NaN `b` is kept, unlike `f32::max`).
#[inline(always)]
pub fn max<L: Lane>(a: L, b: L) -> L {
    L::max_sel(a, b)
}

/// The smaller of `a` and `b`: `select(a < b, a, b)` (NaN handling as [`max`]).
#[inline(always)]
pub fn min<L: Lane>(a: L, b: L) -> L {
    L::min_sel(a, b)
}

/// `[f(a[0]), f(a[1])]`, always inlined: the kernels' per-root steps
/// (`array::map` is not always inlined into the packet kernels, and an
/// out-of-line closure call per root costs the 8-lane form most).
#[inline(always)]
pub fn map2<T: Copy, U>(a: [T; 2], mut f: impl FnMut(T) -> U) -> [U; 2] {
    [f(a[0]), f(a[1])]
}

/// NaN in every lane: the kernels' "no root".
#[inline(always)]
pub fn nan<L: Lane>() -> L {
    L::splat(f32::NAN)
}

/// A 3-vector at the scalar width as a glam vector.
#[inline(always)]
pub fn vec3(v: V3<f32>) -> crate::Vec3 {
    crate::Vec3::new(v[0], v[1], v[2])
}

/// `-a`.
#[inline(always)]
pub fn neg<L: Lane>(a: V3<L>) -> V3<L> {
    [-a[0], -a[1], -a[2]]
}

/// A number type of either precision, one value or one per lane: the
/// arithmetic of the toroid's root isolation
/// ([`crate::estimator::toroid::isolate_lanes`]), which runs in f32 lanes
/// (every [`Lane`]) and in f64 ones (`f64` here, `psurf-simd`'s 4-wide
/// type), and of its f64 refinement
/// ([`crate::estimator::toroid::Meridian::refine_lanes`]). One formula at
/// two widths, as for [`Lane`]: each precision's forms are bit-identical
/// across its widths (IEEE's correctly rounded operations; `mul_add` and
/// `diff_of_products` take FMA in every width of a build or in none).
pub trait Real: LaneArith {
    /// Per-lane booleans.
    type Mask: LaneMask;
    /// The precision's machine epsilon.
    const EPSILON: f64;
    /// The precision's smallest positive normal number.
    const MIN_POSITIVE: f64;
    /// Every lane `x`, rounded to the precision.
    fn real(x: f64) -> Self;
    /// √x (NaN below 0).
    fn sqrt(self) -> Self;
    /// √max(x, 0).
    fn safe_sqrt(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// `self` with the sign of `s`.
    fn copysign(self, s: Self) -> Self;
    /// `a b + c` ([`Lane::mul_add`]).
    fn mul_add(a: Self, b: Self, c: Self) -> Self;
    /// `a b - c d` without cancellation ([`Lane::diff_of_products`]).
    fn diff_of_products(a: Self, b: Self, c: Self, d: Self) -> Self;
    /// `self == o` (false where either is NaN).
    fn eq(self, o: Self) -> Self::Mask;
    /// `self > o` (false where either is NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// `self < o` (false where either is NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// `self >= o` (false where either is NaN).
    fn ge(self, o: Self) -> Self::Mask;
    /// `self <= o` (false where either is NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// Where `self` is NaN.
    fn is_nan(self) -> Self::Mask;
    /// Per lane `a` where `m` is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// [`Lane::select_state`].
    fn select_state(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `self` where `m`, else NaN ([`Lane::or_nan`]).
    fn or_nan(self, m: Self::Mask) -> Self;
    /// Whether any lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// `select(a > b, a, b)` ([`max`]).
    fn max(a: Self, b: Self) -> Self;
    /// `select(a < b, a, b)` ([`min`]).
    fn min(a: Self, b: Self) -> Self;
}

impl<L: Lane> Real for L {
    type Mask = L::Mask;
    const EPSILON: f64 = f32::EPSILON as f64;
    const MIN_POSITIVE: f64 = f32::MIN_POSITIVE as f64;
    #[inline(always)]
    fn real(x: f64) -> Self {
        L::splat(x as f32)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Lane::sqrt(self)
    }
    #[inline(always)]
    fn safe_sqrt(self) -> Self {
        Lane::safe_sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Lane::abs(self)
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        Lane::copysign(self, s)
    }
    #[inline(always)]
    fn mul_add(a: Self, b: Self, c: Self) -> Self {
        Lane::mul_add(a, b, c)
    }
    #[inline(always)]
    fn diff_of_products(a: Self, b: Self, c: Self, d: Self) -> Self {
        Lane::diff_of_products(a, b, c, d)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self::Mask {
        Lane::eq(self, o)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        Lane::gt(self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        Lane::lt(self, o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        Lane::ge(self, o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self::Mask {
        Lane::le(self, o)
    }
    #[inline(always)]
    fn is_nan(self) -> Self::Mask {
        !Lane::eq(self, self)
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Lane::select(m, a, b)
    }
    #[inline(always)]
    fn select_state(m: Self::Mask, a: Self, b: Self) -> Self {
        Lane::select_state(m, a, b)
    }
    #[inline(always)]
    fn or_nan(self, m: Self::Mask) -> Self {
        Lane::or_nan(self, m)
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        <L as Lane>::any(m)
    }
    #[inline(always)]
    fn max(a: Self, b: Self) -> Self {
        Lane::max_sel(a, b)
    }
    #[inline(always)]
    fn min(a: Self, b: Self) -> Self {
        Lane::min_sel(a, b)
    }
}

/// `a b + c` in f64 with one rounding (the FMA instruction), for
/// [`Real::mul_add`] and [`Real::diff_of_products`] of the f64 lane.
#[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
#[inline(always)]
#[allow(unsafe_code)]
fn fma64(a: f64, b: f64, c: f64) -> f64 {
    use core::arch::x86_64::{_mm_cvtsd_f64, _mm_fmadd_sd, _mm_set_sd};
    // SAFETY: as `fma32`: the build enables SSE2 and FMA for every CPU it
    // runs on.
    unsafe { _mm_cvtsd_f64(_mm_fmadd_sd(_mm_set_sd(a), _mm_set_sd(b), _mm_set_sd(c))) }
}

impl Real for f64 {
    type Mask = bool;
    const EPSILON: f64 = f64::EPSILON;
    const MIN_POSITIVE: f64 = f64::MIN_POSITIVE;
    #[inline(always)]
    fn real(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        crate::math::sqrt64(self)
    }
    #[inline(always)]
    fn safe_sqrt(self) -> Self {
        // max(x, 0) as a select: 0 for NaN and -0 (the 4-wide form's `maxpd`).
        crate::math::sqrt64(if self > 0.0 { self } else { 0.0 })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        f64::copysign(self, s)
    }
    #[inline(always)]
    fn mul_add(a: f64, b: f64, c: f64) -> f64 {
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            fma64(a, b, c)
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            a * b + c
        }
    }
    #[inline(always)]
    fn diff_of_products(a: f64, b: f64, c: f64, d: f64) -> f64 {
        // Kahan's algorithm with FMA; without it the plain difference (f64
        // has no wider type at hand; the quadratic's discriminant then
        // carries ε (b² + |a c|) instead of 1.5 ulp).
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            let w = c * d;
            fma64(a, b, -w) + fma64(-c, d, w)
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            a * b - c * d
        }
    }
    scalar_compares!();
    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn select_state(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn or_nan(self, m: bool) -> Self {
        if m { self } else { f64::NAN }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn max(a: Self, b: Self) -> Self {
        if a > b { a } else { b }
    }
    #[inline(always)]
    fn min(a: Self, b: Self) -> Self {
        if a < b { a } else { b }
    }
}

/// Two values of `T` side by side as one lane type (two 4-wide f64 halves
/// as 8 f64 lanes): every operation runs on both, so their dependency
/// chains interleave where a search or refinement on one of them would
/// wait on its own latency. Each half is what `T` gives on its own.
#[derive(Clone, Copy, Debug)]
pub struct Pair<T>(pub T, pub T);

macro_rules! pair_ops {
    ($($tr:ident $f:ident),*) => {
        $(impl<T: $tr<Output = T>> $tr for Pair<T> {
            type Output = Pair<T>;
            #[inline(always)]
            fn $f(self, o: Pair<T>) -> Pair<T> {
                Pair(self.0.$f(o.0), self.1.$f(o.1))
            }
        })*
    };
}
pair_ops!(Add add, Sub sub, Mul mul, Div div, BitAnd bitand, BitOr bitor);

impl<T: Neg<Output = T>> Neg for Pair<T> {
    type Output = Pair<T>;
    #[inline(always)]
    fn neg(self) -> Pair<T> {
        Pair(-self.0, -self.1)
    }
}

impl<T: Not<Output = T>> Not for Pair<T> {
    type Output = Pair<T>;
    #[inline(always)]
    fn not(self) -> Pair<T> {
        Pair(!self.0, !self.1)
    }
}

impl<T: Real> Real for Pair<T> {
    type Mask = Pair<T::Mask>;
    const EPSILON: f64 = T::EPSILON;
    const MIN_POSITIVE: f64 = T::MIN_POSITIVE;
    #[inline(always)]
    fn real(x: f64) -> Self {
        Pair(T::real(x), T::real(x))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn safe_sqrt(self) -> Self {
        Pair(self.0.safe_sqrt(), self.1.safe_sqrt())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pair(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        Pair(self.0.copysign(s.0), self.1.copysign(s.1))
    }
    #[inline(always)]
    fn mul_add(a: Self, b: Self, c: Self) -> Self {
        Pair(T::mul_add(a.0, b.0, c.0), T::mul_add(a.1, b.1, c.1))
    }
    #[inline(always)]
    fn diff_of_products(a: Self, b: Self, c: Self, d: Self) -> Self {
        Pair(
            T::diff_of_products(a.0, b.0, c.0, d.0),
            T::diff_of_products(a.1, b.1, c.1, d.1),
        )
    }
    #[inline(always)]
    fn eq(self, o: Self) -> Self::Mask {
        Pair(self.0.eq(o.0), self.1.eq(o.1))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        Pair(self.0.gt(o.0), self.1.gt(o.1))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        Pair(self.0.lt(o.0), self.1.lt(o.1))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        Pair(self.0.ge(o.0), self.1.ge(o.1))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self::Mask {
        Pair(self.0.le(o.0), self.1.le(o.1))
    }
    #[inline(always)]
    fn is_nan(self) -> Self::Mask {
        Pair(self.0.is_nan(), self.1.is_nan())
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Pair(T::select(m.0, a.0, b.0), T::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn select_state(m: Self::Mask, a: Self, b: Self) -> Self {
        Pair(T::select_state(m.0, a.0, b.0), T::select_state(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn or_nan(self, m: Self::Mask) -> Self {
        Pair(self.0.or_nan(m.0), self.1.or_nan(m.1))
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        T::any(m.0 | m.1)
    }
    #[inline(always)]
    fn max(a: Self, b: Self) -> Self {
        Pair(T::max(a.0, b.0), T::max(a.1, b.1))
    }
    #[inline(always)]
    fn min(a: Self, b: Self) -> Self {
        Pair(T::min(a.0, b.0), T::min(a.1, b.1))
    }
}

/// The dot product of f64 lanes, summed left to right as glam's `DVec3::dot`.
#[inline(always)]
pub fn dot64<L: Real>(a: [L; 3], b: [L; 3]) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Which of a packet's 8 lanes a step covers: bit `l` set, lane `l` in the
/// set. The lanes' own masks ([`Lane::Mask`]) are lane vectors; this is
/// their summary, what a packet kernel hands on (live lanes, lanes with a
/// crossing, lanes whose shadow ray is blocked). Bits 8 and up are always
/// clear (held in a `u32`, the width of a SIMD compare's bitmask).
#[derive(Clone, Copy, Default, PartialEq, Eq)]
#[repr(transparent)]
pub struct LaneSet(u32);

impl LaneSet {
    /// No lane.
    pub const NONE: LaneSet = LaneSet(0);
    /// All 8 lanes.
    pub const ALL: LaneSet = LaneSet(0xff);

    /// The lanes of bits 0..8 of `bits` (a SIMD compare's bitmask); higher
    /// bits are dropped.
    #[inline(always)]
    pub const fn from_bits(bits: u32) -> LaneSet {
        LaneSet(bits & 0xff)
    }

    /// Lane `l` alone (`l` < 8).
    #[inline(always)]
    pub const fn lane(l: usize) -> LaneSet {
        LaneSet(1 << l)
    }

    /// Bit `l` set where lane `l` is in the set.
    #[inline(always)]
    pub const fn bits(self) -> u32 {
        self.0
    }

    /// Whether no lane is in the set.
    #[inline(always)]
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether some lane is in the set.
    #[inline(always)]
    pub const fn any(self) -> bool {
        self.0 != 0
    }

    /// How many lanes are in the set.
    #[inline(always)]
    pub const fn count(self) -> u32 {
        self.0.count_ones()
    }

    /// Whether lane `l` is in the set.
    #[inline(always)]
    pub const fn contains(self, l: usize) -> bool {
        self.0 >> l & 1 != 0
    }

    /// The lowest lane in the set.
    #[inline(always)]
    pub const fn lowest(self) -> Option<usize> {
        if self.0 == 0 {
            None
        } else {
            Some(self.0.trailing_zeros() as usize)
        }
    }

    /// Adds lane `l`.
    #[inline(always)]
    pub fn insert(&mut self, l: usize) {
        self.0 |= 1 << l;
    }

    /// Takes lane `l` out.
    #[inline(always)]
    pub fn remove(&mut self, l: usize) {
        self.0 &= !(1 << l);
    }

    /// Calls `f` for every lane in the set, lowest first.
    #[inline(always)]
    pub fn for_each(self, f: impl FnMut(usize)) {
        self.into_iter().for_each(f);
    }
}

impl core::fmt::Debug for LaneSet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "LaneSet({:#010b})", self.0)
    }
}

/// The lanes of a set, lowest first.
#[derive(Clone, Copy, Debug)]
pub struct LaneIter(u32);

impl Iterator for LaneIter {
    type Item = usize;

    #[inline(always)]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let l = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(l)
    }
}

impl IntoIterator for LaneSet {
    type Item = usize;
    type IntoIter = LaneIter;

    #[inline(always)]
    fn into_iter(self) -> LaneIter {
        LaneIter(self.0)
    }
}

impl BitAnd for LaneSet {
    type Output = LaneSet;
    #[inline(always)]
    fn bitand(self, o: LaneSet) -> LaneSet {
        LaneSet(self.0 & o.0)
    }
}

impl BitOr for LaneSet {
    type Output = LaneSet;
    #[inline(always)]
    fn bitor(self, o: LaneSet) -> LaneSet {
        LaneSet(self.0 | o.0)
    }
}

impl Not for LaneSet {
    type Output = LaneSet;
    #[inline(always)]
    fn not(self) -> LaneSet {
        LaneSet(!self.0 & 0xff)
    }
}

impl core::ops::BitAndAssign for LaneSet {
    #[inline(always)]
    fn bitand_assign(&mut self, o: LaneSet) {
        self.0 &= o.0;
    }
}

impl core::ops::BitOrAssign for LaneSet {
    #[inline(always)]
    fn bitor_assign(&mut self, o: LaneSet) {
        self.0 |= o.0;
    }
}

#[cfg(test)]
mod lane_set_tests {
    use super::LaneSet;

    #[test]
    fn lane_sets_visit_their_lanes_in_order() {
        for bits in 0..256u32 {
            let set = LaneSet::from_bits(bits | 0x300);
            let want: alloc::vec::Vec<usize> = (0..8).filter(|l| bits >> l & 1 == 1).collect();
            let got: alloc::vec::Vec<usize> = set.into_iter().collect();
            assert_eq!(got, want, "{bits:#x}: iterated");
            let mut each = alloc::vec::Vec::new();
            set.for_each(|l| each.push(l));
            assert_eq!(each, want, "{bits:#x}: for_each");
            assert_eq!(set.bits(), bits, "{bits:#x}: bits 8 and up are dropped");
            assert_eq!(set.count() as usize, want.len());
            assert_eq!(set.lowest(), want.first().copied());
            assert_eq!(set.is_empty(), want.is_empty());
            assert_eq!(
                (!set).bits(),
                !bits & 0xff,
                "{bits:#x}: the complement stays within 8 lanes"
            );
            for l in 0..8 {
                assert_eq!(set.contains(l), want.contains(&l));
                let mut s = set;
                s.remove(l);
                assert!(!s.contains(l));
                s.insert(l);
                assert!(s.contains(l));
                assert_eq!(s, set | LaneSet::lane(l));
                assert_eq!(
                    set & LaneSet::lane(l),
                    if set.contains(l) {
                        LaneSet::lane(l)
                    } else {
                        LaneSet::NONE
                    }
                );
            }
        }
        assert_eq!(!LaneSet::NONE, LaneSet::ALL);
    }
}
