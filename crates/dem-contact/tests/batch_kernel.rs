//! The batched law interface (`PairLaw::interact4`, run through
//! `dem_core::law::batch::interact4_batches`, i.e. the AVX2 copy on a CPU with AVX2) against
//! the scalar `interact` lane by lane, for every built-in law and several configurations of
//! each: Hertz-Mindlin without rolling (`HertzMindlinSliding`, rescaled and total tangential
//! history, with and without friction), with constant and EPSD rolling, linear, EEPA (the
//! bench configuration, Δγ and constant adhesion, n = 1, n = 2 and a general exponent, linear
//! tangential spring, total history, rolling), Luding, JKR (range beyond contact) and DMT.
//!
//! The contacts are random: overlaps of 0.1-10 µm, near zero (1e-15-1e-9 m), exactly zero,
//! negative (gaps within and beyond the law's range), walls (rⱼ = mⱼ = ∞), velocities and
//! spins up to sliding, and histories prepared by random load/unload paths (virgin, unloading,
//! adhesive and slipping states), plus zero springs and springs along the normal (the
//! zero-norm guards of the spring rotation). Lanes are switched off at random.
//!
//! Expected: for every active lane, the force, torque and updated history have exactly the
//! bits of `interact` (no tolerance).
#![allow(clippy::unwrap_used)]

use dem_contact::damping::beta;
use dem_contact::eepa::{ContactRadius, EepaConfig, TangentialModel};
use dem_contact::hertz_mindlin::{HertzMindlinConfig, HertzMindlinSliding};
use dem_contact::luding::LudingConfig;
use dem_contact::{DmtConfig, JkrConfig, LinearSpringDashpot, RollingConfig, TangentialHistory};
use dem_core::law::batch::interact4_batches;
use dem_core::law::{Contact4, ContactForce4, Lanes, PairLaw};
use dem_core::{Contact, ContactForce, Material, Vec3};
use proptest::prelude::*;

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn vec(&mut self, s: f64) -> Vec3 {
        Vec3::new(self.next() - 0.5, self.next() - 0.5, self.next() - 0.5) * s
    }
}

fn mat() -> Material {
    Material::new("powder", 2500.0, 5e7, 0.25)
}

/// A random contact with overlap `delta` (m).
fn contact(g: &mut Lcg, delta: f64) -> Contact {
    let wall = g.next() < 0.05;
    let ri = 1e-3 * (0.3 + 0.9 * g.next());
    let rj = if wall { f64::INFINITY } else { 1e-3 * (0.3 + 0.9 * g.next()) };
    let mi = 2500.0 * 4.19 * ri.powi(3);
    let mj = if wall { f64::INFINITY } else { 2500.0 * 4.19 * rj.powi(3) };
    let n = g.vec(1.0).normalize();
    let speed = [0.0, 1e-4, 1e-2, 0.3][(g.next() * 4.0) as usize];
    let vrel = g.vec(speed);
    let vn = if g.next() < 0.05 { 0.0 } else { vrel.dot(&n) };
    let spin = [0.0, 1.0, 100.0][(g.next() * 3.0) as usize];
    Contact {
        delta,
        n,
        ri,
        rj,
        mi,
        mj,
        rstar: if wall { ri } else { ri * rj / (ri + rj) },
        mstar: if wall { mi } else { mi * mj / (mi + mj) },
        vn,
        vt: if g.next() < 0.05 { Vec3::zeros() } else { vrel - n * vn },
        omega_rel: g.vec(spin),
        dt: 1e-7,
        wall,
    }
}

/// A random overlap (m): mostly touching, some near zero, zero and gaps (up to twice `range`).
fn overlap(g: &mut Lcg, range: f64) -> f64 {
    let u = g.next();
    if u < 0.6 {
        1e-7 + 1e-5 * g.next()
    } else if u < 0.7 {
        10f64.powf(-15.0 + 6.0 * g.next())
    } else if u < 0.75 {
        0.0
    } else if u < 0.85 {
        -2.0 * range * g.next() - 1e-9 * g.next()
    } else {
        -(range.max(1e-9)) * g.next()
    }
}

/// A history after a random path of 1-8 steps of `law` ending near `c`.
fn history<L: PairLaw>(law: &L, g: &mut Lcg, c: &Contact) -> L::History {
    let mut h = L::History::default();
    let steps = 1 + (g.next() * 8.0) as usize;
    let peak = c.delta.abs().max(1e-7) * [1.0, 1.3, 2.5][(g.next() * 3.0) as usize];
    for k in 0..steps {
        let mut cc = *c;
        cc.delta = peak * (0.2 + 0.8 * g.next()) * if k + 1 == steps { 0.6 } else { 1.0 };
        cc.vn = (g.next() - 0.5) * 0.2;
        cc.vt = c.vt + Vec3::new(g.next() - 0.5, g.next() - 0.5, 0.0) * 0.5;
        law.interact(&cc, &mut h);
    }
    h
}

fn bits3(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

/// Compares `interact4` (through `interact4_batches`) with `interact` lane by lane on
/// `batches` random batches; returns the number of lanes compared.
fn check_law<L: PairLaw>(name: &str, law: &L, seed: u64, batches: usize) -> usize {
    let mut g = Lcg(seed);
    let range = law.range();
    let mut cs = Vec::new();
    let mut hs = Vec::new();
    let mut active = Vec::new();
    let Some(lanes) = Lanes::detect() else {
        println!("{name}: no lane code on this CPU (no AVX2); skipped");
        return usize::MAX;
    };
    for _ in 0..batches {
        let mut cl = [None; 4];
        let mut h4 = [L::History::default(); 4];
        let mut ls = [None; 4];
        for l in 0..4 {
            let d = overlap(&mut g, range);
            let c = contact(&mut g, d);
            let mut h = history(law, &mut g, &c);
            // the zero-norm guards of the spring rotation: a spring along the normal, a zero one
            let words: &mut [f64] = bytemuck::cast_slice_mut(std::slice::from_mut(&mut h));
            let u = g.next();
            if words.len() >= 3 && u < 0.05 {
                let s = 1e-7 * g.next();
                // the tangential spring is the first 3 words of the Hertz-Mindlin and linear
                // histories; elsewhere this is just another odd history
                words[0] = c.n.x * s;
                words[1] = c.n.y * s;
                words[2] = c.n.z * s;
            } else if words.len() >= 3 && u < 0.1 {
                words[..3].fill(0.0);
            }
            if c.delta > -range - 1e-9 && g.next() < 0.9 {
                cl[l] = Some(c);
                ls[l] = Some(c);
            } else {
                // an inactive lane: padding values that must not matter
                let mut pad = c;
                pad.delta = f64::NAN;
                cl[l] = Some(pad);
            }
            h4[l] = h;
        }
        let mut c4 = Contact4::from_lanes(lanes, cl);
        c4.active = lanes.m4(ls.map(|c| c.is_some()));
        cs.push(c4);
        hs.push(h4);
        active.push(ls);
    }
    let mut want_h = hs.clone();
    let mut out = vec![ContactForce4::zero(lanes); batches];
    interact4_batches(law, &cs, &mut hs, &mut out);
    let mut n = 0;
    for b in 0..batches {
        for l in 0..4 {
            let Some(c) = active[b][l] else { continue };
            let want: ContactForce = law.interact(&c, &mut want_h[b][l]);
            let got = out[b].lane(l);
            let ctx = || format!("{name}: batch {b} lane {l}, contact {c:?}");
            assert_eq!(got.normal.to_bits(), want.normal.to_bits(), "normal force, {}", ctx());
            assert_eq!(bits3(&got.tangential), bits3(&want.tangential), "tangential force, {}", ctx());
            assert_eq!(bits3(&got.torque), bits3(&want.torque), "torque, {}", ctx());
            assert_eq!(
                bytemuck::bytes_of(&hs[b][l]),
                bytemuck::bytes_of(&want_h[b][l]),
                "history, {}",
                ctx()
            );
            n += 1;
        }
    }
    n
}

fn hm(rolling: RollingConfig, th: TangentialHistory, friction: f64) -> HertzMindlinConfig {
    HertzMindlinConfig {
        restitution: 0.5,
        friction,
        rolling,
        tangential_history: th,
    }
}

const EPSD: RollingConfig = RollingConfig::Epsd { mu_r: 0.1, eta_r: 0.3 };
const CONSTANT: RollingConfig = RollingConfig::Constant { mu_r: 0.05 };

#[test]
fn hertz_mindlin_batched_lanes_are_bit_identical() {
    let m = mat();
    for th in [TangentialHistory::Rescaled, TangentialHistory::Total] {
        for friction in [0.5, 0.0, 0.05] {
            let law = hm(RollingConfig::None, th, friction).law(&m, &m).unwrap();
            let n = check_law(
                &format!("hertz_mindlin sliding {th:?} μ={friction}"),
                &HertzMindlinSliding(law.clone()),
                1,
                3000,
            );
            assert!(n > 8000, "{n} lanes");
            check_law(&format!("hertz_mindlin none {th:?} μ={friction}"), &law, 2, 1000);
            for rolling in [EPSD, CONSTANT] {
                let law = hm(rolling, th, friction).law(&m, &m).unwrap();
                check_law(&format!("hertz_mindlin {rolling:?} {th:?} μ={friction}"), &law, 3, 1000);
            }
        }
    }
}

#[test]
fn linear_batched_lanes_are_bit_identical() {
    for rolling in [RollingConfig::None, EPSD, CONSTANT] {
        let law = LinearSpringDashpot {
            kn: 1e4,
            kt: 1e4 * 2.0 / 7.0,
            beta: beta(0.5),
            friction: 0.5,
            rolling,
        };
        check_law(&format!("linear {rolling:?}"), &law, 4, 1000);
    }
}

/// EEPA configurations: the bench one and its variants.
fn eepa_configs() -> Vec<EepaConfig> {
    let bench = EepaConfig {
        plasticity_ratio: Some(0.5),
        surface_energy: Some(0.0),
        restitution: 0.5,
        friction: 0.5,
        ..Default::default()
    };
    vec![
        bench.clone(),
        EepaConfig {
            surface_energy: Some(5.0),
            pull_off_force: 1e-4,
            rolling: EPSD,
            ..bench.clone()
        },
        EepaConfig {
            surface_energy: Some(5.0),
            contact_radius: ContactRadius::Hertzian,
            ..bench.clone()
        },
        EepaConfig {
            surface_energy: None,
            k_adh: Some(1e3),
            x: 2.0,
            ..bench.clone()
        },
        EepaConfig {
            k1: Some(1e4),
            n: 1.0,
            x: 1.0,
            tangential: TangentialModel::Linear,
            surface_energy: Some(0.05),
            ..bench.clone()
        },
        EepaConfig {
            n: 2.0,
            x: 1.7,
            tangential_history: TangentialHistory::Total,
            k_adh: Some(10.0),
            surface_energy: None,
            rolling: CONSTANT,
            ..bench.clone()
        },
        EepaConfig {
            n: 1.3,
            plasticity_ratio: Some(0.2),
            surface_energy: Some(1.0),
            friction: 0.0,
            ..bench.clone()
        },
    ]
}

#[test]
fn eepa_batched_lanes_are_bit_identical() {
    let m = mat();
    for (k, cfg) in eepa_configs().into_iter().enumerate() {
        let law = cfg.law(&m, &m).unwrap();
        let n = check_law(&format!("eepa {k}: {cfg:?}"), &law, 10 + k as u64, 2000);
        assert!(n > 5000, "{n} lanes");
    }
}

#[test]
fn luding_jkr_dmt_batched_lanes_are_bit_identical() {
    let m = mat();
    for rolling in [RollingConfig::None, EPSD] {
        let luding = LudingConfig {
            k1: 1e4,
            k2_max: 5e4,
            kc: 1e4,
            phi_f: 0.05,
            pull_off_force: 0.0,
            adhesive_update: Default::default(),
            restitution: 0.5,
            friction: 0.5,
            kt_ratio: 2.0 / 7.0,
            rolling,
        }
        .law()
        .unwrap();
        check_law("luding", &luding, 20, 1000);
        let jkr = JkrConfig {
            work_of_adhesion: 0.05,
            restitution: 0.5,
            friction: 0.5,
            rolling,
            range_radius: 1e-3,
            tangential_history: Default::default(),
        }
        .law(&m, &m)
        .unwrap();
        assert!(jkr.range() > 0.0);
        check_law("jkr", &jkr, 21, 1000);
        let dmt = DmtConfig {
            work_of_adhesion: 0.05,
            restitution: 0.5,
            friction: 0.5,
            rolling,
            tangential_history: Default::default(),
        }
        .law(&m, &m)
        .unwrap();
        check_law("dmt", &dmt, 22, 1000);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Hertz-Mindlin without rolling and EEPA (bench configuration), four arbitrary contacts and
    /// springs at a time: every lane has the bits of `interact`.
    #[test]
    fn batched_lanes_match_scalar(
        seed in any::<u64>(),
        deltas in prop::array::uniform4(prop_oneof![Just(0.0), -1e-6..1e-5f64, 1e-16..1e-9f64]),
        xis in prop::array::uniform4(prop::array::uniform3(prop_oneof![Just(0.0), -1e-6..1e-6f64])),
        vns in prop::array::uniform4(prop_oneof![Just(0.0), -0.5..0.5f64]),
        mask in prop::array::uniform4(any::<bool>()),
    ) {
        let m = mat();
        let mut g = Lcg(seed);
        let sliding = HertzMindlinSliding(hm(RollingConfig::None, TangentialHistory::Rescaled, 0.5).law(&m, &m).unwrap());
        let eepa = eepa_configs()[0].law(&m, &m).unwrap();
        let Some(lanes) = Lanes::detect() else { return Ok(()) };
        let mut cs = [None; 4];
        for l in 0..4 {
            let mut c = contact(&mut g, deltas[l]);
            c.vn = vns[l];
            cs[l] = Some(c);
        }
        let mut c4 = Contact4::from_lanes(lanes, cs);
        c4.active = lanes.m4(mask);
        let mut h4 = [Default::default(); 4];
        for l in 0..4 {
            let h: &mut dem_contact::hertz_mindlin::HertzMindlinSlidingHistory = &mut h4[l];
            h.xi = xis[l];
        }
        let mut want = h4;
        let mut out = [ContactForce4::zero(lanes)];
        let mut hh = [h4];
        interact4_batches(&sliding, &[c4], &mut hh, &mut out);
        let mut e4 = [dem_contact::eepa::EepaHistory::default(); 4];
        for l in 0..4 {
            e4[l].xi = xis[l];
            e4[l].p_line = 1e-9 * g.next();
            e4[l].p_hist = e4[l].p_line;
            e4[l].delta_prev = 1e-5 * g.next();
        }
        let mut ewant = e4;
        let mut eout = [ContactForce4::zero(lanes)];
        let mut ee = [e4];
        interact4_batches(&eepa, &[c4], &mut ee, &mut eout);
        for l in 0..4 {
            if !mask[l] {
                continue;
            }
            let c = cs[l].unwrap();
            let f = sliding.interact(&c, &mut want[l]);
            prop_assert_eq!(out[0].lane(l).normal.to_bits(), f.normal.to_bits());
            prop_assert_eq!(bits3(&out[0].lane(l).tangential), bits3(&f.tangential));
            prop_assert_eq!(bytemuck::bytes_of(&hh[0][l]), bytemuck::bytes_of(&want[l]));
            let f = eepa.interact(&c, &mut ewant[l]);
            prop_assert_eq!(eout[0].lane(l).normal.to_bits(), f.normal.to_bits());
            prop_assert_eq!(bits3(&eout[0].lane(l).tangential), bits3(&f.tangential));
            prop_assert_eq!(bytemuck::bytes_of(&ee[0][l]), bytemuck::bytes_of(&ewant[l]));
        }
    }
}
