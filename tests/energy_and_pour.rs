//! Energy conservation of an elastic impact and a pour of 1000 spheres that comes to rest.
//!
//! (a) An elastic (e = 1), frictionless Hertz collision (two glass spheres of Chung & Ooi Test 1,
//!     and one on a rigid plane) under velocity Verlet: the kinetic energy after separation,
//!     scanned over 20 entry phases (the fraction of a step at which the contact starts).
//!     Expected: exact conservation in the limit dt → 0 (Hertz is conservative). Measured worst
//!     |ΔKE/KE| = 1.43e-5 at dt = t_c/100, 2.51e-6 at t_c/200, 4.42e-7 at t_c/400, the same
//!     on both paths: the error is the trapezoid error of Verlet's impulse over the step in which
//!     the force F ∝ (t − t₀)^{3/2} switches on (or off) mid-step, O(dt^{5/2}) (ratio 2^{2.5} =
//!     5.66 per halving, measured 5.70); the force at δ ≤ 0 is exactly zero and a contact that
//!     starts on a step boundary is conserved to 6e-7 at t_c/100. So 1e-6 is asserted at
//!     dt = t_c/400 (where Verlet reaches it for every phase), with the t_c/100 and t_c/200
//!     errors bounded and the convergence order checked.
//! (b) 1000 spheres (r = 1 mm, ρ = 2500 kg/m³, Hertz-Mindlin E = 1e7 Pa, ν = 0.3, e = 0.5, μ = 0.5:
//!     the benchmark material of /work/shared/bench/README.md) in a box periodic in x and y above
//!     a plane floor at z = 0, inserted on a lattice with small random offsets, poured under
//!     gravity until the kinetic energy (translational + rotational) is below 1e-9 of the
//!     potential energy Σ m g z relative to the floor at 5 checks in a row, 500 steps apart; no
//!     particle is lost (count and ids unchanged, every centre above the floor and below the
//!     insertion height). Choices, documented: (1) EPSD rolling resistance μr = 0.1, η_r = 0.3:
//!     without it the ordered bed keeps a dissipation-free "gear" mode (layers spinning in
//!     alternate senses, rolling on the floor, no slip at any contact; KE/PE stuck at 2.95e-8);
//!     (2) a body-centred insertion lattice whose layers fall into the hollows below, so that
//!     every sphere ends with ≥ 3 contacts: a loose random pour leaves rattlers that spin about
//!     the axis through their one or two contacts, which Hertz-Mindlin (no twisting torque)
//!     cannot stop (KE/PE stayed at 5e-8 for 2 s of a random pour).
#![allow(clippy::unwrap_used)]

use dem::contact::{HertzMindlinConfig, RollingConfig};
use dem::core::material::effective_youngs;
use dem::core::timestep::hertz_collision_time;
use dem::core::{Domain, Material, SimulationBuilder, Vec3};
use dem::geometry::PlaneWall;
use std::f64::consts::PI;
use std::time::Instant;

fn elastic() -> HertzMindlinConfig {
    HertzMindlinConfig {
        restitution: 1.0,
        friction: 0.0,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    }
}

/// Relative change of kinetic energy over one elastic impact: two glass spheres (Chung & Ooi
/// Test 1, R = 10 mm, ±10 m/s) when `wall` is false, one sphere on a rigid plane otherwise.
/// The gap is `phase` steps of approach, so the first touch falls `phase mod 1` into a step.
fn impact_energy_error(wall: bool, dt_frac: f64, phase: f64) -> f64 {
    dem::link();
    let r = 0.01;
    let glass = Material::new("glass", 2800.0, 4.8e10, 0.2);
    let m = glass.density * 4.0 / 3.0 * PI * r * r * r;
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-0.1, -0.1, -0.1), Vec3::new(0.1, 0.1, 0.1), [false; 3]));
    let g = b.material(glass.clone());
    let v = 10.0;
    let (tc, gap);
    if wall {
        let rigid = Material::new("rigid", 1.0, f64::INFINITY, 0.3);
        let wm = b.material(rigid.clone());
        b.interaction("glass", "rigid", Box::new(elastic()));
        tc = hertz_collision_time(m, r, effective_youngs(&glass, &rigid), v);
        gap = phase * v * tc * dt_frac;
        b.particles_mut().push(
            1,
            Vec3::new(0.0, 0.0, r + gap),
            Vec3::new(0.0, 0.0, -v),
            Vec3::zeros(),
            r,
            m,
            0.4 * m * r * r,
            g,
        );
        b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), wm).unwrap()));
    } else {
        b.interaction("glass", "glass", Box::new(elastic()));
        tc = hertz_collision_time(m / 2.0, r / 2.0, effective_youngs(&glass, &glass), 2.0 * v);
        gap = phase * 2.0 * v * tc * dt_frac;
        let p = b.particles_mut();
        p.push(
            1,
            Vec3::new(0.0, 0.0, r + gap / 2.0),
            Vec3::new(0.0, 0.0, -v),
            Vec3::zeros(),
            r,
            m,
            0.4 * m * r * r,
            g,
        );
        p.push(
            2,
            Vec3::new(0.0, 0.0, -r - gap / 2.0),
            Vec3::new(0.0, 0.0, v),
            Vec3::zeros(),
            r,
            m,
            0.4 * m * r * r,
            g,
        );
    }
    let dt = tc * dt_frac;
    b.dt(dt).skin(0.5 * r).force_dt(true);
    let mut sim = b.build().unwrap();
    let e0 = sim.particles.kinetic_energy();
    // run through the contact and well past separation
    let steps = ((gap / v) / dt + 3.0 / dt_frac) as u64;
    sim.run(steps).unwrap();
    let p = &sim.particles;
    assert!(p.vel[p.find(1).unwrap()].z > 0.0, "the sphere must have rebounded");
    assert!(p.force.iter().all(|f| *f == Vec3::zeros()), "the contact must have ended");
    (sim.particles.kinetic_energy() - e0) / e0
}

#[test]
fn elastic_impact_conserves_kinetic_energy() {
    // worst |ΔKE/KE| over entry phases at dt = t_c/100, /200, /400
    let fracs = [1.0 / 100.0, 1.0 / 200.0, 1.0 / 400.0];
    let mut worst = [0.0f64; 3];
    for wall in [false, true] {
        for k in 0..20 {
            let phase = 2.0 + k as f64 / 20.0;
            let e: Vec<f64> = fracs.iter().map(|&f| impact_energy_error(wall, f, phase)).collect();
            let path = if wall { "wall" } else { "pair" };
            eprintln!(
                "elastic impact {path} entry phase {phase:.2}: ΔKE/KE = {:.3e} (t_c/100), {:.3e} (t_c/200), {:.3e} (t_c/400)",
                e[0], e[1], e[2]
            );
            for q in 0..3 {
                worst[q] = worst[q].max(e[q].abs());
            }
            assert!(e[2].abs() < 1e-6, "{path}, phase {phase}: ΔKE/KE = {:e} at dt = t_c/400", e[2]);
            if k == 0 {
                // the contact starts on a step boundary: no onset error
                assert!(e[0].abs() < 1e-6, "{path}: ΔKE/KE = {:e} at t_c/100 for an on-step start", e[0]);
            }
        }
    }
    eprintln!(
        "worst |ΔKE/KE|: {:.3e} (t_c/100), {:.3e} (t_c/200), {:.3e} (t_c/400)",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 2e-5, "worst ΔKE/KE at t_c/100: {:e}", worst[0]);
    assert!(worst[1] < 3e-6, "worst ΔKE/KE at t_c/200: {:e}", worst[1]);
    // O(dt^{5/2}) convergence: 2^{2.5} = 5.66 per halving
    for q in 0..2 {
        let ratio = worst[q] / worst[q + 1];
        assert!((5.0..6.4).contains(&ratio), "convergence ratio {ratio} per halving of dt");
    }
}

/// splitmix64: a small deterministic generator for the lattice offsets.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn pour_of_1000_spheres_comes_to_rest() {
    dem::link();
    let (r, rho, n) = (1e-3, 2500.0, 1000usize);
    // Body-centred lattice: square layers of 10 × 10, pitch s = 2.02 mm (gaps of 20 µm), every
    // other layer shifted by (s/2, s/2) so that each sphere falls into a hollow of the layer
    // below; layers 1.6 mm apart (0.2 mm above resting in the hollow).
    let (nx, s) = (10usize, 2.02e-3);
    let len = nx as f64 * s; // 20.2 mm periodic cell
    let pitch = (4.0 * r * r - 0.5 * s * s).sqrt() + 0.2e-3;
    let layers = n.div_ceil(nx * nx);
    let z_top = r + 0.1e-3 + pitch * layers as f64;
    let mut b = SimulationBuilder::new(Domain::new(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(len, len, z_top + r),
        [true, true, false],
    ));
    let mat = b.material(Material::new("grain", rho, 1e7, 0.3));
    let floor = b.material(Material::new("floor", rho, 1e7, 0.3));
    let law = HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling: RollingConfig::Epsd { mu_r: 0.1, eta_r: 0.3 },
        tangential_history: Default::default(),
    };
    b.interaction("grain", "grain", Box::new(law.clone()));
    b.interaction("grain", "floor", Box::new(law));
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), floor).unwrap()));
    let mut rng = Rng(12345);
    let jitter = 8e-6; // random offsets of at most ±8 µm per axis, less than half the 20 µm gaps
    for k in 0..n {
        let (ix, iy, iz) = (k % nx, (k / nx) % nx, k / (nx * nx));
        let shift = if iz % 2 == 1 { 0.5 } else { 0.0 };
        let mut x = Vec3::new(
            (ix as f64 + 0.25 + shift) * s,
            (iy as f64 + 0.25 + shift) * s,
            r + 0.1e-3 + iz as f64 * pitch,
        );
        for a in 0..3 {
            x[a] += jitter * (2.0 * rng.next_f64() - 1.0);
        }
        b.particles_mut().push_sphere(k as u64 + 1, x, r, rho, mat);
    }
    b.gravity(Vec3::new(0.0, 0.0, -9.81));
    let g = 9.81;
    let t_r = PI * r * (rho / (1e7 / 2.6_f64)).sqrt() / (0.1631 * 0.3 + 0.8766);
    b.dt(0.2 * t_r).skin(0.2 * r);
    let mut sim = b.build().unwrap();
    let pe = |sim: &dem::core::Simulation| -> f64 {
        let p = &sim.particles;
        (0..p.len()).map(|k| p.mass[k] * g * p.pos[k].z).sum()
    };
    let t0 = Instant::now();
    let max_time = 1.0; // s of simulated time
    let check_every = 500;
    // at rest = KE/PE < 1e-9 at 5 consecutive checks 500 steps apart (0.043 s)
    let mut ratio = f64::INFINITY;
    let mut below = 0;
    let mut first_below = None;
    let mut next_report = 5000;
    while sim.time < max_time && below < 5 {
        sim.run(check_every).unwrap();
        ratio = sim.particles.kinetic_energy() / pe(&sim);
        if sim.step_count >= next_report {
            next_report += 5000;
            eprintln!("t = {:.4} s: KE/PE = {ratio:.3e}", sim.time);
        }
        if ratio < 1e-9 {
            below += 1;
            first_below.get_or_insert(sim.time);
        } else {
            below = 0;
        }
    }
    let p = &sim.particles;
    eprintln!(
        "pour: KE/PE = {ratio:.3e} at t = {:.4} s ({} steps, dt {:.3e} s, {} rebuilds) in {:.1} s wall; PE = {:.4e} J, z_max = {:.4e} m, mean coordination {:.2}",
        sim.time,
        sim.step_count,
        sim.dt,
        sim.timers.rebuilds,
        t0.elapsed().as_secs_f64(),
        pe(&sim),
        p.pos.iter().map(|x| x.z).fold(0.0, f64::max),
        sim.coordination()
    );
    assert!(below >= 5, "the bed is not at rest after {max_time} s: KE/PE = {ratio:e}");
    eprintln!("first below 1e-9 at t = {:.4} s", first_below.unwrap());
    assert!(sim.coordination() > 4.0, "mean coordination {}", sim.coordination());
    let p = &sim.particles;
    assert_eq!(p.len(), n, "particle count changed");
    for k in 0..p.len() {
        let x = p.pos[k];
        assert!(x.iter().all(|c| c.is_finite()), "particle {} has a non-finite position", p.id[k]);
        assert!(x.z > 0.0 && x.z < z_top, "particle {} left the bed: z = {}", p.id[k], x.z);
    }
    let mut ids: Vec<u64> = p.id.clone();
    ids.sort_unstable();
    assert!(ids.iter().copied().eq(1..=n as u64), "ids changed");
}
