//! Reading and setting a world's state between steps: time, parameters, counters, the body,
//! sphere and wall arrays, one body's state, forces, energies and contact counts; and the test
//! support switches.

use nalgebra::UnitQuaternion;

use super::{Counters, World, WorldParams};
use crate::dem::Vec3;
use crate::dem::body::{Bodies, BodyId, Motion, SphereKin, Spheres};
use crate::dem::bond::Bonds;
use crate::dem::error::{DemResult, Lazy, require_finite_vec};
use crate::dem::forces::SphereSum;
use crate::dem::integrate::rotational_energy;
use crate::dem::material::MaterialTable;
use crate::dem::parallel::fixed_chunk_sum;
use crate::dem::timestep::StepEstimate;
use crate::dem::wall::Wall;

impl World {
    /// Threads used.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }

    /// The bonds.
    pub fn bonds(&self) -> &Bonds {
        &self.bonds
    }

    /// Sum of the bond forces on a body in the last force pass, N.
    pub fn bond_force(&self, id: BodyId) -> Vec3 {
        self.bond_force
            .get(self.index(id))
            .copied()
            .unwrap_or_else(Vec3::zeros)
    }

    /// The force the body's contacts (with spheres and walls) exert on it in the last force
    /// pass, N: its total force less gravity, its applied force and its bonds.
    pub fn contact_force(&self, id: BodyId) -> Vec3 {
        let b = self.index(id);
        let mut f = self.bodies.force[b] - self.bodies.applied_force[b] - self.bond_force(id);
        if self.bodies.motion[b] == Motion::Free {
            f -= self.params.gravity_mps2 * self.bodies.mass[b];
        }
        f
    }

    /// The fixed time step, s (after [`World::prepare`]).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The time-step estimate of the current model (after [`World::prepare`]).
    pub fn step_estimate(&self) -> Option<&StepEstimate> {
        self.estimate.as_ref()
    }

    /// Verlet skin, m (after [`World::prepare`]).
    pub fn skin_m(&self) -> f64 {
        self.skin_m
    }

    /// Physical time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Replaces the parameters (gravity, time step, sleeping, ...); takes effect at the next
    /// step.
    pub fn set_params(&mut self, params: WorldParams) -> DemResult<()> {
        params.validate()?;
        self.params = params;
        self.structure_dirty = true;
        // Without sleeping nothing would ever wake a sleeping body: wake them all.
        if !self.params.sleep.enabled && self.bodies.asleep.iter().any(|a| *a) {
            let all: Vec<u32> = (0..self.bodies.len() as u32).collect();
            self.set_asleep_indices(&all, false);
        }
        Ok(())
    }

    /// The parameters.
    pub fn params(&self) -> &WorldParams {
        &self.params
    }

    /// Stage timers.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Zeroes the stage timers.
    pub fn reset_counters(&mut self) {
        self.counters = Counters::default();
    }

    /// Number of bodies.
    pub fn body_count(&self) -> usize {
        self.bodies.len()
    }

    /// Number of spheres.
    pub fn sphere_count(&self) -> usize {
        self.spheres.len()
    }

    /// Body arrays (index order, see [`World::index`]).
    pub fn bodies(&self) -> &Bodies {
        &self.bodies
    }

    /// Sphere arrays.
    pub fn spheres(&self) -> &Spheres {
        &self.spheres
    }

    /// Walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Mutable wall (to move or re-shape it; the neighbour lists are rebuilt next step).
    pub fn wall_mut(&mut self, w: usize) -> &mut Wall {
        self.needs_rebuild = true;
        &mut self.walls[w]
    }

    /// Sets a wall's prescribed velocity (a servo-controlled platen), m/s.
    pub fn set_wall_velocity(&mut self, w: usize, v: Vec3) -> DemResult<()> {
        require_finite_vec(Lazy(|| format!("wall[{w}].velocity_mps")), &v)?;
        self.walls[w].velocity_mps = v;
        Ok(())
    }

    /// Force the grains exerted on wall `w` in the last force pass, N.
    pub fn wall_force(&self, w: usize) -> Vec3 {
        self.wall_force[w]
    }

    /// Current array index of a body.
    pub fn index(&self, id: BodyId) -> usize {
        self.index_of[id.0 as usize] as usize
    }

    /// Centre of mass, m.
    pub fn position(&self, id: BodyId) -> Vec3 {
        self.bodies.com[self.index(id)]
    }

    /// Velocity, m/s.
    pub fn velocity(&self, id: BodyId) -> Vec3 {
        self.bodies.vel[self.index(id)]
    }

    /// Angular velocity, world frame, rad/s.
    pub fn angular_velocity(&self, id: BodyId) -> Vec3 {
        self.bodies.omega[self.index(id)]
    }

    /// Angular momentum about the centre of mass, kg·m²/s.
    pub fn angular_momentum(&self, id: BodyId) -> Vec3 {
        self.bodies.ang_mom[self.index(id)]
    }

    /// Orientation (body principal frame → world).
    pub fn orientation(&self, id: BodyId) -> UnitQuaternion<f64> {
        self.bodies.orient[self.index(id)]
    }

    /// Total force of the last force pass, N (contact reaction for a prescribed body).
    pub fn force(&self, id: BodyId) -> Vec3 {
        self.bodies.force[self.index(id)]
    }

    /// Mass, kg.
    pub fn mass(&self, id: BodyId) -> f64 {
        self.bodies.mass[self.index(id)]
    }

    /// Sets a body's velocity (the prescribed velocity for a prescribed body).
    pub fn set_velocity(&mut self, id: BodyId, v: Vec3) -> DemResult<()> {
        require_finite_vec("velocity_mps", &v)?;
        let b = self.index(id);
        self.bodies.vel[b] = v;
        self.kin_stale = true;
        Ok(())
    }

    /// Sets a body's angular velocity, world frame.
    pub fn set_angular_velocity(&mut self, id: BodyId, w: Vec3) -> DemResult<()> {
        require_finite_vec("angular_velocity_radps", &w)?;
        let b = self.index(id);
        self.bodies.omega[b] = w;
        if self.bodies.motion[b] == Motion::Free {
            let q = self.bodies.orient[b];
            self.bodies.ang_mom[b] = q.transform_vector(
                &q.inverse_transform_vector(&w)
                    .component_mul(&self.bodies.inertia[b]),
            );
        }
        self.kin_stale = true;
        Ok(())
    }

    /// Sets a constant force applied to a body, N.
    pub fn set_applied_force(&mut self, id: BodyId, f: Vec3) -> DemResult<()> {
        require_finite_vec("applied_force_n", &f)?;
        let b = self.index(id);
        let change = f - self.bodies.applied_force[b];
        self.bodies.applied_force[b] = f;
        self.bodies.force[b] += change;
        Ok(())
    }

    /// Sets the clock, s: a scenario that starts a new experiment on a prepared state (a bed
    /// the plume has blown, handed to the touchdown) starts it at the time the unprepared
    /// state would have, so that the two runs' clocks agree to the bit.
    pub fn set_time_s(&mut self, time_s: f64) -> DemResult<()> {
        crate::dem::error::require_finite("time_s", time_s)?;
        self.time_s = time_s;
        Ok(())
    }

    /// Takes a free body out of the simulation: it is put to sleep at rest and moved, with its
    /// spheres, by `to_m - position` (a parking place far from everything else, so that it
    /// touches nothing and nothing strikes it). Used when a grain leaves the domain and is
    /// followed by something else (the plume's tracers); its mass stays in the world's arrays.
    pub fn retire(&mut self, id: BodyId, to_m: Vec3) -> DemResult<()> {
        require_finite_vec("to_m", &to_m)?;
        let b = self.index(id);
        if self.bodies.motion[b] != Motion::Free {
            return Err(crate::dem::DemError::InvalidParameter {
                name: format!("body[{}].motion", id.0),
                value: f64::NAN,
                requirement: "only a free body can be retired".into(),
            });
        }
        // A sphere body's state lives in its kinematics record during a run: sync first.
        if self.bodies.single[b] {
            self.bodies.com[b] = self.spheres.kin[self.bodies.sphere_start[b] as usize].pos;
        }
        self.set_asleep_indices(&[b as u32], true);
        let shift = to_m - self.bodies.com[b];
        self.bodies.com[b] = to_m;
        for s in self.bodies.spheres(b) {
            self.spheres.kin[s].pos += shift;
        }
        self.set_applied_force(id, Vec3::zeros())?;
        self.needs_rebuild = true;
        self.kin_stale = true;
        Ok(())
    }

    /// Translational and rotational kinetic energy of the free bodies, J.
    pub fn kinetic_energy(&self) -> (f64, f64) {
        let bd = &self.bodies;
        let e = fixed_chunk_sum(bd.len(), Vec3::zeros(), |b| {
            if bd.motion[b] != Motion::Free {
                return Vec3::zeros();
            }
            let t = 0.5 * bd.mass[b] * bd.vel[b].norm_squared();
            let r = if bd.single[b] {
                0.5 * bd.ang_mom[b].norm_squared() * bd.inv_inertia[b].x
            } else {
                rotational_energy(&bd.orient[b], &bd.ang_mom[b], &bd.inv_inertia[b])
            };
            Vec3::new(t, r, 0.0)
        });
        (e.x, e.y)
    }

    /// Gravitational potential energy of the free bodies, `−Σ m·g·x`, J.
    pub fn potential_energy(&self) -> f64 {
        let bd = &self.bodies;
        let g = self.params.gravity_mps2;
        fixed_chunk_sum(bd.len(), 0.0, |b| {
            if bd.motion[b] == Motion::Free {
                -bd.mass[b] * g.dot(&bd.com[b])
            } else {
                0.0
            }
        })
    }

    /// Has every force pass from now on count each sphere's touching contacts (spheres and
    /// walls), read with [`World::sphere_contact_counts`]. Off by default: it costs an atomic
    /// add per contact.
    pub fn set_count_contacts(&mut self, on: bool) {
        self.count_contacts = on;
    }

    /// Touching contacts of each sphere in the last force pass (when counting is on).
    pub fn sphere_contact_counts(&self) -> Vec<u32> {
        self.contact_count
            .iter()
            .map(|c| c.load(std::sync::atomic::Ordering::Relaxed))
            .collect()
    }

    /// Sphere pairs overlapping now.
    pub fn touching_pairs(&self) -> usize {
        let l = &self.lists;
        let kin = &self.spheres.kin;
        (0..l.start.len().saturating_sub(1))
            .map(|i| {
                (l.start[i] as usize..l.start[i + 1] as usize)
                    .filter(|&k| {
                        let j = l.pairs.partner[k] as usize;
                        let r = kin[i].radius + kin[j].radius;
                        (kin[i].pos - kin[j].pos).norm_squared() < r * r
                    })
                    .count()
            })
            .sum()
    }

    /// Sphere–wall pairs touching now.
    pub fn touching_wall_pairs(&self) -> usize {
        self.lists
            .wall_slots
            .iter()
            .filter(|p| p.force != Vec3::zeros())
            .count()
    }

    /// Pairs in the neighbour list (touching or within the skin).
    pub fn listed_pairs(&self) -> usize {
        self.lists.pair_count()
    }

    /// Bytes of heap the world holds in its arrays and lists (not counting the thread pool).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let nb = self.bodies.len();
        let ns = self.spheres.len();
        nb * (11 * size_of::<Vec3>() + 3 * size_of::<f64>() + size_of::<UnitQuaternion<f64>>() + 16)
            // per sphere: kinematics, force and torque sums, body-frame offset and more
            + ns * (size_of::<SphereKin>() + size_of::<SphereSum>() + size_of::<Vec3>() + 8)
            + self.lists.heap_bytes()
    }
}

impl World {
    /// Test support: checks every free sphere's rebuild trigger in every drift instead of
    /// ruling most out by the travel bound (the results must be the same bit for bit).
    #[doc(hidden)]
    pub fn debug_exact_rebuild_trigger(&mut self, on: bool) {
        self.exact_trigger = on;
    }

    /// Test support: forgets every contact's tangential history.
    #[doc(hidden)]
    pub fn debug_forget_contact_history(&mut self) {
        let n = self.spheres.len();
        self.lists.install_history(n, &self.levels, &[], &[]);
        self.needs_rebuild = true;
    }
}
