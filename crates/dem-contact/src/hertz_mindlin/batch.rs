//! The batched (four-lane) form of Hertz-Mindlin: [`PairLaw::interact4`] of
//! [`HertzMindlinSliding`](super::HertzMindlinSliding) and [`HertzMindlin`], with every lane the bits of `interact`.
//!
//! [`PairLaw::interact4`]: dem_core::law::PairLaw::interact4

use super::{HertzMindlin, HertzMindlinHistory, HertzMindlinSlidingHistory};
use crate::damping::TWO_SQRT_5_6;
use crate::rolling::{rolling_torque_hist, RollingConfig};
use crate::tangential::{mindlin_loading_ratio4, spring_coulomb_scaled4, TangentialHistory};
use dem_core::law::batch::{select4, v4_from, v4_to, F4, V4};
use dem_core::law::{Contact4, ContactForce4};

impl HertzMindlin {
    /// [`normal_and_tangential`](HertzMindlin::normal_and_tangential) of four contacts: normal
    /// force (N, damping included), tangential force (N), elastic Hertz force (N) and S_n
    /// (N/m) per lane; updates the springs `xi` (m) of every lane.
    #[inline(always)]
    fn normal_and_tangential4(&self, c: &Contact4, xi: &mut V4) -> (F4, V4, F4, F4) {
        let sqrt_rd = (c.rstar * c.delta).sqrt();
        let sn = 2.0 * self.estar * sqrt_rd;
        let f_el = sn * c.delta * (2.0 / 3.0);
        // hertz_coefficient(β, S_n, m*)
        let cn = -TWO_SQRT_5_6 * self.beta * (sn * c.mstar).sqrt();
        let f_n = f_el - cn * c.vn;
        let st = 8.0 * self.gstar * sqrt_rd;
        let ct = cn * self.ct_over_cn;
        let (num, den) = match self.tangential_history {
            TangentialHistory::Rescaled => mindlin_loading_ratio4(c.delta, c.vn, c.dt),
            TangentialHistory::Total => (c.lanes().splat(1.0), c.lanes().splat(1.0)),
        };
        let ft = spring_coulomb_scaled4(xi, &c.n, st, ct, &c.vt, c.dt, self.friction * f_el, num, den);
        (f_n, ft, f_el, sn)
    }
}

/// [`HertzMindlinSliding`](super::HertzMindlinSliding)'s `interact4`.
#[inline(always)]
pub(super) fn sliding4(law: &HertzMindlin, c: &Contact4, h: &mut [HertzMindlinSlidingHistory; 4]) -> ContactForce4 {
    let lanes = c.lanes();
    // interact: δ ≤ 0 resets the history and returns no force
    let touch = !c.delta.cmp_le(lanes.zero());
    let mut xi = v4_from(lanes, [&h[0].xi, &h[1].xi, &h[2].xi, &h[3].xi]);
    let (f_n, ft, _, _) = law.normal_and_tangential4(c, &mut xi);
    let zero = lanes.zero3();
    for (hl, x) in h.iter_mut().zip(v4_to(&select4(touch, &xi, &zero))) {
        hl.xi = x;
    }
    ContactForce4 {
        normal: F4::select(touch, f_n, lanes.zero()),
        tangential: select4(touch, &ft, &zero),
        torque: zero,
    }
}

/// [`HertzMindlin`]'s `interact4`: the normal and tangential parts on four lanes, the rolling
/// torque (when configured) lane by lane with the scalar code.
#[inline(always)]
pub(super) fn rolling4(law: &HertzMindlin, c: &Contact4, h: &mut [HertzMindlinHistory; 4]) -> ContactForce4 {
    let lanes = c.lanes();
    let touch = !c.delta.cmp_le(lanes.zero());
    let mut xi = v4_from(lanes, [&h[0].xi, &h[1].xi, &h[2].xi, &h[3].xi]);
    let (f_n, ft, f_el, sn) = law.normal_and_tangential4(c, &mut xi);
    let zero = lanes.zero3();
    for (hl, x) in h.iter_mut().zip(v4_to(&select4(touch, &xi, &zero))) {
        hl.xi = x;
    }
    let mut torque = zero;
    let rolls = !matches!(law.rolling, RollingConfig::None);
    let (tb, work) = (touch.bits(), (touch & c.active).bits());
    if rolls || tb != 15 {
        let (f_el, sn) = (f_el.to_array(), sn.to_array());
        let mut t = [[0.0; 3]; 4];
        let cs = c.to_lanes();
        for (l, (hl, cl)) in h.iter_mut().zip(cs.iter()).enumerate() {
            if tb >> l & 1 == 0 {
                hl.m_roll = [0.0; 3];
            } else if rolls && work >> l & 1 != 0 {
                t[l] = rolling_torque_hist(&law.rolling, cl, f_el[l], sn[l], &mut hl.m_roll).into();
            }
        }
        if rolls {
            torque = v4_from(lanes, t.each_ref());
        }
    }
    ContactForce4 {
        normal: F4::select(touch, f_n, lanes.zero()),
        tangential: select4(touch, &ft, &zero),
        torque,
    }
}
