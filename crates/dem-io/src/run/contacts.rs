//! Contact output of a run (`[output] contacts_every`, `contacts_interval`, `contacts_at_end`):
//! at each due step, the contact network for ParaView and the two dumps `dem cg` reads.
//!
//! | file | content |
//! |---|---|
//! | `contacts_SSSSSSSSS.vtu` | one VTK line per contact with a non-zero force: `force_magnitude`, `normal_force`, `tangential_force` (N), `force` (N, on i), `branch` (m), `overlap` (m), `kind` (0 pair, 1 wall), `id_i`, `id_j` (see [`dem_analysis::vtk::write_contact_network`]) |
//! | `contacts.pvd` | the networks as a time series |
//! | `cg_particles_SSSSSSSSS.csv`, `cg_contacts_SSSSSSSSS.csv` | the particle and contact dumps of [`dem_analysis::Snapshot::write_csv`], the input of `dem cg` |
//!
//! Bond forces are not contacts and are not included. The simulation records its pair forces
//! in every force pass while contact output is on ([`dem_core::Simulation::record_pair_forces`];
//! recording does not change the results).

use crate::{io_error, vtu};
use dem_analysis::vtk::{write_contact_network, VtkFormat};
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
pub(crate) fn write(sim: &Simulation, out: &Path, series: &[(f64, String)]) -> anyhow::Result<()> {
    let snap = Snapshot::from_simulation(sim)?;
    let step = sim.step_count;
    let (p, c) = cg_dump_names(step);
    atomically(&out.join(&p), |t| snap.write_particles_csv(t))?;
    atomically(&out.join(&c), |t| snap.write_contacts_csv(t))?;
    atomically(&out.join(contacts_vtu_name(step)), |t| {
        write_contact_network(&snap, t, VtkFormat::Binary)
    })?;
    Ok(vtu::write_pvd(&out.join(CONTACTS_PVD), series)?)
}
