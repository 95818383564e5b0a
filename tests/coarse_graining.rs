#![allow(clippy::unwrap_used)]
//! Coarse-graining of the settled 10k benchmark bed (d = 1 mm, 25 mm × 25 mm periodic in x and
//! y, floor at z = 0, about 14 mm deep): σ_zz(z) against the weight of the material above, the
//! stress integral against the virial, mass conservation, the dump round trip, time averaging,
//! and the dynamic momentum balance of the still-vibrating bed.

use dem::analysis::{
    compute_fields, time_averaged_fields, write_contact_network, write_profile_png, CgConfig, Fields, Kernel, Snapshot, VtkFormat,
};
use dem::bench::{build_bed, BenchArgs};
use dem::core::{ForceHook, HookContext};
use std::sync::OnceLock;

const G: f64 = 9.81;
const CELL: f64 = 0.025;

/// Viscous damping −c m v (and −c I ω) on every particle: brings the bed to rest.
struct Damping(f64);

impl ForceHook for Damping {
    fn name(&self) -> &str {
        "test damping"
    }
    fn apply(&mut self, ctx: &mut HookContext<'_>) -> anyhow::Result<()> {
        let p = &mut *ctx.particles;
        for k in 0..p.len() {
            let (v, w) = (p.vel[k], p.omega[k]);
            p.force[k] -= v * (self.0 * p.mass[k]);
            if p.inv_inertia[k] > 0.0 {
                p.torque[k] -= w * (self.0 / p.inv_inertia[k]);
            }
        }
        Ok(())
    }
}

struct Bed {
    /// The bed after 500 undamped steps: still ringing (bulk vertical vibration).
    ringing: Snapshot,
    /// Same instant, with each particle's velocity replaced by its acceleration F/m (m/s²).
    ringing_accel: Snapshot,
    /// Three snapshots of the bed at rest, 100 steps apart.
    rest: Vec<Snapshot>,
    /// Kinetic energy of the rest snapshots over N m g d.
    rest_ke: Vec<f64>,
}

fn bed() -> &'static Bed {
    static BED: OnceLock<Bed> = OnceLock::new();
    BED.get_or_init(|| {
        dem::link();
        let args = BenchArgs {
            nx: 1,
            ny: 1,
            steps: 0,
            threads: 1,
            warmup: 0,
            law: "hertz_mindlin".into(),
            bed: None,
        };
        let mut sim = build_bed(&args).unwrap();
        sim.record_pair_forces = true;
        let t0 = std::time::Instant::now();
        sim.run(500).unwrap();
        let ringing = Snapshot::from_simulation(&sim).unwrap();
        let mut ringing_accel = ringing.clone();
        for (r, k) in ringing_accel.particles.iter_mut().zip(0..) {
            r.vel = sim.particles.force[k] / sim.particles.mass[k];
        }
        // damp to rest (decay rate c/2 = 500 1/s over 13 ms), then run without the hook
        sim.hooks.push(Box::new(Damping(1000.0)));
        sim.run(1500).unwrap();
        sim.hooks.clear();
        let n = sim.particles.len() as f64;
        let m = sim.particles.mass[0];
        let mut rest = Vec::new();
        let mut rest_ke = Vec::new();
        for _ in 0..3 {
            sim.run(100).unwrap();
            rest_ke.push(sim.particles.kinetic_energy() / (n * m * G * 1e-3));
            rest.push(Snapshot::from_simulation(&sim).unwrap());
        }
        println!(
            "bed: {} particles, {} pair contacts, {} wall contacts, prepared in {:.1} s",
            n,
            rest[0].pairs.len(),
            rest[0].walls.len(),
            t0.elapsed().as_secs_f64()
        );
        Bed {
            ringing,
            ringing_accel,
            rest,
            rest_ke,
        }
    })
}

/// 1-D profile in z (averaged over the periodic x and y), 0.5 mm cells, Gaussian w = 0.5 mm
/// (cutoff 1.5 mm); the grid reaches 2.5 mm below the floor so no kernel mass is lost.
fn profile_cfg() -> CgConfig {
    let mut c = CgConfig::new(
        Kernel::Gaussian {
            width: 0.5e-3,
            cutoff_factor: 3.0,
        },
        [1, 1, 86],
    );
    c.average = [true, true, false];
    c.lo = Some([0.0, 0.0, -0.0025]);
    c.hi = Some([CELL, CELL, 0.0405]);
    c
}

/// Per cell: ∫_z^∞ (ρ|g| − t_z + extra) dz' at the cell centre (Pa), from the CG fields (cell
/// averages; the own cell counts half).
fn load_above(f: &Fields, extra: &dyn Fn(usize) -> f64) -> Vec<f64> {
    let h = f.grid.spacing().z;
    let nz = f.grid.cells[2];
    let load = |c: usize| G * f.density[c] - f.interaction_force[c].z + extra(c);
    (0..nz)
        .map(|c| ((c + 1)..nz).map(load).sum::<f64>() * h + 0.5 * load(c) * h)
        .collect()
}

/// Worst |σzz / reference − 1| over cells with centres between 3 and 10 mm.
fn worst_in_band(f: &Fields, reference: &[f64]) -> f64 {
    (0..f.len())
        .filter(|&c| (0.003..=0.010).contains(&f.grid.centre(c).z))
        .map(|c| (f.stress(c)[(2, 2)] / reference[c] - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn bed_at_rest_sigma_zz_equals_weight_above() {
    let b = bed();
    let snap = &b.rest[2];
    // at rest: kinetic energy per particle below 1e-7 m g d (the undamped bed rings at ~1e-5)
    println!("rest KE / (N m g d) = {:?}", b.rest_ke);
    assert!(
        b.rest_ke.iter().all(|&k| k < 1e-7),
        "bed not at rest: KE / (N m g d) = {:?}",
        b.rest_ke
    );
    // and the floor carries the weight
    let floor: f64 = snap.walls.iter().map(|w| w.force.z).sum();
    let weight = snap.total_mass() * G;
    println!("floor force / weight = {:.6}", floor / weight);
    assert!((floor / weight - 1.0).abs() < 1e-3, "floor force {floor} N vs weight {weight} N");
    let f = compute_fields(snap, &profile_cfg()).unwrap();
    let w = load_above(&f, &|_| 0.0);
    let worst = worst_in_band(&f, &w);
    let kin = (0..f.len()).map(|c| f.kinetic_stress(c)[(2, 2)].abs()).fold(0.0, f64::max);
    let c5 = (0..f.len()).find(|&c| f.grid.centre(c).z > 0.005).unwrap();
    println!(
        "σzz(5 mm) = {:.3} Pa, weight above = {:.3} Pa; worst |σzz/W − 1| in 3-10 mm = {worst:.2e}; max |σᵏzz| = {kin:.2e} Pa",
        f.stress(c5)[(2, 2)],
        w[c5]
    );
    assert!(worst < 0.05, "σzz departs from the weight above by {worst:.3e} (target < 5 %)");
    assert!(kin < 1e-4 * f.stress(c5)[(2, 2)], "kinetic stress {kin} Pa is not negligible");
    // the profile as a PNG: σzz (blue) and the weight above (red) against z
    let (z, szz) = f.profile(2, |f, c| f.stress(c)[(2, 2)]).unwrap();
    let png = std::env::temp_dir().join(format!("dem-cg-bed-szz-{}.png", std::process::id()));
    write_profile_png(&png, &z, &[(&szz, [31, 119, 180]), (&w, [214, 39, 40])], (640, 480)).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    println!("profile plot: {}", png.display());
    // Whole profile, floor included, on 0.1 mm cells (the midpoint reference is O(h²) where
    // t varies within a cell): with the wall branch terms and the floor's force density t,
    // σzz = ∫_z^∞ (ρ|g| − t_z) dz' also between the contact points and the first centres.
    let mut fine = profile_cfg();
    fine.cells = [1, 1, 430];
    let f = compute_fields(snap, &fine).unwrap();
    let w = load_above(&f, &|_| 0.0);
    let base = weight / (CELL * CELL);
    let whole = (0..f.len()).map(|c| (f.stress(c)[(2, 2)] - w[c]).abs() / base).fold(0.0, f64::max);
    let peak = (0..f.len()).map(|c| f.stress(c)[(2, 2)]).fold(0.0, f64::max);
    println!("whole profile: max |σzz − ∫(ρ|g| − t_z)| / (Mg/A) = {whole:.2e}; max σzz = {peak:.2} Pa vs Mg/A = {base:.2} Pa");
    assert!(
        whole < 5e-3,
        "σzz departs from the load above by {whole:e} of Mg/A somewhere in the profile"
    );
}

#[test]
fn stress_integral_equals_the_virial_and_mass_is_conserved() {
    let b = bed();
    let snap = &b.rest[0];
    let virial = snap.contact_virial();
    let vol = CELL * CELL * 0.043;
    let mass = snap.total_mass();
    let mut lucy = CgConfig::new(Kernel::Lucy { cutoff: 1.5e-3 }, [5, 5, 9]);
    lucy.lo = Some([0.0, 0.0, -0.002]);
    lucy.hi = Some([CELL, CELL, 0.018]);
    let mut heavi = CgConfig::new(Kernel::Heaviside { half_width: 0.75e-3 }, [1, 4, 40]);
    heavi.average = [true, false, false];
    heavi.lo = Some([0.0, 0.0, -0.002]);
    heavi.hi = Some([CELL, CELL, 0.018]);
    for cfg in [profile_cfg(), lucy, heavi] {
        let t0 = std::time::Instant::now();
        let f = compute_fields(snap, &cfg).unwrap();
        let e = (f.integrated_contact_stress() - virial).norm() / virial.norm();
        let dm = (f.total_mass() - mass).abs() / mass;
        // the momentum flux integrates to Σ m v⊗v exactly as well
        let mvv: nalgebra::Matrix3<f64> = snap.particles.iter().map(|p| p.vel * p.vel.transpose() * p.mass).sum();
        let ek = (f.momentum_flux.iter().sum::<nalgebra::Matrix3<f64>>() * f.grid.cell_volume() - mvv).norm() / mvv.norm();
        println!(
            "{:?} cells {:?} ({:.2} s): mean σᶜzz = {:.4} Pa; |∫σᶜ dV − Σf⊗b| / |Σf⊗b| = {e:.2e}; mass error {dm:.2e}; Σmvv error {ek:.2e}; |kinetic|/|contact| = {:.1e}",
            cfg.kernel,
            f.grid.cells,
            t0.elapsed().as_secs_f64(),
            f.integrated_contact_stress()[(2, 2)] / vol,
            mvv.norm() / virial.norm()
        );
        assert!(
            e < 1e-10,
            "{:?}: ∫σᶜ dV / V = {} vs Σ f⊗b / V = {}",
            cfg.kernel,
            f.integrated_contact_stress() / vol,
            virial / vol
        );
        assert!(dm < 1e-6, "{:?}: ∫ρ dV = {} vs M = {mass}", cfg.kernel, f.total_mass());
        assert!(
            ek < 1e-10,
            "{:?}: ∫Σ m v⊗v φ dV = {} vs {mvv}",
            cfg.kernel,
            f.momentum_flux.iter().sum::<nalgebra::Matrix3<f64>>()
        );
    }
}

#[test]
fn fields_from_the_dump_equal_the_live_fields() {
    let b = bed();
    let snap = &b.rest[1];
    let d = std::env::temp_dir().join(format!("dem-cg-roundtrip-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let (p, c) = (d.join("particles.csv"), d.join("contacts.csv"));
    snap.write_csv(&p, &c).unwrap();
    let back = Snapshot::read_csv(&p, &c).unwrap();
    assert_eq!(&back, snap, "the dump does not read back bit for bit");
    let live = compute_fields(snap, &profile_cfg()).unwrap();
    let files = compute_fields(&back, &profile_cfg()).unwrap();
    assert_eq!(live, files, "fields from the dump differ from the live fields");
    // the contact network of the bed as VTK lines: one line per contact
    let vtu = d.join("contacts.vtu");
    write_contact_network(snap, &vtu, VtkFormat::Binary).unwrap();
    let text = std::fs::read_to_string(&vtu).unwrap();
    let n = snap.pairs.len() + snap.walls.len();
    assert!(text.contains(&format!("NumberOfPoints=\"{}\" NumberOfCells=\"{n}\"", 2 * n)));
    println!(
        "round trip: {} particles, {} contacts, fields identical; VTU {} bytes",
        back.particles.len(),
        n,
        text.len()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn time_averaged_profile_matches_weight_and_is_the_mean() {
    let b = bed();
    let cfg = profile_cfg();
    let avg = time_averaged_fields(&b.rest, &cfg).unwrap();
    assert_eq!(avg.snapshots, 3);
    let each: Vec<Fields> = b.rest.iter().map(|s| compute_fields(s, &cfg).unwrap()).collect();
    let mut dev: f64 = 0.0;
    for c in 0..avg.len() {
        let mean = (each[0].contact_stress[c] + each[1].contact_stress[c] + each[2].contact_stress[c]) / 3.0;
        dev = dev.max((avg.contact_stress[c] - mean).norm() / mean.norm().max(1.0));
    }
    assert!(dev < 1e-12, "time average is not the mean of the snapshots: {dev:e}");
    let worst = worst_in_band(&avg, &load_above(&avg, &|_| 0.0));
    println!("time average of 3 snapshots: worst |σzz/W − 1| in 3-10 mm = {worst:.2e}");
    assert!(worst < 0.05, "time-averaged σzz departs from the weight by {worst:e}");
}

/// The bed 500 steps after loading still rings (a bulk vertical vibration): σzz differs from
/// the static weight by several per cent, but the full momentum balance
/// σzz(z) = ∫_z^∞ (ρ|g| − t_z + ∂ₜj_z) dz', with ∂ₜj ≈ Σ mᵢ aᵢ φ, holds.
#[test]
fn ringing_bed_obeys_the_dynamic_momentum_balance() {
    let b = bed();
    let cfg = profile_cfg();
    let f = compute_fields(&b.ringing, &cfg).unwrap();
    let acc = compute_fields(&b.ringing_accel, &cfg).unwrap(); // its "momentum" is Σ m a φ
    let stat = worst_in_band(&f, &load_above(&f, &|_| 0.0));
    let dynamic = worst_in_band(&f, &load_above(&f, &|c| acc.momentum[c].z));
    println!("ringing bed: worst |σzz/ref − 1| in 3-10 mm: static weight {stat:.2e}, with Σ m a φ {dynamic:.2e}");
    assert!(dynamic < 0.01, "dynamic momentum balance off by {dynamic:e}");
}
