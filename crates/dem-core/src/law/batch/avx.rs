//! The AVX backend of [`F4`](super::F4) and [`M4`](super::M4) on x86-64: one `__m256d` per
//! value. A lane mask holds all-ones (set) or all-zeros (clear) bits per lane.
//!
//! Soundness: these functions call AVX intrinsics, which need a CPU with AVX. A value of
//! [`V`] is only ever made by [`Lanes`](super::Lanes) (whose only constructor checks AVX2 at
//! run time) or by these functions from other such values, so whenever one of them runs, the
//! CPU has AVX2.

use std::arch::x86_64::*;

/// Four `f64` lanes (also a lane mask).
pub(super) type V = __m256d;

macro_rules! avx {
    ($e:expr) => {
        // SAFETY: a `V` exists only on a CPU with AVX2 (see the module docs), and every
        // operand of this intrinsic is a `V` or a plain value.
        unsafe { $e }
    };
}

#[inline(always)]
pub(super) fn splat(x: f64) -> V {
    avx!(_mm256_set1_pd(x))
}
#[inline(always)]
pub(super) fn load(a: [f64; 4]) -> V {
    // built in registers (a load of a just-written stack array would stall store forwarding)
    avx!(_mm256_set_pd(a[3], a[2], a[1], a[0]))
}
#[inline(always)]
pub(super) fn store(v: V) -> [f64; 4] {
    let mut a = [0.0; 4];
    avx!(_mm256_storeu_pd(a.as_mut_ptr(), v));
    a
}
#[inline(always)]
pub(super) fn add(a: V, b: V) -> V {
    avx!(_mm256_add_pd(a, b))
}
#[inline(always)]
pub(super) fn sub(a: V, b: V) -> V {
    avx!(_mm256_sub_pd(a, b))
}
#[inline(always)]
pub(super) fn mul(a: V, b: V) -> V {
    avx!(_mm256_mul_pd(a, b))
}
#[inline(always)]
pub(super) fn div(a: V, b: V) -> V {
    avx!(_mm256_div_pd(a, b))
}
#[inline(always)]
pub(super) fn neg(a: V) -> V {
    // flips the sign bit, as the scalar negation does
    avx!(_mm256_xor_pd(a, _mm256_set1_pd(-0.0)))
}
#[inline(always)]
pub(super) fn sqrt(a: V) -> V {
    avx!(_mm256_sqrt_pd(a))
}
#[inline(always)]
pub(super) fn min(a: V, b: V) -> V {
    // minpd(a, b) = a < b ? a : b (b when either is NaN); f64::min returns a when b is NaN
    avx!(_mm256_blendv_pd(_mm256_min_pd(a, b), a, _mm256_cmp_pd::<_CMP_UNORD_Q>(b, b)))
}
#[inline(always)]
pub(super) fn max(a: V, b: V) -> V {
    avx!(_mm256_blendv_pd(_mm256_max_pd(a, b), a, _mm256_cmp_pd::<_CMP_UNORD_Q>(b, b)))
}
#[inline(always)]
pub(super) fn lt(a: V, b: V) -> V {
    avx!(_mm256_cmp_pd::<_CMP_LT_OQ>(a, b))
}
#[inline(always)]
pub(super) fn le(a: V, b: V) -> V {
    avx!(_mm256_cmp_pd::<_CMP_LE_OQ>(a, b))
}
#[inline(always)]
pub(super) fn gt(a: V, b: V) -> V {
    avx!(_mm256_cmp_pd::<_CMP_GT_OQ>(a, b))
}
#[inline(always)]
pub(super) fn ge(a: V, b: V) -> V {
    avx!(_mm256_cmp_pd::<_CMP_GE_OQ>(a, b))
}
#[inline(always)]
pub(super) fn eq(a: V, b: V) -> V {
    avx!(_mm256_cmp_pd::<_CMP_EQ_OQ>(a, b))
}
/// `a` where `m` is set, else `b`.
#[inline(always)]
pub(super) fn select(m: V, a: V, b: V) -> V {
    avx!(_mm256_blendv_pd(b, a, m))
}
#[inline(always)]
pub(super) fn and(a: V, b: V) -> V {
    avx!(_mm256_and_pd(a, b))
}
#[inline(always)]
pub(super) fn or(a: V, b: V) -> V {
    avx!(_mm256_or_pd(a, b))
}
#[inline(always)]
pub(super) fn not(a: V) -> V {
    avx!(_mm256_xor_pd(a, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))))
}
/// The lanes of a mask as bits 0-3.
#[inline(always)]
pub(super) fn bits(m: V) -> u32 {
    avx!(_mm256_movemask_pd(m)) as u32
}
#[inline(always)]
pub(super) fn mask(b: [bool; 4]) -> V {
    let l = |x: bool| -(x as i64);
    avx!(_mm256_castsi256_pd(_mm256_set_epi64x(l(b[3]), l(b[2]), l(b[1]), l(b[0]))))
}
/// The columns of four rows of four.
#[inline(always)]
pub(super) fn transpose(r: [&[f64; 4]; 4]) -> [V; 4] {
    avx!({
        let (r0, r1) = (_mm256_loadu_pd(r[0].as_ptr()), _mm256_loadu_pd(r[1].as_ptr()));
        let (r2, r3) = (_mm256_loadu_pd(r[2].as_ptr()), _mm256_loadu_pd(r[3].as_ptr()));
        let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
        let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    })
}

/// True when this CPU runs the AVX backend (AVX2, detected at run time and cached by std).
#[inline(always)]
pub(super) fn detect() -> bool {
    std::is_x86_feature_detected!("avx2")
}
