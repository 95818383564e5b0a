//! Bonded "concrete" specimens (bond-model.md §5), at small size:
//!
//! 1. uniaxial compression of a prism of bonded spheres (jittered FCC packing, ~1700 spheres)
//!    between two plane platens moving at a quasi-static speed past the peak: stress-strain CSV,
//!    peak strength, Young's modulus (10-40 % chord), Poisson's ratio, broken bonds by mode;
//! 2. a Brazilian (splitting) test of a small disc: σ_t = 2 P_max/(π D t).
//!
//! `cargo run --release -p dem-bond --example concrete -- [out_dir]` (default `target/concrete`).
//! The full 20 000-sphere cylinder of §5.1 waits for the dense packing of dem-geometry.

use dem_bond::{lock, Bonds, LocalDamping, Strength, TimoshenkoBond, TimoshenkoBondConfig};
use dem_contact::HertzMindlinConfig;
use dem_core::wall::{Wall, WallLoad, WallPoint};
use dem_core::{Domain, Material, Simulation, SimulationBuilder, Vec3};
use std::io::Write;
use std::time::Instant;

const R0: f64 = 2e-3;
const RHO: f64 = 2500.0;

/// Jittered FCC sites (nearest-neighbour distance 2 R0) inside `keep`; sites of the first and
/// last layer along `flat` are not jittered, so that the faces under the platens are flat.
fn fcc(cells: [usize; 3], keep: &dyn Fn(&Vec3) -> bool, seed: u64, flat: usize) -> Vec<Vec3> {
    let a = 2.0 * std::f64::consts::SQRT_2 * R0;
    let basis = [
        Vec3::zeros(),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::new(0.5, 0.0, 0.5),
        Vec3::new(0.0, 0.5, 0.5),
    ];
    let mut out = Vec::new();
    let mut k = 0u64;
    for i in 0..cells[0] {
        for j in 0..cells[1] {
            for l in 0..cells[2] {
                for b in &basis {
                    let x = (Vec3::new(i as f64, j as f64, l as f64) + b) * a;
                    let mut g = dem_bond::strength::SplitMix64::for_bond(seed, k, k, 9);
                    k += 1;
                    let jit = Vec3::new(g.uniform() - 0.5, g.uniform() - 0.5, g.uniform() - 0.5) * (0.1 * R0);
                    let top = (cells[flat] as f64 - 1.0) * a;
                    let x = if x[flat] < 0.25 * a || x[flat] > top - 0.25 * a {
                        x
                    } else {
                        x + jit
                    };
                    if keep(&x) {
                        out.push(x);
                    }
                }
            }
        }
    }
    out
}

/// A plane platen whose speed ramps up linearly over `ramp` seconds (no shock at the start).
struct Platen {
    point: Vec3,
    normal: Vec3,
    velocity: Vec3,
    ramp: f64,
    material: u16,
    v_now: Vec3,
}

impl Wall for Platen {
    fn type_name(&self) -> &str {
        "platen"
    }
    fn material(&self) -> u16 {
        self.material
    }
    fn query(&self, x: &Vec3) -> WallPoint {
        WallPoint {
            distance: (x - self.point).dot(&self.normal),
            normal: self.normal,
            velocity: self.v_now,
        }
    }
    fn reference_point(&self) -> Vec3 {
        self.point
    }
    fn advance(&mut self, time: f64, dt: f64, _load: &WallLoad) -> f64 {
        self.v_now = self.velocity * ((time + 0.5 * dt) / self.ramp).min(1.0);
        self.point += self.v_now * dt;
        self.v_now.norm() * dt
    }
    fn state(&self) -> Vec<f64> {
        self.point.iter().copied().collect()
    }
    fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        self.point = Vec3::new(s[0], s[1], s[2]);
        Ok(())
    }
    fn mesh(&self, _lo: &Vec3, _hi: &Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (Vec::new(), Vec::new())
    }
}

/// Platen displacement (each) after `time` s with the ramp `ramp` s at full speed `v`.
fn platen_travel(v: f64, ramp: f64, time: f64) -> f64 {
    if time < ramp {
        0.5 * v * time * time / ramp
    } else {
        v * (time - 0.5 * ramp)
    }
}

const RAMP: f64 = 2e-4;

fn bond_config() -> TimoshenkoBondConfig {
    let mut c = TimoshenkoBondConfig::new(35e9, 0.2, 0.6);
    c.contact_radius_multiplier = Some(1.1);
    c.materials = vec!["concrete".into()];
    c.damping = 0.05;
    c.tensile_strength = Strength::Normal { mean: 50e6, cov: 0.3 };
    c.shear_strength = Strength::Normal { mean: 100e6, cov: 0.3 };
    c.compressive_strength = Strength::Unbreakable;
    c.seed = 2014;
    c
}

/// Specimen builder: particles at `sites`, two platens with normals ±`axis` at the extremes,
/// moving towards each other at `speed`/2 each.
fn specimen(sites: &[Vec3], axis: usize, speed: f64, platen_friction: f64) -> anyhow::Result<(Simulation, Bonds<TimoshenkoBond>, f64)> {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for x in sites {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let pad = Vec3::repeat(0.01);
    let mut b = SimulationBuilder::new(Domain::new(lo - pad, hi + pad, [false; 3]));
    let c = b.material(Material::new("concrete", RHO, 40e9, 0.25)); // G = 16 GPa, ν = 0.25
    let steel = b.material(Material::new("steel", 7800.0, 200e9, 0.3));
    let r = 0.98 * R0;
    for (k, x) in sites.iter().enumerate() {
        b.particles_mut().push_sphere(k as u64, *x, r, RHO, c);
    }
    b.interaction(
        "concrete",
        "concrete",
        Box::new(HertzMindlinConfig {
            restitution: 0.5,
            friction: 1.0,
            rolling: Default::default(),
        }),
    );
    b.interaction(
        "concrete",
        "steel",
        Box::new(HertzMindlinConfig {
            restitution: 0.5,
            friction: platen_friction,
            rolling: Default::default(),
        }),
    );
    let mut n = Vec3::zeros();
    n[axis] = 1.0;
    let mut p0 = Vec3::zeros();
    p0[axis] = lo[axis] - r;
    let mut p1 = Vec3::zeros();
    p1[axis] = hi[axis] + r;
    b.wall(Box::new(Platen {
        point: p0,
        normal: n,
        velocity: n * (speed / 2.0),
        ramp: RAMP,
        material: steel,
        v_now: Vec3::zeros(),
    }));
    b.wall(Box::new(Platen {
        point: p1,
        normal: -n,
        velocity: -n * (speed / 2.0),
        ramp: RAMP,
        material: steel,
        v_now: Vec3::zeros(),
    }));
    let bonds = bond_config().attach_to(&mut b)?;
    b.hook(Box::new(LocalDamping::new(0.1)?));
    let limit = lock(&bonds).time_step_limit(b.particles_mut());
    b.dt(0.4 * limit);
    let sim = b.build()?;
    Ok((sim, bonds, p1[axis] - p0[axis]))
}

fn mean_of(sim: &Simulation, ids: &[u64], axis: usize, index: &[(u64, u32)]) -> f64 {
    ids.iter()
        .map(|id| {
            let k = index[index.binary_search_by_key(id, |x| x.0).unwrap_or(0)].1 as usize;
            sim.particles.pos[k][axis]
        })
        .sum::<f64>()
        / ids.len() as f64
}

fn compression(out: &std::path::Path) -> anyhow::Result<()> {
    let a = 2.0 * std::f64::consts::SQRT_2 * R0;
    let cells = [6usize, 6, 12];
    let (w, h) = (cells[0] as f64 * a - 0.5 * a, cells[2] as f64 * a - 0.5 * a);
    let sites = fcc(cells, &|x| x.x < w && x.y < w && x.z < h, 1, 2);
    let speed = 0.1; // m/s, both platens together
    let (mut sim, bonds, h0) = specimen(&sites, 2, speed, 0.0)?;
    let n = sim.particles.len();
    let nb = lock(&bonds).len();
    println!(
        "compression: {n} spheres, {nb} bonds, Z = {:.2}, h0 = {:.1} mm, section {:.1} × {:.1} mm, dt = {:.3e} s",
        2.0 * nb as f64 / n as f64,
        h0 * 1e3,
        (w + 2.0 * R0) * 1e3,
        (w + 2.0 * R0) * 1e3,
        sim.dt
    );
    // gauges: interior layers at 1/4 and 3/4 height; lateral: outer x-faces in the middle third
    let p = &sim.particles;
    let (zmin, zmax) = (
        p.pos.iter().map(|x| x.z).fold(f64::INFINITY, f64::min),
        p.pos.iter().map(|x| x.z).fold(f64::NEG_INFINITY, f64::max),
    );
    let (xmin, xmax) = (
        p.pos.iter().map(|x| x.x).fold(f64::INFINITY, f64::min),
        p.pos.iter().map(|x| x.x).fold(f64::NEG_INFINITY, f64::max),
    );
    let pick = |f: &dyn Fn(&Vec3) -> bool| -> Vec<u64> { (0..n).filter(|&k| f(&p.pos[k])).map(|k| p.id[k]).collect() };
    let zq1 = zmin + 0.25 * (zmax - zmin);
    let zq3 = zmin + 0.75 * (zmax - zmin);
    let g_lo = pick(&|x| (x.z - zq1).abs() < R0);
    let g_hi = pick(&|x| (x.z - zq3).abs() < R0);
    let mid = |x: &Vec3| x.z > zmin + (zmax - zmin) / 3.0 && x.z < zmin + 2.0 * (zmax - zmin) / 3.0;
    let s_lo = pick(&|x| x.x < xmin + R0 && mid(x));
    let s_hi = pick(&|x| x.x > xmax - R0 && mid(x));
    let area = (w + 2.0 * R0).powi(2);
    let index = sim.particles.index_by_id();
    let gz0 = mean_of(&sim, &g_hi, 2, &index) - mean_of(&sim, &g_lo, 2, &index);
    let gx0 = mean_of(&sim, &s_hi, 0, &index) - mean_of(&sim, &s_lo, 0, &index);
    let mut csv = std::fs::File::create(out.join("compression.csv"))?;
    writeln!(csv, "time_s,platen_strain,gauge_strain,lateral_strain,stress_top_pa,stress_bottom_pa,stress_pa,broken_tensile,broken_compressive,broken_shear")?;
    let t0 = Instant::now();
    let every = 200u64;
    let mut rows: Vec<(f64, f64, f64, f64)> = Vec::new(); // platen strain, gauge strain, lateral strain, stress
    let mut peak = (0.0f64, 0usize);
    let max_steps = (0.01 * h0 / speed / sim.dt) as u64; // at most 1 % strain
    let mut step = 0u64;
    while step < max_steps {
        sim.run(every)?;
        step += every;
        let index = sim.particles.index_by_id();
        let eps = 2.0 * platen_travel(speed / 2.0, RAMP, sim.time) / h0;
        let eg = 1.0 - (mean_of(&sim, &g_hi, 2, &index) - mean_of(&sim, &g_lo, 2, &index)) / gz0;
        let el = (mean_of(&sim, &s_hi, 0, &index) - mean_of(&sim, &s_lo, 0, &index)) / gx0 - 1.0;
        let (st, sb) = (sim.wall_loads[1].force.z.abs() / area, sim.wall_loads[0].force.z.abs() / area);
        let s = 0.5 * (st + sb);
        let m = lock(&bonds).broken_by_mode();
        writeln!(
            csv,
            "{:.6e},{eps:.6e},{eg:.6e},{el:.6e},{st:.6e},{sb:.6e},{s:.6e},{},{},{}",
            sim.time, m[0], m[1], m[2]
        )?;
        rows.push((eps, eg, el, s));
        if s > peak.0 {
            peak = (s, rows.len() - 1);
        }
        if peak.0 > 0.0 && rows.len() > peak.1 + 3 && s < 0.5 * peak.0 {
            break;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let (fc, ip) = peak;
    // 10-40 % chord on the pre-peak branch
    let pre = &rows[..=ip];
    let at = |frac: f64| pre.iter().position(|r| r.3 >= frac * fc).unwrap_or(0);
    let (i1, i4) = (at(0.1), at(0.4));
    let (r1, r4) = (pre[i1], pre[i4]);
    let e_platen = (r4.3 - r1.3) / (r4.0 - r1.0);
    let e_gauge = (r4.3 - r1.3) / (r4.1 - r1.1);
    let nu = -(r4.2 - r1.2) / (r4.1 - r1.1);
    let set = lock(&bonds);
    let broken_at_peak = {
        let eps_peak = pre[ip].0;
        let t_peak = (1..=sim.step_count)
            .map(|k| k as f64 * sim.dt)
            .find(|t| 2.0 * platen_travel(speed / 2.0, RAMP, *t) / h0 >= eps_peak)
            .unwrap_or(sim.time);
        set.events.iter().filter(|e| e.time <= t_peak).count()
    };
    let m = set.broken_by_mode();
    println!(
        "compression: peak {:.2} MPa at platen strain {:.3} ‰ (gauge {:.3} ‰); E (10-40 % chord) = {:.2} GPa from the gauge, {:.2} GPa from the platens; ν = {nu:.3}",
        fc / 1e6,
        pre[ip].0 * 1e3,
        pre[ip].1 * 1e3,
        e_gauge / 1e9,
        e_platen / 1e9
    );
    println!(
        "compression: broken bonds {} of {} ({:.1} % at peak); tensile {}, compressive {}, shear {}; {} steps in {wall:.1} s",
        set.n_broken(),
        set.len(),
        100.0 * broken_at_peak as f64 / set.len() as f64,
        m[0],
        m[1],
        m[2],
        sim.step_count
    );
    let mut f = std::fs::File::create(out.join("compression_breaks.csv"))?;
    writeln!(f, "time_s,id_a,id_b,mode,end,x,y,z,axis_x,axis_y,axis_z")?;
    for e in &set.events {
        writeln!(
            f,
            "{:.6e},{},{},{:?},{},{:.6e},{:.6e},{:.6e},{:.4},{:.4},{:.4}",
            e.time, e.ids.0, e.ids.1, e.mode, e.end, e.position.x, e.position.y, e.position.z, e.axis.x, e.axis.y, e.axis.z
        )?;
    }
    Ok(())
}

fn brazilian(out: &std::path::Path) -> anyhow::Result<()> {
    let a = 2.0 * std::f64::consts::SQRT_2 * R0;
    let d = 40e-3;
    let cells = [8usize, 8, 2];
    let c = Vec3::new(4.0 * a, 4.0 * a, 0.0);
    let sites = fcc(
        cells,
        &|x| ((x.x - c.x).powi(2) + (x.y - c.y).powi(2)).sqrt() < d / 2.0 - R0 && x.z < 1.75 * a,
        2,
        1,
    );
    let t = {
        let zs: Vec<f64> = sites.iter().map(|x| x.z).collect();
        zs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - zs.iter().cloned().fold(f64::INFINITY, f64::min) + 2.0 * R0
    };
    let speed = 0.05;
    let (mut sim, bonds, _) = specimen(&sites, 1, speed, 0.0)?;
    let n = sim.particles.len();
    println!(
        "brazilian: {n} spheres, {} bonds, D = {:.0} mm, t = {:.1} mm, dt = {:.3e} s",
        lock(&bonds).len(),
        d * 1e3,
        t * 1e3,
        sim.dt
    );
    let mut csv = std::fs::File::create(out.join("brazilian.csv"))?;
    writeln!(csv, "time_s,platen_displacement_m,load_n,broken")?;
    let t0 = Instant::now();
    let mut pmax = 0.0f64;
    let max_steps = (0.01 * d / speed / sim.dt) as u64;
    let mut step = 0;
    while step < max_steps {
        sim.run(500)?;
        step += 500;
        let load = 0.5 * (sim.wall_loads[0].force.y.abs() + sim.wall_loads[1].force.y.abs());
        writeln!(
            csv,
            "{:.6e},{:.6e},{load:.6e},{}",
            sim.time,
            2.0 * platen_travel(speed / 2.0, RAMP, sim.time),
            lock(&bonds).n_broken()
        )?;
        pmax = pmax.max(load);
        if pmax > 0.0 && load < 0.5 * pmax && lock(&bonds).n_broken() > 0 {
            break;
        }
    }
    let set = lock(&bonds);
    let central = set.events.iter().filter(|e| (e.position.x - c.x).abs() < d / 6.0).count();
    let sigma_t = 2.0 * pmax / (std::f64::consts::PI * d * t);
    println!(
        "brazilian: P_max = {:.1} N, σ_t = 2P/(πDt) = {:.2} MPa; broken {} ({} within D/6 of the loaded diameter); {} steps in {:.1} s",
        pmax,
        sigma_t / 1e6,
        set.n_broken(),
        central,
        sim.step_count,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn main() -> anyhow::Result<()> {
    dem_bond::link();
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "target/concrete".into()));
    std::fs::create_dir_all(&out)?;
    compression(&out)?;
    brazilian(&out)?;
    println!("CSV files in {}", out.display());
    Ok(())
}
