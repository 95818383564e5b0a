//! `dem check`: validates a scenario and prints what a run would do and cost.

use std::path::Path;
use std::process::ExitCode;

pub(crate) fn cmd_check(path: &Path) -> anyhow::Result<ExitCode> {
    let sc = dem_io::load(path)?;
    let sim = &sc.sim;
    let (limit, by) = &sc.stability_limit;
    println!("scenario: {}", path.display());
    if let Some(d) = &sc.description {
        println!("  {}", d.trim());
    }
    let mut per_mat = vec![0usize; sim.materials.len()];
    for &m in &sim.particles.material {
        per_mat[m as usize] += 1;
    }
    let mats: Vec<String> = sim
        .materials
        .iter()
        .zip(&per_mat)
        .filter(|(_, n)| **n > 0)
        .map(|(m, n)| format!("{} {n}", m.name))
        .collect();
    println!("particles: {} ({})", sim.particles.len(), mats.join(", "));
    // particles poured in during the run count in the memory and cost estimates
    let mut inserted = 0.0;
    if let Some(f) = &sc.feed {
        for s in &f.plan.insertions {
            let src = &s.source;
            let n = src.expected_count();
            inserted += n;
            let rate = match src.rate {
                dem_geometry::insertion::Rate::Mass(r) => format!("{r} kg/s"),
                dem_geometry::insertion::Rate::Number(r) => format!("{r} particles/s"),
            };
            println!(
                "insertion `{}`: template `{}` ({}), {rate} over [{}, {}] s, about {n:.0} particles, a batch every {} steps",
                s.name, f.plan.templates[s.template].name, sim.materials[s.material as usize].name, src.start, src.end, src.every
            );
        }
        for d in &f.plan.deletions {
            let until = if d.end.is_finite() {
                format!("until {} s", d.end)
            } else {
                "to the end".into()
            };
            println!("deletion `{}`: from {} s {until}", d.name, d.start);
        }
    }
    let n_max = sim.particles.len() as f64 + inserted;
    println!("walls: {}, contact laws: {}", sim.walls.len(), sim.laws.len());
    println!(
        "memory: about {} estimated for the run (limit {}; {} overrides it)",
        dem_core::guard::human_bytes(n_max * dem_core::guard::BYTES_PER_PARTICLE),
        dem_core::guard::human_bytes(dem_core::guard::memory_limit()),
        dem_core::guard::MEMORY_LIMIT_ENV
    );
    if sim.domain.periodic.iter().any(|p| !p) {
        let lost = match sc.lost_particles {
            dem_core::LostPolicy::Warn => "reported (`lost_particles = \"warn\"`)",
            dem_core::LostPolicy::Remove => "removed and reported (`lost_particles = \"remove\"`)",
            dem_core::LostPolicy::Stop => "stop the run (`lost_particles = \"stop\"`)",
        };
        println!("particles leaving the box: {lost}");
    }
    if limit.is_finite() {
        println!(
            "time step: {:.4e} s = {:.3} × the stability limit {:.4e} s (set by {by})",
            sim.dt,
            sim.dt / limit,
            limit
        );
    } else {
        println!("time step: {:.4e} s (no contact law sets a stability limit)", sim.dt);
    }
    let mut total = 0u64;
    for (i, s) in sc.stages.iter().enumerate() {
        let n = s.max_steps(sim.dt);
        total = total.saturating_add(n);
        let mut until = Vec::new();
        if let Some(t) = s.time {
            until.push(format!("time {t} s"));
        }
        if let Some(k) = s.steps {
            until.push(format!("{k} steps"));
        }
        if let Some(k) = s.ke_below {
            until.push(format!("kinetic energy < {k:e} J"));
        }
        if let Some(r) = s.ke_ratio_below {
            until.push(format!("kinetic energy < {r:e} × peak"));
        }
        println!("stage {}: `{}` until {} (at most {n} steps)", i + 1, s.name, until.join(" or "));
    }
    let cost = total as f64 * n_max;
    println!(
        "estimated cost: at most {cost:.3e} particle-steps ({total} steps × {n_max:.0} particles; ≈ {:.0} s at 3e6 particle-steps/s)",
        cost / 3e6
    );
    println!("ok");
    Ok(ExitCode::SUCCESS)
}
