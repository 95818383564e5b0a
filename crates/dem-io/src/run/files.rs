//! The runner's output rows and snapshots: `series.csv` (built-in columns, then the
//! `[output] series` columns), `events.csv`, the particle, wall and bond VTU snapshots with their
//! PVD collections, and the contact networks.

use super::*;

/// Name of the PVD collection of the bond snapshots (scenarios with bonds).
pub const BONDS_PVD: &str = "bonds.pvd";

/// Name of the time series that lists each snapshot's particles (part 0) and bonds (part 1)
/// together, for ParaView.
pub const SPECIMEN_PVD: &str = "particles_bonds.pvd";

/// The bond snapshot of the step of particle snapshot `pname`: `bonds_SSSSSSSSS.vtu`.
pub fn bonds_name(pname: &str) -> String {
    pname.replacen("particles_", "bonds_", 1)
}

impl Runner {
    /// Appends the events the hooks reported in the last step to `events.csv`.
    pub(super) fn write_events(&mut self) -> anyhow::Result<()> {
        let Some(w) = self.events.as_mut() else {
            return Ok(());
        };
        let mut ev = Vec::new();
        self.scenario.sim.drain_hook_events(&mut ev);
        let step = self.scenario.sim.step_count;
        for e in ev {
            let clean = |s: &str| s.replace([',', '\n', '\r'], " ");
            let num = |x: f64| if x.is_finite() { format!("{x:e}") } else { String::new() };
            let row = format!(
                "{step},{},{},{},{},{},{},{},{},{}\n",
                num(e.time),
                clean(&e.hook),
                clean(&e.kind),
                e.ids[0],
                e.ids[1],
                num(e.position[0]),
                num(e.position[1]),
                num(e.position[2]),
                num(e.value)
            );
            w.write(&row)?;
        }
        Ok(())
    }

    pub(super) fn csv_header(&self) -> String {
        let mut h = crate::scenario::builtin_series_columns(self.scenario.sim.walls.len()).join(",");
        for c in &self.scenario.series {
            h.push(',');
            h.push_str(&c.name);
        }
        h
    }

    pub(super) fn write_csv_row(&mut self) -> anyhow::Result<()> {
        check_finite_state(&self.scenario.sim, &format!("a row of {}", self.out.join(SERIES).display()))?;
        let sim = &self.scenario.sim;
        let mut row = format!(
            "{},{:e},{:e},{},{:e}",
            sim.step_count,
            sim.time,
            sim.kinetic_energy(),
            sim.n_contacts(),
            sim.coordination()
        );
        for l in &sim.wall_loads {
            row += &format!(",{:e},{:e},{:e}", l.force.x, l.force.y, l.force.z);
        }
        for (l, w) in sim.wall_loads.iter().zip(&sim.walls) {
            let x = w.reference_point();
            row += &format!(",{:e},{:e},{:e},{:e},{:e},{:e}", l.torque.x, l.torque.y, l.torque.z, x.x, x.y, x.z);
        }
        for k in 0..sim.walls.len() {
            row += &format!(",{:e}", sim.wall_normal_force(k));
        }
        for w in &sim.walls {
            // 0 while the wall is not servo-controlled (a servo's target is > 0)
            row += &format!(",{:e}", w.servo_target().unwrap_or(0.0));
        }
        for c in &self.scenario.series {
            let v = c.value(sim).map_err(|e| {
                anyhow::anyhow!(
                    "{}: column `{}` at step {}: {e:#}",
                    self.out.join(SERIES).display(),
                    c.name,
                    sim.step_count
                )
            })?;
            row += &format!(",{v:e}");
        }
        if let Some(bad) = row.split(',').find(|f| f.parse::<f64>().is_ok_and(|x| !x.is_finite())) {
            // finite positions and velocities whose sums overflow (v ~ 1e300 m/s): a blow-up
            // of the fastest particle
            let p = &sim.particles;
            let k = (0..p.len())
                .max_by(|&a, &b| p.vel[a].amax().total_cmp(&p.vel[b].amax()))
                .unwrap_or(0);
            return Err(dem_core::BlowUp {
                id: p.id.get(k).copied().unwrap_or(0),
                step: sim.step_count,
                time: sim.time,
                kind: dem_core::BlowUpKind::Velocity,
                value: p.vel.get(k).map(|v| v.amax()).unwrap_or(f64::NAN),
                radius: p.radius.get(k).copied().unwrap_or(f64::NAN),
                count: 1,
                cause: format!(
                    "a column of {} would be {bad} (the kinetic energy or a wall force overflows): the velocities are far \
                     too large to be physical; check the initial velocities and the time step. Nothing was written from this state",
                    self.out.join(SERIES).display()
                ),
            }
            .into());
        }
        row.push('\n');
        if let Some(w) = self.csv.as_mut() {
            w.write(&row)?;
        }
        self.state.last_step[CSV] = sim.step_count;
        Ok(())
    }

    pub(super) fn write_pvds(&self) -> anyhow::Result<()> {
        let parts: Vec<(f64, String)> = self.state.snapshots.iter().map(|(t, p, _)| (*t, p.clone())).collect();
        vtu::write_pvd(&self.out.join(PARTICLES_PVD), &parts)?;
        if self.has_walls {
            let walls: Vec<(f64, String)> = self
                .state
                .snapshots
                .iter()
                .filter(|s| !s.2.is_empty())
                .map(|(t, _, w)| (*t, w.clone()))
                .collect();
            vtu::write_pvd(&self.out.join(WALLS_PVD), &walls)?;
        }
        if self.has_bonds {
            let b: Vec<(f64, String)> = self.state.snapshots.iter().map(|(t, p, _)| (*t, bonds_name(p))).collect();
            vtu::write_pvd(&self.out.join(BONDS_PVD), &b)?;
            let both: Vec<(f64, Vec<String>)> = self
                .state
                .snapshots
                .iter()
                .map(|(t, p, _)| (*t, vec![p.clone(), bonds_name(p)]))
                .collect();
            vtu::write_pvd_parts(&self.out.join(SPECIMEN_PVD), &both)?;
        }
        if self.scenario.output.contacts.is_some() {
            let c: Vec<(f64, String)> = self.state.contact_steps.iter().map(|&(t, s)| (t, contacts_vtu_name(s))).collect();
            vtu::write_pvd(&self.out.join(CONTACTS_PVD), &c)?;
        }
        Ok(())
    }

    /// Writes the contact network and the `dem cg` dumps of the current step (see [`contacts`]).
    pub(super) fn write_contacts(&mut self) -> anyhow::Result<()> {
        let sim = &self.scenario.sim;
        let step = sim.step_count;
        check_finite_state(sim, &self.out.join(contacts_vtu_name(step)).display().to_string())?;
        let (p, c) = cg_dump_names(step);
        self.manifest.claim(&[&contacts_vtu_name(step), &p, &c])?;
        self.state.contact_steps.retain(|(_, s)| *s != step);
        self.state.contact_steps.push((sim.time, step));
        let series: Vec<(f64, String)> = self.state.contact_steps.iter().map(|&(t, s)| (t, contacts_vtu_name(s))).collect();
        contacts::write(sim, &self.out, &series, self.scenario.output.contacts_history)?;
        self.state.last_step[CONTACTS] = step;
        Ok(())
    }

    pub(super) fn write_vtu(&mut self) -> anyhow::Result<()> {
        let sim = &self.scenario.sim;
        let step = sim.step_count;
        let pname = particles_vtu_name(step);
        let wname = if self.has_walls { walls_vtu_name(step) } else { String::new() };
        check_finite_state(sim, &self.out.join(&pname).display().to_string())?;
        let bname = if self.has_bonds { bonds_name(&pname) } else { String::new() };
        let cname = if self.scenario.has_clumps() {
            clumps_csv_name(step)
        } else {
            String::new()
        };
        self.manifest.claim(&[&pname, &wname, &bname, &cname])?;
        vtu::write_particles_vtu(&self.out.join(&pname), sim)?;
        if !cname.is_empty() {
            write_atomic(&self.out.join(&cname), clump_table(sim).as_bytes())?;
        }
        if self.has_walls {
            vtu::write_walls_vtu(&self.out.join(&wname), sim)?;
        }
        if let Some(h) = sim.hooks.iter().find(|h| h.has_snapshot()) {
            let path = self.out.join(&bname);
            let bytes = h
                .snapshot_vtu(&sim.particles, &sim.domain, sim.time)
                .map_err(|e| anyhow::anyhow!("{}: {e:#}", path.display()))?;
            write_atomic(&path, &bytes)?;
        }
        // a file is listed once: a second snapshot at one step replaces the entry
        self.state.snapshots.retain(|(_, p, _)| *p != pname);
        self.state.snapshots.push((sim.time, pname, wname));
        self.state.last_step[VTU] = step;
        self.write_pvds()
    }
}
