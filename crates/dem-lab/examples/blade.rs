//! A blade cutting through a consolidated cohesive EEPA bed (dem_lab::blade).
//!
//! `cargo run --release -p dem-lab --example blade -- [--small] [--out DIR] [--write-stl] [--write-scenario DIR] [--seed N]`
//!
//! Material: examples/ept/material.toml. Blade: examples/blade/blade.stl (a 1.5 mm thick,
//! 15 mm tall plate spanning y ∈ [−4, 14] mm, front face at x = 0, lower edge at z = 0);
//! `--write-stl` regenerates that file. Outputs (default `blade_out/` or `blade_out_small/`):
//! force.csv, force.png, blade_fields.vti/.csv, stress_map.png, summary.json, and the stage
//! program with the runner's output in `run/`. `--write-scenario DIR` writes only the program
//! (`DIR/blade.toml` with its particle file and STL) for `dem run`; with `--small` that is
//! `examples/blade/blade.toml`.

use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    dem_contact::link();
    dem_geometry::link();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let small = args.iter().any(|a| a == "--small");
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let stl = root.join("examples/blade/blade.stl");
    if args.iter().any(|a| a == "--write-stl") || !stl.is_file() {
        std::fs::create_dir_all(stl.parent().unwrap_or(&root))?;
        let tris = dem_lab::blade::blade_triangles(1.5e-3, -4.0e-3, 14.0e-3, 15.0e-3);
        dem_geometry::mesh::write_stl(&stl.display().to_string(), &tris)?;
        eprintln!("blade: wrote {}", stl.display());
    }
    let out = match args.iter().position(|a| a == "--out") {
        Some(k) => PathBuf::from(args.get(k + 1).ok_or_else(|| anyhow::anyhow!("--out needs a folder"))?),
        None => PathBuf::from(if small { "blade_out_small" } else { "blade_out" }),
    };
    let m = dem_lab::EptMaterial::from_file(&root.join("examples/ept/material.toml"))?;
    let mut t = if small {
        dem_lab::blade::BladeTest::small(stl)
    } else {
        dem_lab::blade::BladeTest::full(stl)
    };
    if let Some(k) = args.iter().position(|a| a == "--seed") {
        let v = args.get(k + 1).ok_or_else(|| anyhow::anyhow!("--seed needs a number"))?;
        t.seed = v.parse().map_err(|_| anyhow::anyhow!("--seed {v}: allowed: a whole number ≥ 0"))?;
    }
    if let Some(k) = args.iter().position(|a| a == "--write-scenario") {
        let dir = PathBuf::from(args.get(k + 1).ok_or_else(|| anyhow::anyhow!("--write-scenario needs a folder"))?);
        dem_lab::blade::write_program(&m, &t, &dir)?;
        println!("wrote {}", dir.join("blade.toml").display());
        return Ok(());
    }
    let r = dem_lab::blade::run(&m, &t, Some(&out), true)?;
    println!(
        "particles {} (d = {:.3} mm), bed h = {:.2} mm, φ = {:.3}, σc = {:.0} Pa (held {:.0} Pa)",
        r.particles,
        r.d_mean * 1e3,
        r.bed_height * 1e3,
        r.bed_solid_fraction,
        t.sigma_c,
        r.sigma_c_reached
    );
    println!(
        "blade: {:.2} mm thick, {:.2} mm deep, {:.3} m/s; steady x_front ∈ [{:.1}, {:.1}] mm",
        r.blade_thickness * 1e3,
        t.blade_depth * 1e3,
        t.blade_speed,
        t.steady_from * 1e3,
        t.blade_stop * 1e3
    );
    println!(
        "drag D_x = {:.5} ± {:.5} N (std), D_z = {:.5} N, mean wetted-area stress {:.1} Pa",
        r.drag_mean, r.drag_std, r.drag_z_mean, r.drag_stress
    );
    println!(
        "work: total {:.4e} J, steady window {:.4e} J, specific energy {:.1} J/m³",
        r.work_total, r.work_steady, r.specific_energy
    );
    println!(
        "CG check: {} snapshots, max |Σ t V − D|/|D| = {:.3e}, mean Σ t_x V = {:.5} N",
        r.cg_checks.len(),
        r.cg_max_rel_error,
        r.cg_mean_tx
    );
    println!("wall seconds {:.1}; steps {}; state hash {}", r.wall_seconds, r.steps, r.state_hash);
    println!("outputs in {}", out.display());
    Ok(())
}
