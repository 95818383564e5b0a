//! The concrete specimen tests as stage programs: a scenario file that `dem run` executes, with
//! its particle file. [`super::compression`] and [`super::brazilian`] write exactly this program
//! into the test's folder and run it with the scenario runner of `dem-io` (checkpoints,
//! `dem resume`, progress, the common VTU/PVD/CSV output); a user can read, change and run the
//! same files with `dem run`.
//!
//! | item | what the program says |
//! |---|---|
//! | particles | `specimen.csv` (`id,x,y,z,r`, m): the packed spheres, material `concrete`; ids ordered so that each gauge is an id range (below) |
//! | bonds | one `[[bond]]` table, `type = "timoshenko"`, created at t = 0 between the spheres within μ_c (r_a + r_b) ([`super::Params::bond_config`]) |
//! | platens | two plane walls `bottom` (normal +axis) and `top` (normal −axis), material `steel`, each closing at half the test speed after a linear ramp from rest (`velocity_table`) |
//! | damping, step | `local_damping` = α, `dt` = `dt_fraction` × the bonds' stability limit |
//! | stage `load` | until `peak_passed` on the top platen (the stress fell below `stop_fraction` × its peak, once the peak exceeded `min_stress`), at most `max_strain` of platen travel |
//! | output | `series.csv` every `sample_every` steps with the gauge columns; `events.csv` (every bond break) |
//!
//! # Gauges (compression only)
//!
//! As a laboratory's strain gauges, away from the platens: two layers of spheres at 1/4 and
//! 3/4 of the height (centres within r_max of the level), the mean axial position of each is
//! a series column (`gauge_lo`, `gauge_hi`; axial gauge strain = 1 − Δz/Δz₀); and the spheres
//! of the middle third not in a layer, whose mean distance from their own centroid's axis is
//! the column `lateral` (lateral strain = its relative change, extension positive). Ids:
//! `[0, n_lo)` the low layer, `[n_lo, n_lo + n_hi)` the high layer, then the middle third,
//! then the rest.

use super::{bounds, Params};
use dem_core::{Domain, Material, Particles, SimulationBuilder, Vec3};
use std::f64::consts::PI;
use std::fmt::Write as _;

/// Name of the particle file beside the program.
pub const PARTICLES_FILE: &str = "specimen.csv";

/// Which test a program runs.
#[derive(Clone, Copy, Debug)]
pub enum Test {
    /// Uniaxial compression along z of a cylinder on the z axis.
    Compression,
    /// Brazilian disc: a cylinder of diameter `d` and thickness `t` (m) on the z axis, loaded
    /// diametrically along x.
    Brazilian {
        /// Diameter (m).
        d: f64,
        /// Thickness (m).
        t: f64,
    },
}

/// Inclusive stable-id ranges of the gauges (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gauges {
    /// Low axial gauge layer (at 1/4 height).
    pub lo: [u64; 2],
    /// High axial gauge layer (at 3/4 height).
    pub hi: [u64; 2],
    /// The lateral gauge: the middle third, layers excluded.
    pub lateral: [u64; 2],
}

/// A generated program and what the readings need from it.
#[derive(Clone, Debug)]
pub struct Program {
    /// The scenario (TOML).
    pub scenario: String,
    /// The particle file (`id,x,y,z,r`).
    pub particles_csv: String,
    /// Number of particles.
    pub n: usize,
    /// Bonds at creation.
    pub n_bonds: usize,
    /// Bond coordination at creation.
    pub z: f64,
    /// Time step (s).
    pub dt: f64,
    /// Initial platen gap (m): the specimen's extent along the loading axis.
    pub gap0: f64,
    /// Lateral radius of the compression cylinder (m): half its mean extent in x and y.
    pub r0: f64,
    /// Loading axis (0 = x, 2 = z).
    pub axis: usize,
    /// Area the stress of the `peak_passed` stop is taken over (m²): π r0² in compression,
    /// D t in the Brazilian test (so that its "stress" is P/(D t)).
    pub area: f64,
    /// The gauges (compression only).
    pub gauges: Option<Gauges>,
    /// The bonds at creation: the stable ids of their two particles.
    pub bonds: Vec<[u64; 2]>,
    /// Mean (Pa) and coefficient of variation (−) of the drawn tensile strengths.
    pub tensile_drawn: (f64, f64),
    /// Mean (Pa) and coefficient of variation (−) of the drawn shear strengths.
    pub shear_drawn: (f64, f64),
}

/// Mean and coefficient of variation of `x` (zeros when empty).
fn mean_cov(x: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = x.clone().count() as f64;
    if n == 0.0 {
        return (0.0, 0.0);
    }
    let m = x.clone().sum::<f64>() / n;
    let v = x.map(|v| (v - m) * (v - m)).sum::<f64>() / n;
    (m, if m != 0.0 { v.sqrt() / m } else { 0.0 })
}

/// What the bonds of a specimen are: count, stability limit (s), coordination, the bonded
/// pairs (ids) and the drawn tensile and shear strength statistics.
struct BondStats {
    n: usize,
    limit: f64,
    z: f64,
    pairs: Vec<[u64; 2]>,
    tensile: (f64, f64),
    shear: (f64, f64),
}

/// A float as TOML reads it back exactly (shortest round-trip form).
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn vec3(v: Vec3) -> String {
    format!("[{}, {}, {}]", num(v.x), num(v.y), num(v.z))
}

/// Orders the particles for the gauges and renumbers them 0..n in that order.
fn order(p: &Particles, params: &Params, test: Test) -> (Vec<usize>, Option<Gauges>) {
    let n = p.len();
    if let Test::Brazilian { .. } = test {
        return ((0..n).collect(), None);
    }
    let (lo, hi) = bounds(p);
    let h0 = hi.z - lo.z;
    let r_max = params.distribution.max_radius() * 1.05;
    let (z1, z3) = (lo.z + 0.25 * h0, lo.z + 0.75 * h0);
    let class = |k: usize| -> u8 {
        let z = p.pos[k].z;
        if (z - z1).abs() < r_max {
            0
        } else if (z - z3).abs() < r_max {
            1
        } else if z > lo.z + h0 / 3.0 && z < lo.z + 2.0 * h0 / 3.0 {
            2
        } else {
            3
        }
    };
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by_key(|&k| (class(k), p.id[k]));
    let count = |c: u8| idx.iter().filter(|&&k| class(k) == c).count() as u64;
    let (a, b, c) = (count(0), count(1), count(2));
    let g = Gauges {
        lo: [0, a.saturating_sub(1)],
        hi: [a, a + b.saturating_sub(1)],
        lateral: [a + b, a + b + c.saturating_sub(1)],
    };
    (idx, (a > 0 && b > 0 && c > 0).then_some(g))
}

/// The renumbered particles: ids 0..n in `idx` order.
fn renumbered(p: &Particles, idx: &[usize], density: f64) -> Particles {
    let mut q = Particles::default();
    for (new_id, &k) in idx.iter().enumerate() {
        q.push_sphere(new_id as u64, p.pos[k], p.radius[k], density, 0);
    }
    q
}

/// Bonds, stability limit and coordination of the specimen: the `[[bond]]` of the program built
/// on the particles, as the scenario builds it.
fn bond_stats(p: &Particles, params: &Params, mu: f64) -> anyhow::Result<BondStats> {
    let (lo, hi) = bounds(p);
    let pad = Vec3::repeat(0.25 * (hi - lo).max());
    let mut b = SimulationBuilder::new(Domain::new(lo - pad, hi + pad, [false; 3]));
    b.material(Material::new(
        "concrete",
        params.density,
        params.youngs_modulus,
        params.poisson_ratio,
    ));
    b.set_particles(p.clone());
    let hook = params.bond_config(mu).hook(&mut b)?;
    let set = hook.bonds();
    Ok(BondStats {
        n: set.len(),
        limit: set.time_step_limit(b.particles_mut()),
        z: set.coordination(p.len()),
        pairs: set.id_a.iter().zip(&set.id_b).map(|(a, b)| [*a, *b]).collect(),
        tensile: mean_cov(set.strength.iter().map(|s| s[0])),
        shear: mean_cov(set.strength.iter().map(|s| s[2])),
    })
}

/// The program of `test` on the packed particles `p` (material 0 = concrete) with the
/// contact-radius multiplier `mu`.
pub fn program(p: &Particles, params: &Params, mu: f64, test: Test) -> anyhow::Result<Program> {
    let (idx, gauges) = order(p, params, test);
    let p = renumbered(p, &idx, params.density);
    let n = p.len();
    let (lo, hi) = bounds(&p);
    let axis = match test {
        Test::Compression => 2,
        Test::Brazilian { .. } => 0,
    };
    let gap0 = hi[axis] - lo[axis];
    let r0 = 0.25 * ((hi.x - lo.x) + (hi.y - lo.y));
    let area = match test {
        Test::Compression => PI * r0 * r0,
        Test::Brazilian { d, t } => d * t,
    };
    let stats = bond_stats(&p, params, mu)?;
    let (n_bonds, limit, z) = (stats.n, stats.limit, stats.z);
    let dt = params.dt_fraction * limit;
    // ramp the speed up over the time to 0.06 ‰ strain (2 % of the time to 3 ‰: no shock, §5.4)
    let ramp = 0.02 * 0.003 * gap0 / params.speed;
    let max_time = params.max_strain * gap0 / params.speed;
    // the peak counts above the stress the affine modulus gives at 0.1 ‰ strain (compression)
    // or 0.01 ‰ (P/(Dt) of the disc): far below a peak, far above the first contacts' noise
    let (e_aff, _) = params.affine_estimate(z, 0.63);
    let min_stress = params.peak_min_stress.unwrap_or(match test {
        Test::Compression => 1e-4 * e_aff,
        Test::Brazilian { .. } => 1e-5 * e_aff,
    });
    let pad = Vec3::repeat(0.25 * (hi - lo).max());
    let mut normal = Vec3::zeros();
    normal[axis] = 1.0;
    let (mut p_lo, mut p_hi) = (Vec3::zeros(), Vec3::zeros());
    p_lo[axis] = lo[axis];
    p_hi[axis] = hi[axis];

    let mut s = String::new();
    let w = &mut s;
    let (what, title) = match test {
        Test::Compression => (
            "uniaxial compression",
            "the bonded concrete cylinder in uniaxial compression".to_string(),
        ),
        Test::Brazilian { d, t } => (
            "Brazilian disc",
            format!("the bonded concrete disc (D = {} m, t = {} m), Brazilian test", num(d), num(t)),
        ),
    };
    writeln!(w, "# {title} (bond-model.md §5), as a stage program.")?;
    writeln!(
        w,
        "# Written by dem_lab::concrete; `dem run` on this file gives the bits of that test's run."
    )?;
    writeln!(
        w,
        "# SI units; every wall normal points towards the particles; stresses compressive-positive."
    )?;
    writeln!(w, "# {n} spheres, {n_bonds} bonds (Z = {z:.3}, contact-radius multiplier {mu:.5}).")?;
    writeln!(w)?;
    writeln!(
        w,
        "description = \"concrete: {what}, platens closing at {} m/s\"",
        num(params.speed)
    )?;
    writeln!(
        w,
        "dt = {}   # s: {} × the bonds' stability limit {} s",
        num(dt),
        num(params.dt_fraction),
        num(limit)
    )?;
    writeln!(w, "seed = {}", params.seed)?;
    if params.local_damping > 0.0 {
        writeln!(
            w,
            "local_damping = {}   # Cundall damping: quasi-static loading",
            num(params.local_damping)
        )?;
    }
    writeln!(w)?;
    writeln!(w, "[domain]\nlo = {}\nhi = {}\n", vec3(lo - pad), vec3(hi + pad))?;
    writeln!(
        w,
        "[[material]]\nname = \"concrete\"\ndensity = {}   # kg/m³\nyoungs_modulus = {}   # Pa\npoisson_ratio = {}\n",
        num(params.density),
        num(params.youngs_modulus),
        num(params.poisson_ratio)
    )?;
    writeln!(
        w,
        "[[material]]\nname = \"steel\"\ndensity = 7800.0\nyoungs_modulus = 200e9\npoisson_ratio = 0.3\n"
    )?;
    writeln!(
        w,
        "[[interaction]]   # touching spheres that are not bonded (and broken bonds)\nmaterials = [\"concrete\", \"concrete\"]\nlaw = {{ type = \"hertz_mindlin\", restitution = {}, friction = {} }}\n",
        num(params.restitution),
        num(params.friction)
    )?;
    writeln!(
        w,
        "[[interaction]]\nmaterials = [\"concrete\", \"steel\"]\nlaw = {{ type = \"hertz_mindlin\", restitution = {}, friction = {} }}\n",
        num(params.restitution),
        num(params.platen_friction)
    )?;
    let strip = match test {
        Test::Brazilian { .. } => params.bearing_strip,
        Test::Compression => None,
    };
    if let Some(s) = strip {
        writeln!(
            w,
            "[[material]]   # bearing strips (EN 12390-6 hardboard, ASTM C496 plywood)\nname = \"strip\"\ndensity = 1000.0\nyoungs_modulus = {}   # Pa\npoisson_ratio = 0.3\n",
            num(s.youngs_modulus)
        )?;
        writeln!(
            w,
            "[[interaction]]\nmaterials = [\"concrete\", \"strip\"]\nlaw = {{ type = \"hertz_mindlin\", restitution = {}, friction = {} }}\n",
            num(params.restitution),
            num(params.platen_friction)
        )?;
    }
    let mid = 0.5 * (lo + hi);
    for (name, point, nrm) in [("bottom", p_lo, normal), ("top", p_hi, -normal)] {
        let vel = nrm * (0.5 * params.speed);
        match strip {
            None => writeln!(
                w,
                "[[wall]]\nname = \"{name}\"\ntype = \"plane\"\nmaterial = \"steel\"\npoint = {}\nnormal = {}",
                vec3(point),
                vec3(nrm)
            )?,
            Some(s) => {
                // a strip of width `s.width` (along y) over the disc's thickness (along z)
                let centre = Vec3::new(point.x, mid.y, mid.z);
                let length = (hi.z - lo.z) + 2.0 * params.distribution.max_radius();
                writeln!(
                    w,
                    "[[wall]]   # bearing strip\nname = \"{name}\"\ntype = \"rectangle\"\nmaterial = \"strip\"\ncentre = {}\nnormal = {}\nu_axis = [0.0, 0.0, 1.0]\nsize = [{}, {}]   # m: along the disc's axis, across (the strip width)",
                    vec3(centre),
                    vec3(nrm),
                    num(length),
                    num(s.width)
                )?
            }
        }
        writeln!(
            w,
            "motion = {{ kind = \"velocity_table\", times = [0.0, {}], velocities = [[0.0, 0.0, 0.0], {}] }}   # m/s: ramp, then half the closing speed\n",
            num(ramp),
            vec3(vel)
        )?;
    }
    writeln!(w, "[[particles]]\nmaterial = \"concrete\"\nfile = \"{PARTICLES_FILE}\"   # id,x,y,z,r (m): the packed specimen\nmax_overlap = 0.05   # of the smaller radius: the packing's locked-in overlaps (pack_max_stress)\n")?;
    let c = params.bond_config(mu);
    let strength = |s: &dem_bond::Strength| -> anyhow::Result<String> {
        Ok(toml::Value::try_from(s)
            .map_err(|e| anyhow::anyhow!("strength as TOML: {e}"))?
            .to_string())
    };
    writeln!(
        w,
        "[[bond]]\ntype = \"timoshenko\"\nyoungs_modulus = {}   # Pa\npoisson_ratio = {}",
        num(c.youngs_modulus),
        num(c.poisson_ratio)
    )?;
    writeln!(
        w,
        "shear_coefficient = {}\nradius_multiplier = {}   # λ",
        num(c.shear_coefficient),
        num(c.radius_multiplier)
    )?;
    writeln!(
        w,
        "damping = {}\nshear_stress_factor = {}",
        num(c.damping),
        num(c.shear_stress_factor)
    )?;
    writeln!(
        w,
        "materials = [\"concrete\"]\ncontact_radius_multiplier = {}   # μ_c: {z:.3} bonds per particle",
        num(mu)
    )?;
    writeln!(w, "tensile_strength = {}   # Pa", strength(&c.tensile_strength)?)?;
    writeln!(w, "compressive_strength = {}", strength(&c.compressive_strength)?)?;
    writeln!(w, "shear_strength = {}", strength(&c.shear_strength)?)?;
    writeln!(w, "correlated_strengths = {}\nseed = {}\n", c.correlated_strengths, c.seed)?;

    writeln!(
        w,
        "[[stage]]\nname = \"load\"\ntime = {}   # s: max_strain of platen travel",
        num(max_time)
    )?;
    writeln!(
        w,
        "until = {{ peak_passed = {{ wall = \"top\", fraction = {}, min_stress = {}, area = {} }} }}   # Pa, m²\n",
        num(params.stop_fraction),
        num(min_stress),
        num(area)
    )?;
    writeln!(
        w,
        "[output]\ncsv_every = {}   # steps: the samples the readings are taken from",
        params.sample_every
    )?;
    if let Some(g) = gauges {
        writeln!(w, "series = [")?;
        writeln!(
            w,
            "    {{ name = \"gauge_lo\", quantity = \"group_z\", ids = [{}, {}] }},   # m",
            g.lo[0], g.lo[1]
        )?;
        writeln!(
            w,
            "    {{ name = \"gauge_hi\", quantity = \"group_z\", ids = [{}, {}] }},",
            g.hi[0], g.hi[1]
        )?;
        writeln!(
            w,
            "    {{ name = \"lateral\", quantity = \"group_radial\", ids = [{}, {}] }},",
            g.lateral[0], g.lateral[1]
        )?;
        writeln!(w, "]")?;
    }
    if params.vtu {
        writeln!(
            w,
            "vtu_interval = 1.0e6   # s: snapshots (particles and bonds) at the start and at the end"
        )?;
    }

    let mut csv = String::from("id,x,y,z,r\n");
    for k in 0..n {
        let x = p.pos[k];
        writeln!(csv, "{},{:e},{:e},{:e},{:e}", p.id[k], x.x, x.y, x.z, p.radius[k])?;
    }
    Ok(Program {
        scenario: s,
        particles_csv: csv,
        n,
        n_bonds,
        z,
        dt,
        gap0,
        r0,
        axis,
        area,
        gauges,
        bonds: stats.pairs,
        tensile_drawn: stats.tensile,
        shear_drawn: stats.shear,
    })
}
