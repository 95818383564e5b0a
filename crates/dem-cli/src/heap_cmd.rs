//! `dem heap`: the bulk solid fraction and the angle of repose of a poured bed or heap, from a
//! run's final snapshot (see [`dem_analysis::heap`] for the methods).

use crate::args::HeapArgs;
use crate::InputError;
use dem_analysis::heap::{angle_of_repose, final_snapshot, heap_core_region, solid_fraction, Bed, Region, ReposeConfig};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The snapshot and its clump table: a folder's last step, or a VTU file with the clump table
/// of its step beside it (or the one given).
fn inputs(a: &HeapArgs) -> anyhow::Result<(Bed, PathBuf, Option<PathBuf>)> {
    if a.input.is_dir() {
        let (vtu, table) = final_snapshot(&a.input)?;
        let table = a.clumps.clone().or(table);
        return Ok((Bed::read(&vtu, table.as_deref())?, vtu, table));
    }
    let table = a.clumps.clone().or_else(|| {
        let name = a.input.file_name()?.to_str()?;
        let step = name.strip_prefix("particles_")?.strip_suffix(".vtu")?;
        let t = a.input.with_file_name(format!("clumps_{step}.csv"));
        t.is_file().then_some(t)
    });
    Ok((Bed::read(&a.input, table.as_deref())?, a.input.clone(), table))
}

fn region(a: &HeapArgs) -> anyhow::Result<Option<Region>> {
    let bad = |k: &str, v: &[f64], n: usize, what: &str| {
        InputError(format!(
            "--{k} {}: {} numbers given; allowed: {n} finite numbers {what} (m), comma-separated",
            v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","),
            v.len()
        ))
    };
    let r = match (&a.sample_box, &a.cylinder) {
        (Some(b), _) => {
            if b.len() != 6 || !b.iter().all(|x| x.is_finite()) {
                return Err(bad("box", b, 6, "xlo,ylo,zlo,xhi,yhi,zhi").into());
            }
            Some(Region::Box {
                lo: [b[0], b[1], b[2]],
                hi: [b[3], b[4], b[5]],
            })
        }
        (None, Some(c)) => {
            if c.len() != 5 || !c.iter().all(|x| x.is_finite()) {
                return Err(bad("cylinder", c, 5, "x,y,radius,zlo,zhi").into());
            }
            Some(Region::Cylinder {
                x: c[0],
                y: c[1],
                radius: c[2],
                z_lo: c[3],
                z_hi: c[4],
            })
        }
        (None, None) => None,
    };
    if let Some(r) = &r {
        r.check("--box/--cylinder")?;
    }
    Ok(r)
}

pub(crate) fn cmd_heap(a: HeapArgs) -> anyhow::Result<ExitCode> {
    let given = region(&a)?;
    if a.plate_radius.is_none() && given.is_none() {
        return Err(InputError(
            "dem heap: nothing to measure; give --plate-radius R (a heap on a plate: the angle of repose and the \
             solid fraction of its core) and/or a sampling region --box or --cylinder (the solid fraction there)"
                .into(),
        )
        .into());
    }
    if a.fit.len() != 2 {
        return Err(InputError(format!(
            "--fit: {} numbers given; allowed: two fractions f1,f2 of the plate radius",
            a.fit.len()
        ))
        .into());
    }
    if let Some(c) = &a.centre {
        if c.len() != 2 {
            return Err(InputError(format!("--centre: {} numbers given; allowed: x,y (m)", c.len())).into());
        }
    }
    if let Some(z) = a.plate_z {
        if !z.is_finite() {
            return Err(InputError(format!("--plate-z {z}: allowed: a finite height (m)")).into());
        }
    }
    let (bed, vtu, table) = inputs(&a)?;
    let bed = match a.plate_z {
        Some(z) => bed.above(z),
        None => bed,
    };
    let mut report = serde_json::json!({
        "snapshot": vtu.display().to_string(),
        "clump_table": table.as_ref().map(|t| t.display().to_string()),
        "time_s": if bed.time.is_finite() { serde_json::json!(bed.time) } else { serde_json::Value::Null },
        "spheres": bed.members.len(),
        "bodies": bed.bodies().len(),
    });
    let mut sample = given;
    if let Some(r) = a.plate_radius {
        let cfg = ReposeConfig {
            base_radius: r,
            centre: a.centre.as_ref().map(|c| [c[0], c[1]]),
            fit: [a.fit[0], a.fit[1]],
            bin_width: a.bin_width,
            sectors: a.sectors,
            plate_z: a.plate_z,
        };
        let rep = angle_of_repose(&bed, &cfg)?;
        if sample.is_none() {
            sample = heap_core_region(&bed, &rep, &cfg);
            if sample.is_none() {
                tracing::warn!("the heap is too flat for the default core sample; give --box or --cylinder");
            }
        }
        report["repose"] = serde_json::to_value(&rep)?;
        report["repose_config"] = serde_json::to_value(&cfg)?;
    }
    if let Some(reg) = &sample {
        let f = solid_fraction(&bed, reg, a.spacing)?;
        report["solid_fraction"] = serde_json::to_value(&f)?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_report(&report, &vtu, table.as_deref());
    }
    Ok(ExitCode::SUCCESS)
}

fn print_report(r: &serde_json::Value, vtu: &Path, table: Option<&Path>) {
    println!("snapshot: {}", vtu.display());
    if let Some(t) = table {
        println!("clump table: {}", t.display());
    }
    println!("spheres: {}, bodies: {}", r["spheres"], r["bodies"]);
    if let Some(rep) = r.get("repose") {
        let f = |k: &str| rep[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "angle of repose: {:.2}° ± {:.2}° (standard error over {} sectors; sector s.d. {:.2}°), fitted apex height {:.3e} m, axis ({:.3e}, {:.3e}) m, base z = {:.3e} m",
            f("angle_deg"),
            f("std_error_deg"),
            rep["sector_angles_deg"].as_array().map_or(0, |v| v.len()),
            f("sector_sd_deg"),
            f("apex_height"),
            rep["centre"][0].as_f64().unwrap_or(f64::NAN),
            rep["centre"][1].as_f64().unwrap_or(f64::NAN),
            f("base_z")
        );
    }
    if let Some(s) = r.get("solid_fraction") {
        let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "solid fraction: {:.4} (porosity {:.4}) in {} ({} lattice points of {:.2e} m); centres estimate {:.4} ({} bodies)",
            f("lattice"),
            1.0 - f("lattice"),
            s["region"],
            s["points"],
            f("spacing"),
            f("centres"),
            s["bodies"]
        );
    }
}
