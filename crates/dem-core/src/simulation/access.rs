//! Typed access to walls and hooks, and setters that keep the simulation's invariants.

use super::Simulation;
use crate::handle::{self, DynWallMut, HookId, WallId, WallMut};
use crate::hook::ForceHook;
use crate::wall::Wall;
use anyhow::{bail, Context};
use std::marker::PhantomData;

impl Simulation {
    /// The wall `id` as its concrete type.
    pub fn wall<T: Wall + 'static>(&self, id: WallId<T>) -> anyhow::Result<&T> {
        let w = self
            .walls
            .get(id.index())
            .with_context(|| format!("no wall {} (the simulation has {})", id.index(), self.walls.len()))?;
        match handle::downcast_ref::<T>(w.as_ref()) {
            Some(t) => Ok(t),
            None => bail!("wall {} is a `{}`, not the type of {id:?}", id.index(), w.type_name()),
        }
    }

    /// Mutable access to the wall `id`; the guard re-prepares the wall and schedules a
    /// neighbour rebuild when dropped (see [`crate::handle`]).
    pub fn wall_mut<T: Wall + 'static>(&mut self, id: WallId<T>) -> anyhow::Result<WallMut<'_, T>> {
        let n = self.walls.len();
        let w = self
            .walls
            .get_mut(id.index())
            .with_context(|| format!("no wall {} (the simulation has {n})", id.index()))?;
        if handle::downcast_mut::<T>(w.as_mut()).is_none() {
            bail!("wall {} is a `{}`, not the type of {id:?}", id.index(), w.type_name());
        }
        Ok(WallMut {
            wall: w.as_mut(),
            skin: self.skin,
            dt: self.dt,
            force_rebuild: &mut self.force_rebuild,
            rebuild: true,
            _type: PhantomData,
        })
    }

    /// Mutable access to wall `index` whatever its type (see [`DynWallMut`]).
    pub fn wall_dyn_mut(&mut self, index: usize) -> anyhow::Result<DynWallMut<'_>> {
        let n = self.walls.len();
        let w = self
            .walls
            .get_mut(index)
            .with_context(|| format!("no wall {index} (the simulation has {n})"))?;
        Ok(DynWallMut {
            wall: w.as_mut(),
            skin: self.skin,
            dt: self.dt,
            force_rebuild: &mut self.force_rebuild,
            rebuild: true,
        })
    }

    /// Index of the wall named `name` (names are given with
    /// [`SimulationBuilder::name_wall`](crate::SimulationBuilder::name_wall), in a scenario by
    /// the wall's `name` key).
    pub fn wall_index(&self, name: &str) -> Option<usize> {
        self.wall_names.iter().position(|n| n == name)
    }

    /// Index of the wall named `name`, or an error listing the named walls.
    pub fn wall_named(&self, name: &str) -> anyhow::Result<usize> {
        self.wall_index(name).with_context(|| {
            let known: Vec<String> = self.wall_names.iter().filter(|n| !n.is_empty()).map(|n| format!("`{n}`")).collect();
            if known.is_empty() {
                format!("no wall is named `{name}` (no wall has a `name`)")
            } else {
                format!("no wall is named `{name}`; named walls: {}", known.join(", "))
            }
        })
    }

    /// Name of wall `index` (empty when it has none).
    pub fn wall_name(&self, index: usize) -> &str {
        self.wall_names.get(index).map(String::as_str).unwrap_or("")
    }

    /// The total force and torque on wall `id` in the last force pass.
    pub fn wall_load<T>(&self, id: WallId<T>) -> crate::wall::WallLoad {
        self.wall_loads.get(id.index()).copied().unwrap_or_default()
    }

    /// Moves every hook's events since the last call (bond breaks) to `out`, hook by hook in
    /// the order the hooks were added ([`ForceHook::drain_events`]).
    pub fn drain_hook_events(&mut self, out: &mut Vec<crate::hook::HookEvent>) {
        for h in &mut self.hooks {
            h.drain_events(out);
        }
    }

    /// The hook `id` as its concrete type.
    pub fn hook<T: ForceHook + 'static>(&self, id: HookId<T>) -> anyhow::Result<&T> {
        let h = self
            .hooks
            .get(id.index())
            .with_context(|| format!("no force hook {}", id.index()))?;
        handle::hook_ref::<T>(h.as_ref()).with_context(|| format!("force hook {} is `{}`, not the type of {id:?}", id.index(), h.name()))
    }

    /// Mutable access to the hook `id`. A hook that changes which pairs are excluded from
    /// the contact laws requests a rebuild itself (through its context at the next step).
    pub fn hook_mut<T: ForceHook + 'static>(&mut self, id: HookId<T>) -> anyhow::Result<&mut T> {
        let h = self
            .hooks
            .get_mut(id.index())
            .with_context(|| format!("no force hook {}", id.index()))?;
        let name = h.name().to_string();
        handle::hook_mut::<T>(h.as_mut()).with_context(|| format!("force hook {} is `{name}`, not the type of {id:?}", id.index()))
    }

    /// The largest stable time step (s) of the laws and the force hooks for the current
    /// particles, and what sets it.
    pub fn time_step_limit(&self) -> (f64, String) {
        let (mut limit, mut by) = self.stability_limit();
        for h in &self.hooks {
            let l = h.max_time_step(&self.particles);
            if l < limit {
                limit = l;
                by = format!("force hook `{}`", h.name());
            }
        }
        (limit, by)
    }

    /// Changes the time step (s): refused above the stability limit of the laws and hooks
    /// unless `force` is set; the walls are re-prepared for the new step.
    pub fn set_dt(&mut self, dt: f64, force: bool) -> anyhow::Result<()> {
        if !(dt > 0.0 && dt.is_finite()) {
            bail!("dt = {dt} s; allowed: a finite value > 0");
        }
        let (limit, by) = self.time_step_limit();
        if dt > limit && !force {
            bail!("dt = {dt:.4e} s is above the stability limit {limit:.4e} s set by {by}");
        }
        self.dt = dt;
        for w in self.walls.iter_mut() {
            w.prepare(self.skin, dt);
        }
        Ok(())
    }

    /// Sets every particle's radius to `f(id, old radius)` (m; each must be finite and > 0),
    /// keeping masses and inertias (radius expansion in packing); the neighbour lists, and the
    /// largest radius they are sized by, are rebuilt before the next force pass. Nothing is
    /// written unless every new radius is valid.
    pub fn set_radii(&mut self, mut f: impl FnMut(u64, f64) -> f64) -> anyhow::Result<()> {
        let p = &self.particles;
        let r: Vec<f64> = p.id.iter().zip(&p.radius).map(|(&id, &r)| f(id, r)).collect();
        if let Some(k) = r.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
            bail!("radius of particle id {} = {} m; allowed: a finite value > 0", p.id[k], r[k]);
        }
        self.particles.radius = r;
        self.force_rebuild = true;
        Ok(())
    }

    /// Changes the neighbour skin (m, finite, ≥ 0): walls are re-prepared and the lists are
    /// rebuilt at the next step.
    pub fn set_skin(&mut self, skin: f64) -> anyhow::Result<()> {
        if !(skin >= 0.0 && skin.is_finite()) {
            bail!("skin = {skin} m; allowed: a finite value ≥ 0");
        }
        self.skin = skin;
        for w in self.walls.iter_mut() {
            w.prepare(skin, self.dt);
        }
        self.force_rebuild = true;
        Ok(())
    }

    /// Replaces the contact law of slot `l` (see [`Simulation::laws`]) by `cfg`, built for the
    /// slot's two materials. The contact history is kept, and so the new law must have the
    /// same history layout (length and field names) as the old one; otherwise the swap is
    /// refused (use a fresh simulation for a law of another kind).
    pub fn replace_law(&mut self, l: usize, cfg: &dyn crate::ContactLawConfig) -> anyhow::Result<()> {
        let n = self.laws.len();
        let slot = self
            .laws
            .get(l)
            .with_context(|| format!("replace_law: no law slot {l} (the simulation has {n})"))?;
        cfg.validate()?;
        let (a, b) = slot.materials;
        let model = cfg.build(&self.materials[a as usize], &self.materials[b as usize])?;
        if model.history_len() != slot.model.history_len() || model.history_names() != slot.model.history_names() {
            bail!(
                "replace_law: `{}` keeps the history {:?}, `{}` keeps {:?}; a law can only be replaced by one with the same history layout",
                slot.model.name(),
                slot.model.history_names(),
                model.name(),
                model.history_names()
            );
        }
        if model.range() > self.max_range {
            self.max_range = model.range();
            self.force_rebuild = true;
        }
        self.laws[l].model = model;
        Ok(())
    }
}
