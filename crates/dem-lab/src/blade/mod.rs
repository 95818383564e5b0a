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
//! The run is a stage program ([`program`]: the scenario `dem run` executes, with the particle
//! file and the blade's STL beside it; `examples/blade/blade.toml` is that of
//! [`BladeTest::small`]), which [`driver`] runs in `OUT/run/` and reads back, so a blade run
//! can be interrupted and continued, and `dem run` on the written program gives its bits.
//!
//! Recorded: the force on the blade (the runner's monitors, every step), the drag D = −F_blade (the force the
//! blade exerts on the material, positive along +x when the blade pushes the bed), the work
//! W = ∫ D·v dt done by the blade on the material (J, the energy the cut consumes), and
//! coarse-grained fields (`dem-analysis`) in the blade frame ξ = x − x_front(t) (frame offset
//! following the blade), averaged over y (the periodic direction) and over snapshots of the
//! steady part of the cut (blade front in [`steady_from`, `blade_stop`]: the contact dumps of
//! the stage `cut_steady`).
//!
//! Sign conventions: SI units; stresses compressive-positive (dem-analysis, MercuryCG), entry
//! (r, c) = force component r, branch component c; the interaction force density t of
//! dem-analysis is the force per volume the *walls exert on the material*, so ∫ t dV over the
//! blade's contacts equals the drag D = −F_blade.
//!
//! The code: [`geometry`] (the blade mesh), [`program`] (the stage program), [`driver`] (the
//! run and its read-back), [`output`] (files and plots).
//!
//! [`steady_from`]: BladeTest::steady_from
//! [`blade_stop`]: BladeTest::blade_stop
//! [`EptMaterial`]: crate::ept::EptMaterial

pub mod driver;
pub mod geometry;
pub mod output;
pub mod program;

pub use driver::{run, run_until};
pub use geometry::blade_triangles;
pub use output::{force_png, stress_map_png, write_outputs};
pub use program::write_program;

use dem_analysis::Fields;
use serde::Serialize;
use std::path::PathBuf;

/// Wall index of the floor (plane z = 0, normal +z), in the program's order of walls.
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
/// `test.gravity`) comes from an [`EptMaterial`](crate::ept::EptMaterial); `particles.count` is replaced by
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
    /// Force the particles exert on the blade (N), the series' `wall4_f*` columns.
    pub force_on_blade: [f64; 3],
    /// Work done by the blade on the material since the start of the cut, ∫ D·v dt (J), the
    /// trapezoidal integral over the rows (the result's totals integrate every step).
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
    /// Drag D: the sum of the forces of the blade on the particles over its contacts in the
    /// dump (N).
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
    /// The runner's state hash at the end (hex): equal bits give equal hashes.
    pub state_hash: String,
    /// Wall-clock seconds of this call (the run, or only its read-back when it had finished
    /// before).
    pub wall_seconds: f64,
    /// The force time series of the cut.
    #[serde(skip)]
    pub rows: Vec<ForceRow>,
    /// Time-averaged fields in the blade frame (ξ = x − x_front, y averaged, lab z), all walls.
    #[serde(skip)]
    pub fields: Option<Fields>,
}
