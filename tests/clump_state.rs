//! A clump's rigid-body state through a checkpoint (clumps.md §7, "Restart"): the state written
//! as JSON mid-run and read back continues to the same bits as the uninterrupted run; and the
//! Thakur dimer's template feeds the integrator with its own principal moments.
#![allow(clippy::unwrap_used)]

use dem_core::clump::{ClumpTemplate, MassMode, RigidBody};
use dem_core::{UnitQuaternion, Vec3};

/// A dimer spinning and falling under a constant torque, `steps` kick-drift-kick steps.
fn advance(b: &mut RigidBody, steps: usize) {
    let (f, tau, dt) = (Vec3::new(0.0, 0.0, -8.7e-5), Vec3::new(1e-9, -2e-9, 5e-10), 1e-5);
    for _ in 0..steps {
        b.half_kick(f, tau, 0.5 * dt);
        b.drift(dt);
        b.half_kick(f, tau, 0.5 * dt);
    }
}

#[test]
fn a_checkpointed_clump_continues_bit_for_bit() {
    let t = ClumpTemplate::paired(1e-3, 1.5, 1e4, MassMode::Exact).unwrap();
    let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let mut a = RigidBody::new(
        t.mass(),
        t.principal_moments(),
        Vec3::new(0.0, 0.0, 5e-3),
        Vec3::new(0.1, 0.0, -0.2),
        q,
        Vec3::new(30.0, -10.0, 100.0),
    );
    let mut b = a.clone();
    advance(&mut a, 2000);
    advance(&mut b, 1000);
    let text = serde_json::to_string(&b).unwrap();
    let mut c: RigidBody = serde_json::from_str(&text).unwrap();
    assert_eq!(c, b, "the state read back differs");
    advance(&mut c, 1000);
    assert_eq!(c, a, "the continued run differs from the uninterrupted one");
    // the members sit where the template puts them
    let m = &t.members()[0];
    let p = a.member_position(m.offset);
    assert!(((p - a.x).norm() - m.offset.norm()).abs() < 1e-15);
}
