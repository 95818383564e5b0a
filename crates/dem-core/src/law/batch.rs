//! Four contacts at once: the lane types of the batched law interface
//! ([`PairLaw::interact4`]).
//!
//! [`F4`] holds one `f64` per lane and [`M4`] one flag per lane. Their operations are plain
//! lane-by-lane IEEE operations (`+ − × ÷ √`, `min`, `max`, comparisons, selects): no fused
//! multiply-add and no approximate reciprocal or root, so a law written on `F4` in the same
//! order of operations as its scalar `interact` gives the same bits in every lane. On x86-64
//! they are AVX instructions on 256-bit registers (the batched pass runs only where AVX2 is
//! detected at run time, and an `F4` can only be made through a [`Lanes`] token, which proves
//! it); elsewhere plain `[f64; 4]` arithmetic.
//!
//! A branch of the scalar law becomes a [`F4::select`] between both results: each lane takes
//! exactly the value the scalar branch would have produced. The lanes that were not taken may
//! compute infinities or NaNs (a division by a zero stiffness, a root of a negative number);
//! they are discarded, and IEEE arithmetic never traps.
//!
//! `min` and `max` follow `f64::min`/`f64::max` (a NaN operand gives the other one); for
//! `min(±0, ∓0)`, which `f64::min` leaves open, they return the second operand, as the
//! scalar code compiled for x86-64 does with a constant second operand.

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)] // AVX intrinsics; see the soundness argument of the module
mod avx;
#[cfg(not(target_arch = "x86_64"))]
mod portable;
#[cfg(target_arch = "x86_64")]
use avx as imp;
#[cfg(not(target_arch = "x86_64"))]
use portable as imp;

use crate::law::{Contact, ContactForce, PairLaw};
use crate::scatter::{run_simd, SimdKernel};
use crate::Vec3;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Number of lanes of the batched law interface.
pub const LANES: usize = 4;

/// Proof that this CPU runs the lane code: AVX2 on x86-64 (detected at run time), any CPU
/// elsewhere. Every [`F4`] and [`M4`] is made from one, directly or from other lane values.
#[derive(Clone, Copy, Debug)]
pub struct Lanes(());

/// The environment variable that switches the pair pass to the scalar loop:
/// `DEM_PAIR_KERNEL=scalar` (any other value, or none, lets the pass use the batched loop
/// where the law has one and the CPU runs it). Read once per process. Results are the same
/// bits either way; the switch is for timing A/B and for ruling the batched loop out.
pub const PAIR_KERNEL_ENV: &str = "DEM_PAIR_KERNEL";

/// True unless [`PAIR_KERNEL_ENV`] asks for the scalar pass (read once, cached).
fn batched_allowed() -> bool {
    static ALLOWED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ALLOWED.get_or_init(|| std::env::var_os(PAIR_KERNEL_ENV).is_none_or(|v| v != "scalar"))
}

/// The token the pair pass runs the batched loop with: [`Lanes::detect`], unless
/// [`PAIR_KERNEL_ENV`]` = scalar`.
#[inline]
pub fn pass_lanes() -> Option<Lanes> {
    if batched_allowed() {
        Lanes::detect()
    } else {
        None
    }
}

/// Which pair loop the built-in batched laws run in this process, for reports (e.g. the
/// `dem bench` JSON): `"batched-avx2"` (x86-64 with AVX2), `"batched-portable"` (other
/// architectures) or `"scalar"` (no AVX2, or [`PAIR_KERNEL_ENV`]` = scalar`).
pub fn pair_kernel_name() -> &'static str {
    match pass_lanes() {
        None => "scalar",
        Some(_) if cfg!(target_arch = "x86_64") => "batched-avx2",
        Some(_) => "batched-portable",
    }
}

impl Lanes {
    /// The token, or `None` when the CPU lacks AVX2 (x86-64); the batched pair pass then
    /// falls back to the scalar one. Cheap (std caches the detection).
    #[inline(always)]
    pub fn detect() -> Option<Lanes> {
        if imp::detect() {
            Some(Lanes(()))
        } else {
            None
        }
    }

    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(self, x: f64) -> F4 {
        F4(imp::splat(x))
    }

    /// Every lane 0.
    #[inline(always)]
    pub fn zero(self) -> F4 {
        self.splat(0.0)
    }

    /// The lanes `a[0..4]`.
    #[inline(always)]
    pub fn f4(self, a: [f64; 4]) -> F4 {
        F4(imp::load(a))
    }

    /// The lanes `b[0..4]` as a mask.
    #[inline(always)]
    pub fn m4(self, b: [bool; 4]) -> M4 {
        M4(imp::mask(b))
    }

    /// The zero vector in every lane.
    #[inline(always)]
    pub fn zero3(self) -> V4 {
        [self.zero(); 3]
    }

    /// The columns of four rows: `out[k]` holds `rows[l][k]` in lane `l`.
    #[inline(always)]
    pub fn transpose(self, rows: [&[f64; 4]; 4]) -> [F4; 4] {
        // (no closures in the lane code: a closure is not compiled into the AVX2 copy)
        let [a, b, c, d] = imp::transpose(rows);
        [F4(a), F4(b), F4(c), F4(d)]
    }
}

/// One `f64` per lane (unit of whatever it holds). Made through [`Lanes`].
#[derive(Clone, Copy)]
pub struct F4(imp::V);

/// One flag per lane (a lane mask). Made through [`Lanes`] or by comparing [`F4`]s.
#[derive(Clone, Copy)]
pub struct M4(imp::V);

/// A 3-vector per lane, component by component: `[x, y, z]`.
pub type V4 = [F4; 3];

impl std::fmt::Debug for F4 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "F4({:?})", self.to_array())
    }
}

impl std::fmt::Debug for M4 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "M4({:?})", self.to_array())
    }
}

impl F4 {
    /// The token this value proves.
    #[inline(always)]
    pub fn lanes(self) -> Lanes {
        Lanes(())
    }

    /// The four lanes.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 4] {
        imp::store(self.0)
    }

    /// Lane `l` (< 4).
    #[inline(always)]
    pub fn lane(self, l: usize) -> f64 {
        self.to_array()[l]
    }

    /// The same lanes with lane `l` (< 4) replaced by `x`.
    #[inline(always)]
    pub fn with_lane(self, l: usize, x: f64) -> F4 {
        let mut a = self.to_array();
        a[l] = x;
        F4(imp::load(a))
    }

    /// Lane by lane `f(self)` (scalar code per lane, e.g. `powf`).
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> F4 {
        F4(imp::load(self.to_array().map(f)))
    }

    /// Lane by lane `f(self, o)` (scalar code per lane).
    #[inline(always)]
    pub fn zip(self, o: F4, f: impl Fn(f64, f64) -> f64) -> F4 {
        let (a, b) = (self.to_array(), o.to_array());
        F4(imp::load([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]))
    }

    /// Correctly rounded square root of each lane (`f64::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        F4(imp::sqrt(self.0))
    }

    /// `f64::min` of each lane (see the module docs for NaN and signed zeros).
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        F4(imp::min(self.0, o.0))
    }

    /// `f64::max` of each lane (see the module docs for NaN and signed zeros).
    #[inline(always)]
    pub fn max(self, o: F4) -> F4 {
        F4(imp::max(self.0, o.0))
    }

    /// `self < o` per lane (false with a NaN).
    #[inline(always)]
    pub fn cmp_lt(self, o: F4) -> M4 {
        M4(imp::lt(self.0, o.0))
    }

    /// `self <= o` per lane (false with a NaN).
    #[inline(always)]
    pub fn cmp_le(self, o: F4) -> M4 {
        M4(imp::le(self.0, o.0))
    }

    /// `self > o` per lane (false with a NaN).
    #[inline(always)]
    pub fn cmp_gt(self, o: F4) -> M4 {
        M4(imp::gt(self.0, o.0))
    }

    /// `self >= o` per lane (false with a NaN).
    #[inline(always)]
    pub fn cmp_ge(self, o: F4) -> M4 {
        M4(imp::ge(self.0, o.0))
    }

    /// `self == o` per lane (false with a NaN).
    #[inline(always)]
    pub fn cmp_eq(self, o: F4) -> M4 {
        M4(imp::eq(self.0, o.0))
    }

    /// Per lane: `a` where `m` is set, else `b` (the scalar `if m { a } else { b }`).
    #[inline(always)]
    pub fn select(m: M4, a: F4, b: F4) -> F4 {
        F4(imp::select(m.0, a.0, b.0))
    }
}

impl M4 {
    /// The token this value proves.
    #[inline(always)]
    pub fn lanes(self) -> Lanes {
        Lanes(())
    }

    /// The lanes as bits 0-3 (bit `l` set when lane `l` is).
    #[inline(always)]
    pub fn bits(self) -> u32 {
        imp::bits(self.0)
    }

    /// The four flags.
    #[inline(always)]
    pub fn to_array(self) -> [bool; 4] {
        let b = self.bits();
        [b & 1 != 0, b & 2 != 0, b & 4 != 0, b & 8 != 0]
    }

    /// Lane `l` (< 4).
    #[inline(always)]
    pub fn lane(self, l: usize) -> bool {
        self.bits() >> l & 1 != 0
    }

    /// The same flags with lane `l` (< 4) set to `b`.
    #[inline(always)]
    pub fn with_lane(self, l: usize, b: bool) -> M4 {
        let mut a = self.to_array();
        a[l] = b;
        M4(imp::mask(a))
    }

    /// True when any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.bits() != 0
    }

    /// True when every lane is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.bits() == 15
    }
}

impl Not for M4 {
    type Output = M4;
    #[inline(always)]
    fn not(self) -> M4 {
        M4(imp::not(self.0))
    }
}

impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        M4(imp::and(self.0, o.0))
    }
}

impl BitOr for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitor(self, o: M4) -> M4 {
        M4(imp::or(self.0, o.0))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(imp::$f(self.0, o.0))
            }
        }
        impl $tr<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                F4(imp::$f(self.0, imp::splat(o)))
            }
        }
        impl $tr<F4> for f64 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(imp::$f(imp::splat(self), o.0))
            }
        }
    };
}
lane_op!(Add, add);
lane_op!(Sub, sub);
lane_op!(Mul, mul);
lane_op!(Div, div);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(imp::neg(self.0))
    }
}

/// `a · b` per lane, summed as nalgebra's `dot` does: `(aₓbₓ + a_yb_y) + a_zb_z`.
#[inline(always)]
pub fn dot4(a: &V4, b: &V4) -> F4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `|a|²` per lane, `(aₓ² + a_y²) + a_z²` (nalgebra's `norm_squared`).
#[inline(always)]
pub fn norm2_4(a: &V4) -> F4 {
    dot4(a, a)
}

/// `a × b` per lane, with nalgebra's `cross` formulas.
#[inline(always)]
pub fn cross4(a: &V4, b: &V4) -> V4 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// `a + b` per lane and component.
#[inline(always)]
pub fn add4(a: &V4, b: &V4) -> V4 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a − b` per lane and component.
#[inline(always)]
pub fn sub4(a: &V4, b: &V4) -> V4 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a s` per lane and component.
#[inline(always)]
pub fn scale4(a: &V4, s: F4) -> V4 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `−a` per lane and component.
#[inline(always)]
pub fn neg4(a: &V4) -> V4 {
    [-a[0], -a[1], -a[2]]
}

/// Per lane and component: `a` where `m` is set, else `b`.
#[inline(always)]
pub fn select4(m: M4, a: &V4, b: &V4) -> V4 {
    [F4::select(m, a[0], b[0]), F4::select(m, a[1], b[1]), F4::select(m, a[2], b[2])]
}

/// Lane `l` (< 4) of `v` as a [`Vec3`].
#[inline(always)]
pub fn lane3(v: &V4, l: usize) -> Vec3 {
    Vec3::new(v[0].lane(l), v[1].lane(l), v[2].lane(l))
}

/// Writes `x` into lane `l` (< 4) of `v`.
#[inline(always)]
pub fn set_lane3(v: &mut V4, l: usize, x: &Vec3) {
    v[0] = v[0].with_lane(l, x.x);
    v[1] = v[1].with_lane(l, x.y);
    v[2] = v[2].with_lane(l, x.z);
}

/// The four vectors `v[l]` as lanes.
#[inline(always)]
pub fn v4_from(lanes: Lanes, v: [&[f64; 3]; 4]) -> V4 {
    [
        lanes.f4([v[0][0], v[1][0], v[2][0], v[3][0]]),
        lanes.f4([v[0][1], v[1][1], v[2][1], v[3][1]]),
        lanes.f4([v[0][2], v[1][2], v[2][2], v[3][2]]),
    ]
}

/// The four lanes of `v` as `[f64; 3]`s.
#[inline(always)]
pub fn v4_to(v: &V4) -> [[f64; 3]; 4] {
    let (x, y, z) = (v[0].to_array(), v[1].to_array(), v[2].to_array());
    [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]], [x[3], y[3], z[3]]]
}

/// Four [`Contact`]s in structure-of-arrays form, one per lane, with the same fields, units and
/// sign conventions (normal from j to i, δ > 0 in contact, velocities of i relative to j).
///
/// `active` marks the lanes that hold a contact the law must evaluate (the scalar `interact`
/// would be called for it: δ > −[`range`](super::PairLaw::range)). The other lanes are padding
/// with arbitrary finite or non-finite values; the caller discards whatever the law returns
/// for them and whatever it writes to their histories.
#[derive(Clone, Copy, Debug)]
pub struct Contact4 {
    /// Lanes holding a contact.
    pub active: M4,
    /// Normal overlap δ (m); see [`Contact::delta`].
    pub delta: F4,
    /// Unit normal from j to i.
    pub n: V4,
    /// Radius of i (m).
    pub ri: F4,
    /// Radius of j (m); `∞` for a wall.
    pub rj: F4,
    /// Mass of i (kg).
    pub mi: F4,
    /// Mass of j (kg); `∞` for a wall.
    pub mj: F4,
    /// Effective radius R* (m).
    pub rstar: F4,
    /// Effective mass m* (kg).
    pub mstar: F4,
    /// Normal relative velocity (vᵢ − vⱼ)·n of the contact points (m/s); negative approaching.
    pub vn: F4,
    /// Tangential relative velocity of the contact points, i relative to j (m/s).
    pub vt: V4,
    /// Relative angular velocity ωᵢ − ωⱼ (rad/s).
    pub omega_rel: V4,
    /// Time step (s).
    pub dt: F4,
    /// Particle-wall contacts.
    pub wall: M4,
}

impl Contact4 {
    /// The token the batch proves.
    #[inline(always)]
    pub fn lanes(&self) -> Lanes {
        self.delta.lanes()
    }

    /// The contact of lane `l` (< 4).
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Contact {
        Contact {
            delta: self.delta.lane(l),
            n: lane3(&self.n, l),
            ri: self.ri.lane(l),
            rj: self.rj.lane(l),
            mi: self.mi.lane(l),
            mj: self.mj.lane(l),
            rstar: self.rstar.lane(l),
            mstar: self.mstar.lane(l),
            vn: self.vn.lane(l),
            vt: lane3(&self.vt, l),
            omega_rel: lane3(&self.omega_rel, l),
            dt: self.dt.lane(l),
            wall: self.wall.lane(l),
        }
    }

    /// The contacts of the four lanes (see [`lane`](Self::lane)).
    #[inline(always)]
    pub fn to_lanes(&self) -> [Contact; 4] {
        let (delta, ri, rj, mi, mj) = (
            self.delta.to_array(),
            self.ri.to_array(),
            self.rj.to_array(),
            self.mi.to_array(),
            self.mj.to_array(),
        );
        let (rstar, mstar, vn, dt) = (self.rstar.to_array(), self.mstar.to_array(), self.vn.to_array(), self.dt.to_array());
        let (n, vt, w) = (v4_to(&self.n), v4_to(&self.vt), v4_to(&self.omega_rel));
        let wall = self.wall.bits();
        let lane = |l: usize| Contact {
            delta: delta[l],
            n: n[l].into(),
            ri: ri[l],
            rj: rj[l],
            mi: mi[l],
            mj: mj[l],
            rstar: rstar[l],
            mstar: mstar[l],
            vn: vn[l],
            vt: vt[l].into(),
            omega_rel: w[l].into(),
            dt: dt[l],
            wall: wall >> l & 1 != 0,
        };
        [lane(0), lane(1), lane(2), lane(3)]
    }

    /// The batch with lane `l` holding `cs[l]`, active where `Some`; the inactive lanes
    /// hold a copy of an active one (or zeros).
    pub fn from_lanes(lanes: Lanes, cs: [Option<Contact>; 4]) -> Self {
        let pad = cs.iter().flatten().next().copied().unwrap_or(Contact {
            delta: 0.0,
            n: Vec3::zeros(),
            ri: 0.0,
            rj: 0.0,
            mi: 0.0,
            mj: 0.0,
            rstar: 0.0,
            mstar: 0.0,
            vn: 0.0,
            vt: Vec3::zeros(),
            omega_rel: Vec3::zeros(),
            dt: 0.0,
            wall: false,
        });
        let c = cs.map(|c| c.unwrap_or(pad));
        let f = |g: fn(&Contact) -> f64| lanes.f4([g(&c[0]), g(&c[1]), g(&c[2]), g(&c[3])]);
        let v =
            |g: fn(&Contact) -> &Vec3| -> V4 { std::array::from_fn(|k| lanes.f4([g(&c[0])[k], g(&c[1])[k], g(&c[2])[k], g(&c[3])[k]])) };
        Contact4 {
            active: lanes.m4(cs.map(|c| c.is_some())),
            delta: f(|c| c.delta),
            n: v(|c| &c.n),
            ri: f(|c| c.ri),
            rj: f(|c| c.rj),
            mi: f(|c| c.mi),
            mj: f(|c| c.mj),
            rstar: f(|c| c.rstar),
            mstar: f(|c| c.mstar),
            vn: f(|c| c.vn),
            vt: v(|c| &c.vt),
            omega_rel: v(|c| &c.omega_rel),
            dt: f(|c| c.dt),
            wall: lanes.m4(c.map(|c| c.wall)),
        }
    }
}

/// What a law returns for four contacts: [`ContactForce`] per lane (normal force on i along n,
/// N, positive repulsive; tangential force on i, N; extra torque on i, N·m).
#[derive(Clone, Copy, Debug)]
pub struct ContactForce4 {
    /// Scalar normal force on i along n (N), positive repulsive.
    pub normal: F4,
    /// Tangential force on i (N).
    pub tangential: V4,
    /// Extra torque on i (N·m); j receives its negative.
    pub torque: V4,
}

impl ContactForce4 {
    /// No force in any lane.
    #[inline(always)]
    pub fn zero(lanes: Lanes) -> Self {
        ContactForce4 {
            normal: lanes.zero(),
            tangential: lanes.zero3(),
            torque: lanes.zero3(),
        }
    }

    /// The force of lane `l` (< 4).
    #[inline(always)]
    pub fn lane(&self, l: usize) -> ContactForce {
        ContactForce {
            normal: self.normal.lane(l),
            tangential: lane3(&self.tangential, l),
            torque: lane3(&self.torque, l),
        }
    }

    /// The forces `f[l]` as lanes.
    #[inline(always)]
    pub fn from_lanes(lanes: Lanes, f: [ContactForce; 4]) -> Self {
        let t = [&f[0].tangential, &f[1].tangential, &f[2].tangential, &f[3].tangential];
        let m = [&f[0].torque, &f[1].torque, &f[2].torque, &f[3].torque];
        ContactForce4 {
            normal: lanes.f4([f[0].normal, f[1].normal, f[2].normal, f[3].normal]),
            tangential: v4_from(lanes, t.map(|v| v.as_ref())),
            torque: v4_from(lanes, m.map(|v| v.as_ref())),
        }
    }

    /// Puts `f` into lane `l` (< 4).
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, f: &ContactForce) {
        self.normal = self.normal.with_lane(l, f.normal);
        set_lane3(&mut self.tangential, l, &f.tangential);
        set_lane3(&mut self.torque, l, &f.torque);
    }
}

/// [`PairLaw::interact`] lane by lane on the active lanes of `c`: the default
/// [`PairLaw::interact4`], and the fallback of a batched law for the configurations its lane
/// code does not cover. Forces in N, torques in N·m; updates the histories of the active lanes.
#[inline(always)]
pub fn interact_lanewise<L: PairLaw + ?Sized>(law: &L, c: &Contact4, h: &mut [L::History; 4]) -> ContactForce4 {
    let mut f = [ContactForce::default(); 4];
    let active = c.active.bits();
    let cs = c.to_lanes();
    for (l, ((hl, fl), cl)) in h.iter_mut().zip(f.iter_mut()).zip(cs.iter()).enumerate() {
        if active >> l & 1 != 0 {
            *fl = law.interact(cl, hl);
        }
    }
    ContactForce4::from_lanes(c.lanes(), f)
}

/// `law.interact4` over batches of four contacts: `out[b]` = `law.interact4(&cs[b], &mut
/// hs[b])`, compiled as in the pair pass (the AVX2 copy where the CPU has AVX2, detected at
/// run time; the portable copy otherwise). For tests and benchmarks of a batched law.
///
/// # Panics
/// When the three slices differ in length.
pub fn interact4_batches<L: PairLaw>(law: &L, cs: &[Contact4], hs: &mut [[L::History; 4]], out: &mut [ContactForce4]) {
    assert!(
        cs.len() == hs.len() && cs.len() == out.len(),
        "interact4_batches: slices of different lengths"
    );
    let Some(c) = cs.first() else { return };
    run_simd(c.lanes(), Batches { law, cs, hs, out })
}

/// [`interact4_batches`] as a kernel.
struct Batches<'a, L: PairLaw> {
    law: &'a L,
    cs: &'a [Contact4],
    hs: &'a mut [[L::History; 4]],
    out: &'a mut [ContactForce4],
}

impl<L: PairLaw> SimdKernel for Batches<'_, L> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        for ((c, h), o) in self.cs.iter().zip(self.hs.iter_mut()).zip(self.out.iter_mut()) {
            *o = self.law.interact4(c, h);
        }
    }
}
