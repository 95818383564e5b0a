//! Materials and the mixing rules shared by particle-particle and particle-wall contacts.

use serde::{Deserialize, Serialize};

/// Bulk properties of a material (particles or walls).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used by scenarios to refer to it.
    pub name: String,
    /// Density (kg/m³). Unused for walls.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Young's modulus E (Pa). `inf` makes a rigid body (walls).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν, in (-1, 0.5).
    pub poisson_ratio: f64,
}

fn default_density() -> f64 {
    2500.0
}

impl Material {
    /// A material from its name, density (kg/m³), E (Pa) and ν.
    pub fn new(name: &str, density: f64, youngs_modulus: f64, poisson_ratio: f64) -> Self {
        Self {
            name: name.to_string(),
            density,
            youngs_modulus,
            poisson_ratio,
        }
    }

    /// Checks the ranges: ρ > 0, E > 0, −1 < ν < 0.5.
    pub fn validate(&self) -> anyhow::Result<()> {
        if !(self.density > 0.0 && self.density.is_finite()) {
            anyhow::bail!(
                "material `{}`: density = {} kg/m³; allowed: a finite value > 0",
                self.name,
                self.density
            );
        }
        if self.youngs_modulus.is_nan() || self.youngs_modulus <= 0.0 {
            anyhow::bail!(
                "material `{}`: youngs_modulus = {} Pa; allowed: > 0 (inf for rigid)",
                self.name,
                self.youngs_modulus
            );
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            anyhow::bail!(
                "material `{}`: poisson_ratio = {}; allowed: -1 < ν < 0.5",
                self.name,
                self.poisson_ratio
            );
        }
        Ok(())
    }

    /// Shear modulus G = E / (2(1+ν)) (Pa).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Effective Young's modulus E* = [(1−ν₁²)/E₁ + (1−ν₂²)/E₂]⁻¹ (Pa). A rigid partner (E = ∞)
/// contributes nothing.
pub fn effective_youngs(a: &Material, b: &Material) -> f64 {
    let c = |m: &Material| (1.0 - m.poisson_ratio * m.poisson_ratio) / m.youngs_modulus;
    1.0 / (c(a) + c(b))
}

/// Effective shear modulus G* = [(2−ν₁)/G₁ + (2−ν₂)/G₂]⁻¹ (Pa).
pub fn effective_shear(a: &Material, b: &Material) -> f64 {
    let c = |m: &Material| (2.0 - m.poisson_ratio) / m.shear_modulus();
    1.0 / (c(a) + c(b))
}
