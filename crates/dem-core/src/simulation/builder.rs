//! [`SimulationBuilder`]: validates materials, interactions, particles and the time step,
//! then builds a [`Simulation`] with its first neighbour list and forces.

use super::{LawSlot, Simulation};
use crate::material::Material;
use crate::particles::Particles;
use crate::store::{ContactStore, Key};
use crate::timers::Timers;
use crate::wall::{Wall, WallLoad};
use crate::{Domain, Vec3};
use anyhow::{bail, Context};

/// Builds a [`Simulation`], validating materials, interactions and the time step.
pub struct SimulationBuilder {
    domain: Domain,
    materials: Vec<Material>,
    interactions: Vec<(String, String, Box<dyn crate::ContactLawConfig>)>,
    walls: Vec<Box<dyn Wall>>,
    wall_names: Vec<(usize, String)>,
    particles: Particles,
    gravity: Vec3,
    dt: Option<f64>,
    skin: Option<f64>,
    force_dt: bool,
    track_orientation: bool,
    sort_particles: bool,
    hooks: Vec<Box<dyn crate::hook::ForceHook>>,
    excluded: std::collections::BTreeSet<Key>,
    clumps: Vec<PendingClump>,
}

/// A clump to add at build: template, material, x (m), q, v (m/s), ω (rad/s).
struct PendingClump(crate::clump::ClumpTemplate, u16, Vec3, nalgebra::UnitQuaternion<f64>, Vec3, Vec3);

impl SimulationBuilder {
    /// A builder for the box `domain`, no gravity, skin 10 % of the mean diameter.
    pub fn new(domain: Domain) -> Self {
        Self {
            domain,
            materials: Vec::new(),
            interactions: Vec::new(),
            walls: Vec::new(),
            wall_names: Vec::new(),
            particles: Particles::default(),
            gravity: Vec3::zeros(),
            dt: None,
            skin: None,
            force_dt: false,
            track_orientation: true,
            sort_particles: true,
            hooks: Vec::new(),
            excluded: Default::default(),
            clumps: Vec::new(),
        }
    }

    /// Adds a rigid clump of `template`, built with the simulation: as
    /// [`Simulation::add_clump`] (arguments, units and ids alike: member ids follow every
    /// particle id of the builder), but before the default time step and the skin are chosen,
    /// so both account for the members (clumps.md §6). Clumps are numbered in the order of
    /// these calls, starting at 0; the material index is checked by [`build`](Self::build).
    pub fn add_clump(
        &mut self,
        template: &crate::clump::ClumpTemplate,
        material: u16,
        x: Vec3,
        q: nalgebra::UnitQuaternion<f64>,
        v: Vec3,
        omega_world: Vec3,
    ) -> super::ClumpId {
        self.clumps.push(PendingClump(template.clone(), material, x, q, v, omega_world));
        super::ClumpId((self.clumps.len() - 1) as u32)
    }

    /// Adds a force hook (a bond model, a body force); applied from the first force pass on.
    pub fn hook(&mut self, h: Box<dyn crate::hook::ForceHook>) -> &mut Self {
        self.hooks.push(h);
        self
    }

    /// Excludes the pair of stable ids (a, b) from the contact laws (e.g. bonded at start).
    pub fn exclude_pair(&mut self, a: u64, b: u64) -> &mut Self {
        self.excluded.insert((a.min(b), a.max(b)));
        self
    }

    /// Adds a material; returns its index.
    pub fn material(&mut self, m: Material) -> u16 {
        self.materials.push(m);
        (self.materials.len() - 1) as u16
    }

    /// Index of a material by name.
    pub fn material_index(&self, name: &str) -> Option<u16> {
        self.materials.iter().position(|m| m.name == name).map(|k| k as u16)
    }

    /// Declares the contact law between two materials (by name; order does not matter).
    pub fn interaction(&mut self, a: &str, b: &str, law: Box<dyn crate::ContactLawConfig>) -> &mut Self {
        self.interactions.push((a.to_string(), b.to_string(), law));
        self
    }

    /// Adds a wall.
    pub fn wall(&mut self, w: Box<dyn Wall>) -> &mut Self {
        self.walls.push(w);
        self
    }

    /// Names wall `index` (the order of [`wall`](Self::wall) calls), so stage programs can
    /// find it ([`Simulation::wall_index`]). Names must be unique and non-empty; checked by
    /// [`build`](Self::build).
    pub fn name_wall(&mut self, index: usize, name: &str) -> &mut Self {
        self.wall_names.push((index, name.to_string()));
        self
    }

    /// Adds a wall and returns its typed handle, for [`Simulation::wall`] and
    /// [`Simulation::wall_mut`].
    pub fn add_wall<T: Wall + 'static>(&mut self, w: T) -> crate::WallId<T> {
        self.walls.push(Box::new(w));
        crate::WallId::new(self.walls.len() - 1)
    }

    /// Adds a force hook and returns its typed handle, for [`Simulation::hook`] and
    /// [`Simulation::hook_mut`].
    pub fn add_hook<T: crate::hook::ForceHook + 'static>(&mut self, h: T) -> crate::HookId<T> {
        self.hooks.push(Box::new(h));
        crate::HookId::new(self.hooks.len() - 1)
    }

    /// Mutable access to the particles to add.
    pub fn particles_mut(&mut self) -> &mut Particles {
        &mut self.particles
    }

    /// Replaces the particles.
    pub fn set_particles(&mut self, p: Particles) -> &mut Self {
        self.particles = p;
        self
    }

    /// Gravitational acceleration (m/s²).
    pub fn gravity(&mut self, g: Vec3) -> &mut Self {
        self.gravity = g;
        self
    }

    /// Time step (s). Default: 0.2 of the stability limit.
    pub fn dt(&mut self, dt: f64) -> &mut Self {
        self.dt = Some(dt);
        self
    }

    /// Accept a time step above the stability limit.
    pub fn force_dt(&mut self, yes: bool) -> &mut Self {
        self.force_dt = yes;
        self
    }

    /// Neighbour skin (m).
    pub fn skin(&mut self, s: f64) -> &mut Self {
        self.skin = Some(s);
        self
    }

    /// Integrate orientations (default true).
    pub fn track_orientation(&mut self, yes: bool) -> &mut Self {
        self.track_orientation = yes;
        self
    }

    /// Re-sort particles by cell at rebuilds (default true).
    pub fn sort_particles(&mut self, yes: bool) -> &mut Self {
        self.sort_particles = yes;
        self
    }

    /// Validates everything and builds the simulation (with its first neighbour list and forces).
    pub fn build(mut self) -> anyhow::Result<Simulation> {
        self.domain.validate()?;
        if self.materials.is_empty() {
            bail!("no materials defined");
        }
        for m in &self.materials {
            m.validate()?;
        }
        let nm = self.materials.len();
        let mut clumps = Vec::new();
        for PendingClump(t, m, x, q, v, w) in std::mem::take(&mut self.clumps) {
            super::clumps::push_clump(&mut self.particles, &mut clumps, nm, &t, m, x, q, v, w)?;
        }
        let p = &self.particles;
        let mut seen = std::collections::HashSet::new();
        for k in 0..p.len() {
            let r = p.radius[k];
            if !(r > 0.0 && r.is_finite()) {
                bail!("particle id {}: radius = {r} m; allowed: a finite value > 0", p.id[k]);
            }
            if p.mass[k].is_nan() || p.mass[k] <= 0.0 {
                bail!("particle id {}: mass = {} kg; allowed: > 0", p.id[k], p.mass[k]);
            }
            if p.material[k] as usize >= nm {
                bail!("particle id {}: material index {} out of range (0..{nm})", p.id[k], p.material[k]);
            }
            if !p.pos[k].iter().all(|c| c.is_finite()) {
                bail!("particle id {}: position is not finite", p.id[k]);
            }
            if !seen.insert(p.id[k]) {
                bail!("particle id {} appears twice; ids must be unique", p.id[k]);
            }
        }
        let mut law_of = vec![None; nm * nm];
        let mut laws = Vec::new();
        for (a, b, cfg) in self.interactions {
            let ia = self
                .materials
                .iter()
                .position(|m| m.name == a)
                .with_context(|| format!("interaction: unknown material `{a}`"))?;
            let ib = self
                .materials
                .iter()
                .position(|m| m.name == b)
                .with_context(|| format!("interaction: unknown material `{b}`"))?;
            if law_of[ia * nm + ib].is_some() {
                bail!("interaction between `{a}` and `{b}` is defined twice");
            }
            cfg.validate().with_context(|| format!("interaction `{a}`-`{b}`"))?;
            let model = cfg
                .build(&self.materials[ia], &self.materials[ib])
                .with_context(|| format!("interaction `{a}`-`{b}`"))?;
            let stride = model.history_len();
            let l = laws.len() as u16;
            law_of[ia * nm + ib] = Some(l);
            law_of[ib * nm + ia] = Some(l);
            laws.push(LawSlot {
                model,
                materials: (ia.min(ib) as u16, ia.max(ib) as u16),
                pair_range: 0..0,
                pairs: ContactStore::new(stride),
                wall_contacts: Vec::new(),
                walls: ContactStore::new(stride),
                wall_points: Vec::new(),
                wall_particles: Vec::new(),
                wall_out: Vec::new(),
                first: Vec::new(),
            });
        }
        for (k, w) in self.walls.iter().enumerate() {
            if w.material() as usize >= nm {
                bail!("wall {k}: material index {} out of range", w.material());
            }
        }
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let r_mean = if p.is_empty() {
            0.0
        } else {
            p.radius.iter().sum::<f64>() / p.len() as f64
        };
        let skin = self.skin.unwrap_or(0.2 * r_mean);
        if !(skin >= 0.0 && skin.is_finite()) {
            bail!("skin = {skin} m; allowed: a finite value ≥ 0");
        }
        let max_range = laws.iter().map(|l: &LawSlot| l.model.range()).fold(0.0, f64::max);
        let n_walls = self.walls.len();
        let mut wall_names = vec![String::new(); n_walls];
        for (k, name) in self.wall_names {
            if k >= n_walls {
                bail!("wall name `{name}` given to wall {k}, but there are {n_walls} walls");
            }
            if name.is_empty() {
                bail!("wall {k}: an empty name; allowed: a non-empty name");
            }
            if let Some(j) = wall_names.iter().position(|n| *n == name) {
                bail!("walls {j} and {k} are both named `{name}`; names must be unique");
            }
            wall_names[k] = name;
        }
        let mut sim = Simulation {
            particles: self.particles,
            domain: self.domain,
            materials: self.materials,
            laws,
            law_of,
            walls: self.walls,
            wall_names,
            wall_loads: vec![WallLoad::default(); n_walls],
            gravity: self.gravity,
            dt: 0.0,
            time: 0.0,
            step_count: 0,
            skin,
            track_orientation: self.track_orientation,
            sort_particles: self.sort_particles,
            timers: Timers::default(),
            force_rebuild: false,
            rebuild_every_step: false,
            hooks: self.hooks,
            excluded: self.excluded,
            x_build: Vec::new(),
            wall_moved: 0.0,
            pairs: Vec::new(),
            record_pair_forces: false,
            pair_out: Vec::new(),
            pair_out_valid: false,
            max_range,
            r_max,
            pos_rad: Vec::new(),
            kin: Vec::new(),
            acc: Vec::new(),
            scratch: Default::default(),
            lost_policy: Default::default(),
            lost_reported: 0,
            max_step_fraction: 0.5,
            initial_overlap: None,
            clumps,
            clump_start: Vec::new(),
            clump_members: Vec::new(),
            clump_arms: Vec::new(),
            clump_arms_valid: false,
        };
        let (mut limit, mut by) = sim.stability_limit();
        for h in &sim.hooks {
            let l = h.max_time_step(&sim.particles);
            if l < limit {
                limit = l;
                by = format!("force hook `{}`", h.name());
            }
        }
        let dt = match self.dt {
            Some(dt) => dt,
            None if limit.is_finite() => 0.2 * limit,
            None => bail!("dt: no time step given and no contact law to derive one from"),
        };
        if !(dt > 0.0 && dt.is_finite()) {
            bail!("dt = {dt} s; allowed: a finite value > 0");
        }
        if dt > limit && !self.force_dt {
            bail!(
                "dt = {dt:.4e} s is above the stability limit {limit:.4e} s set by {by}; \
                 allowed: dt ≤ {limit:.4e} s (recommended 0.1-0.3 of it), or force it explicitly"
            );
        }
        sim.dt = dt;
        for w in sim.walls.iter_mut() {
            w.prepare(sim.skin, dt);
        }
        sim.rebuild()?;
        sim.initial_overlap = sim.largest_overlap();
        sim.refresh_forces()?;
        Ok(sim)
    }
}
