//! The blade run as a stage program: a scenario file that `dem run` executes, with its particle
//! file and the blade's STL beside it. [`super::run`] writes and runs exactly this program, and
//! [`write_program`] writes it out for a user to read, change and run with `dem run` (same bits
//! as the driver's run; `examples/blade/blade.toml` is the program of [`BladeTest::small`]).
//!
//! The program states the test in the quantities a laboratory states and measures what the
//! later stages need on the bed itself:
//!
//! | stage | what happens | ends |
//! |---|---|---|
//! | `fill` | the spheres (placed at random in the box, `blade_particles.csv`) settle under gravity | E_kin < `settle_ke` · N m̄ g d̄, tested every 200 steps after the free-fall time, or `max_settle_time`; records `fill_height` (mean top of the highest 5 %) |
//! | `consolidation` | the platen is lowered at rest to 0.05 d̄ above the highest sphere, then descends at `consolidation_strain_rate` · `fill_height` | platen stress over length × width ≥ σc; the monitor `loading` gives the loading stiffness `loading_slope` (Pa/m, tangent over the last `record_every` steps) |
//! | `hold`, `hold_end` | a PI servo holds σc, tuned to the loading stiffness (time constant 300 steps, integral time 900 steps), no faster than the consolidation speed | `hold_time` / 2 each; the second half's mean stress is `hold_mean` |
//! | `unloading` | the platen rises at the consolidation strain rate | platen stress ≤ 0; the platen is removed (with the right end wall if `free_end`) |
//! | `relax` | the bed relaxes | `relax_time`; records `bed_surface` |
//! | `cut_entry` | the blade (lower edge at z = 0 in its file, front face at x = −0.1 d̄) is lowered to `bed_surface` − `blade_depth` and moves at `blade_speed` along +x | its front face reaches `steady_from`; the monitor `entry_power` integrates the blade's power into the work `entry_power_integral` (J) |
//! | `cut_steady` | the cut goes on; contact dumps every `snapshot_spacing` of travel for the blade-frame fields | the front face reaches `blade_stop`; monitors `blade_fx`, `blade_fz` (force of the particles on the blade, N) and `steady_power` (work `steady_power_integral`, J) |
//!
//! Walls, in this order (the indices of [`super::FLOOR`] … [`super::BLADE`]): `floor` (z = 0,
//! normal +z), `left` (x = 0, normal +x), `right` (x = `length`, normal −x), `platen` (a
//! rectangle, normal −z), `blade` (the STL mesh). Units SI; stresses compressive-positive.

use super::geometry::BladeMesh;
use super::BladeTest;
use crate::ept::program::{inline, num, vec3};
use crate::ept::EptMaterial;
use anyhow::{bail, Context};
use dem_core::Particles;
use dem_geometry::insertion::Rng;
use dem_geometry::Region;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

/// Name of the particle file beside the program.
pub const PARTICLES_FILE: &str = "blade_particles.csv";
/// Name of the blade's STL file beside the program.
pub const STL_FILE: &str = "blade.stl";
/// Steps between two settling checks of the fill.
pub const CHECK_STEPS: u64 = 200;

/// The generated program of one blade run and what the driver needs to read its results.
#[derive(Clone, Debug)]
pub struct BladeProgram {
    /// The scenario (TOML).
    pub scenario: String,
    /// The particle file (`id,x,y,z,r`, m).
    pub particles_csv: String,
    /// Mean particle diameter d̄ (m).
    pub d_mean: f64,
    /// Total solid volume of the particles (m³).
    pub solid_volume: f64,
    /// Blade front position at the start of the cut (m): −0.1 d̄.
    pub x_start: f64,
    /// Steps between the contact dumps of the steady window.
    pub snapshot_steps: u64,
    /// Time step (s).
    pub dt: f64,
}

/// The loose fill: radii drawn from the material's distribution with the run's seed, placed at
/// random without overlaps in `[0, length] × [0, width] × [0, h_fill]` (h_fill from the fill
/// solid fraction). Returns the particles and h_fill (m).
fn fill_particles(m: &EptMaterial, t: &BladeTest) -> anyhow::Result<(Particles, f64)> {
    let mut rng = Rng::new(t.seed);
    let radii: Vec<f64> = (0..t.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let v_solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let h_fill = v_solid / (t.fill_solid_fraction * t.length * t.width);
    let region = Region::Box {
        lo: [0.0, 0.0, 0.0],
        hi: [t.length, t.width, h_fill],
    };
    let p = crate::rig::random_fill("blade", &region, &radii, m.particles.density, &mut rng, "fill_solid_fraction")?;
    Ok((p, h_fill))
}

/// The program of the blade run `t` of material `m` with the blade `blade`.
pub(crate) fn program(m: &EptMaterial, t: &BladeTest, blade: &BladeMesh) -> anyhow::Result<BladeProgram> {
    if t.count == 0 {
        bail!("blade: `count` = 0; allowed: ≥ 1 particle");
    }
    let (p, h_fill) = fill_particles(m, t)?;
    let n = p.len() as f64;
    let d = 2.0 * p.radius.iter().sum::<f64>() / n;
    let rmax = p.radius.iter().copied().fold(0.0, f64::max);
    blade.check(t, d)?;
    if !(t.steady_from < t.blade_stop && t.blade_stop < t.length - 4.0 * d) {
        bail!("blade: need steady_from < blade_stop < length − 4 d̄");
    }
    let v_solid: f64 = p.radius.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let area = t.length * t.width;
    let g = m.test.gravity;
    let ke_ref = n * (v_solid * m.particles.density / n) * g * d;
    let t_fall = (2.0 * h_fill / g).sqrt();
    let top = h_fill + 4.0 * d;
    let platen_z = h_fill + 2.0 * rmax + d;
    let skin = m.test.skin.unwrap_or(0.1 * d);
    let x_start = -0.1 * d;
    // the servo and the snapshots are stated in steps
    let dt = m.test.dt.context("blade: the material file needs `test.dt` (s)")?;
    let walls = m.walls.clone().unwrap_or(crate::ept::WallSpec {
        youngs_modulus: f64::INFINITY,
        poisson_ratio: 0.3,
    });
    let law = inline(m.law.as_ref())?;
    let platen_law = inline(m.platen_law.as_deref().unwrap_or(m.law.as_ref()))?;
    let side_law = inline(m.die_law.as_deref().unwrap_or(m.law.as_ref()))?;

    let mut s = String::new();
    let w = &mut s;
    writeln!(
        w,
        "# The blade test (dem_lab::blade), one run as a stage program: {} spheres in a {} mm x {} mm bed,",
        t.count,
        t.length * 1e3,
        t.width * 1e3
    )?;
    writeln!(
        w,
        "# consolidated to sigma_c = {} Pa, unloaded, then cut by the blade {} mm deep at {} m/s.",
        t.sigma_c,
        t.blade_depth * 1e3,
        t.blade_speed
    )?;
    writeln!(
        w,
        "# Written by dem_lab::blade from a material file; `dem run` on this file gives the bits of that run."
    )?;
    writeln!(
        w,
        "# Edit freely: strain rates, stresses, depths and speeds are in the stages below. SI units;"
    )?;
    writeln!(
        w,
        "# stresses compressive-positive; every wall normal points towards the particles."
    )?;
    writeln!(w, "#")?;
    writeln!(
        w,
        "# summary.json `readings`: blade_fx_mean, blade_fx_std, blade_fz_mean (N, force of the particles on"
    )?;
    writeln!(
        w,
        "# the blade over the steady window; the drag is -blade_fx_mean), entry_power_integral and"
    )?;
    writeln!(
        w,
        "# steady_power_integral (J, work of the blade on the material; their sum is the whole cut's),"
    )?;
    writeln!(
        w,
        "# hold_mean (Pa, the consolidation stress held), fill_height and bed_surface (m)."
    )?;
    writeln!(w)?;
    writeln!(
        w,
        "description = \"blade cut through a consolidated bed: fill, consolidation to {} Pa, unloading, cut at {} m/s\"",
        t.sigma_c, t.blade_speed
    )?;
    writeln!(w, "gravity = {}   # m/s²", vec3([0.0, 0.0, -g]))?;
    writeln!(w, "seed = {}", t.seed)?;
    writeln!(w, "dt = {}   # s", num(dt))?;
    writeln!(w, "skin = {}   # m", num(skin))?;
    writeln!(w)?;
    writeln!(w, "[domain]   # periodic in y")?;
    writeln!(w, "lo = {}", vec3([-4.0 * d, 0.0, -d]))?;
    writeln!(w, "hi = {}", vec3([t.length + 2.0 * d, t.width, top]))?;
    writeln!(w, "periodic = [false, true, false]")?;
    writeln!(w)?;
    let pm = &m.particles;
    writeln!(
        w,
        "[[material]]\nname = \"powder\"\ndensity = {}   # kg/m³\nyoungs_modulus = {}   # Pa\npoisson_ratio = {}\n",
        num(pm.density),
        num(pm.youngs_modulus),
        num(pm.poisson_ratio)
    )?;
    for name in ["platen", "side"] {
        writeln!(
            w,
            "[[material]]\nname = \"{name}\"\ndensity = 7800.0\nyoungs_modulus = {}\npoisson_ratio = {}\n",
            num(walls.youngs_modulus),
            num(walls.poisson_ratio)
        )?;
    }
    for (other, l) in [("powder", &law), ("platen", &platen_law), ("side", &side_law)] {
        writeln!(w, "[[interaction]]\nmaterials = [\"powder\", \"{other}\"]\nlaw = {l}\n")?;
    }
    writeln!(
        w,
        "[[wall]]\nname = \"floor\"\ntype = \"plane\"\nmaterial = \"platen\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n"
    )?;
    writeln!(
        w,
        "[[wall]]\nname = \"left\"\ntype = \"plane\"\nmaterial = \"side\"\npoint = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n"
    )?;
    writeln!(
        w,
        "[[wall]]\nname = \"right\"\ntype = \"plane\"\nmaterial = \"side\"\npoint = {}\nnormal = [-1.0, 0.0, 0.0]\n",
        vec3([t.length, 0.0, 0.0])
    )?;
    writeln!(
        w,
        "[[wall]]\nname = \"platen\"   # (length + 2 d) x (width + 4 d), waiting above the loose fill\ntype = \"rectangle\"\nmaterial = \"platen\"\ncentre = {}\nnormal = [0.0, 0.0, -1.0]\nu_axis = [1.0, 0.0, 0.0]\nsize = [{}, {}]\n",
        vec3([0.5 * t.length, 0.5 * t.width, platen_z]),
        num(t.length + 2.0 * d),
        num(t.width + 4.0 * d)
    )?;
    writeln!(
        w,
        "[[wall]]\nname = \"blade\"   # front face at x = -0.1 d, lower edge at z = 0: behind the left wall\ntype = \"mesh\"\nmaterial = \"platen\"\nfile = \"{STL_FILE}\"\ntranslate = {}\n",
        vec3([x_start, 0.0, 0.0])
    )?;
    writeln!(
        w,
        "[[particles]]\nmaterial = \"powder\"\nfile = \"{PARTICLES_FILE}\"   # id,x,y,z,r (m): the loose fill of seed {}\n",
        t.seed
    )?;

    // 1. fill
    writeln!(
        w,
        "[[stage]]\nname = \"fill\"\ntime = {}   # s, max_settle_time",
        num(t.max_settle_time)
    )?;
    writeln!(w, "kinetic_energy_below = {}   # J: settle_ke · N m̄ g d̄", num(t.settle_ke * ke_ref))?;
    writeln!(
        w,
        "check_every = {CHECK_STEPS}\nmin_time = {}   # s: the free-fall time",
        num(t_fall)
    )?;
    writeln!(
        w,
        "on_end = [{{ record = {{ name = \"fill_height\", quantity = \"bed_height\" }} }}]\n"
    )?;

    // 2. consolidation to σc over the bed's area
    let rate = t.consolidation_strain_rate;
    let a = num(area);
    writeln!(
        w,
        "[[stage]]\nname = \"consolidation\"\ntime = {}   # s, upper bound: 90 % strain",
        num(0.9 / rate)
    )?;
    writeln!(w, "on_start = [\n    {{ approach_wall = {{ wall = \"platen\", gap = {} }} }},\n    {{ strain_rate = {{ wall = \"platen\", rate = {}, length = \"fill_height\" }} }},\n]", num(0.05 * d), num(rate))?;
    writeln!(
        w,
        "until = {{ wall_stress = {{ wall = \"platen\", ge = {}, area = {a} }} }}   # Pa over length x width (m²)",
        num(t.sigma_c)
    )?;
    writeln!(w, "monitor = [{{ name = \"loading\", quantity = \"wall_stress\", wall = \"platen\", area = {a}, window = {} }}]   # loading_slope (Pa/m)\n", t.record_every)?;

    // 3. hold, in two halves; the second half's mean is the consolidation stress reached
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * t.record_every);
    let half = hold_steps / 2;
    let tau = 300.0 * dt;
    writeln!(w, "[[stage]]\nname = \"hold\"\nsteps = {half}")?;
    writeln!(w, "on_start = [{{ servo = {{ wall = \"platen\", target_stress = {}, area = {a}, stiffness = \"loading_slope\", time_constant = {}, integral_time = {}, limit_to_current_speed = true }} }}]\n", num(t.sigma_c), num(tau), num(3.0 * tau))?;
    writeln!(w, "[[stage]]\nname = \"hold_end\"\nsteps = {}", hold_steps - half)?;
    writeln!(
        w,
        "monitor = [{{ name = \"hold\", quantity = \"wall_stress\", wall = \"platen\", area = {a} }}]\n"
    )?;

    // 4. unloading
    writeln!(w, "[[stage]]\nname = \"unloading\"\ntime = {}   # s, upper bound", num(0.9 / rate))?;
    writeln!(
        w,
        "on_start = [{{ strain_rate = {{ wall = \"platen\", rate = {}, length = \"fill_height\" }} }}]",
        num(-rate)
    )?;
    writeln!(w, "until = {{ wall_stress = {{ wall = \"platen\", le = 0.0, area = {a} }} }}")?;
    if t.free_end {
        writeln!(
            w,
            "on_end = [{{ remove_wall = \"platen\" }}, {{ remove_wall = \"right\" }}]   # free end ahead of the blade\n"
        )?;
    } else {
        writeln!(w, "on_end = [{{ remove_wall = \"platen\" }}]\n")?;
    }

    // 5. relaxation
    writeln!(w, "[[stage]]\nname = \"relax\"\ntime = {}   # s", num(t.relax_time))?;
    writeln!(
        w,
        "on_end = [{{ record = {{ name = \"bed_surface\", quantity = \"bed_height\" }} }}]\n"
    )?;

    // 6. the cut: entry, then the steady window
    let v = t.blade_speed;
    let entry = t.steady_from - x_start;
    let steady = t.blade_stop - t.steady_from;
    writeln!(
        w,
        "[[stage]]\nname = \"cut_entry\"\ntime = {}   # s, upper bound: twice the travel time",
        num(2.0 * entry / v)
    )?;
    writeln!(w, "on_start = [\n    {{ move_wall = {{ wall = \"blade\", along = [0.0, 0.0, 1.0], by_reading = \"bed_surface\", offset = {} }} }},   # lower edge blade_depth below the surface\n    {{ set_motion = {{ wall = \"blade\", motion = {{ kind = \"velocity\", velocity = {} }} }} }},\n]", num(-t.blade_depth), vec3([v, 0.0, 0.0]))?;
    writeln!(
        w,
        "until = {{ wall_travel = {{ wall = \"blade\", ge = {}, normal = [1.0, 0.0, 0.0] }} }}   # m: front face at steady_from",
        num(entry)
    )?;
    writeln!(
        w,
        "monitor = [{{ name = \"entry_power\", quantity = \"wall_power\", wall = \"blade\" }}]\n"
    )?;
    let snapshot_steps = (t.snapshot_spacing / (v * dt)).round().max(1.0) as u64;
    writeln!(
        w,
        "[[stage]]\nname = \"cut_steady\"\ntime = {}   # s, upper bound",
        num(2.0 * steady / v)
    )?;
    writeln!(
        w,
        "until = {{ wall_travel = {{ wall = \"blade\", ge = {}, normal = [1.0, 0.0, 0.0] }} }}   # m: front face at blade_stop",
        num(steady)
    )?;
    writeln!(
        w,
        "contacts_every = {snapshot_steps}   # steps: a dump every snapshot_spacing of travel, for the blade-frame fields"
    )?;
    writeln!(w, "monitor = [\n    {{ name = \"blade_fx\", quantity = \"wall_fx\", wall = \"blade\" }},\n    {{ name = \"blade_fz\", quantity = \"wall_fz\", wall = \"blade\" }},\n    {{ name = \"steady_power\", quantity = \"wall_power\", wall = \"blade\" }},\n]\n")?;
    writeln!(
        w,
        "[output]\ncsv_every = {}   # steps: the rows of the force time series",
        t.record_every
    )?;

    let mut csv = String::from("id,x,y,z,r\n");
    for k in 0..p.len() {
        let x = p.pos[k];
        writeln!(csv, "{},{:e},{:e},{:e},{:e}", p.id[k], x.x, x.y, x.z, p.radius[k])?;
    }
    Ok(BladeProgram {
        scenario: s,
        particles_csv: csv,
        d_mean: d,
        solid_volume: v_solid,
        x_start,
        snapshot_steps,
        dt,
    })
}

/// Writes the program of the blade run `t` of material `m` into `dir`: `blade.toml`, the
/// particle file and a copy of the blade's STL, for `dem run dir/blade.toml`.
pub fn write_program(m: &EptMaterial, t: &BladeTest, dir: &Path) -> anyhow::Result<()> {
    let blade = BladeMesh::read(t)?;
    let p = program(m, t, &blade)?;
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create the folder: {e}", dir.display()))?;
    dem_io::write_atomic(&dir.join("blade.toml"), p.scenario.as_bytes())?;
    dem_io::write_atomic(&dir.join(PARTICLES_FILE), p.particles_csv.as_bytes())?;
    let stl = std::fs::read(&t.blade_stl).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", t.blade_stl.display()))?;
    dem_io::write_atomic(&dir.join(STL_FILE), &stl)?;
    Ok(())
}
