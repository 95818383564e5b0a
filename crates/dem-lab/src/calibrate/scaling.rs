//! Carrying a calibrated parameter set to another meso particle size (calibration.md §4,
//! Thakur, Ooi & Ahmadian 2016): with every particle scaled by s and the bulk stresses kept,
//! contact forces scale with s² and overlaps with s. A coefficient of force per overlapᵖ
//! (N/mᵖ) then scales with s^(2−p): a linear contact stiffness (N/m) with s, the constant
//! pull-off force (N) with s², a surface energy (J/m² = N/m) with s, the EEPA adhesive-branch
//! stiffness k_adh (N/m^x) with s^(2−x), the Young's modulus (Pa, a Hertzian stiffness) with
//! s⁰; dimensionless keys (friction, rolling friction, plasticity ratio, restitution, the
//! exponents) are unchanged. A key without a known rule is reported `unknown` and left
//! unchanged, to be checked by hand. The rules hold for the bulk readings (σu, densities), not
//! for the particle-scale ones (coordination, contact forces).

use super::outcome::{ScaledParameter, ScalingResult};
use super::study::Parameter;
use super::virtual_test::BaseMaterial;

/// The exponent e of the rule value · sᵉ for a key (its last segment), and the rule's name;
/// `None` when no rule is known. `x` is the law's adhesive exponent (EEPA `x`, default 1.5).
pub fn exponent(key: &str, x: f64) -> Option<(f64, &'static str)> {
    let last = key.rsplit('.').next().unwrap_or(key).trim();
    Some(match last {
        "pull_off_force" | "f0" => (2.0, "adhesion (force, ∝ s²)"),
        "k_adh" => (2.0 - x, "adhesive-branch stiffness (N/m^x, ∝ s^(2−x))"),
        "surface_energy" | "work_of_adhesion" => (1.0, "surface energy (N/m, ∝ s)"),
        "stiffness" | "kn" | "kt" | "normal_stiffness" | "tangential_stiffness" => (1.0, "linear stiffness (N/m, ∝ s)"),
        "youngs_modulus" | "shear_modulus" => (0.0, "modulus (Pa, unchanged)"),
        "friction" | "mu_r" | "mu" | "plasticity_ratio" | "restitution" | "poisson_ratio" | "n" | "x" | "density" => {
            (0.0, "dimensionless or intensive (unchanged)")
        }
        _ => return None,
    })
}

/// The parameter set `values` of `params` carried to particles `factor` times larger.
pub fn scale(base: &BaseMaterial, params: &[Parameter], values: &[f64], factor: f64) -> ScalingResult {
    // the adhesive exponent in effect: a free `law.x`, else the material's, else 1.5
    let x = params
        .iter()
        .zip(values)
        .find(|(p, _)| p.key.trim() == "law.x")
        .map(|(_, &v)| v)
        .or_else(|| base.number("law.x"))
        .unwrap_or(1.5);
    let parameters = params
        .iter()
        .zip(values)
        .map(|(p, &v)| match exponent(&p.key, x) {
            Some((e, rule)) => ScaledParameter {
                key: p.key.clone(),
                value: v,
                rule: rule.into(),
                scaled: v * factor.powf(e),
            },
            None => ScaledParameter {
                key: p.key.clone(),
                value: v,
                rule: "unknown (left unchanged: check by hand)".into(),
                scaled: v,
            },
        })
        .collect();
    ScalingResult { factor, parameters }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::exponent;

    #[test]
    fn forces_scale_with_s_squared_and_linear_stiffness_with_s() {
        let s: f64 = 2.0;
        // pull-off: a force
        assert_eq!(s.powf(exponent("law.pull_off_force", 1.5).unwrap().0), 4.0);
        // a linear spring k δ with δ ∝ s gives a force ∝ s² when k ∝ s
        assert_eq!(s.powf(exponent("law.stiffness", 1.5).unwrap().0), 2.0);
        // EEPA adhesive branch k_adh δ^x: force ∝ s² when k_adh ∝ s^(2-x)
        let e = exponent("law.k_adh", 1.5).unwrap().0;
        assert!((s.powf(e) * s.powf(1.5) - 4.0).abs() < 1e-12);
        assert_eq!(exponent("law.friction", 1.5).unwrap().0, 0.0);
        assert!(exponent("law.something_else", 1.5).is_none());
    }
}
