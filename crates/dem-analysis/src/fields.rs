//! Continuum fields from a [`Snapshot`]: density, volume fraction, momentum density and
//! velocity, kinetic and contact stress (with the particle-wall branch terms), and the
//! interaction force density of the walls; on a grid of cells, optionally averaged over one or
//! two directions, optionally in a frame that follows a wall, optionally averaged over time.
//!
//! # Definitions (Goldhirsch 2010; Weinhart et al. 2012)
//!
//! With φ the kernel ([`Kernel`]), particles i of mass mᵢ, volume Vᵢ, velocity vᵢ:
//!
//! * density ρ = Σ mᵢ φ(r − rᵢ) (kg/m³); volume fraction ν = Σ Vᵢ φ (−);
//! * momentum density j = Σ mᵢ vᵢ φ (kg/(m² s)); velocity V = j/ρ (m/s);
//! * kinetic stress σᵏ = Σ mᵢ vᵢ⊗vᵢ φ − ρ V⊗V (Pa);
//! * contact stress σᶜ = Σ_pairs f_ij ⊗ b_ij ψ_ij + Σ_walls f_ik ⊗ (rᵢ − c_ik) ψ_ik (Pa), with
//!   f_ij the force on i from j, b_ij = rᵢ − rⱼ (minimum image), c_ik the wall contact point,
//!   f_ik the force on the particle from the wall, and ψ the line integral of φ along the branch
//!   (from rⱼ to rᵢ, or from c_ik to rᵢ);
//! * total stress σ = σᵏ + σᶜ. Entry (r, c) of a tensor is row r = force component, column
//!   c = branch component.
//! * interaction force density t = Σ_walls f_ik φ(r − c_ik) (N/m³): the force per volume the
//!   walls exert on the material.
//!
//! **Sign convention: compressive stress is positive** (MercuryCG), so a bed at rest under
//! gravity has σ_zz(z) = ∫_z^∞ ρ |g| dz > 0, and the momentum balance reads
//! ∂ₜj + ∇·(ρVV) = −∇·σ + ρg + t.
//!
//! # Discretisation
//!
//! Every field value is the **average over a grid cell** of the continuum field, computed from
//! the exact integral of the kernel over the cell (separable kernels and 1-D Lucy: differences
//! of closed-form cumulative distributions; Lucy in 2-D and 3-D: a 4-point Gauss-Legendre rule
//! per cell and axis, rescaled so that each deposit's cell weights sum exactly to one over its
//! full support). Therefore sums over cells conserve exactly (to rounding): Σ ρ V_cell is the
//! mass inside the grid, and Σ σᶜ V_cell is the contact virial Σ f⊗b of the contacts whose
//! kernel support lies in the grid. The branch line integral uses a Gauss-Legendre rule in the
//! branch parameter whose weights sum to one, with a number of points set by the branch length
//! against the kernel and cell sizes.
//!
//! Periodic axes (from the snapshot's box) wrap the kernel: every periodic image of a kernel
//! contributes. On a periodic axis the grid must span exactly one period. An averaged axis
//! holds one cell spanning the grid; its fields are the mean over that span (the kernel is
//! integrated over the span exactly for separable kernels; for Lucy a particle counts if its
//! deposit point lies in the span, which is exact when the axis is periodic).

use crate::kernel::{gauss_legendre_01, Kernel};
use crate::snapshot::Snapshot;
use crate::validate::{deposit_work, grid_bytes, MAX_DEPOSIT_WORK};
use anyhow::bail;
use dem_core::Vec3;
use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// 3×3 tensor (Pa for stresses). Entry (r, c): force component r, branch component c.
pub type Tensor = Matrix3<f64>;

/// Where and how to coarse-grain (serde: the `[cg]` table of a `dem cg` config).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CgConfig {
    /// The kernel.
    pub kernel: Kernel,
    /// Cells per axis (x, y, z), each ≥ 1; an averaged axis always has one cell.
    #[serde(default = "default_cells")]
    pub cells: [usize; 3],
    /// Axes averaged over (x, y, z): `[true, true, false]` gives a 1-D profile in z.
    #[serde(default)]
    pub average: [bool; 3],
    /// Lower corner of the grid (m), in the frame coordinates (positions minus
    /// `frame_offset`); default: the box's lower corner.
    #[serde(default)]
    pub lo: Option<[f64; 3]>,
    /// Upper corner of the grid (m); default: the box's upper corner.
    #[serde(default)]
    pub hi: Option<[f64; 3]>,
    /// Origin of the frame (m), subtracted from every position and contact point before
    /// coarse-graining (a frame that follows a wall or blade). Velocities stay lab-frame.
    #[serde(default)]
    pub frame_offset: [f64; 3],
}

fn default_cells() -> [usize; 3] {
    [1, 1, 1]
}

impl CgConfig {
    /// A config with the kernel and cell counts, no averaging, grid = the box, no offset.
    pub fn new(kernel: Kernel, cells: [usize; 3]) -> Self {
        CgConfig {
            kernel,
            cells,
            average: [false; 3],
            lo: None,
            hi: None,
            frame_offset: [0.0; 3],
        }
    }

    /// Resolves the grid for a box: bounds, cell counts, periodicity; checks the settings.
    ///
    /// Refused (messages name the setting and its allowed range): an invalid kernel
    /// ([`Kernel::validate`]) or box; bounds that are not finite or not lo < hi; zero cells;
    /// cells finer than the floating-point resolution of their coordinates; a periodic axis
    /// whose grid does not span one period; a non-finite `frame_offset`; a kernel so wide
    /// against the cells that one deposit would touch more than [`MAX_DEPOSIT_WORK`] cell
    /// weights; and a grid whose memory estimate ([`grid_bytes`]) is above
    /// [`dem_core::guard::memory_limit`] (a [`dem_core::MemoryLimit`] in the error chain). The
    /// cell count is multiplied with overflow checks, so `[2^32, 2^32, 1]` is refused, never
    /// wrapped to 0.
    pub fn grid(&self, domain: &dem_core::Domain) -> anyhow::Result<Grid> {
        self.kernel.validate()?;
        domain.validate()?;
        let lo = self.lo.map(Vec3::from).unwrap_or(domain.lo);
        let hi = self.hi.map(Vec3::from).unwrap_or(domain.hi);
        let mut cells = self.cells;
        for a in 0..3 {
            let ax = ["x", "y", "z"][a];
            if !(hi[a] > lo[a] && hi[a].is_finite() && lo[a].is_finite()) {
                bail!(
                    "cg grid: axis {ax}: hi = {:?} m must be greater than lo = {:?} m, both finite",
                    hi[a],
                    lo[a]
                );
            }
            if !(hi[a] - lo[a]).is_finite() {
                bail!("cg grid: axis {ax}: the span hi − lo = {:?} − ({:?}) m overflows", hi[a], lo[a]);
            }
            if self.average[a] {
                cells[a] = 1;
            }
            if cells[a] == 0 {
                bail!("cg grid: cells[{a}] = 0 on axis {ax}; allowed: ≥ 1");
            }
        }
        let n_f: f64 = cells.iter().map(|&c| c as f64).product();
        let what = || format!("a coarse-graining grid of {cells:?} = {n_f:.0} cells");
        dem_core::guard::check_memory(what(), grid_bytes(cells, 0.0))?;
        for a in 0..3 {
            let ax = ["x", "y", "z"][a];
            let h = (hi[a] - lo[a]) / cells[a] as f64;
            let resolution = 1e-9 * lo[a].abs().max(hi[a].abs());
            if !(h > resolution && h > 0.0) {
                bail!(
                    "cg grid: cells[{a}] = {} on axis {ax} gives cells of {h:e} m, below the floating-point resolution of coordinates \
                     near {:e} m; allowed: cells at least {:e} m wide",
                    cells[a],
                    lo[a].abs().max(hi[a].abs()),
                    resolution.max(f64::MIN_POSITIVE)
                );
            }
            if domain.periodic[a] {
                let l = domain.hi[a] - domain.lo[a];
                if ((hi[a] - lo[a]) - l).abs() > 1e-9 * l {
                    bail!(
                        "cg grid: axis {ax} is periodic with period {l:?} m, but the grid spans {:?} m; on a periodic axis the grid must span one period",
                        hi[a] - lo[a]
                    );
                }
            }
        }
        if self.frame_offset.iter().any(|x| !x.is_finite()) {
            bail!("cg: frame_offset = {:?} m; allowed: finite values", self.frame_offset);
        }
        let grid = Grid {
            lo,
            hi,
            cells,
            average: self.average,
            periodic: domain.periodic,
            offset: Vec3::from(self.frame_offset),
        };
        let work = deposit_work(&self.kernel, &grid);
        if work.is_nan() || work > MAX_DEPOSIT_WORK {
            let h = grid.spacing();
            bail!(
                "cg grid: one kernel deposit would touch about {work:.2e} cell weights (kernel support ±{:e} m, cells of {:e} × {:e} × {:e} m); \
                 allowed: at most {MAX_DEPOSIT_WORK:e}; use a narrower kernel or fewer cells",
                self.kernel.support(),
                h.x,
                h.y,
                h.z
            );
        }
        dem_core::guard::check_memory(what(), grid_bytes(cells, work))?;
        if cells.iter().try_fold(1usize, |p, &c| p.checked_mul(c)).is_none() {
            bail!("cg grid: cells = {cells:?}: the number of cells overflows");
        }
        Ok(grid)
    }
}

/// A resolved grid of cells (frame coordinates, m).
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Lower corner (m).
    pub lo: Vec3,
    /// Upper corner (m).
    pub hi: Vec3,
    /// Cells per axis (1 on averaged axes).
    pub cells: [usize; 3],
    /// Axes averaged over.
    pub average: [bool; 3],
    /// Periodic axes (from the box).
    pub periodic: [bool; 3],
    /// Frame origin subtracted from positions (m).
    pub offset: Vec3,
}

impl Grid {
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.iter().product()
    }

    /// True when the grid has no cells (never, for a resolved grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Cell size per axis (m); the full span on averaged axes.
    pub fn spacing(&self) -> Vec3 {
        Vec3::new(
            (self.hi.x - self.lo.x) / self.cells[0] as f64,
            (self.hi.y - self.lo.y) / self.cells[1] as f64,
            (self.hi.z - self.lo.z) / self.cells[2] as f64,
        )
    }

    /// Volume of one cell (m³), averaged axes at their full span.
    pub fn cell_volume(&self) -> f64 {
        let h = self.spacing();
        h.x * h.y * h.z
    }

    /// Flat index of cell (i, j, k): x fastest, then y, then z (the VTK order).
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.cells[0] * (j + self.cells[1] * k)
    }

    /// Cell (i, j, k) of a flat index.
    pub fn ijk(&self, c: usize) -> [usize; 3] {
        let i = c % self.cells[0];
        let r = c / self.cells[0];
        [i, r % self.cells[1], r / self.cells[1]]
    }

    /// Centre of a cell (m, frame coordinates).
    pub fn centre(&self, c: usize) -> Vec3 {
        let [i, j, k] = self.ijk(c);
        let h = self.spacing();
        self.lo + Vec3::new((i as f64 + 0.5) * h.x, (j as f64 + 0.5) * h.y, (k as f64 + 0.5) * h.z)
    }
}

/// Coarse-grained fields on a [`Grid`]: cell averages, flat-indexed by [`Grid::index`].
///
/// The stored quantities are the linear ones (densities), so that sums and time averages are
/// plain averages; velocity, kinetic stress and total stress are derived per cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Fields {
    /// The grid.
    pub grid: Grid,
    /// Snapshots averaged into these fields.
    pub snapshots: usize,
    /// Mean simulated time of the snapshots (s).
    pub time: f64,
    /// Density ρ (kg/m³).
    pub density: Vec<f64>,
    /// Volume fraction ν (−).
    pub volume_fraction: Vec<f64>,
    /// Momentum density j (kg/(m² s)).
    pub momentum: Vec<Vec3>,
    /// Momentum flux Σ m v⊗v φ (Pa).
    pub momentum_flux: Vec<Tensor>,
    /// Contact stress σᶜ (Pa, compressive positive), pair and wall branch terms.
    pub contact_stress: Vec<Tensor>,
    /// Interaction force density t of the walls on the material (N/m³).
    pub interaction_force: Vec<Vec3>,
}

impl Fields {
    /// Zero fields on a grid.
    pub fn zeros(grid: Grid) -> Self {
        let n = grid.len();
        Fields {
            grid,
            snapshots: 0,
            time: 0.0,
            density: vec![0.0; n],
            volume_fraction: vec![0.0; n],
            momentum: vec![Vec3::zeros(); n],
            momentum_flux: vec![Tensor::zeros(); n],
            contact_stress: vec![Tensor::zeros(); n],
            interaction_force: vec![Vec3::zeros(); n],
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.density.len()
    }

    /// True when there are no cells.
    pub fn is_empty(&self) -> bool {
        self.density.is_empty()
    }

    /// Velocity V = j/ρ in cell `c` (m/s); zero where ρ = 0.
    pub fn velocity(&self, c: usize) -> Vec3 {
        if self.density[c] > 0.0 {
            self.momentum[c] / self.density[c]
        } else {
            Vec3::zeros()
        }
    }

    /// Kinetic stress σᵏ = Σ m v⊗v φ − ρ V⊗V in cell `c` (Pa, compressive positive).
    pub fn kinetic_stress(&self, c: usize) -> Tensor {
        if self.density[c] > 0.0 {
            self.momentum_flux[c] - self.momentum[c] * self.momentum[c].transpose() / self.density[c]
        } else {
            Tensor::zeros()
        }
    }

    /// Total stress σ = σᵏ + σᶜ in cell `c` (Pa, compressive positive).
    pub fn stress(&self, c: usize) -> Tensor {
        self.kinetic_stress(c) + self.contact_stress[c]
    }

    /// Pressure p = tr σ / 3 in cell `c` (Pa, compressive positive).
    pub fn pressure(&self, c: usize) -> f64 {
        self.stress(c).trace() / 3.0
    }

    /// Deviatoric (von Mises) stress q = √(3/2 s:s) of the symmetric part of σ in cell `c` (Pa).
    pub fn deviatoric(&self, c: usize) -> f64 {
        let s = self.stress(c);
        let sym = (s + s.transpose()) * 0.5;
        let dev = sym - Tensor::identity() * (sym.trace() / 3.0);
        (1.5 * dev.component_mul(&dev).sum()).sqrt()
    }

    /// Σ ρ V_cell: the mass in the grid (kg).
    pub fn total_mass(&self) -> f64 {
        self.density.iter().sum::<f64>() * self.grid.cell_volume()
    }

    /// Σ σᶜ V_cell: the contact stress integrated over the grid (N·m); equals
    /// [`Snapshot::contact_virial`] when every kernel support lies in the grid.
    pub fn integrated_contact_stress(&self) -> Tensor {
        self.contact_stress.iter().sum::<Tensor>() * self.grid.cell_volume()
    }

    /// Σ σ V_cell: the total (kinetic + contact) stress integrated over the grid (N·m).
    pub fn integrated_stress(&self) -> Tensor {
        (0..self.len()).map(|c| self.stress(c)).sum::<Tensor>() * self.grid.cell_volume()
    }

    /// The cell centres along `axis` (m) and the values of `f(cell)` along it, for a 1-D
    /// profile (the other two axes averaged or of one cell).
    pub fn profile(&self, axis: usize, f: impl Fn(&Fields, usize) -> f64) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
        let g = &self.grid;
        if (0..3).any(|a| a != axis && g.cells[a] != 1) {
            bail!(
                "profile along axis {axis}: the other axes must have one cell, the grid has {:?}",
                g.cells
            );
        }
        let stride = [1, g.cells[0], g.cells[0] * g.cells[1]][axis];
        let cells: Vec<usize> = (0..g.cells[axis]).map(|k| k * stride).collect();
        Ok((
            cells.iter().map(|&c| g.centre(c)[axis]).collect(),
            cells.iter().map(|&c| f(self, c)).collect(),
        ))
    }

    fn add_scaled(&mut self, o: &Fields, s: f64) {
        for c in 0..self.len() {
            self.density[c] += s * o.density[c];
            self.volume_fraction[c] += s * o.volume_fraction[c];
            self.momentum[c] += o.momentum[c] * s;
            self.momentum_flux[c] += o.momentum_flux[c] * s;
            self.contact_stress[c] += o.contact_stress[c] * s;
            self.interaction_force[c] += o.interaction_force[c] * s;
        }
    }
}

/// Time average of fields over snapshots: the linear fields (ρ, ν, j, Σ m v⊗v φ, σᶜ, t) are
/// averaged; velocity and kinetic stress are then derived from the averages, so the kinetic
/// stress includes the temporal fluctuations about the mean velocity.
#[derive(Clone, Debug)]
pub struct TimeAverage {
    cfg: CgConfig,
    sum: Option<Fields>,
}

impl TimeAverage {
    /// An empty average for a config.
    pub fn new(cfg: CgConfig) -> Self {
        TimeAverage { cfg, sum: None }
    }

    /// Coarse-grains one snapshot and adds it to the average; the box must be that of the
    /// first snapshot.
    pub fn push(&mut self, snap: &Snapshot) -> anyhow::Result<()> {
        let f = compute_fields(snap, &self.cfg)?;
        self.push_fields(&f)
    }

    /// Adds already computed fields (same grid) to the average.
    pub fn push_fields(&mut self, f: &Fields) -> anyhow::Result<()> {
        let s = self.sum.get_or_insert_with(|| Fields::zeros(f.grid.clone()));
        if s.grid != f.grid {
            bail!("time average: snapshot grid differs from the first snapshot's grid");
        }
        // Fields that are themselves averages count with their number of snapshots.
        let k = f.snapshots.max(1);
        s.add_scaled(f, k as f64);
        s.time += f.time * k as f64;
        s.snapshots += k;
        Ok(())
    }

    /// The averaged fields; an error when nothing was pushed.
    pub fn finish(self) -> anyhow::Result<Fields> {
        let Some(s) = self.sum else { bail!("time average of no snapshots") };
        let n = s.snapshots as f64;
        let mut out = Fields::zeros(s.grid.clone());
        out.add_scaled(&s, 1.0 / n);
        out.snapshots = s.snapshots;
        out.time = s.time / n;
        Ok(out)
    }
}

/// Coarse-grains several snapshots and averages them in time (see [`TimeAverage`]).
pub fn time_averaged_fields(snaps: &[Snapshot], cfg: &CgConfig) -> anyhow::Result<Fields> {
    let mut avg = TimeAverage::new(cfg.clone());
    for s in snaps {
        avg.push(s)?;
    }
    avg.finish()
}

/// Coarse-grains a live simulation now (see [`Snapshot::from_simulation`]).
pub fn fields_from_simulation(sim: &dem_core::Simulation, cfg: &CgConfig) -> anyhow::Result<Fields> {
    compute_fields(&Snapshot::from_simulation(sim)?, cfg)
}

/// Cell weights of one deposit: (flat cell index, cell-averaged kernel value in 1/m³).
struct Binner {
    kernel: Kernel,
    grid: Grid,
    kept: Vec<usize>,
    h: Vec3,
    sub: Vec<(f64, f64)>,
}

/// Sub-cell Gauss-Legendre points per axis for the non-separable (Lucy) kernel.
pub(crate) const SUB_POINTS: usize = 4;

impl Binner {
    fn new(kernel: Kernel, grid: Grid) -> Self {
        let kept = (0..3).filter(|&a| !grid.average[a]).collect();
        let h = grid.spacing();
        Binner {
            kernel,
            grid,
            kept,
            h,
            sub: gauss_legendre_01(SUB_POINTS),
        }
    }

    /// Lattice cells along kept axis `a` overlapping the support around `q` (m): lattice index
    /// and its grid index (None when outside a non-periodic grid). With `clamp`, the cells
    /// outside a non-periodic grid are left out (the callers that skip them anyway: same
    /// result, bounded work for a particle far outside the grid).
    fn lattice(&self, a: usize, q: f64, clamp: bool) -> impl Iterator<Item = (i64, Option<usize>)> + '_ {
        let c = self.kernel.support();
        let (lo, h, n) = (self.grid.lo[a], self.h[a], self.grid.cells[a] as i64);
        let mut i0 = ((q - c - lo) / h).floor() as i64;
        let mut i1 = ((q + c - lo) / h).floor() as i64;
        let per = self.grid.periodic[a];
        if clamp && !per {
            i0 = i0.max(0);
            i1 = i1.min(n - 1);
        }
        (i0..=i1).map(move |i| {
            let g = if per {
                Some(i.rem_euclid(n) as usize)
            } else if (0..n).contains(&i) {
                Some(i as usize)
            } else {
                None
            };
            (i, g)
        })
    }

    /// Writes the weights of a deposit at `p` (m, lab frame) into `out`.
    fn weights(&self, p: &Vec3, out: &mut Vec<(usize, f64)>, scratch: &mut [Vec<(usize, f64)>; 3]) {
        out.clear();
        let g = &self.grid;
        let mut q = p - g.offset;
        for a in 0..3 {
            if g.periodic[a] {
                let l = g.hi[a] - g.lo[a];
                q[a] = g.lo[a] + (q[a] - g.lo[a]).rem_euclid(l);
                if q[a] >= g.hi[a] {
                    q[a] = g.lo[a];
                }
            }
        }
        // averaged axes
        let mut factor = 1.0;
        for a in 0..3 {
            if !g.average[a] {
                continue;
            }
            let span = g.hi[a] - g.lo[a];
            let f = if g.periodic[a] {
                1.0
            } else if self.kernel.separable() {
                self.kernel.cdf_1d(g.hi[a] - q[a]) - self.kernel.cdf_1d(g.lo[a] - q[a])
            } else if q[a] >= g.lo[a] && q[a] <= g.hi[a] {
                1.0
            } else {
                0.0
            };
            factor *= f / span;
        }
        if factor == 0.0 {
            return;
        }
        let strides = [1, g.cells[0], g.cells[0] * g.cells[1]];
        if self.kernel.separable() || self.kept.len() <= 1 {
            // product of exact 1-D cell integrals
            for (slot, &a) in self.kept.iter().enumerate() {
                let s = &mut scratch[slot];
                s.clear();
                let (lo, h) = (g.lo[a], self.h[a]);
                for (i, gi) in self.lattice(a, q[a], true) {
                    let Some(gi) = gi else { continue };
                    let x0 = lo + i as f64 * h - q[a];
                    let w = (self.kernel.cdf_1d(x0 + h) - self.kernel.cdf_1d(x0)) / h;
                    if w != 0.0 {
                        s.push((gi * strides[a], w));
                    }
                }
            }
            match self.kept.len() {
                0 => out.push((0, factor)),
                1 => out.extend(scratch[0].iter().map(|&(i, w)| (i, w * factor))),
                2 => {
                    for &(i, wi) in &scratch[0] {
                        for &(j, wj) in &scratch[1] {
                            out.push((i + j, wi * wj * factor));
                        }
                    }
                }
                _ => {
                    for &(i, wi) in &scratch[0] {
                        for &(j, wj) in &scratch[1] {
                            let wij = wi * wj * factor;
                            for &(k, wk) in &scratch[2] {
                                out.push((i + j + k, wij * wk));
                            }
                        }
                    }
                }
            }
            return;
        }
        // Lucy in 2-D or 3-D: sub-cell quadrature over the whole support, renormalised.
        let kept = &self.kept;
        let lat: Vec<Vec<(i64, Option<usize>)>> = kept.iter().map(|&a| self.lattice(a, q[a], false).collect()).collect();
        let mut total = 0.0;
        let mut cells: Vec<(Option<usize>, f64)> = Vec::new();
        let sub = &self.sub;
        let cell_int = |a: usize, i: i64| -> Vec<(f64, f64)> {
            let x0 = g.lo[a] + i as f64 * self.h[a] - q[a];
            sub.iter().map(|&(t, w)| (x0 + t * self.h[a], w * self.h[a])).collect()
        };
        if kept.len() == 2 {
            let (a, b) = (kept[0], kept[1]);
            for &(i, gi) in &lat[0] {
                let pa = cell_int(a, i);
                for &(j, gj) in &lat[1] {
                    let pb = cell_int(b, j);
                    let mut s = 0.0;
                    for &(x, wx) in &pa {
                        for &(y, wy) in &pb {
                            s += wx * wy * self.kernel.value_2d(x, y);
                        }
                    }
                    total += s;
                    let idx = match (gi, gj) {
                        (Some(gi), Some(gj)) => Some(gi * strides[a] + gj * strides[b]),
                        _ => None,
                    };
                    cells.push((idx, s));
                }
            }
        } else {
            for &(i, gi) in &lat[0] {
                let pa = cell_int(0, i);
                for &(j, gj) in &lat[1] {
                    let pb = cell_int(1, j);
                    for &(k, gk) in &lat[2] {
                        let pc = cell_int(2, k);
                        let mut s = 0.0;
                        for &(x, wx) in &pa {
                            for &(y, wy) in &pb {
                                let wxy = wx * wy;
                                for &(z, wz) in &pc {
                                    s += wxy * wz * self.kernel.value_3d(x, y, z);
                                }
                            }
                        }
                        total += s;
                        let idx = match (gi, gj, gk) {
                            (Some(gi), Some(gj), Some(gk)) => Some(gi + gj * strides[1] + gk * strides[2]),
                            _ => None,
                        };
                        cells.push((idx, s));
                    }
                }
            }
        }
        if total <= 0.0 {
            return;
        }
        let vol: f64 = kept.iter().map(|&a| self.h[a]).product();
        let scale = factor / (total * vol);
        out.extend(cells.into_iter().filter_map(|(i, s)| match i {
            Some(i) if s != 0.0 => Some((i, s * scale)),
            _ => None,
        }));
    }

    /// Gauss-Legendre points on a branch of length `len` (m).
    fn branch_points(&self, len: f64) -> usize {
        let hmin = self.kept.iter().map(|&a| self.h[a]).fold(f64::INFINITY, f64::min);
        let ell = self.kernel.resolution().min(hmin);
        (2 + (2.0 * len / ell).ceil() as usize).min(48)
    }
}

/// One chunk's partial fields (private accumulation).
struct Acc {
    rho: Vec<f64>,
    nu: Vec<f64>,
    j: Vec<Vec3>,
    flux: Vec<Tensor>,
    sc: Vec<Tensor>,
    t: Vec<Vec3>,
}

impl Acc {
    fn new(n: usize) -> Self {
        Acc {
            rho: vec![0.0; n],
            nu: vec![0.0; n],
            j: vec![Vec3::zeros(); n],
            flux: vec![Tensor::zeros(); n],
            sc: vec![Tensor::zeros(); n],
            t: vec![Vec3::zeros(); n],
        }
    }
}

/// A unit of deposit work, in snapshot order.
#[derive(Clone, Copy)]
enum Item {
    Particle(usize),
    Pair(usize),
    Wall(usize),
}

/// Coarse-grains one snapshot on the grid of `cfg` (see the module docs). Deterministic: the
/// result does not depend on the number of threads.
pub fn compute_fields(snap: &Snapshot, cfg: &CgConfig) -> anyhow::Result<Fields> {
    let grid = cfg.grid(&snap.domain)?;
    let n = grid.len();
    let binner = Binner::new(cfg.kernel, grid.clone());
    let mut items: Vec<Item> = Vec::with_capacity(snap.particles.len() + snap.pairs.len() + snap.walls.len());
    items.extend((0..snap.particles.len()).map(Item::Particle));
    items.extend((0..snap.pairs.len()).map(Item::Pair));
    items.extend((0..snap.walls.len()).map(Item::Wall));
    // Fixed chunking (independent of the thread count) so that sums are reproducible.
    let n_chunks = (items.len() / 2048).clamp(1, 16).min((40_000_000 / (n * 40).max(1)).max(1));
    let chunk = items.len().div_ceil(n_chunks).max(1);
    let parts: Vec<Acc> = items
        .par_chunks(chunk)
        .map(|its| {
            let mut acc = Acc::new(n);
            let mut w = Vec::new();
            let mut scratch: [Vec<(usize, f64)>; 3] = Default::default();
            for it in its {
                match *it {
                    Item::Particle(k) => {
                        let p = &snap.particles[k];
                        if !p.mass.is_finite() {
                            continue;
                        }
                        binner.weights(&p.pos, &mut w, &mut scratch);
                        let vol = 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3);
                        let mv = p.vel * p.mass;
                        let mvv = mv * p.vel.transpose();
                        for &(c, x) in &w {
                            acc.rho[c] += p.mass * x;
                            acc.nu[c] += vol * x;
                            acc.j[c] += mv * x;
                            acc.flux[c] += mvv * x;
                        }
                    }
                    Item::Pair(k) => {
                        let c = &snap.pairs[k];
                        let b = snap.branch(c);
                        deposit_branch(&binner, &c.xi, &b, &c.force, &mut acc, &mut w, &mut scratch);
                    }
                    Item::Wall(k) => {
                        let c = &snap.walls[k];
                        let b = c.x - c.point;
                        deposit_branch(&binner, &c.x, &b, &c.force, &mut acc, &mut w, &mut scratch);
                        binner.weights(&c.point, &mut w, &mut scratch);
                        for &(cell, x) in &w {
                            acc.t[cell] += c.force * x;
                        }
                    }
                }
            }
            acc
        })
        .collect();
    let mut f = Fields::zeros(grid);
    f.snapshots = 1;
    f.time = snap.time;
    for a in parts {
        for c in 0..n {
            f.density[c] += a.rho[c];
            f.volume_fraction[c] += a.nu[c];
            f.momentum[c] += a.j[c];
            f.momentum_flux[c] += a.flux[c];
            f.contact_stress[c] += a.sc[c];
            f.interaction_force[c] += a.t[c];
        }
    }
    Ok(f)
}

/// Deposits f ⊗ b along the branch from `x − b` to `x` (Gauss-Legendre in the branch parameter).
fn deposit_branch(
    binner: &Binner,
    x: &Vec3,
    b: &Vec3,
    f: &Vec3,
    acc: &mut Acc,
    w: &mut Vec<(usize, f64)>,
    scratch: &mut [Vec<(usize, f64)>; 3],
) {
    let fb = f * b.transpose();
    let nq = binner.branch_points(b.norm());
    for (s, ws) in gl_cached(nq) {
        let p = x - b * *s;
        binner.weights(&p, w, scratch);
        let t = fb * *ws;
        for &(c, v) in w.iter() {
            acc.sc[c] += t * v;
        }
    }
}

/// Gauss-Legendre rules on [0, 1] for 1..=48 points, computed once.
fn gl_cached(n: usize) -> &'static [(f64, f64)] {
    static RULES: std::sync::OnceLock<Vec<Vec<(f64, f64)>>> = std::sync::OnceLock::new();
    let r = RULES.get_or_init(|| (0..=48).map(gauss_legendre_01).collect());
    &r[n.clamp(1, 48)]
}
