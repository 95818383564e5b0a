//! Cell-list neighbour search with a Verlet skin.
//!
//! Particles are binned into a uniform grid of cells no smaller than the largest interaction
//! distance (2 r_max + law range + skin). Every pair closer than rᵢ + rⱼ + range + skin is listed
//! once (a half list), oriented so that `id_i < id_j`. The list is rebuilt only when the largest
//! displacement since the last build could have let an unlisted pair touch (see
//! `Simulation::step`).
//!
//! # Only occupied cells are stored
//!
//! The grid is virtual: a cell is named by a 64-bit key (its linear index) and only the cells
//! that hold particles are stored, so the memory and time of a search are O(particles) whatever
//! the box volume (a 1 m³ box with 200 spheres of 1 mm stores at most 200 cells; a dense grid
//! would need 10⁸). Binning computes each particle's key, sorts (key, index) with a stable
//! radix sort over the bits the keys actually span (nothing to do when the particles are
//! already in cell order, as after [`CellGrid::sort_permutation`]), and indexes the occupied
//! rows (runs of cells along the fastest axis) in an open-addressing hash table. The search
//! visits each occupied cell once and scans the half shell: the later particles of the same cell
//! and every particle of the neighbour cells with a larger key, so each unordered pair is met
//! once. The ≤ 9 neighbour rows are looked up once per row, not per cell; within them a cursor
//! per row walks forward with the cell, so finding the neighbour cells costs O(1) per cell.
//!
//! # Order
//!
//! Cells are visited in key order, the particles of a cell in index order, neighbour cells in key
//! order. The key orders cells lexicographically with the axis of fewest cells fastest (see
//! `axes`). For particles in cell order (the simulation sorts them at every rebuild) the list is
//! therefore in the order of the former dense grid: by first particle, then by second. Parallel
//! chunks are fixed runs of cells concatenated in order: the list depends only on the input,
//! never on the thread count.
//!
//! # Outside the box, non-finite positions
//!
//! - Periodic axis: a coordinate outside `[lo, hi)` is binned by its periodic image, so the
//!   minimum-image pairs are found even before the coordinates are wrapped.
//! - Non-periodic axis: the grid extends beyond both faces to [`AXIS_CELLS`] cells in all (about
//!   5·10⁵ cells past each face), so particles that left the box keep cells of their own instead
//!   of piling up in the edge cells; farther out they are binned in the outermost layer. No
//!   particle is ever lost from the search.
//! - A particle with a NaN or infinite coordinate is within no finite distance of anything: it is
//!   put in no cell (sorted last by [`CellGrid::sort_permutation`]) and gets no pairs. It costs
//!   no search time, however many there are.

use crate::guard::check_memory;
use crate::{Domain, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Most cells on one axis (2²⁰): the key of a cell in a grid of three such axes stays below 2⁶⁰.
/// A longer axis gets cells wider than asked (still correct, more particles per cell).
pub const AXIS_CELLS: u64 = 1 << 20;

/// Estimated bytes per listed pair over a rebuild (the list, its grouping by law, the key arrays
/// and a 9-word contact history), used by [`CellGrid::try_pairs`] to refuse a list too large for
/// the memory limit.
pub const BYTES_PER_PAIR: f64 = 100.0;

/// Key of a particle with a non-finite coordinate: in no cell, after every real key.
const NOWHERE: u64 = u64::MAX;

/// Empty slot of the row hash table.
const EMPTY: u32 = u32::MAX;

/// Occupied cells per parallel chunk of the pair search (fixed: the output order must not
/// depend on the thread count).
const CHUNK_CELLS: usize = 512;

/// A uniform cell grid over the domain (a description only: it allocates nothing).
#[derive(Clone, Debug)]
pub struct CellGrid {
    lo: Vec3,
    hi: Vec3,
    len: Vec3,
    inv_cell: Vec3,
    /// Cells per axis inside the box.
    pub n: [usize; 3],
    /// Cells per axis of the whole grid: `n` on a periodic axis, [`AXIS_CELLS`] on a
    /// non-periodic one (the box plus margins beyond both faces).
    total: [u64; 3],
    /// Coordinate of the box's first cell on each axis (the lower margin; 0 on periodic axes).
    off: [u64; 3],
    periodic: [bool; 3],
    /// Axes from fastest- to slowest-varying in the cell index: fewest cells (in the box) first,
    /// so that neighbouring cells are as close as possible in index order (locality of the
    /// sorted particles, and a short index span of each particle's pairs for the scatter).
    axes: [usize; 3],
}

/// Particles binned by occupied cell, from [`CellGrid::bin`]: memory O(particles).
#[derive(Clone, Debug, Default)]
pub struct Bins {
    /// Binned particle indices ordered by (cell key, index); unbinned ones left out.
    order: Vec<u32>,
    /// Keys of the occupied cells, ascending.
    keys: Vec<u64>,
    /// Start of each occupied cell in `order` (one more entry than `keys`).
    start: Vec<u32>,
    /// Ids of the occupied rows (a row: the cells that share the two slower coordinates, a
    /// contiguous run of keys), ascending.
    rows: Vec<u64>,
    /// First cell (in `keys`) of each occupied row (one more entry than `rows`).
    row_start: Vec<u32>,
    /// Open-addressing hash table of the rows (linear probing, load ≤ 1/2): index in `rows`, or
    /// `EMPTY`.
    table: Vec<u32>,
    /// Right shift of the multiplicative hash (64 − log₂ table size).
    shift: u32,
    /// Particles with a non-finite coordinate (in no cell).
    unbinned: usize,
}

/// Multiplicative hash of a row id into a table of 2^(64 − shift) entries.
#[inline]
fn hash(row: u64, shift: u32) -> usize {
    (row.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> shift) as usize
}

impl Bins {
    /// Number of occupied cells stored (at most the number of particles).
    pub fn occupied(&self) -> usize {
        self.keys.len()
    }

    /// Number of particles put in no cell because a coordinate is NaN or infinite.
    pub fn unbinned(&self) -> usize {
        self.unbinned
    }

    /// Heap memory held (bytes): 4 per particle plus 12 per occupied cell plus 20 to 28 per
    /// occupied row. Binning needs 32 bytes per particle more while it sorts.
    pub fn heap_bytes(&self) -> usize {
        4 * (self.order.capacity() + self.start.capacity() + self.row_start.capacity() + self.table.capacity())
            + 8 * (self.keys.capacity() + self.rows.capacity())
    }

    /// Cell range (in `keys`) of the occupied row `row`, if any.
    #[inline]
    fn find_row(&self, row: u64) -> Option<(usize, usize)> {
        let mask = self.table.len() - 1;
        let mut h = hash(row, self.shift);
        loop {
            let e = self.table[h];
            if e == EMPTY {
                return None;
            }
            if self.rows[e as usize] == row {
                return Some((self.row_start[e as usize] as usize, self.row_start[e as usize + 1] as usize));
            }
            h = (h + 1) & mask;
        }
    }

    /// Cells (a range in `keys`) among `s0..s1` with keys in `[k0, k1]`.
    fn cells_in(&self, s0: usize, s1: usize, k0: u64, k1: u64) -> (usize, usize) {
        let keys = &self.keys[s0..s1];
        (s0 + keys.partition_point(|&k| k < k0), s0 + keys.partition_point(|&k| k <= k1))
    }

    /// Particle range (in `order`) of the cell in `slot`.
    #[inline]
    fn range(&self, slot: usize) -> (usize, usize) {
        (self.start[slot] as usize, self.start[slot + 1] as usize)
    }
}

/// A row next to the current one during the search: its id, first key, cell range in `keys`,
/// and two cursors (the first cell of the window, the first cell past it).
#[derive(Clone, Copy, Debug, Default)]
struct NbRow {
    row: u64,
    base: u64,
    s0: usize,
    s1: usize,
    a: usize,
    b: usize,
}

/// Coordinate `c + d` on an axis of `t` cells: wrapped on a periodic axis, `None` past the edge
/// of a non-periodic one.
#[inline]
fn step(c: u64, d: i64, t: u64, periodic: bool) -> Option<u64> {
    let v = c as i64 + d;
    if (0..t as i64).contains(&v) {
        Some(v as u64)
    } else if periodic {
        Some(v.rem_euclid(t as i64) as u64)
    } else {
        None
    }
}

impl CellGrid {
    /// A grid whose cells are at least `min_cell` (m) wide on every axis. Errors on a periodic
    /// axis shorter than three cells, and on a `min_cell` that is negative or not finite.
    pub fn new(domain: &Domain, min_cell: f64) -> anyhow::Result<Self> {
        if !(min_cell.is_finite() && min_cell >= 0.0) {
            anyhow::bail!(
                "neighbour grid: the interaction distance (2 × largest radius + law range + skin) is {min_cell:e} m; \
                 it must be a finite number ≥ 0 (check the particle radii, the contact law ranges and the skin)"
            );
        }
        let len = domain.lengths();
        let mut n = [1usize; 3];
        let mut total = [1u64; 3];
        let mut off = [0u64; 3];
        let mut inv_cell = Vec3::zeros();
        for a in 0..3 {
            // saturating casts: an infinite ratio gives AXIS_CELLS, NaN gives one cell
            let c = ((len[a] / min_cell).floor() as u64).clamp(1, AXIS_CELLS);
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
            n[a] = c as usize;
            (total[a], off[a]) = if domain.periodic[a] {
                (c, 0)
            } else {
                (AXIS_CELLS, (AXIS_CELLS - c) / 2)
            };
            // a non-periodic box shorter than one cell: its one cell (and the margin's) still
            // `min_cell` wide, as the cells beyond the faces must be
            inv_cell[a] = if len[a] / (c as f64) < min_cell {
                1.0 / min_cell
            } else {
                c as f64 / len[a]
            };
        }
        let mut axes = [0usize, 1, 2];
        axes.sort_by_key(|&a| n[a]); // stable: ties keep x, y, z order
        Ok(Self {
            lo: domain.lo,
            hi: domain.hi,
            len,
            inv_cell,
            n,
            total,
            off,
            periodic: domain.periodic,
            axes,
        })
    }

    /// Cell coordinate of `v` on axis `a` in the whole grid (see [`CellGrid::coords`]).
    #[inline(always)]
    fn axis_coord(&self, a: usize, mut v: f64) -> u64 {
        if self.periodic[a] && !(v >= self.lo[a] && v < self.hi[a]) && v.is_finite() {
            v = self.lo[a] + (v - self.lo[a]).rem_euclid(self.len[a]);
        }
        let h = (v - self.lo[a]) * self.inv_cell[a];
        if h >= 0.0 {
            // `as` truncates (= floor here) and saturates; no `floor` library call
            (h as u64).saturating_add(self.off[a]).min(self.total[a] - 1)
        } else if h < 0.0 {
            self.off[a].saturating_sub((-h).ceil() as u64) // below the box
        } else {
            0 // NaN
        }
    }

    /// Cell coordinates of `x` in the whole grid, clamped to it. On a periodic axis the
    /// coordinate of the periodic image in the box; on a non-periodic axis the box's cells are
    /// `off..off + n` of a grid of [`AXIS_CELLS`] (margins beyond both faces). A NaN coordinate
    /// gives 0 (but see [`CellGrid::key`]).
    #[inline]
    pub fn coords(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|a| self.axis_coord(a, x[a]) as usize)
    }

    /// Linear cell index (the axis with the fewest cells fastest, see `axes`).
    #[inline]
    pub fn index(&self, c: [usize; 3]) -> usize {
        self.key_of([c[0] as u64, c[1] as u64, c[2] as u64]) as usize
    }

    #[inline]
    fn key_of(&self, c: [u64; 3]) -> u64 {
        let [f, m, s] = self.axes;
        c[f] + self.total[f] * (c[m] + self.total[m] * c[s])
    }

    /// Cell key of a particle at `x`: its linear cell index, or `u64::MAX` (no cell) when a
    /// coordinate is NaN or infinite.
    #[inline(always)]
    pub fn key(&self, x: &Vec3) -> u64 {
        if !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()) {
            return NOWHERE;
        }
        self.key_of([self.axis_coord(0, x[0]), self.axis_coord(1, x[1]), self.axis_coord(2, x[2])])
    }

    /// Number of cells of the (virtual) grid, margins included; only occupied cells are ever
    /// stored (see [`Bins`]).
    pub fn len(&self) -> usize {
        (self.total[0] * self.total[1] * self.total[2]) as usize
    }

    /// True for a grid of no cells (never: a grid has at least one).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// (key, index) of every particle, sorted by key then index.
    fn sorted_keys(&self, pos: &[Vec3]) -> Vec<(u64, u32)> {
        let mut items: Vec<(u64, u32)> = pos
            .par_iter()
            .with_min_len(4096)
            .enumerate()
            .map(|(k, x)| (self.key(x), k as u32))
            .collect();
        radix_sort(&mut items);
        items
    }

    /// Permutation that orders particles by cell (stable: ties keep index order), particles
    /// with a non-finite coordinate last: new index `k` holds old particle `perm[k]`.
    pub fn sort_permutation(&self, pos: &[Vec3]) -> Vec<u32> {
        self.sorted_keys(pos).into_iter().map(|(_, k)| k).collect()
    }

    /// Bins the particles at `pos` by occupied cell.
    pub fn bin(&self, pos: &[Vec3]) -> Bins {
        let items = self.sorted_keys(pos);
        let binned = items.partition_point(|it| it.0 != NOWHERE);
        let mut b = Bins {
            order: Vec::with_capacity(binned),
            unbinned: items.len() - binned,
            ..Default::default()
        };
        for (k, &(key, idx)) in items[..binned].iter().enumerate() {
            if b.keys.last() != Some(&key) {
                b.keys.push(key);
                b.start.push(k as u32);
            }
            b.order.push(idx);
        }
        b.start.push(binned as u32);
        drop(items);
        let t0 = self.ordered().0[0];
        for (slot, &key) in b.keys.iter().enumerate() {
            let row = key / t0;
            if b.rows.last() != Some(&row) {
                b.rows.push(row);
                b.row_start.push(slot as u32);
            }
        }
        b.row_start.push(b.keys.len() as u32);
        b.keys.shrink_to_fit();
        b.start.shrink_to_fit();
        b.rows.shrink_to_fit();
        b.row_start.shrink_to_fit();
        let size = (2 * b.rows.len()).next_power_of_two().max(2);
        b.shift = 64 - size.trailing_zeros();
        b.table = vec![EMPTY; size];
        for (k, &row) in b.rows.iter().enumerate() {
            let mut h = hash(row, b.shift);
            while b.table[h] != EMPTY {
                h = (h + 1) & (size - 1);
            }
            b.table[h] = k as u32;
        }
        b
    }

    /// Totals and periodicity in axis order (fastest first).
    #[inline]
    fn ordered(&self) -> ([u64; 3], [bool; 3]) {
        let [f, m, s] = self.axes;
        (
            [self.total[f], self.total[m], self.total[s]],
            [self.periodic[f], self.periodic[m], self.periodic[s]],
        )
    }

    /// The occupied rows (cells sharing the two slower coordinates) next to `row` (itself
    /// included) whose id is not smaller, ascending; returns how many.
    fn neighbour_rows(&self, bins: &Bins, row: u64, out: &mut [NbRow; 9]) -> usize {
        let (t, per) = self.ordered();
        let (cm, cs) = (row % t[1], row / t[1]);
        let mut nr = 0;
        for ds in -1..=1 {
            let Some(zs) = step(cs, ds, t[2], per[2]) else { continue };
            for dm in -1..=1 {
                let Some(zm) = step(cm, dm, t[1], per[1]) else { continue };
                let r = zm + t[1] * zs;
                if r < row || out[..nr].iter().any(|o| o.row == r) {
                    continue; // a row reached twice cannot happen with ≥ 3 periodic cells; kept safe
                }
                if let Some((s0, s1)) = bins.find_row(r) {
                    out[nr] = NbRow {
                        row: r,
                        base: r * t[0],
                        s0,
                        s1,
                        a: s0,
                        b: s0,
                    };
                    nr += 1;
                }
            }
        }
        // insertion sort: in order except where a periodic axis wraps
        for i in 1..nr {
            let mut j = i;
            while j > 0 && out[j - 1].row > out[j].row {
                out.swap(j - 1, j);
                j -= 1;
            }
        }
        nr
    }

    /// The particle ranges (in `bins.order`) of the neighbour cells of the cell at fastest
    /// coordinate `cf` in row `own` whose key is larger than its own, in key order, adjacent
    /// ranges merged; returns how many. The rows' cursors only move forward: call it for the
    /// cells of a row in increasing `cf`.
    fn forward_ranges(&self, bins: &Bins, rows: &mut [NbRow], own: u64, cf: u64, out: &mut [(usize, usize); 18]) -> usize {
        let (t, per) = self.ordered();
        let t0 = t[0];
        let mut nr = 0;
        let mut push = |s0: usize, s1: usize| {
            if s0 < s1 {
                let (p0, p1) = (bins.start[s0] as usize, bins.start[s1] as usize);
                if nr > 0 && out[nr - 1].1 == p0 {
                    out[nr - 1].1 = p1;
                } else {
                    out[nr] = (p0, p1);
                    nr += 1;
                }
            }
        };
        for r in rows.iter_mut() {
            // the window [lo, hi] of fastest coordinates, and a cell reached across a periodic
            // wrap before or after it in key order (never inside it: a periodic axis has ≥ 3 cells)
            let (lo, hi, before, after) = if r.row == own {
                (cf + 1, cf + 1, None, (per[0] && cf == 0).then(|| t0 - 1))
            } else {
                (
                    cf.saturating_sub(1),
                    cf + 1,
                    (per[0] && cf == t0 - 1).then_some(0),
                    (per[0] && cf == 0).then(|| t0 - 1),
                )
            };
            let hi = hi.min(t0 - 1);
            if let Some(e) = before {
                let (s0, s1) = bins.cells_in(r.s0, r.s1, r.base + e, r.base + e);
                push(s0, s1);
            }
            if lo <= hi {
                let keys = &bins.keys;
                while r.a < r.s1 && keys[r.a] < r.base + lo {
                    r.a += 1;
                }
                r.b = r.b.max(r.a);
                while r.b < r.s1 && keys[r.b] <= r.base + hi {
                    r.b += 1;
                }
                push(r.a, r.b);
            }
            if let Some(e) = after {
                let (s0, s1) = bins.cells_in(r.s0, r.s1, r.base + e, r.base + e);
                push(s0, s1);
            }
        }
        nr
    }

    /// Every pair with centre distance below `rᵢ + rⱼ + extra` (minimum image on periodic axes),
    /// each once, oriented so that `id[pair[0]] < id[pair[1]]`, in an order that depends only on
    /// the input (not on threads). Exact when `rᵢ + rⱼ + extra` never exceeds the `min_cell` the
    /// grid was made with. The list's size is not bounded: see [`CellGrid::try_pairs`].
    pub fn pairs(&self, domain: &Domain, pos: &[Vec3], radius: &[f64], id: &[u64], extra: f64) -> Vec<[u32; 2]> {
        self.search(domain, pos, radius, id, extra, usize::MAX).unwrap_or_default()
    }

    /// [`CellGrid::pairs`], refused with a [`crate::MemoryLimit`] error (naming the pair count)
    /// as soon as the list would pass the memory limit at [`BYTES_PER_PAIR`] each: particles
    /// piled up on each other would otherwise make a list quadratic in their number.
    pub fn try_pairs(&self, domain: &Domain, pos: &[Vec3], radius: &[f64], id: &[u64], extra: f64) -> anyhow::Result<Vec<[u32; 2]>> {
        let max = (crate::guard::memory_limit() / BYTES_PER_PAIR).min(usize::MAX as f64) as usize;
        match self.search(domain, pos, radius, id, extra, max) {
            Some(v) => Ok(v),
            None => {
                let what = format!(
                    "a neighbour list of more than {max} pairs for {} particles (are particles piled up on each other, \
                     or is the skin or a law range far too large?)",
                    pos.len()
                );
                check_memory(what.clone(), (max as f64 + 1.0) * BYTES_PER_PAIR)?;
                anyhow::bail!("{what}")
            }
        }
    }

    /// The pair search; `None` once more than `max` pairs are found.
    fn search(&self, domain: &Domain, pos: &[Vec3], radius: &[f64], id: &[u64], extra: f64, max: usize) -> Option<Vec<[u32; 2]>> {
        let bins = self.bin(pos);
        let len = domain.lengths();
        let inv_len = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        let per = domain.periodic;
        let found = AtomicUsize::new(0);
        let m = bins.occupied();
        let chunks: Vec<Option<Vec<[u32; 2]>>> = (0..m.div_ceil(CHUNK_CELLS))
            .into_par_iter()
            .map(|ch| {
                let cells = ch * CHUNK_CELLS..((ch + 1) * CHUNK_CELLS).min(m);
                let np = bins.start[cells.end] - bins.start[cells.start];
                let mut out = Vec::with_capacity(4 * np as usize);
                let mut ranges = [(0usize, 0usize); 18];
                let mut rows = [NbRow::default(); 9];
                let (mut nrows, mut own, mut own_base) = (0, u64::MAX, 0);
                let t0 = self.ordered().0[0];
                let mut counted = 0;
                for slot in cells {
                    let key = bins.keys[slot];
                    if own == u64::MAX || key >= own_base + t0 {
                        own = key / t0;
                        own_base = own * t0;
                        nrows = self.neighbour_rows(&bins, own, &mut rows);
                    }
                    let nr = self.forward_ranges(&bins, &mut rows[..nrows], own, key - own_base, &mut ranges);
                    let (a0, a1) = bins.range(slot);
                    for a in a0..a1 {
                        let i = bins.order[a] as usize;
                        let (pi, ri) = (pos[i], radius[i]);
                        let mut test = |j: usize| {
                            let mut d = pi - pos[j];
                            for ax in 0..3 {
                                if per[ax] {
                                    d[ax] = min_image(d[ax], len[ax], inv_len[ax]);
                                }
                            }
                            let cut = ri + radius[j] + extra;
                            if d.norm_squared() < cut * cut {
                                let (lo, hi) = if i < j { (i, j) } else { (j, i) };
                                out.push(if id[lo] < id[hi] {
                                    [lo as u32, hi as u32]
                                } else {
                                    [hi as u32, lo as u32]
                                });
                            }
                        };
                        for &j in &bins.order[a + 1..a1] {
                            test(j as usize);
                        }
                        for &(b0, b1) in &ranges[..nr] {
                            for &j in &bins.order[b0..b1] {
                                test(j as usize);
                            }
                        }
                        // checked per particle: one crowded cell alone can hold a huge list
                        if out.len() - counted >= 1 << 16 {
                            let total = found.fetch_add(out.len() - counted, Ordering::Relaxed) + out.len() - counted;
                            counted = out.len();
                            if total > max {
                                return None;
                            }
                        }
                    }
                }
                let total = found.fetch_add(out.len() - counted, Ordering::Relaxed) + out.len() - counted;
                (total <= max).then_some(out)
            })
            .collect();
        let mut all = Vec::with_capacity(chunks.iter().map(|c| c.as_ref().map_or(0, Vec::len)).sum());
        for c in chunks {
            all.extend_from_slice(&c?);
        }
        Some(all)
    }
}

/// `d − l·round(d / l)`, bit for bit as [`Domain::min_image`], without the `round` library call
/// in the common cases (|d| < 1.5 l: every pair of wrapped coordinates).
#[inline(always)]
fn min_image(d: f64, l: f64, inv_l: f64) -> f64 {
    let q = d * inv_l;
    if q.abs() < 0.5 {
        d - l * 0.0
    } else if q.abs() < 1.5 {
        d - l * q.signum()
    } else {
        d - l * q.round()
    }
}

/// Sorts `(key, index)` items by key, stably (LSD radix sort, 11-bit digits, over the bits that
/// the keys span); nothing to do when already sorted. `NOWHERE` keys sort last.
fn radix_sort(items: &mut Vec<(u64, u32)>) {
    let (mut lo, mut hi, mut sorted, mut prev) = (u64::MAX, 0u64, true, 0u64);
    for &(k, _) in items.iter() {
        sorted &= prev <= k;
        prev = k;
        if k != NOWHERE {
            lo = lo.min(k);
            hi = hi.max(k);
        }
    }
    if sorted {
        return;
    }
    let span = if lo > hi { 0 } else { hi - lo + 1 }; // NOWHERE maps to `span`
    let rel = |k: u64| if k == NOWHERE { span } else { k - lo };
    const D: u32 = 11;
    const B: usize = 1 << D;
    let digits = (64 - span.leading_zeros()).div_ceil(D) as usize;
    // the histograms of every digit in one read
    let mut hist = vec![0usize; digits * B];
    for &(k, _) in items.iter() {
        let r = rel(k);
        for d in 0..digits {
            hist[d * B + ((r >> (d as u32 * D)) as usize & (B - 1))] += 1;
        }
    }
    let mut tmp = vec![(0u64, 0u32); items.len()];
    for (d, count) in hist.chunks_exact_mut(B).enumerate() {
        if count.contains(&items.len()) {
            continue; // every key has this digit: the pass would not move anything
        }
        let mut acc = 0;
        for c in count.iter_mut() {
            (*c, acc) = (acc, acc + *c);
        }
        let shift = d as u32 * D;
        for &it in items.iter() {
            let b = (rel(it.0) >> shift) as usize & (B - 1);
            tmp[count[b]] = it;
            count[b] += 1;
        }
        std::mem::swap(items, &mut tmp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_image_matches_domain_bit_for_bit() {
        let d = Domain::new(Vec3::zeros(), Vec3::new(0.3, 1.0, 7.0), [true, true, true]);
        let len = d.lengths();
        let inv = Vec3::new(1.0 / len.x, 1.0 / len.y, 1.0 / len.z);
        for &x in &[
            0.0,
            -0.0,
            0.1,
            0.15,
            -0.15,
            0.149_999_999,
            0.29,
            -0.29,
            0.45,
            -0.45,
            0.4499,
            1.0,
            -5.3,
            1e9,
            f64::NAN,
            f64::INFINITY,
        ] {
            let v = d.min_image(Vec3::new(x, x, x), &len, &inv);
            for a in 0..3 {
                let w = min_image(x, len[a], inv[a]);
                assert!(
                    w.to_bits() == v[a].to_bits() || (w == 0.0 && v[a] == 0.0) || (w.is_nan() && v[a].is_nan()),
                    "{x} axis {a}: {w} vs {}",
                    v[a]
                );
            }
        }
    }

    #[test]
    fn radix_sort_is_stable_and_puts_nowhere_last() {
        let mut items: Vec<(u64, u32)> = [5u64, NOWHERE, 3, 5, 1 << 40, 0, 3, NOWHERE, 7]
            .iter()
            .enumerate()
            .map(|(i, &k)| (k, i as u32))
            .collect();
        let mut expect = items.clone();
        expect.sort();
        radix_sort(&mut items);
        assert_eq!(items, expect);
    }
}
