//! The clump table of a snapshot (clumps.md §7): `clumps_SSSSSSSSS.csv`, one row per live
//! clump, written with every particle snapshot of a scenario that has clumps.
//!
//! Columns (SI units in the names): `time_s`, `clump_id` (the `clump_id` of the members in the
//! particle VTU), the centre of mass `x_m, y_m, z_m`, its velocity `vx_mps, vy_mps, vz_mps`,
//! the body orientation `qw, qx, qy, qz` (unit quaternion, body principal frame → world), the
//! world angular velocity `wx_radps, wy_radps, wz_radps`, the world angular momentum about the
//! centre of mass `Lx_kgm2ps, Ly_kgm2ps, Lz_kgm2ps`, the mass `mass_kg`, the principal moments
//! `I1_kgm2, I2_kgm2, I3_kgm2` (ascending), the energies `E_tr_J` = ½Mv² and `E_rot_J` =
//! ½Σ L_b,i²/I_i, and the force `Fx_N, Fy_N, Fz_N` (gravity included) and torque about the
//! centre of mass `tx_Nm, ty_Nm, tz_Nm` (world) of the last force pass.

use dem_core::Simulation;
use std::fmt::Write;

/// The clump table of the snapshot at `step`: `clumps_SSSSSSSSS.csv`.
pub fn clumps_csv_name(step: u64) -> String {
    format!("clumps_{step:09}.csv")
}

/// The header line of the clump table (no newline).
pub const CLUMP_HEADER: &str = "time_s,clump_id,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,qw,qx,qy,qz,wx_radps,wy_radps,wz_radps,\
Lx_kgm2ps,Ly_kgm2ps,Lz_kgm2ps,mass_kg,I1_kgm2,I2_kgm2,I3_kgm2,E_tr_J,E_rot_J,Fx_N,Fy_N,Fz_N,tx_Nm,ty_Nm,tz_Nm";

/// The clump table of the current state (header and one row per live clump, in id order).
pub fn clump_table(sim: &Simulation) -> String {
    let mut s = String::with_capacity(64 + 400 * sim.clumps().len());
    s.push_str(CLUMP_HEADER);
    s.push('\n');
    for (c, cl) in sim.clumps().iter().enumerate().filter(|(_, c)| c.is_alive()) {
        let b = cl.body();
        let (w, l, f, t, i) = (b.omega_world(), b.l_world(), cl.force(), cl.torque(), b.inertia());
        let q = b.q;
        let _ = write!(s, "{:e},{c}", sim.time);
        for v in [
            b.x.x,
            b.x.y,
            b.x.z,
            b.v.x,
            b.v.y,
            b.v.z,
            q.w,
            q.i,
            q.j,
            q.k,
            w.x,
            w.y,
            w.z,
            l.x,
            l.y,
            l.z,
            b.mass(),
            i[0],
            i[1],
            i[2],
            b.translational_energy(),
            b.rotational_energy(),
            f.x,
            f.y,
            f.z,
            t.x,
            t.y,
            t.z,
        ] {
            let _ = write!(s, ",{v:e}");
        }
        s.push('\n');
    }
    s
}
