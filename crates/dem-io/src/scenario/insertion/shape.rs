//! Clump templates in a scenario: the `shape` and `mass_properties` keys of `[[template]]`
//! (issue 20, clumps.md §1.2).
//!
//! ```toml
//! [[template]]
//! name = "rice"
//! material = "grain"
//! diameter = 1.0e-3                                   # the MEMBER diameter d (or a psd)
//! shape = { kind = "paired", aspect_ratio = 1.5 }     # two spheres, s = (AR − 1) d
//! # shape = { kind = "chain", count = 3, spacing_ratio = 0.5 }   # spacing = ratio × d
//! # shape = { kind = "tetra", edge_ratio = 1.0 }                  # edge = ratio × d
//! # shape = { kind = "spheres", members = [[x, y, z, r], ...] }   # m
//! mass_properties = "exact"                           # or "sum"
//! ```
//!
//! Decisions:
//! - The template's size (`diameter` or `psd`) is the **member diameter** d of `paired`,
//!   `chain` and `tetra`. For `spheres` it is the diameter of the first member: every drawn
//!   clump is the member list scaled by d / (2 r₀) (r₀ the first member's radius). A `spheres`
//!   template may leave out `diameter` and `psd`: its clumps are then the members as given.
//! - Placement treats a clump as its bounding sphere about the centre of mass (radius: the
//!   template's max reach, max_k |b_k| + r_k), so a placed clump overlaps nothing; its
//!   orientation is uniformly random, drawn from a generator seeded by the source's seed and
//!   the step (deterministic, the same for any thread count and after a resume).
//! - Rates and readings count clumps and their true mass (`exact`: the union of the members,
//!   overlaps counted once; `sum`: the member masses summed, as many codes do).

use crate::at;
use crate::locate::{suggest, ScenarioError, Seg, Source};
use dem_core::clump::{ClumpTemplate, MassMode};
use dem_core::{UnitQuaternion, Vec3};
use dem_geometry::insertion::{sphere_volume, SizeDistribution};
use serde::{Deserialize, Serialize};

/// `shape = { kind = ..., ... }` as written (also the `[particles] shape` of a `dem ept`
/// material file, which reuses these keys and [`check`]).
#[derive(Debug, Deserialize, Serialize, Clone)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// One sphere (the default).
    Sphere,
    /// Two equal spheres of diameter d with aspect ratio L/W in (1, 2].
    Paired {
        /// L/W, in (1, 2].
        aspect_ratio: f64,
    },
    /// `count` equal collinear spheres at spacing `spacing_ratio` × d.
    Chain {
        /// Number of members, ≥ 2.
        count: i64,
        /// Centre spacing over d, in (0, 1].
        spacing_ratio: f64,
    },
    /// Four equal spheres at the vertices of a regular tetrahedron of edge `edge_ratio` × d.
    Tetra {
        /// Edge over d, in (0, 1] (default 1: touching members; below 1 they overlap).
        #[serde(default)]
        edge_ratio: Option<f64>,
    },
    /// Explicit members `[x, y, z, r]` (m).
    Spheres {
        /// At least two rows.
        members: Vec<[f64; 4]>,
    },
}

/// A validated clump shape, in units of the member diameter d (or, for `spheres`, the members
/// as given with their first member's diameter d₀).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// `paired`.
    Paired(f64),
    /// `chain`: count, spacing ratio.
    Chain(usize, f64),
    /// `tetra`: edge ratio.
    Tetra(f64),
    /// `spheres`: centres and radii (m) as given.
    Spheres(Vec<Vec3>, Vec<f64>),
}

/// A template's clump: its shape, mass mode and the size-independent ratios that insertion
/// needs (every length scales with d, masses with d³).
#[derive(Clone, Debug, PartialEq)]
pub struct ClumpKind {
    /// The shape.
    pub shape: Shape,
    /// `mass_properties`.
    pub mode: MassMode,
    /// Max reach over the size radius d/2 (-).
    pub reach: f64,
    /// Clump mass over the mass of the bounding sphere (-): the density factor of placement.
    pub fill: f64,
    /// Smallest member radius over d/2 (-).
    pub min_radius: f64,
    /// The contact lower-bound mass m_lb over (d/2)³ (kg/m³), clumps.md §6.
    pub lower_bound: f64,
    /// Number of members.
    pub members: usize,
}

impl Shape {
    /// The clump of size radius `r` (m; d = 2r) at `density` with `mode`.
    pub fn template(&self, r: f64, density: f64, mode: MassMode) -> Result<ClumpTemplate, dem_core::clump::ClumpError> {
        let d = 2.0 * r;
        match self {
            Shape::Paired(ar) => ClumpTemplate::paired(d, *ar, density, mode),
            Shape::Chain(n, s) => ClumpTemplate::chain(*n, d, s * d, density, mode),
            Shape::Tetra(e) => ClumpTemplate::tetra(d, e * d, density, mode),
            Shape::Spheres(c, rad) => {
                let k = r / rad[0];
                let c: Vec<Vec3> = c.iter().map(|x| x * k).collect();
                let rad: Vec<f64> = rad.iter().map(|x| x * k).collect();
                ClumpTemplate::from_spheres(&c, &rad, density, mode)
            }
        }
    }
}

impl ClumpKind {
    /// The radius distribution of the bounding spheres (m) for a template whose size radii
    /// follow `d`.
    pub fn bounding(&self, d: &SizeDistribution) -> SizeDistribution {
        scale(d, self.reach)
    }

    /// The size radius (m) of a clump placed with bounding radius `big` (m).
    pub fn size_of(&self, big: f64) -> f64 {
        big / self.reach
    }
}

/// Radii of `d` times `k`.
fn scale(d: &SizeDistribution, k: f64) -> SizeDistribution {
    use SizeDistribution as S;
    match d.clone() {
        S::Constant { radius } => S::Constant { radius: radius * k },
        S::Uniform { min, max } => S::Uniform {
            min: min * k,
            max: max * k,
        },
        S::Normal { mean, std, min, max } => S::Normal {
            mean: mean * k,
            std: std * k,
            min: min * k,
            max: max * k,
        },
        S::LogNormal { median, sigma, min, max } => S::LogNormal {
            median: median * k,
            sigma,
            min: min.map(|x| x * k),
            max: max.map(|x| x * k),
        },
        S::Discrete { radii, weights, basis } => S::Discrete {
            radii: radii.iter().map(|r| r * k).collect(),
            weights,
            basis,
        },
        S::CumulativePassing { radii, passing, basis } => S::CumulativePassing {
            radii: radii.iter().map(|r| r * k).collect(),
            passing,
            basis,
        },
    }
}

const MODES: [&str; 2] = ["exact", "sum"];

/// Most members of one clump template.
const MAX_MEMBERS: usize = 1000;

/// Validates `shape` and `mass_properties` of template `i` (material density `density`,
/// kg/m³): `None` for a sphere.
pub(super) fn validate(
    src: &Source,
    i: usize,
    shape: Option<&ShapeSpec>,
    mass_properties: Option<&str>,
    density: f64,
) -> Result<Option<ClumpKind>, ScenarioError> {
    check(&at!["template", i], shape, mass_properties, density).map_err(|(p, m)| src.error_at(&p, m))
}

/// Validates `shape` and `mass_properties` of the table at the key path `base` (material
/// density `density`, kg/m³): `None` for a sphere. An error is the key path of the offending
/// key (under `base`) and a message naming the key and its allowed range; `validate` locates
/// it in a scenario, `dem ept` in its material file.
pub fn check(
    base: &[Seg],
    shape: Option<&ShapeSpec>,
    mass_properties: Option<&str>,
    density: f64,
) -> Result<Option<ClumpKind>, (Vec<Seg>, String)> {
    let under = |keys: &[Seg]| -> Vec<Seg> { base.iter().cloned().chain(keys.iter().cloned()).collect() };
    let p = |k: &str| -> Vec<Seg> { under(&at!["shape", k]) };
    let ratio = |key: &str, v: f64, hi: f64, what: &str| -> Result<f64, (Vec<Seg>, String)> {
        if v > 0.0 && v <= hi && v.is_finite() {
            Ok(v)
        } else {
            Err((p(key), format!("key `shape.{key}` = {v}; allowed: 0 < {key} ≤ {hi} ({what})")))
        }
    };
    let shape = match shape {
        None | Some(ShapeSpec::Sphere) => {
            if let Some(m) = mass_properties {
                return Err((
                    under(&at!["mass_properties"]),
                    format!("key `mass_properties` = \"{m}\" on a sphere template; allowed: only with `shape` = a clump (paired, chain, tetra, spheres)"),
                ));
            }
            return Ok(None);
        }
        Some(ShapeSpec::Paired { aspect_ratio: ar }) => {
            if !(*ar > 1.0 && *ar <= 2.0) {
                return Err((
                    p("aspect_ratio"),
                    format!(
                        "key `shape.aspect_ratio` = {ar}; allowed: 1 < aspect_ratio ≤ 2 (L/W of two spheres of diameter d: 2 is \
                         touching, above 2 they are apart; 1 is one sphere)"
                    ),
                ));
            }
            Shape::Paired(*ar)
        }
        Some(ShapeSpec::Chain { count, spacing_ratio }) => {
            if !(2..=MAX_MEMBERS as i64).contains(count) {
                return Err((
                    p("count"),
                    format!("key `shape.count` = {count}; allowed: 2 ≤ count ≤ {MAX_MEMBERS} (members of the chain)"),
                ));
            }
            let s = ratio(
                "spacing_ratio",
                *spacing_ratio,
                1.0,
                "centre spacing over d; above 1 the chain falls apart",
            )?;
            Shape::Chain(*count as usize, s)
        }
        Some(ShapeSpec::Tetra { edge_ratio }) => {
            let e = ratio(
                "edge_ratio",
                edge_ratio.unwrap_or(1.0),
                1.0,
                "edge over d; above 1 the members are apart",
            )?;
            Shape::Tetra(e)
        }
        Some(ShapeSpec::Spheres { members }) => {
            if members.len() < 2 || members.len() > MAX_MEMBERS {
                return Err((
                    p("members"),
                    format!(
                        "key `shape.members` has {} row(s); allowed: 2 to {MAX_MEMBERS} rows [x, y, z, r] (m); one sphere is a \
                         sphere template",
                        members.len()
                    ),
                ));
            }
            for (k, m) in members.iter().enumerate() {
                if !m.iter().all(|x| x.is_finite()) {
                    return Err((
                        under(&at!["shape", "members", k]),
                        format!(
                            "key `shape.members`: row {k} = [{}, {}, {}, {}]; allowed: finite numbers [x, y, z, r] (m)",
                            m[0], m[1], m[2], m[3]
                        ),
                    ));
                }
                if m[3] <= 0.0 {
                    return Err((
                        under(&at!["shape", "members", k]),
                        format!("key `shape.members`: row {k} has radius r = {} m; allowed: r > 0", m[3]),
                    ));
                }
            }
            let c = members.iter().map(|m| Vec3::new(m[0], m[1], m[2])).collect();
            let r = members.iter().map(|m| m[3]).collect();
            Shape::Spheres(c, r)
        }
    };
    let mode = match mass_properties {
        None | Some("exact") => MassMode::Exact,
        Some("sum") => MassMode::Sum,
        Some(other) => {
            let hint = suggest(other, MODES).map(|s| format!("; did you mean `{s}`?")).unwrap_or_default();
            return Err((
                under(&at!["mass_properties"]),
                format!(
                    "key `mass_properties` = \"{other}\"; allowed: \"exact\" (the union of the members, overlaps counted once) or \
                     \"sum\" (the member masses summed){hint}"
                ),
            ));
        }
    };
    // the reference clump: size radius 1 for the ratio shapes, the members as given otherwise
    let r_ref = match &shape {
        Shape::Spheres(_, r) => r[0],
        _ => 1.0,
    };
    let key = if matches!(shape, Shape::Spheres(..)) { "members" } else { "kind" };
    let t = shape
        .template(r_ref, density, mode)
        .map_err(|e| (p(key), format!("key `shape`: {e}")))?;
    let big = t.max_reach() / r_ref;
    Ok(Some(ClumpKind {
        members: t.members().len(),
        reach: big,
        fill: t.mass() / (density * sphere_volume(t.max_reach())),
        min_radius: t.min_radius() / r_ref,
        lower_bound: t.lower_bound_mass() / r_ref.powi(3),
        shape,
        mode,
    }))
}

/// A uniformly random rotation (Shoemake 1992) from three uniforms in [0, 1).
pub fn random_rotation(u: [f64; 3]) -> UnitQuaternion<f64> {
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u[0]).sqrt(), u[0].sqrt());
    let mut q = UnitQuaternion::<f64>::identity().into_inner();
    q.w = b * (tau * u[2]).cos();
    q.i = a * (tau * u[1]).sin();
    q.j = a * (tau * u[1]).cos();
    q.k = b * (tau * u[2]).sin();
    UnitQuaternion::from_quaternion(q)
}
