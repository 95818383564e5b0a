//! Particle templates, insertion during the run and deletion regions: `[[template]]`,
//! `[[insertion]]` and `[[deletion]]`.
//!
//! ```toml
//! [[template]]                      # a particle kind: a material and a size distribution
//! name = "sand"
//! material = "glass"
//! psd = { basis = "mass", passing = [[1.0e-3, 0.0], [1.4e-3, 0.5], [2.0e-3, 1.0]] }
//! # or: psd = { basis = "number", fractions = [[1.0e-3, 0.5], [2.0e-3, 0.5]] }
//! # or: diameter = 1.5e-3           # m, one size
//!
//! [[insertion]]                     # LIGGGHTS fix insert/rate/region, an EDEM dynamic factory
//! name = "feed"
//! template = "sand"
//! region = { shape = "box", lo = [0.0, 0.0, 0.04], hi = [0.02, 0.02, 0.05] }
//! mass_rate = 0.02                  # kg/s (or number_rate = 5000, particles/s)
//! start = 0.0                       # s
//! end = 0.2                         # s
//! velocity = [0.0, 0.0, -0.5]       # m/s
//! every = 100                       # steps between insertion batches
//!
//! [[deletion]]                      # an outlet: particles whose centre is inside are removed
//! region = { shape = "box", lo = [0.0, 0.0, 0.0], hi = [0.004, 0.004, 0.003] }
//! start = 0.3                       # s (default 0); end = ... (default: never)
//! ```
//!
//! Decisions, for users coming from LIGGGHTS or EDEM:
//! - **Sizes are diameters** (m) in a template, as sieve analyses and EDEM give them (the
//!   `[[particles]]` keys `radius` and `radius_range` stay radii).
//! - **A PSD must say its basis**; there is no default. `basis = "mass"` means the fraction of
//!   the *mass* (equal density: volume) below a size: `passing = [[d, F], ...]` is a
//!   cumulative-passing curve as a sieve analysis gives it (F from 0 at the smallest size to 1
//!   at the largest, linear in d between rows), `fractions = [[d, w], ...]` the mass fraction
//!   of each of a few discrete sizes (LIGGGHTS `particledistribution/discrete` weights
//!   templates by mass the same way). Particles are still drawn one at a time, by number: the
//!   number density is n(d) ∝ m(d)/d³, so that the drawn masses follow the curve (within an
//!   interval of a mass table the number density falls as d⁻³). `basis = "number"` means
//!   fractions of the particle count (EDEM's "by number").
//! - **A source inserts at a stated rate over a window**: `mass_rate` (kg/s) or `number_rate`
//!   (1/s), from `start` to `end` (s, simulated time). Every `every` steps (default 100) a batch
//!   draws the particles whose time has come and places them at random in the `region` (whole
//!   spheres inside, no overlap with any particle or wall); one more batch at the first step at
//!   or after `end` brings the total to `mass_rate × (end − start)` (plus at most one particle).
//!   A particle that finds no free place in `max_attempts` tries (default 100, at most 10⁵;
//!   2·10⁵ tries per batch in all) is kept and retried first at the next batch; when 1000 (or
//!   twice a batch's worth) are waiting, the region is full: drawing stops, a warning says so,
//!   and the readings show the rate achieved. Nothing loops without bound.
//! - **Results** go to `summary.json` `readings`: `NAME_inserted_mass` (kg),
//!   `NAME_inserted_count`, and once the window has closed `NAME_mass_rate` (kg/s, mass
//!   inserted by `end` over the window); a deletion region `NAME_deleted_mass` (kg) and
//!   `NAME_deleted_count`. Default names: `insertion0`, ..., `deletion0`, ...
//! - **Determinism**: a batch's random numbers are seeded by the source's `seed` and the step
//!   number, and what a source has done so far (masses, counts, the particles still waiting,
//!   the next particle id) is force-hook state in the checkpoint, so a resumed run inserts the
//!   same particles with the same bits. New particles get ids above every id so far, never
//!   reused after a deletion.

// Key paths are built with `at![...]` (a Vec) and passed as slices.
#![allow(clippy::useless_vec)]

use super::{finite3, fmt3, ScenarioFile};
use crate::at;
use crate::locate::{suggest, ScenarioError, Seg, Source};
use dem_core::guard::check_particle_count;
use dem_core::{Domain, Vec3};
use dem_geometry::insertion::{sphere_volume, Basis, Rate, RateSource, Region, SizeDistribution};
use serde::Deserialize;
use std::collections::HashMap;

/// `[[template]]`: a named particle kind, a material and a size distribution (diameters, m).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct TemplateSpec {
    /// Name used by `[[insertion]]` tables; non-empty, unique.
    pub name: String,
    /// Material name (the particles' density is the material's, kg/m³).
    pub material: String,
    /// One diameter (m), > 0; or give `psd`.
    #[serde(default)]
    pub diameter: Option<f64>,
    /// A particle size distribution (diameters, m); or give `diameter`.
    #[serde(default)]
    pub psd: Option<PsdSpec>,
    /// The particle shape (default a sphere): a rigid clump `{ kind = "paired" | "chain" |
    /// "tetra" | "spheres", ... }` whose member diameter is the template's size (see
    /// [`shape`]).
    #[serde(default)]
    pub shape: Option<shape::ShapeSpec>,
    /// Mass properties of a clump: `"exact"` (default) or `"sum"`.
    #[serde(default)]
    pub mass_properties: Option<String>,
}

/// `psd = { basis, passing | fractions }`: a particle size distribution in diameters (m).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct PsdSpec {
    /// `"mass"` (fractions of the mass below or at a size) or `"number"` (of the particle
    /// count); required.
    #[serde(default)]
    pub basis: Option<String>,
    /// Cumulative passing curve: rows `[diameter (m), fraction passing (-)]`, diameters
    /// strictly increasing, fractions non-decreasing from 0 to 1; linear in d between rows.
    #[serde(default)]
    pub passing: Option<Vec<[f64; 2]>>,
    /// Discrete sizes: rows `[diameter (m), fraction (-)]`, distinct diameters, fractions ≥ 0
    /// summing to 1.
    #[serde(default)]
    pub fractions: Option<Vec<[f64; 2]>>,
}

/// `[[insertion]]`: particles of a template poured into a region at a rate over a window.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct InsertionSpec {
    /// Name for readings and messages (default `insertion<index>`); unique.
    #[serde(default)]
    pub name: Option<String>,
    /// The `[[template]]` whose particles are inserted.
    pub template: String,
    /// Where particles appear: `{ shape = "box", lo, hi }` or `{ shape = "cylinder", centre,
    /// axis, radius, height }` (m), inside the domain.
    pub region: Region,
    /// Mass rate (kg/s), > 0; or give `number_rate`.
    #[serde(default)]
    pub mass_rate: Option<f64>,
    /// Number rate (particles/s), > 0; or give `mass_rate`.
    #[serde(default)]
    pub number_rate: Option<f64>,
    /// Start of the window (s), ≥ 0; default 0.
    #[serde(default)]
    pub start: f64,
    /// End of the window (s), > start; required.
    pub end: Option<f64>,
    /// Velocity of the inserted particles (m/s); default at rest.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Steps between insertion batches, ≥ 1; default 100.
    #[serde(default)]
    pub every: Option<u64>,
    /// Placement attempts per particle per batch, ≥ 1; default 100.
    #[serde(default)]
    pub max_attempts: Option<u64>,
    /// Seed of this source (default: the scenario `seed` + 1000 + index).
    #[serde(default)]
    pub seed: Option<u64>,
}

/// `[[deletion]]`: particles whose centre lies in the region are removed (an outlet).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct DeletionSpec {
    /// Name for readings and messages (default `deletion<index>`); unique.
    #[serde(default)]
    pub name: Option<String>,
    /// The region (m), as for `[[insertion]]`; it may reach outside the domain.
    pub region: Region,
    /// Active from this time (s), ≥ 0; default 0.
    #[serde(default)]
    pub start: f64,
    /// Active until this time (s), > start; default: to the end of the run.
    #[serde(default)]
    pub end: Option<f64>,
}

/// A validated template.
#[derive(Clone, Debug)]
pub struct Template {
    /// Its name.
    pub name: String,
    /// Material index.
    pub material: u16,
    /// Density of the material (kg/m³).
    pub density: f64,
    /// Radius distribution (m), sampled by number (of a clump: the member size radius d/2).
    pub distribution: SizeDistribution,
    /// The clump shape, `None` for spheres.
    pub clump: Option<shape::ClumpKind>,
}

/// A validated insertion source.
#[derive(Clone, Debug)]
pub struct Insertion {
    /// Its name (readings `NAME_inserted_mass`, ...).
    pub name: String,
    /// Index of its template.
    pub template: usize,
    /// Material index of its particles.
    pub material: u16,
    /// Initial velocity (m/s).
    pub velocity: Vec3,
    /// The rate source (radii, region, rate, window, batches; `max_pending` automatic).
    pub source: RateSource,
}

/// A validated deletion region.
#[derive(Clone, Debug)]
pub struct Deletion {
    /// Its name (readings `NAME_deleted_mass`, ...).
    pub name: String,
    /// The region.
    pub region: Region,
    /// Active from (s).
    pub start: f64,
    /// Active until (s; ∞: always).
    pub end: f64,
}

/// Everything the scenario inserts and deletes during the run.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    /// Templates, in file order.
    pub templates: Vec<Template>,
    /// Insertion sources, in file order.
    pub insertions: Vec<Insertion>,
    /// Deletion regions, in file order.
    pub deletions: Vec<Deletion>,
}

const BASES: [&str; 2] = ["mass", "number"];

fn positive(src: &Source, p: Vec<Seg>, key: &str, v: f64, unit: &str) -> Result<(), ScenarioError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(src.error_at(&p, format!("key `{key}` = {v} {unit}; allowed: a finite value > 0")))
    }
}

/// The radius distribution of template `i` (sizes in the file are diameters).
fn distribution(src: &Source, t: &TemplateSpec, i: usize) -> Result<SizeDistribution, ScenarioError> {
    let p = |k: &str| at!["template", i, k];
    // explicit clump members without a size: taken as given (size: the first member's)
    if let (None, None, Some(shape::ShapeSpec::Spheres { members })) = (t.diameter, &t.psd, &t.shape) {
        if let Some(m0) = members.first() {
            return Ok(SizeDistribution::Constant { radius: m0[3] });
        }
    }
    match (t.diameter, &t.psd) {
        (Some(_), Some(_)) => Err(src.error_at(&p("psd"), "keys `diameter` and `psd` are both given; allowed: one of them")),
        (None, None) => Err(src.error_at(
            &at!["template", i],
            format!(
                "template[{i}] (`{}`): give `diameter` (m) or `psd = {{ basis = \"mass\", passing = [[d, F], ...] }}`",
                t.name
            ),
        )),
        (Some(d), None) => {
            positive(src, p("diameter"), "diameter", d, "m")?;
            Ok(SizeDistribution::Constant { radius: 0.5 * d })
        }
        (None, Some(psd)) => {
            let pp = |k: &str| at!["template", i, "psd", k];
            let basis = match psd.basis.as_deref() {
                Some("mass") => Basis::Mass,
                Some("number") => Basis::Number,
                Some(other) => {
                    let hint = suggest(other, BASES).map(|s| format!("; did you mean `{s}`?")).unwrap_or_default();
                    return Err(src.error_at(
                        &pp("basis"),
                        format!("key `basis` = \"{other}\"; allowed: \"mass\" (fractions of the mass) or \"number\" (of the particle count){hint}"),
                    ));
                }
                None => {
                    return Err(src.error_at(
                        &at!["template", i, "psd"],
                        "key `psd`: no `basis`; allowed: basis = \"mass\" (the fraction of the mass below a size, as a sieve analysis \
                         gives it) or basis = \"number\" (the fraction of the particle count)",
                    ))
                }
            };
            let rows =
                match (&psd.passing, &psd.fractions) {
                    (Some(_), Some(_)) => {
                        return Err(src.error_at(
                            &pp("fractions"),
                            "keys `passing` and `fractions` are both given; allowed: one of them",
                        ))
                    }
                    (None, None) => return Err(src.error_at(
                        &at!["template", i, "psd"],
                        "key `psd`: give `passing = [[d, F], ...]` (cumulative) or `fractions = [[d, w], ...]` (discrete sizes), d in m",
                    )),
                    (Some(r), None) => ("passing", r),
                    (None, Some(r)) => ("fractions", r),
                };
            let (key, rows) = rows;
            let need = if key == "passing" { 2 } else { 1 };
            if rows.len() < need {
                return Err(src.error_at(
                    &pp(key),
                    format!(
                        "key `{key}` has {} row(s); allowed: at least {need} rows [diameter (m), fraction]",
                        rows.len()
                    ),
                ));
            }
            for (k, [d, f]) in rows.iter().enumerate() {
                if !(*d > 0.0 && d.is_finite()) {
                    return Err(src.error_at(
                        &at!["template", i, "psd", key, k],
                        format!("key `{key}`: row {k} has diameter {d} m; allowed: finite values > 0"),
                    ));
                }
                if !(*f >= 0.0 && *f <= 1.0) {
                    return Err(src.error_at(
                        &at!["template", i, "psd", key, k],
                        format!("key `{key}`: row {k} has fraction {f}; allowed: 0 ≤ fraction ≤ 1 (fractions, not percentages)"),
                    ));
                }
                if k > 0 && *d <= rows[k - 1][0] {
                    return Err(src.error_at(
                        &at!["template", i, "psd", key, k],
                        format!(
                            "key `{key}`: row {k} has diameter {d} m ≤ {} m of the row before; allowed: strictly increasing diameters",
                            rows[k - 1][0]
                        ),
                    ));
                }
            }
            let radii: Vec<f64> = rows.iter().map(|r| 0.5 * r[0]).collect();
            let fr: Vec<f64> = rows.iter().map(|r| r[1]).collect();
            if key == "passing" {
                if let Some(k) = (1..fr.len()).find(|&k| fr[k] < fr[k - 1]) {
                    return Err(src.error_at(
                        &at!["template", i, "psd", key, k],
                        format!(
                            "key `passing`: row {k} passes {} < {} of the row before; allowed: a non-decreasing cumulative curve",
                            fr[k],
                            fr[k - 1]
                        ),
                    ));
                }
                let (first, last) = (fr[0], fr[fr.len() - 1]);
                if first != 0.0 || (last - 1.0).abs() > 1e-6 {
                    return Err(src.error_at(
                        &pp("passing"),
                        format!(
                            "key `passing` runs from {first} to {last}; allowed: a cumulative curve from 0 at the smallest diameter to 1 at the \
                             largest (add a row [d_min, 0.0] below the finest size and [d_max, 1.0] above the coarsest)"
                        ),
                    ));
                }
                Ok(SizeDistribution::CumulativePassing { radii, passing: fr, basis })
            } else {
                let sum: f64 = fr.iter().sum();
                if (sum - 1.0).abs() > 1e-6 {
                    return Err(src.error_at(
                        &pp("fractions"),
                        format!("key `fractions`: the fractions sum to {sum}; allowed: a sum of 1"),
                    ));
                }
                Ok(SizeDistribution::Discrete { radii, weights: fr, basis })
            }
        }
    }
}

/// A name given to an insertion or deletion, checked: non-empty, unique among both.
fn name_of(
    src: &Source,
    table: &str,
    i: usize,
    given: &Option<String>,
    seen: &mut HashMap<String, String>,
) -> Result<String, ScenarioError> {
    let name = given.clone().unwrap_or_else(|| format!("{table}{i}"));
    if name.trim().is_empty() || name.contains([',', '\n', '"']) {
        return Err(src.error_at(
            &at![table, i, "name"],
            format!("key `name` = {name:?}; allowed: a non-empty name without commas or quotes, unique among insertions and deletions"),
        ));
    }
    if let Some(other) = seen.insert(name.clone(), format!("{table}[{i}]")) {
        return Err(src.error_at(
            &at![table, i, "name"],
            format!("key `name` = \"{name}\" is already the name of {other}; allowed: a name unique among insertions and deletions"),
        ));
    }
    Ok(name)
}

fn check_region(src: &Source, table: &str, i: usize, region: &Region) -> Result<(), ScenarioError> {
    region
        .validate()
        .map_err(|e| src.error_at(&at![table, i, "region"], format!("key `region`: {e:#}")))
}

fn check_window(src: &Source, table: &str, i: usize, start: f64, end: Option<f64>) -> Result<(), ScenarioError> {
    if !(start >= 0.0 && start.is_finite()) {
        return Err(src.error_at(
            &at![table, i, "start"],
            format!("key `start` = {start} s; allowed: a finite time ≥ 0"),
        ));
    }
    if let Some(e) = end {
        if !(e > start && e.is_finite()) {
            return Err(src.error_at(
                &at![table, i, "end"],
                format!("key `end` = {e} s; allowed: a finite time > start = {start} s"),
            ));
        }
    }
    Ok(())
}

/// Validates the templates, insertions and deletions (templates unused by any insertion are
/// checked too). `None` when the scenario has none of them.
pub(super) fn plan(
    src: &Source,
    spec: &ScenarioFile,
    domain: &Domain,
    mat_index: &HashMap<String, u16>,
) -> Result<Option<Plan>, ScenarioError> {
    if spec.templates.is_empty() && spec.insertions.is_empty() && spec.deletions.is_empty() {
        return Ok(None);
    }
    let names: Vec<&str> = spec.materials.iter().map(|m| m.name.as_str()).collect();
    let mut plan = Plan::default();
    for (i, t) in spec.templates.iter().enumerate() {
        if t.name.trim().is_empty() {
            return Err(src.error_at(
                &at!["template", i, "name"],
                "key `name` is empty; allowed: a non-empty name, unique among the templates",
            ));
        }
        if let Some(j) = plan.templates.iter().position(|u| u.name == t.name) {
            return Err(src.error_at(
                &at!["template", i, "name"],
                format!(
                    "key `name` = \"{}\" is already the name of template[{j}]; allowed: a name unique among the templates",
                    t.name
                ),
            ));
        }
        let Some(&material) = mat_index.get(&t.material) else {
            let hint = suggest(&t.material, names.iter().copied())
                .map(|x| format!("; did you mean `{x}`?"))
                .unwrap_or_default();
            return Err(src.error_at(
                &at!["template", i, "material"],
                format!("key `material`: unknown material `{}`{hint}", t.material),
            ));
        };
        let density = spec.materials[material as usize].density;
        let clump = shape::validate(src, i, t.shape.as_ref(), t.mass_properties.as_deref(), density)?;
        let distribution = distribution(src, t, i)?;
        distribution
            .validate()
            .map_err(|e| src.error_at(&at!["template", i], format!("template[{i}] (`{}`): {e:#}", t.name)))?;
        plan.templates.push(Template {
            name: t.name.clone(),
            material,
            density,
            distribution,
            clump,
        });
    }
    let mut seen = HashMap::new();
    let mut expected = 0.0;
    for (i, s) in spec.insertions.iter().enumerate() {
        let p = |k: &str| at!["insertion", i, k];
        let name = name_of(src, "insertion", i, &s.name, &mut seen)?;
        let Some(template) = plan.templates.iter().position(|t| t.name == s.template) else {
            let known: Vec<&str> = plan.templates.iter().map(|t| t.name.as_str()).collect();
            let hint = suggest(&s.template, known.iter().copied())
                .map(|x| format!("; did you mean `{x}`?"))
                .unwrap_or_default();
            let list = if known.is_empty() {
                "none: add a [[template]] table".to_string()
            } else {
                known.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
            };
            return Err(src.error_at(
                &p("template"),
                format!("key `template`: unknown template `{}`; defined templates: {list}{hint}", s.template),
            ));
        };
        let t = &plan.templates[template];
        check_region(src, "insertion", i, &s.region)?;
        let (lo, hi) = s.region.bounds();
        if let Some(a) = (0..3).find(|&a| lo[a] < domain.lo[a] || hi[a] > domain.hi[a]) {
            return Err(src.error_at(
                &p("region"),
                format!(
                    "key `region`: the region spans [{:e}, {:e}] m on axis {}, outside the domain [{}, {}] m; allowed: inside the domain",
                    lo[a],
                    hi[a],
                    ["x", "y", "z"][a],
                    domain.lo[a],
                    domain.hi[a]
                ),
            ));
        }
        // a clump is placed as its bounding sphere, at the mass of the clump
        let (placed, density) = match &t.clump {
            Some(c) => (c.bounding(&t.distribution), t.density * c.fill),
            None => (t.distribution.clone(), t.density),
        };
        let rmax = placed.max_radius();
        if !s.region.fits(rmax) {
            return Err(src.error_at(
                &p("region"),
                format!("key `region` is too small for the largest particle of template `{}` (diameter {:e} m); allowed: a region that holds it", t.name, 2.0 * rmax),
            ));
        }
        let rate = match (s.mass_rate, s.number_rate) {
            (Some(_), Some(_)) => {
                return Err(src.error_at(
                    &p("number_rate"),
                    "keys `mass_rate` and `number_rate` are both given; allowed: one of them",
                ))
            }
            (None, None) => {
                return Err(src.error_at(
                    &at!["insertion", i],
                    format!("insertion[{i}] (`{name}`): give `mass_rate` (kg/s) or `number_rate` (particles/s)"),
                ))
            }
            (Some(r), None) => {
                positive(src, p("mass_rate"), "mass_rate", r, "kg/s")?;
                Rate::Mass(r)
            }
            (None, Some(r)) => {
                positive(src, p("number_rate"), "number_rate", r, "particles/s")?;
                Rate::Number(r)
            }
        };
        let Some(end) = s.end else {
            return Err(src.error_at(
                &at!["insertion", i],
                format!("insertion[{i}] (`{name}`): no `end`; give the end of the insertion window (s, > start)"),
            ));
        };
        check_window(src, "insertion", i, s.start, Some(end))?;
        if !finite3(&s.velocity) {
            return Err(src.error_at(
                &p("velocity"),
                format!("key `velocity` = {}; allowed: finite (m/s)", fmt3(&s.velocity)),
            ));
        }
        let every = s.every.unwrap_or(100);
        if every == 0 {
            return Err(src.error_at(&p("every"), "key `every` = 0; allowed: ≥ 1 (steps between insertion batches)"));
        }
        let attempts = s.max_attempts.unwrap_or(100);
        if !(1..=100_000).contains(&attempts) {
            return Err(src.error_at(
                &p("max_attempts"),
                format!("key `max_attempts` = {attempts}; allowed: 1 to 100000 (placement tries per particle per batch)"),
            ));
        }
        let source = RateSource {
            region: s.region.clone(),
            distribution: placed,
            density,
            rate,
            start: s.start,
            end,
            every,
            max_attempts: attempts as usize,
            max_pending: 0,
            seed: s.seed.unwrap_or(spec.seed.wrapping_add(1000 + i as u64)),
        };
        source
            .validate()
            .map_err(|e| src.error_at(&at!["insertion", i], format!("insertion[{i}] (`{name}`): {e:#}")))?;
        let n = source.expected_count() * t.clump.as_ref().map_or(1.0, |c| c.members as f64);
        expected += n;
        let key = if s.mass_rate.is_some() { "mass_rate" } else { "number_rate" };
        check_particle_count(expected, &format!("insertion[{i}] (`{name}`) over its window")).map_err(|m| {
            src.error_at(
                &p(key),
                format!("key `{key}`: about {n:.0} particles over [{}, {end}] s: {m}", s.start),
            )
        })?;
        plan.insertions.push(Insertion {
            name,
            template,
            material: t.material,
            velocity: Vec3::from(s.velocity),
            source,
        });
    }
    for (i, d) in spec.deletions.iter().enumerate() {
        let name = name_of(src, "deletion", i, &d.name, &mut seen)?;
        check_region(src, "deletion", i, &d.region)?;
        check_window(src, "deletion", i, d.start, d.end)?;
        plan.deletions.push(Deletion {
            name,
            region: d.region.clone(),
            start: d.start,
            end: d.end.unwrap_or(f64::INFINITY),
        });
    }
    Ok(Some(plan))
}

impl Plan {
    /// Materials of the particles the insertions add.
    pub fn materials(&self) -> impl Iterator<Item = u16> + '_ {
        self.insertions.iter().map(|s| s.material)
    }

    /// Expected number of particles all insertions add over their windows.
    pub fn expected_count(&self) -> f64 {
        self.insertions.iter().map(|s| s.source.expected_count()).sum()
    }

    /// Number-mean radius (m) of the inserted particles, weighted by the expected counts (0
    /// without insertions): the default skin of a scenario that starts empty is 0.2 × this.
    pub fn mean_radius(&self) -> f64 {
        let (mut n, mut r) = (0.0, 0.0);
        for s in &self.insertions {
            let d = &self.templates[s.template].distribution;
            let m: f64 = (0..256).map(|k| d.quantile((k as f64 + 0.5) / 256.0)).sum::<f64>() / 256.0;
            let c = s.source.expected_count().max(1.0);
            n += c;
            r += c * m;
        }
        if n > 0.0 {
            r / n
        } else {
            0.0
        }
    }

    /// The largest stable time step (s) for the smallest particle of every inserted template,
    /// over the laws its material meets, and what sets it (∞ when none).
    pub(super) fn time_step_limit(
        &self,
        src: &Source,
        spec: &ScenarioFile,
        mat_index: &HashMap<String, u16>,
    ) -> Result<(f64, String), ScenarioError> {
        let mut best = (f64::INFINITY, String::new());
        for (i, it) in spec.interactions.iter().enumerate() {
            let Some(law) = &it.law else { continue };
            let (Some(&a), Some(&b)) = (mat_index.get(&it.materials[0]), mat_index.get(&it.materials[1])) else {
                continue;
            };
            let model = law
                .build(&spec.materials[a as usize], &spec.materials[b as usize])
                .map_err(|e| src.error_at(&at!["interaction", i, "law"], format!("key `law`: {e:#}")))?;
            for s in &self.insertions {
                if s.material != a && s.material != b {
                    continue;
                }
                let t = &self.templates[s.template];
                let r = t.distribution.min_radius();
                // a clump member: its smallest member and the contact lower-bound mass (§6)
                let (r, m) = match &t.clump {
                    Some(c) => (r * c.min_radius, c.lower_bound * r.powi(3)),
                    None => (r, t.density * sphere_volume(r)),
                };
                let lim = model.max_time_step(r, m);
                if lim < best.0 {
                    best = (
                        lim,
                        format!(
                            "{} between `{}` and `{}` for the smallest particle of template `{}` (diameter {:e} m)",
                            model.name(),
                            it.materials[0],
                            it.materials[1],
                            t.name,
                            2.0 * r
                        ),
                    );
                }
            }
        }
        Ok(best)
    }
}

pub mod shape;

#[cfg(test)]
mod tests;
