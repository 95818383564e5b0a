//! The command-line syntax: subcommands and their options (clap derive).

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Discrete element simulations of powders and cementitious materials.
#[derive(Parser, Debug)]
#[command(name = "dem", version, about, long_about = None)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Command {
    /// Run a scenario file, writing VTU/PVD snapshots, a CSV series, checkpoints and
    /// summary.json into the output folder.
    Run(RunArgs),
    /// Validate a scenario without running or writing anything: particle count, time step
    /// against the stability limit, estimated cost.
    Check {
        /// The scenario file (TOML).
        scenario: PathBuf,
    },
    /// Continue a run from a checkpoint, bit for bit (or a sweep, a concrete test or a
    /// calibration study from its folder).
    Resume(ResumeArgs),
    /// List every registered contact law, bond model and wall type with its parameters.
    Models {
        /// Print a Markdown reference page (docs/models.md).
        #[arg(long)]
        markdown: bool,
    },
    /// Time the step on the shared benchmark bed; prints one JSON line.
    Bench(BenchCmd),
    /// Simulate the Edinburgh Powder Tester for a material: fill, confined consolidation,
    /// unloading, die removal and unconfined compression for every consolidation stress and
    /// seed; writes flow_function.csv, PNG plots, per-run CSVs, VTU snapshots and summary.json.
    Ept(EptArgs),
    /// The bonded-particle concrete tests of a material file: a cylinder in uniaxial
    /// compression (UCS, E, ν) and a Brazilian disc (σt), each packed, bonded and loaded as a
    /// stage program with checkpoints; writes summary.json, loading-curve CSVs, the
    /// stress-strain plot and the specimen pictures. Stopped runs continue with the same
    /// command or `dem resume OUT`.
    Concrete(ConcreteArgs),
    /// Calibrate contact or bond parameters to measured bulk readings (a flow function and bulk
    /// densities through the virtual powder tester; UCS, σt, E and ν through the concrete
    /// test): a Latin hypercube, then batches of
    /// expected-improvement proposals on a Kriging surrogate, until the fit is within the
    /// measurement noise or the budget is spent; writes evaluations.csv, result.json,
    /// report.md and PNGs. Stopped studies continue with the same command or `--resume DIR`.
    Calibrate(CalibrateArgs),
    /// Coarse-grain snapshot files (particles and contacts CSV) into continuum fields (VTI, CSV,
    /// PNG profiles), as described by a TOML file. Every key and every dump row is checked
    /// before any work (exit 2 naming the file and key, or line and column); the output folders
    /// are created when missing; nothing non-finite is written.
    Cg {
        /// The coarse-graining description (TOML).
        config: PathBuf,
    },
    /// Measure a poured bed or heap from a run's final snapshot: the angle of repose of a heap
    /// on a plate with free edges (a fit of the free-surface height against radius) and the
    /// bulk solid fraction in a sampling region (clumps counted with their union volume).
    Heap(HeapArgs),
}

#[derive(Args, Debug)]
pub(crate) struct HeapArgs {
    /// A `dem run` output folder (its last `particles_SSSSSSSSS.vtu` and the clump table of
    /// that step) or one particle VTU file.
    pub(crate) input: PathBuf,
    /// The clump table (default: `clumps_SSSSSSSSS.csv` of the snapshot's step, when present).
    #[arg(long)]
    pub(crate) clumps: Option<PathBuf>,
    /// Radius of the plate the heap was poured onto (m): measures the angle of repose, and the
    /// solid fraction in the heap's core unless a region is given.
    #[arg(long)]
    pub(crate) plate_radius: Option<f64>,
    /// The plate's top z (m) when the plate is a rough layer of fixed spheres: spheres whose
    /// centre lies below it are left out, and heights are measured from it.
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) plate_z: Option<f64>,
    /// The heap's axis `x,y` (m); default: the mean x, y of the spheres on the plate.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub(crate) centre: Option<Vec<f64>>,
    /// The fit window `f1,f2` of the surface slope, in fractions of the plate radius.
    #[arg(long, value_delimiter = ',', default_value = "0.2,0.8")]
    pub(crate) fit: Vec<f64>,
    /// Radial bin width of the surface profile (m); default two mean sphere diameters.
    #[arg(long)]
    pub(crate) bin_width: Option<f64>,
    /// Azimuthal sectors of the surface profile (the angle's uncertainty is their spread).
    #[arg(long, default_value_t = 8)]
    pub(crate) sectors: usize,
    /// Sampling box `xlo,ylo,zlo,xhi,yhi,zhi` (m) for the solid fraction.
    #[arg(long = "box", value_delimiter = ',', allow_hyphen_values = true, conflicts_with = "cylinder")]
    pub(crate) sample_box: Option<Vec<f64>>,
    /// Sampling cylinder with a vertical axis `x,y,radius,zlo,zhi` (m) for the solid fraction.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub(crate) cylinder: Option<Vec<f64>>,
    /// Lattice spacing of the solid-fraction sampling (m); default the smallest radius / 8.
    #[arg(long)]
    pub(crate) spacing: Option<f64>,
    /// Print the readings as one JSON line.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct EptArgs {
    /// The material and test description (TOML), e.g. examples/ept/material.toml.
    pub(crate) material: PathBuf,
    /// Output folder (default: `<material name>_ept` in the current folder).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Worker threads (default: all cores); runs of the sweep go in parallel.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// No progress output.
    #[arg(long, short)]
    pub(crate) quiet: bool,
    /// Write into a non-empty output folder that holds something else. A folder holding an
    /// interrupted sweep of the same material is continued without it (finished runs in
    /// `OUT/runs/` are kept, the rest computed).
    #[arg(long)]
    pub(crate) force: bool,
    /// Write the stage program of every run (σc, seed) into this folder as a scenario file
    /// `run_sc<σc>_seed<seed>.toml` with its particle file, and stop: `dem run` on one of them
    /// gives the bits of that run of the sweep. Edit them to change the protocol.
    #[arg(long, value_name = "DIR")]
    pub(crate) write_scenario: Option<PathBuf>,
    /// After the sweep, run it again with every stage speed halved (consolidation and
    /// unconfined strain rates, die speed) into `OUT/half_speed/` and compare the mean σu per
    /// σc: `rate_check.csv`, `rate_check.json` (bound 5 %) and a table on stdout.
    #[arg(long)]
    pub(crate) rate_check: bool,
    /// After the sweep, run it again with the particle law's plasticity switched off
    /// (`law.plasticity_ratio = 0`: an elastic, adhesive powder) into `OUT/elastic/` and draw
    /// both flow functions in `plastic_vs_elastic.png` (the seed's plastic/elastic contrast).
    #[arg(long)]
    pub(crate) compare_elastic: bool,
    /// Print the readings as one JSON line on stdout (the flow function, the fit, every run's
    /// σu with its rule and state, and the rate check and elastic reference when they ran),
    /// for a calibration loop; progress and the log go to stderr.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct CalibrateArgs {
    /// The study file (TOML), e.g. examples/calibrate/study.toml (not with --resume).
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    pub(crate) study: Option<PathBuf>,
    /// Output folder, the record of the study (default: `<study name>_calibration`).
    #[arg(long, conflicts_with = "resume")]
    pub(crate) out: Option<PathBuf>,
    /// Continue the study recorded in this folder (its copies of the study and material
    /// files): finished evaluations are read back, stopped ones resume from their checkpoints.
    #[arg(long, value_name = "DIR")]
    pub(crate) resume: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// No progress output.
    #[arg(long, short)]
    pub(crate) quiet: bool,
    /// Print result.json as one JSON line on stdout; the log goes to stderr.
    #[arg(long)]
    pub(crate) json: bool,
    /// Check the study file and its material (every key, each parameter at both bounds) and
    /// stop, running nothing.
    #[arg(long)]
    pub(crate) check: bool,
    /// Write into a non-empty output folder that holds something else than a study of this
    /// study file.
    #[arg(long)]
    pub(crate) force: bool,
}

#[derive(Args, Debug)]
pub(crate) struct ConcreteArgs {
    /// The material file (TOML), e.g. examples/concrete/small.toml.
    pub(crate) material: PathBuf,
    /// Output folder (default: `<material name>_concrete` in the current folder).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// No progress output.
    #[arg(long, short)]
    pub(crate) quiet: bool,
    /// Print the readings as one JSON line on stdout (for a calibration loop); the log goes
    /// to stderr.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write into a non-empty output folder that holds something else than the output of this
    /// material file.
    #[arg(long)]
    pub(crate) force: bool,
}

#[derive(Args, Debug)]
pub(crate) struct RunArgs {
    /// The scenario file (TOML).
    pub(crate) scenario: PathBuf,
    /// Output folder (default: `<scenario name>_out` in the current folder).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// No progress, no timer report; warnings and errors only.
    #[arg(long, short)]
    pub(crate) quiet: bool,
    /// Write into a non-empty output folder that holds something else than this scenario's
    /// output, or start an unfinished run there over: the files dem wrote there (listed in its
    /// manifest.json) are deleted, all others left alone.
    #[arg(long)]
    pub(crate) force: bool,
}

#[derive(Args, Debug)]
pub(crate) struct ResumeArgs {
    /// The checkpoint file (`checkpoint.ckpt` in a run's output folder), a run's output folder
    /// (its `checkpoint.ckpt` is read), or the output folder of an interrupted `dem ept` sweep
    /// (it holds `material.toml`): the sweep is continued; or a `dem calibrate` study folder
    /// (it holds `study.toml`): the study is continued.
    pub(crate) checkpoint: PathBuf,
    /// Output folder (default: the checkpoint's folder).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// No progress, no timer report.
    #[arg(long, short)]
    pub(crate) quiet: bool,
    /// Write into a non-empty folder that holds other output.
    #[arg(long)]
    pub(crate) force: bool,
}

#[derive(Args, Debug)]
pub(crate) struct BenchCmd {
    /// Tiles of the bed in x.
    #[arg(long, default_value_t = 1)]
    pub(crate) nx: usize,
    /// Tiles of the bed in y.
    #[arg(long, default_value_t = 1)]
    pub(crate) ny: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 1000)]
    pub(crate) steps: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    pub(crate) threads: usize,
    /// Untimed warm-up steps.
    #[arg(long, default_value_t = 200)]
    pub(crate) warmup: u64,
    /// Contact law.
    #[arg(long, default_value = "hertz_mindlin", value_parser = ["hertz_mindlin", "eepa"])]
    pub(crate) law: String,
    /// Bed file (CSV id,x,y,z); default: the shared benchmark bed.
    #[arg(long)]
    pub(crate) bed: Option<PathBuf>,
}
