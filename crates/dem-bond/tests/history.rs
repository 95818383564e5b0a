//! The open bond interface: a bond model with its own per-bond history and a failure rule
//! that reads it, run by the `dem-bond` runtime. The history persists between steps, is frozen
//! when the bond breaks, and round-trips through the hook's checkpoint state bit for bit.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use dem_bond::{BondHook, Criterion, FailureMode, TimoshenkoBond};
use dem_core::bond::{BondForces, BondModel, BondReference, BondState, BondStiffness, Failure, FailureRule};
use dem_core::hook::{ForceHook, HookEvent};
use dem_core::{Domain, HookId, Material, Simulation, SimulationBuilder, UnitQuaternion, Vec3};

/// History of a [`WearingBond`]: two `f64` words.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
struct Wear {
    /// Force passes of the bond so far (-).
    passes: f64,
    /// Accumulated |L − L0|·dt (m·s).
    stretch: f64,
}

/// A Timoshenko bond that softens with use: its forces are those of the beam divided by
/// 1 + 10⁻³·passes (scaled together, so momentum is still conserved).
struct WearingBond {
    inner: TimoshenkoBond,
}

impl BondModel for WearingBond {
    type History = Wear;

    fn name(&self) -> &str {
        "wearing"
    }
    fn reference(&self, d: Vec3, ra: f64, rb: f64, qa: &UnitQuaternion<f64>, qb: &UnitQuaternion<f64>) -> BondReference {
        self.inner.reference(d, ra, rb, qa, qb)
    }
    fn forces(&self, s: &BondState, r: &BondReference, h: &mut Wear) -> BondForces {
        h.passes += 1.0;
        h.stretch += (s.d.norm() - r.length).abs() * s.dt;
        let mut f = self.inner.forces(s, r, &mut ());
        let k = 1.0 / (1.0 + 1e-3 * h.passes);
        f.force_a *= k;
        f.force_b *= k;
        f.torque_a *= k;
        f.torque_b *= k;
        f.axial *= k;
        f
    }
    fn stiffness(&self, r: &BondReference) -> BondStiffness {
        self.inner.stiffness(r)
    }
}

/// Breaks a bond once it has been through its drawn number of passes: `base + a + b` for the
/// bond between ids a < b (strength slot 0; the other two unused).
struct Fatigue {
    base: f64,
}

impl FailureRule<WearingBond> for Fatigue {
    fn draw(&self, a: u64, b: u64) -> [f64; 3] {
        [self.base + (a + b) as f64, f64::INFINITY, f64::INFINITY]
    }
    fn check(&self, forces: &BondForces, strength: &[f64; 3], h: &Wear) -> Option<Failure> {
        (h.passes >= strength[0]).then_some(Failure {
            mode: FailureMode::Tensile,
            end: 0,
            stress: forces.stress.tensile[0],
        })
    }
}

type Wearing = HookId<BondHook<WearingBond, Fatigue>>;

/// Four free spheres along x (ids 0..4, spacing 2R) bonded by [`WearingBond`]s with the
/// [`Fatigue`] rule (bond (a, b) lasts 40 + a + b passes), moving apart and sideways.
fn wearing_chain() -> (Simulation, Wearing) {
    let mut b = SimulationBuilder::new(Domain::new(Vec3::repeat(-0.05), Vec3::repeat(0.05), [false; 3]));
    let m = b.material(Material::new("steel", RHO, 200e9, 0.3));
    for k in 0..4u64 {
        b.particles_mut().push_sphere(k, Vec3::new(2.0 * R * k as f64, 0.0, 0.0), R, RHO, m);
    }
    let p = b.particles_mut();
    for k in 0..4 {
        p.vel[k] = Vec3::new(0.01 * k as f64, 0.005 * (k % 2) as f64, 0.0);
    }
    let model = WearingBond {
        inner: TimoshenkoBond::new(E, NU, 0.5),
    };
    let hook = dem_bond::bond_hook(&mut b, model, 0.0, &[], Criterion::Gap(1e-9), Fatigue { base: 40.0 }).unwrap();
    let limit = hook.bonds().time_step_limit(b.particles_mut());
    let id = b.add_hook(hook);
    b.dt(0.3 * limit);
    (b.build().unwrap(), id)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn history_persists_between_steps_and_feeds_the_failure_rule() {
    let (mut sim, id) = wearing_chain();
    let set = sim.hook(id).unwrap().bonds();
    assert_eq!(set.len(), 3);
    // the build's force pass (if any) counts like a step
    let c0 = set.history[0].passes;
    assert!(set.history.iter().all(|h| h.passes == c0), "{:?}", set.history);
    let stretch0: Vec<f64> = set.history.iter().map(|h| h.stretch).collect();
    sim.run(10).unwrap();
    let set = sim.hook(id).unwrap().bonds();
    for (k, h) in set.history.iter().enumerate() {
        assert_eq!(h.passes, c0 + 10.0, "bond {k}: one pass per step");
        assert!(h.stretch > stretch0[k], "bond {k}: the stretch integral grows");
    }
    // bond (a, b) breaks at pass 40 + a + b; its history is frozen from then on
    let mut events: Vec<HookEvent> = Vec::new();
    for _ in 0..60 {
        sim.step().unwrap();
        sim.hook_mut(id).unwrap().drain_events(&mut events);
    }
    let set = sim.hook(id).unwrap().bonds();
    assert_eq!(set.n_broken(), 3);
    let passes: Vec<f64> = set.history.iter().map(|h| h.passes).collect();
    assert_eq!(passes, vec![41.0, 43.0, 45.0], "history frozen at the break");
    let ids: Vec<[u64; 2]> = events.iter().map(|e| e.ids).collect();
    assert_eq!(ids, vec![[0, 1], [1, 2], [2, 3]]);
    assert!(events.iter().all(|e| e.hook == "wearing bonds" && e.kind == "tensile"));
    // pass 41 of bond (0, 1) is step 41 − c0 after the build
    assert_eq!(events[0].time, set.events[0].time);
    assert!(
        (events[0].time / sim.dt - (41.0 - c0)).abs() < 1e-6,
        "{} steps",
        events[0].time / sim.dt
    );
}

#[test]
fn history_round_trips_through_the_checkpoint_state() {
    let (mut a, id) = wearing_chain();
    a.run(20).unwrap();
    let s = a.hook(id).unwrap().state();
    assert_eq!(s[..4], [2.0, 1.0, 3.0, 2.0], "layout version 2, created, 3 bonds, 2 history words");
    // restore into a second simulation of the same set-up, taken to the same particle state
    let (mut b, id_b) = wearing_chain();
    b.run(3).unwrap();
    b.hook_mut(id_b).unwrap().set_state(&s).unwrap();
    assert_eq!(bits(&b.hook(id_b).unwrap().state()), bits(&s), "state → set_state → state is exact");
    let (ha, hb) = (&a.hook(id).unwrap().bonds().history, &b.hook(id_b).unwrap().bonds().history);
    assert_eq!(
        bytemuck::cast_slice::<Wear, u8>(ha),
        bytemuck::cast_slice::<Wear, u8>(hb),
        "history bit for bit"
    );
    assert!(ha.iter().all(|h| h.passes > 20.0 && h.stretch > 0.0), "{ha:?}");
    b.particles = a.particles.clone();
    b.time = a.time;
    b.step_count = a.step_count;
    // both continue through the breaks (driven by the restored pass counts) identically
    a.run(40).unwrap();
    b.run(40).unwrap();
    let (sa, sb) = (a.hook(id).unwrap().bonds(), b.hook(id_b).unwrap().bonds());
    assert_eq!(sa.n_broken(), 3);
    assert_eq!(sa.events, sb.events, "same breaks at the same times");
    assert_eq!(bits(&a.hook(id).unwrap().state()), bits(&b.hook(id_b).unwrap().state()));
    assert_eq!(a.state_hash(), b.state_hash(), "particle state after the continuation");

    // a state whose history size differs from the model's is refused, the set unchanged
    let (tb, tid) = chain(3, &bond(0.5), false);
    let timoshenko = tb.build().unwrap().hook(tid).unwrap().state();
    let err = b.hook_mut(id_b).unwrap().set_state(&timoshenko).err().unwrap().to_string();
    assert!(err.contains("0 history words per bond, this model keeps 2"), "{err}");
    assert_eq!(bits(&b.hook(id_b).unwrap().state()), bits(&a.hook(id).unwrap().state()));
}
