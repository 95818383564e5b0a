//! Checkpoint state of a [`BondSet`]: a flat list of `f64` words, versioned.
//!
//! Layout version 2 (written by this build):
//!
//! | words | content |
//! |---|---|
//! | 1 | layout version, `2.0` |
//! | 1 | creation flag (0 or 1) |
//! | 1 | number of bonds n |
//! | 1 | history words per bond w ([`HistoryLayout::WORDS`] of the model's history) |
//! | n × (16 + w) | per bond: id_a, id_b (the `u64` ids as raw `f64` bits), L0 (m), r_b (m), frame_a and frame_b (quaternion i, j, k, w), the three strengths (Pa), broken flag (0 or 1), then the history's bytes as w raw `f64` words |
//!
//! Version 1 (earlier builds: `[creation flag, n, n × 16 words]`, no history and no version
//! word) is still read; its bonds get the default history, which is what those builds passed
//! to the model. Break events are not part of the state: after a restore the set has no
//! recorded events (broken bonds stay broken) and nothing left to report.

use super::BondSet;
use dem_core::bond::{BondForces, BondModel, BondReference, FailureRule, HistoryLayout};
use nalgebra::{Quaternion, UnitQuaternion};

/// The layout version that [`BondSet::state`] writes.
pub const STATE_VERSION: u32 = 2;
/// Words per bond before the history.
const ROW: usize = 2 + 2 + 8 + 3 + 1;
/// Header words of version 2.
const HEADER: usize = 4;

/// Appends the bytes of `h` as raw `f64` words (native byte order, so `f64` fields keep their
/// values on any platform).
fn push_history<H: bytemuck::Pod>(h: &H, out: &mut Vec<f64>) {
    for c in bytemuck::bytes_of(h).chunks_exact(8) {
        let mut w = [0u8; 8];
        w.copy_from_slice(c);
        out.push(f64::from_ne_bytes(w));
    }
}

/// The history whose bytes are the words `words` (exactly [`HistoryLayout::WORDS`] of them).
fn read_history<H: bytemuck::Pod>(words: &[f64]) -> H {
    let mut h: H = bytemuck::Zeroable::zeroed();
    for (c, w) in bytemuck::bytes_of_mut(&mut h).chunks_exact_mut(8).zip(words) {
        c.copy_from_slice(&w.to_ne_bytes());
    }
    h
}

/// A unit quaternion from its stored (i, j, k, w) words, bit for bit; refused unless its norm
/// is 1 to rounding.
fn quaternion(c: &[f64], bond: usize, end: char) -> anyhow::Result<UnitQuaternion<f64>> {
    let q = Quaternion::new(c[3], c[0], c[1], c[2]);
    let unit = (q.norm() - 1.0).abs() < 1e-9; // false for NaN
    if !unit {
        anyhow::bail!(
            "bond checkpoint: bond {bond}: frame_{end} has norm {} (allowed: a unit quaternion)",
            q.norm()
        );
    }
    Ok(UnitQuaternion::new_unchecked(q))
}

impl<M: BondModel, R: FailureRule<M>> BondSet<M, R> {
    /// Dynamic state for checkpoints (layout version 2, see the module documentation): the
    /// creation flag, then per bond the ids, reference, strengths, broken flag and history.
    pub fn state(&self) -> Vec<f64> {
        let words = HistoryLayout::<M::History>::WORDS;
        let mut s = Vec::with_capacity(HEADER + self.len() * (ROW + words));
        s.extend([STATE_VERSION as f64, self.created as u8 as f64, self.len() as f64, words as f64]);
        for k in 0..self.len() {
            let r = &self.reference[k];
            s.push(f64::from_bits(self.id_a[k]));
            s.push(f64::from_bits(self.id_b[k]));
            s.push(r.length);
            s.push(r.radius);
            s.extend(r.frame_a.coords.iter());
            s.extend(r.frame_b.coords.iter());
            s.extend(self.strength[k]);
            s.push(self.broken[k] as u8 as f64);
            push_history(&self.history[k], &mut s);
        }
        s
    }

    /// Restores what [`state`](Self::state) returned (or a version 1 state of an earlier
    /// build), bit for bit. Refused with a message naming the layout when the length, the
    /// version or the history size does not match this model; the set is unchanged then.
    pub fn set_state(&mut self, s: &[f64]) -> anyhow::Result<()> {
        let words = HistoryLayout::<M::History>::WORDS;
        let name = self.model.name().to_string();
        let count = |x: Option<&f64>| {
            x.copied()
                .filter(|n| *n >= 0.0 && n.fract() == 0.0 && n.is_finite())
                .map(|n| n as usize)
        };
        let (created, n, stored_words, body) = match s.first().copied() {
            Some(v) if v == STATE_VERSION as f64 => {
                let (Some(n), Some(w)) = (count(s.get(2)), count(s.get(3))) else {
                    anyhow::bail!(
                        "bond checkpoint ({name}): a version {STATE_VERSION} header needs {HEADER} words, it has {}",
                        s.len()
                    );
                };
                (s[1] != 0.0, n, w, &s[HEADER..])
            }
            Some(v) if v == 0.0 || v == 1.0 => match count(s.get(1)) {
                // version 1: no history words
                Some(n) => (v != 0.0, n, 0, &s[2..]),
                None => anyhow::bail!("bond checkpoint ({name}): {} values do not match the bond layout", s.len()),
            },
            Some(v) => anyhow::bail!("bond checkpoint ({name}): layout version {v}; this build reads versions 1 and {STATE_VERSION}"),
            None => anyhow::bail!("bond checkpoint ({name}): empty state"),
        };
        let legacy = s[0] != STATE_VERSION as f64;
        if !legacy && stored_words != words {
            anyhow::bail!(
                "bond checkpoint ({name}): {stored_words} history words per bond, this model keeps {words}; \
                 a checkpoint can only be restored into the bond model that wrote it"
            );
        }
        let row = ROW + stored_words;
        if n.checked_mul(row) != Some(body.len()) {
            anyhow::bail!(
                "bond checkpoint ({name}): {} values do not match the bond layout (version {}: {} header words, then {row} per bond for {n} bonds)",
                s.len(),
                if legacy { 1 } else { STATE_VERSION },
                s.len() - body.len()
            );
        }
        let mut id_a = Vec::with_capacity(n);
        let mut id_b = Vec::with_capacity(n);
        let mut reference = Vec::with_capacity(n);
        let mut strength = Vec::with_capacity(n);
        let mut broken = Vec::with_capacity(n);
        let mut history = Vec::with_capacity(n);
        for (k, r) in body.chunks_exact(row).enumerate() {
            let (a, b) = (r[0].to_bits(), r[1].to_bits());
            if a >= b || (k > 0 && (id_a[k - 1], id_b[k - 1]) >= (a, b)) {
                anyhow::bail!("bond checkpoint ({name}): bond {k} ({a}, {b}) breaks the id order (smaller id first, pairs ascending)");
            }
            id_a.push(a);
            id_b.push(b);
            reference.push(BondReference {
                length: r[2],
                radius: r[3],
                frame_a: quaternion(&r[4..8], k, 'a')?,
                frame_b: quaternion(&r[8..12], k, 'b')?,
            });
            strength.push([r[12], r[13], r[14]]);
            broken.push(r[15] != 0.0);
            history.push(if legacy { M::History::default() } else { read_history(&r[ROW..]) });
        }
        self.created = created;
        self.periodic_pending = false;
        self.id_a = id_a;
        self.id_b = id_b;
        self.reference = reference;
        self.strength = strength;
        self.broken = broken;
        self.history = history;
        self.forces = vec![BondForces::default(); n];
        self.events.clear();
        self.reported = 0;
        self.index.clear();
        Ok(())
    }
}
