//! Runs a powder-tester sweep without the CLI:
//! `cargo run --release -p dem-lab --example ept_run -- MATERIAL.toml OUT_DIR [THREADS]`.

fn main() -> anyhow::Result<()> {
    dem_contact::link();
    dem_geometry::link();
    let a: Vec<String> = std::env::args().collect();
    let mat = a.get(1).map(String::as_str).unwrap_or("examples/ept/material.toml");
    let out = a.get(2).map(String::as_str).unwrap_or("out/ept");
    let threads: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(2);
    let m = dem_lab::EptMaterial::from_file(std::path::Path::new(mat))?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let s = pool.install(|| dem_lab::ept::run_sweep(&m, Some(std::path::Path::new(out)), Some(&dem_lab::ept::LineProgress)))?;
    for f in &s.flow_function {
        println!("sigma_c = {:.0} Pa  sigma_u = {:.1} Pa  ffc = {:.2}", f.sigma_c, f.sigma_u, f.ffc);
    }
    println!(
        "slope = {:.4}, micro fit R² = {:.3}, {:.1} s",
        s.slope, s.micro_fit.2, s.wall_seconds
    );
    Ok(())
}
