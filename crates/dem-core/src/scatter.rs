//! Deterministic scatter of pair forces onto particles, without atomics and without a
//! per-pair output array.
//!
//! A pair pass walks one law's pairs in list order and adds each pair's force and torques to
//! its two particles at once. Summation order decides the last bits of a floating-point sum,
//! so every particle must receive its contributions **in pair-list order**, whatever the number
//! of threads. The pass is split into contiguous chunks of the pair list; particle `k` is
//! *owned* by the chunk that holds `k`'s first pair (`first[k]`, computed at each neighbour
//! rebuild). The owning chunk adds to `k` directly, in order; every other chunk touching `k`
//! lies after it in the list and records its contributions in a small per-chunk buffer, which
//! is applied after the parallel section, chunk by chunk, in order. The result is bit for bit
//! the serial sum `((f₀ + c₁) + c₂) + …`, for any chunking and any thread count, and no two
//! threads ever write the same particle.
//!
//! Compared with a per-pair output array reduced in a second pass this saves 80 bytes per pair
//! (the 72-byte output and the 8-byte reduction index) and a gather over all pairs per step.

use crate::law::PairOut;
use crate::Vec3;
use rayon::prelude::*;
use std::marker::PhantomData;

/// "No pair touches this particle" in [`first_pairs`].
pub const NO_PAIR: u32 = u32::MAX;

/// The index of each particle's first pair in `pairs` (list order), or [`NO_PAIR`].
pub fn first_pairs(pairs: &[[u32; 2]], n_particles: usize) -> Vec<u32> {
    let mut first = vec![NO_PAIR; n_particles];
    for (e, pr) in pairs.iter().enumerate() {
        for &k in pr {
            let f = &mut first[k as usize];
            if *f == NO_PAIR {
                *f = e as u32;
            }
        }
    }
    first
}

/// One contribution held back for a particle owned by an earlier chunk.
#[derive(Clone, Copy, Debug)]
struct Deferred {
    k: u32,
    active: u32,
    f: Vec3,
    t: Vec3,
}

/// One particle's sums of a force pass, packed in one cache line: force (N), torque (N·m)
/// and the number of active pair contacts.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub struct Acc {
    /// Force (N).
    pub f: Vec3,
    /// Torque (N·m).
    pub t: Vec3,
    /// Active pair contacts.
    pub z: u32,
}

/// A raw view of the per-particle accumulators that a pair pass adds to. Built from an
/// exclusive borrow, so nothing else touches them during the pass.
pub struct ForceSink<'a> {
    acc: *mut Acc,
    n: usize,
    _borrow: PhantomData<&'a mut [Acc]>,
}

// SAFETY: the pointer comes from an exclusive borrow held for 'a; `scatter_pass` guarantees
// that each particle is written by at most one task (its owning chunk) during the parallel
// section.
unsafe impl Send for ForceSink<'_> {}
unsafe impl Sync for ForceSink<'_> {}

impl<'a> ForceSink<'a> {
    /// The accumulators to add to, one per particle.
    pub fn new(acc: &'a mut [Acc]) -> Self {
        ForceSink {
            acc: acc.as_mut_ptr(),
            n: acc.len(),
            _borrow: PhantomData,
        }
    }

    /// Adds directly. Caller guarantees exclusive access to particle `k` (k < n).
    #[inline(always)]
    unsafe fn add_direct(&self, k: usize, f: Vec3, t: Vec3, active: u32) {
        debug_assert!(k < self.n);
        // component by component, so that every load matches the width of the store before
        // it (a wide load over narrower stores defeats store-to-load forwarding)
        let a = &mut *self.acc.add(k);
        a.f.x += f.x;
        a.f.y += f.y;
        a.f.z += f.z;
        a.t.x += t.x;
        a.t.y += t.y;
        a.t.z += t.z;
        a.z += active;
    }
}

/// Smallest chunk of pairs per task.
const MIN_CHUNK: usize = 4096;

/// Number of pairs per chunk for `n` pairs. Results never depend on it.
fn chunk_len(n: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    if threads == 1 {
        return n.max(1);
    }
    n.div_ceil(threads).max(MIN_CHUNK)
}

/// Runs one law's pair pass and scatters the results.
///
/// * `pairs`: the law's pairs (particle indices), `first`: [`first_pairs`] of exactly this
///   slice, `hist`: one history per pair.
/// * `eval(pair, history)` returns the pair's force on i and torques on i and j, or `None` when
///   the pair is out of range (nothing is added).
/// * `record`: when given (same length as `pairs`), every pair's output is also stored there
///   (zero for pairs out of range), for analysis.
///
/// Particle i receives `f` and `ti`, particle j receives `−f` and `tj`; the contact count of
/// both grows by one when `f ≠ 0`.
pub fn scatter_pass<H, E>(
    pairs: &[[u32; 2]],
    first: &[u32],
    hist: &mut [H],
    record: Option<&mut [PairOut]>,
    sink: &mut ForceSink<'_>,
    eval: E,
) where
    H: Send,
    E: Fn([u32; 2], &mut H) -> Option<PairOut> + Sync + Clone,
{
    assert_eq!(pairs.len(), hist.len());
    assert!(first.len() == sink.n);
    let n = pairs.len();
    if n == 0 {
        return;
    }
    let cl = chunk_len(n);
    let sink: &ForceSink<'_> = sink;
    let run = |c: usize, prs: &[[u32; 2]], hs: &mut [H], mut rec: Option<&mut [PairOut]>| -> Vec<Deferred> {
        let start = (c * cl) as u32;
        // local copies of the evaluator and the sink pointers: nothing the loop writes can
        // alias them, so they stay in registers
        let eval = eval.clone();
        let sink = ForceSink { ..*sink };
        let mut def = Vec::new();
        let mut put = |k: u32, f: Vec3, t: Vec3, active: u32| {
            if first[k as usize] >= start {
                // SAFETY: k's first pair lies in this chunk (it is ≤ the current pair, which is
                // in this chunk, and ≥ the chunk start), so this task is k's only writer.
                unsafe { sink.add_direct(k as usize, f, t, active) }
            } else {
                def.push(Deferred { k, active, f, t });
            }
        };
        for (e, (pr, h)) in prs.iter().zip(hs.iter_mut()).enumerate() {
            let o = eval(*pr, h);
            if let Some(r) = rec.as_deref_mut() {
                r[e] = o.unwrap_or_default();
            }
            if let Some(o) = o {
                let active = o.active() as u32;
                put(pr[0], o.f, o.ti, active);
                put(pr[1], -o.f, o.tj, active);
            }
        }
        def
    };
    let deferred: Vec<Vec<Deferred>> = match record {
        Some(rec) => {
            assert_eq!(rec.len(), n);
            pairs
                .par_chunks(cl)
                .zip(hist.par_chunks_mut(cl))
                .zip(rec.par_chunks_mut(cl))
                .enumerate()
                .map(|(c, ((prs, hs), r))| run(c, prs, hs, Some(r)))
                .collect()
        }
        None => pairs
            .par_chunks(cl)
            .zip(hist.par_chunks_mut(cl))
            .enumerate()
            .map(|(c, (prs, hs))| run(c, prs, hs, None))
            .collect(),
    };
    for d in deferred.iter().flatten() {
        // SAFETY: the parallel section has ended; this thread is the only writer.
        unsafe { sink.add_direct(d.k as usize, d.f, d.t, d.active) }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Serial reference: contributions in list order.
    fn serial(pairs: &[[u32; 2]], outs: &[PairOut], n: usize) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
        let mut f = vec![Vec3::new(0.1, -0.2, 0.3); n];
        let mut t = vec![Vec3::zeros(); n];
        let mut z = vec![0; n];
        for (pr, o) in pairs.iter().zip(outs) {
            f[pr[0] as usize] += o.f;
            t[pr[0] as usize] += o.ti;
            f[pr[1] as usize] += -o.f;
            t[pr[1] as usize] += o.tj;
            z[pr[0] as usize] += o.active() as u32;
            z[pr[1] as usize] += o.active() as u32;
        }
        (f, t, z)
    }

    #[test]
    fn bitwise_serial_order_for_any_thread_count() {
        let n = 3000;
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        // pairs mostly between nearby indices (as after a spatial sort), some far
        let mut pairs = Vec::new();
        for i in 0..n as u32 {
            for _ in 0..12 {
                let j = if rnd() < 0.9 {
                    (i + 1 + (rnd() * 40.0) as u32).min(n as u32 - 1)
                } else {
                    (rnd() * n as f64) as u32
                };
                if j != i {
                    pairs.push([i.min(j), i.max(j)]);
                }
            }
        }
        let outs: Vec<PairOut> = pairs
            .iter()
            .map(|_| PairOut {
                f: Vec3::new(rnd() - 0.5, rnd() * 1e-7, 1e5 * rnd()),
                ti: Vec3::new(rnd(), rnd() - 0.5, 0.0),
                tj: Vec3::new(0.0, rnd(), rnd() - 0.5),
            })
            .collect();
        let want = serial(&pairs, &outs, n);
        let first = first_pairs(&pairs, n);
        for threads in [1, 2, 3, 7] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let got = pool.install(|| {
                let mut acc = vec![
                    Acc {
                        f: Vec3::new(0.1, -0.2, 0.3),
                        ..Default::default()
                    };
                    n
                ];
                let mut idx: Vec<usize> = (0..pairs.len()).collect();
                let mut rec = vec![PairOut::default(); pairs.len()];
                {
                    let mut sink = ForceSink::new(&mut acc);
                    scatter_pass(&pairs, &first, &mut idx, Some(&mut rec), &mut sink, |_, h| Some(outs[*h]));
                }
                assert!(rec.iter().zip(&outs).all(|(a, b)| a.f == b.f && a.ti == b.ti && a.tj == b.tj));
                (
                    acc.iter().map(|a| a.f).collect::<Vec<_>>(),
                    acc.iter().map(|a| a.t).collect::<Vec<_>>(),
                    acc.iter().map(|a| a.z).collect::<Vec<_>>(),
                )
            });
            for k in 0..n {
                assert_eq!(
                    got.0[k].map(f64::to_bits),
                    want.0[k].map(f64::to_bits),
                    "force of {k}, {threads} threads"
                );
                assert_eq!(
                    got.1[k].map(f64::to_bits),
                    want.1[k].map(f64::to_bits),
                    "torque of {k}, {threads} threads"
                );
                assert_eq!(got.2[k], want.2[k]);
            }
        }
    }
}
