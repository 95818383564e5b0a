//! The Edinburgh Powder Tester (EPT) uniaxial test, simulated (ept.md §5.1).
//!
//! One run, for one consolidation stress σc and one seed:
//!
//! 1. **fill** (the `fill` stage of [`program`](mod@program)): `count` spheres inserted at random (no overlaps) into the die above a
//!    pedestal at a loose solid fraction, then settled under gravity until E_kin <
//!    `settle_ke` · N m̄ g d̄ or, the criterion cohesive fills reach, until the mean particle
//!    displacement over 500 steps is below `settle_displacement` · r̄ (an unsettled fill is
//!    flagged and warned about). Fill porosity η_f = 1 − V_s/(A h₀) and bulk density
//!    ρ_b = M/(A h₀), with h₀ the mean top height (z + r) of the highest 5 % of the particles,
//!    are measured on the settled state, and **that state is what the run continues**: the
//!    whole simulation is copied (particles with velocities, contact history — plastic
//!    overlaps, adhesion, tangential springs, rolling torques —, neighbour lists, walls), not
//!    rebuilt from the particles, so the bed does not re-settle. With `particles.shape` the
//!    particles are rigid clumps (e.g. Thakur's paired spheres), inserted by the program's
//!    `[[insertion]]` at step 0 and read at their union mass and volume (the decisions are in
//!    [`program`](mod@program));
//! 2. **confined consolidation**: the top platen, lowered at rest to just above the bed,
//!    descends at the strain rate `consolidation_strain_rate` · h₀ (or, with
//!    `consolidation_inertial_number` = I*, at the rate I* √(σc/ρ_p)/d̄ chosen per σc so that
//!    every consolidation is equally quasi-static) until the platen stress
//!    reaches σc, then a PI servo holds σc for `hold_time`; the die wall's radial stress gives
//!    K₀ = σ_h/σ_v;
//! 3. **unloading**: the platen rises at the same strain rate until its stress falls to zero;
//!    recovered strain and bulk plasticity λ_b = ε_p/ε_max;
//! 4. **die removal**: the die slides down past the pedestal at `die_speed` (the Edinburgh
//!    model), then the sample relaxes for `relax_time`;
//! 5. **unconfined compression**: the platen descends at `unconfined_strain_rate` · h until σu
//!    is decided and passed by `post_peak_strain`, or to `max_unconfined_strain`. The curve
//!    σ = F/A is smoothed over a strain window (`smooth_strain`) and read four ways
//!    ([`reading`], ept.md §5.4): the **first peak** (a running maximum followed by a drop of
//!    `peak_drop` within `peak_drop_strain`), the **plateau onset** (where the tangent modulus
//!    first falls below `plateau_modulus_fraction` of the steepest loading modulus), the
//!    **plateau stress** (the mean smoothed stress over `plateau_strain` from the onset) and the
//!    **global maximum** (the old reading). **σu**, the flow-function value, is the first peak
//!    of a brittle curve (one at most `peak_drop_strain` past the onset after which the mean
//!    stress over `plateau_strain` is at least `softening_drop` lower) — the peak a tester
//!    reads — and otherwise (`no_peak`: a ductile plateau, perhaps with a stress-chain
//!    fluctuation reported as its first peak) the plateau stress, the stress at which the
//!    sample flows; each reading is reported with its strain.
//!    A run whose global maximum sits at the strain cap is flagged (`max_at_strain_cap`) and
//!    warned about. At the σu reading: the coordination number Z, porosity
//!    η = 1 − V_s/(A h) and the mean contact pull-off force.
//!
//! **Quasi-static control**: each platen-driven stage reports its inertial number
//! I = γ̇ d̄ √(ρ_p/p) (γ̇ = v/h the platen's true strain rate, d̄ the mean diameter, ρ_p the
//! particle density, p the stress of the stage's reading: σc in consolidation and unloading, σu
//! in unconfined compression; [`reading`]); above `max_inertial_number` (default 10⁻³) the run
//! is not `quasi_static` and gets a warning naming the strain rate that would pass.
//!
//! **Pictures** ([`output`], [`pictures`], [`bed_fields`]): the flow function with its seed
//! spread and the Jenike classes, the unconfined stress–strain curves, the compressibility
//! curves (σv against bulk density, loading and unloading), and from the contact dumps of the
//! first seed's runs (`test.pictures`) the coarse-grained stress profile with height after
//! consolidation and the shear-strain increment across the σu reading on a vertical slice.
//! The **rate check** ([`rate_check`], `dem ept --rate-check`) repeats the sweep with every
//! stage speed halved and compares σu per σc.
//!
//! All stresses are compressive-positive (Pa); strains are engineering strains (−), positive in
//! compression; A is the die cross-section. The sweep ([`run_sweep`]) fills once per seed and
//! runs every σc of that seed from a copy of the same settled simulation, running (σc, seed)
//! pairs in parallel. Every run's warnings are in its result, in `summary.json` (per run and
//! collected under `"warnings"`) and in the log.
//!
//! ## Safety of the test and of its results
//!
//! - **Validation before work** ([`material`], [`plan`]): every key of the material file is
//!   range-checked, the time step is checked against the stability limit of a trial tester,
//!   the particle count against the memory limit, and every stage gets a finite step bound
//!   (at most [`plan::MAX_STAGE_STEPS`]); errors are located at `file:line:column` and name the
//!   key and its allowed range.
//! - **Stoppable**: every run is a stage program of the scenario runner, which polls the stop
//!   flag between steps and checkpoints before it stops; a stopped sweep writes the flow-function points of its finished runs ([`SweepState`]).
//! - **Continued** ([`store`]): each finished run is stored atomically in `out/runs/` at once;
//!   a sweep into a folder holding stored runs of the same material reuses them and computes
//!   only the rest, giving a `flow_function.csv` byte-identical to an uninterrupted sweep. A
//!   folder holding a complete sweep is re-read: nothing is recomputed (delete `out/runs/` to
//!   recompute).
//! - **Atomic files** ([`output`]): every file is written through a temporary and a rename.

pub mod bed_fields;
pub mod fan_out;
pub(crate) mod locate;
pub mod material;
pub mod output;
pub mod peak;
pub mod pictures;
pub mod plan;
pub mod point;
pub mod program;
pub mod rate_check;
pub mod reading;
pub mod store;
pub mod sweep;
mod tester;

pub use material::{EptMaterial, EptTest, ParticleSpec, WallSpec};
pub use output::{write_atomic, write_outputs};
pub use peak::SmoothedPeakPassed;
pub use point::{read_run, run_point, write_program, PointOutcome, RunResult, PROGRAM_FILE};
pub use program::{program, Program};
pub use reading::{inertial_number, Reading, ReadingConfig};
pub use sweep::{linear_fit, mean_std, run_sweep, run_sweep_on, run_sweep_until, FlowPoint, LineProgress, Progress, Sweep, SweepState};
pub use tester::Row;
