//! The only module that calls transcendental functions.
//!
//! With the `std` feature the primitives' own methods are used; without it,
//! `libm`. Everything else in core calls these wrappers, so the crate builds
//! for bare-metal targets. The lane kernels' exponentials are psurf's own,
//! written over [`Lane`] ([`exp_lanes`], [`exp_m1_lanes`]).

/// Defines each wrapper twice: with the primitive's std method, and with libm.
macro_rules! shim {
    ($($(#[$doc:meta])* fn $name:ident() -> $ret:ty = $std:ident / $libm:ident;)*) => {
        $(
            $(#[$doc])*
            #[cfg(feature = "std")]
            #[inline]
            pub fn $name(x: f32) -> $ret {
                x.$std()
            }
            $(#[$doc])*
            #[cfg(not(feature = "std"))]
            #[inline]
            pub fn $name(x: f32) -> $ret {
                libm::$libm(x)
            }
        )*
    };
}

shim! {
    /// Square root.
    fn sqrt() -> f32 = sqrt / sqrtf;
    /// e^x (the C library's; lane code calls [`exp_lanes`]).
    fn exp() -> f32 = exp / expf;
    /// e^x - 1, accurate for small x (lane code calls [`exp_m1_lanes`]).
    fn exp_m1() -> f32 = exp_m1 / expm1f;
    /// Natural logarithm.
    fn ln() -> f32 = ln / logf;
    /// (sin x, cos x).
    fn sin_cos() -> (f32, f32) = sin_cos / sincosf;
    /// Tangent.
    fn tan() -> f32 = tan / tanf;
}

/// ln(1 + x), accurate for small x: ln(y) · x / (y - 1) with y = 1 + x
/// rounded, where the factor x / (y - 1) cancels the rounding of the sum
/// (Goldberg, "What every computer scientist should know about
/// floating-point arithmetic", 1991, theorem 4): within a few ulps given
/// [`ln`]'s accuracy. One logarithm and a division, about 3x faster than the
/// C library's `log1pf` in the free-flight samplers that call it per segment.
#[inline]
pub fn ln_1p(x: f32) -> f32 {
    let y = 1.0 + x;
    let d = y - 1.0;
    if d == 0.0 {
        // |x| below half an ulp of 1 (or ±0): ln(1 + x) = x to f32 precision.
        x
    } else if y == f32::INFINITY {
        y
    } else {
        ln(y) * (x / d)
    }
}

/// atan2(y, x).
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    #[cfg(feature = "std")]
    {
        y.atan2(x)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::atan2f(y, x)
    }
}

use crate::Vec3;
use crate::lanes::{Lane, V3, add, cross, dot, is_finite, length, max, min, scale, splat3, sub};

/// π as f32.
pub const PI: f32 = core::f32::consts::PI;
/// 1/π.
pub const INV_PI: f32 = core::f32::consts::FRAC_1_PI;
/// 1/(4π).
pub const INV_4PI: f32 = 0.25 * core::f32::consts::FRAC_1_PI;

/// `sqrt(max(x, 0))`: a square root that tolerates tiny negative rounding errors.
#[inline]
pub fn safe_sqrt(x: f32) -> f32 {
    sqrt(x.max(0.0))
}

/// Rotation about a unit axis by the angle with the given cosine and sine (Rodrigues).
#[derive(Clone, Copy, Debug)]
pub struct Spin {
    /// Unit axis.
    pub axis: Vec3,
    /// cos Δ.
    pub cos: f32,
    /// sin Δ.
    pub sin: f32,
}

impl Spin {
    /// The spin about `axis` that takes the direction of `from`'s part
    /// perpendicular to the axis to that of `to`'s; `None` if either is on the axis.
    #[inline]
    pub fn between(axis: Vec3, from: Vec3, to: Vec3) -> Option<Spin> {
        let (cos, sin, ok) = spin_between_lanes::<f32>(axis, splat3(from), splat3(to));
        ok.then_some(Spin { axis, cos, sin })
    }

    /// The rotated vector.
    #[inline]
    pub fn apply(&self, v: Vec3) -> Vec3 {
        crate::lanes::vec3(spin_apply_lanes(self.axis, self.cos, self.sin, splat3(v)))
    }
}

/// [`Spin::between`] in lanes of `L`: (cos, sin, whether neither vector is
/// on the axis).
#[inline(always)]
pub fn spin_between_lanes<L: Lane>(axis: Vec3, from: V3<L>, to: V3<L>) -> (L, L, L::Mask) {
    let a = splat3(axis);
    let u = sub(from, scale(a, dot(from, a)));
    let w = sub(to, scale(a, dot(to, a)));
    let norm = length(u) * length(w);
    let ok = norm.gt(L::splat(0.0)) & is_finite(norm);
    (dot(u, w) / norm, dot(a, cross(u, w)) / norm, ok)
}

/// [`Spin::apply`] in lanes of `L` (Rodrigues).
#[inline(always)]
pub fn spin_apply_lanes<L: Lane>(axis: Vec3, cos: L, sin: L, v: V3<L>) -> V3<L> {
    let a = splat3(axis);
    let one = L::splat(1.0);
    add(
        add(scale(v, cos), scale(cross(a, v), sin)),
        scale(a, dot(a, v) * (one - cos)),
    )
}

/// The arguments of [`exp_lanes`] are clamped to [`EXP_LO`, `EXP_HI`]:
/// e^x is 0 below (from x = -87.68 on, n = -127 and 2^n is 0), ∞ above
/// (from x = 88.7228 on, the product overflows), NaN stays NaN.
const EXP_LO: f32 = -88.0;
/// See [`EXP_LO`].
const EXP_HI: f32 = 89.0;
/// Below this, e^x - 1 rounds to -1 (e^-30 = 9e-14 is far below half an
/// ulp of 1, 6e-8), so [`exp_m1_lanes`] clamps its arguments there.
const EXP_M1_LO: f32 = -30.0;

/// e^x in lanes of `L` (one formula, two widths: the lanes of the packet
/// kernels' transmittances and MIS weights, and their scalar forms). Cody
/// and Waite's reduction x = n ln 2 + r, |r| ≤ ln 2 / 2, and Cephes'
/// degree-5 polynomial for e^r - 1 - r (Moshier's `expf`), evaluated by
/// Estrin's scheme in [`Lane::mul_add`] steps (FMA where the build has it),
/// then e^x = 2^n (1 + m), m = e^r - 1, as fma(2^n, m, 2^n): within 1.05 ulp
/// of the exact value over the normal range (tested against f64). 0 from
/// x = -87.68 on (n = -127; the exact values there are below 8.3e-39), ∞
/// from ln(f32::MAX) = 88.7228 on, NaN for NaN, by the arithmetic itself:
/// no special-case selects. With FMA no intermediate is subnormal (without
/// it, 2^n m is, for n near -126), and a result only for x in [-87.68,
/// -87.34): on Intel cores each subnormal result or operand costs a
/// microcode assist. It replaces a per-lane call of the C library's `expf`
/// (which the scalar code outside the lane kernels keeps, [`exp`]); its
/// scalar form's latency is 14.8 ns against the C library's 11.4 ns on the
/// Intel Xeon (a dependent chain of calls).
#[inline(always)]
pub fn exp_lanes<L: Lane>(x: L) -> L {
    let (s, m) = exp_parts(x, EXP_LO);
    // With FMA, 2^n m + 2^n in one rounding: 2^n (1 + m) rounded, as 2^n
    // scales without rounding (and without FMA the same but where 2^n m
    // is subnormal).
    L::mul_add(s, m, s)
}

/// e^x - 1 in lanes of `L`, accurate for small x: 2^n - 1 + 2^n m with the
/// terms of [`exp_lanes`] (for |x| ≤ ln 2 / 2, n = 0 and it is m itself,
/// r + r² p(r), without cancellation), within 1.6 ulp (tested against
/// f64); -1 below -30 (its arguments are clamped there, so 2^n ≥ 2^-44
/// and 2^n m is never subnormal), ∞ from 88.7228 on, NaN for NaN.
#[inline(always)]
pub fn exp_m1_lanes<L: Lane>(x: L) -> L {
    let (s, m) = exp_parts(x, EXP_M1_LO);
    L::mul_add(s, m, s - L::splat(1.0))
}

/// 2^n and m = e^r - 1 of [`exp_lanes`]' reduction of x clamped to
/// [`lo`, [`EXP_HI`]] (NaN kept), e^x = 2^n (1 + m). n = 128 (x above
/// 88.376) is taken as 2^127 and 2 (1 + m) - 1.
#[inline(always)]
fn exp_parts<L: Lane>(x: L, lo: f32) -> (L, L) {
    let one = L::splat(1.0);
    // min(hi, max(lo, x)): `lanes::max` and `min` keep their second operand
    // where a comparison fails, so a NaN x stays NaN.
    let x = min(L::splat(EXP_HI), max(L::splat(lo), x));
    // n = round(x / ln 2), to nearest even by the 1.5 2^23 shift (any
    // integer within a rounding of x / ln 2 keeps |r| ≤ ln 2 / 2 + ε).
    let fma = L::mul_add;
    let shift = L::splat(12_582_912.0);
    let n = fma(x, L::splat(core::f32::consts::LOG2_E), shift) - shift;
    // r = x - n ln 2 with ln 2 in two parts (n C1 is exact).
    let r = fma(n, L::splat(-0.693_359_4), x);
    let r = fma(n, L::splat(2.121_944_4e-4), r);
    // p(r) = Σ a_k r^k by Estrin's scheme (three dependent steps, where
    // Horner's takes five: the scalar form's latency is what its callers wait on).
    let a = |k: f32| L::splat(k);
    let r2 = r * r;
    let p01 = fma(a(1.666_666_6e-1), r, a(5.0e-1));
    let p23 = fma(a(8.333_452e-3), r, a(4.166_579_6e-2));
    let p45 = fma(a(1.987_569_1e-4), r, a(1.398_199_9e-3));
    let p = fma(p45, r2 * r2, fma(p23, r2, p01));
    let m = fma(r2, p, r);
    let big = n.gt(L::splat(127.0));
    let m = L::select(big, fma(m, L::splat(2.0), one), m);
    let n = L::select(big, n - one, n);
    (n.pow2i(), m)
}

/// `exp(-x)` per channel; one exponential where the channels are equal
/// (gray media: the same values, a third of the cost).
#[inline]
pub fn exp_neg(v: Vec3) -> Vec3 {
    if v.x == v.y && v.y == v.z {
        Vec3::splat(exp(-v.x))
    } else {
        Vec3::new(exp(-v.x), exp(-v.y), exp(-v.z))
    }
}

/// An orthonormal frame `(e1, e2)` perpendicular to the unit vector `n`
/// (Duff et al. 2017, branchless and continuous except at one meridian).
#[inline]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The direction at polar angle θ about `axis` and azimuth φ, from `1 - cos θ`,
/// `1 + cos θ` (both given, so that sin θ stays accurate near θ = 0 and θ = π) and φ.
#[inline]
pub fn spherical_about(axis: Vec3, one_minus_cos: f32, one_plus_cos: f32, phi: f32) -> Vec3 {
    let cos = if one_minus_cos < one_plus_cos {
        1.0 - one_minus_cos
    } else {
        one_plus_cos - 1.0
    };
    let sin = safe_sqrt(one_minus_cos * one_plus_cos);
    let (e1, e2) = orthonormal_basis(axis);
    let (sp, cp) = sin_cos(phi);
    (axis * cos + (e1 * cp + e2 * sp) * sin).normalize()
}

/// The largest absolute coordinate, used to scale ray-spawn offsets.
#[inline]
pub fn max_abs(p: Vec3) -> f32 {
    p.abs().max_element()
}

/// Relative distance by which rays leaving a surface are offset: a few
/// thousand f32 ulps of the hit point's magnitude, far above the intersection
/// error and far below any feature of a scene at that scale.
pub const SPAWN_EPS: f32 = 2.0e-5;

/// The offset for rays leaving a surface at `p`.
#[inline]
pub fn spawn_offset(p: Vec3) -> f32 {
    SPAWN_EPS * max_abs(p).max(1.0e-30)
}

/// The real roots of `a x² + 2 b x + c = 0` (note the half linear
/// coefficient), as `[r0, r1]` with NaN for a missing root.
///
/// The discriminant `b² - a c` is formed in f64 from the f32 coefficients, in
/// which both products are exact, so it is correctly rounded: no cancellation
/// when the roots are close (tangent rays). The roots are then
/// `q / a` and `c / q` with `q = -(b + sign(b) sqrt(disc))`, which never
/// subtracts nearly equal numbers. When `a` is zero or tiny (the degree drops,
/// e.g. a ray parallel to a cone's generator) `q / a` is huge or infinite and
/// `c / q` is still the accurate finite root; callers range-check both.
#[inline]
pub fn quadratic_roots(a: f32, b: f32, c: f32) -> [f32; 2] {
    quadratic_roots_lanes(a, b, c)
}

/// [`quadratic_roots`] in lanes of `L` (one formula for the scalar and the
/// packet kernels; f32 lanes, or f64 ones for the toroid's thin meridians).
/// In f32 without FMA the f64 discriminant is rounded to f32 before its
/// sign test, which keeps the sign (a positive value below f32's range
/// becomes 0).
#[inline(always)]
pub fn quadratic_roots_lanes<L: crate::lanes::Real>(a: L, b: L, c: L) -> [L; 2] {
    let disc = L::diff_of_products(b, b, a, c);
    let ok = disc.ge(L::real(0.0));
    let root = disc.safe_sqrt();
    let q = -(b + root.copysign(b));
    crate::lanes::map2([q / a, c / q], |r| r.or_nan(ok))
}

/// [`quadratic_roots`] in f64: the real roots of `a x² + 2 b x + c = 0` as
/// `[q / a, c / q]`, q = -(b + sign(b) sqrt(b² - a c)), NaN where there are none.
#[inline]
pub fn quadratic_roots64(a: f64, b: f64, c: f64) -> [f64; 2] {
    let disc = b * b - a * c;
    if !(disc >= 0.0) {
        return [f64::NAN; 2];
    }
    let q = -(b + sqrt64(disc).copysign(b));
    [q / a, c / q]
}

/// Square root in f64 (the toroid's quartic is solved in f64).
#[cfg(feature = "std")]
#[inline]
pub fn sqrt64(x: f64) -> f64 {
    x.sqrt()
}

/// Square root in f64 (the toroid's quartic is solved in f64).
#[cfg(not(feature = "std"))]
#[inline]
pub fn sqrt64(x: f64) -> f64 {
    libm::sqrt(x)
}

/// Natural logarithm in f64.
#[inline]
pub fn ln64(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.ln()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::log(x)
    }
}

/// atan2(y, x) in f64.
#[inline]
pub fn atan2_64(y: f64, x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        y.atan2(x)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::atan2(y, x)
    }
}

/// (sin x, cos x) in f64.
#[inline]
pub fn sin_cos64(x: f64) -> (f64, f64) {
    #[cfg(feature = "std")]
    {
        x.sin_cos()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sincos(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`ln_1p`] against f64 over 40 decades of |x| on both sides of 0, at
    /// -1 and past it, and at the ends of the f32 range.
    #[test]
    fn ln_1p_matches_f64() {
        let mut worst = 0.0f64;
        for k in 0..4000 {
            let m = 10f64.powf(-38.0 + 38.0 * k as f64 / 4000.0);
            for x in [m, -m.min(1.0 - 1e-7), 3.7 * m, -0.61 * m, 1e6 * m] {
                let x = x as f32;
                let want = (x as f64).ln_1p();
                let got = ln_1p(x) as f64;
                let err = (got - want).abs() / want.abs().max(f64::MIN_POSITIVE);
                assert!(
                    err < 6e-7,
                    "ln_1p({x:e}) = {got:e}, want {want:e} (relative error {err:e})"
                );
                worst = worst.max(err);
            }
        }
        assert!(worst > 0.0);
        assert_eq!(ln_1p(0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(ln_1p(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(ln_1p(-1.0), f32::NEG_INFINITY);
        assert!(ln_1p(-1.5).is_nan() && ln_1p(f32::NAN).is_nan());
        assert_eq!(ln_1p(f32::INFINITY), f32::INFINITY);
        assert!((ln_1p(f32::MAX) - 88.72284).abs() < 1e-4);
        assert_eq!(ln_1p(1e-45), 1e-45);
    }

    /// The scalar forms under test (the module's own `exp` and `exp_m1`
    /// are the C library's).
    fn exp(x: f32) -> f32 {
        exp_lanes(x)
    }

    fn exp_m1(x: f32) -> f32 {
        exp_m1_lanes(x)
    }

    /// The distance of `y` from the exact value `exact` in units of the f32
    /// spacing at `exact` (2^-149 for subnormal values).
    fn ulps(y: f32, exact: f64) -> f64 {
        let e = exact.abs().max(f32::MIN_POSITIVE as f64);
        let spacing = libm::exp2(libm::floor(libm::log2(e)) - 23.0);
        (y as f64 - exact).abs() / spacing
    }

    /// Every 1 / 4096 and 200 000 random points (stream `seed`) of [-87.3,
    /// 88.7], the normal range of e^x.
    fn normal_range(seed: u64) -> impl Iterator<Item = f32> {
        let mut rng = crate::rng::Rng::new(seed, 0);
        let grid = (0..).map(|i| -87.3 + i as f32 / 4096.0).take_while(|&x| x <= 88.7);
        grid.chain((0..200_000).map(move |_| -87.3 + 176.0 * rng.uniform()))
    }

    /// [`normal_range`]: within 1.05 ulp of f64 `exp` (measured: 1.005, and
    /// 1.012 with FMA); 0 from -87.68 on, subnormal just above, ∞ from 88.73.
    #[test]
    fn exp_is_within_an_ulp_over_the_normal_range() {
        let mut worst = (0.0f64, 0.0f32);
        for x in normal_range(41) {
            let u = ulps(exp(x), libm::exp(x as f64));
            if u > worst.0 {
                worst = (u, x);
            }
        }
        assert!(worst.0 <= 1.05, "exp({}): {} ulp", worst.1, worst.0);
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert_eq!(exp(-87.69), 0.0);
        assert!(exp(-87.34) > 0.0 && exp(-87.34) < f32::MIN_POSITIVE);
        assert_eq!(exp(-1.0e6), 0.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert!(exp(88.72).is_finite() && exp(88.72) > 3.0e38);
        assert_eq!(exp(88.73), f32::INFINITY);
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert!(exp(f32::NAN).is_nan());
    }

    /// `exp_m1` within 1.6 ulp of f64 `expm1` (measured: 1.36, and 1.55
    /// with FMA) on [`normal_range`] and on tiny arguments of both signs
    /// (where e^x - 1 would cancel); -1 below the range, ∞ above it.
    #[test]
    fn exp_m1_is_accurate_for_small_and_large_arguments() {
        let tiny = (0..20_000).flat_map(|i| {
            let x = libm::exp10f(-30.0 + 30.0 * i as f32 / 20_000.0);
            [x, -x]
        });
        let mut worst = (0.0f64, 0.0f32);
        for x in normal_range(43).chain(tiny) {
            let u = ulps(exp_m1(x), libm::expm1(x as f64));
            if u > worst.0 {
                worst = (u, x);
            }
        }
        assert!(worst.0 <= 1.6, "exp_m1({}): {} ulp", worst.1, worst.0);
        assert_eq!(exp_m1(0.0), 0.0);
        assert_eq!(exp_m1(-100.0), -1.0);
        assert_eq!(exp_m1(f32::NEG_INFINITY), -1.0);
        assert_eq!(exp_m1(89.0), f32::INFINITY);
        assert!(exp_m1(f32::NAN).is_nan());
    }
}
