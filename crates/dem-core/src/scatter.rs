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

use crate::law::batch::Lanes;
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

/// Per-chunk buffers of deferred contributions, kept by the simulation between force passes
/// so that a step allocates nothing once the buffers have grown to size.
#[derive(Default)]
pub struct ScatterScratch {
    chunks: Vec<Vec<Deferred>>,
}

/// A raw view of the per-particle accumulators that a pair pass adds to. Built from an
/// exclusive borrow, so nothing else touches them during the pass. Only dem-core can make
/// one, so only the core's force pass can call a law's
/// [`pair_pass`](crate::law::ContactModel::pair_pass).
pub struct ForceSink<'a> {
    acc: *mut Acc,
    n: usize,
    scratch: *mut ScatterScratch,
    _borrow: PhantomData<(&'a mut [Acc], &'a mut ScatterScratch)>,
}

// SAFETY: the pointers come from exclusive borrows held for 'a; `scatter_pass` writes a
// particle directly only from the one chunk whose pair range holds `first[k]` (a single
// number, so at most one chunk, whatever `first` holds), and each chunk writes only its own
// scratch buffer.
unsafe impl Send for ForceSink<'_> {}
unsafe impl Sync for ForceSink<'_> {}

impl<'a> ForceSink<'a> {
    /// The accumulators to add to, one per particle, and the buffers for deferred
    /// contributions.
    pub(crate) fn new(acc: &'a mut [Acc], scratch: &'a mut ScatterScratch) -> Self {
        ForceSink {
            acc: acc.as_mut_ptr(),
            n: acc.len(),
            scratch,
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

/// Hints the CPU to bring the cache line holding `p` into the nearest cache; no effect on
/// results. `p` need not point to valid memory.
#[inline(always)]
pub(crate) fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint: it never faults (not even on an invalid address) and
    // is not a memory access in the language's sense, so it cannot race.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast::<i8>())
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// The writer of one chunk of a pair pass: adds each pair's output to its two particles
/// (directly for the particles this chunk owns, deferred for the others) and records it.
pub(crate) struct ChunkOut<'c> {
    /// First pair index of the chunk in the law's pair list.
    start: u32,
    /// One past the last pair index of the chunk.
    end: u32,
    first: &'c [u32],
    sink: ForceSink<'c>,
    def: &'c mut Vec<Deferred>,
    rec: Option<&'c mut [PairOut]>,
}

impl ChunkOut<'_> {
    #[inline(always)]
    fn put(&mut self, k: u32, f: Vec3, t: Vec3, active: u32) {
        let fk = self.first[k as usize];
        if fk >= self.start && fk < self.end {
            // SAFETY: k < n (first has n entries and was just indexed by k), and only the one
            // chunk whose range holds first[k] takes this branch for k, so this task is k's
            // only direct writer during the parallel section.
            unsafe { self.sink.add_direct(k as usize, f, t, active) }
        } else {
            self.def.push(Deferred { k, active, f, t });
        }
    }

    /// Pair `e` of the chunk (index within the chunk), of particles `pr`, is in range with the
    /// output `o`: adds `o.f`, `o.ti` to i and `−o.f`, `o.tj` to j and records `o`. The pairs
    /// of a chunk must be passed in increasing `e` (the summation order).
    #[inline(always)]
    pub(crate) fn pair(&mut self, e: usize, pr: [u32; 2], o: &PairOut) {
        if let Some(r) = self.rec.as_deref_mut() {
            r[e] = *o;
        }
        let active = o.active() as u32;
        self.put(pr[0], o.f, o.ti, active);
        self.put(pr[1], -o.f, o.tj, active);
    }

    /// True when the pass records every pair's output.
    #[inline(always)]
    pub(crate) fn recording(&self) -> bool {
        self.rec.is_some()
    }

    /// Prefetches the accumulator of particle `k` (a hint; no effect on results).
    #[inline(always)]
    pub(crate) fn prefetch(&self, k: u32) {
        prefetch(self.sink.acc.wrapping_add(k as usize));
    }

    /// [`pair`](Self::pair) with the output by components: force on i `f`, torques `ti`, `tj`
    /// (N, N·m), and `active` = 1 when `f ≠ 0` (else 0), as `PairOut::active` gives it.
    #[inline(always)]
    pub(crate) fn pair_parts(&mut self, e: usize, pr: [u32; 2], f: &[f64; 3], ti: &[f64; 3], tj: &[f64; 3], active: u32) {
        let (f, ti, tj) = (Vec3::from(*f), Vec3::from(*ti), Vec3::from(*tj));
        if let Some(r) = self.rec.as_deref_mut() {
            r[e] = PairOut { f, ti, tj };
        }
        self.put(pr[0], f, ti, active);
        self.put(pr[1], -f, tj, active);
    }

    /// Pair `e` of the chunk is out of range: records a zero output.
    #[inline(always)]
    pub(crate) fn none(&mut self, e: usize) {
        if let Some(r) = self.rec.as_deref_mut() {
            r[e] = PairOut::default();
        }
    }
}

/// The evaluation of one chunk of a pair pass: every pair of `prs` (with its history in `hs`)
/// is passed to `out`, [`pair`](ChunkOut::pair) when in range, [`none`](ChunkOut::none)
/// otherwise, in increasing order.
pub(crate) trait ChunkEval<H>: Sync + Clone {
    /// `Some` when the loop is lane code (see [`crate::law::batch`]): the pass then runs its
    /// AVX2 copy ([`run_simd`]).
    fn lanes(&self) -> Option<Lanes>;
    /// Evaluates the chunk (see the trait docs). Implementations are `#[inline(always)]`, so
    /// that they are compiled into the AVX2 copy.
    fn eval_chunk(&self, prs: &[[u32; 2]], hs: &mut [H], out: &mut ChunkOut<'_>);
}

/// The scalar chunk loop over a per-pair evaluator (see [`scatter_pass`]).
#[derive(Clone)]
struct PerPair<E>(E);

impl<H, E> ChunkEval<H> for PerPair<E>
where
    E: Fn([u32; 2], &mut H) -> Option<PairOut> + Sync + Clone,
{
    fn lanes(&self) -> Option<Lanes> {
        None
    }
    #[inline(always)]
    fn eval_chunk(&self, prs: &[[u32; 2]], hs: &mut [H], out: &mut ChunkOut<'_>) {
        for (e, (pr, h)) in prs.iter().zip(hs.iter_mut()).enumerate() {
            match (self.0)(*pr, h) {
                Some(o) => out.pair(e, *pr, &o),
                None => out.none(e),
            }
        }
    }
}

/// A piece of code written for the vector units (fixed four-lane loops): [`run_simd`] compiles
/// it twice, for AVX2 and portable, and picks at run time. Implementations of
/// [`run`](Self::run) are `#[inline(always)]`, so that they are compiled into the AVX2 copy.
pub(crate) trait SimdKernel {
    /// What the kernel returns.
    type Output;
    /// Runs the kernel.
    fn run(self) -> Self::Output;
}

/// The AVX2 copy of a kernel.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: SimdKernel>(k: K) -> K::Output {
    k.run()
}

/// Runs `k` compiled for the lane code: on x86-64 its AVX2 copy (`lanes` proves that the CPU
/// has AVX2), elsewhere the portable copy. Both give the same bits: the lane arithmetic is
/// plain IEEE (no fused multiply-add, which AVX2 does not enable; see [`crate::law::batch`]).
#[inline(always)]
pub(crate) fn run_simd<K: SimdKernel>(lanes: Lanes, k: K) -> K::Output {
    let _ = lanes;
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a `Lanes` token exists only on a CPU with AVX2 (`Lanes::detect`).
    return unsafe { run_avx2(k) };
    #[cfg(not(target_arch = "x86_64"))]
    k.run()
}

/// One chunk of a pair pass as a [`SimdKernel`].
struct ChunkRun<'a, 'c, H, K> {
    k: &'a K,
    prs: &'a [[u32; 2]],
    hs: &'a mut [H],
    out: &'a mut ChunkOut<'c>,
}

impl<H, K: ChunkEval<H>> SimdKernel for ChunkRun<'_, '_, H, K> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        self.k.eval_chunk(self.prs, self.hs, self.out)
    }
}

/// Runs one chunk: through [`run_simd`] for lane code, directly otherwise.
#[inline(always)]
fn eval_chunk<H, K: ChunkEval<H>>(k: &K, prs: &[[u32; 2]], hs: &mut [H], out: &mut ChunkOut<'_>) {
    match k.lanes() {
        Some(lanes) => run_simd(lanes, ChunkRun { k, prs, hs, out }),
        None => k.eval_chunk(prs, hs, out),
    }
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
///
/// Soundness does not depend on `first`: a particle is written directly only by the chunk
/// whose pair range contains `first[k]`, which is at most one chunk; every other chunk defers.
/// A wrong `first` can only give wrong sums, never a data race. Indices out of range panic.
pub(crate) fn scatter_pass<H, E>(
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
    scatter_chunks(pairs, first, hist, record, sink, &PerPair(eval))
}

/// [`scatter_pass`] with a chunk loop `kernel` instead of a per-pair evaluator (e.g. the
/// batched loop of [`crate::law`]); the same contract, the same sums.
pub(crate) fn scatter_chunks<H, K>(
    pairs: &[[u32; 2]],
    first: &[u32],
    hist: &mut [H],
    record: Option<&mut [PairOut]>,
    sink: &mut ForceSink<'_>,
    kernel: &K,
) where
    H: Send,
    K: ChunkEval<H>,
{
    assert_eq!(pairs.len(), hist.len());
    assert!(first.len() == sink.n);
    assert!(pairs.len() < u32::MAX as usize, "pair list longer than u32 indices");
    let n = pairs.len();
    if n == 0 {
        return;
    }
    let cl = chunk_len(n);
    let n_chunks = n.div_ceil(cl);
    // SAFETY: the scratch pointer comes from an exclusive borrow held by the sink, and the
    // sink is borrowed mutably here, so this is the only access.
    let scratch = unsafe { &mut *sink.scratch };
    if scratch.chunks.len() < n_chunks {
        scratch.chunks.resize_with(n_chunks, Vec::new);
    }
    let bufs = &mut scratch.chunks[..n_chunks];
    let sink: &ForceSink<'_> = sink;
    let run = |c: usize, prs: &[[u32; 2]], hs: &mut [H], rec: Option<&mut [PairOut]>, def: &mut Vec<Deferred>| {
        let start = (c * cl) as u32;
        def.clear();
        // local copies of the kernel and the sink pointers: nothing the loop writes can alias
        // them, so they stay in registers
        let kernel = kernel.clone();
        let mut out = ChunkOut {
            start,
            end: start + prs.len() as u32,
            first,
            sink: ForceSink { ..*sink },
            def,
            rec,
        };
        eval_chunk(&kernel, prs, hs, &mut out);
    };
    match record {
        Some(rec) => {
            assert_eq!(rec.len(), n);
            pairs
                .par_chunks(cl)
                .zip(hist.par_chunks_mut(cl))
                .zip(rec.par_chunks_mut(cl))
                .zip(bufs.par_iter_mut())
                .enumerate()
                .for_each(|(c, (((prs, hs), r), def))| run(c, prs, hs, Some(r), def));
        }
        None => pairs
            .par_chunks(cl)
            .zip(hist.par_chunks_mut(cl))
            .zip(bufs.par_iter_mut())
            .enumerate()
            .for_each(|(c, ((prs, hs), def))| run(c, prs, hs, None, def)),
    }
    for d in bufs.iter().flatten() {
        // SAFETY: the parallel section has ended; this thread is the only writer, and d.k < n
        // (it indexed `first` above).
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
                    let mut scratch = ScatterScratch::default();
                    let mut sink = ForceSink::new(&mut acc, &mut scratch);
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

    /// A `first` index that claims every particle for every chunk (or none) cannot make two
    /// tasks write one particle: ownership is decided by the chunk's range, so the sums are
    /// still complete (every contribution is added exactly once), only possibly in another
    /// order. Checked on 4 threads with sums of integers (exact in any order).
    #[test]
    fn a_wrong_first_index_cannot_race() {
        let n = 20_000usize;
        let pairs: Vec<[u32; 2]> = (0..(4 * n) as u32).map(|e| [e % n as u32, (e * 7 + 1) % n as u32]).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let mut want = vec![0.0f64; n];
        for pr in &pairs {
            want[pr[0] as usize] += 1.0;
            want[pr[1] as usize] -= 1.0;
        }
        for bogus in [vec![0u32; n], vec![u32::MAX - 1; n], (0..n as u32).map(|k| k * 3).collect()] {
            let got = pool.install(|| {
                let mut acc = vec![Acc::default(); n];
                let mut scratch = ScatterScratch::default();
                for _ in 0..3 {
                    for a in acc.iter_mut() {
                        *a = Acc::default();
                    }
                    let mut idx = vec![(); pairs.len()];
                    let mut sink = ForceSink::new(&mut acc, &mut scratch);
                    scatter_pass(&pairs, &bogus, &mut idx, None, &mut sink, |_, _| {
                        Some(PairOut {
                            f: Vec3::new(1.0, 0.0, 0.0),
                            ti: Vec3::zeros(),
                            tj: Vec3::zeros(),
                        })
                    });
                }
                acc.iter().map(|a| a.f.x).collect::<Vec<_>>()
            });
            assert_eq!(got, want);
        }
    }
}
