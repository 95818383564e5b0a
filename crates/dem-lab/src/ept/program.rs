//! The powder-tester run of one (σc, seed) as a stage program: a scenario file that `dem run`
//! executes, with its particle file. `dem ept` writes and runs exactly this program for every
//! point of the sweep ([`super::point`]), and `dem ept --write-scenario DIR` writes it out for a
//! user to read, change and run with `dem run` (same bits as the sweep's run).
//!
//! The program states the test as a laboratory does — strain rates, target stresses, times —
//! and measures what the later stages need from the bed itself, so it stays right when the
//! particles change:
//!
//! | stage | what happens | ends |
//! |---|---|---|
//! | `fill` | the spheres (placed at random in the die, `fill_seedS.csv`) settle under gravity | E_kin < `settle_ke` · N m̄ g d̄, or the mean displacement over 500 steps < `settle_displacement` · r̄ (after the free-fall time), or `max_settle_time`; records `fill_height` (the bed height: mean top of the highest 5 %) |
//! | `consolidation` | the platen is lowered at rest to 0.05 d̄ above the highest particle, then descends at the consolidation strain rate · `fill_height` (`consolidation_strain_rate`, or per σc I* √(σc/ρ_p)/d̄ with `consolidation_inertial_number` = I*) | platen stress ≥ σc; a monitor gives the loading stiffness `loading_slope` (Pa/m, the tangent over the last `record_every` steps) |
//! | `hold`, `hold_end` | a PI servo holds σc, tuned to the loading stiffness (time constant 3000 steps, integral time 9000 steps), no faster than the consolidation speed | `hold_time` / 2 each; the second half's mean stress is `hold_mean` |
//! | `unloading` | the platen rises at the consolidation strain rate | platen stress ≤ 0; then the platen stops and is lifted one mean diameter clear of the sample (records `unloaded_height` before) |
//! | `die_removal` | the die slides down at `die_speed` until its rim is 1.5 d̄ below the pedestal, then is removed | its travel time |
//! | `relax` | the unconfined sample relaxes | `relax_time` |
//! | `unconfined` | the platen is lowered at rest to 0.05 d̄ above the sample (records `sample_height` h_u), then descends at `unconfined_strain_rate` · h_u | the first peak of the smoothed curve passed by `post_peak_strain` ([`super::peak`]), or `max_unconfined_strain` |
//!
//! With `test.pictures` the first seed's run also writes contact dumps: `unloading` at its start
//! (the consolidated state) and `unconfined` every [`DUMP_STRAIN`] of strain, which
//! [`super::bed_fields`] coarse-grains into the height profile and the shear-band slice; the
//! dumps record the pair forces, which changes no result.
//!
//! Readings recorded on the way (summary.json): `fill_height`, `fill_kinetic_energy`,
//! `loading_*`, `hold_*`, `consolidated_height`, `consolidated_stress`, `die_load` (the die's
//! radial load, N), `unloaded_height`, `sample_height`, `end_pull_off`. Units SI; stresses
//! compressive-positive. Walls: `pedestal` (a disc at z = 0, normal +z), `die` (the cylinder),
//! `platen` (a disc, normal −z).

use super::material::EptMaterial;
use super::tester::geometry;
use anyhow::Context;
use dem_core::Particles;
use dem_geometry::insertion::Rng;
use serde::Serialize;
use std::fmt::Write as _;

/// Steps between two settling checks of the fill.
pub const CHECK_STEPS: u64 = 500;

/// The generated program of one run: the scenario text and its particle file.
#[derive(Clone, Debug)]
pub struct Program {
    /// The scenario (TOML).
    pub scenario: String,
    /// Name of the particle file the scenario reads (beside it).
    pub particles_file: String,
    /// The particle file (`id,x,y,z,r`, m).
    pub particles_csv: String,
    /// Number of particles.
    pub count: usize,
    /// Total solid volume of the particles (m³).
    pub solid_volume: f64,
    /// Total particle mass (kg).
    pub mass: f64,
    /// Mean particle diameter (m).
    pub d_mean: f64,
    /// Die radius (m).
    pub die_radius: f64,
}

/// Axial strain between two contact dumps of the unconfined stage of a picture run (−).
pub const DUMP_STRAIN: f64 = 0.01;

/// Whether the run of `seed` writes the contact dumps the pictures are drawn from
/// ([`super::pictures`]): the first seed of the sweep, when `test.pictures` is on. Its
/// `unloading` stage dumps the consolidated state at its start, its `unconfined` stage every
/// [`DUMP_STRAIN`] of strain.
pub fn pictures_run(m: &EptMaterial, seed: u64) -> bool {
    m.test.pictures && m.test.seeds.first() == Some(&seed)
}

/// Steps between the unconfined dumps at strain rate `rate` (1/s) and time step `dt` (s).
pub fn dump_steps(rate: f64, dt: f64) -> u64 {
    (DUMP_STRAIN / (rate * dt)).round().max(1.0) as u64
}

/// Name of the particle file of `seed`.
pub fn particles_file(seed: u64) -> String {
    format!("fill_seed{seed}.csv")
}

/// A float as TOML writes it back exactly (shortest round-trip form; `inf` for infinity).
pub(crate) fn num(x: f64) -> String {
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    format!("{x:?}")
}

pub(crate) fn vec3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

/// A serialisable value as an inline TOML value.
pub(crate) fn inline<T: Serialize + ?Sized>(v: &T) -> anyhow::Result<String> {
    let val = toml::Value::try_from(v).context("law as TOML")?;
    Ok(val.to_string())
}

/// The particles of the loose fill of `seed`: radii drawn from the distribution, placed at
/// random without overlaps in a cylinder of the die's radius and the loose fill height.
fn fill_particles(m: &EptMaterial, seed: u64) -> anyhow::Result<Particles> {
    let mut rng = Rng::new(seed);
    let radii: Vec<f64> = (0..m.particles.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let g = geometry(m, &radii);
    let region = dem_geometry::Region::Cylinder {
        centre: [0.0, 0.0, 0.0],
        axis: [0.0, 0.0, 1.0],
        radius: g.radius,
        height: g.fill_height,
    };
    crate::rig::random_fill("ept", &region, &radii, m.particles.density, &mut rng, "test.fill_solid_fraction")
}

/// The program of the run (σc = `sigma_c` Pa, `seed`) of material `m`.
pub fn program(m: &EptMaterial, sigma_c: f64, seed: u64) -> anyhow::Result<Program> {
    let plan = super::plan::plan(m).map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let p = fill_particles(m, seed)?;
    let g = geometry(m, &p.radius);
    let t = &m.test;
    let dt = plan.dt;
    let r = g.radius;
    let d = g.d_mean;
    let rmax = p.radius.iter().copied().fold(0.0, f64::max);
    let top = g.fill_height + 4.0 * d;
    let die_len = g.fill_height + 2.0 * d;
    let platen_z = g.fill_height + 2.0 * rmax + 2.0 * d;
    let skin = t.skin.unwrap_or(0.1 * d);
    let n = p.len() as f64;
    let ke_ref = n * g.m_mean * t.gravity * d;
    let t_fall = (2.0 * g.fill_height / t.gravity).sqrt();
    let walls = m.walls.clone().unwrap_or(super::WallSpec {
        youngs_modulus: f64::INFINITY,
        poisson_ratio: 0.3,
    });
    let law = inline(m.law.as_ref())?;
    let platen_law = inline(m.platen_law.as_deref().unwrap_or(m.law.as_ref()))?;
    let die_law = inline(m.die_law.as_deref().unwrap_or(m.law.as_ref()))?;
    let file = particles_file(seed);
    let mut s = String::new();
    let w = &mut s;
    writeln!(
        w,
        "# The Edinburgh Powder Tester, one run: σc = {sigma_c} Pa, seed {seed} (ept.md §5.1), as a stage program."
    )?;
    writeln!(
        w,
        "# Written by `dem ept` from a material file; `dem run` on this file gives the bits of that sweep's run."
    )?;
    writeln!(
        w,
        "# Edit freely: strain rates, stresses and times are in the stages below. SI units; stresses"
    )?;
    writeln!(w, "# compressive-positive; every wall normal points towards the particles.")?;
    writeln!(w)?;
    writeln!(
        w,
        "description = \"powder tester: fill, consolidation to {sigma_c} Pa, hold, unloading, die removal, unconfined compression\""
    )?;
    writeln!(w, "gravity = {}   # m/s²", vec3([0.0, 0.0, -t.gravity]))?;
    writeln!(w, "seed = {seed}")?;
    writeln!(w, "dt = {}   # s", num(dt))?;
    writeln!(w, "skin = {}   # m", num(skin))?;
    writeln!(w)?;
    writeln!(w, "[domain]")?;
    writeln!(w, "lo = {}", vec3([-r - 2.0 * d, -r - 2.0 * d, -top - 2.0 * d]))?;
    writeln!(w, "hi = {}", vec3([r + 2.0 * d, r + 2.0 * d, top + 2.0 * d]))?;
    writeln!(w)?;
    let pm = &m.particles;
    writeln!(
        w,
        "[[material]]\nname = \"powder\"\ndensity = {}   # kg/m³\nyoungs_modulus = {}   # Pa\npoisson_ratio = {}\n",
        num(pm.density),
        num(pm.youngs_modulus),
        num(pm.poisson_ratio)
    )?;
    for name in ["platen", "die"] {
        writeln!(
            w,
            "[[material]]\nname = \"{name}\"\ndensity = 7800.0\nyoungs_modulus = {}\npoisson_ratio = {}\n",
            num(walls.youngs_modulus),
            num(walls.poisson_ratio)
        )?;
    }
    for (other, l) in [("powder", &law), ("platen", &platen_law), ("die", &die_law)] {
        writeln!(w, "[[interaction]]\nmaterials = [\"powder\", \"{other}\"]\nlaw = {l}\n")?;
    }
    writeln!(w, "[[wall]]\nname = \"pedestal\"\ntype = \"disc\"\nmaterial = \"platen\"\ncentre = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nradius = {}\n", num(r))?;
    writeln!(w, "[[wall]]\nname = \"die\"\ntype = \"cylinder\"\nmaterial = \"die\"\ncentre = {}   # base of the die (m)\naxis = [0.0, 0.0, 1.0]\nradius = {}\nlength = {}\nside = \"inside\"\n", vec3([0.0, 0.0, -0.5 * d]), num(r), num(die_len))?;
    writeln!(w, "[[wall]]\nname = \"platen\"\ntype = \"disc\"\nmaterial = \"platen\"\ncentre = {}   # waits above the loose fill\nnormal = [0.0, 0.0, -1.0]\nradius = {}\n", vec3([0.0, 0.0, platen_z]), num(r))?;
    writeln!(
        w,
        "[[particles]]\nmaterial = \"powder\"\nfile = \"{file}\"   # id,x,y,z,r (m): the loose fill of seed {seed}\n"
    )?;

    // 1. fill
    writeln!(
        w,
        "[[stage]]\nname = \"fill\"\ntime = {}   # s, max_settle_time",
        num(t.max_settle_time)
    )?;
    if t.settle_ke > 0.0 {
        writeln!(w, "kinetic_energy_below = {}   # J: settle_ke · N m̄ g d̄", num(t.settle_ke * ke_ref))?;
    }
    writeln!(
        w,
        "check_every = {CHECK_STEPS}\nmin_time = {}   # s: the free-fall time",
        num(t_fall)
    )?;
    let disp = t.settle_displacement();
    if disp > 0.0 {
        writeln!(
            w,
            "until = {{ bed_settled = {{ displacement = {}, every = {CHECK_STEPS}, after = {} }} }}   # m: settle_displacement · r̄",
            num(disp * 0.5 * d),
            num(t_fall)
        )?;
    }
    writeln!(w, "on_end = [\n    {{ record = {{ name = \"fill_height\", quantity = \"bed_height\" }} }},\n    {{ record = {{ name = \"fill_kinetic_energy\", quantity = \"kinetic_energy\" }} }},\n]\n")?;

    // 2. consolidation
    let c_rate = t.consolidation_rate(sigma_c, m.particles.density, d);
    writeln!(
        w,
        "[[stage]]\nname = \"consolidation\"\ntime = {}   # s, upper bound: 90 % strain",
        num(0.9 / c_rate)
    )?;
    let rate_note = match t.consolidation_inertial_number {
        Some(i) => format!("   # 1/s: inertial number {} at σc, I* √(σc/ρ_p) / d̄", num(i)),
        None => String::new(),
    };
    writeln!(w, "on_start = [\n    {{ approach_wall = {{ wall = \"platen\", gap = {} }} }},\n    {{ strain_rate = {{ wall = \"platen\", rate = {}, length = \"fill_height\" }} }},{rate_note}\n]", num(0.05 * d), num(c_rate))?;
    writeln!(
        w,
        "until = {{ wall_stress = {{ wall = \"platen\", ge = {} }} }}   # Pa: σc",
        num(sigma_c)
    )?;
    writeln!(w, "monitor = [{{ name = \"loading\", quantity = \"wall_stress\", wall = \"platen\", window = {} }}]   # loading_slope: dσ/dz over the last steps (Pa/m)\n", t.record_every)?;

    // 3. hold in two halves; the second half's mean is the consolidation stress reached
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * t.record_every);
    let half = hold_steps / 2;
    let tau = 3000.0 * dt;
    writeln!(w, "[[stage]]\nname = \"hold\"\nsteps = {half}")?;
    writeln!(w, "on_start = [{{ servo = {{ wall = \"platen\", target_stress = {}, stiffness = \"loading_slope\", time_constant = {}, integral_time = {}, limit_to_current_speed = true }} }}]\n", num(sigma_c), num(tau), num(3.0 * tau))?;
    writeln!(w, "[[stage]]\nname = \"hold_end\"\nsteps = {}", hold_steps - half)?;
    writeln!(
        w,
        "monitor = [{{ name = \"hold\", quantity = \"wall_stress\", wall = \"platen\" }}]"
    )?;
    writeln!(w, "on_end = [\n    {{ record = {{ name = \"consolidated_height\", quantity = \"wall_z\", wall = \"platen\" }} }},\n    {{ record = {{ name = \"consolidated_stress\", quantity = \"wall_stress\", wall = \"platen\" }} }},\n    {{ record = {{ name = \"die_load\", quantity = \"wall_normal_force\", wall = \"die\" }} }},\n]\n")?;

    // 4. unloading
    writeln!(
        w,
        "[[stage]]\nname = \"unloading\"\ntime = {}   # s, upper bound",
        num(0.9 / c_rate)
    )?;
    writeln!(
        w,
        "on_start = [{{ strain_rate = {{ wall = \"platen\", rate = {}, length = \"fill_height\" }} }}]",
        num(-c_rate)
    )?;
    writeln!(w, "until = {{ wall_stress = {{ wall = \"platen\", le = 0.0 }} }}")?;
    let pictures = pictures_run(m, seed);
    if pictures {
        writeln!(
            w,
            "contacts_every = {}   # steps, more than the stage: one dump of the consolidated state, at its start (the height profile)",
            (0.9 / c_rate / dt) as u64 + 1
        )?;
    }
    writeln!(w, "on_end = [\n    {{ set_motion = {{ wall = \"platen\", motion = {{ kind = \"fixed\" }} }} }},\n    {{ record = {{ name = \"unloaded_height\", quantity = \"wall_z\", wall = \"platen\" }} }},\n    {{ move_wall = {{ wall = \"platen\", by = {} }} }},   # lifted clear while the die slides off\n]\n", vec3([0.0, 0.0, d]))?;

    // 5. die removal and relaxation
    let travel = die_len + d;
    writeln!(
        w,
        "[[stage]]\nname = \"die_removal\"\ntime = {}   # s: the rim slides to 1.5 d̄ below the pedestal",
        num(travel / t.die_speed)
    )?;
    writeln!(
        w,
        "on_start = [{{ set_motion = {{ wall = \"die\", motion = {{ kind = \"velocity\", velocity = {} }} }} }}]",
        vec3([0.0, 0.0, -t.die_speed])
    )?;
    writeln!(w, "on_end = [{{ remove_wall = \"die\" }}]\n")?;
    writeln!(w, "[[stage]]\nname = \"relax\"\ntime = {}   # s\n", num(t.relax_time.max(dt)))?;

    // 6. unconfined compression
    let u_rate = t.unconfined_strain_rate;
    writeln!(
        w,
        "[[stage]]\nname = \"unconfined\"\ntime = {}   # s: max_unconfined_strain / unconfined_strain_rate",
        num(t.max_unconfined_strain / u_rate + 2.0 * t.record_every as f64 * dt)
    )?;
    writeln!(w, "on_start = [\n    {{ approach_wall = {{ wall = \"platen\", gap = {} }} }},\n    {{ record = {{ name = \"sample_height\", quantity = \"wall_z\", wall = \"platen\" }} }},\n    {{ strain_rate = {{ wall = \"platen\", rate = {}, length = \"sample_height\" }} }},\n]", num(0.05 * d), num(u_rate))?;
    writeln!(w, "until = {{ smoothed_peak_passed = {{ wall = \"platen\", base = \"pedestal\", every = {}, smooth_strain = {}, peak_drop = {}, peak_drop_strain = {}, plateau_modulus_fraction = {}, post_peak_strain = {} }} }}", t.record_every, num(t.smooth_strain), num(t.peak_drop), num(t.peak_drop_strain), num(t.plateau_modulus_fraction), num(t.post_peak_strain))?;
    if pictures {
        writeln!(
            w,
            "contacts_every = {}   # steps: a dump every {} strain (the shear-band picture)",
            dump_steps(u_rate, dt),
            num(DUMP_STRAIN)
        )?;
    }
    writeln!(
        w,
        "on_end = [{{ record = {{ name = \"end_pull_off\", quantity = \"mean_pull_off\" }} }}]\n"
    )?;

    writeln!(
        w,
        "[output]\ncsv_every = {}   # steps: the rows the readings are taken from",
        t.record_every
    )?;
    if t.snapshots {
        writeln!(
            w,
            "vtu_interval = 1.0e6   # s: snapshots at the start, at every stage end and at the end"
        )?;
    }

    let mut csv = String::from("id,x,y,z,r\n");
    let mut v_solid = 0.0;
    for k in 0..p.len() {
        let x = p.pos[k];
        let rk = p.radius[k];
        v_solid += 4.0 / 3.0 * std::f64::consts::PI * rk * rk * rk;
        writeln!(csv, "{},{:e},{:e},{:e},{:e}", p.id[k], x.x, x.y, x.z, rk)?;
    }
    Ok(Program {
        scenario: s,
        particles_file: file,
        particles_csv: csv,
        count: p.len(),
        solid_volume: v_solid,
        mass: p.mass.iter().sum(),
        d_mean: d,
        die_radius: r,
    })
}
