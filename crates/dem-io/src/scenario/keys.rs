//! The scenario key reference: every key with its table, unit, default and meaning, printed
//! by `dem models --markdown` (docs/models.md).

/// Every scenario key: (table, key, unit, default, meaning). Printed by `dem models --markdown`.
pub const KEYS: &[(&str, &str, &str, &str, &str)] = &[
    ("(top level)", "description", "-", "none", "free text describing the scenario"),
    ("(top level)", "gravity", "m/s²", "[0, 0, 0]", "gravitational acceleration"),
    (
        "(top level)",
        "dt",
        "s",
        "0.2 × stability limit",
        "time step; refused above the stability limit unless `force_dt`",
    ),
    ("(top level)", "force_dt", "-", "false", "accept a `dt` above the stability limit"),
    ("(top level)", "skin", "m", "0.2 × mean radius", "neighbour-list skin, ≥ 0"),
    ("(top level)", "seed", "-", "0", "seed of the particle generators"),
    (
        "(top level)",
        "local_damping",
        "-",
        "none",
        "Cundall's local damping α in [0, 1) on every force and torque component (F ← F − α|F| sgn v): quasi-static \
         loading and relaxation only, it is not a physical dissipation",
    ),
    ("[domain]", "lo", "m", "required", "lower corner [x, y, z]"),
    ("[domain]", "hi", "m", "required", "upper corner; hi > lo on every axis"),
    (
        "[domain]",
        "periodic",
        "-",
        "[false, false, false]",
        "periodicity per axis; a periodic axis must be ≥ 3 interaction cells long",
    ),
    (
        "[domain]",
        "lost_particles",
        "-",
        "\"warn\"",
        "particles found outside a non-periodic axis of the box: `\"warn\"` keeps them and reports the count and first ids, \
         `\"remove\"` deletes them (reported), `\"stop\"` ends the run with an error",
    ),
    (
        "[[material]]",
        "name",
        "-",
        "required",
        "name used by interactions, walls and particles",
    ),
    ("[[material]]", "density", "kg/m³", "2500", "density, > 0"),
    (
        "[[material]]",
        "youngs_modulus",
        "Pa",
        "required",
        "Young's modulus E > 0 (`inf`: rigid)",
    ),
    ("[[material]]", "poisson_ratio", "-", "required", "Poisson's ratio, −1 < ν < 0.5"),
    (
        "[[interaction]]",
        "materials",
        "-",
        "required",
        "the two material names, [\"a\", \"b\"]",
    ),
    (
        "[[interaction]]",
        "law",
        "-",
        "required unless `interact = false`",
        "contact law `{ type = \"...\", ... }`; see the contact laws below. Every pair of particle materials, and every \
         particle material with every wall material, needs an `[[interaction]]`: a law, or `interact = false`",
    ),
    (
        "[[interaction]]",
        "interact",
        "-",
        "true",
        "`false` (and no `law`): the two materials are declared not to touch; without this a pair with no law is an error",
    ),
    (
        "[[wall]]",
        "type",
        "-",
        "required",
        "wall type; see the walls below (other keys are the wall's parameters; a relative `file` is resolved against the \
         scenario file's folder)",
    ),
    ("[[particles]]", "material", "-", "required", "material name"),
    (
        "[[particles]]",
        "file",
        "-",
        "-",
        "CSV `id,x,y,z[,r]` (m) relative to the scenario; `#` lines and an `id,...` header skipped",
    ),
    (
        "[[particles]]",
        "lattice",
        "-",
        "-",
        "`{ lo, hi, spacing = 2.1 r_max, count = all sites }`: simple cubic sites in a box (m); the count is checked against the memory limit",
    ),
    (
        "[[particles]]",
        "random",
        "-",
        "-",
        "`{ lo, hi, count, max_attempts = 1000 }`: random sequential insertion in a box, no overlaps; `count` is a whole number \
         (`2000` or `2e3`), refused above the memory limit (`DEM_MEMORY_LIMIT`, default half the physical memory) with the estimate",
    ),
    (
        "[[particles]]",
        "radius",
        "m",
        "-",
        "radius, > 0 (one of `radius`, `radius_range` for generated particles)",
    ),
    (
        "[[particles]]",
        "radius_range",
        "m",
        "-",
        "uniform radii in [r_min, r_max], 0 < r_min ≤ r_max",
    ),
    ("[[particles]]", "velocity", "m/s", "[0, 0, 0]", "initial velocity"),
    (
        "[[particles]]",
        "angular_velocity",
        "rad/s",
        "[0, 0, 0]",
        "initial angular velocity",
    ),
    (
        "[[particles]]",
        "seed",
        "-",
        "seed + source index",
        "seed of this source's generator",
    ),
    (
        "[[particles]]",
        "first_id",
        "-",
        "largest id so far + 1",
        "id of the first generated particle",
    ),
    (
        "[[particles]]",
        "max_overlap",
        "-",
        "0",
        "accepted overlap as a fraction of the smaller radius, in [0, 0.5]",
    ),
    (
        "[[particles]]",
        "random.largest_first",
        "-",
        "false",
        "draw every radius first and insert the largest first: a higher solid fraction before random insertion jams",
    ),
    (
        "[[particles]]",
        "fixed",
        "-",
        "false",
        "infinite mass and inertia: forces do not move these particles, they keep their initial velocities (a clamp, a support)",
    ),
    (
        "[[particles]]",
        "force",
        "N",
        "none",
        "constant external force on each particle of the source, added in every step (a tip load)",
    ),
    (
        "[[particles]]",
        "torque",
        "N·m",
        "none",
        "constant external torque on each particle of the source (world frame)",
    ),
    (
        "[[template]]",
        "name",
        "-",
        "required",
        "a particle kind (material and size distribution) that `[[insertion]]` tables name; non-empty, unique",
    ),
    ("[[template]]", "material", "-", "required", "material name (the particles' density is the material's)"),
    (
        "[[template]]",
        "diameter",
        "m",
        "-",
        "one diameter, > 0 (give `diameter` or `psd`; template sizes are diameters, `[[particles]]` sizes radii)",
    ),
    (
        "[[template]]",
        "psd.basis",
        "-",
        "required",
        "what the fractions of `psd` count: `\"mass\"` the mass (a sieve analysis: the mass fraction below a size; particles are \
         drawn by number with n(d) ∝ m(d)/d³) or `\"number\"` the particle count; no default",
    ),
    (
        "[[template]]",
        "psd.passing",
        "m, -",
        "-",
        "cumulative passing curve `[[d, F], ...]`: diameters strictly increasing, F non-decreasing from 0 to 1, linear in d \
         between rows",
    ),
    (
        "[[template]]",
        "psd.fractions",
        "m, -",
        "-",
        "discrete sizes `[[d, w], ...]`: distinct increasing diameters, fractions ≥ 0 summing to 1 (LIGGGHTS \
         `particledistribution/discrete` by mass)",
    ),
    (
        "[[template]]",
        "shape",
        "-",
        "a sphere",
        "a rigid clump (multi-sphere particle) whose member diameter d is the template's size: `{ kind = \"paired\", \
         aspect_ratio }` (two spheres, 1 < AR ≤ 2), `{ kind = \"chain\", count, spacing_ratio }` (count ≥ 2 collinear \
         spheres at spacing ratio × d, 0 < ratio ≤ 1), `{ kind = \"tetra\", edge_ratio }` (four spheres, edge ratio × d, \
         0 < ratio ≤ 1, default 1), `{ kind = \"spheres\", members = [[x, y, z, r], ...] }` (m, ≥ 2 connected members, \
         scaled by d / (2 r₀) of the first member; as given without `diameter` and `psd`); inserted with uniformly random \
         orientations, placed as the bounding sphere",
    ),
    (
        "[[template]]",
        "mass_properties",
        "-",
        "\"exact\"",
        "mass properties of a clump: `\"exact\"` (the union of the members, overlaps counted once) or `\"sum\"` (the \
         member masses summed, as many codes do)",
    ),
    (
        "[[insertion]]",
        "name",
        "-",
        "insertion<index>",
        "name for the readings `NAME_inserted_mass` (kg), `NAME_inserted_count`, `NAME_mass_rate` (kg/s, once the window \
         closed); unique among insertions and deletions",
    ),
    ("[[insertion]]", "template", "-", "required", "the `[[template]]` whose particles are inserted"),
    (
        "[[insertion]]",
        "region",
        "m",
        "required",
        "`{ shape = \"box\", lo, hi }` or `{ shape = \"cylinder\", centre, axis, radius, height }` inside the domain; whole \
         particles are placed at random in it, clear of every particle and wall",
    ),
    ("[[insertion]]", "mass_rate", "kg/s", "-", "mass inserted per second, > 0 (give `mass_rate` or `number_rate`)"),
    ("[[insertion]]", "number_rate", "1/s", "-", "particles inserted per second, > 0 (⌊rate × elapsed⌋ due)"),
    ("[[insertion]]", "start", "s", "0", "start of the insertion window, ≥ 0"),
    (
        "[[insertion]]",
        "end",
        "s",
        "required",
        "end of the window, > start; a last batch at the first step at or after it brings the total to rate × (end − start)",
    ),
    ("[[insertion]]", "velocity", "m/s", "[0, 0, 0]", "velocity of the inserted particles"),
    ("[[insertion]]", "every", "-", "100", "steps between insertion batches, ≥ 1"),
    (
        "[[insertion]]",
        "max_attempts",
        "-",
        "100",
        "placement tries per particle per batch, 1 to 10⁵ (and 2·10⁵ per batch in all); a particle that finds no place waits \
         for the next batch (at most 1000 or two batches' worth wait: then the region is full, drawing stops and a warning \
         says so)",
    ),
    ("[[insertion]]", "seed", "-", "seed + 1000 + index", "seed of the source (batches are seeded by it and the step)"),
    (
        "[[deletion]]",
        "name",
        "-",
        "deletion<index>",
        "name for the readings `NAME_deleted_mass` (kg) and `NAME_deleted_count`; unique among insertions and deletions",
    ),
    (
        "[[deletion]]",
        "region",
        "m",
        "required",
        "as for `[[insertion]]`; every free particle (not `fixed`) whose centre is inside is removed, checked after every step",
    ),
    ("[[deletion]]", "start", "s", "0", "active from this time, ≥ 0"),
    ("[[deletion]]", "end", "s", "never", "active until this time, > start"),
    ("[[stage]]", "name", "-", "stage N", "name for reports"),
    (
        "[[stage]]",
        "time",
        "s",
        "-",
        "duration (upper bound); `time` or `steps` is required",
    ),
    ("[[stage]]", "steps", "-", "-", "number of steps (upper bound)"),
    (
        "[[stage]]",
        "kinetic_energy_below",
        "J",
        "-",
        "end early when the kinetic energy is below this",
    ),
    (
        "[[stage]]",
        "kinetic_energy_ratio_below",
        "-",
        "-",
        "end early when the kinetic energy is below this fraction of its peak in the stage, in (0, 1)",
    ),
    (
        "[[stage]]",
        "min_time",
        "s",
        "0",
        "kinetic-energy conditions count only after this time into the stage",
    ),
    ("[[stage]]", "check_every", "-", "100", "steps between kinetic-energy tests"),
    (
        "[[stage]]",
        "until",
        "-",
        "none",
        "stage conditions, `{ NAME = { ... }, ... }` or an array of one-key tables (see Stage conditions); any that holds \
         ends the stage, tested after every step before `steps`, `time` and the kinetic-energy tests",
    ),
    (
        "[[stage]]",
        "on_start",
        "-",
        "[]",
        "actions run in order when the stage starts, `[{ NAME = { ... } }, ...]` (see Stage actions); stage 1's run \
         before the first outputs",
    ),
    (
        "[[stage]]",
        "on_end",
        "-",
        "[]",
        "actions run in order when the stage ends, before the next stage's `on_start`",
    ),
    (
        "[[stage]]",
        "monitor",
        "-",
        "[]",
        "quantities sampled after every step, `[{ name, quantity, wall?, normal?, area?, id? }, ...]` (the keys of the \
         `record` action, plus quantity `wall_power`, W: −F·v of a wall); at the stage's end the readings NAME_mean, \
         NAME_std, NAME_min, NAME_max and NAME_integral (unit × s; for wall_power the work, J)",
    ),
    (
        "[[stage]]",
        "contacts_every",
        "steps",
        "none",
        "contact network and `dem cg` dumps during this stage only: at its start (the step that ended the previous \
         stage) and every N steps into it, ≥ 1",
    ),
    (
        "[[wall]]",
        "name",
        "-",
        "none",
        "name by which stage conditions and actions find the wall; non-empty, unique among the walls",
    ),
    (
        "[[bond]]",
        "type",
        "-",
        "required",
        "bond model (see Bond models); the bonds are created after the particles, between the pairs its creation \
         rule accepts, and their pairs are excluded from the contact laws",
    ),
    (
        "[output]",
        "vtu_every / vtu_interval",
        "steps / s",
        "first and last only",
        "VTU snapshots (particles and walls) with PVD series",
    ),
    (
        "[output]",
        "csv_every / csv_interval",
        "steps / s",
        "100 steps",
        "rows of series.csv (time, kinetic energy, contacts, wall forces)",
    ),
    (
        "[output]",
        "checkpoint_every / checkpoint_interval",
        "steps / s",
        "end and SIGINT/SIGTERM only",
        "checkpoint.ckpt (atomic rewrite)",
    ),
    (
        "[output]",
        "contacts_every / contacts_interval",
        "steps / s",
        "none",
        "the contact network (contacts_SSSSSSSSS.vtu, lines between contacting centres with the normal and tangential \
         force) and the particle and contact dumps `dem cg` reads (cg_particles_SSSSSSSSS.csv, cg_contacts_SSSSSSSSS.csv), \
         also at the last step",
    ),
    ("[output]", "contacts_at_end", "-", "false", "the contact network and `dem cg` dumps at the last step only"),
    (
        "[output]",
        "contacts_history",
        "-",
        "false",
        "the contact laws' history fields (e.g. hertz_mindlin's tangential spring xi_x, xi_y, xi_z, m) as cell arrays          history_<field> of the contact network (0 where a contact's law has no such field)",
    ),
];
