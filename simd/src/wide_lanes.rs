//! The 8-wide [`Lane`]: `wide::f32x8` behind a newtype, so that the
//! intersection kernels of psurf-core, written once over [`Lane`], run on 8
//! rays at a time with the scalar kernels' operations in the same order
//! (lanes equal the scalar results bit for bit; tested).

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};
use psurf_core::lanes::{Lane, LaneSet, Pair, V3};
use wide::{f32x8, f64x4, i32x8};

/// Eight f32 lanes.
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct F8(pub f32x8);

/// Eight lane masks (all-ones or all-zeros per lane).
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct M8(pub f32x8);

/// The operators of a lane newtype `$t` over `wide`'s type and of its mask
/// newtype `$m`: the wrapped type's, lane by lane.
macro_rules! lane_newtype_ops {
    ($t:ident, $m:ident) => {
        impl BitAnd for $m {
            type Output = $m;
            #[inline(always)]
            fn bitand(self, o: $m) -> $m {
                $m(self.0 & o.0)
            }
        }
        impl BitOr for $m {
            type Output = $m;
            #[inline(always)]
            fn bitor(self, o: $m) -> $m {
                $m(self.0 | o.0)
            }
        }
        impl Not for $m {
            type Output = $m;
            #[inline(always)]
            fn not(self) -> $m {
                $m(!self.0)
            }
        }
        lane_newtype_ops!(@bin $t, Add, add, +);
        lane_newtype_ops!(@bin $t, Sub, sub, -);
        lane_newtype_ops!(@bin $t, Mul, mul, *);
        lane_newtype_ops!(@bin $t, Div, div, /);
        impl Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                $t(-self.0)
            }
        }
    };
    (@bin $t:ident, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                $t(self.0 $op o.0)
            }
        }
    };
}
lane_newtype_ops!(F8, M8);

impl M8 {
    /// The lanes that are true.
    #[inline(always)]
    pub fn bits(self) -> LaneSet {
        LaneSet::from_bits(self.0.to_bitmask())
    }
}

impl F8 {
    /// The lanes that hold a number (not NaN): where a kernel's root exists.
    #[inline(always)]
    pub fn numbers(self) -> LaneSet {
        LaneSet::from_bits((!self.0.is_nan()).to_bitmask())
    }
}

/// The comparisons and selects of a lane newtype `$t` over `wide`'s type,
/// with mask newtype `$m` ([`Lane`] for [`F8`], `Real` for [`D4`]): the
/// comparisons are `wide`'s (false where either side is NaN). `select` is,
/// with AVX, the variable blend: a mask lane is all ones or all zeros, so
/// one `vblendvps` equals the bitwise select's three operations. The
/// compiler does not see a compare and a blend as `vmaxps`/`vminps` (the
/// point kernel kept both), so [`Lane::max_sel`] and [`Lane::min_sel`] name
/// those instructions. Without AVX, the bitwise select: `wide`'s SSE2
/// fallback for `select` (xor, and, xor) made the hyperboloid packet kernel
/// 20% slower at the baseline target. `select_state` is the bitwise select
/// ([`Lane::select_state`]), `or_nan` an or with the mask's complement.
macro_rules! wide_selects {
    ($t:ident, $m:ident) => {
        #[inline(always)]
        fn eq(self, o: Self) -> $m {
            $m(self.0.simd_eq(o.0))
        }
        #[inline(always)]
        fn gt(self, o: Self) -> $m {
            $m(self.0.simd_gt(o.0))
        }
        #[inline(always)]
        fn lt(self, o: Self) -> $m {
            $m(self.0.simd_lt(o.0))
        }
        #[inline(always)]
        fn ge(self, o: Self) -> $m {
            $m(self.0.simd_ge(o.0))
        }
        #[inline(always)]
        fn le(self, o: Self) -> $m {
            $m(self.0.simd_le(o.0))
        }
        #[inline(always)]
        fn select(m: $m, a: Self, b: Self) -> Self {
            #[cfg(target_feature = "avx")]
            {
                $t(m.0.select(a.0, b.0))
            }
            #[cfg(not(target_feature = "avx"))]
            {
                $t(m.0.bitselect(a.0, b.0))
            }
        }
        #[inline(always)]
        fn select_state(m: $m, a: Self, b: Self) -> Self {
            $t(m.0.bitselect(a.0, b.0))
        }
        #[inline(always)]
        fn or_nan(self, m: $m) -> Self {
            $t(self.0 | !m.0)
        }
    };
}

impl Lane for F8 {
    type Mask = M8;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        F8(f32x8::splat(x))
    }
    #[inline(always)]
    fn safe_sqrt(self) -> Self {
        // max(x, 0) as f32::max: 0 for NaN (the scalar safe_sqrt's result).
        F8::max_sel(self, F8(f32x8::ZERO)).sqrt()
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F8(self.0.sqrt())
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        let sign = f32x8::splat(-0.0);
        F8(self.0.abs() | (s.0 & sign))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F8(self.0.abs())
    }
    #[inline(always)]
    fn diff_of_products(a: F8, b: F8, c: F8, d: F8) -> F8 {
        // Kahan's algorithm with FMA, as the scalar form: fma(a, b, -w) +
        // fma(-c, d, w), w = c d (vfmsub, vfnmadd: the cone's packet kernel
        // 6-15% faster than with the f64 form below).
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            let w = c.0 * d.0;
            F8(a.0.mul_sub(b.0, w) + c.0.mul_neg_add(d.0, w))
        }
        // Per lane as the scalar form (the loop is vectorized: cvtps2pd, two
        // f64x4 halves).
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            let (a, b, c, d) = (a.0.to_array(), b.0.to_array(), c.0.to_array(), d.0.to_array());
            let mut out = [0.0f32; 8];
            for l in 0..8 {
                out[l] = ((a[l] as f64) * (b[l] as f64) - (c[l] as f64) * (d[l] as f64)) as f32;
            }
            F8(f32x8::from(out))
        }
    }
    #[inline(always)]
    fn mul_add(a: F8, b: F8, c: F8) -> F8 {
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            F8(a.0.mul_add(b.0, c.0))
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            a * b + c
        }
    }
    wide_selects!(F8, M8);
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    #[inline(always)]
    fn within(self, lo: Self, hi: Self) -> Self {
        use safe_arch::{cmp_op, cmp_op_mask_m256, m256};
        let (s, lo, hi) = (m256(self.0.into()), m256(lo.0.into()), m256(hi.0.into()));
        let out = cmp_op_mask_m256::<{ cmp_op!(NotGreaterThanUnordered) }>(s, lo)
            | cmp_op_mask_m256::<{ cmp_op!(NotLessThanUnordered) }>(s, hi);
        F8(f32x8::from((s | out).0))
    }
    #[inline(always)]
    fn any(m: M8) -> bool {
        m.0.any()
    }
    #[inline(always)]
    fn max_sel(a: Self, b: Self) -> Self {
        // maxps(a, b) is `a > b ? a : b` per lane, the trait's select.
        F8(a.0.fast_max(b.0))
    }
    #[inline(always)]
    fn min_sel(a: Self, b: Self) -> Self {
        // minps(a, b) is `a < b ? a : b` per lane.
        F8(a.0.fast_min(b.0))
    }
    #[inline(always)]
    fn pow2i(self) -> Self {
        // The lanes are integers, so any rounding mode converts them exactly.
        let e = (self.0.fast_round_int() + i32x8::splat(127)) << 23u32;
        F8(bytemuck::cast(e))
    }
}

/// Lane `l` of a 3-vector given as one array per component.
#[inline(always)]
pub fn lane3(v: &[[f32; 8]; 3], l: usize) -> psurf_core::Vec3 {
    psurf_core::Vec3::new(v[0][l], v[1][l], v[2][l])
}

/// A 3-vector of lanes as one array per component.
#[inline(always)]
pub fn arrays(v: V3<F8>) -> [[f32; 8]; 3] {
    v.map(lanes)
}

/// The lanes of `x` as an array.
#[inline(always)]
pub fn lanes(x: F8) -> [f32; 8] {
    x.0.to_array()
}

/// Four f64 lanes: the toroid's f64 refinement of 8 lanes runs on two of
/// them ([`psurf_core::lanes::Real`]; `vdivpd`, `vsqrtpd`: IEEE's operations, so each lane
/// equals the scalar f64 code bit for bit).
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct D4(pub f64x4);

/// Four f64 lane masks.
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct MD4(pub f64x4);

lane_newtype_ops!(D4, MD4);

impl MD4 {
    /// Bit `l` set where lane `l` (of 4) is true.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        self.0.to_bitmask()
    }
}

impl psurf_core::lanes::Real for D4 {
    type Mask = MD4;
    const EPSILON: f64 = f64::EPSILON;
    const MIN_POSITIVE: f64 = f64::MIN_POSITIVE;
    #[inline(always)]
    fn real(x: f64) -> Self {
        D4(f64x4::splat(x))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        D4(self.0.sqrt())
    }
    #[inline(always)]
    fn safe_sqrt(self) -> Self {
        // max(x, 0) as `maxpd`: 0 for NaN and -0, as the f64 lane's select.
        D4(self.0.fast_max(f64x4::ZERO).sqrt())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        D4(self.0.abs())
    }
    #[inline(always)]
    fn copysign(self, s: Self) -> Self {
        let sign = f64x4::splat(-0.0);
        D4(self.0.abs() | (s.0 & sign))
    }
    #[inline(always)]
    fn mul_add(a: D4, b: D4, c: D4) -> D4 {
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            D4(a.0.mul_add(b.0, c.0))
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            a * b + c
        }
    }
    #[inline(always)]
    fn diff_of_products(a: D4, b: D4, c: D4, d: D4) -> D4 {
        // As the f64 lane: Kahan's algorithm with FMA, else the plain difference.
        #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
        {
            let w = c.0 * d.0;
            D4(a.0.mul_sub(b.0, w) + c.0.mul_neg_add(d.0, w))
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "fma")))]
        {
            a * b - c * d
        }
    }
    #[inline(always)]
    fn is_nan(self) -> MD4 {
        MD4(self.0.is_nan())
    }
    wide_selects!(D4, MD4);
    #[inline(always)]
    fn any(m: MD4) -> bool {
        m.0.any()
    }
    #[inline(always)]
    fn max(a: Self, b: Self) -> Self {
        D4(a.0.fast_max(b.0))
    }
    #[inline(always)]
    fn min(a: Self, b: Self) -> Self {
        D4(a.0.fast_min(b.0))
    }
}

/// Lanes `4 h .. 4 h + 4` of `a`, widened to f64 (`vcvtps2pd`).
#[inline(always)]
pub fn half64(a: &[f32; 8], h: usize) -> D4 {
    let a = &a[4 * h..4 * h + 4];
    D4(f64x4::from([a[0] as f64, a[1] as f64, a[2] as f64, a[3] as f64]))
}

/// Eight f64 lanes: two [`D4`] halves side by side ([`Pair`]), so that the
/// halves' dependency chains interleave (the toroid's f64 refinement and
/// thin meridians).
pub type D8 = Pair<D4>;

/// The 8 lanes of `a`, widened to f64.
#[inline(always)]
pub fn widen(a: &[f32; 8]) -> D8 {
    Pair(half64(a, 0), half64(a, 1))
}

/// The lanes `set` as a mask of 8 f64 lanes.
#[inline(always)]
pub fn mask64(set: LaneSet) -> Pair<MD4> {
    Pair(half_mask(set.bits(), 0), half_mask(set.bits(), 1))
}

/// The 8 lanes of `x`, each rounded to f32 (`vcvtpd2ps`; NaN stays NaN).
#[inline(always)]
pub fn narrow(x: D8) -> F8 {
    let (lo, hi) = (x.0.0.to_array(), x.1.0.to_array());
    F8(f32x8::from(core::array::from_fn::<f32, 8, _>(|l| {
        if l < 4 { lo[l] as f32 } else { hi[l - 4] as f32 }
    })))
}

/// Bits `4 h .. 4 h + 4` of `bits` as a mask of 4 f64 lanes.
#[inline(always)]
pub fn half_mask(bits: u32, h: usize) -> MD4 {
    let lane = |j: usize| f64::from_bits(0u64.wrapping_sub((bits >> (4 * h + j) & 1) as u64));
    MD4(f64x4::from([lane(0), lane(1), lane(2), lane(3)]))
}
