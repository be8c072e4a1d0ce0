//! Sleeping and waking of a world's bodies (the rule and its parameters:
//! [`crate::dem::activity::SleepParams`]).

use super::World;
use crate::dem::{BodyId, Motion, Vec3};

/// Sleeping and waking of a world's bodies.
impl World {
    /// Rebuilds the awake list, its split into force blocks, and the per-sphere sleep flags.
    pub(in crate::dem) fn refresh_activity(&mut self) {
        if !self.activity_dirty {
            return;
        }
        let bd = &self.bodies;
        self.awake.clear();
        self.awake
            .extend((0..bd.len() as u32).filter(|&b| !bd.asleep[b as usize]));
        let nblocks = self.sums.block_count();
        self.awake_block.clear();
        let mut k = 0usize;
        for blk in 0..=nblocks {
            let first_body = if blk < nblocks {
                self.sums.block_body_start[blk]
            } else {
                u32::MAX
            };
            while k < self.awake.len() && self.awake[k] < first_body {
                k += 1;
            }
            self.awake_block.push(k as u32);
        }
        self.sphere_asleep.clear();
        self.sphere_asleep.resize(self.spheres.len(), 0);
        for b in 0..bd.len() {
            if bd.asleep[b] {
                for s in bd.spheres(b) {
                    self.sphere_asleep[s] = 1;
                }
            }
        }
        self.activity_dirty = false;
    }

    /// Puts bodies to sleep (zeroing their velocities) or wakes them.
    pub(in crate::dem) fn set_asleep_indices(&mut self, bodies: &[u32], asleep: bool) {
        for &b in bodies {
            let b = b as usize;
            if self.bodies.motion[b] != Motion::Free || self.bodies.asleep[b] == asleep {
                continue;
            }
            let bd = &mut self.bodies;
            bd.asleep[b] = asleep;
            bd.rest_s[b] = 0.0;
            if asleep {
                // A sphere's state lives in its kinematics record during a run: sync first.
                if bd.single[b] {
                    bd.com[b] = self.spheres.kin[bd.sphere_start[b] as usize].pos;
                }
                bd.vel[b] = Vec3::zeros();
                bd.omega[b] = Vec3::zeros();
                bd.ang_mom[b] = Vec3::zeros();
                for s in bd.spheres(b) {
                    self.spheres.kin[s].vel = Vec3::zeros();
                    self.spheres.kin[s].omega = Vec3::zeros();
                }
                self.fell_asleep = true;
            } else {
                self.needs_rebuild = true;
            }
        }
        self.activity_dirty = true;
    }

    /// Wakes the sleeping bodies that the last force pass found struck by awake ones.
    pub(in crate::dem) fn apply_wake_requests(&mut self) {
        let woken = self.sums.take_wake_requests(&self.spheres.body);
        if !woken.is_empty() {
            // Bodies whose spheres all listed their pairs at the last rebuild need none now.
            let listed = woken.iter().all(|&b| {
                self.bodies
                    .spheres(b as usize)
                    .all(|s| self.lists.is_listing(s))
            });
            let needed = self.needs_rebuild;
            self.set_asleep_indices(&woken, false);
            self.needs_rebuild = needed || !listed;
        }
    }

    /// Before a neighbour rebuild: the awake lists brought up to date, and the pair histories
    /// between bodies that fell asleep since the last build moved into the frozen store, where
    /// they wait until one of the two wakes.
    pub(in crate::dem) fn activity_before_rebuild(&mut self) {
        self.refresh_activity();
        if self.fell_asleep {
            let n = self.spheres.len();
            self.lists.freeze_sleeping_pairs(n, &self.sphere_asleep);
            self.fell_asleep = false;
        }
    }

    /// Puts to sleep the awake bodies that have been at rest for
    /// [`SleepParams::sleep_after_s`] (the body pass's final kick counts their rest time).
    pub(in crate::dem) fn sleep_rested(&mut self) {
        let sleep = self.params.sleep;
        let tired: Vec<u32> = self
            .awake
            .iter()
            .copied()
            .filter(|&b| self.bodies.rest_s[b as usize] >= sleep.sleep_after_s)
            .collect();
        if !tired.is_empty() {
            self.set_asleep_indices(&tired, true);
        }
    }

    /// Puts every free body to sleep (a settled bed before something hits it). Bodies added
    /// later start awake.
    pub fn sleep_all(&mut self) {
        let all: Vec<u32> = (0..self.bodies.len() as u32).collect();
        self.set_asleep_indices(&all, true);
    }

    /// Wakes or puts to sleep one body.
    pub fn set_asleep(&mut self, id: BodyId, asleep: bool) {
        let b = self.index(id) as u32;
        self.set_asleep_indices(&[b], asleep);
    }

    /// Wakes the sleeping ones among `ids` (a load applied from outside, such as the gas on
    /// an exposed grain, that the contacts cannot see).
    pub fn wake(&mut self, ids: &[BodyId]) {
        let idx: Vec<u32> = ids
            .iter()
            .map(|&id| self.index(id) as u32)
            .filter(|&b| self.bodies.asleep[b as usize])
            .collect();
        if !idx.is_empty() {
            self.set_asleep_indices(&idx, false);
        }
    }

    /// True if the body sleeps.
    pub fn is_asleep(&self, id: BodyId) -> bool {
        self.bodies.asleep[self.index(id)]
    }

    /// Number of awake bodies.
    pub fn awake_count(&self) -> usize {
        self.bodies.asleep.iter().filter(|a| !**a).count()
    }
}
