//! Golden forces of the example law, by hand from its equations (quoted in `docs/plugins.md`):
//! k_load = 1000 N/m, k_unload = 4000 N/m; loading to δ = 10 µm gives F = k_load δ = 10 mN;
//! unloading to 8 µm gives F = k_unload (δ − δ₀) with δ₀ = (1 − k_load/k_unload) δmax = 7.5 µm,
//! 2 mN; below δ₀ the force is 0; separation resets the history.
#![allow(clippy::unwrap_used)]

use dem_core::{Contact, ContactLawConfig, Material, PairLaw, Vec3};
use dem_custom_law::{CustomHystereticLinear, CustomHystereticLinearConfig, MaxOverlapHistory};

/// A head-on contact of two 1 mm spheres of 10 mg at overlap `delta` (m), at rest.
fn contact(delta: f64) -> Contact {
    let (r, m) = (1e-3, 1e-5);
    Contact {
        delta,
        n: Vec3::x(),
        ri: r,
        rj: r,
        mi: m,
        mj: m,
        rstar: 0.5 * r,
        mstar: 0.5 * m,
        vn: 0.0,
        vt: Vec3::zeros(),
        omega_rel: Vec3::zeros(),
        dt: 1e-7,
        wall: false,
    }
}

#[test]
fn golden_forces_of_a_load_unload_cycle() {
    let law = CustomHystereticLinear {
        k_load: 1000.0,
        k_unload: 4000.0,
    };
    let mut h = MaxOverlapHistory::default();
    let f = law.interact(&contact(10e-6), &mut h);
    assert!((f.normal - 10e-3).abs() < 1e-15, "loading: {} N", f.normal);
    assert_eq!(h.delta_max, 10e-6);
    let f = law.interact(&contact(8e-6), &mut h);
    assert!((f.normal - 2e-3).abs() < 1e-15, "unloading: {} N", f.normal);
    assert_eq!(law.interact(&contact(7e-6), &mut h).normal, 0.0);
    assert_eq!(h.delta_max, 10e-6, "the memory survives unloading");
    law.interact(&contact(-1e-6), &mut h);
    assert_eq!(h, MaxOverlapHistory::default(), "separation resets the history");
}

#[test]
fn the_built_model_is_the_law() {
    let cfg = CustomHystereticLinearConfig {
        k_load: 1000.0,
        k_unload: 4000.0,
    };
    let grain = Material::new("grain", 2500.0, 1e8, 0.3);
    let model = cfg.build(&grain, &grain).unwrap();
    assert_eq!(model.name(), "custom_hysteretic_linear");
    assert_eq!(model.history_len(), 1);
    assert_eq!(model.history_names(), ["delta_max"]);
}
