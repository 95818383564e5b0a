//! Contact output of a run (`[output] contacts_every`, `contacts_interval`, `contacts_at_end`):
//! at each due step, the contact network for ParaView and the two dumps `dem cg` reads.
//!
//! | file | content |
//! |---|---|
//! | `contacts_SSSSSSSSS.vtu` | one VTK line per contact with a non-zero force: `force_magnitude`, `normal_force`, `tangential_force` (N), `force` (N, on i), `branch` (m), `overlap` (m), `kind` (0 pair, 1 wall), `id_i`, `id_j` (see [`dem_analysis::vtk::write_contact_network`]) |
//! | `contacts.pvd` | the networks as a time series |
//! | `cg_particles_SSSSSSSSS.csv`, `cg_contacts_SSSSSSSSS.csv` | the particle and contact dumps of [`dem_analysis::Snapshot::write_csv`], the input of `dem cg` |
//!
//! With `[output] contacts_history = true` the network also carries each contact law's history
//! fields ([`history_arrays`]): one cell array `history_<field>` per field name of the laws in
//! use (e.g. `history_xi_x`, `history_xi_y`, `history_xi_z`: Hertz–Mindlin's tangential spring,
//! m), 0 where a contact's law has no such field.
//!
//! Bond forces are not contacts and are not included. The simulation records its pair forces
//! in every force pass while contact output is on ([`dem_core::Simulation::record_pair_forces`];
//! recording does not change the results).

use crate::{io_error, vtu};
use dem_analysis::vtk::{write_contact_network_with, VtkFormat};
use dem_analysis::Snapshot;
use dem_core::Simulation;
use std::path::Path;

/// Name of the contact network time series.
pub const CONTACTS_PVD: &str = "contacts.pvd";

/// File name of the contact network at `step`.
pub fn contacts_vtu_name(step: u64) -> String {
    format!("contacts_{step:09}.vtu")
}

/// File names of the `dem cg` dumps at `step`: (particles, contacts).
pub fn cg_dump_names(step: u64) -> (String, String) {
    (format!("cg_particles_{step:09}.csv"), format!("cg_contacts_{step:09}.csv"))
}

/// The steps of the `dem cg` dumps present in `dir` (from the names of [`cg_dump_names`]'s
/// particle dumps), ascending.
pub fn cg_dump_steps(dir: &Path) -> anyhow::Result<Vec<u64>> {
    let entries = std::fs::read_dir(dir).map_err(|e| io_error("list", dir, e))?;
    let mut steps: Vec<u64> = entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            name.strip_prefix("cg_particles_")?.strip_suffix(".csv")?.parse().ok()
        })
        .collect();
    steps.sort_unstable();
    Ok(steps)
}

/// Writes `path` as [`crate::write_atomic`] does (to [`crate::tmp_path`], synced, renamed;
/// the temporary file removed on failure), for writers that take a path.
fn atomically(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let tmp = crate::tmp_path(path);
    let res = write(&tmp).and_then(|_| {
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(|e| io_error("write", path, e).into())
    });
    let res = res.and_then(|_| std::fs::rename(&tmp, path).map_err(|e| io_error("write", path, e).into()));
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Writes the three files of the current step into `out` (names from [`contacts_vtu_name`]
/// and [`cg_dump_names`], claimed by the caller) and the PVD of `series` (time, file), which
/// the caller has extended with this step's network.
pub(crate) fn write(sim: &Simulation, out: &Path, series: &[(f64, String)], history: bool) -> anyhow::Result<()> {
    let snap = Snapshot::from_simulation(sim)?;
    let extra = if history { history_arrays(sim, &snap) } else { Vec::new() };
    let step = sim.step_count;
    let (p, c) = cg_dump_names(step);
    atomically(&out.join(&p), |t| snap.write_particles_csv(t))?;
    atomically(&out.join(&c), |t| snap.write_contacts_csv(t))?;
    atomically(&out.join(contacts_vtu_name(step)), |t| {
        write_contact_network_with(&snap, &extra, t, VtkFormat::Binary)
    })?;
    Ok(vtu::write_pvd(&out.join(CONTACTS_PVD), series)?)
}

/// The contact laws' history fields for the contacts of `snap` (taken from `sim` at the same
/// step): `(history_<field>, values)`, one value per contact, pairs first, then wall contacts,
/// in the snapshot's order. Fields are listed in the order the laws declare them; a contact
/// whose law lacks a field (or has no history) gets 0 there.
pub fn history_arrays(sim: &Simulation, snap: &Snapshot) -> Vec<(String, Vec<f64>)> {
    use std::collections::HashMap;
    let mut names: Vec<String> = Vec::new();
    let mut index: Vec<Vec<usize>> = Vec::new(); // per law: its fields' columns
    for slot in &sim.laws {
        let cols = slot
            .model
            .history_names()
            .into_iter()
            .map(|f| match names.iter().position(|n| *n == f) {
                Some(k) => k,
                None => {
                    names.push(f);
                    names.len() - 1
                }
            })
            .collect();
        index.push(cols);
    }
    // (pair or wall key) → (law, row in its store)
    let mut pairs: HashMap<(u64, u64), (usize, usize)> = HashMap::new();
    let mut walls: HashMap<(u64, u64), (usize, usize)> = HashMap::new();
    for (l, slot) in sim.laws.iter().enumerate() {
        for (k, key) in slot.pairs.keys.iter().enumerate() {
            pairs.insert(*key, (l, k));
        }
        for (k, key) in slot.walls.keys.iter().enumerate() {
            walls.insert(*key, (l, k));
        }
    }
    let n = snap.pairs.len() + snap.walls.len();
    let mut out: Vec<Vec<f64>> = vec![vec![0.0; n]; names.len()];
    let mut fill = |c: usize, found: Option<&(usize, usize)>, wall: bool| {
        let Some(&(l, k)) = found else { return };
        let store = if wall { &sim.laws[l].walls } else { &sim.laws[l].pairs };
        let s = store.stride;
        for (f, &col) in index[l].iter().enumerate().take(s) {
            let v = store.hist.get(k * s + f).copied().unwrap_or(0.0);
            out[col][c] = if v.is_finite() { v } else { 0.0 };
        }
    };
    for (c, p) in snap.pairs.iter().enumerate() {
        fill(c, pairs.get(&(p.i.min(p.j), p.i.max(p.j))), false);
    }
    for (c, w) in snap.walls.iter().enumerate() {
        fill(snap.pairs.len() + c, walls.get(&(u64::from(w.wall), w.id)), true);
    }
    names.into_iter().map(|f| format!("history_{f}")).zip(out).collect()
}
