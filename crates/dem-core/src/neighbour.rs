//! Cell-list neighbour search with a Verlet skin.
//!
//! Particles are binned into a uniform grid of cells no smaller than the largest interaction
//! distance (2 r_max + law range + skin). Every pair closer than rᵢ + rⱼ + range + skin is listed
//! once (a half list), oriented so that `id_i < id_j`. The list is rebuilt only when the largest
//! displacement since the last build could have let an unlisted pair touch (see
//! `Simulation::step`).

use crate::{Domain, Vec3};
use rayon::prelude::*;

/// A uniform cell grid over the domain.
#[derive(Clone, Debug)]
pub struct CellGrid {
    lo: Vec3,
    inv_cell: Vec3,
    /// Cells per axis.
    pub n: [usize; 3],
    periodic: [bool; 3],
    /// Axes from fastest- to slowest-varying in the cell index: fewest cells first, so that
    /// neighbouring cells are as close as possible in index order (locality of the sorted
    /// particles, and a short index span of each particle's pairs for the scatter).
    axes: [usize; 3],
}

impl CellGrid {
    /// A grid whose cells are at least `min_cell` (m) wide on every axis.
    pub fn new(domain: &Domain, min_cell: f64) -> anyhow::Result<Self> {
        let len = domain.lengths();
        let mut n = [1usize; 3];
        let mut inv_cell = Vec3::zeros();
        for a in 0..3 {
            let c = ((len[a] / min_cell).floor() as usize).clamp(1, 1 << 10);
            if domain.periodic[a] && c < 3 {
                anyhow::bail!(
                    "domain: periodic axis {} is {:.4e} m long, shorter than 3 interaction cells of {:.4e} m; \
                     make it at least {:.4e} m",
                    ["x", "y", "z"][a],
                    len[a],
                    min_cell,
                    3.0 * min_cell
                );
            }
            n[a] = c;
            inv_cell[a] = c as f64 / len[a];
        }
        let mut axes = [0usize, 1, 2];
        axes.sort_by_key(|&a| n[a]); // stable: ties keep x, y, z order
        Ok(Self {
            lo: domain.lo,
            inv_cell,
            n,
            periodic: domain.periodic,
            axes,
        })
    }

    /// Cell coordinates of `x`, clamped to the grid.
    #[inline]
    pub fn coords(&self, x: &Vec3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let f = ((x[a] - self.lo[a]) * self.inv_cell[a]).floor();
            c[a] = if f < 0.0 { 0 } else { (f as usize).min(self.n[a] - 1) };
        }
        c
    }

    /// Linear cell index (the axis with the fewest cells fastest, see `axes`).
    #[inline]
    pub fn index(&self, c: [usize; 3]) -> usize {
        let [f, m, s] = self.axes;
        c[f] + self.n[f] * (c[m] + self.n[m] * c[s])
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// True for a grid of no cells (never: a grid has at least one).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Permutation that orders particles by cell (stable counting sort): new index `k` holds old
    /// particle `perm[k]`.
    pub fn sort_permutation(&self, pos: &[Vec3]) -> Vec<u32> {
        let cells: Vec<u32> = pos.iter().map(|x| self.index(self.coords(x)) as u32).collect();
        let mut start = vec![0u32; self.len() + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for k in 0..self.len() {
            start[k + 1] += start[k];
        }
        let mut perm = vec![0u32; pos.len()];
        for (p, &c) in cells.iter().enumerate() {
            let s = &mut start[c as usize];
            perm[*s as usize] = p as u32;
            *s += 1;
        }
        perm
    }

    /// Every pair with centre distance below `rᵢ + rⱼ + extra`, each once, oriented so that
    /// `id[pair[0]] < id[pair[1]]`, in an order that depends only on the input (not on threads).
    pub fn pairs(&self, domain: &Domain, pos: &[Vec3], radius: &[f64], id: &[u64], extra: f64) -> Vec<[u32; 2]> {
        let np = pos.len();
        let cells: Vec<u32> = pos.iter().map(|x| self.index(self.coords(x)) as u32).collect();
        let ncell = self.len();
        let mut start = vec![0u32; ncell + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for k in 0..ncell {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; np];
        for (p, &c) in cells.iter().enumerate() {
            let s = &mut fill[c as usize];
            order[*s as usize] = p as u32;
            *s += 1;
        }
        let len = domain.lengths();
        let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        const CHUNK: usize = 1024;
        let chunks: Vec<Vec<[u32; 2]>> = (0..np.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ch| {
                let mut out = Vec::with_capacity(CHUNK * 8);
                let mut neigh = [0usize; 27];
                for i in ch * CHUNK..((ch + 1) * CHUNK).min(np) {
                    let c = self.coords(&pos[i]);
                    let mut nn = 0;
                    for dz in -1i64..=1 {
                        for dy in -1i64..=1 {
                            'dx: for dx in -1i64..=1 {
                                let mut cc = [0usize; 3];
                                for (a, dd) in [dx, dy, dz].into_iter().enumerate() {
                                    let v = c[a] as i64 + dd;
                                    let m = self.n[a] as i64;
                                    cc[a] = if v < 0 || v >= m {
                                        if self.periodic[a] {
                                            v.rem_euclid(m) as usize
                                        } else {
                                            continue 'dx;
                                        }
                                    } else {
                                        v as usize
                                    };
                                }
                                neigh[nn] = self.index(cc);
                                nn += 1;
                            }
                        }
                    }
                    // A non-periodic axis of one or two cells can repeat a cell: keep each once.
                    let cells_here = &mut neigh[..nn];
                    cells_here.sort_unstable();
                    let mut prev = usize::MAX;
                    for &cell in cells_here.iter() {
                        if cell == prev {
                            continue;
                        }
                        prev = cell;
                        for &jj in &order[start[cell] as usize..start[cell + 1] as usize] {
                            let j = jj as usize;
                            if j <= i {
                                continue;
                            }
                            let d = domain.min_image(pos[i] - pos[j], &len, &inv_len);
                            let cut = radius[i] + radius[j] + extra;
                            if d.norm_squared() < cut * cut {
                                if id[i] < id[j] {
                                    out.push([i as u32, jj]);
                                } else {
                                    out.push([jj, i as u32]);
                                }
                            }
                        }
                    }
                }
                out
            })
            .collect();
        let total = chunks.iter().map(|c| c.len()).sum();
        let mut all = Vec::with_capacity(total);
        for c in chunks {
            all.extend_from_slice(&c);
        }
        all
    }
}
