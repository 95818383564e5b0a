//! The batched pair loop of a [`PairLaw`] with [`BATCHED`](PairLaw::BATCHED) set.
//!
//! A chunk of the pair list is walked in blocks of `BLOCK` (128) pairs. A first sweep tests every
//! pair of the block against the law's range (the test of `eval_pair`), resets the history of
//! the pairs out of range and collects the indices of those in range, in increasing order. A
//! second sweep takes them four at a time: it gathers the two particles of each lane, builds
//! the contact geometry of the four lanes at once ([`Contact4`], with the operations of
//! `eval_pair` in the same order), calls [`PairLaw::interact4`] and hands the four outputs to
//! the scatter in pair order, so every particle receives its contributions in pair-list order
//! exactly as in the scalar pass. Each lane's result has the bits of the scalar pass.

use super::batch::{add4, cross4, dot4, neg4, norm2_4, scale4, sub4, v4_to, Contact4, Lanes, F4, M4, V4};
use super::{PairEnv, PairLaw};
use crate::scatter::{prefetch, ChunkEval, ChunkOut};

/// Pairs per compaction block.
const BLOCK: usize = 128;

/// The batched chunk loop of `law` (see the module docs).
pub struct Batched<'a, L: PairLaw> {
    pub(super) law: &'a L,
    pub(super) env: PairEnv<'a>,
    pub(super) lanes: Lanes,
}

impl<L: PairLaw> Clone for Batched<'_, L> {
    fn clone(&self) -> Self {
        Batched {
            law: self.law,
            env: self.env,
            lanes: self.lanes,
        }
    }
}

impl PairEnv<'_> {
    /// [`separation`](PairEnv::separation) of four pairs: xᵢ − xⱼ (m) and the radii.
    #[inline(always)]
    fn separation4(&self, lanes: Lanes, prs: &[[u32; 2]; 4]) -> (V4, F4, F4) {
        let row = |l: usize, s: usize| &self.pos_rad[prs[l][s] as usize].0;
        let pi = lanes.transpose([row(0, 0), row(1, 0), row(2, 0), row(3, 0)]);
        let pj = lanes.transpose([row(0, 1), row(1, 1), row(2, 1), row(3, 1)]);
        let d: V4 = [
            self.image4(lanes, pi[0] - pj[0], 0),
            self.image4(lanes, pi[1] - pj[1], 1),
            self.image4(lanes, pi[2] - pj[2], 2),
        ];
        (d, pi[3], pj[3])
    }

    /// The minimum image of the separations `dk` along axis `k`: one branch-free shift.
    #[inline(always)]
    fn image4(&self, lanes: Lanes, dk: F4, k: usize) -> F4 {
        let (one, zero) = (lanes.splat(1.0), lanes.zero());
        let half = lanes.splat(self.half[k]);
        let up = F4::select(dk.cmp_gt(half), one, zero);
        let down = F4::select(dk.cmp_lt(-half), one, zero);
        // (d > half) as i32 − (d < −half) as i32, as f64: the same ±1 or +0
        dk - (up - down) * self.len[k]
    }

    /// [`in_range`](PairEnv::in_range) of four pairs.
    #[inline(always)]
    fn in_range4(&self, lanes: Lanes, prs: &[[u32; 2]; 4]) -> M4 {
        let (d, ri, rj) = self.separation4(lanes, prs);
        let cut = ri + rj + self.range;
        !norm2_4(&d).cmp_ge(cut * cut)
    }

    /// The contact geometry of the four pairs `prs` (all within range, or padding lanes with
    /// `active` unset), as `eval_pair` builds it, and the lever arms aᵢ, aⱼ (m).
    #[inline(always)]
    fn contact4(&self, lanes: Lanes, prs: &[[u32; 2]; 4], active: M4) -> (Contact4, F4, F4) {
        // [vx, vy, vz, ωx] and [ωy, ωz, m, 0] of each side
        let row = |l: usize, s: usize, hi: bool| half(&self.kin[prs[l][s] as usize].0, hi);
        let ai4 = lanes.transpose([row(0, 0, false), row(1, 0, false), row(2, 0, false), row(3, 0, false)]);
        let bi4 = lanes.transpose([row(0, 0, true), row(1, 0, true), row(2, 0, true), row(3, 0, true)]);
        let aj4 = lanes.transpose([row(0, 1, false), row(1, 1, false), row(2, 1, false), row(3, 1, false)]);
        let bj4 = lanes.transpose([row(0, 1, true), row(1, 1, true), row(2, 1, true), row(3, 1, true)]);
        let (d, ri, rj) = self.separation4(lanes, prs);
        let dv: V4 = [ai4[0] - aj4[0], ai4[1] - aj4[1], ai4[2] - aj4[2]];
        let wi: V4 = [ai4[3], bi4[0], bi4[1]];
        let wj: V4 = [aj4[3], bj4[0], bj4[1]];
        let (mi, mj) = (bi4[2], bj4[2]);
        let rsum = ri + rj;
        let dist = norm2_4(&d).sqrt();
        let n = scale4(&d, 1.0 / dist);
        let delta = rsum - dist;
        let inv_rsum = 1.0 / rsum;
        let shrink = 1.0 - delta * inv_rsum;
        let ai = ri * shrink;
        let aj = rj * shrink;
        let w = add4(&scale4(&wi, ai), &scale4(&wj, aj));
        let vrel = sub4(&dv, &cross4(&w, &n));
        let vn = dot4(&vrel, &n);
        let c = Contact4 {
            active,
            delta,
            n,
            ri,
            rj,
            mi,
            mj,
            rstar: ri * rj * inv_rsum,
            mstar: mi * mj / (mi + mj),
            vn,
            vt: sub4(&vrel, &scale4(&n, vn)),
            omega_rel: sub4(&wi, &wj),
            dt: lanes.splat(self.dt),
            wall: lanes.m4([false; 4]),
        };
        (c, ai, aj)
    }
}

/// The first (`hi = false`) or last four words of a [`Kin`](super::Kin) record.
#[inline(always)]
fn half(k: &[f64; 8], hi: bool) -> &[f64; 4] {
    let (a, b) = k.split_at(4);
    (if hi { b } else { a }).try_into().expect("half of 8")
}

/// Groups of four pairs per block (a block's pairs in range, rounded up).
const GROUPS: usize = BLOCK / 4;

impl<L: PairLaw> ChunkEval<L::History> for Batched<'_, L> {
    fn lanes(&self) -> Option<Lanes> {
        Some(self.lanes)
    }

    #[inline(always)]
    fn eval_chunk(&self, prs: &[[u32; 2]], hs: &mut [L::History], out: &mut ChunkOut<'_>) {
        let lanes = self.lanes;
        let fresh = L::History::default();
        let mut idx = [0u16; BLOCK];
        // the block's contacts, histories and outputs, four per group: the stages below are
        // separate loops of independent iterations, so that the out-of-order core overlaps
        // the long (root- and division-bound) dependency chains of consecutive groups
        let c0 = Contact4::from_lanes(lanes, [None; 4]);
        let mut cbuf = [c0; GROUPS];
        let mut arm = [(lanes.zero(), lanes.zero()); GROUPS];
        let mut hbuf = [[fresh; 4]; GROUPS];
        let mut obuf = [[[[0.0; 3]; 4]; 3]; GROUPS];
        let mut abuf = [0u32; GROUPS];
        for (b, (bp, bh)) in prs.chunks(BLOCK).zip(hs.chunks_mut(BLOCK)).enumerate() {
            let base = b * BLOCK;
            // 1. the range test; compact the pairs in range, reset the others
            let mut m = 0usize;
            if out.recording() {
                for (e, (pr, h)) in bp.iter().zip(bh.iter_mut()).enumerate() {
                    let inr = self.env.in_range(*pr);
                    idx[m] = e as u16;
                    m += inr as usize;
                    if !inr {
                        *h = fresh;
                        out.none(base + e);
                    }
                }
            } else {
                let quads = bp.chunks_exact(4).zip(bh.chunks_exact_mut(4));
                let tail = quads.len() * 4;
                for (q, (p4, h4)) in quads.enumerate() {
                    let p4: &[[u32; 2]; 4] = p4.try_into().expect("chunks of 4");
                    let inr = self.env.in_range4(lanes, p4).bits();
                    for (l, (pr, h)) in p4.iter().zip(h4.iter_mut()).enumerate() {
                        let inr = inr >> l & 1;
                        idx[m] = (4 * q + l) as u16;
                        m += inr as usize;
                        // branch-free: keep the history in range, reset it beyond
                        let keep = (inr as u8).wrapping_neg();
                        for (a, b) in bytemuck::bytes_of_mut(h).iter_mut().zip(bytemuck::bytes_of(&fresh)) {
                            *a = (*a & keep) | (*b & !keep);
                        }
                        // the next stage's loads of j, early (i runs in order, the hardware
                        // prefetcher has it)
                        prefetch(self.env.kin.as_ptr().wrapping_add(pr[1] as usize));
                        out.prefetch(pr[1]);
                    }
                }
                for (e, (pr, h)) in bp.iter().zip(bh.iter_mut()).enumerate().skip(tail) {
                    let inr = self.env.in_range(*pr);
                    idx[m] = e as u16;
                    m += inr as usize;
                    if !inr {
                        *h = fresh;
                    }
                }
            }
            if m == 0 {
                continue;
            }
            // padding lanes of the last group repeat its last pair
            for k in m..m.next_multiple_of(4) {
                idx[k] = idx[m - 1];
            }
            let ng = m.div_ceil(4);
            let group = |g: usize| {
                [
                    idx[4 * g] as usize,
                    idx[4 * g + 1] as usize,
                    idx[4 * g + 2] as usize,
                    idx[4 * g + 3] as usize,
                ]
            };
            // 2. the contact geometry and histories of each group
            for (g, ((c, a), h)) in cbuf.iter_mut().zip(arm.iter_mut()).zip(hbuf.iter_mut()).take(ng).enumerate() {
                let e = group(g);
                let nl = (m - 4 * g).min(4);
                let active = lanes.m4([true, nl > 1, nl > 2, nl > 3]);
                let prs = [bp[e[0]], bp[e[1]], bp[e[2]], bp[e[3]]];
                let (c4, ai, aj) = self.env.contact4(lanes, &prs, active);
                *c = c4;
                *a = (ai, aj);
                *h = [bh[e[0]], bh[e[1]], bh[e[2]], bh[e[3]]];
            }
            // 3. the law, and the scalar pass's PairOut: f = n F_n + F_t,
            //    tᵢ = T − (n × F_t) aᵢ, tⱼ = −T − (n × F_t) aⱼ
            let zero = lanes.zero();
            let stage3 = cbuf
                .iter()
                .zip(arm.iter())
                .zip(hbuf.iter_mut())
                .zip(obuf.iter_mut())
                .zip(abuf.iter_mut());
            for ((((c, a), h), o), act) in stage3.take(ng) {
                let cf = self.law.interact4(c, h);
                let nxt = cross4(&c.n, &cf.tangential);
                let f = add4(&scale4(&c.n, cf.normal), &cf.tangential);
                // PairOut::active: f ≠ 0
                *act = !(f[0].cmp_eq(zero) & f[1].cmp_eq(zero) & f[2].cmp_eq(zero)).bits();
                o[0] = v4_to(&f);
                o[1] = v4_to(&sub4(&cf.torque, &scale4(&nxt, a.0)));
                o[2] = v4_to(&sub4(&neg4(&cf.torque), &scale4(&nxt, a.1)));
            }
            // 4. histories back, forces onto the particles, in pair order
            for (g, ((h, o), act)) in hbuf.iter().zip(obuf.iter()).zip(abuf.iter()).take(ng).enumerate() {
                let e = group(g);
                let nl = (m - 4 * g).min(4);
                for l in 0..nl {
                    bh[e[l]] = h[l];
                    out.pair_parts(base + e[l], bp[e[l]], &o[0][l], &o[1][l], &o[2][l], act >> l & 1);
                }
            }
        }
    }
}
