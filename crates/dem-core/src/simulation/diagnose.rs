//! What the blow-up guard reports: the first offending particle (in id order), the quantity,
//! and a likely cause worked out from the time step, gravity, speeds, overlaps and walls.

use super::Simulation;
use crate::guard::{BlowUp, BlowUpKind};
use crate::Vec3;

fn finite(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// |v| without overflow for huge components (NaN stays NaN).
fn safe_norm(v: &Vec3) -> f64 {
    let m = max_abs(v);
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * (v / m).norm()
}

fn max_abs(v: &Vec3) -> f64 {
    v.iter().fold(0.0f64, |m, c| if c.is_nan() || c.abs() > m { c.abs() } else { m })
}

impl Simulation {
    /// Largest displacement per step before the blow-up guard stops the run, as a fraction of
    /// the particle's radius (default 0.5).
    pub fn max_step_fraction(&self) -> f64 {
        self.max_step_fraction
    }

    /// Sets the largest displacement per step, as a fraction of the particle's radius, before
    /// the blow-up guard stops the run (`f64::INFINITY` checks only for non-finite values).
    /// A contact can be missed altogether when a particle moves more than about its radius in
    /// one step, so values above 1 are rarely sensible.
    pub fn set_max_step_fraction(&mut self, f: f64) -> anyhow::Result<()> {
        if f.is_nan() || f <= 0.0 {
            anyhow::bail!("max_step_fraction = {f}; allowed: > 0 (or infinity to check only for NaN)");
        }
        self.max_step_fraction = f;
        Ok(())
    }

    /// Builds the report of a blow-up found in the current step. Called only on the failure
    /// path, so it may be slow.
    pub(super) fn diagnose_blow_up(&self) -> BlowUp {
        let p = &self.particles;
        let dt = self.dt;
        let frac = self.max_step_fraction;
        let mut worst: Option<(u64, usize, BlowUpKind, f64)> = None;
        let mut count = 0;
        for k in 0..p.len() {
            let kind = if !finite(&p.pos[k]) {
                Some((BlowUpKind::Position, max_abs(&p.pos[k])))
            } else if !finite(&p.force[k]) || !finite(&p.torque[k]) {
                Some((BlowUpKind::Force, max_abs(&p.force[k]).max(max_abs(&p.torque[k]))))
            } else if !finite(&p.vel[k]) || !finite(&p.omega[k]) {
                Some((BlowUpKind::Velocity, max_abs(&p.vel[k]).max(max_abs(&p.omega[k]))))
            } else {
                let d = safe_norm(&p.vel[k]) * dt;
                (d.is_nan() || d > frac * p.radius[k]).then_some((BlowUpKind::Displacement, d))
            };
            if let Some((kind, value)) = kind {
                count += 1;
                if worst.is_none_or(|w| p.id[k] < w.0) {
                    worst = Some((p.id[k], k, kind, value));
                }
            }
        }
        let (id, k, kind, value) = worst.unwrap_or((u64::MAX, 0, BlowUpKind::Position, f64::NAN));
        let radius = p.radius.get(k).copied().unwrap_or(f64::NAN);
        BlowUp {
            id,
            step: self.step_count + 1,
            time: self.time + dt,
            kind,
            value,
            radius,
            count,
            cause: self.likely_cause(k),
        }
    }

    /// The most likely cause of a blow-up of particle index `k`, in words.
    fn likely_cause(&self, k: usize) -> String {
        let p = &self.particles;
        let dt = self.dt;
        let mut causes = Vec::new();
        let (limit, by) = self.stability_limit();
        if dt > limit {
            causes.push(format!(
                "the time step dt = {dt:.4e} s is {:.3}× the stability limit {limit:.4e} s set by {by}; use dt ≤ {limit:.4e} s \
                 (0.1-0.3 of it) and do not force it",
                dt / limit
            ));
        }
        let r_min = p.radius.iter().copied().fold(f64::INFINITY, f64::min);
        let g = safe_norm(&self.gravity);
        if !g.is_finite() || g * dt * dt > 0.01 * r_min {
            causes.push(format!(
                "gravity |g| = {g:.3e} m/s² moves a particle by {:.3e} m per step from rest (radius {r_min:.3e} m): check `gravity`",
                0.5 * g * dt * dt
            ));
        }
        if let (Some(v), Some(r)) = (p.vel.get(k), p.radius.get(k)) {
            let speed = safe_norm(v);
            if self.step_count < 10 && speed * dt > 0.1 * r {
                causes.push(format!(
                    "the particle moves at {speed:.3e} m/s, {:.3e} radii per step, from the start: check initial velocities",
                    speed * dt / r
                ));
            }
        }
        // overlaps: at the start as built (the current positions have already moved by the
        // broken step); later, the neighbour list's current overlaps
        let (overlap, when) = if self.step_count < 10 {
            (self.initial_overlap, " at the start")
        } else {
            (self.largest_overlap(), "")
        };
        if let Some((a, b, ratio)) = overlap {
            if ratio > 0.1 {
                causes.push(format!(
                    "particles id {a} and {b} overlap by {:.0} % of the smaller radius{when}: check the initial packing or `max_overlap`",
                    100.0 * ratio
                ));
            }
        }
        if let Some(m) = p.material.get(k) {
            for w in &self.walls {
                if self.law_between(*m, w.material()).is_none() {
                    causes.push(format!(
                        "no contact law between the particle's material `{}` and the wall material `{}`: the particle passes through the wall",
                        self.materials[*m as usize].name,
                        self.materials[w.material() as usize].name
                    ));
                    break;
                }
            }
        }
        if causes.is_empty() {
            causes.push(format!(
                "forces grew without bound: the time step ({:.2}× the stability limit) may be too large for the contact stiffness, \
                 or a controller or force hook drives particles too hard",
                dt / limit
            ));
        }
        causes.join("; or ")
    }

    /// The pair in the neighbour list with the largest overlap relative to the smaller
    /// radius: (id a, id b, overlap / r_min).
    pub(super) fn largest_overlap(&self) -> Option<(u64, u64, f64)> {
        let p = &self.particles;
        let len = self.domain.lengths();
        let inv = len.map(|l| 1.0 / l);
        let mut best: Option<(u64, u64, f64)> = None;
        for pr in &self.pairs {
            let (i, j) = (pr[0] as usize, pr[1] as usize);
            if i >= p.len() || j >= p.len() {
                continue;
            }
            let d = self.domain.min_image(p.pos[i] - p.pos[j], &len, &inv);
            let ov = p.radius[i] + p.radius[j] - d.norm();
            let ratio = ov / p.radius[i].min(p.radius[j]);
            if ratio.is_finite() && best.is_none_or(|b| ratio > b.2) {
                best = Some((p.id[i], p.id[j], ratio));
            }
        }
        best
    }
}
