//! The scenario file as written: the tables and keys that serde reads (every table denies
//! unknown keys); [`super::build`] turns them into a simulation.

use super::plan::{OutputSpec, StageSpec};
use super::{insertion, particles};
use dem_core::{ContactLawConfig, Material, WallConfig};
use serde::Deserialize;

/// The scenario file as written (see the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Free text describing the scenario.
    #[serde(default)]
    pub description: Option<String>,
    /// The simulation box.
    pub domain: DomainSpec,
    /// Gravitational acceleration (m/s²); default no gravity.
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Time step (s); default 0.2 × the stability limit of the stiffest law.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Accept a `dt` above the stability limit (default false).
    #[serde(default)]
    pub force_dt: bool,
    /// Neighbour-list skin (m), ≥ 0; default 0.2 × the mean radius.
    #[serde(default)]
    pub skin: Option<f64>,
    /// Cundall's local damping coefficient α in [0, 1) on every particle's force and torque
    /// (default none): for quasi-static loading and relaxation, not for dynamics.
    #[serde(default)]
    pub local_damping: Option<f64>,
    /// Seed of the particle generators (default 0); a `[[particles]]` table may override it.
    #[serde(default)]
    pub seed: u64,
    /// Materials of particles and walls.
    #[serde(rename = "material", default)]
    pub materials: Vec<Material>,
    /// Contact laws by material pair.
    #[serde(rename = "interaction", default)]
    pub interactions: Vec<InteractionSpec>,
    /// Walls (`type` selects the wall type, see `dem models`).
    #[serde(rename = "wall", default)]
    pub walls: Vec<Box<dyn WallConfig>>,
    /// Particle sources, in order.
    #[serde(rename = "particles", default)]
    pub particles: Vec<ParticleSource>,
    /// Particle templates (material and size distribution) for `[[insertion]]`.
    #[serde(rename = "template", default)]
    pub templates: Vec<insertion::TemplateSpec>,
    /// Insertion sources during the run.
    #[serde(rename = "insertion", default)]
    pub insertions: Vec<insertion::InsertionSpec>,
    /// Deletion regions during the run.
    #[serde(rename = "deletion", default)]
    pub deletions: Vec<insertion::DeletionSpec>,
    /// Bond models (`type` selects the model, see `dem models`), attached after the particles
    /// are generated, in order.
    #[serde(rename = "bond", default)]
    pub bonds: Vec<Box<dyn dem_core::BondConfig>>,
    /// Stages, run in order.
    #[serde(rename = "stage", default)]
    pub stages: Vec<StageSpec>,
    /// Output files and their intervals.
    #[serde(default)]
    pub output: OutputSpec,
}

/// `[domain]`: the box.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner (m).
    pub lo: [f64; 3],
    /// Upper corner (m); hi > lo on every axis.
    pub hi: [f64; 3],
    /// Periodicity per axis (default none).
    #[serde(default)]
    pub periodic: [bool; 3],
    /// Particles outside a non-periodic axis: `"warn"` (default), `"remove"` or `"stop"`.
    #[serde(default)]
    pub lost_particles: Option<String>,
}

/// `[[interaction]]`: the contact law between two materials (order does not matter), or
/// `interact = false` to declare that they never touch (see [`super::pairs`]).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteractionSpec {
    /// The two material names.
    pub materials: [String; 2],
    /// The law, `{ type = "hertz_mindlin", ... }` (see `dem models`); required unless
    /// `interact = false`.
    #[serde(default)]
    pub law: Option<Box<dyn ContactLawConfig>>,
    /// `false`: the two materials do not touch (no law). Default true.
    #[serde(default)]
    pub interact: Option<bool>,
}

/// `[[particles]]`: one source of particles; exactly one of `file`, `lattice`, `random`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ParticleSource {
    /// Material name.
    pub material: String,
    /// CSV file `id,x,y,z[,r]` (m), relative to the scenario file; `#` lines and a header
    /// line starting with `id` are skipped.
    #[serde(default)]
    pub file: Option<String>,
    /// Simple cubic lattice in a box.
    #[serde(default)]
    pub lattice: Option<LatticeSpec>,
    /// Random sequential insertion in a box (no overlaps).
    #[serde(default)]
    pub random: Option<RandomSpec>,
    /// Radius (m), > 0 (for a CSV file: of the rows without an `r` column).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Uniform radius distribution [r_min, r_max] (m), 0 < r_min ≤ r_max.
    #[serde(default)]
    pub radius_range: Option<[f64; 2]>,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Initial angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Seed of this source's generator (default: the scenario `seed` plus the source index).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Id of the first generated particle (default: one more than the largest id so far).
    #[serde(default)]
    pub first_id: Option<u64>,
    /// Largest overlap accepted with these particles, as a fraction of the smaller radius, in
    /// [0, 0.5] (default 0; settled beds from other codes may need 0.01).
    #[serde(default)]
    pub max_overlap: f64,
    /// Fixed particles (default false): infinite mass and inertia, so forces do not move
    /// them; they keep their initial `velocity` and `angular_velocity` (LIGGGHTS `fix freeze`
    /// with zero velocity, a moving anchor otherwise). A clamped beam end, a rigid support.
    #[serde(default)]
    pub fixed: bool,
    /// Constant external force on each particle of this source (N), added in every step.
    #[serde(default)]
    pub force: Option<[f64; 3]>,
    /// Constant external torque on each particle of this source (N·m, world frame).
    #[serde(default)]
    pub torque: Option<[f64; 3]>,
}

/// `lattice = { ... }`: simple cubic sites filling a box.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    /// Lower corner of the box (m).
    pub lo: [f64; 3],
    /// Upper corner of the box (m).
    pub hi: [f64; 3],
    /// Site spacing (m), ≥ 2 r_max; default 2.1 r_max.
    #[serde(default)]
    pub spacing: Option<f64>,
    /// Number of particles (default: every site of the box); a whole number, `2e3` accepted.
    #[serde(default, deserialize_with = "particles::de_opt_count")]
    pub count: Option<usize>,
}

/// `random = { ... }`: random sequential insertion in a box.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// Lower corner of the box (m).
    pub lo: [f64; 3],
    /// Upper corner of the box (m).
    pub hi: [f64; 3],
    /// Number of particles, ≥ 1; a whole number, `2e3` accepted.
    #[serde(deserialize_with = "particles::de_count")]
    pub count: usize,
    /// Attempts per particle before giving up (default 1000).
    #[serde(default)]
    pub max_attempts: Option<u64>,
    /// Draw all radii first and insert the largest first (default false: each radius is
    /// drawn just before its particle is placed). Reaches a higher solid fraction before the
    /// insertion jams, as large spheres find room before the small ones fill the gaps; the
    /// radii are the same distribution, drawn in another order of the generator.
    #[serde(default)]
    pub largest_first: bool,
}
