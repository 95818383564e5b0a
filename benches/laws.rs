//! Criterion benchmark of the per-contact cost of each contact law: `PairLaw::interact` over a
//! fixed array of 4096 pre-built contacts with varied overlaps, velocities and (for the plastic
//! laws) histories mixing virgin loading, unloading and adhesive contacts. Throughput is reported
//! per contact; a summary of ns/contact and the EEPA / Hertz-Mindlin ratio is printed at the end.

use criterion::{black_box, BenchmarkId, Criterion, Throughput};
use dem::contact::damping::beta;
use dem::contact::{DmtConfig, EepaConfig, HertzMindlinConfig, JkrConfig, LinearSpringDashpot, LudingConfig, RollingConfig};
use dem::core::law::PairLaw;
use dem::core::{Contact, Material, Vec3};
use std::time::Instant;

const N: usize = 4096;

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Contacts of 1 mm spheres (5 % walls) with overlaps 0.5-10 µm, and the overlap each was
/// pre-loaded to (1×, 1.2× or 2× the current one: virgin, unloading, adhesive).
fn contacts() -> Vec<(Contact, f64)> {
    let mut g = Lcg(42);
    (0..N)
        .map(|k| {
            let wall = k % 20 == 0;
            let ri = 1e-3 * (0.8 + 0.4 * g.next());
            let rj = if wall { f64::INFINITY } else { 1e-3 * (0.8 + 0.4 * g.next()) };
            let (mi, mj) = (
                2500.0 * 4.19 * ri.powi(3),
                if wall { f64::INFINITY } else { 2500.0 * 4.19 * rj.powi(3) },
            );
            let n = Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5).normalize();
            let vrel = Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5) * 0.1;
            let vn = vrel.dot(&n);
            let delta = 0.5e-6 + 9.5e-6 * g.next();
            let pre = [1.0, 1.2, 2.0][k % 3];
            let c = Contact {
                delta,
                n,
                ri,
                rj,
                mi,
                mj,
                rstar: if wall { ri } else { ri * rj / (ri + rj) },
                mstar: if wall { mi } else { mi * mj / (mi + mj) },
                vn,
                vt: vrel - n * vn,
                omega_rel: Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5),
                dt: 1e-7,
                wall,
            };
            (c, pre)
        })
        .collect()
}

/// Histories after loading each contact to its pre-load overlap and unloading to the current one.
fn prepared<L: PairLaw>(law: &L, cs: &[(Contact, f64)]) -> Vec<L::History> {
    cs.iter()
        .map(|(c, pre)| {
            let mut h = L::History::default();
            for k in 1..=8 {
                let mut cc = *c;
                cc.delta = c.delta * pre * k as f64 / 8.0;
                law.interact(&cc, &mut h);
            }
            law.interact(c, &mut h);
            h
        })
        .collect()
}

#[inline(never)]
fn pass<L: PairLaw>(law: &L, cs: &[Contact], hs: &mut [L::History]) {
    for (c, h) in cs.iter().zip(hs.iter_mut()) {
        black_box(law.interact(black_box(c), h));
    }
}

fn bench_law<L: PairLaw>(cr: &mut Criterion, name: &str, law: &L, cs: &[(Contact, f64)], summary: &mut Vec<(String, f64)>) {
    let plain: Vec<Contact> = cs.iter().map(|(c, _)| *c).collect();
    let mut hs = prepared(law, cs);
    {
        let mut g = cr.benchmark_group("laws");
        g.throughput(Throughput::Elements(N as u64));
        g.bench_function(BenchmarkId::new("interact", name), |b| b.iter(|| pass(law, &plain, &mut hs)));
        g.finish();
    }
    // an explicit ns/contact figure: best of 30 timed passes of 20 sweeps
    let mut best = f64::INFINITY;
    for _ in 0..30 {
        let t = Instant::now();
        for _ in 0..20 {
            pass(law, &plain, &mut hs);
        }
        best = best.min(t.elapsed().as_secs_f64() / (20 * N) as f64);
    }
    summary.push((name.to_string(), best * 1e9));
}

fn main() {
    dem::link();
    let mut cr = Criterion::default().configure_from_args();
    let cs = contacts();
    let mat = Material::new("powder", 2500.0, 5e7, 0.25);
    let rolling = RollingConfig::Epsd { mu_r: 0.1, eta_r: 0.3 };
    let mut summary = Vec::new();

    let hm = HertzMindlinConfig {
        restitution: 0.5,
        friction: 0.5,
        rolling,
        tangential_history: Default::default(),
    }
    .law(&mat, &mat)
    .unwrap_or_else(|e| panic!("{e}"));
    bench_law(&mut cr, "hertz_mindlin", &hm, &cs, &mut summary);
    let lin = LinearSpringDashpot {
        kn: 1e4,
        kt: 1e4 * 2.0 / 7.0,
        beta: beta(0.5),
        friction: 0.5,
        rolling,
    };
    bench_law(&mut cr, "linear", &lin, &cs, &mut summary);
    let eepa = EepaConfig {
        plasticity_ratio: Some(0.5),
        surface_energy: Some(5.0),
        pull_off_force: 1e-4,
        restitution: 0.5,
        friction: 0.5,
        rolling,
        ..Default::default()
    }
    .law(&mat, &mat)
    .unwrap_or_else(|e| panic!("{e}"));
    bench_law(&mut cr, "eepa", &eepa, &cs, &mut summary);
    let luding = LudingConfig {
        k1: 1e4,
        k2_max: 5e4,
        kc: 1e4,
        phi_f: 0.05,
        pull_off_force: 0.0,
        adhesive_update: Default::default(),
        restitution: 0.5,
        friction: 0.5,
        kt_ratio: 2.0 / 7.0,
        rolling,
    }
    .law()
    .unwrap_or_else(|e| panic!("{e}"));
    bench_law(&mut cr, "luding", &luding, &cs, &mut summary);
    let jkr = JkrConfig {
        work_of_adhesion: 0.05,
        restitution: 0.5,
        friction: 0.5,
        rolling,
        range_radius: 1e-3,
        tangential_history: Default::default(),
    }
    .law(&mat, &mat)
    .unwrap_or_else(|e| panic!("{e}"));
    bench_law(&mut cr, "jkr", &jkr, &cs, &mut summary);
    let dmt = DmtConfig {
        work_of_adhesion: 0.05,
        restitution: 0.5,
        friction: 0.5,
        rolling,
        tangential_history: Default::default(),
    }
    .law(&mat, &mat)
    .unwrap_or_else(|e| panic!("{e}"));
    bench_law(&mut cr, "dmt", &dmt, &cs, &mut summary);

    cr.final_summary();
    let hm_ns = summary.iter().find(|(n, _)| n == "hertz_mindlin").map(|x| x.1).unwrap_or(f64::NAN);
    println!("\nper-contact cost of PairLaw::interact ({N} contacts, EPSD rolling, μ = 0.5):");
    for (name, ns) in &summary {
        println!("  {name:<14} {ns:7.2} ns/contact   {:5.2} × hertz_mindlin", ns / hm_ns);
    }
}
