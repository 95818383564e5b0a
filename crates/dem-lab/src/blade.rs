//! A blade cutting through a consolidated cohesive bed (coarse-graining.md §6.3).
//!
//! One run:
//!
//! 1. **fill**: `count` spheres of the material (an [`EptMaterial`]: particle spec and laws)
//!    inserted at random (no overlaps) into a box `[0, length] × [0, width] × [0, h_fill]`,
//!    periodic in y, between a floor (z = 0) and two frictionless end walls (x = 0, x = length),
//!    and settled under gravity until E_kin < `settle_ke` · N m̄ g d̄;
//! 2. **consolidation** with the powder tester's protocol: a rectangular top platen descends at
//!    `consolidation_strain_rate` · h₀ until its stress reaches σc, a PI servo holds σc for
//!    `hold_time`, the platen rises at the same speed until its stress falls to zero and is
//!    then removed (with the right end wall if `free_end`); the bed relaxes for `relax_time`;
//! 3. **cut**: a blade given as an STL triangle mesh (a thin vertical plate spanning the
//!    periodic width; its front face at x = 0 and its lower edge at z = 0 in the file) is placed
//!    behind the left end wall with its lower edge `blade_depth` below the bed surface and moves
//!    at the constant velocity `blade_speed` x̂ (`Motion::Velocity`) until its front face reaches
//!    `blade_stop`.
//!
//! Recorded: the force on the blade (`sim.wall_loads`), the drag D = −F_blade (the force the
//! blade exerts on the material, positive along +x when the blade pushes the bed), the work
//! W = ∫ D·v dt done by the blade on the material (J, the energy the cut consumes), and
//! coarse-grained fields (`dem-analysis`) in the blade frame ξ = x − x_front(t) (frame offset
//! following the blade), averaged over y (the periodic direction) and over snapshots of the
//! steady part of the cut (blade front in [`steady_from`, `blade_stop`]).
//!
//! Sign conventions: SI units; stresses compressive-positive (dem-analysis, MercuryCG), entry
//! (r, c) = force component r, branch component c; the interaction force density t of
//! dem-analysis is the force per volume the *walls exert on the material*, so ∫ t dV over the
//! blade's contacts equals the drag D = −F_blade.
//!
//! [`steady_from`]: BladeTest::steady_from
//! [`blade_stop`]: BladeTest::blade_stop

use crate::ept::{write_atomic, EptMaterial};
use anyhow::{bail, Context};
use dem_analysis::{compute_fields, CgConfig, Fields, Kernel, Snapshot, TimeAverage};
use dem_core::{ContactLawConfig, Domain, Material, Particles, Simulation, SimulationBuilder, Vec3};
use dem_geometry::insertion::{place_spheres, push_spheres, Rng};
use dem_geometry::{MeshWall, Motion, PlaneWall, PlatenWall, Region, ServoConfig};
use plotters::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Wall index of the floor (plane z = 0, normal +z).
pub const FLOOR: usize = 0;
/// Wall index of the left end wall (plane x = 0, normal +x).
pub const LEFT: usize = 1;
/// Wall index of the right end wall (plane x = `length`, normal −x).
pub const RIGHT: usize = 2;
/// Wall index of the top platen (rectangle, normal −z; removed after unloading).
pub const PLATEN: usize = 3;
/// Wall index of the blade (STL mesh).
pub const BLADE: usize = 4;

/// Settings of a blade run (SI units). The material (particles, laws, `test.dt`, `test.skin`,
/// `test.gravity`) comes from an [`EptMaterial`]; `particles.count` is replaced by
/// [`count`](Self::count), the other `test` settings by the fields here.
#[derive(Clone, Debug, Serialize)]
pub struct BladeTest {
    /// Number of particles.
    pub count: usize,
    /// Bed length along x, between the end walls (m).
    pub length: f64,
    /// Periodic width along y (m).
    pub width: f64,
    /// Solid fraction of the random insertion (−).
    pub fill_solid_fraction: f64,
    /// Settling criterion E_kin / (N m̄ g d̄) (−).
    pub settle_ke: f64,
    /// Longest settling time (s).
    pub max_settle_time: f64,
    /// Consolidation stress σc of the top platen (Pa, compressive positive).
    pub sigma_c: f64,
    /// Platen speed during consolidation and unloading, as a strain rate of the fill height
    /// (1/s).
    pub consolidation_strain_rate: f64,
    /// Servo hold at σc (s).
    pub hold_time: f64,
    /// Relaxation after the platen is removed (s).
    pub relax_time: f64,
    /// Remove the right end wall (x = `length`) with the platen, so that the bed ahead of the
    /// blade ends in a free face instead of being pushed against a rigid wall.
    pub free_end: bool,
    /// STL file of the blade (m; front face at x = 0, lower edge at z = 0, spanning at least
    /// [−2 d̄, width + 2 d̄] in y).
    pub blade_stl: PathBuf,
    /// Depth of the blade's lower edge below the bed surface (m).
    pub blade_depth: f64,
    /// Blade speed along +x (m/s).
    pub blade_speed: f64,
    /// Blade front position at which the cut stops (m).
    pub blade_stop: f64,
    /// Blade front position from which the cut counts as steady (m): force statistics and
    /// the time-averaged fields use x_front ∈ [steady_from, blade_stop].
    pub steady_from: f64,
    /// Blade travel between coarse-graining snapshots (m).
    pub snapshot_spacing: f64,
    /// Steps between rows of the force time series.
    pub record_every: u64,
    /// Gaussian kernel width w of the coarse-graining (m).
    pub cg_width: f64,
    /// Cell size of the coarse-graining grid in ξ and z (m).
    pub cg_cell: f64,
    /// Extent of the grid behind the blade front (m, > blade thickness + 3 w).
    pub cg_behind: f64,
    /// Extent of the grid ahead of the blade front (m).
    pub cg_ahead: f64,
    /// Random seed of the fill.
    pub seed: u64,
}

impl BladeTest {
    /// The example's full size: 3200 spheres (d̄ ≈ 1 mm) in a 36 mm × 6 mm bed, σc = 5 kPa,
    /// blade 4 mm deep at 0.1 m/s, free right end, steady window x_front ∈ [8, 22] mm.
    pub fn full(blade_stl: PathBuf) -> Self {
        BladeTest {
            count: 3200,
            length: 0.036,
            width: 0.006,
            fill_solid_fraction: 0.3,
            settle_ke: 1e-5,
            max_settle_time: 0.15,
            sigma_c: 5.0e3,
            consolidation_strain_rate: 2.0,
            hold_time: 0.008,
            relax_time: 0.008,
            free_end: true,
            blade_stl,
            blade_depth: 0.004,
            blade_speed: 0.1,
            blade_stop: 0.022,
            steady_from: 0.008,
            snapshot_spacing: 0.0005,
            record_every: 40,
            cg_width: 0.75e-3,
            cg_cell: 0.5e-3,
            cg_behind: 0.006,
            cg_ahead: 0.014,
            seed: 1,
        }
    }

    /// A small version for tests: 500 spheres in a 14 mm × 4 mm bed, blade 3 mm deep at
    /// 0.1 m/s, steady window x_front ∈ [3, 7] mm, right end wall kept (a bed this short slides
    /// away from the blade as a block when its end is free).
    pub fn small(blade_stl: PathBuf) -> Self {
        BladeTest {
            count: 500,
            length: 0.014,
            width: 0.004,
            max_settle_time: 0.1,
            hold_time: 0.004,
            relax_time: 0.003,
            free_end: false,
            blade_depth: 0.003,
            blade_speed: 0.1,
            blade_stop: 0.007,
            steady_from: 0.003,
            snapshot_spacing: 0.001,
            cg_ahead: 0.008,
            ..Self::full(blade_stl)
        }
    }
}

/// One row of the blade force time series.
#[derive(Clone, Debug, Serialize)]
pub struct ForceRow {
    /// Time since the start of the cut (s).
    pub time: f64,
    /// Blade front position x_front (m).
    pub x_front: f64,
    /// Force the particles exert on the blade (N), `sim.wall_loads[BLADE].force`.
    pub force_on_blade: [f64; 3],
    /// Work done by the blade on the material since the start of the cut, ∫ D·v dt (J).
    pub work: f64,
    /// x component of the force on the right end wall (N, positive when pushed along +x;
    /// 0 with `free_end`).
    pub right_wall_fx: f64,
}

/// The coarse-graining check of one snapshot: the interaction force density of the blade's
/// contacts integrated over the grid against the drag from the wall load.
#[derive(Clone, Debug, Serialize)]
pub struct CgCheck {
    /// Blade front position (m).
    pub x_front: f64,
    /// Σ t V_cell over the grid, blade contacts only (N): the force the blade exerts on the
    /// material.
    pub integrated_t: [f64; 3],
    /// Drag D = −`sim.wall_loads[BLADE].force` (N).
    pub drag: [f64; 3],
    /// |Σ t V − D| / |D| (−).
    pub rel_error: f64,
    /// Blade contacts whose kernel support (±3 w about the contact point) leaves the grid in ξ
    /// or z; the check is exact only when this is 0.
    pub contacts_outside: usize,
}

/// Results of a blade run.
#[derive(Clone, Debug, Serialize)]
pub struct BladeResult {
    /// The settings.
    pub setup: BladeTest,
    /// Particles.
    pub particles: usize,
    /// Mean particle diameter (m).
    pub d_mean: f64,
    /// Settled fill height h₀ (mean top of the highest 5 % of z + r, m).
    pub fill_height: f64,
    /// Mean platen stress over the second half of the servo hold (Pa).
    pub sigma_c_reached: f64,
    /// Bed surface height before the cut (same measure as `fill_height`, m).
    pub bed_height: f64,
    /// Solid fraction of the bed before the cut, V_s / (L W h) (−).
    pub bed_solid_fraction: f64,
    /// Blade thickness along x, from the STL (m).
    pub blade_thickness: f64,
    /// Height of the blade's lower edge above the floor during the cut (m).
    pub blade_tip_z: f64,
    /// Mean drag D_x over the steady window (N, positive: the blade pushes the bed along +x).
    pub drag_mean: f64,
    /// Standard deviation of D_x over the steady window (N).
    pub drag_std: f64,
    /// Mean vertical force on the material D_z over the steady window (N).
    pub drag_z_mean: f64,
    /// Mean drag over the blade's wetted area, D_x / (width · blade_depth) (Pa).
    pub drag_stress: f64,
    /// Work done by the blade on the material over the whole cut (J).
    pub work_total: f64,
    /// Work over the steady window (J).
    pub work_steady: f64,
    /// Work per swept volume in the steady window, W / (width · depth · travel) (J/m³ = Pa).
    pub specific_energy: f64,
    /// CG check of each snapshot of the steady window.
    pub cg_checks: Vec<CgCheck>,
    /// Largest relative error of the CG check (−).
    pub cg_max_rel_error: f64,
    /// Mean over the steady snapshots of the x component of Σ t V (blade contacts only, N).
    pub cg_mean_tx: f64,
    /// Snapshots in the time average.
    pub snapshots: usize,
    /// Steps of the whole run.
    pub steps: u64,
    /// Wall-clock seconds of the stages: fill, consolidation (incl. unloading and relax), cut
    /// (incl. coarse-graining).
    pub wall_seconds: [f64; 3],
    /// The force time series of the cut.
    #[serde(skip)]
    pub rows: Vec<ForceRow>,
    /// Time-averaged fields in the blade frame (ξ = x − x_front, y averaged, lab z), all walls.
    #[serde(skip)]
    pub fields: Option<Fields>,
}

/// Triangles of a closed box-shaped blade: x ∈ [−thickness, 0] (front face at x = 0),
/// y ∈ [y_lo, y_hi], z ∈ [0, height] (m), outward winding, 12 triangles.
pub fn blade_triangles(thickness: f64, y_lo: f64, y_hi: f64, height: f64) -> Vec<[Vec3; 3]> {
    let lo = Vec3::new(-thickness, y_lo, 0.0);
    let hi = Vec3::new(0.0, y_hi, height);
    let v = |i: u8| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    quads
        .iter()
        .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
        .collect()
}

fn clone_law(l: &dyn ContactLawConfig) -> anyhow::Result<Box<dyn ContactLawConfig>> {
    let t = toml::to_string(l).context("law")?;
    toml::from_str(&t).context("law")
}

/// Mean height of the top 5 % of (z + r) (m).
fn surface_height(p: &Particles) -> f64 {
    let mut tops: Vec<f64> = (0..p.len()).map(|k| p.pos[k].z + p.radius[k]).collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = (tops.len() / 20).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

fn platen_mut(sim: &mut Simulation) -> anyhow::Result<&mut PlatenWall> {
    sim.walls[PLATEN]
        .as_any_mut()
        .and_then(|a| a.downcast_mut::<PlatenWall>())
        .context("blade: wall 3 is not a platen")
}

fn blade_mut(sim: &mut Simulation) -> anyhow::Result<&mut MeshWall> {
    sim.walls[BLADE]
        .as_any_mut()
        .and_then(|a| a.downcast_mut::<MeshWall>())
        .context("blade: wall 4 is not a mesh")
}

/// Builds the box: floor, end walls, top platen at `platen_z`, blade (front at x = −0.1 d̄,
/// lower edge at z = 0, clear of the bed behind the left wall).
fn build(
    m: &EptMaterial,
    t: &BladeTest,
    blade: &[[Vec3; 3]],
    d: f64,
    particles: Particles,
    platen_z: f64,
    top: f64,
) -> anyhow::Result<Simulation> {
    let domain = Domain::new(
        Vec3::new(-4.0 * d, 0.0, -d),
        Vec3::new(t.length + 2.0 * d, t.width, top),
        [false, true, false],
    );
    let mut b = SimulationBuilder::new(domain);
    let p = &m.particles;
    b.material(Material::new("powder", p.density, p.youngs_modulus, p.poisson_ratio));
    let w = m.walls.clone().unwrap_or(crate::ept::WallSpec {
        youngs_modulus: f64::INFINITY,
        poisson_ratio: 0.3,
    });
    b.material(Material::new("platen", 7800.0, w.youngs_modulus, w.poisson_ratio));
    b.material(Material::new("side", 7800.0, w.youngs_modulus, w.poisson_ratio));
    b.interaction("powder", "powder", clone_law(m.law.as_ref())?);
    b.interaction("powder", "platen", clone_law(m.platen_law.as_deref().unwrap_or(m.law.as_ref()))?);
    b.interaction("powder", "side", clone_law(m.die_law.as_deref().unwrap_or(m.law.as_ref()))?);
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::z(), Vec3::zeros(), 1)?));
    b.wall(Box::new(PlaneWall::new(Vec3::zeros(), Vec3::x(), Vec3::zeros(), 2)?));
    b.wall(Box::new(PlaneWall::new(
        Vec3::new(t.length, 0.0, 0.0),
        -Vec3::x(),
        Vec3::zeros(),
        2,
    )?));
    b.wall(Box::new(PlatenWall::rectangle(
        Vec3::new(0.5 * t.length, 0.5 * t.width, platen_z),
        -Vec3::z(),
        Vec3::x(),
        [t.length + 2.0 * d, t.width + 4.0 * d],
        1,
    )?));
    let shifted: Vec<[Vec3; 3]> = blade.iter().map(|tr| tr.map(|p| p + Vec3::new(-0.1 * d, 0.0, 0.0))).collect();
    b.wall(Box::new(MeshWall::new(shifted, 1)?));
    b.set_particles(particles).gravity(Vec3::new(0.0, 0.0, -m.test.gravity));
    if let Some(dt) = m.test.dt {
        b.dt(dt);
    }
    b.skin(m.test.skin.unwrap_or(0.1 * d));
    b.build()
}

fn stress_on_platen(sim: &Simulation, area: f64) -> f64 {
    dem_geometry::normal_stress(&sim.wall_loads[PLATEN], &(-Vec3::z()), area)
}

/// Σ t V_cell of `f` (N).
fn integrated_t(f: &Fields) -> Vec3 {
    let v = f.grid.cell_volume();
    f.interaction_force.iter().fold(Vec3::zeros(), |a, t| a + t * v)
}

/// Runs the fill, consolidation and cut; writes outputs into `out` if given (see
/// [`write_outputs`]). `progress` prints stage summaries to stderr.
pub fn run(m: &EptMaterial, t: &BladeTest, out: Option<&Path>, progress: bool) -> anyhow::Result<BladeResult> {
    let t0 = Instant::now();
    let blade_tris = dem_geometry::mesh::read_stl(&t.blade_stl.display().to_string())?;
    let (mut blo, mut bhi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for p in blade_tris.iter().flatten() {
        blo = blo.inf(p);
        bhi = bhi.sup(p);
    }
    let thickness = bhi.x - blo.x;
    // ---- 1. fill
    let mut rng = Rng::new(t.seed);
    let radii: Vec<f64> = (0..t.count).map(|_| m.particles.distribution.sample(&mut rng)).collect();
    let n = radii.len() as f64;
    let d = 2.0 * radii.iter().sum::<f64>() / n;
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    if blo.y > -2.0 * d || bhi.y < t.width + 2.0 * d || bhi.x.abs() > 1e-6 * d || blo.z.abs() > 1e-6 * d {
        bail!(
            "blade: {}: the blade must have its front face at x = 0 and lower edge at z = 0 and span y ∈ [{:.2e}, {:.2e}] m; it spans {blo:?} .. {bhi:?}",
            t.blade_stl.display(),
            -2.0 * d,
            t.width + 2.0 * d
        );
    }
    if !(t.steady_from < t.blade_stop && t.blade_stop < t.length - 4.0 * d) {
        bail!("blade: need steady_from < blade_stop < length − 4 d̄");
    }
    let v_solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let area = t.length * t.width;
    let h_fill = v_solid / (t.fill_solid_fraction * area);
    let region = Region::Box {
        lo: [0.0, 0.0, 0.0],
        hi: [t.length, t.width, h_fill],
    };
    let (placed, failed) = place_spheres(&region, &radii, &[], &mut rng, 20_000)?;
    if !failed.is_empty() {
        bail!(
            "blade fill: {} of {} particles found no place; lower `fill_solid_fraction`",
            failed.len(),
            radii.len()
        );
    }
    let mut p = Particles::default();
    push_spheres(&mut p, &placed, 1, m.particles.density, 0, Vec3::zeros());
    let top = h_fill + 4.0 * d;
    let mut sim = build(m, t, &blade_tris, d, p, h_fill + 2.0 * rmax + d, top)?;
    // the coarse-grained stress fields read every pair's force
    sim.record_pair_forces = true;
    let dt = sim.dt;
    let m_mean = v_solid * m.particles.density / n;
    let ke_ref = n * m_mean * m.test.gravity * d;
    let t_fall = (2.0 * h_fill / m.test.gravity).sqrt();
    loop {
        sim.run(200)?;
        let ke = sim.particles.kinetic_energy();
        if sim.time > t_fall && ke < t.settle_ke * ke_ref {
            break;
        }
        if sim.time > t.max_settle_time {
            tracing::warn!("blade fill: not settled after {:.3} s (E_kin ratio {:.2e})", sim.time, ke / ke_ref);
            break;
        }
    }
    let h0 = surface_height(&sim.particles);
    let t_fill = t0.elapsed().as_secs_f64();
    if progress {
        eprintln!(
            "blade: fill of {} spheres settled at h0 = {:.2} mm after {:.3} s simulated ({t_fill:.1} s)",
            t.count,
            h0 * 1e3,
            sim.time
        );
    }

    // ---- 2. consolidation: platen down at constant speed to σc, servo hold, unloading
    let t1 = Instant::now();
    let ptop = (0..sim.particles.len())
        .map(|k| sim.particles.pos[k].z + sim.particles.radius[k])
        .fold(0.0, f64::max);
    {
        let pl = platen_mut(&mut sim)?;
        let dz = ptop + 0.05 * d - pl.current_centre().z;
        pl.kin.offset.z += dz; // the platen is clear of the bed: move it to just above the top
    }
    sim.force_rebuild = true;
    let v_c = t.consolidation_strain_rate * h0;
    platen_mut(&mut sim)?.kin.motion = Motion::Velocity {
        velocity: [0.0, 0.0, -v_c],
    };
    let max_steps = ((0.9 * h0 / v_c) / dt) as u64 + 1;
    let mut k = 0u64;
    let mut prev: Option<(f64, f64)> = None; // (height, stress) one record_every before
    let mut last = (0.0, 0.0);
    loop {
        sim.step()?;
        k += 1;
        let s = stress_on_platen(&sim, area);
        if k.is_multiple_of(t.record_every) {
            prev = Some(last);
            last = (platen_mut(&mut sim)?.current_centre().z, s);
        }
        if s >= t.sigma_c {
            break;
        }
        if k > max_steps {
            bail!(
                "blade: consolidation did not reach σc = {} Pa before 90 % strain (stress {s:.1} Pa)",
                t.sigma_c
            );
        }
    }
    let h_now = platen_mut(&mut sim)?.current_centre().z;
    let slope = match prev {
        Some((h, s)) if h > h_now => ((t.sigma_c - s) / (h - h_now)).max(t.sigma_c / h0),
        _ => 10.0 * t.sigma_c / h0,
    };
    let tau = 300.0 * dt;
    let servo = ServoConfig {
        direction: [0.0, 0.0, -1.0],
        target_force: None,
        target_stress: Some(t.sigma_c),
        area: Some(area),
        gain: 1.0 / (tau * slope),
        integral_time: Some(3.0 * tau),
        max_velocity: Some(v_c),
        skin_fraction: 0.1,
        start: 0.0,
    };
    {
        let skin = sim.skin;
        let pl = platen_mut(&mut sim)?;
        pl.kin.motion = Motion::Servo(servo);
        pl.kin.integral = 0.0;
        pl.kin.prepare(skin, dt);
    }
    let hold_steps = ((t.hold_time / dt) as u64).max(2 * t.record_every);
    let mut held = Vec::new();
    for s in 0..hold_steps {
        sim.step()?;
        if s >= hold_steps / 2 {
            held.push(stress_on_platen(&sim, area));
        }
    }
    let sigma_c_reached = held.iter().sum::<f64>() / held.len().max(1) as f64;
    platen_mut(&mut sim)?.kin.motion = Motion::Velocity { velocity: [0.0, 0.0, v_c] };
    let mut k = 0u64;
    loop {
        sim.step()?;
        k += 1;
        if stress_on_platen(&sim, area) <= 0.0 {
            break;
        }
        if k > max_steps {
            bail!("blade: unloading did not release the platen");
        }
    }
    {
        let pl = platen_mut(&mut sim)?;
        pl.kin.motion = Motion::Fixed;
        pl.kin.active = false;
    }
    if t.free_end {
        let w = sim.walls[RIGHT]
            .as_any_mut()
            .and_then(|a| a.downcast_mut::<PlaneWall>())
            .context("blade: wall 2 is not a plane")?;
        w.kin.active = false;
    }
    sim.force_rebuild = true;
    sim.run(((t.relax_time / dt) as u64).max(1))?;
    let bed_height = surface_height(&sim.particles);
    let bed_solid_fraction = v_solid / (area * bed_height);
    let t_cons = t1.elapsed().as_secs_f64();
    if progress {
        eprintln!(
            "blade: consolidated to σc = {:.0} Pa (held {:.0} Pa), unloaded; bed h = {:.2} mm, φ = {:.3} ({t_cons:.1} s)",
            t.sigma_c,
            sigma_c_reached,
            bed_height * 1e3,
            bed_solid_fraction
        );
    }

    // ---- 3. cut
    let t2 = Instant::now();
    let tip_z = bed_height - t.blade_depth;
    if tip_z < 2.0 * d {
        bail!(
            "blade: the blade tip would be {:.2e} m above the floor; allowed: ≥ 2 d̄ (reduce blade_depth)",
            tip_z
        );
    }
    let x_start = -0.1 * d;
    {
        let bl = blade_mut(&mut sim)?;
        bl.kin.offset.z = tip_z; // clear of the bed (behind the left wall): raise/lower into place
        bl.kin.motion = Motion::Velocity {
            velocity: [t.blade_speed, 0.0, 0.0],
        };
    }
    sim.force_rebuild = true;
    let x_front = |sim: &mut Simulation| -> anyhow::Result<f64> { Ok(x_start + blade_mut(sim)?.kin.offset.x) };
    let cfg_at = |xf: f64| -> CgConfig {
        let mut c = CgConfig::new(
            Kernel::Gaussian {
                width: t.cg_width,
                cutoff_factor: 3.0,
            },
            [1, 1, 1],
        );
        let nx = ((t.cg_behind + t.cg_ahead) / t.cg_cell).round().max(1.0) as usize;
        // room above the surface for the heap that builds up ahead of the blade
        let z_hi = bed_height + 8.0 * d;
        let nz = (z_hi / t.cg_cell).round().max(1.0) as usize;
        c.cells = [nx, 1, nz];
        c.average = [false, true, false];
        c.lo = Some([-t.cg_behind, 0.0, 0.0]);
        c.hi = Some([t.cg_ahead, t.width, nz as f64 * t.cg_cell]);
        c.frame_offset = [xf, 0.0, 0.0];
        c
    };
    let mut avg = TimeAverage::new(cfg_at(0.0));
    let mut checks = Vec::new();
    let mut rows = Vec::new();
    let mut work = 0.0;
    let mut work_at_steady: Option<f64> = None;
    let mut next_snap = t.steady_from;
    let t_cut0 = sim.time;
    loop {
        sim.step()?;
        let v = blade_mut(&mut sim)?.kin.velocity;
        let f = sim.wall_loads[BLADE].force;
        work += (-f).dot(&v) * dt;
        let xf = x_front(&mut sim)?;
        if xf >= t.steady_from && work_at_steady.is_none() {
            work_at_steady = Some(work);
        }
        if sim.step_count.is_multiple_of(t.record_every) {
            rows.push(ForceRow {
                time: sim.time - t_cut0,
                x_front: xf,
                force_on_blade: f.into(),
                work,
                right_wall_fx: sim.wall_loads[RIGHT].force.x,
            });
        }
        if xf >= next_snap {
            next_snap += t.snapshot_spacing;
            let snap = Snapshot::from_simulation(&sim)?;
            let cfg = cfg_at(xf);
            let mut fl = compute_fields(&snap, &cfg)?;
            // the check: blade contacts only, the same grid
            let mut blade_only = snap.clone();
            blade_only.particles.clear();
            blade_only.pairs.clear();
            blade_only.walls.retain(|w| w.wall as usize == BLADE);
            let tb = integrated_t(&compute_fields(&blade_only, &cfg)?);
            let drag = -f;
            let (lo, hi, c) = (cfg.lo.unwrap_or_default(), cfg.hi.unwrap_or_default(), 3.0 * t.cg_width);
            let contacts_outside = blade_only
                .walls
                .iter()
                .filter(|w| {
                    let (x, z) = (w.point.x - xf, w.point.z);
                    x - c < lo[0] || x + c > hi[0] || z - c < lo[2] || z + c > hi[2]
                })
                .count();
            checks.push(CgCheck {
                x_front: xf,
                integrated_t: tb.into(),
                drag: drag.into(),
                rel_error: (tb - drag).norm() / drag.norm().max(1e-300),
                contacts_outside,
            });
            // frame coordinates: every snapshot's grid is the same in the blade frame
            fl.grid.offset = Vec3::zeros();
            avg.push_fields(&fl)?;
        }
        if xf >= t.blade_stop {
            break;
        }
    }
    let work_steady = work - work_at_steady.unwrap_or(work);
    let fields = avg.finish()?;
    let steady: Vec<&ForceRow> = rows.iter().filter(|r| r.x_front >= t.steady_from).collect();
    let ns = steady.len().max(1) as f64;
    let drag_mean = -steady.iter().map(|r| r.force_on_blade[0]).sum::<f64>() / ns;
    let drag_z_mean = -steady.iter().map(|r| r.force_on_blade[2]).sum::<f64>() / ns;
    let drag_std = (steady.iter().map(|r| (-r.force_on_blade[0] - drag_mean).powi(2)).sum::<f64>() / (ns - 1.0).max(1.0)).sqrt();
    let t_cut = t2.elapsed().as_secs_f64();
    let cg_mean_tx = checks.iter().map(|c| c.integrated_t[0]).sum::<f64>() / checks.len().max(1) as f64;
    let cg_max_rel_error = checks.iter().map(|c| c.rel_error).fold(0.0, f64::max);
    let travel = t.blade_stop - t.steady_from;
    let res = BladeResult {
        setup: t.clone(),
        particles: t.count,
        d_mean: d,
        fill_height: h0,
        sigma_c_reached,
        bed_height,
        bed_solid_fraction,
        blade_thickness: thickness,
        blade_tip_z: tip_z,
        drag_mean,
        drag_std,
        drag_z_mean,
        drag_stress: drag_mean / (t.width * t.blade_depth),
        work_total: work,
        work_steady,
        specific_energy: work_steady / (t.width * t.blade_depth * travel),
        snapshots: fields.snapshots,
        cg_checks: checks,
        cg_max_rel_error,
        cg_mean_tx,
        steps: sim.step_count,
        wall_seconds: [t_fill, t_cons, t_cut],
        rows,
        fields: Some(fields),
    };
    if progress {
        eprintln!(
            "blade: cut to x = {:.1} mm: drag {:.4} ± {:.4} N ({:.0} Pa on the wetted area), work {:.3e} J, CG check max rel. error {:.2e} over {} snapshots ({t_cut:.1} s)",
            t.blade_stop * 1e3,
            res.drag_mean,
            res.drag_std,
            res.drag_stress,
            res.work_total,
            res.cg_max_rel_error,
            res.snapshots
        );
    }
    if let Some(o) = out {
        write_outputs(&res, o)?;
    }
    Ok(res)
}

/// Writes `force.csv` (time series), `blade_fields.vti` (time-averaged fields, blade frame),
/// `blade_fields.csv`, `stress_map.png` (σxx and σxz maps), `force.png` and `summary.json` into
/// `out`.
pub fn write_outputs(r: &BladeResult, out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let mut csv = String::from("time_s,x_front_m,fx_on_blade_n,fy_on_blade_n,fz_on_blade_n,work_j,fx_on_right_wall_n\n");
    for w in &r.rows {
        csv += &format!(
            "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}\n",
            w.time, w.x_front, w.force_on_blade[0], w.force_on_blade[1], w.force_on_blade[2], w.work, w.right_wall_fx
        );
    }
    write_atomic(&out.join("force.csv"), csv.as_bytes())?;
    if let Some(f) = &r.fields {
        dem_analysis::write_fields_vti(f, &out.join("blade_fields.vti"), dem_analysis::VtkFormat::Ascii)?;
        dem_analysis::write_fields_csv(f, &out.join("blade_fields.csv"))?;
        stress_map_png(&out.join("stress_map.png"), f, r)?;
    }
    force_png(&out.join("force.png"), r)?;
    write_atomic(&out.join("summary.json"), serde_json::to_string_pretty(r)?.as_bytes())?;
    Ok(())
}

fn perr<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot: {e:?}")
}

/// Diverging colour map: blue (−1) – white (0) – red (+1).
fn diverging(s: f64) -> RGBColor {
    let s = s.clamp(-1.0, 1.0);
    let mix = |a: f64, b: f64, u: f64| (a + (b - a) * u).round() as u8;
    if s >= 0.0 {
        RGBColor(mix(255.0, 180.0, s), mix(255.0, 20.0, s), mix(255.0, 30.0, s))
    } else {
        RGBColor(mix(255.0, 30.0, -s), mix(255.0, 60.0, -s), mix(255.0, 190.0, -s))
    }
}

/// σxx and σxz maps (kPa, compressive positive) in the blade frame (ξ, z) in mm, masked where
/// the volume fraction is below 0.1, with the blade outline and the bed surface before the cut.
pub fn stress_map_png(path: &Path, f: &Fields, r: &BladeResult) -> anyhow::Result<()> {
    let text = crate::plot::font_ok();
    let g = &f.grid;
    let root = BitMapBackend::new(path, (1100, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let panels = root.split_evenly((2, 1));
    let comps = [((0usize, 0usize), "σxx (kPa), compressive positive"), ((0, 2), "σxz (kPa)")];
    for (area, ((rr, cc), name)) in panels.iter().zip(comps) {
        let vals: Vec<f64> = (0..f.len())
            .map(|c| {
                if f.volume_fraction[c] > 0.1 {
                    f.stress(c)[(rr, cc)] * 1e-3
                } else {
                    f64::NAN
                }
            })
            .collect();
        let mut mags: Vec<f64> = vals.iter().filter(|v| v.is_finite()).map(|v| v.abs()).collect();
        mags.sort_by(|a, b| a.total_cmp(b));
        let vmax = mags.get((mags.len() as f64 * 0.98) as usize).copied().unwrap_or(1.0).max(1e-9);
        let (x0, x1) = (g.lo.x * 1e3, g.hi.x * 1e3);
        let (z0, z1) = (g.lo.z * 1e3, g.hi.z * 1e3);
        let (main, bar) = area.split_horizontally(960);
        let mut b = ChartBuilder::on(&main);
        b.margin(15);
        if text {
            b.caption(
                format!("{name}, blade frame, {} snapshots; colour range ±{vmax:.2} kPa", f.snapshots),
                ("sans-serif", 20),
            )
            .x_label_area_size(40)
            .y_label_area_size(55);
        } else {
            b.x_label_area_size(10).y_label_area_size(10);
        }
        let mut ch = b.build_cartesian_2d(x0..x1, z0..z1).map_err(perr)?;
        let mut mesh = ch.configure_mesh();
        mesh.disable_mesh();
        if text {
            mesh.x_desc("ξ = x − x_blade (mm)").y_desc("z (mm)").label_style(("sans-serif", 14));
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(perr)?;
        let h = g.spacing() * 1e3;
        ch.draw_series((0..f.len()).filter(|c| vals[*c].is_finite()).map(|c| {
            let [i, _, k] = g.ijk(c);
            let (xa, za) = (x0 + i as f64 * h.x, z0 + k as f64 * h.z);
            Rectangle::new([(xa, za), (xa + h.x, za + h.z)], diverging(vals[c] / vmax).filled())
        }))
        .map_err(perr)?;
        // blade outline and bed surface
        let (bt, tz) = (r.blade_thickness * 1e3, r.blade_tip_z * 1e3);
        ch.draw_series(std::iter::once(Rectangle::new([(-bt, tz), (0.0, z1)], BLACK.mix(0.6).filled())))
            .map_err(perr)?;
        let hb = r.bed_height * 1e3;
        ch.draw_series(std::iter::once(PathElement::new(vec![(x0, hb), (x1, hb)], BLACK.stroke_width(1))))
            .map_err(perr)?;
        // colour bar
        let mut cb = ChartBuilder::on(&bar);
        cb.margin_top(40).margin_bottom(55).margin_right(10);
        if text {
            cb.y_label_area_size(70);
        }
        let mut cbc = cb.build_cartesian_2d(0.0..1.0, -vmax..vmax).map_err(perr)?;
        let mut cm = cbc.configure_mesh();
        cm.disable_mesh().disable_x_axis();
        if text {
            cm.y_label_style(("sans-serif", 14));
        } else {
            cm.disable_y_axis();
        }
        cm.draw().map_err(perr)?;
        let nseg = 100;
        cbc.draw_series((0..nseg).map(|s| {
            let a = -vmax + 2.0 * vmax * s as f64 / nseg as f64;
            let bb = a + 2.0 * vmax / nseg as f64;
            Rectangle::new([(0.0, a), (1.0, bb)], diverging((a + bb) / (2.0 * vmax)).filled())
        }))
        .map_err(perr)?;
    }
    root.present().map_err(perr)?;
    Ok(())
}

/// Drag D_x = −F_x (N) against the blade position (mm), with the steady window marked.
pub fn force_png(path: &Path, r: &BladeResult) -> anyhow::Result<()> {
    let text = crate::plot::font_ok();
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let xs: Vec<(f64, f64)> = r.rows.iter().map(|w| (w.x_front * 1e3, -w.force_on_blade[0])).collect();
    let ymax = xs.iter().map(|p| p.1).fold(1e-9, f64::max) * 1.1;
    let ymin = xs.iter().map(|p| p.1).fold(0.0, f64::min);
    let x1 = r.setup.blade_stop * 1e3;
    let mut b = ChartBuilder::on(&root);
    b.margin(20);
    if text {
        b.caption("Blade drag D = −F_x on the blade", ("sans-serif", 22))
            .x_label_area_size(45)
            .y_label_area_size(65);
    } else {
        b.x_label_area_size(10).y_label_area_size(10);
    }
    let mut ch = b.build_cartesian_2d(-0.5..x1, ymin..ymax).map_err(perr)?;
    let mut mesh = ch.configure_mesh();
    if text {
        mesh.x_desc("blade front x (mm)").y_desc("drag (N)");
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(perr)?;
    let xs0 = r.setup.steady_from * 1e3;
    ch.draw_series(std::iter::once(Rectangle::new(
        [(xs0, ymin), (x1, ymax)],
        RGBColor(230, 230, 230).filled(),
    )))
    .map_err(perr)?;
    ch.draw_series(LineSeries::new(xs, RGBColor(31, 119, 180).stroke_width(1)))
        .map_err(perr)?;
    ch.draw_series(std::iter::once(PathElement::new(
        vec![(xs0, r.drag_mean), (x1, r.drag_mean)],
        RED.stroke_width(2),
    )))
    .map_err(perr)?;
    root.present().map_err(perr)?;
    Ok(())
}
