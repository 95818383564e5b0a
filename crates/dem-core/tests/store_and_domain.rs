//! Property tests of the core's bookkeeping: contact history carried by key through any
//! rebuild order, periodic wrapping and the minimum image.
#![allow(clippy::unwrap_used)]

use dem_core::store::{ContactStore, Key};
use dem_core::{Domain, Vec3};
use proptest::prelude::*;
use std::collections::BTreeMap;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// After any sequence of rekeys, every key that stayed listed carries exactly the history
    /// it was last given, and every new key starts from zero.
    #[test]
    fn rekey_carries_history_by_key(
        lists in prop::collection::vec(prop::collection::btree_set((0u64..40, 0u64..40), 0..60), 1..6),
        stride in 0usize..5,
        shuffle in any::<u64>(),
    ) {
        let mut st = ContactStore::new(stride);
        let mut want: BTreeMap<Key, Vec<f64>> = BTreeMap::new();
        for (round, set) in lists.iter().enumerate() {
            let mut keys: Vec<Key> = set.iter().copied().collect();
            // any order: rotate by a random amount
            if !keys.is_empty() {
                let r = (shuffle as usize + round) % keys.len();
                keys.rotate_left(r);
            }
            st.rekey(keys.clone());
            prop_assert_eq!(st.len(), keys.len());
            prop_assert_eq!(st.hist.len(), keys.len() * stride);
            for (k, key) in keys.iter().enumerate() {
                let h = &st.hist[k * stride..(k + 1) * stride];
                match want.get(key) {
                    Some(w) => prop_assert_eq!(h, &w[..]),
                    None => prop_assert!(h.iter().all(|&x| x == 0.0)),
                }
            }
            // write a new history for every listed key; forget the unlisted ones
            want.retain(|k, _| set.contains(k));
            for (k, key) in keys.iter().enumerate() {
                let v: Vec<f64> = (0..stride).map(|c| (round * 1000 + k * 10 + c) as f64 + 0.5).collect();
                st.hist[k * stride..(k + 1) * stride].copy_from_slice(&v);
                want.insert(*key, v);
            }
        }
    }

    /// Wrapping puts every finite coordinate of a periodic axis into [lo, hi) and moves it by
    /// a whole number of periods; the minimum image of any separation is at most half a box.
    #[test]
    fn wrap_and_min_image(
        x in prop::array::uniform3(prop_oneof![-1e3f64..1e3, -1e30f64..1e30, -0.1f64..0.2]),
        d in prop::array::uniform3(-5.0f64..5.0),
        periodic in prop::array::uniform3(any::<bool>()),
    ) {
        let dom = Domain::new(Vec3::new(-0.01, 0.0, 0.02), Vec3::new(0.03, 0.05, 0.1), periodic);
        let len = dom.lengths();
        let mut y = Vec3::from(x);
        dom.wrap(&mut y);
        for a in 0..3 {
            if periodic[a] {
                prop_assert!(y[a] >= dom.lo[a] && y[a] < dom.hi[a], "axis {a}: {} -> {}", x[a], y[a]);
                let periods = (x[a] - y[a]) / len[a];
                if x[a].abs() < 1e6 {
                    prop_assert!((periods - periods.round()).abs() < 1e-6, "axis {a}: not a whole number of periods ({periods})");
                }
            } else {
                prop_assert_eq!(y[a], x[a]);
            }
        }
        let inv = len.map(|l| 1.0 / l);
        let m = dom.min_image(Vec3::from(d), &len, &inv);
        for a in 0..3 {
            if periodic[a] {
                prop_assert!(m[a].abs() <= 0.5 * len[a] * (1.0 + 1e-12));
                let k = (d[a] - m[a]) / len[a];
                prop_assert!((k - k.round()).abs() < 1e-9);
            } else {
                prop_assert_eq!(m[a], d[a]);
            }
        }
    }
}
