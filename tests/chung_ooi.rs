//! Chung & Ooi (2011) particle-impact benchmarks, Tests 1-8, through the public API.
//!
//! Source of every expected number: `/work/shared/physics/verification.md` §1 (set-ups of §1.1
//! and §1.3, closed forms of §1.2, tolerance policy of §1.4). Elastic quantities (Tests 1, 2, and
//! the elastic context of Tests 3 and 7) are checked against the closed Hertz forms *and* the
//! tabulated values within 1 %; restitution (Test 3) within 0.005 absolute; the gross-sliding
//! branch of the oblique tests (4, 5, 6, 8) against the rigid-body closed forms within 1 % (the
//! rebound angle of Test 4 within 0.5°); the symmetry of Test 7 to 1e-10 m/s and 1e-9.
//!
//! Every case that allows it runs twice: against a rigid plane (`PlaneWall`, wall material with
//! E = ∞) and particle-particle against a "rigid, huge-mass" partner sphere (E = ∞, density
//! 1000 ρ, radius 1000 R, or 1e6 R in Test 5 where the sphere slides ~R during the contact and
//! a 1000 R partner's curvature would turn the normal enough to shift e_n by 1 %); the pp
//! expectations use the closed forms with the partner's actual R* and m*. Tests 1 and 7 are pp
//! by definition, Test 8 uses the Kratos partner (R₂ = 0.5 m, 1000 ρ, 1000 E; placed just
//! short of contact instead of 0.602 m apart, which only shortens the approach).
//!
//! Geometry: the surface normal is +z, the sphere comes down along −z; the tangential direction
//! is +x, so the slip velocity of the contact point is V_c = v_x − R ω_y.
//! Time step: t_c/200 of the elastic impact (≤ t_c/100 as §1.4 asks; Test 1 also checks that
//! t_c/100 gives the same answer). No gravity.
//!
//! Two fixes were needed for the sliding branch: the Coulomb limit of `hertz_mindlin` is μ F_el
//! (it was μ max(F_n + F_d, 0), which adds μ × the tensile impulse of the rebound: β and tan_out
//! of Tests 6 and 8 were 3.3 % off at e = 0.5), and the wall lever arm is R (it was R − δ, 2.2 %
//! low on Ω for the polyethylene sphere of Test 5, whose δ_max/R = 2.7 %).
#![allow(clippy::unwrap_used)]

use dem::contact::{HertzMindlinConfig, RollingConfig};
use dem::core::material::effective_youngs;
use dem::core::timestep::{hertz_collision_time, hertz_max_overlap};
use dem::core::{Domain, Material, SimulationBuilder, Vec3};
use dem::geometry::PlaneWall;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Materials (verification.md §1.1)

fn glass() -> Material {
    Material::new("glass", 2800.0, 4.8e10, 0.20)
}
fn limestone() -> Material {
    Material::new("limestone", 2500.0, 2.0e10, 0.25)
}
fn al_alloy_t2() -> Material {
    Material::new("al_alloy_t2", 2699.0, 7.0e10, 0.30)
}
fn mg_alloy() -> Material {
    Material::new("mg_alloy", 1800.0, 4.0e10, 0.35)
}
fn al_oxide() -> Material {
    Material::new("al_oxide", 4000.0, 3.8e11, 0.23)
}
fn cast_iron() -> Material {
    Material::new("cast_iron", 7000.0, 1.0e11, 0.25)
}
fn al_alloy() -> Material {
    Material::new("al_alloy", 2700.0, 7.0e10, 0.33)
}
fn steel() -> Material {
    Material::new("steel", 7850.0, 2.08e11, 0.30)
}
fn polyethylene() -> Material {
    Material::new("polyethylene", 1400.0, 1.0e9, 0.40)
}
fn nylon() -> Material {
    Material::new("nylon", 1000.0, 2.5e9, 0.40)
}
fn copper() -> Material {
    Material::new("copper", 8900.0, 1.2e11, 0.35)
}
/// A rigid body material (E = ∞) with the given density.
fn rigid(density: f64) -> Material {
    Material::new("rigid", density, f64::INFINITY, 0.3)
}

fn sphere_mass(m: &Material, r: f64) -> f64 {
    m.density * 4.0 / 3.0 * PI * r.powi(3)
}

fn hm(e: f64, mu: f64) -> HertzMindlinConfig {
    HertzMindlinConfig {
        restitution: e,
        friction: mu,
        rolling: RollingConfig::None,
        tangential_history: Default::default(),
    }
}

// ---------------------------------------------------------------------------------------------
// Helpers: one sphere-wall impact, one sphere-sphere impact

/// A sphere: material, radius (m), initial velocity (m/s) and spin (rad/s).
#[derive(Clone, Debug)]
struct Sphere {
    mat: Material,
    r: f64,
    v: Vec3,
    w: Vec3,
}

/// What one impact produced.
#[derive(Clone, Debug, Default)]
struct Outcome {
    /// Final velocity and spin of the (first) sphere.
    v: Vec3,
    w: Vec3,
    /// Final velocity and spin of the partner sphere (pp only).
    v2: Vec3,
    w2: Vec3,
    /// Peak contact force (N).
    f_max: f64,
    /// Peak overlap (m).
    delta_max: f64,
    /// Contact duration (s), zero crossings of δ interpolated linearly.
    t_contact: f64,
    /// Largest relative deviation of |F| from 4/3 E* √R* δ^{3/2} over steps with δ > 1 % δ_max
    /// (meaningful for elastic, frictionless impacts only).
    hertz_dev: f64,
}

/// Records δ and |F| step by step and reduces them to an [`Outcome`].
#[derive(Default)]
struct Recorder {
    prev_delta: f64,
    t_in: Option<f64>,
    t_out: Option<f64>,
    f_max: f64,
    delta_max: f64,
    samples: Vec<(f64, f64)>,
}

impl Recorder {
    fn new(delta0: f64) -> Self {
        assert!(delta0 < 0.0, "the impact must start out of contact");
        Self {
            prev_delta: delta0,
            ..Default::default()
        }
    }
    /// One step ending at time `t` with overlap `delta` and contact force magnitude `f`.
    /// Returns true once the contact has ended.
    fn record(&mut self, t: f64, dt: f64, delta: f64, f: f64) -> bool {
        let d0 = self.prev_delta;
        if d0 <= 0.0 && delta > 0.0 && self.t_in.is_none() {
            self.t_in = Some(t - dt + dt * (-d0) / (delta - d0));
        }
        if d0 > 0.0 && delta <= 0.0 && self.t_in.is_some() {
            self.t_out = Some(t - dt + dt * d0 / (d0 - delta));
        }
        if delta > 0.0 {
            self.f_max = self.f_max.max(f);
            self.delta_max = self.delta_max.max(delta);
            self.samples.push((delta, f));
        }
        self.prev_delta = delta;
        self.t_out.is_some()
    }
    fn finish(&self, estar: f64, rstar: f64) -> Outcome {
        let hertz_dev = self
            .samples
            .iter()
            .filter(|(d, _)| *d > 0.01 * self.delta_max)
            .map(|&(d, f)| {
                let fh = 4.0 / 3.0 * estar * rstar.sqrt() * d.powf(1.5);
                (f - fh).abs() / fh
            })
            .fold(0.0, f64::max);
        Outcome {
            f_max: self.f_max,
            delta_max: self.delta_max,
            t_contact: self.t_out.unwrap() - self.t_in.unwrap(),
            hertz_dev,
            ..Default::default()
        }
    }
}

/// Elastic Hertz contact time (s) of the impact at relative normal speed `vn` (m/s).
fn elastic_tc(mstar: f64, rstar: f64, estar: f64, vn: f64) -> f64 {
    hertz_collision_time(mstar, rstar, estar, vn)
}

/// A sphere `s` hits the rigid plane z = 0 (normal +z, material E = ∞) from just above it.
/// The step is `dt_frac` × the elastic contact time. Runs until the sphere has left the wall.
fn sphere_wall(s: &Sphere, law: HertzMindlinConfig, dt_frac: f64) -> Outcome {
    dem::link();
    let r = s.r;
    let m = sphere_mass(&s.mat, r);
    let wall_mat = rigid(1.0);
    let estar = effective_youngs(&s.mat, &wall_mat);
    let vn = -s.v.z;
    assert!(vn > 0.0);
    let tc = elastic_tc(m, r, estar, vn);
    let dt = tc * dt_frac;
    let z0 = r + 3.3 * vn * dt; // first touch a fraction into the 4th step
    let big = 10.0 * r;
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-big, -big, -big), Vec3::new(big, big, big), [false; 3]));
    let pm = b.material(s.mat.clone());
    let wm = b.material(wall_mat.clone());
    b.interaction(&s.mat.name, &wall_mat.name, Box::new(law));
    b.particles_mut()
        .push(1, Vec3::new(0.0, 0.0, z0), s.v, s.w, r, m, 0.4 * m * r * r, pm);
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), wm).unwrap()));
    b.dt(dt).skin(0.5 * r).force_dt(true);
    let mut sim = b.build().unwrap();
    let mut rec = Recorder::new(r - z0);
    let max_steps = (20.0 / dt_frac) as usize;
    let mut done = false;
    for _ in 0..max_steps {
        sim.step().unwrap();
        let p = &sim.particles;
        if rec.record(sim.time, dt, r - p.pos[0].z, p.force[0].norm()) {
            done = true;
            break;
        }
    }
    assert!(done, "contact did not end within {max_steps} steps");
    let mut o = rec.finish(estar, r);
    o.v = sim.particles.vel[0];
    o.w = sim.particles.omega[0];
    o
}

/// Sphere `a` hits sphere `b` along the z axis: `b`'s centre is at z = −r_b, `a`'s just above
/// z = r_a (so the contact point is at the origin and the normal is +z, as for the wall).
/// Returns the outcome for `a` (and `b` in `v2`, `w2`). `b` may be rigid (E = ∞).
fn sphere_sphere(a: &Sphere, bs: &Sphere, law: HertzMindlinConfig, dt_frac: f64) -> Outcome {
    dem::link();
    let (ra, rb) = (a.r, bs.r);
    let (ma, mb) = (sphere_mass(&a.mat, ra), sphere_mass(&bs.mat, rb));
    let estar = effective_youngs(&a.mat, &bs.mat);
    let rstar = ra * rb / (ra + rb);
    let mstar = ma * mb / (ma + mb);
    let vn = bs.v.z - a.v.z;
    assert!(vn > 0.0);
    let tc = elastic_tc(mstar, rstar, estar, vn);
    let dt = tc * dt_frac;
    let gap = 3.3 * vn * dt;
    let big = 3.0 * (ra + rb);
    let mut b = SimulationBuilder::new(Domain::new(Vec3::new(-big, -big, -big), Vec3::new(big, big, big), [false; 3]));
    let ia = b.material(a.mat.clone());
    let ib = if bs.mat.name == a.mat.name {
        ia
    } else {
        b.material(bs.mat.clone())
    };
    b.interaction(&a.mat.name, &bs.mat.name, Box::new(law));
    let xa = Vec3::new(0.0, 0.0, ra + gap);
    let xb = Vec3::new(0.0, 0.0, -rb);
    let p = b.particles_mut();
    p.push(1, xa, a.v, a.w, ra, ma, 0.4 * ma * ra * ra, ia);
    p.push(2, xb, bs.v, bs.w, rb, mb, 0.4 * mb * rb * rb, ib);
    b.dt(dt).skin(0.5 * ra).force_dt(true);
    let mut sim = b.build().unwrap();
    let mut rec = Recorder::new(-gap);
    let max_steps = (20.0 / dt_frac) as usize;
    let mut done = false;
    for _ in 0..max_steps {
        sim.step().unwrap();
        let p = &sim.particles;
        let (i, j) = (p.find(1).unwrap(), p.find(2).unwrap());
        let delta = ra + rb - (p.pos[i] - p.pos[j]).norm();
        if rec.record(sim.time, dt, delta, p.force[i].norm()) {
            done = true;
            break;
        }
    }
    assert!(done, "contact did not end within {max_steps} steps");
    let mut o = rec.finish(estar, rstar);
    let p = &sim.particles;
    let (i, j) = (p.find(1).unwrap(), p.find(2).unwrap());
    o.v = p.vel[i];
    o.w = p.omega[i];
    o.v2 = p.vel[j];
    o.w2 = p.omega[j];
    o
}

/// The "rigid, huge-mass" partner used for the pp variants of the wall tests: E = ∞, radius
/// `scale` × r, density 1000 ρ, at rest.
fn rigid_partner(of: &Sphere, scale: f64) -> Sphere {
    Sphere {
        mat: rigid(1000.0 * of.mat.density),
        r: scale * of.r,
        v: Vec3::zeros(),
        w: Vec3::zeros(),
    }
}

/// Both code paths for a wall test: `(label, outcome)` for the plane wall and for the rigid
/// partner sphere of radius `scale` × r, with the effective radius and mass each one actually
/// has. The partner must be large enough that the sphere's slide over it (V_t t_c) turns the
/// normal by much less than V_n/V_t × 1e-4.
fn both_paths(s: &Sphere, law: HertzMindlinConfig, dt_frac: f64, scale: f64) -> Vec<(&'static str, Outcome, f64, f64)> {
    let m = sphere_mass(&s.mat, s.r);
    let partner = rigid_partner(s, scale);
    let mp = sphere_mass(&partner.mat, partner.r);
    let wall = sphere_wall(s, law.clone(), dt_frac);
    let pp = sphere_sphere(s, &partner, law, dt_frac);
    vec![
        ("wall", wall, s.r, m),
        ("pp", pp, s.r * partner.r / (s.r + partner.r), m * mp / (m + mp)),
    ]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Collects failed checks, so that one run reports every failing case; `finish` panics.
#[derive(Default)]
struct Checks(Vec<String>);

impl Checks {
    /// Records a failure unless `ok`.
    fn check(&mut self, ok: bool, msg: impl FnOnce() -> String) {
        if !ok {
            let m = msg();
            eprintln!("FAILED: {m}");
            self.0.push(m);
        }
    }
    /// Checks `|got − want| ≤ tol·|want|`.
    fn rel(&mut self, what: &str, got: f64, want: f64, tol: f64) {
        let e = rel(got, want);
        self.check(e <= tol, || {
            format!("{what}: got {got:.6e}, want {want:.6e} (rel. error {e:.3e} > {tol:e})")
        });
    }
    /// Panics listing every failure.
    fn finish(self) {
        assert!(self.0.is_empty(), "{} check(s) failed:\n{}", self.0.len(), self.0.join("\n"));
    }
}

/// Closed-form elastic Hertz expectations (δ_max, F_max, t_c) of §1.2.
fn hertz_closed(mstar: f64, rstar: f64, estar: f64, v: f64) -> (f64, f64, f64) {
    let d = hertz_max_overlap(mstar, rstar, estar, v);
    (d, 4.0 / 3.0 * estar * rstar.sqrt() * d.powf(1.5), 2.943275 * d / v)
}

// ---------------------------------------------------------------------------------------------
// Test 1: elastic normal impact of two identical spheres (pp)

#[test]
fn test1_elastic_sphere_sphere() {
    let mut c = Checks::default();
    // (material, E*, δ_max, F_max, t_c) from the Test 1 table.
    let cases = [
        (glass(), 2.500e10, 274.1e-6, 10.697e3, 40.34e-6),
        (limestone(), 1.0667e10, 368.3e-6, 7.108e3, 54.20e-6),
    ];
    let r = 0.010;
    for (mat, estar_tab, d_tab, f_tab, tc_tab) in cases {
        let a = Sphere {
            mat: mat.clone(),
            r,
            v: Vec3::new(0.0, 0.0, -10.0),
            w: Vec3::zeros(),
        };
        let b = Sphere {
            mat: mat.clone(),
            r,
            v: Vec3::new(0.0, 0.0, 10.0),
            w: Vec3::zeros(),
        };
        let m = sphere_mass(&mat, r);
        let estar = effective_youngs(&mat, &mat);
        c.rel("E*", estar, estar_tab, 1e-3);
        let (d_cf, f_cf, tc_cf) = hertz_closed(m / 2.0, r / 2.0, estar, 20.0);
        // the table agrees with the closed form
        c.rel("table δ_max vs closed form", d_cf, d_tab, 1e-3);
        c.rel("table F_max vs closed form", f_cf, f_tab, 1e-3);
        c.rel("table t_c vs closed form", tc_cf, tc_tab, 1e-3);
        for dt_frac in [1.0 / 100.0, 1.0 / 200.0] {
            let o = sphere_sphere(&a, &b, hm(1.0, 0.0), dt_frac);
            eprintln!(
                "Test 1 {} dt=t_c/{:.0}: F_max {:.2} N (table {f_tab}), δ_max {:.4} µm (table {:.1}), t_c {:.4} µs (table {:.2}), \
                 rebound {:.6} m/s, F(δ) dev {:.2e}",
                mat.name,
                1.0 / dt_frac,
                o.f_max,
                o.delta_max * 1e6,
                d_tab * 1e6,
                o.t_contact * 1e6,
                tc_tab * 1e6,
                o.v.z,
                o.hertz_dev
            );
            c.rel("Test 1 F_max", o.f_max, f_tab, 0.01);
            c.rel("Test 1 δ_max", o.delta_max, d_tab, 0.01);
            c.rel("Test 1 t_c", o.t_contact, tc_tab, 0.01);
            // F(δ) is the Hertz law at every step (0.5 % asked; it is exact to rounding).
            c.check(o.hertz_dev < 1e-9, || {
                format!("Test 1 F(δ) deviates from Hertz by {:.3e}", o.hertz_dev)
            });
            // rebound speed = incident speed within 0.1 %, symmetric partner
            c.rel("Test 1 rebound speed", o.v.z, 10.0, 1e-3);
            c.rel("Test 1 partner rebound", -o.v2.z, 10.0, 1e-3);
        }
    }
    c.finish();
}

// ---------------------------------------------------------------------------------------------
// Test 2: elastic normal impact of a sphere with a rigid plane (wall and rigid-partner pp)

#[test]
fn test2_elastic_sphere_rigid_plane() {
    let mut c = Checks::default();
    // (material, E*, δ_max, F_max, t_c) from the Test 2 table.
    let cases = [
        (al_alloy_t2(), 7.692e10, 49.72e-6, 11.370e3, 731.7e-6),
        (mg_alloy(), 4.558e10, 52.12e-6, 7.233e3, 767.1e-6),
    ];
    let (r, v) = (0.10, 0.2);
    for (mat, estar_tab, d_tab, f_tab, tc_tab) in cases {
        let estar = effective_youngs(&mat, &rigid(1.0));
        c.rel("E* (rigid wall)", estar, estar_tab, 1e-3);
        let s = Sphere {
            mat: mat.clone(),
            r,
            v: Vec3::new(0.0, 0.0, -v),
            w: Vec3::zeros(),
        };
        for (path, o, rstar, mstar) in both_paths(&s, hm(1.0, 0.0), 1.0 / 200.0, 1000.0) {
            let (d_cf, f_cf, tc_cf) = hertz_closed(mstar, rstar, estar, v);
            eprintln!(
                "Test 2 {} {path}: F_max {:.2} N (table {f_tab}, closed {f_cf:.2}), δ_max {:.4} µm (table {:.2}), \
                 t_c {:.3} µs (table {:.1}), rebound {:.6} m/s",
                mat.name,
                o.f_max,
                o.delta_max * 1e6,
                d_tab * 1e6,
                o.t_contact * 1e6,
                tc_tab * 1e6,
                o.v.z
            );
            for (what, got, cf, tab) in [
                ("F_max", o.f_max, f_cf, f_tab),
                ("δ_max", o.delta_max, d_cf, d_tab),
                ("t_c", o.t_contact, tc_cf, tc_tab),
            ] {
                c.rel(&format!("Test 2 {} {path} {what} (closed form)", mat.name), got, cf, 0.01);
                c.rel(&format!("Test 2 {} {path} {what} (table)", mat.name), got, tab, 0.01);
            }
            c.check(o.hertz_dev < 1e-9, || {
                format!("Test 2 F(δ) deviates from Hertz by {:.3e}", o.hertz_dev)
            });
            c.rel("Test 2 rebound speed", o.v.z, v, 1e-3);
        }
    }
    c.finish();
}

// ---------------------------------------------------------------------------------------------
// Test 3: normal impact with different coefficients of restitution

#[test]
fn test3_restitution() {
    let mut c = Checks::default();
    // (material, elastic δ_max, F_max, t_c) from the Test 3 "elastic context".
    let cases = [(al_oxide(), 8.09e-6, 615.0, 6.11e-6), (cast_iron(), 17.19e-6, 507.0, 12.97e-6)];
    let (r, v) = (2.5e-3, 3.9);
    for (mat, d_tab, f_tab, tc_tab) in cases {
        let s = Sphere {
            mat: mat.clone(),
            r,
            v: Vec3::new(0.0, 0.0, -v),
            w: Vec3::zeros(),
        };
        for e_in in [0.2, 0.4, 0.6, 0.8, 1.0] {
            for (path, o, _, _) in both_paths(&s, hm(e_in, 0.0), 1.0 / 200.0, 1000.0) {
                let e_out = o.v.z / v;
                eprintln!("Test 3 {} {path}: e_in {e_in} e_out {e_out:.6}", mat.name);
                c.check((e_out - e_in).abs() <= 0.005, || {
                    format!("Test 3 {} {path}: e_in {e_in}, e_out {e_out}", mat.name)
                });
                if e_in == 1.0 {
                    // elastic context (values given to 3-4 digits)
                    c.rel("Test 3 elastic F_max", o.f_max, f_tab, 0.01);
                    c.rel("Test 3 elastic δ_max", o.delta_max, d_tab, 0.01);
                    c.rel("Test 3 elastic t_c", o.t_contact, tc_tab, 0.01);
                }
            }
        }
    }
    c.finish();
}

// ---------------------------------------------------------------------------------------------
// Oblique impacts: the rigid-body gross-sliding closed forms (§1.2)

/// Rebound quantities of an oblique impact in the +x/−z geometry: centre tangential velocity
/// v_x, normal rebound v_z, spin ω_y and contact-point slip V_c = v_x − R ω_y.
struct Rebound {
    vt: f64,
    vn: f64,
    wy: f64,
    vc: f64,
}

fn rebound(o: &Outcome, r: f64) -> Rebound {
    Rebound {
        vt: o.v.x,
        vn: o.v.z,
        wy: o.w.y,
        vc: o.v.x - r * o.w.y,
    }
}

// ---------------------------------------------------------------------------------------------
// Test 4: oblique impact on a rigid plane, constant speed, varying incidence angle

#[test]
fn test4_oblique_constant_speed_sliding_branch() {
    let mut c = Checks::default();
    // θ ≥ 35° table of Test 4 (e_t, |ω'| rad/s, rebound angle °), the same for both materials.
    let table: [(f64, f64, f64, f64); 11] = [
        (35.0, 0.7398, 581.9, 3.66),
        (40.0, 0.7829, 544.2, 11.62),
        (45.0, 0.8178, 502.3, 20.30),
        (50.0, 0.8471, 456.7, 29.49),
        (55.0, 0.8725, 407.5, 38.89),
        (60.0, 0.8948, 355.2, 48.16),
        (65.0, 0.9151, 300.2, 56.96),
        (70.0, 0.9337, 243.0, 65.09),
        (75.0, 0.9512, 183.9, 72.43),
        (80.0, 0.9679, 123.4, 78.98),
        (85.0, 0.9841, 61.9, 84.81),
    ];
    let (r, speed, mu, e): (f64, f64, f64, f64) = (2.5e-3, 3.9, 0.092, 0.98);
    // gross sliding from tan θ* = 3.5 μ (1+e)
    let theta_star = (3.5 * mu * (1.0 + e)).atan().to_degrees();
    assert!((theta_star - 32.52).abs() < 0.01, "θ* = {theta_star}");
    for mat in [al_oxide(), al_alloy()] {
        for &(theta, et_tab, w_tab, ang_tab) in &table {
            let th = theta.to_radians();
            let (vt0, vn0) = (speed * th.sin(), speed * th.cos());
            // closed form (and check it against the table)
            let dv = mu * (1.0 + e) * vn0;
            let et_cf = (vt0 - dv) / vt0;
            let w_cf = 2.5 * dv / r;
            let ang_cf = ((vt0 - 3.5 * dv) / (e * vn0)).atan().to_degrees();
            c.check(
                (et_cf - et_tab).abs() < 1e-4 && rel(w_cf, w_tab) < 5e-4 && (ang_cf - ang_tab).abs() < 0.01,
                || format!("Test 4 closed form vs table at θ={theta}"),
            );
            let s = Sphere {
                mat: mat.clone(),
                r,
                v: Vec3::new(vt0, 0.0, -vn0),
                w: Vec3::zeros(),
            };
            for (path, o, _, _) in both_paths(&s, hm(e, mu), 1.0 / 200.0, 1000.0) {
                let rb = rebound(&o, r);
                let et = rb.vt / vt0;
                let w = rb.wy.abs();
                let ang = (rb.vc / rb.vn).atan().to_degrees();
                eprintln!(
                    "Test 4 {} {path} θ={theta}: e_t {et:.5} (table {et_tab}), |ω'| {w:.2} (table {w_tab}), angle {ang:.3}° (table {ang_tab})",
                    mat.name
                );
                let tag = format!("Test 4 {} {path} θ={theta}", mat.name);
                c.rel(&format!("{tag} e_t"), et, et_cf, 0.01);
                c.rel(&format!("{tag} ω'"), w, w_cf, 0.01);
                c.check((ang - ang_cf).abs() <= 0.5, || format!("{tag} rebound angle {ang}° vs {ang_cf}°"));
                // spin opposes slip: ω_y > 0 reduces V_c = v_x − R ω_y
                c.check(rb.wy > 0.0, || format!("{tag}: spin sign"));
                c.rel(&format!("{tag} e_n"), rb.vn / vn0, e, 0.005);
            }
        }
    }
    c.finish();
}

// ---------------------------------------------------------------------------------------------
// Test 5: oblique impact, constant normal velocity, varying tangential velocity

#[test]
fn test5_oblique_constant_normal_velocity_sliding_branch() {
    let mut c = Checks::default();
    let (r, vn0, mu, e) = (1e-5, 5.0, 0.3, 1.0);
    for mat in [steel(), polyethylene()] {
        // Ψ1 = tan θ / μ ≥ 7 ⇔ θ ≥ 64.5°
        for theta in [65.0_f64, 70.0, 75.0, 80.0, 85.0] {
            let vt0 = vn0 * theta.to_radians().tan();
            let psi1 = vt0 / (mu * vn0);
            assert!(psi1 >= 7.0, "Ψ1 = {psi1} is not in the sliding branch");
            let psi2_cf = (psi1 - 3.5 * (1.0 + e)) / e;
            let omega_cf = -2.5 * (1.0 + e);
            let s = Sphere {
                mat: mat.clone(),
                r,
                v: Vec3::new(vt0, 0.0, -vn0),
                w: Vec3::zeros(),
            };
            for (path, o, _, _) in both_paths(&s, hm(e, mu), 1.0 / 200.0, 1e6) {
                let rb = rebound(&o, r);
                let psi2 = rb.vc / (mu * rb.vn);
                // Ω = R ω'·(t̂ × n̂)/(μ V_n): positive for a spin that adds to the slip; t̂ × n̂ = −ŷ.
                let omega = -r * rb.wy / (mu * vn0);
                eprintln!(
                    "Test 5 {} {path} Ψ1={psi1:.4}: Ψ2 {psi2:.5} (closed {psi2_cf:.5}), Ω {omega:.5} (closed −5)",
                    mat.name
                );
                let tag = format!("Test 5 {} {path} Ψ1={psi1:.3}", mat.name);
                // 1 %, relative to the value and never tighter than 1 % of the sliding term 3.5(1+e)/e
                let tol = 0.01 * psi2_cf.abs().max(3.5 * (1.0 + e) / e);
                c.check((psi2 - psi2_cf).abs() <= tol, || {
                    format!("{tag}: Ψ2 {psi2} vs {psi2_cf} (tol {tol})")
                });
                c.rel(&format!("{tag} Ω"), omega, omega_cf, 0.01);
                c.rel(&format!("{tag} e_n"), rb.vn / vn0, e, 0.005);
            }
        }
    }
    c.finish();
}

// ---------------------------------------------------------------------------------------------
// Tests 6 and 8: sphere spinning onto a plane / onto a rigid, huge sphere

/// Expected (β, tan_out) in the sliding branch x < 1 for the spin-only impact of Tests 6 and 8:
/// β = x − 1, tan_out = (tan_in − 3.5μ(1+e))/e.
fn spin_sliding_expect(tan_in: f64, mu: f64, e: f64) -> (f64, f64, f64) {
    let k = 3.5 * mu * (1.0 + e);
    let x = k / tan_in;
    (x, x - 1.0, (tan_in - k) / e)
}

/// Checks one spin-impact outcome against the sliding branch (1 %: relative to the value, and
/// never tighter than 1 % of the sliding term, x for β and 3.5μ(1+e)/e for tan_out).
#[allow(clippy::too_many_arguments)]
fn check_spin_sliding(c: &mut Checks, tag: &str, o: &Outcome, r: f64, vn0: f64, vst: f64, mu: f64, e: f64) {
    let rb = rebound(o, r);
    let (x, beta_cf, tan_cf) = spin_sliding_expect(vst / vn0, mu, e);
    let beta = -rb.vc / vst;
    let tan_out = rb.vc / rb.vn;
    eprintln!(
        "{tag} x={x:.4}: β {beta:.5} (closed {beta_cf:.5}), tan_out {tan_out:.5} (closed {tan_cf:.5}), e_n {:.5}",
        rb.vn / vn0
    );
    let tol_b = 0.01 * beta_cf.abs().max(x);
    c.check((beta - beta_cf).abs() <= tol_b, || {
        format!("{tag}: β {beta} vs {beta_cf} (tol {tol_b})")
    });
    let tol_t = 0.01 * tan_cf.abs().max(3.5 * mu * (1.0 + e) / e);
    c.check((tan_out - tan_cf).abs() <= tol_t, || {
        format!("{tag}: tan_out {tan_out} vs {tan_cf} (tol {tol_t})")
    });
    c.check((rb.vn / vn0 - e).abs() <= 0.005, || format!("{tag}: e_n {}", rb.vn / vn0));
}

#[test]
fn test6_spin_on_rigid_plane_sliding_branch() {
    let mut c = Checks::default();
    let (r, vn0, mu, e) = (0.1, 0.2, 0.4, 0.5);
    for mat in [al_alloy(), nylon()] {
        // x = 2.1 / tan θ < 1 ⇔ θ > 64.5°
        for theta in [65.0_f64, 70.0, 75.0, 80.0, 85.0] {
            let vst = vn0 * theta.to_radians().tan();
            // V_c = v_x − R ω_y = V_st with v_x = 0
            let s = Sphere {
                mat: mat.clone(),
                r,
                v: Vec3::new(0.0, 0.0, -vn0),
                w: Vec3::new(0.0, -vst / r, 0.0),
            };
            for (path, o, _, _) in both_paths(&s, hm(e, mu), 1.0 / 200.0, 1000.0) {
                check_spin_sliding(&mut c, &format!("Test 6 {} {path} θ={theta}", mat.name), &o, r, vn0, vst, mu, e);
            }
        }
    }
    c.finish();
}

#[test]
fn test8_spin_on_huge_sphere_sliding_branch() {
    let mut c = Checks::default();
    let (r1, r2, vn0, mu, e) = (0.1, 0.5, 0.2, 0.4, 0.5);
    for mat in [al_alloy(), nylon()] {
        // Kratos `benchmark8DEM.mdpa`: sphere 2 has 1000 × density and 1000 × E.
        let mut big = mat.clone();
        big.name = format!("{}_x1000", mat.name);
        big.density *= 1000.0;
        big.youngs_modulus *= 1000.0;
        for theta in [65.0_f64, 70.0, 75.0, 80.0, 85.0] {
            let vst = vn0 * theta.to_radians().tan();
            let s = Sphere {
                mat: mat.clone(),
                r: r1,
                v: Vec3::new(0.0, 0.0, -vn0),
                w: Vec3::new(0.0, -vst / r1, 0.0),
            };
            let b = Sphere {
                mat: big.clone(),
                r: r2,
                v: Vec3::zeros(),
                w: Vec3::zeros(),
            };
            let o = sphere_sphere(&s, &b, hm(e, mu), 1.0 / 200.0);
            check_spin_sliding(&mut c, &format!("Test 8 {} θ={theta}", mat.name), &o, r1, vn0, vst, mu, e);
            // the partner barely moves (mass ratio 1.25e5)
            c.check(o.v2.norm() < 1e-4 * vn0, || format!("Test 8 partner velocity {:?}", o.v2));
        }
    }
    c.finish();
}

// ---------------------------------------------------------------------------------------------
// Test 7: two identical spheres with equal and opposite spins (pp)

#[test]
fn test7_opposite_spins_symmetry() {
    let mut c = Checks::default();
    let (r, v, mu, e) = (0.1, 0.2, 0.4, 0.5);
    // elastic context: (material, F_max, t_c)
    for (mat, f_tab, tc_tab) in [(al_alloy(), 11.47e3, 726e-6), (copper(), 29.28e3, 937e-6)] {
        for theta in [5.0_f64, 25.0, 45.0, 65.0, 85.0] {
            let w0 = (v / r) * theta.to_radians().tan();
            // sphere 1 (top) +ω about y, sphere 2 (bottom) −ω: contact-point velocities
            // −R ω_y x̂ on both, so no relative slip.
            let a = Sphere {
                mat: mat.clone(),
                r,
                v: Vec3::new(0.0, 0.0, -v),
                w: Vec3::new(0.0, w0, 0.0),
            };
            let b = Sphere {
                mat: mat.clone(),
                r,
                v: Vec3::new(0.0, 0.0, v),
                w: Vec3::new(0.0, -w0, 0.0),
            };
            let o = sphere_sphere(&a, &b, hm(e, mu), 1.0 / 200.0);
            eprintln!(
                "Test 7 {} θ={theta}: v_t' {:.3e} {:.3e}, ω'/ω0 − 1 {:.3e} {:.3e}, v_n' {:.6} {:.6}",
                mat.name,
                o.v.x,
                o.v2.x,
                o.w.y / w0 - 1.0,
                -o.w2.y / w0 - 1.0,
                o.v.z,
                o.v2.z
            );
            let tag = format!("Test 7 {} θ={theta}", mat.name);
            for vt in [o.v.x, o.v.y, o.v2.x, o.v2.y] {
                c.check(vt.abs() < 1e-10, || format!("{tag}: tangential velocity {vt}"));
            }
            c.check((o.w.y / w0 - 1.0).abs() < 1e-9, || format!("{tag}: ω'/ω0 = {}", o.w.y / w0));
            c.check((-o.w2.y / w0 - 1.0).abs() < 1e-9, || {
                format!("{tag}: partner ω'/ω0 = {}", -o.w2.y / w0)
            });
            // normal rebound e × 0.2 m/s per sphere
            c.check((o.v.z / v - e).abs() <= 0.005, || format!("{tag}: rebound {}", o.v.z));
            c.check((-o.v2.z / v - e).abs() <= 0.005, || format!("{tag}: partner rebound {}", o.v2.z));
        }
        // elastic context (e = 1, frictionless)
        let a = Sphere {
            mat: mat.clone(),
            r,
            v: Vec3::new(0.0, 0.0, -v),
            w: Vec3::zeros(),
        };
        let b = Sphere {
            mat: mat.clone(),
            r,
            v: Vec3::new(0.0, 0.0, v),
            w: Vec3::zeros(),
        };
        let o = sphere_sphere(&a, &b, hm(1.0, 0.0), 1.0 / 200.0);
        eprintln!(
            "Test 7 {} elastic: F_max {:.1} N (table {f_tab}), t_c {:.2} µs (table {:.0})",
            mat.name,
            o.f_max,
            o.t_contact * 1e6,
            tc_tab * 1e6
        );
        c.rel("Test 7 elastic F_max", o.f_max, f_tab, 0.01);
        c.rel("Test 7 elastic t_c", o.t_contact, tc_tab, 0.01);
    }
    c.finish();
}
