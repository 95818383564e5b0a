//! Radius-expansion packing of the concrete specimen (bond-model.md §5.1-5.2): about 20 000
//! spheres, radii uniform in [1.28, 3.02] mm, porosity 0.37, in a 100 mm × 200 mm cylinder.
//!
//! `cargo run --release --example pack_cylinder [scale]`; `scale` (default 1)
//! multiplies the cylinder's dimensions (0.46 gives about 2 000 particles).

use dem_contact::HertzMindlinConfig;
use dem_geometry::packing::{pack, Container, PackingConfig};
use dem_geometry::SizeDistribution;

fn main() -> anyhow::Result<()> {
    let scale: f64 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(1.0);
    let cfg = PackingConfig::new(
        Container::Cylinder {
            radius: 0.05 * scale,
            height: 0.2 * scale,
        },
        SizeDistribution::Uniform {
            min: 1.28e-3,
            max: 3.02e-3,
        },
        0.37,
    );
    let (p, r) = pack(&cfg, &|e, mu| {
        Box::new(HertzMindlinConfig {
            restitution: e,
            friction: mu,
            rolling: Default::default(),
            tangential_history: dem_contact::TangentialHistory::Total,
        })
    })?;
    println!("particles         {}", p.len());
    println!(
        "porosity          {:.4} interior (target 0.37 ± 0.01), {:.4} global",
        r.porosity, r.global_porosity
    );
    println!("friction stages   {:?}", r.friction_stages);
    println!("locked-in stress  {:.4e} Pa (limit {:.1e})", r.mean_stress, cfg.max_stress);
    println!("rattlers          {:.4}", r.rattler_fraction);
    println!("coordination      {:.3}", r.coordination);
    println!("radius range      {:.4}-{:.4} mm", r.radius_range.0 * 1e3, r.radius_range.1 * 1e3);
    println!("steps             {}", r.steps);
    println!("wall time         {:.1} s", r.wall_time);
    Ok(())
}
