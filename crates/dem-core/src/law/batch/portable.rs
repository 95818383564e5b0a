//! The portable backend of [`F4`](super::F4) and [`M4`](super::M4) (targets other than
//! x86-64): plain `[f64; 4]` arithmetic, one IEEE operation per lane. A lane mask holds the
//! bits of `u64::MAX` (set) or 0 (clear) per lane.

/// Four `f64` lanes (also a lane mask).
pub(super) type V = [f64; 4];

#[inline(always)]
fn map(a: V, f: impl Fn(f64) -> f64) -> V {
    [f(a[0]), f(a[1]), f(a[2]), f(a[3])]
}
#[inline(always)]
fn zip(a: V, b: V, f: impl Fn(f64, f64) -> f64) -> V {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
}
#[inline(always)]
fn flag(x: bool) -> f64 {
    f64::from_bits(if x { u64::MAX } else { 0 })
}
#[inline(always)]
fn set(x: f64) -> bool {
    x.to_bits() >> 63 == 1
}
#[inline(always)]
fn cmp(a: V, b: V, f: impl Fn(f64, f64) -> bool) -> V {
    zip(a, b, |x, y| flag(f(x, y)))
}

#[inline(always)]
pub(super) fn splat(x: f64) -> V {
    [x; 4]
}
#[inline(always)]
pub(super) fn load(a: [f64; 4]) -> V {
    a
}
#[inline(always)]
pub(super) fn store(v: V) -> [f64; 4] {
    v
}
#[inline(always)]
pub(super) fn add(a: V, b: V) -> V {
    zip(a, b, |x, y| x + y)
}
#[inline(always)]
pub(super) fn sub(a: V, b: V) -> V {
    zip(a, b, |x, y| x - y)
}
#[inline(always)]
pub(super) fn mul(a: V, b: V) -> V {
    zip(a, b, |x, y| x * y)
}
#[inline(always)]
pub(super) fn div(a: V, b: V) -> V {
    zip(a, b, |x, y| x / y)
}
#[inline(always)]
pub(super) fn neg(a: V) -> V {
    map(a, |x| -x)
}
#[inline(always)]
pub(super) fn sqrt(a: V) -> V {
    map(a, f64::sqrt)
}
#[inline(always)]
pub(super) fn min(a: V, b: V) -> V {
    zip(a, b, |x, y| if y.is_nan() || x < y { x } else { y })
}
#[inline(always)]
pub(super) fn max(a: V, b: V) -> V {
    zip(a, b, |x, y| if y.is_nan() || x > y { x } else { y })
}
#[inline(always)]
pub(super) fn lt(a: V, b: V) -> V {
    cmp(a, b, |x, y| x < y)
}
#[inline(always)]
pub(super) fn le(a: V, b: V) -> V {
    cmp(a, b, |x, y| x <= y)
}
#[inline(always)]
pub(super) fn gt(a: V, b: V) -> V {
    cmp(a, b, |x, y| x > y)
}
#[inline(always)]
pub(super) fn ge(a: V, b: V) -> V {
    cmp(a, b, |x, y| x >= y)
}
#[inline(always)]
pub(super) fn eq(a: V, b: V) -> V {
    cmp(a, b, |x, y| x == y)
}
#[inline(always)]
pub(super) fn select(m: V, a: V, b: V) -> V {
    let p = |l: usize| if set(m[l]) { a[l] } else { b[l] };
    [p(0), p(1), p(2), p(3)]
}
#[inline(always)]
pub(super) fn and(a: V, b: V) -> V {
    zip(a, b, |x, y| f64::from_bits(x.to_bits() & y.to_bits()))
}
#[inline(always)]
pub(super) fn or(a: V, b: V) -> V {
    zip(a, b, |x, y| f64::from_bits(x.to_bits() | y.to_bits()))
}
#[inline(always)]
pub(super) fn not(a: V) -> V {
    map(a, |x| f64::from_bits(!x.to_bits()))
}
#[inline(always)]
pub(super) fn bits(m: V) -> u32 {
    (set(m[0]) as u32) | (set(m[1]) as u32) << 1 | (set(m[2]) as u32) << 2 | (set(m[3]) as u32) << 3
}
#[inline(always)]
pub(super) fn mask(b: [bool; 4]) -> V {
    b.map(flag)
}
#[inline(always)]
pub(super) fn transpose(r: [&[f64; 4]; 4]) -> [V; 4] {
    std::array::from_fn(|k| [r[0][k], r[1][k], r[2][k], r[3][k]])
}
#[inline(always)]
pub(super) fn detect() -> bool {
    true
}
