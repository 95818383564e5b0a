//! Scenario configuration of the Timoshenko-beam bond (`type = "timoshenko"`) and its
//! descriptor for `dem models`.

use crate::runtime::{bond_hook, BondHook, Criterion, Strengths};
use crate::strength::Strength;
use crate::timoshenko::TimoshenkoBond;
use dem_core::law::ParamDoc;
use dem_core::SimulationBuilder;
use serde::{Deserialize, Serialize};

fn default_kappa() -> f64 {
    0.9
}
fn default_lambda() -> f64 {
    1.0
}
fn default_shear_factor() -> f64 {
    4.0 / 3.0
}

/// Configuration of `type = "timoshenko"` (bond-model.md §1).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimoshenkoBondConfig {
    /// Bond Young's modulus E_b (Pa), > 0.
    pub youngs_modulus: f64,
    /// Bond Poisson ratio ν_b (-), −1 < ν_b < 0.5.
    pub poisson_ratio: f64,
    /// Timoshenko shear coefficient κ (-), 0 < κ ≤ 2; default 0.9.
    #[serde(default = "default_kappa")]
    pub shear_coefficient: f64,
    /// Bond radius multiplier λ (-), 0 < λ ≤ 2: r_b = λ·min(r_a, r_b); default 1.
    #[serde(default = "default_lambda")]
    pub radius_multiplier: f64,
    /// Viscous bond damping ratio β per channel (-), 0 ≤ β ≤ 1; default 0.
    #[serde(default)]
    pub damping: f64,
    /// Factor c_V of the transverse shear stress c_V·V/A (-), 0 ≤ c_V ≤ 2; default 4/3.
    #[serde(default = "default_shear_factor")]
    pub shear_stress_factor: f64,
    /// Creation time (s), ≥ 0; 0 creates the bonds when the simulation is built.
    #[serde(default)]
    pub time: f64,
    /// Names of the materials whose particles are bonded (both ends); empty = all.
    #[serde(default)]
    pub materials: Vec<String>,
    /// Contact-radius multiplier μ_c (-), 1 ≤ μ_c ≤ 2: bond when |x_b − x_a| ≤ μ_c (r_a + r_b).
    /// Default 1 when `gap` is not given.
    #[serde(default)]
    pub contact_radius_multiplier: Option<f64>,
    /// Absolute gap tolerance g (m), ≥ 0: bond when |x_b − x_a| − r_a − r_b ≤ g. Exclusive with
    /// `contact_radius_multiplier`.
    #[serde(default)]
    pub gap: Option<f64>,
    /// Tensile strength distribution; default unbreakable.
    #[serde(default)]
    pub tensile_strength: Strength,
    /// Compressive strength distribution; default unbreakable.
    #[serde(default)]
    pub compressive_strength: Strength,
    /// Shear strength distribution; default unbreakable.
    #[serde(default)]
    pub shear_strength: Strength,
    /// Draw the three strengths of a bond from one random number; default false.
    #[serde(default)]
    pub correlated_strengths: bool,
    /// Seed of the per-bond strength generators; default 0.
    #[serde(default)]
    pub seed: u64,
}

fn range(key: &str, x: f64, lo: f64, hi: f64, unit: &str) -> anyhow::Result<()> {
    crate::check_range(key, x, lo, hi, unit)
}

impl TimoshenkoBondConfig {
    /// A configuration with E_b (Pa), ν_b and λ; everything else at its default (unbreakable
    /// bonds between touching or overlapping particles at build).
    pub fn new(youngs_modulus: f64, poisson_ratio: f64, radius_multiplier: f64) -> Self {
        Self {
            youngs_modulus,
            poisson_ratio,
            shear_coefficient: default_kappa(),
            radius_multiplier,
            damping: 0.0,
            shear_stress_factor: default_shear_factor(),
            time: 0.0,
            materials: Vec::new(),
            contact_radius_multiplier: None,
            gap: None,
            tensile_strength: Strength::Unbreakable,
            compressive_strength: Strength::Unbreakable,
            shear_strength: Strength::Unbreakable,
            correlated_strengths: false,
            seed: 0,
        }
    }

    /// Checks every range; the message names the key and the allowed range.
    pub fn check(&self) -> anyhow::Result<()> {
        range("youngs_modulus", self.youngs_modulus, f64::MIN_POSITIVE, f64::MAX, "Pa")?;
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            anyhow::bail!("`poisson_ratio` = {}; allowed: -1 < poisson_ratio < 0.5", self.poisson_ratio);
        }
        range("shear_coefficient", self.shear_coefficient, f64::MIN_POSITIVE, 2.0, "-")?;
        range("radius_multiplier", self.radius_multiplier, f64::MIN_POSITIVE, 2.0, "-")?;
        range("damping", self.damping, 0.0, 1.0, "-")?;
        range("shear_stress_factor", self.shear_stress_factor, 0.0, 2.0, "-")?;
        range("time", self.time, 0.0, f64::MAX, "s")?;
        match (self.contact_radius_multiplier, self.gap) {
            (Some(_), Some(_)) => anyhow::bail!("give either `contact_radius_multiplier` or `gap`, not both"),
            (Some(mu), None) => range("contact_radius_multiplier", mu, 1.0, 2.0, "-")?,
            (None, Some(g)) => range("gap", g, 0.0, f64::MAX, "m")?,
            (None, None) => {}
        }
        self.tensile_strength.validate("tensile_strength")?;
        self.compressive_strength.validate("compressive_strength")?;
        self.shear_strength.validate("shear_strength")
    }

    /// The runtime model.
    pub fn model(&self) -> TimoshenkoBond {
        TimoshenkoBond {
            youngs_modulus: self.youngs_modulus,
            poisson_ratio: self.poisson_ratio,
            shear_coefficient: self.shear_coefficient,
            radius_multiplier: self.radius_multiplier,
            damping: self.damping,
            shear_stress_factor: self.shear_stress_factor,
        }
    }

    /// The pair criterion.
    pub fn criterion(&self) -> Criterion {
        match (self.contact_radius_multiplier, self.gap) {
            (_, Some(g)) => Criterion::Gap(g),
            (Some(mu), None) => Criterion::ContactRadius(mu),
            (None, None) => Criterion::ContactRadius(1.0),
        }
    }

    /// The strength rule.
    pub fn strengths(&self) -> Strengths {
        Strengths {
            tensile: self.tensile_strength,
            compressive: self.compressive_strength,
            shear: self.shear_strength,
            correlated: self.correlated_strengths,
            seed: self.seed,
        }
    }

    /// Validates and creates the bonds due at build (excluding their pairs from the contact
    /// laws), and returns their hook without adding it to `builder`, for a caller that reads
    /// the bonds before the build (e.g. [`time_step_limit`](crate::BondSet::time_step_limit));
    /// add it with [`SimulationBuilder::add_hook`].
    pub fn hook(&self, builder: &mut SimulationBuilder) -> anyhow::Result<BondHook<TimoshenkoBond>> {
        self.check()?;
        bond_hook(
            builder,
            self.model(),
            self.time,
            &self.materials,
            self.criterion(),
            self.strengths(),
        )
    }

    /// Validates, creates the bonds due at build, adds the hook and excluded pairs to
    /// `builder`, and returns the hook's typed handle: `sim.hook(id)?.bonds()`.
    pub fn attach_to(&self, builder: &mut SimulationBuilder) -> anyhow::Result<crate::TimoshenkoBonds> {
        let hook = self.hook(builder)?;
        Ok(builder.add_hook(hook))
    }
}

dem_core::plugin! {
    /// Descriptor of `timoshenko`.
    pub const DESCRIPTOR = "timoshenko";
    summary = "Timoshenko-beam bond between particle centres (Brown, Chen & Ooi 2014), 12x12 stiffness with shear \
                coefficient κ, total co-rotational (objective) kinematics, tensile/compressive/shear failure at both \
                ends, random strengths seeded by the id pair; time-step limit from per-particle stiffness bounds";
    params = &[
        ParamDoc::required("youngs_modulus", "Pa", "1e9", "bond Young's modulus E_b > 0"),
        ParamDoc::required("poisson_ratio", "-", "0.2", "bond Poisson ratio, -1 < ν_b < 0.5"),
        ParamDoc::optional("shear_coefficient", "-", "0.9", "Timoshenko shear coefficient κ, 0 < κ ≤ 2"),
        ParamDoc::optional("radius_multiplier", "-", "1", "λ, bond radius λ·min(r_a, r_b), 0 < λ ≤ 2"),
        ParamDoc::optional("damping", "-", "0", "viscous damping ratio per channel, 0 ≤ β ≤ 1"),
        ParamDoc::optional("shear_stress_factor", "-", "1.3333", "c_V in τ = c_V V/A + T r_b/J, 0 ≤ c_V ≤ 2"),
        ParamDoc::optional("time", "s", "0", "bond creation time ≥ 0 (0: at build)"),
        ParamDoc::optional("materials", "-", "[]", "materials bonded (both ends); empty: all"),
        ParamDoc::optional("contact_radius_multiplier", "-", "1", "bond if distance ≤ μ_c (r_a + r_b), 1 ≤ μ_c ≤ 2"),
        ParamDoc::optional("gap", "m", "none", "instead of μ_c: bond if distance − r_a − r_b ≤ gap, gap ≥ 0").with_example("1e-5"),
        ParamDoc::optional("tensile_strength", "Pa", "{ law = \"unbreakable\" }", "unbreakable | constant { value } | normal { mean, cov } | weibull { scale, modulus }"),
        ParamDoc::optional("compressive_strength", "Pa", "{ law = \"unbreakable\" }", "as tensile_strength"),
        ParamDoc::optional("shear_strength", "Pa", "{ law = \"unbreakable\" }", "as tensile_strength"),
        ParamDoc::optional("correlated_strengths", "-", "false", "one random number for the three strengths of a bond"),
        ParamDoc::optional("seed", "-", "0", "seed of the per-bond generators (hash of seed and the two ids)"),
    ];
    impl BondConfig for TimoshenkoBondConfig {
        fn validate(&self) -> anyhow::Result<()> {
            self.check()
        }
        fn attach(&self, builder: &mut SimulationBuilder) -> anyhow::Result<()> {
            self.attach_to(builder).map(|_| ())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::bond::BondModel;

    /// The runtime model reports the name under which its configuration is registered.
    #[test]
    fn runtime_name_is_the_registered_name() {
        assert_eq!(TimoshenkoBondConfig::new(1e9, 0.2, 1.0).model().name(), DESCRIPTOR.name);
    }
}
