//! Contact-history storage aligned with a contact list, and its carry-over across rebuilds.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Stable key of a contact: `(id_i, id_j)` with `id_i < id_j` for pairs; `(wall, id)` for walls.
pub type Key = (u64, u64);

/// History of one law's contacts: `keys[k]` owns `hist[k*stride..(k+1)*stride]`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ContactStore {
    /// `f64`s per contact.
    pub stride: usize,
    /// Stable key of each contact.
    pub keys: Vec<Key>,
    /// Flat history array.
    pub hist: Vec<f64>,
}

impl ContactStore {
    /// An empty store with `stride` values per contact.
    pub fn new(stride: usize) -> Self {
        Self {
            stride,
            keys: Vec::new(),
            hist: Vec::new(),
        }
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// Replaces the contact list by `new_keys`, carrying the history of every key present before
    /// and giving new keys the default (all-zero bits) history. The old keys are sorted once and
    /// each new key is found by binary search (O(n log n), in parallel, deterministic), which
    /// keeps the transient memory at one sorted index of the old list.
    pub fn rekey(&mut self, new_keys: Vec<Key>) {
        let s = self.stride;
        let mut new_hist = vec![0.0; new_keys.len() * s];
        if s > 0 && !self.keys.is_empty() && !new_keys.is_empty() {
            let mut old: Vec<(Key, u32)> = self.keys.iter().enumerate().map(|(k, &key)| (key, k as u32)).collect();
            old.par_sort_unstable();
            let old_hist = &self.hist;
            new_hist
                .par_chunks_mut(s)
                .zip(new_keys.par_iter())
                .with_min_len(1024)
                .for_each(|(h, key)| {
                    if let Ok(k) = old.binary_search_by(|(ok, _)| ok.cmp(key)) {
                        let o = old[k].1 as usize * s;
                        h.copy_from_slice(&old_hist[o..o + s]);
                    }
                });
        }
        self.keys = new_keys;
        self.hist = new_hist;
    }

    /// History of the contact with `key`, if listed.
    pub fn get(&self, key: Key) -> Option<&[f64]> {
        let k = self.keys.iter().position(|&x| x == key)?;
        Some(&self.hist[k * self.stride..(k + 1) * self.stride])
    }
}
