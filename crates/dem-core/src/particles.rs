//! Structure-of-arrays particle state.

use crate::Vec3;
use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

/// Owner value of a particle that belongs to no clump (a free sphere), in [`Particles::clump`].
pub const NO_CLUMP: u32 = u32::MAX;

/// Spheres as structure-of-arrays. Index `k` of every array is the same particle; indices change
/// when particles are re-sorted for locality at neighbour rebuilds, `id` never does.
///
/// Units: position m, velocity m/s, angular velocity rad/s, force N, torque N·m, radius m,
/// mass kg, `inv_inertia` 1/(kg·m²).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Particles {
    /// Particles `0..n_local` are owned; later ones are reserved for ghosts (periodic images or
    /// neighbouring domains). Today every particle is local.
    pub n_local: usize,
    /// Centre positions (m).
    pub pos: Vec<Vec3>,
    /// Velocities (m/s).
    pub vel: Vec<Vec3>,
    /// Angular velocities (rad/s).
    pub omega: Vec<Vec3>,
    /// Total force of the last force pass (N).
    pub force: Vec<Vec3>,
    /// Total torque of the last force pass (N·m).
    pub torque: Vec<Vec3>,
    /// Orientations (body to world).
    pub orientation: Vec<UnitQuaternion<f64>>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// 1/mass (1/kg); 0 fixes the particle in translation.
    pub inv_mass: Vec<f64>,
    /// 1/moment of inertia about any axis (solid sphere: 1/(0.4 m r²)); 0 fixes rotation.
    pub inv_inertia: Vec<f64>,
    /// Material index into the simulation's material table.
    pub material: Vec<u16>,
    /// Stable identifier, unique, never changed by sorting.
    pub id: Vec<u64>,
    /// Coordination number of the last force pass (contacts with positive overlap, walls excluded).
    pub coordination: Vec<u32>,
    /// Owning clump of each particle: the clump's index in
    /// [`Simulation::clumps`](crate::Simulation::clumps), or [`NO_CLUMP`] for a free sphere.
    /// A clump member is never integrated as a sphere: it carries the clump mass `M` (kg) in
    /// `mass` (for the effective mass of contact damping, clumps.md §4.2), zero `inv_mass` and
    /// `inv_inertia`, and its position, velocity, angular velocity and orientation are set from
    /// the clump's rigid-body state after every drift. Empty in data written before clumps
    /// existed (read as "no clumps").
    #[serde(default)]
    pub clump: Vec<u32>,
    /// Index of each clump member in its template's member list (0 for free spheres).
    #[serde(default)]
    pub member: Vec<u16>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends a solid sphere of radius `r` (m) and density `rho` (kg/m³) at rest.
    pub fn push_sphere(&mut self, id: u64, pos: Vec3, r: f64, rho: f64, material: u16) {
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        self.push(id, pos, Vec3::zeros(), Vec3::zeros(), r, m, 0.4 * m * r * r, material);
    }

    /// Appends a particle with given mass (kg) and moment of inertia (kg·m²).
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, id: u64, pos: Vec3, vel: Vec3, omega: Vec3, r: f64, mass: f64, inertia: f64, material: u16) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(omega);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.orientation.push(UnitQuaternion::identity());
        self.radius.push(r);
        self.mass.push(mass);
        self.inv_mass.push(if mass.is_finite() { 1.0 / mass } else { 0.0 });
        self.inv_inertia.push(if inertia.is_finite() { 1.0 / inertia } else { 0.0 });
        self.material.push(material);
        self.id.push(id);
        self.coordination.push(0);
        if self.clump.len() + 1 == self.pos.len() {
            self.clump.push(NO_CLUMP);
            self.member.push(0);
        }
        self.n_local = self.pos.len();
    }

    /// Reorders every array so that new index `k` holds old particle `perm[k]`.
    pub fn permute(&mut self, perm: &[u32]) {
        let n = self.pos.len();
        fn apply<T: Clone>(v: &mut Vec<T>, perm: &[u32]) {
            let out: Vec<T> = perm.iter().map(|&k| v[k as usize].clone()).collect();
            *v = out;
        }
        apply(&mut self.pos, perm);
        apply(&mut self.vel, perm);
        apply(&mut self.omega, perm);
        apply(&mut self.force, perm);
        apply(&mut self.torque, perm);
        apply(&mut self.orientation, perm);
        apply(&mut self.radius, perm);
        apply(&mut self.mass, perm);
        apply(&mut self.inv_mass, perm);
        apply(&mut self.inv_inertia, perm);
        apply(&mut self.material, perm);
        apply(&mut self.id, perm);
        apply(&mut self.coordination, perm);
        // owner arrays travel with the particles (absent in data written before clumps)
        if self.clump.len() == n && self.member.len() == n {
            apply(&mut self.clump, perm);
            apply(&mut self.member, perm);
        }
    }

    /// True when particle `k` is a clump member (see [`clump`](Self::clump)).
    pub fn is_member(&self, k: usize) -> bool {
        self.clump.get(k).is_some_and(|&c| c != NO_CLUMP)
    }

    /// Index of each id: `map[id] = index` is not stored; this returns a sorted (id, index) list.
    pub fn index_by_id(&self) -> Vec<(u64, u32)> {
        let mut v: Vec<(u64, u32)> = self.id.iter().enumerate().map(|(k, &id)| (id, k as u32)).collect();
        v.sort_unstable();
        v
    }

    /// Current index of the particle with stable id `id`, if present (O(n)).
    pub fn find(&self, id: u64) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    /// Total translational plus rotational kinetic energy (J) of the spheres as stored. Clump
    /// members are not counted (they carry the clump mass; use
    /// [`Simulation::kinetic_energy`](crate::Simulation::kinetic_energy), which counts each
    /// clump once).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for k in 0..self.len() {
            if self.is_member(k) {
                continue;
            }
            e += 0.5 * self.mass[k] * self.vel[k].norm_squared();
            if self.inv_inertia[k] > 0.0 {
                e += 0.5 * self.omega[k].norm_squared() / self.inv_inertia[k];
            }
        }
        e
    }
}
