//! The Edinburgh Powder Tester (EPT) uniaxial test, simulated (ept.md §5.1).
//!
//! One run, for one consolidation stress σc and one seed:
//!
//! 1. **fill**: `count` spheres inserted at random (no overlaps) into the die above a pedestal
//!    at a loose solid fraction, then settled under gravity until E_kin < `settle_ke` · N m g d̄;
//!    fill porosity η_f = 1 − V_s/(A h₀), with h₀ the mean top height (z + r) of the highest 5 %
//!    of the particles (a robust surface height for rough cohesive fills);
//! 2. **confined consolidation**: the top platen descends at the strain rate
//!    `consolidation_strain_rate` · h₀ until the platen stress reaches σc, then a PI servo holds
//!    σc for `hold_time`; the die wall's radial stress gives K₀ = σ_h/σ_v;
//! 3. **unloading**: the platen rises at the same strain rate until its stress falls to zero;
//!    recovered strain and bulk plasticity λ_b = ε_p/ε_max;
//! 4. **die removal**: the die slides down past the pedestal at `die_speed` (the Edinburgh
//!    model), then the sample relaxes for `relax_time`;
//! 5. **unconfined compression**: the platen descends at `unconfined_strain_rate` · h past the
//!    peak of σ = F/A (smoothed over `smooth` records); σu, strain at peak, and at the peak the
//!    coordination number Z, porosity η = 1 − V_s/(A h) and the mean contact pull-off force.
//!
//! All stresses are compressive-positive (Pa); strains are engineering strains (−), positive in
//! compression; A is the die cross-section. The sweep ([`run_sweep`]) fills once per seed and
//! reuses the settled fill for every σc (a built copy of the filled state), running (σc, seed)
//! pairs in parallel.
//!
//! ## Safety of the test and of its results
//!
//! - **Validation before work** ([`material`], [`plan`]): every key of the material file is
//!   range-checked, the time step is checked against the stability limit of a trial tester,
//!   the particle count against the memory limit, and every stage gets a finite step bound
//!   (at most [`plan::MAX_STAGE_STEPS`]); errors are located at `file:line:column` and name the
//!   key and its allowed range.
//! - **Stoppable** ([`Stop`]): every stage loop polls a stop flag every [`POLL_STEPS`] steps; a
//!   stopped sweep writes the flow-function points of its finished runs ([`SweepState`]).
//! - **Continued** ([`store`]): each finished run is stored atomically in `out/runs/` at once;
//!   a sweep into a folder holding stored runs of the same material reuses them and computes
//!   only the rest, giving a `flow_function.csv` byte-identical to an uninterrupted sweep. A
//!   folder holding a complete sweep is re-read: nothing is recomputed (delete `out/runs/` to
//!   recompute).
//! - **Atomic files** ([`output`]): every file is written through a temporary and a rename.

mod locate;
pub mod material;
pub mod output;
pub mod plan;
pub mod stages;
pub mod store;
pub mod sweep;
mod tester;

pub use material::{EptMaterial, EptTest, ParticleSpec, WallSpec};
pub use output::{write_atomic, write_outputs};
pub use stages::{fill, run_from_fill, RunResult, Stop, Stopped, POLL_STEPS};
pub use sweep::{linear_fit, run_sweep, run_sweep_until, FlowPoint, LineProgress, Progress, Sweep, SweepState};
pub use tester::Row;
