//! Synthetic snapshots for the tests.
#![allow(dead_code)]

use dem_analysis::{PairRecord, ParticleRecord, Snapshot, WallRecord};
use dem_core::{Domain, Vec3};

/// A small deterministic generator (64-bit LCG, top bits), uniform in [0, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    pub fn vec(&mut self, s: f64) -> Vec3 {
        Vec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
}

/// `n` random particles (radius 0.5 mm) in a 10 mm × 10 mm × 10 mm box periodic in x and y, with
/// random velocities, random pair "contacts" between nearby particles (some across the
/// periodic faces) and random wall contacts with the floor z = 0 (contact point below the
/// centre). Forces are random: only the bookkeeping is tested.
pub fn random_snapshot(n: usize, seed: u64) -> Snapshot {
    let mut g = Lcg(seed);
    let domain = Domain::new(Vec3::zeros(), Vec3::new(0.01, 0.01, 0.01), [true, true, false]);
    let mut particles = Vec::new();
    for k in 0..n {
        let pos = Vec3::new(g.range(0.0, 0.01), g.range(0.0, 0.01), g.range(0.0005, 0.0095));
        particles.push(ParticleRecord {
            id: 100 + k as u64,
            pos,
            vel: g.vec(0.1),
            radius: 0.0005,
            mass: g.range(1e-6, 2e-6),
        });
    }
    let mut pairs = Vec::new();
    for k in 0..n {
        // partner: a random particle, placed near k through a random branch and a periodic shift
        let j = (k + 1 + (g.next() * (n - 1) as f64) as usize) % n;
        let b = g.vec(0.0006);
        let mut xj = particles[k].pos - b;
        xj.x = xj.x.rem_euclid(0.01);
        xj.y = xj.y.rem_euclid(0.01);
        particles[j].pos.x = xj.x;
        particles[j].pos.y = xj.y;
        particles[j].pos.z = xj.z.clamp(0.0005, 0.0095);
        let xj = particles[j].pos;
        pairs.push(PairRecord {
            i: particles[k].id,
            j: particles[j].id,
            xi: particles[k].pos,
            xj,
            force: g.vec(1e-3),
        });
    }
    let mut walls = Vec::new();
    for (k, p) in particles.iter().enumerate() {
        if k % 5 == 0 {
            walls.push(WallRecord {
                wall: 0,
                id: p.id,
                x: p.pos,
                point: Vec3::new(p.pos.x, p.pos.y, 0.0),
                force: Vec3::new(g.range(-1e-4, 1e-4), g.range(-1e-4, 1e-4), g.range(0.0, 1e-3)),
            });
        }
    }
    Snapshot {
        time: 0.5,
        domain,
        particles,
        pairs,
        walls,
    }
}

/// Frobenius norm of a 3×3 matrix.
pub fn fro(m: &nalgebra::Matrix3<f64>) -> f64 {
    m.norm()
}
