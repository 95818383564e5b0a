//! Insertion at a steady mass or number rate over a time window (LIGGGHTS
//! `fix insert/rate/region`, an EDEM dynamic factory), with a state that a checkpoint can hold.
//!
//! A [`RateSource`] is the configuration; a [`RateState`] what has happened so far. The driver
//! calls [`RateSource::batch`] between steps when [`RateSource::is_batch_step`] says so; the
//! batch draws radii until the drawn mass (or count) reaches what is due by the current time,
//! then places the drawn spheres without overlap. Spheres that find no free place are kept
//! (deferred) and retried first at the next batch, so none is lost; at most
//! [`RateSource::max_pending`] wait at once, so a full region stops the drawing (the rate is
//! then not met, and the batch says so) instead of growing a list without bound. A batch tries
//! at most `max_attempts` candidate places per sphere and [`BATCH_ATTEMPTS`] (or
//! `max_attempts`, if larger) in all; spheres left untried wait for the next batch. So a batch
//! never hangs, however full the region.
//!
//! Determinism: the random numbers of a batch come from a generator seeded with the source's
//! seed and the step number ([`batch_seed`]), so they are a pure function of the step; the rest
//! of the state (drawn and placed mass and count, the deferred radii) is [`RateState`], which
//! [`RateState::to_words`] and [`RateState::from_words`] turn into checkpoint words and back
//! exactly. A run resumed from a checkpoint thus inserts the same particles at the same steps.

use super::{place_spheres_where, sphere_volume, Region, Rng, SizeDistribution, Sphere};
use dem_core::Vec3;

/// Most candidate places one batch tries in all (unless `max_attempts` is larger): a bound on
/// its cost, some tens of milliseconds.
pub const BATCH_ATTEMPTS: usize = 200_000;

/// How fast a [`RateSource`] inserts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rate {
    /// Mass per time (kg/s): radii are drawn until the drawn mass reaches `rate × elapsed`.
    Mass(f64),
    /// Particles per time (1/s): the count due is ⌊rate × elapsed⌋.
    Number(f64),
}

/// Insertion of spheres drawn from `distribution` into `region` at `rate` between `start` and
/// `end` (s), one batch every `every` steps and one more at the first step at or after `end`.
#[derive(Clone, Debug, PartialEq)]
pub struct RateSource {
    /// Where the spheres appear (each whole sphere inside).
    pub region: Region,
    /// Radius distribution (m), sampled by number.
    pub distribution: SizeDistribution,
    /// Particle density (kg/m³), > 0: converts radii to masses.
    pub density: f64,
    /// The rate (kg/s or 1/s), > 0.
    pub rate: Rate,
    /// Start of the window (s).
    pub start: f64,
    /// End of the window (s), > start.
    pub end: f64,
    /// Steps between batches, ≥ 1.
    pub every: u64,
    /// Placement attempts per sphere per batch, ≥ 1.
    pub max_attempts: usize,
    /// Most deferred spheres waiting at once (see the module docs); 0: automatic, the larger
    /// of 1000 and twice the expected spheres of one batch at the current time step.
    pub max_pending: usize,
    /// Seed of the batch generators.
    pub seed: u64,
}

/// What a [`RateSource`] has done so far (kg, counts); restored from a checkpoint exactly.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RateState {
    /// Mass of every radius drawn so far (kg), placed or deferred.
    pub drawn_mass: f64,
    /// Radii drawn so far.
    pub drawn_count: u64,
    /// Mass of the spheres placed so far (kg).
    pub placed_mass: f64,
    /// Spheres placed so far.
    pub placed_count: u64,
    /// Mass placed by the end of the window (kg), set by the batch that closed it.
    pub window_mass: f64,
    /// Radii drawn but not yet placed (m), retried at the next batches.
    pub pending: Vec<f64>,
    /// The batch at the end of the window has been made: nothing more is drawn.
    pub closed: bool,
    /// Some batch stopped drawing because `max_pending` spheres were waiting (region full).
    pub capped: bool,
}

/// What one batch did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// The spheres placed now, in placement order (largest first).
    pub spheres: Vec<Sphere>,
    /// Spheres drawn but not placed, kept for the next batch.
    pub deferred: usize,
    /// This batch stopped drawing at `max_pending` waiting spheres: the rate is not met.
    pub capped: bool,
    /// This batch closed the window (the first at or after `end`).
    pub closing: bool,
}

/// The seed of the generator of the batch at `step` of a source seeded with `seed`: a
/// SplitMix64 mix of the two, so that neighbouring steps and seeds give unrelated streams.
pub fn batch_seed(seed: u64, step: u64) -> u64 {
    let mut z = seed ^ step.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(0x6a09_e667_f3bc_c909);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl RateSource {
    /// Checks every parameter; the message names the key and its allowed range.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.region.validate()?;
        self.distribution.validate()?;
        if !(self.density > 0.0 && self.density.is_finite()) {
            anyhow::bail!("rate insertion: `density` = {} kg/m³; allowed: a finite value > 0", self.density);
        }
        let (r, key, unit) = match self.rate {
            Rate::Mass(r) => (r, "mass_rate", "kg/s"),
            Rate::Number(r) => (r, "number_rate", "1/s"),
        };
        if !(r > 0.0 && r.is_finite()) {
            anyhow::bail!("rate insertion: `{key}` = {r} {unit}; allowed: a finite value > 0");
        }
        if !self.start.is_finite() {
            anyhow::bail!("rate insertion: `start` = {} s; allowed: a finite time", self.start);
        }
        if !(self.end > self.start && self.end.is_finite()) {
            anyhow::bail!(
                "rate insertion: `end` = {} s; allowed: a finite time > start = {} s",
                self.end,
                self.start
            );
        }
        if self.every == 0 || self.max_attempts == 0 {
            anyhow::bail!("rate insertion: `every` and `max_attempts` must be ≥ 1");
        }
        let rmax = self.distribution.max_radius();
        if !self.region.fits(rmax) {
            anyhow::bail!("rate insertion: the region is too small for the largest sphere (radius {rmax:e} m)");
        }
        Ok(())
    }

    /// Duration of the window (s).
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }

    /// Mass (kg, [`Rate::Mass`]) or count ([`Rate::Number`]) due by `time` (s); at or after
    /// `end − dt/2` the whole window's amount.
    pub fn due(&self, time: f64, dt: f64) -> f64 {
        let elapsed = if time >= self.end - 0.5 * dt {
            self.duration()
        } else {
            (time - self.start).clamp(0.0, self.duration())
        };
        match self.rate {
            Rate::Mass(r) => r * elapsed,
            Rate::Number(r) => (r * elapsed + 1e-9).floor(),
        }
    }

    /// Expected number of spheres over the whole window (for memory estimates).
    pub fn expected_count(&self) -> f64 {
        match self.rate {
            Rate::Mass(r) => r * self.duration() / (self.density * self.distribution.mean_volume()),
            Rate::Number(r) => (r * self.duration()).floor(),
        }
    }

    /// The most deferred spheres that may wait at once with time step `dt` (s): `max_pending`,
    /// or when it is 0 the larger of 1000 and twice the spheres expected in one batch.
    pub fn pending_limit(&self, dt: f64) -> usize {
        if self.max_pending > 0 {
            return self.max_pending;
        }
        let per_batch = self.expected_count() * self.every as f64 * dt / self.duration();
        let n = (2.0 * per_batch).ceil();
        if n.is_finite() {
            (n.min(1e9) as usize).max(1000)
        } else {
            1000
        }
    }

    /// Is a batch due at the step boundary `step` (time `time`, s; step `dt`, s)? Every
    /// `every` steps inside the window, at the first step at or after `end`, and after that
    /// every `every` steps while deferred spheres wait.
    pub fn is_batch_step(&self, st: &RateState, step: u64, time: f64, dt: f64) -> bool {
        if time < self.start - 0.5 * dt {
            return false;
        }
        let regular = step.is_multiple_of(self.every);
        if st.closed {
            return regular && !st.pending.is_empty();
        }
        regular || time >= self.end - 0.5 * dt
    }

    /// One batch at `step` (time `time`, s): draws what is due, then places the waiting spheres
    /// (deferred ones included) without overlap with each other and `existing`, at centres
    /// that `accept` (e.g. clear of the walls). Updates `st`.
    pub fn batch(
        &self,
        st: &mut RateState,
        step: u64,
        time: f64,
        dt: f64,
        existing: &[Sphere],
        accept: &dyn Fn(&Vec3, f64) -> bool,
    ) -> anyhow::Result<Batch> {
        let mut rng = Rng::new(batch_seed(self.seed, step));
        let mut out = Batch::default();
        if !st.closed {
            let due = self.due(time, dt);
            let limit = self.pending_limit(dt);
            loop {
                let behind = match self.rate {
                    Rate::Mass(_) => st.drawn_mass < due,
                    Rate::Number(_) => (st.drawn_count as f64) < due,
                };
                if !behind {
                    break;
                }
                if st.pending.len() >= limit {
                    out.capped = true;
                    st.capped = true;
                    break;
                }
                let r = self.distribution.sample(&mut rng);
                st.drawn_mass += self.density * sphere_volume(r);
                st.drawn_count += 1;
                st.pending.push(r);
            }
        }
        let radii = std::mem::take(&mut st.pending);
        let budget = BATCH_ATTEMPTS.max(self.max_attempts);
        let (placed, failed) = place_spheres_where(&self.region, &radii, existing, &mut rng, self.max_attempts, budget, accept)?;
        for s in &placed {
            st.placed_mass += self.density * sphere_volume(s.radius);
            st.placed_count += 1;
        }
        st.pending = failed;
        out.deferred = st.pending.len();
        out.spheres = placed;
        if !st.closed && time >= self.end - 0.5 * dt {
            st.closed = true;
            st.window_mass = st.placed_mass;
            out.closing = true;
        }
        Ok(out)
    }
}

/// Words of a [`RateState`] before its deferred radii.
const HEAD: usize = 8;

impl RateState {
    /// Appends the state as checkpoint words (f64; counts below 2⁵³ are exact).
    pub fn to_words(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&[
            self.drawn_mass,
            self.drawn_count as f64,
            self.placed_mass,
            self.placed_count as f64,
            self.window_mass,
            self.closed as u8 as f64,
            self.capped as u8 as f64,
            self.pending.len() as f64,
        ]);
        out.extend_from_slice(&self.pending);
    }

    /// Reads a state written by [`to_words`](Self::to_words) from the front of `w`; returns it
    /// with the words left over. A corrupt or short slice is an error, never a panic.
    pub fn from_words(w: &[f64]) -> anyhow::Result<(Self, &[f64])> {
        if w.len() < HEAD {
            anyhow::bail!("insertion state: {} words, at least {HEAD} needed", w.len());
        }
        let count = |x: f64, what: &str| -> anyhow::Result<u64> {
            if x >= 0.0 && x.fract() == 0.0 && x < 9.007_199_254_740_992e15 {
                Ok(x as u64)
            } else {
                anyhow::bail!("insertion state: {what} = {x}; allowed: a whole number ≥ 0")
            }
        };
        let n = count(w[7], "deferred count")? as usize;
        let rest = &w[HEAD..];
        if rest.len() < n {
            anyhow::bail!("insertion state: {n} deferred radii, {} words left", rest.len());
        }
        let st = Self {
            drawn_mass: w[0],
            drawn_count: count(w[1], "drawn count")?,
            placed_mass: w[2],
            placed_count: count(w[3], "placed count")?,
            window_mass: w[4],
            closed: w[5] != 0.0,
            capped: w[6] != 0.0,
            pending: rest[..n].to_vec(),
        };
        if st.pending.iter().any(|r| !(*r > 0.0 && r.is_finite())) {
            anyhow::bail!("insertion state: a deferred radius is not a finite value > 0");
        }
        Ok((st, &rest[n..]))
    }
}
