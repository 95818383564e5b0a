#![allow(clippy::unwrap_used)]
//! Conservation and bookkeeping of the coarse-grained fields on synthetic snapshots.

mod common;

use common::{fro, random_snapshot};
use dem_analysis::{compute_fields, time_averaged_fields, CgConfig, Kernel, PairRecord, ParticleRecord, Snapshot, WallRecord};
use dem_core::{Domain, Vec3};

fn kernels() -> Vec<Kernel> {
    vec![
        Kernel::Gaussian {
            width: 0.6e-3,
            cutoff_factor: 3.0,
        },
        Kernel::Lucy { cutoff: 1.5e-3 },
        Kernel::Heaviside { half_width: 0.8e-3 },
    ]
}

/// Grids of every dimensionality; z extends past the kernel support so nothing is lost.
fn configs(k: Kernel) -> Vec<CgConfig> {
    let mut v = Vec::new();
    for (cells, avg) in [
        ([1, 1, 24], [true, true, false]),
        ([9, 1, 12], [false, true, false]),
        ([7, 6, 8], [false; 3]),
        ([1, 1, 1], [true; 3]),
    ] {
        let mut c = CgConfig::new(k, cells);
        c.average = avg;
        c.lo = Some([0.0, 0.0, -0.003]);
        c.hi = Some([0.01, 0.01, 0.013]);
        v.push(c);
    }
    v
}

#[test]
fn mass_and_contact_virial_are_conserved_exactly() {
    let snap = random_snapshot(300, 7);
    let mass = snap.total_mass();
    let virial = snap.contact_virial();
    let mut worst = (0.0f64, 0.0f64);
    for k in kernels() {
        for cfg in configs(k) {
            let f = compute_fields(&snap, &cfg).unwrap();
            let dm = (f.total_mass() - mass).abs() / mass;
            let dv = fro(&(f.integrated_contact_stress() - virial)) / fro(&virial);
            println!("{k:?} cells {:?}: mass error {dm:.2e}, virial error {dv:.2e}", f.grid.cells);
            assert!(dm < 1e-6, "{k:?} {:?}: mass {} vs {mass}", f.grid.cells, f.total_mass());
            assert!(
                dv < 1e-10,
                "{k:?} {:?}: ∫σ dV = {} vs Σ f⊗b = {virial}",
                f.grid.cells,
                f.integrated_contact_stress()
            );
            worst = (worst.0.max(dm), worst.1.max(dv));
        }
    }
    println!("worst: mass {:.2e}, virial {:.2e}", worst.0, worst.1);
}

#[test]
fn non_periodic_box_with_a_grid_enclosing_the_support_conserves_mass() {
    let mut snap = random_snapshot(200, 11);
    snap.domain.periodic = [false; 3];
    snap.pairs.clear(); // random pairs were placed with periodic wrapping
    for k in kernels() {
        let mut cfg = CgConfig::new(k, [6, 5, 7]);
        cfg.lo = Some([-0.003, -0.003, -0.003]);
        cfg.hi = Some([0.013, 0.013, 0.013]);
        let f = compute_fields(&snap, &cfg).unwrap();
        let dm = (f.total_mass() - snap.total_mass()).abs() / snap.total_mass();
        let dv = fro(&(f.integrated_contact_stress() - snap.contact_virial())) / fro(&snap.contact_virial());
        assert!(dm < 1e-6 && dv < 1e-10, "{k:?}: mass error {dm:e}, virial error {dv:e}");
    }
}

#[test]
fn fields_do_not_depend_on_thread_count() {
    let snap = random_snapshot(3000, 3);
    let cfg = &configs(Kernel::Lucy { cutoff: 1.5e-3 })[2];
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| compute_fields(&snap, cfg).unwrap());
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| compute_fields(&snap, cfg).unwrap());
    assert_eq!(one, two, "fields differ between 1 and 2 threads");
}

/// A static column of particles on a floor, forces set by hand to the weight above: σ_zz(z)
/// must follow the weight per area |g| ∫_z^∞ ρ dz above the floor, and drop to zero below it
/// through the floor's interaction force density (wall branch terms included).
#[test]
fn static_column_stress_equals_weight_above() {
    let (r, m, g, n) = (0.5e-3, 1e-6, 9.81, 10usize);
    let (lx, ly) = (2e-3, 2e-3);
    let domain = Domain::new(Vec3::zeros(), Vec3::new(lx, ly, 0.02), [true, true, false]);
    let particles: Vec<ParticleRecord> = (0..n)
        .map(|k| ParticleRecord {
            id: k as u64,
            pos: Vec3::new(1e-3, 1e-3, r + 2.0 * r * k as f64),
            vel: Vec3::zeros(),
            radius: r,
            mass: m,
        })
        .collect();
    // force on the lower particle k from the upper k + 1: −(weight of the particles above k)
    let pairs: Vec<PairRecord> = (0..n - 1)
        .map(|k| PairRecord {
            i: k as u64,
            j: k as u64 + 1,
            xi: particles[k].pos,
            xj: particles[k + 1].pos,
            force: Vec3::new(0.0, 0.0, -((n - 1 - k) as f64) * m * g),
        })
        .collect();
    let walls = vec![WallRecord {
        wall: 0,
        id: 0,
        x: particles[0].pos,
        point: Vec3::new(1e-3, 1e-3, 0.0),
        force: Vec3::new(0.0, 0.0, n as f64 * m * g),
    }];
    let snap = Snapshot {
        time: 0.0,
        domain,
        particles,
        pairs,
        walls,
    };
    for k in kernels() {
        let mut cfg = CgConfig::new(k, [1, 1, 240]);
        cfg.average = [true, true, false];
        cfg.lo = Some([0.0, 0.0, -0.003]);
        cfg.hi = Some([lx, ly, 0.021]);
        let f = compute_fields(&snap, &cfg).unwrap();
        let h = f.grid.spacing().z;
        let nz = f.grid.cells[2];
        let top = n as f64 * m * g / (lx * ly);
        let mut worst: f64 = 0.0;
        for c in 0..nz {
            // momentum balance: σzz(z) = ∫_z^∞ (ρ|g| − t_z) dz', from the CG fields themselves
            // (t, the floor's force density, takes the load off below the contact points)
            let load = |c: usize| g * f.density[c] - f.interaction_force[c].z;
            let w = ((c + 1)..nz).map(load).sum::<f64>() * h + 0.5 * load(c) * h;
            worst = worst.max((f.contact_stress[c][(2, 2)] - w).abs() / top);
        }
        println!("{k:?}: max |σzz − weight| / σzz(floor) = {worst:.2e}");
        // residual: cell-average against midpoint weight, O(h²) with h = 0.1 mm
        assert!(worst < 5e-3, "{k:?}: σzz departs from the weight by {worst:e} of the floor stress");
        // the floor's interaction force density integrates to the floor force
        let t: f64 = f.interaction_force.iter().map(|t| t.z).sum::<f64>() * f.grid.cell_volume();
        assert!((t - n as f64 * m * g).abs() < 1e-12 * t, "∫ t dV = {t}");
    }
}

#[test]
fn frame_offset_shifts_the_fields() {
    let snap = random_snapshot(400, 5);
    let mut cfg = CgConfig::new(
        Kernel::Gaussian {
            width: 0.6e-3,
            cutoff_factor: 3.0,
        },
        [10, 1, 16],
    );
    cfg.average = [false, true, false];
    cfg.lo = Some([0.0, 0.0, -0.003]);
    cfg.hi = Some([0.01, 0.01, 0.013]);
    let f0 = compute_fields(&snap, &cfg).unwrap();
    // a frame moved by three cells in x (periodic): the same fields, three cells earlier
    cfg.frame_offset = [0.003, 0.0, 0.0];
    let f1 = compute_fields(&snap, &cfg).unwrap();
    let smax = f0.contact_stress.iter().map(|s| s.norm()).fold(0.0, f64::max);
    let rmax = f0.density.iter().cloned().fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for k in 0..16 {
        for i in 0..10 {
            let a = f0.grid.index(i, 0, k);
            let b = f1.grid.index((i + 10 - 3) % 10, 0, k);
            worst = worst.max((f0.density[a] - f1.density[b]).abs() / rmax);
            worst = worst.max((f0.contact_stress[a] - f1.contact_stress[b]).norm() / smax);
        }
    }
    println!("frame shift: worst relative difference {worst:.2e}");
    assert!(worst < 1e-9, "shifted fields differ by {worst:e}");
}

#[test]
fn time_average_and_kinetic_stress() {
    let domain = Domain::new(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.01), [true, true, true]);
    let v = Vec3::new(0.3, -0.1, 0.2);
    let one = |vel: Vec3, t: f64| Snapshot {
        time: t,
        domain: domain.clone(),
        particles: vec![ParticleRecord {
            id: 1,
            pos: Vec3::new(0.005, 0.005, 0.005),
            vel,
            radius: 1e-3,
            mass: 2e-6,
        }],
        pairs: vec![],
        walls: vec![],
    };
    let mut cfg = CgConfig::new(Kernel::Lucy { cutoff: 2e-3 }, [1, 1, 10]);
    cfg.average = [true, true, false];
    let a = compute_fields(&one(v, 1.0), &cfg).unwrap();
    let b = compute_fields(&one(-v, 2.0), &cfg).unwrap();
    let avg = time_averaged_fields(&[one(v, 1.0), one(-v, 2.0)], &cfg).unwrap();
    assert_eq!(avg.snapshots, 2);
    assert!((avg.time - 1.5).abs() < 1e-15);
    for c in 0..10 {
        // a single particle moving uniformly has no kinetic stress ...
        assert!(a.kinetic_stress(c).norm() <= 1e-12 * (a.density[c] * v.norm_squared()).max(1e-300));
        // ... the time average of +v and −v has zero mean velocity and σᵏ = ρ v⊗v
        assert!((avg.density[c] - 0.5 * (a.density[c] + b.density[c])).abs() <= 1e-15 * a.density[c].max(1e-300));
        assert!(avg.velocity(c).norm() <= 1e-15);
        let expect = v * v.transpose() * avg.density[c];
        assert!(
            (avg.kinetic_stress(c) - expect).norm() <= 1e-12 * expect.norm().max(1e-300),
            "cell {c}"
        );
    }
}

#[test]
fn bad_grids_are_refused_with_a_reason() {
    let snap = random_snapshot(10, 1);
    let mut cfg = CgConfig::new(Kernel::Lucy { cutoff: 1e-3 }, [4, 4, 4]);
    cfg.hi = Some([0.005, 0.01, 0.01]); // x is periodic with period 0.01
    let e = compute_fields(&snap, &cfg).unwrap_err().to_string();
    assert!(e.contains("periodic"), "{e}");
    let mut cfg = CgConfig::new(Kernel::Lucy { cutoff: 1e-3 }, [4, 0, 4]);
    cfg.average = [false; 3];
    let e = compute_fields(&snap, &cfg).unwrap_err().to_string();
    assert!(e.contains("cells[1] = 0"), "{e}");
}
