//! The batched (four-lane) form of EEPA: [`PairLaw::interact4`] of [`Eepa`], with every active
//! lane the bits of the scalar `interact` (force, torque and updated history).
//!
//! The lane code covers the common configurations: n = x = 3/2 (δⁿ = δ√δ, Sₙ ∝ √δ, no `powf`),
//! no or constant load-dependent adhesion k_adh, k₁ constant or from the materials, Mindlin or
//! linear tangential spring, rescaled or total tangential history. The normal law's branches
//! (virgin loading, k₂ line, adhesive branch with the rule-6 reload) become selects in the same
//! order of operations as [`Eepa::normal`]. EPSD rolling runs on the four lanes too
//! ([`epsd_torque4`]); constant rolling is evaluated lane by lane with the scalar code. Any other
//! configuration (a general exponent, the Δγ adhesion with its roots) runs the scalar
//! `interact` lane by lane.
//!
//! [`PairLaw::interact4`]: dem_core::law::PairLaw::interact4

use super::{Adhesion, Eepa, EepaHistory, K1Source, TangentialModel};
use crate::cohesive_common::Power;
use crate::rolling::{epsd_torque4, rolling_torque_hist, RollingConfig};
use crate::tangential::{spring_coulomb_scaled4, TangentialHistory};
use dem_core::law::batch::{interact_lanewise, scale4, select4, v4_from, v4_to, F4, V4};
use dem_core::law::{Contact4, ContactForce4};

impl Eepa {
    /// True when the lane code of [`interact4`] covers this law: n = x = 3/2 and no or a
    /// constant k_adh (N/mˣ). Otherwise `interact4` runs the scalar law lane by lane.
    #[inline(always)]
    pub(super) fn lanes_cover(&self) -> bool {
        self.n == Power::ThreeHalves && self.x == Power::ThreeHalves && matches!(self.adhesion, Adhesion::None | Adhesion::Constant(_))
    }

    /// Tangential stiffness S_t (N/m) of four contacts of effective radius `rstar` (m), virgin
    /// stiffness `k1` (N/mⁿ) and overlap `delta` (m) with √δ = `sqrt_d` (m^½), for n = 3/2:
    /// [`tangential_stiffness`](Eepa::tangential_stiffness) lane by lane (the same bits).
    #[inline(always)]
    fn tangential_stiffness4(&self, rstar: F4, k1: F4, delta: F4, sqrt_d: F4) -> F4 {
        match self.tangential {
            TangentialModel::Mindlin => self.kt_mult * (8.0 * self.gstar * (rstar * delta).sqrt()),
            TangentialModel::Linear => self.kt_mult * (1.5 * k1 * sqrt_d),
        }
    }
}

/// The first four history fields (p_line mⁿ, p_hist mⁿ, k_adh N/mˣ, delta_prev m) of one lane.
#[inline(always)]
fn col(hl: &EepaHistory) -> [f64; 4] {
    [hl.p_line, hl.p_hist, hl.k_adh, hl.delta_prev]
}

/// [`Eepa`]'s `interact4`: normal law, damping and tangential spring on four lanes (n = x = 3/2,
/// no or constant k_adh), the rolling torque lane by lane with the scalar code; the scalar law
/// lane by lane for the other configurations. Forces in N, torques in N·m; updates the
/// histories `h` of the active lanes.
#[inline(always)]
pub(super) fn interact4(law: &Eepa, c: &Contact4, h: &mut [EepaHistory; 4]) -> ContactForce4 {
    if !law.lanes_cover() {
        return interact_lanewise(law, c, h);
    }
    let lanes = c.lanes();
    let zero = lanes.zero();
    // interact: δ ≤ 0 resets the history and returns no force
    let touch = !c.delta.cmp_le(zero);
    let [p_line, p_hist, k_adh, delta_prev] = lanes.transpose([&col(&h[0]), &col(&h[1]), &col(&h[2]), &col(&h[3])]);

    // normal(): the plastic history and the branch
    let d = c.delta;
    let sqrt_d = d.sqrt();
    let k1 = match law.k1 {
        K1Source::Constant(k) => lanes.splat(k),
        K1Source::FromModulus(m) => m * c.rstar.sqrt(),
    };
    let k2 = k1 * law.k2_ratio;
    let dn = d * sqrt_d;
    let dx = dn;
    let lp = law.lambda_p * dn;
    let virgin = lp.cmp_ge(p_line);
    // virgin loading: p_line ← λp δⁿ, p_hist grows, a constant k_adh is (re)set
    let p_hist_new = F4::select(virgin & lp.cmp_gt(p_hist), lp, p_hist);
    let k_adh_new = match law.adhesion {
        Adhesion::Constant(k) => F4::select(virgin, lanes.splat(k), k_adh),
        _ => k_adh,
    };
    // unloading/reloading: the k₂ line or the adhesive branch (with the old k_adh)
    let f2 = k2 * (dn - p_line);
    let fa = -k_adh * dx;
    let elastic = f2.cmp_gt(fa);
    // rule 6: a new k₂ line through the current point of the adhesive curve
    // (rare: its division only when a lane takes it)
    let reload = !virgin & !elastic & d.cmp_gt(delta_prev);
    let p_line_new = if reload.any() {
        let p_reload = dn + k_adh / k2 * dx;
        F4::select(virgin, lp, F4::select(reload, p_reload, p_line))
    } else {
        F4::select(virgin, lp, p_line)
    };
    let f_el = F4::select(virgin, k1 * dn, F4::select(elastic, f2, fa));
    let k_branch = F4::select(virgin, k1, k2);
    let f_hys = law.f0 + f_el;
    let s_n = 1.5 * k_branch * sqrt_d;
    let n_eff = (f_el + k_adh_new * dx).max(zero);

    // interact(): damping, tangential spring
    let f_n = f_hys - law.damping * (s_n * c.mstar).sqrt() * c.vn;
    let st = law.tangential_stiffness4(c.rstar, k1, d, sqrt_d);
    let ct = law.damping * (st * c.mstar).sqrt();
    let mut xi: V4 = v4_from(lanes, [&h[0].xi, &h[1].xi, &h[2].xi, &h[3].xi]);
    if law.tangential_history == TangentialHistory::Rescaled {
        // loading (S_t grows with δ): keep the elastic force
        let st_old = law.tangential_stiffness4(c.rstar, k1, delta_prev, delta_prev.sqrt());
        let grows = delta_prev.cmp_lt(d) & st.cmp_gt(st_old);
        xi = select4(grows, &scale4(&xi, st_old / st), &xi);
    }
    let one = lanes.splat(1.0);
    let ft = spring_coulomb_scaled4(&mut xi, &c.n, st, ct, &c.vt, c.dt, law.friction * n_eff, one, one);

    // rolling, limited by N_eff with Sₙ of the branch: EPSD on four lanes, the constant
    // torque lane by lane with the scalar code
    let zero3 = lanes.zero3();
    let tb = touch.bits();
    let mut torque = zero3;
    let mut m_roll = None;
    match law.rolling {
        RollingConfig::None => {}
        RollingConfig::Epsd { mu_r, eta_r } => {
            let mut mk = v4_from(lanes, [&h[0].m_roll, &h[1].m_roll, &h[2].m_roll, &h[3].m_roll]);
            torque = select4(touch, &epsd_torque4(mu_r, eta_r, c, n_eff, s_n, &mut mk), &zero3);
            m_roll = Some(v4_to(&select4(touch, &mk, &zero3)));
        }
        RollingConfig::Constant { .. } => {
            let work = (touch & c.active).bits();
            let (n_eff, s_n) = (n_eff.to_array(), s_n.to_array());
            let mut t = [[0.0; 3]; 4];
            let cs = c.to_lanes();
            for (l, (hl, cl)) in h.iter_mut().zip(cs.iter()).enumerate() {
                if work >> l & 1 != 0 {
                    t[l] = rolling_torque_hist(&law.rolling, cl, n_eff[l], s_n[l], &mut hl.m_roll).into();
                }
            }
            torque = v4_from(lanes, t.each_ref());
        }
    }

    // histories back, zero where detached
    let rows = lanes.transpose([
        &F4::select(touch, p_line_new, zero).to_array(),
        &F4::select(touch, p_hist_new, zero).to_array(),
        &F4::select(touch, k_adh_new, zero).to_array(),
        &F4::select(touch, d, zero).to_array(),
    ]);
    let xi = v4_to(&select4(touch, &xi, &zero3));
    for (l, (hl, (r, x))) in h.iter_mut().zip(rows.iter().zip(xi)).enumerate() {
        [hl.p_line, hl.p_hist, hl.k_adh, hl.delta_prev] = r.to_array();
        hl.xi = x;
        if let Some(m) = &m_roll {
            hl.m_roll = m[l];
        } else if tb >> l & 1 == 0 {
            hl.m_roll = [0.0; 3];
        }
    }
    ContactForce4 {
        normal: F4::select(touch, f_n, zero),
        tangential: select4(touch, &ft, &zero3),
        torque,
    }
}

#[cfg(test)]
mod tests {
    //! The lane code against the scalar law on random contacts, for the configurations it
    //! covers beyond the bench one of `tests/batch_kernel.rs`: the powder-tester law
    //! (`examples/ept/material.toml`: constant k_adh, pull-off force, EPSD rolling) and its
    //! variants (constant k₁, linear tangential spring, total history, constant rolling).
    //! Expected: every active lane has exactly the bits of `interact`.
    #![allow(clippy::unwrap_used)]
    use super::super::{Branch, EepaConfig};
    use super::*;
    use dem_core::law::batch::interact4_batches;
    use dem_core::law::Lanes;
    use dem_core::law::PairLaw;
    use dem_core::{Contact, Material, Vec3};

    /// Deterministic pseudo-random numbers in [0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn vec(&mut self, s: f64) -> Vec3 {
            Vec3::new(self.next() - 0.5, self.next() - 0.5, self.next() - 0.5) * s
        }
    }

    /// A random contact (radii ~1 mm, 5 % walls) with overlap `delta` (m).
    fn contact(g: &mut Lcg, delta: f64) -> Contact {
        let wall = g.next() < 0.05;
        let ri = 1e-3 * (0.3 + 0.9 * g.next());
        let rj = if wall { f64::INFINITY } else { 1e-3 * (0.3 + 0.9 * g.next()) };
        let mi = 2500.0 * 4.19 * ri.powi(3);
        let mj = if wall { f64::INFINITY } else { 2500.0 * 4.19 * rj.powi(3) };
        let n = g.vec(1.0).normalize();
        let speed = [0.0, 1e-4, 1e-2, 0.3][(g.next() * 4.0) as usize];
        let vrel = g.vec(speed);
        let vn = if g.next() < 0.05 { 0.0 } else { vrel.dot(&n) };
        let spin = [0.0, 1.0, 100.0][(g.next() * 3.0) as usize];
        Contact {
            delta,
            n,
            ri,
            rj,
            mi,
            mj,
            rstar: if wall { ri } else { ri * rj / (ri + rj) },
            mstar: if wall { mi } else { mi * mj / (mi + mj) },
            vn,
            vt: if g.next() < 0.05 { Vec3::zeros() } else { vrel - n * vn },
            omega_rel: g.vec(spin),
            dt: 1e-7,
            wall,
        }
    }

    /// A history after a random load/unload path of 1-8 steps ending near `c`.
    fn history(law: &Eepa, g: &mut Lcg, c: &Contact) -> EepaHistory {
        let mut h = EepaHistory::default();
        let peak = c.delta.abs().max(1e-7) * [1.0, 1.3, 2.5][(g.next() * 3.0) as usize];
        let steps = 1 + (g.next() * 8.0) as usize;
        for k in 0..steps {
            let mut cc = *c;
            cc.delta = peak * (0.2 + 0.8 * g.next()) * if k + 1 == steps { 0.6 } else { 1.0 };
            cc.vn = (g.next() - 0.5) * 0.2;
            cc.vt = c.vt + Vec3::new(g.next() - 0.5, g.next() - 0.5, 0.0) * 0.5;
            law.interact(&cc, &mut h);
        }
        if g.next() < 0.05 {
            h.xi = [0.0; 3];
        }
        h
    }

    /// `interact4` against `interact` on `batches` random batches; returns how often each
    /// branch (detached, virgin, k₂ line, adhesive) was compared.
    fn check(name: &str, law: &Eepa, seed: u64, batches: usize) -> [usize; 4] {
        assert!(law.lanes_cover(), "{name}: not covered by the lane code");
        let Some(lanes) = Lanes::detect() else { return [usize::MAX; 4] };
        let mut g = Lcg(seed);
        let (mut cs, mut hs, mut act) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..batches {
            let (mut cl, mut h4, mut ls) = ([None; 4], [EepaHistory::default(); 4], [None; 4]);
            for l in 0..4 {
                let u = g.next();
                let d = if u < 0.75 {
                    1e-7 + 1e-5 * g.next()
                } else if u < 0.85 {
                    10f64.powf(-15.0 + 6.0 * g.next())
                } else if u < 0.9 {
                    0.0
                } else {
                    -1e-6 * g.next()
                };
                let c = contact(&mut g, d);
                h4[l] = history(law, &mut g, &c);
                cl[l] = Some(c);
                if g.next() < 0.9 {
                    ls[l] = Some(c);
                } else {
                    cl[l] = Some(Contact { delta: f64::NAN, ..c });
                }
            }
            let mut c4 = Contact4::from_lanes(lanes, cl);
            c4.active = lanes.m4(ls.map(|c| c.is_some()));
            cs.push(c4);
            hs.push(h4);
            act.push(ls);
        }
        let mut want_h = hs.clone();
        let mut out = vec![ContactForce4::zero(lanes); batches];
        interact4_batches(law, &cs, &mut hs, &mut out);
        let mut seen = [0; 4];
        for b in 0..batches {
            for l in 0..4 {
                let Some(c) = act[b][l] else { continue };
                let branch = law.normal(&c, &mut want_h[b][l].clone()).branch;
                seen[branch as usize] += 1;
                let want = law.interact(&c, &mut want_h[b][l]);
                let got = out[b].lane(l);
                let ctx = format!("{name}: batch {b} lane {l} ({branch:?}), {c:?}");
                assert_eq!(got.normal.to_bits(), want.normal.to_bits(), "normal, {ctx}");
                for k in 0..3 {
                    assert_eq!(got.tangential[k].to_bits(), want.tangential[k].to_bits(), "tangential, {ctx}");
                    assert_eq!(got.torque[k].to_bits(), want.torque[k].to_bits(), "torque, {ctx}");
                }
                assert_eq!(bytemuck::bytes_of(&hs[b][l]), bytemuck::bytes_of(&want_h[b][l]), "history, {ctx}");
            }
        }
        seen
    }

    /// The law of `examples/ept/material.toml`.
    fn ept() -> EepaConfig {
        EepaConfig {
            plasticity_ratio: Some(0.5),
            k_adh: Some(4e5),
            pull_off_force: 2e-4,
            restitution: 0.5,
            friction: 0.5,
            rolling: RollingConfig::Epsd { mu_r: 0.05, eta_r: 0.3 },
            ..Default::default()
        }
    }

    #[test]
    fn powder_tester_law_and_variants_are_bit_identical() {
        let m = Material::new("powder", 2500.0, 5e7, 0.25);
        let ept = ept();
        let configs = [
            ept.clone(),
            EepaConfig {
                k1: Some(3e5),
                tangential: TangentialModel::Linear,
                ..ept.clone()
            },
            EepaConfig {
                tangential_history: TangentialHistory::Total,
                rolling: RollingConfig::Constant { mu_r: 0.05 },
                ..ept.clone()
            },
            EepaConfig {
                k_adh: None,
                rolling: RollingConfig::None,
                ..ept.clone()
            },
        ];
        for (k, cfg) in configs.iter().enumerate() {
            let law = cfg.law(&m, &m).unwrap();
            let seen = check(&format!("config {k}"), &law, 40 + k as u64, 3000);
            // every branch was compared (the adhesive one only with k_adh or f0)
            assert!(seen.iter().all(|&s| s > 100), "config {k}: branches seen {seen:?}");
            assert_eq!(Branch::Adhesive as usize, 3);
        }
    }

    #[test]
    fn other_configurations_fall_back_to_the_scalar_law() {
        let m = Material::new("powder", 2500.0, 5e7, 0.25);
        let base = EepaConfig {
            restitution: 0.5,
            ..Default::default()
        };
        assert!(base.law(&m, &m).unwrap().lanes_cover());
        for cfg in [
            EepaConfig { n: 1.3, ..base.clone() },
            EepaConfig { x: 2.0, ..base.clone() },
            EepaConfig {
                surface_energy: Some(0.1),
                ..base.clone()
            },
        ] {
            assert!(!cfg.law(&m, &m).unwrap().lanes_cover(), "{cfg:?}");
        }
    }
}
