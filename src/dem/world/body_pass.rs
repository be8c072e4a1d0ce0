//! The pass over the awake bodies, block by block beside the force pass's blocks: it gathers
//! each body's contact, bond, gravity and applied forces (the cross-block shares first), kicks,
//! drifts and turns the body, places its spheres and measures how far they have moved towards
//! the neighbour-rebuild trigger. The per-body arithmetic is that of [`crate::dem::integrate`];
//! a run of free one-sphere bodies takes its tight loop.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::UnitQuaternion;

use super::World;
use crate::dem::Vec3;
use crate::dem::body::Motion;
use crate::dem::error::{DemError, DemResult};
use crate::dem::integrate::{
    FreeSphereRun, TriggerBound, angular_speed_squared, angular_velocity, free_rotation_lanes,
    free_sphere_load, half_kick, kick_drift_free_spheres, nonfinite, past_trigger,
    prescribed_rotation,
};
use crate::dem::parallel::{MIN_TASK_LEN, SharedMut, Team};

/// Free clumps turned side by side in one call of [`free_rotation_lanes`].
const TURN_LANES: usize = 4;

/// Which parts of a step a body pass does. A step is "open" (half kick, drift, rotate,
/// sphere kinematics), forces, then "close" (gather, half kick); inside a run the close of one
/// step and the open of the next share a pass over the bodies, with exactly the same arithmetic
/// as two passes.
#[derive(Clone, Copy, Debug)]
pub(super) struct BodyPass {
    gather: bool,
    final_kick: bool,
    drift: bool,
}

impl BodyPass {
    pub(super) const GATHER: BodyPass = BodyPass {
        gather: true,
        final_kick: false,
        drift: false,
    };
    pub(super) const OPEN: BodyPass = BodyPass {
        gather: false,
        final_kick: false,
        drift: true,
    };
    pub(super) const CLOSE: BodyPass = BodyPass {
        gather: true,
        final_kick: true,
        drift: false,
    };
    pub(super) const CLOSE_OPEN: BodyPass = BodyPass {
        gather: true,
        final_kick: true,
        drift: true,
    };
}

impl World {
    /// Sets the per-sphere kinematics from the body state (after bodies were added or a
    /// velocity was set).
    pub(super) fn refresh_kinematics(&mut self) {
        let bd = &self.bodies;
        let sp = &mut self.spheres;
        for s in 0..sp.kin.len() {
            let b = sp.body[s] as usize;
            let arm = bd.orient[b].transform_vector(&sp.offset[s]);
            let k = &mut sp.kin[s];
            k.pos = bd.com[b] + arm;
            k.vel = bd.vel[b] + bd.omega[b].cross(&arm);
            k.omega = bd.omega[b];
        }
    }

    /// One pass over the awake bodies doing the parts of a step given by `pass`; when it
    /// drifts, returns how far past the rebuild trigger the worst sphere is: the largest
    /// `|x − x_build| − clearance/2` (negative while no rebuild is due), m, or for runs of
    /// free spheres a bound on it when that bound lies at or below `skip_below` (which the
    /// caller's rebuild test cannot reach: the decision is the same, see [`TriggerBound`]).
    pub(super) fn body_pass(
        &mut self,
        pass: BodyPass,
        team: &Team,
        skip_below: f64,
    ) -> DemResult<f64> {
        let t = Instant::now();
        let dt = self.dt_s;
        let half_dt = 0.5 * dt;
        let g = self.params.gravity_mps2;
        let bad = AtomicBool::new(false);
        let bd = &mut self.bodies;
        let sp = &mut self.spheres;
        let (sums, cross) = self.sums.split();
        let sums = SharedMut::new(sums);
        let pos_at_build = &self.pos_at_build;
        let clearance = &self.lists.clearance;
        let have_build = pos_at_build.len() == sp.len() && clearance.len() == sp.len();
        let sleep = self.params.sleep;
        let rest_s = SharedMut::new(&mut bd.rest_s);
        let (awake, awake_block) = (&self.awake, &self.awake_block);
        let bounding = &bd.bounding_radius;
        let com = SharedMut::new(&mut bd.com);
        let vel = SharedMut::new(&mut bd.vel);
        let ang_mom = SharedMut::new(&mut bd.ang_mom);
        let omega = SharedMut::new(&mut bd.omega);
        let orient = SharedMut::new(&mut bd.orient);
        let force = SharedMut::new(&mut bd.force);
        let torque = SharedMut::new(&mut bd.torque);
        let kin = SharedMut::new(&mut sp.kin);
        let (mass, inv_mass, inv_inertia, single, motion, applied, sstart, offset) = (
            &bd.mass,
            &bd.inv_mass,
            &bd.inv_inertia,
            &bd.single,
            &bd.motion,
            &bd.applied_force,
            &bd.sphere_start,
            &sp.offset,
        );
        let inertia = &bd.inertia;
        let has_bonds = !self.bonds.is_empty();
        let (bond_f, bond_t) = (&self.bond_force, &self.bond_torque);
        // Sphere kinematics of body `b` from its state; returns how far past the rebuild
        // trigger the worst sphere so far is (`worst` before this body).
        let place_spheres = |b: usize, worst: f64| -> f64 {
            let range = sstart[b] as usize..sstart[b + 1] as usize;
            // SAFETY: body b and its sphere range are touched by task b only.
            unsafe {
                let (x, v, q) = (com.get(b), vel.get(b), orient.get(b));
                let w = *omega.get(b);
                let mut excess = worst;
                if single[b] {
                    let s = range.start;
                    let k = kin.get(s);
                    k.pos = *x;
                    k.vel = *v;
                    k.omega = w;
                    if have_build {
                        let d2 = (*x - pos_at_build[s]).norm_squared();
                        excess = past_trigger(excess, d2, 0.5 * clearance[s]);
                    }
                } else {
                    let rot = q.to_rotation_matrix();
                    for s in range {
                        let arm = rot * offset[s];
                        let k = kin.get(s);
                        k.pos = *x + arm;
                        k.vel = *v + w.cross(&arm);
                        k.omega = w;
                        if have_build {
                            let d2 = (k.pos - pos_at_build[s]).norm_squared();
                            excess = past_trigger(excess, d2, 0.5 * clearance[s]);
                        }
                    }
                }
                excess
            }
        };
        // A step of body `b`. In a drift a free clump's turn is left to the caller (None), so
        // that several turn side by side, see [`free_rotation_lanes`].
        let body_step = |b: usize, worst: f64, moved2: &mut f64| -> Option<f64> {
            let range = sstart[b] as usize..sstart[b + 1] as usize;
            let free = motion[b] == Motion::Free;
            // SAFETY: body b and its sphere range are touched by task b only.
            unsafe {
                if single[b] && free {
                    // A free sphere: its kinematics record is its state during a run (ω = L/I
                    // for isotropic inertia); the body arrays are written when the run closes.
                    let s = range.start;
                    let k = kin.get(s);
                    let (f, tq) = if pass.gather {
                        let bond = has_bonds.then(|| (&bond_f[b], &bond_t[b]));
                        free_sphere_load(Some(&applied[b]), g, mass[b], sums.get(s), bond)
                    } else {
                        (*force.get(b), *torque.get(b))
                    };
                    let rates = (inv_mass[b] * half_dt, inv_inertia[b].x * half_dt);
                    // Worked on in registers and stored once (a reload of a half-written
                    // record would wait for the stores).
                    let (mut v_s, mut w_s) = (k.vel, k.omega);
                    if pass.final_kick {
                        half_kick(&mut v_s, &mut w_s, (f, tq), rates);
                        if nonfinite(&v_s, &w_s) {
                            bad.store(true, Ordering::Relaxed);
                        }
                    }
                    if !pass.drift {
                        (k.vel, k.omega) = (v_s, w_s);
                        *force.get(b) = f;
                        *torque.get(b) = tq;
                        *com.get(b) = k.pos;
                        *vel.get(b) = v_s;
                        *omega.get(b) = w_s;
                        *ang_mom.get(b) = w_s * inertia[b].x;
                        return Some(worst.max(0.0));
                    }
                    half_kick(&mut v_s, &mut w_s, (f, tq), rates);
                    let p_s = k.pos + v_s * dt;
                    *moved2 = moved2.max((p_s - k.pos).norm_squared());
                    (k.pos, k.vel, k.omega) = (p_s, v_s, w_s);
                    return Some(if have_build {
                        past_trigger(
                            worst,
                            (p_s - pos_at_build[s]).norm_squared(),
                            0.5 * clearance[s],
                        )
                    } else {
                        worst
                    });
                }
                let x = com.get(b);
                let v = vel.get(b);
                let l = ang_mom.get(b);
                let q = orient.get(b);
                if pass.gather {
                    let mut f = applied[b];
                    if free {
                        f += g * mass[b];
                    }
                    let mut tq = Vec3::zeros();
                    if has_bonds {
                        f += bond_f[b];
                        tq += bond_t[b];
                    }
                    for s in range.clone() {
                        let sum = sums.get(s);
                        f += sum.force();
                        tq += sum.torque();
                        if !single[b] {
                            tq += (kin.get(s).pos - *x).cross(&sum.force());
                        }
                    }
                    *force.get(b) = f;
                    *torque.get(b) = tq;
                }
                if pass.final_kick && free {
                    *v += *force.get(b) * (inv_mass[b] * half_dt);
                    *l += *torque.get(b) * half_dt;
                    if !pass.drift {
                        *omega.get(b) = if single[b] {
                            *l * inv_inertia[b].x
                        } else {
                            angular_velocity(q, l, &inv_inertia[b])
                        };
                    }
                    if !(v.x + v.y + v.z + l.x + l.y + l.z).is_finite() {
                        bad.store(true, Ordering::Relaxed);
                    }
                    if sleep.enabled {
                        let w2 = angular_speed_squared(q, l, &inv_inertia[b]);
                        let slow = v.norm_squared() < sleep.sleep_speed_mps.powi(2)
                            && w2 * bounding[b].powi(2) < sleep.sleep_speed_mps.powi(2);
                        let r = rest_s.get(b);
                        *r = if slow { *r + dt } else { 0.0 };
                    }
                }
                if !pass.drift {
                    return Some(worst);
                }
                match motion[b] {
                    Motion::Free => {
                        *v += *force.get(b) * (inv_mass[b] * half_dt);
                        *x += *v * dt;
                        *l += *torque.get(b) * half_dt;
                        if !single[b] {
                            return None;
                        }
                        *omega.get(b) = *l * inv_inertia[b].x;
                    }
                    Motion::Prescribed => {
                        *x += *v * dt;
                        if !single[b] {
                            *q = prescribed_rotation(q, omega.get(b), dt);
                        }
                    }
                }
                Some(place_spheres(b, worst))
            }
        };
        // The close of a step and the open of the next, as inside a run: free spheres take
        // the tight loop of [`kick_drift_free_spheres`] (the load and kicks of `body_step`,
        // from the same helpers).
        let close_open = pass.gather && pass.final_kick && pass.drift;
        let plain = |b: usize| single[b] && motion[b] == Motion::Free;
        let read_applied = self.any_applied_force;
        let bound = (have_build && pass.drift && !self.exact_trigger).then_some(TriggerBound {
            travel_m: self.free_travel_m,
            half_skin_m: self.build_half_skin_m,
            skip_below,
        });
        // A block's largest excess (or its bound) and the largest squared move of its free
        // spheres.
        let block_task = |blk: usize| -> (f64, f64) {
            let bodies = &awake[awake_block[blk] as usize..awake_block[blk + 1] as usize];
            if bodies.is_empty() {
                return (f64::NEG_INFINITY, 0.0);
            }
            if pass.gather {
                let r = cross.spheres(blk);
                // SAFETY: block blk alone touches the sums of its spheres.
                unsafe { cross.apply(blk, sums.slice(r)) };
            }
            // Free clumps turn TURN_LANES at a time (a drift leaves their turn to this loop).
            let turn = |group: &[u32], worst: f64| -> f64 {
                let mut qs = [UnitQuaternion::identity(); TURN_LANES];
                let mut ls = [Vec3::zeros(); TURN_LANES];
                let mut invs = [Vec3::repeat(1.0); TURN_LANES];
                // SAFETY: these bodies belong to this block, which only this task touches.
                unsafe {
                    for (k, &b) in group.iter().enumerate() {
                        let b = b as usize;
                        (qs[k], ls[k], invs[k]) = (*orient.get(b), *ang_mom.get(b), inv_inertia[b]);
                    }
                    free_rotation_lanes(&mut qs, &ls, &invs, dt);
                    for (k, &b) in group.iter().enumerate() {
                        let b = b as usize;
                        *orient.get(b) = qs[k];
                        *omega.get(b) = angular_velocity(&qs[k], &ls[k], &inv_inertia[b]);
                    }
                }
                group
                    .iter()
                    .fold(worst, |w, &b| place_spheres(b as usize, w))
            };
            let mut worst = f64::NEG_INFINITY;
            let mut moved2: f64 = 0.0;
            let mut turning = [0u32; TURN_LANES];
            let mut n = 0;
            let mut at = 0;
            while at < bodies.len() {
                let b = bodies[at] as usize;
                if close_open && plain(b) {
                    // A run of consecutive free spheres (the bulk of a bed): one tight loop.
                    let mut len = 1;
                    while bodies
                        .get(at + len)
                        .is_some_and(|&c| c as usize == b + len && plain(c as usize))
                    {
                        len += 1;
                    }
                    let (bs, ss) = (b..b + len, sstart[b] as usize..sstart[b] as usize + len);
                    // SAFETY: these bodies and their spheres belong to this block, which only
                    // this task touches.
                    let run = unsafe {
                        FreeSphereRun {
                            kin: kin.slice(ss.clone()),
                            sums: &*sums.slice(ss.clone()),
                            applied: read_applied.then(|| &applied[bs.clone()]),
                            mass: &mass[bs.clone()],
                            inv_inertia: &inv_inertia[bs.clone()],
                            bonds: has_bonds.then(|| (&bond_f[bs.clone()], &bond_t[bs.clone()])),
                            build: have_build
                                .then(|| (&pos_at_build[ss.clone()], &clearance[ss.clone()])),
                            bound,
                        }
                    };
                    let (w, nonfinite, m2) = kick_drift_free_spheres(run, g, dt, worst);
                    worst = w;
                    moved2 = moved2.max(m2);
                    if nonfinite {
                        bad.store(true, Ordering::Relaxed);
                    }
                    at += len;
                    continue;
                }
                at += 1;
                match body_step(b, worst, &mut moved2) {
                    Some(e) => worst = e,
                    None => {
                        turning[n] = b as u32;
                        n += 1;
                        if n == TURN_LANES {
                            worst = turn(&turning, worst);
                            n = 0;
                        }
                    }
                }
            }
            if n > 0 {
                worst = turn(&turning[..n], worst);
            }
            (worst, moved2)
        };
        // Each wall's total force from the last force pass (on the sphere side, negated), in
        // slot order: one sequential sum, run beside the blocks rather than before them.
        let wall_slots = &self.lists.wall_slots;
        let wall_force = SharedMut::new(&mut self.wall_force);
        let sum_walls = || {
            if pass.gather {
                // SAFETY: one task alone sums the walls.
                let wall_force = unsafe { wall_force.slice(0..wall_force.len()) };
                wall_force.fill(Vec3::zeros());
                for s in wall_slots {
                    wall_force[s.wall as usize] -= s.force;
                }
            }
        };
        let nblocks = cross.block_count();
        let most = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
        let (excess, moved2) = if nblocks <= 1 || awake.len() < 2 * MIN_TASK_LEN {
            sum_walls();
            (0..nblocks)
                .map(block_task)
                .fold((f64::NEG_INFINITY, 0.0), most)
        } else {
            // Task 0 sums the walls, task 1 + k runs block k; the largest excess is taken
            // over the blocks afterwards.
            self.block_excess.resize(nblocks, (f64::NEG_INFINITY, 0.0));
            let excess = SharedMut::new(&mut self.block_excess);
            team.for_each(nblocks + 1, &|t| match t {
                0 => sum_walls(),
                // SAFETY: block t - 1's slot is written by its task only.
                _ => unsafe { *excess.get(t - 1) = block_task(t - 1) },
            });
            self.block_excess
                .iter()
                .copied()
                .fold((f64::NEG_INFINITY, 0.0), most)
        };
        if pass.drift {
            self.free_travel_m += moved2.sqrt();
        }
        self.counters.integrate += t.elapsed();
        if bad.load(Ordering::Relaxed) {
            return Err(self.first_non_finite());
        }
        if sleep.enabled && pass.final_kick {
            self.sleep_rested();
        }
        Ok(excess)
    }

    fn first_non_finite(&self) -> DemError {
        let bd = &self.bodies;
        for b in 0..bd.len() {
            // A free sphere's state lives in its kinematics record during a run.
            let k = &self.spheres.kin[bd.sphere_start[b] as usize];
            let (x, v, l) = if bd.single[b] && bd.motion[b] == Motion::Free {
                (&k.pos, &k.vel, &k.omega)
            } else {
                (&bd.com[b], &bd.vel[b], &bd.ang_mom[b])
            };
            let checks: [(&'static str, &Vec3); 4] = [
                ("position", x),
                ("velocity", v),
                ("angular momentum", l),
                ("force", &bd.force[b]),
            ];
            for (q, v) in checks {
                if !v.iter().all(|c| c.is_finite()) {
                    return DemError::NonFinite {
                        quantity: q,
                        body: bd.id[b].0 as usize,
                        step: self.steps,
                        time_s: self.time_s,
                    };
                }
            }
        }
        DemError::NonFinite {
            quantity: "torque",
            body: 0,
            step: self.steps,
            time_s: self.time_s,
        }
    }
}
