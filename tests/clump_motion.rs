//! Rigid clumps moving inside `Simulation` (clumps.md §3.2, §4, §5, §6, §8(b), §8(d)).
//!
//! 1. §8(b): the AR 1.5 dimer (d = 1 mm, ρ = 10⁴ kg/m³) dropped at 30° from 5 mm onto a plane,
//!    linear spring-dashpot k_n = 1000 N/m, e = 0.5, k_t = 2/7 k_n, μ = 0.5, g = 9.81 m/s²,
//!    comes to rest lying flat: motion planar (v_y, ω_x, ω_z at round-off), both members on
//!    the wall, |â·n| < 1e-6, each overlap M g/(2 k_n) = 4.334e-8 m to 1e-3. The default step
//!    follows §6 (the linear limit at m_lb).
//! 2. §8(d): the frictionless elastic oblique impact on a wall at E* = 1e10 Pa: M v_x, M v_y and
//!    L_z about the origin conserved to round-off, kinetic energy within 1e-4 after separation,
//!    v_z' = +0.7101 m/s and ω' = +1639.7 rad/s ŷ to 1 %.
//! 3. Two dimers colliding in free space, frictionless: total momentum and angular momentum
//!    about the origin conserved to 1e-12 relative at every step.
//! 4. Determinism: a small pile of dimers and spheres gives the same bits on 1 and 2 threads,
//!    and a checkpoint (dem-io) taken mid-run resumes to the same bits.
#![allow(clippy::unwrap_used)]

use dem::contact::{HertzMindlinConfig, LinearConfig, RollingConfig};
use dem::core::clump::{ClumpTemplate, MassMode};
use dem::core::{ClumpId, Domain, Material, Simulation, SimulationBuilder, UnitQuaternion, Vec3};
use dem::geometry::PlaneWall;
use std::f64::consts::PI;

const R: f64 = 0.5e-3;
const RHO: f64 = 1e4;

fn dimer() -> ClumpTemplate {
    ClumpTemplate::paired(2.0 * R, 1.5, RHO, MassMode::Exact).unwrap()
}

fn hertz(e: f64, mu: f64) -> Box<HertzMindlinConfig> {
    Box::new(HertzMindlinConfig {
        restitution: e,
        friction: mu,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    })
}

fn box_domain(periodic: [bool; 3]) -> Domain {
    Domain::new(Vec3::new(-0.01, -0.01, -0.002), Vec3::new(0.01, 0.01, 0.02), periodic)
}

/// Overlap of each member with the floor z = 0 (m), in template order.
fn floor_overlaps(sim: &Simulation, c: ClumpId) -> Vec<f64> {
    sim.clump_members(c)
        .iter()
        .map(|&k| sim.particles.radius[k as usize] - sim.particles.pos[k as usize].z)
        .collect()
}

#[test]
fn dropped_dimer_comes_to_rest_lying_flat() {
    dem::link();
    let (kn, g) = (1000.0, 9.81);
    let mut b = SimulationBuilder::new(box_domain([false; 3]));
    b.material(Material::new("grain", RHO, 1e7, 0.3));
    let floor = b.material(Material::new("floor", RHO, 1e7, 0.3));
    let law = || {
        Box::new(LinearConfig {
            kn,
            kt_ratio: 2.0 / 7.0,
            restitution: 0.5,
            friction: 0.5,
            rolling: RollingConfig::None,
        })
    };
    b.interaction("grain", "grain", law());
    b.interaction("grain", "floor", law());
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), floor).unwrap()));
    b.gravity(Vec3::new(0.0, 0.0, -g));
    let t = dimer();
    // axis in the x-z plane at 30° to the wall, COM 5 mm above it
    let q = UnitQuaternion::from_axis_angle(&Vec3::y_axis(), -30f64.to_radians());
    let c = b.add_clump(&t, 0, Vec3::new(0.0, 0.0, 5e-3), q, Vec3::zeros(), Vec3::zeros());
    let mut sim = b.build().unwrap();
    // §6: the linear law's limit π√(m*/k)/5 at m* = min(m_lb, m_s(r))/2, and dt = 0.2 of it
    let ms = RHO * 4.0 / 3.0 * PI * R.powi(3);
    let m_eff = t.lower_bound_mass().min(ms);
    let want_dt = 0.2 * PI * (0.5 * m_eff / kn).sqrt() / 5.0;
    assert!((sim.dt / want_dt - 1.0).abs() < 1e-12, "dt {} vs {}", sim.dt, want_dt);
    let a0 = sim.clump(c).unwrap().body().q * Vec3::x();
    assert!((a0.z - 0.5).abs() < 1e-12, "initial axis {a0:?}");

    let steps = (0.6 / sim.dt) as u64;
    let (mut vy, mut wx, mut wz) = (0.0f64, 0.0f64, 0.0f64);
    let mut wmax = 0.0f64;
    for _ in 0..steps {
        sim.step().unwrap();
        let bd = sim.clump(c).unwrap().body();
        let w = bd.omega_world();
        vy = vy.max(bd.v.y.abs());
        wx = wx.max(w.x.abs());
        wz = wz.max(w.z.abs());
        wmax = wmax.max(w.norm());
    }
    let bd = sim.clump(c).unwrap().body().clone();
    let axis = bd.q * Vec3::x();
    let d = floor_overlaps(&sim, c);
    let want = t.mass() * g / (2.0 * kn);
    let contacts = sim.wall_contact_forces();
    println!(
        "8(b): dt = {:.4e} s, {steps} steps; max |v_y| = {vy:.2e} m/s, max |ω_x| = {wx:.2e}, max |ω_z| = {wz:.2e} rad/s \
         (max |ω| = {wmax:.1} rad/s); |a·n| = {:.2e}; overlaps {:?} m, M g/(2 k_n) = {want:.4e} m, rel. err {:.2e} {:.2e}; \
         COM z = {:.6e} m; KE = {:.2e} J; wall contacts {}",
        sim.dt,
        axis.z.abs(),
        d,
        d[0] / want - 1.0,
        d[1] / want - 1.0,
        bd.x.z,
        bd.kinetic_energy(),
        contacts.len()
    );
    assert!((want - 4.334e-8).abs() < 1e-11, "M g / 2k_n = {want}");
    assert!(wmax > 1.0, "the dimer should have rotated");
    assert!(vy < 1e-15 && wx < 1e-9 && wz < 1e-9, "motion left the x-z plane");
    assert_eq!(contacts.len(), 2, "both members on the wall");
    assert!(axis.z.abs() < 1e-6, "|a·n| = {}", axis.z.abs());
    for dk in &d {
        assert!((dk / want - 1.0).abs() < 1e-3, "overlap {dk} vs {want}");
    }
}

#[test]
fn oblique_frictionless_impact_on_a_wall() {
    dem::link();
    let mut b = SimulationBuilder::new(box_domain([false; 3]));
    // ν = 0 and E = 2e10 Pa on both sides: E* = 1e10 Pa
    b.material(Material::new("grain", RHO, 2e10, 0.0));
    let wall = b.material(Material::new("wall", RHO, 2e10, 0.0));
    b.interaction("grain", "grain", hertz(1.0, 0.0));
    b.interaction("grain", "wall", hertz(1.0, 0.0));
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), wall).unwrap()));
    b.dt(1.17e-5 / 50.0);
    let t = dimer();
    let c_half = 0.25e-3;
    let s45 = 0.5f64.sqrt();
    let q = UnitQuaternion::from_axis_angle(&Vec3::y_axis(), -PI / 4.0);
    // lower member 1 µm above the wall; COM off the origin so that L_z is not trivially zero
    let x0 = Vec3::new(1e-3, 2e-3, R + 1e-6 + c_half * s45);
    let v0 = Vec3::new(0.3, 0.2, -1.0);
    let c = b.add_clump(&t, 0, x0, q, v0, Vec3::zeros());
    let mut sim = b.build().unwrap();
    let m = t.mass();
    let i_perp = t.principal_moments()[1];
    let lz = |s: &Simulation| {
        let bd = s.clump(c).unwrap().body();
        m * bd.x.cross(&bd.v).z + bd.l_world().z
    };
    let (px0, py0, lz0, e0) = (m * v0.x, m * v0.y, lz(&sim), sim.kinetic_energy());
    let l_scale = m * x0.norm() * v0.norm();
    let (mut dpx, mut dpy, mut dlz) = (0.0f64, 0.0f64, 0.0f64);
    let (mut touched, mut upper_touched) = (false, false);
    let mut after = None;
    for _ in 0..2000 {
        sim.step().unwrap();
        let bd = sim.clump(c).unwrap().body();
        dpx = dpx.max((m * bd.v.x - px0).abs());
        dpy = dpy.max((m * bd.v.y - py0).abs());
        dlz = dlz.max((lz(&sim) - lz0).abs());
        let cf = sim.wall_contact_forces();
        // member 1 sits at +c along the axis, the upper end
        let upper = sim.clump_members(c)[1];
        upper_touched |= cf.iter().any(|&(_, k, _, _)| k == upper);
        if !cf.is_empty() {
            touched = true;
        } else if touched {
            after = Some(bd.clone());
            break;
        }
    }
    let bd = after.expect("the dimer did not separate from the wall");
    let de = (sim.kinetic_energy() - e0).abs() / e0;
    // impulse limit (E* → ∞)
    let arm = c_half * s45;
    let m_eff = 1.0 / (1.0 / m + arm * arm / i_perp);
    let j = 2.0 * m_eff * 1.0;
    let (vz_lim, wy_lim) = (-1.0 + j / m, j * arm / i_perp);
    let w = bd.omega_world();
    println!(
        "8(d): max |Δ(M v_x)| = {dpx:.2e}, |Δ(M v_y)| = {dpy:.2e} (M|v| = {:.2e}) N s; max |ΔL_z| = {dlz:.2e} (scale {l_scale:.2e}) kg m²/s; \
         |ΔE|/E = {de:.2e}; v_z' = {:.5} m/s (limit {vz_lim:.5}, rel {:+.3e}; spec 0.7101), ω' = {:?} rad/s (limit {wy_lim:.2} ŷ, rel {:+.3e}; spec 1639.7)",
        m * v0.norm(),
        bd.v.z,
        bd.v.z / vz_lim - 1.0,
        w,
        w.y / wy_lim - 1.0
    );
    assert!(!upper_touched, "the upper member touched the wall");
    assert!((vz_lim - 0.7101).abs() < 1e-4 && (wy_lim - 1639.7).abs() < 0.1, "limit values");
    assert!(dpx < 1e-15 * m * v0.norm() && dpy < 1e-15 * m * v0.norm(), "tangential momentum");
    assert!(dlz < 1e-13 * l_scale, "L_z about the origin");
    assert!(de < 1e-4, "kinetic energy changed by {de:e}");
    assert!((bd.v.z / 0.7101 - 1.0).abs() < 0.01, "v_z' = {}", bd.v.z);
    assert!((w.y / 1639.7 - 1.0).abs() < 0.01, "ω' = {w:?}");
    assert!(w.x.abs() < 1e-9 * w.y && w.z.abs() < 1e-9 * w.y, "ω' along ŷ");
}

/// Total momentum and angular momentum about the origin of all clumps.
fn momenta(sim: &Simulation) -> (Vec3, Vec3, f64, f64) {
    let (mut p, mut l, mut ps, mut ls) = (Vec3::zeros(), Vec3::zeros(), 0.0, 0.0);
    for c in sim.clumps() {
        let b = c.body();
        p += b.v * b.mass();
        l += b.x.cross(&b.v) * b.mass() + b.l_world();
        ps += b.mass() * b.v.norm();
        ls += b.mass() * b.x.norm() * b.v.norm() + b.l_world().norm();
    }
    (p, l, ps, ls)
}

#[test]
fn colliding_dimers_conserve_momentum_and_angular_momentum() {
    dem::link();
    let mut b = SimulationBuilder::new(box_domain([false; 3]));
    b.material(Material::new("grain", RHO, 1e7, 0.3));
    b.interaction("grain", "grain", hertz(0.5, 0.0));
    b.dt(2e-6);
    let t = dimer();
    let qa = UnitQuaternion::from_euler_angles(0.2, -0.4, 0.5);
    let qb = UnitQuaternion::from_euler_angles(-0.7, 0.3, 1.9);
    b.add_clump(
        &t,
        0,
        Vec3::new(-0.9e-3, 0.25e-3, 0.1e-3),
        qa,
        Vec3::new(0.5, 0.0, 0.05),
        Vec3::new(0.0, 30.0, -20.0),
    );
    b.add_clump(
        &t,
        0,
        Vec3::new(0.9e-3, -0.2e-3, -0.1e-3),
        qb,
        Vec3::new(-0.5, 0.1, 0.0),
        Vec3::new(10.0, 0.0, 50.0),
    );
    let mut sim = b.build().unwrap();
    let (p0, l0, ps, ls) = momenta(&sim);
    let w0 = sim.clumps()[0].body().omega_world();
    let (mut ep, mut el) = (0.0f64, 0.0f64);
    let mut contact_steps = 0;
    for _ in 0..3000 {
        sim.step().unwrap();
        let (p, l, _, _) = momenta(&sim);
        ep = ep.max((p - p0).norm() / ps);
        el = el.max((l - l0).norm() / ls);
        if sim.n_contacts() > 0 {
            contact_steps += 1;
        }
    }
    let dw = (sim.clumps()[0].body().omega_world() - w0).norm();
    println!(
        "two dimers: {contact_steps} steps in contact, Δω_A = {dw:.1} rad/s; max |Δp|/Σ M|v| = {ep:.2e}, max |ΔL|/Σ(M|x||v| + |L_w|) = {el:.2e}"
    );
    assert!(contact_steps > 3, "the dimers should have collided");
    assert!(dw > 1.0, "the collision should have changed the spin");
    assert!(sim.n_contacts() == 0, "they should have separated");
    assert!(ep < 1e-12 && el < 1e-12, "momentum {ep:e}, angular momentum {el:e}");
}

/// A pile of 18 dimers and 18 spheres falling into a box (floor and four sides).
fn pile() -> Simulation {
    dem::link();
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-4e-3, -4e-3, -1e-3), Vec3::new(4e-3, 4e-3, 2e-2), [false; 3]));
    b.material(Material::new("grain", RHO, 1e7, 0.3));
    let s = b.material(Material::new("steel", RHO, 1e7, 0.3));
    b.interaction("grain", "grain", hertz(0.5, 0.5));
    b.interaction("grain", "steel", hertz(0.5, 0.5));
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), s).unwrap()));
    for (p, n) in [
        (Vec3::new(-3.5e-3, 0.0, 0.0), Vec3::x()),
        (Vec3::new(3.5e-3, 0.0, 0.0), -Vec3::x()),
        (Vec3::new(0.0, -3.5e-3, 0.0), Vec3::y()),
        (Vec3::new(0.0, 3.5e-3, 0.0), -Vec3::y()),
    ] {
        b.wall(Box::new(PlaneWall::new(p, n, Vec3::zeros(), s).unwrap()));
    }
    b.gravity(Vec3::new(0.0, 0.0, -9.81));
    let t = dimer();
    let mut id = 0u64;
    for layer in 0..4 {
        for i in 0..3 {
            for j in 0..3 {
                let x = Vec3::new((i as f64 - 1.0) * 1.6e-3, (j as f64 - 1.0) * 1.6e-3, 0.7e-3 + layer as f64 * 1.3e-3);
                let h = (layer * 9 + i * 3 + j) as f64;
                let v = Vec3::new(0.05 * (h * 0.7).sin(), 0.05 * (h * 1.3).cos(), -0.3);
                if (layer + i + j) % 2 == 0 {
                    let q = UnitQuaternion::from_euler_angles(0.3 * h, 0.1 * h + 0.2, -0.2 * h);
                    b.add_clump(&t, 0, x, q, v, Vec3::new(20.0 * (h * 0.3).sin(), 10.0, -5.0));
                } else {
                    b.particles_mut().push_sphere(id, x, R, RHO, 0);
                    let k = b.particles_mut().len() - 1;
                    b.particles_mut().vel[k] = v;
                    id += 1;
                }
            }
        }
    }
    b.build().unwrap()
}

/// Every bit of the particles and clumps, in id and clump order.
fn bits(sim: &Simulation) -> Vec<u64> {
    let p = &sim.particles;
    let mut out = vec![sim.state_hash()];
    for (_, k) in p.index_by_id() {
        let k = k as usize;
        for v in [&p.pos[k], &p.vel[k], &p.omega[k], &p.force[k], &p.torque[k]] {
            out.extend(v.iter().map(|x| x.to_bits()));
        }
        out.push(p.clump[k] as u64);
        out.push(p.member[k] as u64);
    }
    for c in sim.clumps() {
        let b = c.body();
        for v in [&b.x, &b.v, &b.l_body, &c.force(), &c.torque()] {
            out.extend(v.iter().map(|x| x.to_bits()));
        }
        out.extend(b.q.coords.iter().map(|x| x.to_bits()));
    }
    out
}

/// The pile after `steps` steps on `threads` threads: its bits, the simulation, and the sum over
/// the steps of the particle-particle contacts.
fn run_pile(threads: usize, steps: u64) -> (Vec<u64>, Simulation, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = pile();
        let mut contacts = 0;
        for _ in 0..steps {
            sim.step().unwrap();
            contacts += sim.n_contacts();
        }
        (bits(&sim), sim, contacts)
    })
}

#[test]
fn a_pile_of_dimers_is_deterministic_and_resumes_bit_for_bit() {
    let steps = 1000;
    let (b1, s1, contacts) = run_pile(1, steps);
    let (b2, _, _) = run_pile(2, steps);
    let n_dimers = s1.clumps().len();
    let members: usize = s1.particles.clump.iter().filter(|&&c| c != dem::core::particles::NO_CLUMP).count();
    println!(
        "pile after {steps} steps: {} particles ({n_dimers} dimers, {members} members), {} contacts at the end, {contacts} contact-steps, {} rebuilds, KE {:.3e} J",
        s1.particles.len(),
        s1.n_contacts(),
        s1.timers.rebuilds,
        s1.kinetic_energy()
    );
    assert!(contacts > 100, "the pile should have been in contact");
    assert!(s1.timers.rebuilds > 2, "the particles should have been re-sorted");
    assert_eq!(b1, b2, "1 and 2 threads differ");
    // every member sits where its body puts it
    for (c, cl) in s1.clumps().iter().enumerate() {
        for (m, &k) in s1.clump_members(ClumpId(c as u32)).iter().enumerate() {
            let want = cl.body().member_position(cl.offsets()[m]);
            assert_eq!(s1.particles.pos[k as usize], want);
            assert_eq!(s1.clump_of(k as usize), Some(ClumpId(c as u32)));
        }
    }

    // checkpoint mid-run (dem-io's checkpoint file) and resume
    use dem::io::checkpoint::{read, write, Checkpoint, RunState};
    let mut a = pile();
    a.run(steps / 2).unwrap();
    let path = std::env::temp_dir().join(format!("clump_motion_{}.ckpt", std::process::id()));
    write(&path, &Checkpoint::capture(&a, "pile", ".", "", &RunState::default(), 0, 0.0)).unwrap();
    let ck = read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let mut r = pile();
    ck.restore(&mut r).unwrap();
    assert_eq!(bits(&r), bits(&a), "the restored state differs");
    r.run(steps - steps / 2).unwrap();
    assert_eq!(bits(&r), b1, "the resumed run differs from the uninterrupted one");
}
