//! The contact-law plugin interface.
//!
//! Three layers:
//!
//! * [`ContactLawConfig`]: what a scenario file holds (deserialised with `typetag`, tagged by
//!   `type = "..."`); it builds a runtime model for one pair of materials, so material mixing is
//!   done once, not per contact.
//! * [`PairLaw`]: what a law author writes: a per-contact function over a [`Contact`] and the
//!   law's own history struct. It is generic, so the compiler inlines it into the loop.
//! * [`ContactModel`]: the object-safe runtime interface the core calls **once per law per step**
//!   over all of that law's pairs. [`LawAdapter`] implements it for any [`PairLaw`], so the
//!   per-contact inner loop is monomorphic: no virtual call per contact.
//!
//! A law's per-contact history is a plain `bytemuck::Pod` struct of `f64`s. The core stores it
//! in arrays aligned with the pair list, carries it across neighbour rebuilds by matching stable
//! pair keys, and writes it into checkpoints. History is reset to `Default` when a pair leaves
//! the law's interaction range.
//!
//! Descriptors ([`LawDescriptor`]) are collected with `inventory` so that `dem models` lists every
//! law (and wall and bond type) linked into the binary. [`plugin!`](crate::plugin!) writes a
//! law's descriptor and its `typetag` implementation from one name (guide: `docs/plugins.md`).

use crate::material::Material;
use crate::particles::Particles;
use crate::scatter::{scatter_chunks, scatter_pass, ForceSink};
use crate::wall::WallPoint;
use crate::Vec3;
use rayon::prelude::*;
use std::marker::PhantomData;

pub mod batch;
pub mod kernel;

pub use batch::{Contact4, ContactForce4, Lanes, F4, LANES, M4, V4};

/// Geometry and kinematics of one contact, built by the core for the law.
///
/// For a pair, `i` and `j` are ordered by stable id (`id_i < id_j`), so the orientation of a
/// contact never changes when particles are re-sorted. For a wall contact, `i` is the particle
/// and `j` the wall (`rj = mj = ∞`, `wall = true`).
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    /// Normal overlap δ = rᵢ + rⱼ − |xᵢ − xⱼ| (m); positive in contact. Negative (a gap) only for
    /// laws with a [`PairLaw::range`] beyond contact.
    pub delta: f64,
    /// Unit normal from j to i.
    pub n: Vec3,
    /// Radius of i (m).
    pub ri: f64,
    /// Radius of j (m); `∞` for a wall.
    pub rj: f64,
    /// Mass of i (kg).
    pub mi: f64,
    /// Mass of j (kg); `∞` for a wall.
    pub mj: f64,
    /// Effective radius R* = rᵢrⱼ/(rᵢ+rⱼ) (m); rᵢ for a wall.
    pub rstar: f64,
    /// Effective mass m* = mᵢmⱼ/(mᵢ+mⱼ) (kg); mᵢ for a wall.
    pub mstar: f64,
    /// Normal relative velocity of the contact points, (vᵢ − vⱼ)·n (m/s); negative approaching.
    pub vn: f64,
    /// Tangential relative velocity of the contact points, i relative to j (m/s).
    pub vt: Vec3,
    /// Relative angular velocity ωᵢ − ωⱼ (rad/s); ωᵢ for a wall.
    pub omega_rel: Vec3,
    /// Time step (s).
    pub dt: f64,
    /// True for a particle-wall contact.
    pub wall: bool,
}

/// What a law returns for one contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForce {
    /// Scalar normal force on i along n (N), positive repulsive, damping included.
    pub normal: f64,
    /// Tangential force on i (N), perpendicular to n. The core applies it at the contact point,
    /// which produces the lever-arm torques on both bodies.
    pub tangential: Vec3,
    /// Extra torque on i (rolling or twisting resistance, N·m); j receives its negative.
    pub torque: Vec3,
}

/// The per-contact law written by a law author (see the module docs).
pub trait PairLaw: Send + Sync + 'static {
    /// Per-contact history: a plain struct of `f64`s (`#[repr(C)]`, `Pod`), `Default` = fresh.
    type History: bytemuck::Pod + Default + Send + Sync;
    /// Registered name of the law (`type` in scenario files).
    fn name(&self) -> &str;
    /// Force and torque of one contact; may update the contact's history in place. Called exactly
    /// once per contact per step while δ > −[`range`](Self::range).
    fn interact(&self, c: &Contact, h: &mut Self::History) -> ContactForce;
    /// True when [`interact4`](Self::interact4) is a real batched implementation: the pair
    /// pass then evaluates the law four contacts at a time (compacting the pairs in range,
    /// compiled for AVX2 where the CPU has it). Default `false`: the pass calls
    /// [`interact`](Self::interact) pair by pair, as it always did.
    const BATCHED: bool = false;
    /// Force and torque of the four contacts of `c` at once, each lane exactly as
    /// [`interact`](Self::interact) would give it (the same bits), updating the histories
    /// `h[l]` of the [`active`](Contact4::active) lanes in place. What is returned for, or
    /// written to the history of, an inactive lane is discarded by the caller.
    ///
    /// The default calls `interact` lane by lane ([`batch::interact_lanewise`]). A law that overrides it (written on
    /// [`F4`] lanes, see [`batch`]) should also set [`BATCHED`](Self::BATCHED).
    #[inline(always)]
    fn interact4(&self, c: &Contact4, h: &mut [Self::History; 4]) -> ContactForce4 {
        batch::interact_lanewise(self, c, h)
    }
    /// Interaction range beyond touching (m), ≥ 0; e.g. the JKR break-off distance. Default 0.
    fn range(&self) -> f64 {
        0.0
    }
    /// Largest stable time step (s) for the smallest particle of this material pair, of radius
    /// `r_min` (m) and mass `m_min` (kg). A run with a larger step is refused unless forced.
    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64;
    /// Names of the history fields, in memory order, for checkpoints and docs.
    fn history_names(&self) -> Vec<String> {
        (0..std::mem::size_of::<Self::History>() / 8).map(|k| format!("h{k}")).collect()
    }
}

/// Force and torques of one pair, aligned with the pair list; the force on j is `-f`.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub struct PairOut {
    /// Force on i (N).
    pub f: Vec3,
    /// Torque on i (N·m).
    pub ti: Vec3,
    /// Torque on j (N·m).
    pub tj: Vec3,
}

impl PairOut {
    /// True when the pair exerted a force (touching, or within an adhesive range).
    #[inline(always)]
    pub fn active(&self) -> bool {
        self.f != Vec3::zeros()
    }
}

/// Position and radius of a particle, packed for the pair loop: `[x, y, z, r]` (m).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub struct PosRad(pub [f64; 4]);

/// Velocity, angular velocity and mass of a particle, packed in one cache line for the pair
/// loop: `[vx, vy, vz, ωx, ωy, ωz, m, 0]` (m/s, rad/s, kg).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub struct Kin(pub [f64; 8]);

/// Force and torque on the particle of one particle-wall contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallOut {
    /// Force on the particle (N); the wall receives `-f` at `point`.
    pub f: Vec3,
    /// Torque on the particle (N·m).
    pub t: Vec3,
    /// Contact point (m), for the wall's torque.
    pub point: Vec3,
    /// True when δ > 0.
    pub touching: bool,
}

/// Read-only inputs of a pair pass.
pub struct PairInput<'a> {
    /// Packed positions and radii, aligned with the particle arrays.
    pub pos_rad: &'a [PosRad],
    /// Packed velocities, angular velocities and masses.
    pub kin: &'a [Kin],
    /// Box lengths (m), for the minimum image on periodic axes.
    pub len: Vec3,
    /// Half box lengths (m).
    pub half_len: Vec3,
    /// Periodic flags per axis.
    pub periodic: [bool; 3],
    /// Time step (s).
    pub dt: f64,
}

/// The object-safe runtime model called once per step per law (see the module docs).
pub trait ContactModel: Send + Sync {
    /// Registered name.
    fn name(&self) -> &str;
    /// History length per contact, in `f64`s.
    fn history_len(&self) -> usize;
    /// Names of the history fields.
    fn history_names(&self) -> Vec<String>;
    /// Interaction range beyond contact (m).
    fn range(&self) -> f64;
    /// Largest stable time step (s) for a smallest particle of `r_min` (m), `m_min` (kg).
    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64;
    /// Forces of all pairs of this law, added to the particles through `sink` in pair-list
    /// order (deterministic for any thread count). `hist.len() == pairs.len() * history_len()`;
    /// `first` is [`first_pairs`](crate::first_pairs) of `pairs`; when `record` is given, each
    /// pair's output is also stored there. Only the core's force pass can call it (a
    /// [`ForceSink`] cannot be made outside dem-core), and no `first` can make two threads
    /// write one particle.
    #[doc(hidden)]
    fn pair_pass(
        &self,
        input: &PairInput<'_>,
        pairs: &[[u32; 2]],
        first: &[u32],
        hist: &mut [f64],
        sink: &mut ForceSink<'_>,
        record: Option<&mut [PairOut]>,
    );
    /// The most tensile normal force (N, negative = attraction) of a contact when it is pulled
    /// apart quasi-statically from its current state (`c`, `hist`) to separation in `steps`
    /// overlap decrements with zero relative velocity: the contact's pull-off force. The
    /// history is copied, never changed.
    fn probe_pull_off(&self, c: &Contact, hist: &[f64], steps: usize) -> f64;
    /// Forces of particle-wall contacts: `points[k]` is the wall point seen by particle
    /// `particles[k]`.
    fn wall_pass(&self, p: &Particles, dt: f64, particles: &[u32], points: &[WallPoint], hist: &mut [f64], out: &mut [WallOut]);
}

/// Wraps a [`PairLaw`] into a [`ContactModel`] with monomorphic, parallel loops.
///
/// Building the model checks the layout of the law's history at compile time
/// ([`HistoryLayout`]).
pub struct LawAdapter<L: PairLaw>(pub L);

/// Compile-time layout check of a contact-law history type `H` ([`PairLaw::History`]).
///
/// The core keeps a law's histories in one flat `Vec<f64>` per law (a
/// [`ContactStore`](crate::store::ContactStore) with `stride` `f64`s per contact, also the
/// checkpoint format) and views it as `&mut [H]` with `bytemuck::cast_slice_mut`. That view is
/// exact only when `size_of::<H>()` is a whole number of `f64`s and `align_of::<H>() ≤ 8`;
/// `bytemuck::Pod` (a `#[repr(C)]` struct without padding) is required by the trait bound.
/// Reading [`WORDS`](Self::WORDS), which [`LawAdapter`] does for every law it wraps, fails to
/// compile (error E0080, when the binary is built) for any other layout:
///
/// ```compile_fail,E0080
/// use dem_core::law::{ContactModel, LawAdapter, PairLaw};
/// use dem_core::{Contact, ContactForce};
///
/// /// 4 bytes: not a whole number of f64 words.
/// #[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
/// #[repr(C)]
/// struct Hist {
///     /// Largest overlap so far (m), in single precision.
///     delta_max: f32,
/// }
///
/// struct Law;
/// impl PairLaw for Law {
///     type History = Hist;
///     fn name(&self) -> &str {
///         "f32_history"
///     }
///     fn interact(&self, _c: &Contact, _h: &mut Hist) -> ContactForce {
///         ContactForce::default()
///     }
///     fn max_time_step(&self, _r_min: f64, _m_min: f64) -> f64 {
///         1.0
///     }
/// }
///
/// let model: Box<dyn ContactModel> = Box::new(LawAdapter(Law));
/// assert_eq!(model.history_len(), 0);
/// ```
///
/// With `delta_max: [f32; 2]` (8 bytes) or `f64` the same code builds; a `#[repr(C,
/// align(16))]` history fails like the one above.
///
/// ```
/// # use dem_core::law::{ContactModel, LawAdapter, PairLaw};
/// # use dem_core::{Contact, ContactForce};
/// #[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
/// #[repr(C)]
/// struct Hist {
///     /// Largest overlap so far (m), in single precision, and a spare word.
///     delta_max: [f32; 2],
/// }
/// # struct Law;
/// # impl PairLaw for Law {
/// #     type History = Hist;
/// #     fn name(&self) -> &str { "f32_history" }
/// #     fn interact(&self, _c: &Contact, _h: &mut Hist) -> ContactForce { ContactForce::default() }
/// #     fn max_time_step(&self, _r_min: f64, _m_min: f64) -> f64 { 1.0 }
/// # }
/// let model: Box<dyn ContactModel> = Box::new(LawAdapter(Law));
/// assert_eq!(model.history_len(), 1);
/// ```
pub struct HistoryLayout<H>(PhantomData<H>);

impl<H: bytemuck::Pod> HistoryLayout<H> {
    /// Number of `f64` words of one history value (0 for `()`).
    pub const WORDS: usize = {
        assert!(
            std::mem::size_of::<H>() / 8 * 8 == std::mem::size_of::<H>(),
            "a contact-law history must be a whole number of f64 words (size a multiple of 8 bytes)"
        );
        assert!(
            std::mem::align_of::<H>() <= 8,
            "a contact-law history must have an alignment of at most 8 bytes"
        );
        std::mem::size_of::<H>() / 8
    };
}

/// The contact geometry of the pair (i, j) of `p` (minimum image with box lengths `len` on
/// `periodic` axes), as the core builds it for the laws; `None` beyond `rᵢ + rⱼ + range`.
/// For analysis and tests; the force pass uses an inlined equivalent on packed arrays.
pub fn pair_contact(p: &Particles, len: &Vec3, periodic: [bool; 3], i: usize, j: usize, range: f64, dt: f64) -> Option<Contact> {
    let mut d = p.pos[i] - p.pos[j];
    for k in 0..3 {
        if periodic[k] {
            d[k] -= len[k] * (d[k] / len[k]).round();
        }
    }
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let rsum = ri + rj;
    let dist = d.norm();
    if dist >= rsum + range || dist == 0.0 {
        return None;
    }
    let n = d / dist;
    let delta = rsum - dist;
    let shrink = 1.0 - delta / rsum;
    let (ai, aj) = (ri * shrink, rj * shrink);
    let (wi, wj) = (p.omega[i], p.omega[j]);
    let vrel = p.vel[i] - p.vel[j] - (wi * ai + wj * aj).cross(&n);
    let vn = vrel.dot(&n);
    let (mi, mj) = (p.mass[i], p.mass[j]);
    Some(Contact {
        delta,
        n,
        ri,
        rj,
        mi,
        mj,
        rstar: ri * rj / rsum,
        mstar: mi * mj / (mi + mj),
        vn,
        vt: vrel - n * vn,
        omega_rel: wi - wj,
        dt,
        wall: false,
    })
}

/// Minimum number of contacts per rayon task (the split never changes results).
const MIN_LEN: usize = 512;

/// The read-only inputs of the pair loop, copied into the loop's closure so that the
/// compiler keeps them in registers (nothing written by the scatter can alias them).
#[derive(Clone, Copy)]
struct PairEnv<'a> {
    pos_rad: &'a [PosRad],
    kin: &'a [Kin],
    len: [f64; 3],
    /// Half box length on periodic axes, `∞` on the others (no image shift there).
    half: [f64; 3],
    dt: f64,
    range: f64,
}

impl<'a> PairEnv<'a> {
    fn new(inp: &PairInput<'a>, range: f64) -> Self {
        let half: [f64; 3] = std::array::from_fn(|k| if inp.periodic[k] { inp.half_len[k] } else { f64::INFINITY });
        PairEnv {
            pos_rad: inp.pos_rad,
            kin: inp.kin,
            len: [inp.len.x, inp.len.y, inp.len.z],
            half,
            dt: inp.dt,
            range,
        }
    }
}

impl PairEnv<'_> {
    /// True when the pair is within the law's range: the test of [`eval_pair`].
    /// A NaN separation counts as in range, as there (the law then sees it).
    #[inline(always)]
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the NaN case, deliberately
    fn in_range(&self, pr: [u32; 2]) -> bool {
        let (d, ri, rj) = self.separation(pr[0] as usize, pr[1] as usize);
        let cut = ri + rj + self.range;
        !(d.norm_squared() >= cut * cut)
    }

    /// Minimum-image separation xᵢ − xⱼ (m) and radii of the pair.
    #[inline(always)]
    fn separation(&self, i: usize, j: usize) -> (Vec3, f64, f64) {
        let (a, b) = (&self.pos_rad[i].0, &self.pos_rad[j].0);
        let mut d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        for ((dk, half), len) in d.iter_mut().zip(self.half).zip(self.len) {
            // Positions are wrapped at each rebuild and move less than the skin between
            // rebuilds, so one shift gives the minimum image; branch-free (half = ∞ off the
            // periodic axes).
            let shift = (*dk > half) as i32 - (*dk < -half) as i32;
            *dk -= shift as f64 * len;
        }
        (Vec3::new(d[0], d[1], d[2]), a[3], b[3])
    }
}

#[inline(always)]
fn eval_pair<L: PairLaw>(law: &L, env: &PairEnv<'_>, pr: [u32; 2], h: &mut L::History) -> Option<PairOut> {
    let (i, j) = (pr[0] as usize, pr[1] as usize);
    let (d, ri, rj) = env.separation(i, j);
    let range = env.range;
    let rsum = ri + rj;
    let cut = rsum + range;
    let dist2 = d.norm_squared();
    if dist2 >= cut * cut {
        *h = L::History::default();
        return None;
    }
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let delta = rsum - dist;
    let inv_rsum = 1.0 / rsum;
    let shrink = 1.0 - delta * inv_rsum;
    let ai = ri * shrink;
    let aj = rj * shrink;
    let (ki, kj) = (&env.kin[i].0, &env.kin[j].0);
    let wi = Vec3::new(ki[3], ki[4], ki[5]);
    let wj = Vec3::new(kj[3], kj[4], kj[5]);
    let vrel = Vec3::new(ki[0] - kj[0], ki[1] - kj[1], ki[2] - kj[2]) - (wi * ai + wj * aj).cross(&n);
    let vn = vrel.dot(&n);
    let (mi, mj) = (ki[6], kj[6]);
    let c = Contact {
        delta,
        n,
        ri,
        rj,
        mi,
        mj,
        rstar: ri * rj * inv_rsum,
        mstar: mi * mj / (mi + mj),
        vn,
        vt: vrel - n * vn,
        omega_rel: wi - wj,
        dt: env.dt,
        wall: false,
    };
    let cf = law.interact(&c, h);
    let nxt = n.cross(&cf.tangential);
    Some(PairOut {
        f: n * cf.normal + cf.tangential,
        ti: cf.torque - nxt * ai,
        tj: -cf.torque - nxt * aj,
    })
}

#[inline(always)]
fn eval_wall<L: PairLaw>(law: &L, p: &Particles, dt: f64, k: usize, w: &WallPoint, h: &mut L::History, range: f64) -> WallOut {
    let ri = p.radius[k];
    let delta = ri - w.distance;
    if delta <= -range {
        *h = L::History::default();
        return WallOut::default();
    }
    let n = w.normal;
    // Lever arm from the centre to the contact point: rᵢ, the limit rⱼ → ∞ of the pair rule
    // aᵢ = rᵢ(1 − δ/(rᵢ + rⱼ)), so a wall and a huge rigid sphere give the same spin.
    let ai = ri;
    let wi = p.omega[k];
    let vrel = p.vel[k] - (wi * ai).cross(&n) - w.velocity;
    let vn = vrel.dot(&n);
    let c = Contact {
        delta,
        n,
        ri,
        rj: f64::INFINITY,
        mi: p.mass[k],
        mj: f64::INFINITY,
        rstar: ri,
        mstar: p.mass[k],
        vn,
        vt: vrel - n * vn,
        omega_rel: wi,
        dt,
        wall: true,
    };
    let cf = law.interact(&c, h);
    WallOut {
        f: n * cf.normal + cf.tangential,
        t: cf.torque - n.cross(&cf.tangential) * ai,
        point: p.pos[k] - n * ai,
        touching: delta > 0.0,
    }
}

impl<L: PairLaw> ContactModel for LawAdapter<L> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn history_len(&self) -> usize {
        HistoryLayout::<L::History>::WORDS
    }
    fn history_names(&self) -> Vec<String> {
        self.0.history_names()
    }
    fn range(&self) -> f64 {
        self.0.range()
    }
    fn max_time_step(&self, r_min: f64, m_min: f64) -> f64 {
        self.0.max_time_step(r_min, m_min)
    }
    fn probe_pull_off(&self, c: &Contact, hist: &[f64], steps: usize) -> f64 {
        let mut h = L::History::default();
        if std::mem::size_of::<L::History>() > 0 {
            let hs: &[L::History] = bytemuck::cast_slice(hist);
            h = hs[0];
        }
        let mut cc = *c;
        cc.vn = 0.0;
        cc.vt = Vec3::zeros();
        cc.omega_rel = Vec3::zeros();
        let mut fmin = f64::INFINITY;
        let d0 = c.delta.max(0.0);
        let extra = self.0.range();
        let n = steps.max(2);
        for k in 0..=n {
            cc.delta = d0 - (d0 + extra) * k as f64 / n as f64;
            if k == n {
                cc.delta = -extra;
            }
            let f = self.0.interact(&cc, &mut h).normal;
            fmin = fmin.min(f);
        }
        fmin.min(0.0)
    }
    fn pair_pass(
        &self,
        inp: &PairInput<'_>,
        pairs: &[[u32; 2]],
        first: &[u32],
        hist: &mut [f64],
        sink: &mut ForceSink<'_>,
        record: Option<&mut [PairOut]>,
    ) {
        let _ = HistoryLayout::<L::History>::WORDS; // the compile-time layout check
        let law = &self.0;
        let env = PairEnv::new(inp, law.range());
        if let (true, Some(lanes)) = (L::BATCHED, batch::pass_lanes()) {
            let kernel = kernel::Batched { law, env, lanes };
            if std::mem::size_of::<L::History>() == 0 {
                let mut hs = vec![L::History::default(); pairs.len()];
                scatter_chunks(pairs, first, &mut hs, record, sink, &kernel);
            } else {
                let hs: &mut [L::History] = bytemuck::cast_slice_mut(hist);
                scatter_chunks(pairs, first, hs, record, sink, &kernel);
            }
            return;
        }
        let eval = move |pr, h: &mut L::History| eval_pair(law, &env, pr, h);
        if std::mem::size_of::<L::History>() == 0 {
            // a zero-sized history: the Vec never allocates
            let mut hs = vec![L::History::default(); pairs.len()];
            scatter_pass(pairs, first, &mut hs, record, sink, eval);
        } else {
            let hs: &mut [L::History] = bytemuck::cast_slice_mut(hist);
            scatter_pass(pairs, first, hs, record, sink, eval);
        }
    }
    fn wall_pass(&self, p: &Particles, dt: f64, parts: &[u32], points: &[WallPoint], hist: &mut [f64], out: &mut [WallOut]) {
        let _ = HistoryLayout::<L::History>::WORDS; // the compile-time layout check
        let law = &self.0;
        let range = law.range();
        if std::mem::size_of::<L::History>() == 0 {
            for ((k, w), o) in parts.iter().zip(points).zip(out.iter_mut()) {
                let mut h = L::History::default();
                *o = eval_wall(law, p, dt, *k as usize, w, &mut h, range);
            }
        } else {
            let hs: &mut [L::History] = bytemuck::cast_slice_mut(hist);
            parts
                .par_iter()
                .zip(points.par_iter())
                .zip(hs.par_iter_mut())
                .zip(out.par_iter_mut())
                .with_min_len(MIN_LEN)
                .for_each(|(((k, w), h), o)| *o = eval_wall(law, p, dt, *k as usize, w, h, range));
        }
    }
}

/// Scenario-side configuration of a contact law, deserialised through `typetag` with the tag
/// `type` (e.g. `type = "hertz_mindlin"`). It builds the runtime model for one material pair.
#[typetag::serde(tag = "type")]
pub trait ContactLawConfig: std::fmt::Debug + Send + Sync {
    /// Checks parameter ranges; the message names the key and its allowed range.
    fn validate(&self) -> anyhow::Result<()> {
        Ok(())
    }
    /// Builds the runtime model for contacts between materials `a` and `b` (a wall's material for
    /// particle-wall contacts).
    fn build(&self, a: &Material, b: &Material) -> anyhow::Result<Box<dyn ContactModel>>;
}

/// One documented parameter of a plugin.
#[derive(Clone, Copy, Debug)]
pub struct ParamDoc {
    /// Key in the scenario file.
    pub name: &'static str,
    /// SI unit, or "-" for dimensionless.
    pub unit: &'static str,
    /// Default as written in TOML, or "" when required.
    pub default: &'static str,
    /// Meaning and allowed range.
    pub doc: &'static str,
    /// A value the parameter may take, as written in TOML (`1e5`, `"platen"`, `[0, 0, 1]`), or
    /// "" for none. A plugin's *minimal table* holds the parameters without a default that
    /// have an example: every required parameter, and one key of each group of alternatives
    /// (`ge` / `le`). The plugin test (`crates/dem-cli/tests/plugins.rs`) deserialises every
    /// plugin from its minimal table, and from that table plus each optional parameter at its
    /// default and at its example; `docs/plugins.md` explains the rules.
    pub example: &'static str,
}

impl ParamDoc {
    /// A required parameter: its key `name`, SI `unit` ("-" when dimensionless), an
    /// `example` value as written in TOML, and `doc` (meaning and allowed range).
    pub const fn required(name: &'static str, unit: &'static str, example: &'static str, doc: &'static str) -> Self {
        Self {
            name,
            unit,
            default: "",
            doc,
            example,
        }
    }

    /// An optional parameter with its `default` as written in TOML (`0`, `"rescaled"`,
    /// `{ model = "none" }`), or a short phrase for a default worked out at build time (`the
    /// wall's area`, `none`); SI `unit` ("-" when dimensionless) and `doc` as for
    /// [`required`](Self::required).
    pub const fn optional(name: &'static str, unit: &'static str, default: &'static str, doc: &'static str) -> Self {
        Self {
            name,
            unit,
            default,
            doc,
            example: "",
        }
    }

    /// One key of a group of alternatives without a default (`ge` or `le`, `target_stress` or
    /// `target_force`): listed as required; give an `example` (TOML) to exactly one key of the
    /// group (it goes into the minimal table), "" to the others. SI `unit` and `doc` as for
    /// [`required`](Self::required).
    pub const fn alternative(name: &'static str, unit: &'static str, example: &'static str, doc: &'static str) -> Self {
        Self {
            name,
            unit,
            default: "",
            doc,
            example,
        }
    }

    /// The same parameter with `example`, a value as written in TOML (for an optional
    /// parameter: a value other than the default that it accepts, checked by the plugin test).
    pub const fn with_example(self, example: &'static str) -> Self {
        Self { example, ..self }
    }

    /// True when the parameter has no default (required, or one of a group of alternatives).
    pub const fn is_required(&self) -> bool {
        self.default.is_empty()
    }
}

/// Description of a registered plugin (contact law, wall type, bond model), collected with
/// `inventory` and listed by `dem models`.
#[derive(Clone, Copy, Debug)]
pub struct LawDescriptor {
    /// "contact law", "wall" or "bond model".
    pub kind: &'static str,
    /// The `type` tag in scenario files.
    pub name: &'static str,
    /// One-paragraph description with the reference it implements.
    pub summary: &'static str,
    /// Parameters.
    pub params: &'static [ParamDoc],
}

inventory::collect!(LawDescriptor);

/// Every registered descriptor, sorted by kind and name.
pub fn registered() -> Vec<&'static LawDescriptor> {
    let mut v: Vec<&'static LawDescriptor> = inventory::iter::<LawDescriptor>.into_iter().collect();
    v.sort_by_key(|d| (d.kind, d.name));
    v
}

/// Registers a plugin descriptor (use in the crate that defines the plugin).
#[macro_export]
macro_rules! register_descriptor {
    ($d:expr) => {
        $crate::__private::inventory::submit! { $d }
    };
}
