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
//! | `fill` | the spheres (placed at random in the die, `fill_seedS.csv`; clumps: inserted at step 0, below) settle under gravity | E_kin < `settle_ke` · N m̄ g d̄, or the mean displacement over 500 steps < `settle_displacement` · r̄ (after the free-fall time), or `max_settle_time`; records `fill_height` (the bed height: mean top of the highest 5 %) |
//! | `consolidation` | the platen is lowered at rest to 0.05 d̄ above the highest particle, then descends at the consolidation strain rate · `fill_height` (`consolidation_strain_rate`, or per σc I* √(σc/ρ_p)/d̄ with `consolidation_inertial_number` = I*) | platen stress ≥ σc; a monitor gives the loading stiffness `loading_slope` (Pa/m, the tangent over the last `record_every` steps) |
//! | `hold`, `hold_end` | a PI servo holds σc, tuned to the loading stiffness (time constant 3000 steps, integral time 9000 steps), no faster than the consolidation speed | `hold_time` / 2 each; the second half's mean stress is `hold_mean` |
//! | `unloading` | the platen rises at the consolidation strain rate | platen stress ≤ 0; then the platen stops and is lifted one mean diameter clear of the sample (records `unloaded_height` before) |
//! | `die_removal` | the die slides down at `die_speed` until its rim is 1.5 d̄ below the pedestal, then is removed | its travel time |
//! | `relax` | the unconfined sample relaxes | `relax_time` |
//! | `unconfined` | the platen is lowered at rest to 0.05 d̄ above the sample (records `sample_height` h_u), then descends at `unconfined_strain_rate` · h_u | the first peak of the smoothed curve passed by `post_peak_strain` ([`super::peak`]), or `max_unconfined_strain` |
//!
//! # Clumps (a material with `particles.shape`)
//!
//! A material whose `[particles]` has a `shape` (e.g. `{ kind = "paired", aspect_ratio = 1.5 }`,
//! Thakur's paired spheres) is tested with rigid clumps; `distribution` then gives the radius
//! of the MEMBER spheres and `count` counts clumps. Decisions:
//!
//! - **How the loose fill gets into the deck**: as a scenario `[[template]]` (the material's
//!   shape, `mass_properties` and member size as `diameter` or a number `psd`) and an
//!   `[[insertion]]` of all `count` clumps into the fill cylinder at step 0 (a window of a
//!   quarter step, `number_rate` = count over it) — what a LIGGGHTS user writes with
//!   `fix insert/pack ... insert_every once` of a multisphere template, or an EDEM user with a
//!   static factory. The written deck stays readable (no table of quaternions) and `dem run`
//!   on it draws the same clumps: the insertion's random numbers come from its `seed` (the
//!   run's seed) and the step only, so the fill is the same for any thread count and after a
//!   resume. Clumps are placed as their bounding sphere (radius: the max reach) clear of each
//!   other and of every wall (no overlaps), with uniformly random orientations, at rest; a
//!   clump that finds no place in 10,000 tries is retried every 100 steps, and a run whose
//!   insertion placed fewer than `count` clumps is an error that names
//!   `test.fill_solid_fraction`.
//! - **Fill height**: `test.fill_solid_fraction` is the solid fraction of the *bounding
//!   spheres* in the fill cylinder, so the cylinder is taller than for spheres of the member
//!   size by the clumps' looser placement: the clumps' own solid fraction before settling is
//!   `fill_solid_fraction` · M/(ρ V_bound) (0.5 of it for AR 1.5 pairs).
//! - **Time step** (`test.dt` checked, or 0.2 of the limit): the stability limit of a trial
//!   tester around one clump of the smallest size (`Simulation::stability_limit`: the member
//!   radius and the contact lower-bound mass m_lb of clumps.md §6).
//! - **Readings**: the solid volume is the union volume of the placed clumps (the members'
//!   overlap counted once, whatever `mass_properties`), the mass their clump mass (the union
//!   mass with `exact`): fill porosity η_f = 1 − V_s/(A h₀), bulk density ρ_b = M/(A h₀), the
//!   porosity rows and the E_kin reference N M̄ g d̄ (N clumps, d̄ the mean member diameter,
//!   which also sets the platen gaps, the skin and the inertial number). The coordination
//!   number `coordination` stays the runner's: contacts per member sphere.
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
use super::tester::{geometry, Clumps, Geometry};
use anyhow::Context;
use dem_core::Particles;
use dem_geometry::insertion::{Basis, Rng};
use dem_geometry::SizeDistribution;
use serde::Serialize;
use std::fmt::Write as _;

/// Steps between two settling checks of the fill.
pub const CHECK_STEPS: u64 = 500;

/// The generated program of one run: the scenario text and its particle file.
#[derive(Clone, Debug)]
pub struct Program {
    /// The scenario (TOML).
    pub scenario: String,
    /// Name of the particle file the scenario reads (beside it); `None` for clumps, which
    /// the scenario's `[[insertion]]` places (see the module docs).
    pub particles_file: Option<String>,
    /// The particle file (`id,x,y,z,r`, m); empty for clumps.
    pub particles_csv: String,
    /// Number of particles (of clumps, for a material with a `shape`).
    pub count: usize,
    /// Total solid volume of the particles (m³); of clumps: the union volume, the overlaps
    /// counted once, for the expected sizes (exact for one size; the readings take the
    /// inserted mass, [`Program::clump_volume_per_mass`]).
    pub solid_volume: f64,
    /// Total particle mass (kg); of clumps: the clump masses in the material's mass mode, for
    /// the expected sizes.
    pub mass: f64,
    /// Mean particle diameter (m); of clumps: the mean member diameter.
    pub d_mean: f64,
    /// Clumps only: union volume over clump mass (m³/kg), which turns the inserted mass
    /// (`fill_inserted_mass`) into the solid volume; `None` for spheres.
    pub clump_volume_per_mass: Option<f64>,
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

/// The loose fill of a run: spheres placed here (written to the particle file), or clumps
/// the scenario inserts.
enum Fill {
    Spheres(Particles),
    Clumps(Clumps),
}

/// The program of the run (σc = `sigma_c` Pa, `seed`) of material `m`.
pub fn program(m: &EptMaterial, sigma_c: f64, seed: u64) -> anyhow::Result<Program> {
    let plan = super::plan::plan(m).map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let clumps = Clumps::of(m).map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let (fill, g, rmax, count) = match clumps {
        None => {
            let p = fill_particles(m, seed)?;
            let g = geometry(m, &p.radius);
            let rmax = p.radius.iter().copied().fold(0.0, f64::max);
            let n = p.len();
            (Fill::Spheres(p), g, rmax, n)
        }
        Some(c) => {
            let n = m.particles.count;
            (Fill::Clumps(c.clone()), c.geometry(m, n), plan.r_max, n)
        }
    };
    let t = &m.test;
    let dt = plan.dt;
    let r = g.radius;
    let d = g.d_mean;
    let top = g.fill_height + 4.0 * d;
    let die_len = g.fill_height + 2.0 * d;
    let platen_z = g.fill_height + 2.0 * rmax + 2.0 * d;
    let skin = t.skin.unwrap_or(0.1 * d);
    let n = count as f64;
    let ke_ref = n * g.m_mean * t.gravity * d;
    let t_fall = (2.0 * g.fill_height / t.gravity).sqrt();
    let walls = m.walls.clone().unwrap_or(super::WallSpec {
        youngs_modulus: f64::INFINITY,
        poisson_ratio: 0.3,
    });
    let law = inline(m.law.as_ref())?;
    let platen_law = inline(m.platen_law.as_deref().unwrap_or(m.law.as_ref()))?;
    let die_law = inline(m.die_law.as_deref().unwrap_or(m.law.as_ref()))?;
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
    match &fill {
        Fill::Spheres(_) => writeln!(
            w,
            "[[particles]]\nmaterial = \"powder\"\nfile = \"{}\"   # id,x,y,z,r (m): the loose fill of seed {seed}\n",
            particles_file(seed)
        )?,
        Fill::Clumps(c) => write_clump_fill(w, m, c, &g, count, seed, dt)?,
    }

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
    writeln!(w, "until = {{ smoothed_peak_passed = {{ wall = \"platen\", base = \"pedestal\", every = {}, smooth_strain = {}, peak_drop = {}, peak_drop_strain = {}, plateau_modulus_fraction = {}, plateau_strain = {}, softening_drop = {}, post_peak_strain = {} }} }}", t.record_every, num(t.smooth_strain), num(t.peak_drop), num(t.peak_drop_strain), num(t.plateau_modulus_fraction), num(t.plateau_strain), num(t.softening_drop), num(t.post_peak_strain))?;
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

    let p = match fill {
        Fill::Spheres(p) => p,
        Fill::Clumps(c) => {
            let mass = c.expected_mass(m, count);
            return Ok(Program {
                scenario: s,
                particles_file: None,
                particles_csv: String::new(),
                count,
                solid_volume: mass * c.volume_per_mass(),
                mass,
                d_mean: d,
                die_radius: r,
                clump_volume_per_mass: Some(c.volume_per_mass()),
            });
        }
    };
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
        particles_file: Some(particles_file(seed)),
        particles_csv: csv,
        count: p.len(),
        solid_volume: v_solid,
        mass: p.mass.iter().sum(),
        d_mean: d,
        die_radius: r,
        clump_volume_per_mass: None,
    })
}

/// Name of the `[[insertion]]` of a clump fill; its readings are `fill_inserted_mass` (kg)
/// and `fill_inserted_count`.
pub const FILL_INSERTION: &str = "fill";

/// The `[[template]]` and `[[insertion]]` of a clump fill (see the module docs).
fn write_clump_fill(w: &mut String, m: &EptMaterial, c: &Clumps, g: &Geometry, count: usize, seed: u64, dt: f64) -> anyhow::Result<()> {
    let pm = &m.particles;
    let size = template_size(&pm.distribution).map_err(|e| anyhow::anyhow!("{e}"))?;
    let shape = match &pm.shape {
        Some(sh) => inline(sh)?,
        None => anyhow::bail!("ept: a clump fill without `particles.shape`"),
    };
    let window = 0.25 * dt;
    writeln!(
        w,
        "# The particles: rigid clumps. The size is the MEMBER diameter d; mass_properties \"exact\" counts"
    )?;
    writeln!(w, "# the members' overlap once (the union), \"sum\" twice.")?;
    writeln!(
        w,
        "[[template]]\nname = \"powder\"\nmaterial = \"powder\"\n{size}\nshape = {shape}\nmass_properties = \"{}\"\n",
        match c.kind.mode {
            dem_core::clump::MassMode::Sum => "sum",
            _ => "exact",
        }
    )?;
    writeln!(
        w,
        "# The loose fill of seed {seed}: all {count} clumps at once at step 0 (a window of a quarter step), placed at random\n\
         # as their bounding spheres (radius: the max reach, {:e} m for the mean size) clear of each other and of\n\
         # every wall, uniformly random orientations, at rest; the cylinder's height holds the bounding spheres at\n\
         # the solid fraction test.fill_solid_fraction = {}. A clump that finds no place is retried every 100 steps.",
        c.kind.reach * c.r_mean,
        num(m.test.fill_solid_fraction)
    )?;
    writeln!(
        w,
        "[[insertion]]\nname = \"{FILL_INSERTION}\"\ntemplate = \"powder\"\nregion = {{ shape = \"cylinder\", centre = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 1.0], radius = {}, height = {} }}   # m: the die up to the loose fill height\nnumber_rate = {}   # clumps/s: {count} over the window\nstart = 0.0\nend = {}   # s\nevery = 100\nmax_attempts = 10000\nseed = {seed}\n",
        num(g.radius),
        num(g.fill_height),
        num(count as f64 / window),
        num(window)
    )?;
    Ok(())
}

/// The `[[template]]` size of a member-radius distribution: `diameter` or a `psd` (a uniform
/// radius is a linear passing curve by number); normal and log-normal distributions have no
/// template form and are refused.
pub(crate) fn template_size(d: &SizeDistribution) -> Result<String, String> {
    use SizeDistribution as S;
    let basis = |b: &Basis| match b {
        Basis::Number => "number",
        Basis::Mass => "mass",
    };
    let rows = |r: &[f64], f: &[f64]| {
        let v: Vec<String> = r.iter().zip(f).map(|(r, f)| format!("[{}, {}]", num(2.0 * r), num(*f))).collect();
        v.join(", ")
    };
    Ok(match d {
        S::Constant { radius } => format!("diameter = {}   # m: member diameter", num(2.0 * radius)),
        S::Uniform { min, max } if min == max => format!("diameter = {}   # m: member diameter", num(2.0 * min)),
        S::Uniform { min, max } => format!(
            "psd = {{ basis = \"number\", passing = {} }}   # member diameters (m): uniform",
            format_args!("[{}]", rows(&[*min, *max], &[0.0, 1.0]))
        ),
        S::Discrete { radii, weights, basis: b } => {
            let sum: f64 = weights.iter().sum();
            let w: Vec<f64> = weights.iter().map(|x| x / sum).collect();
            format!(
                "psd = {{ basis = \"{}\", fractions = [{}] }}   # member diameters (m)",
                basis(b),
                rows(radii, &w)
            )
        }
        S::CumulativePassing { radii, passing, basis: b } => format!(
            "psd = {{ basis = \"{}\", passing = [{}] }}   # member diameters (m)",
            basis(b),
            rows(radii, passing)
        ),
        S::Normal { .. } | S::LogNormal { .. } => {
            return Err(
                "`particles.distribution`: a normal or log-normal distribution has no clump-template form; allowed with \
                        `particles.shape`: constant, uniform, discrete or cumulative_passing member radii"
                    .into(),
            )
        }
    })
}
