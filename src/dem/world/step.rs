//! The step pipeline (see the [`super`] module docs): preparing what depends on the model's
//! structure, neighbour rebuilds, the contact and bond force passes, and runs of steps, in
//! which the close of one step and the open of the next share one body pass.

use std::time::Instant;

use super::World;
use super::body_pass::BodyPass;
use crate::dem::Vec3;
use crate::dem::bond::bond_pass;
use crate::dem::error::{DemError, DemResult};
use crate::dem::forces::{ForceInput, contact_pass};
use crate::dem::neighbor::{BuildInput, LevelSet};
use crate::dem::parallel::{Team, with_team};

impl World {
    /// Resolves what depends on the model's structure: size levels, skin, time step. Called by
    /// [`World::step`]; call it directly to see the time step before running.
    pub fn prepare(&mut self) -> DemResult<()> {
        if !self.structure_dirty {
            return Ok(());
        }
        if !self.bonds.is_empty() && self.params.sleep.enabled {
            return Err(DemError::InvalidModel(
                "sleep: a world with bonds cannot sleep (a bond does not wake its partner)".into(),
            ));
        }
        let n = self.spheres.len();
        let (pairs, walls) = self.lists.export_history();
        self.levels = LevelSet::new(&self.spheres.kin);
        self.lists.install_history(n, &self.levels, &pairs, &walls);
        // The histories of sleeping pairs are back in the lists: the next rebuild must set them
        // aside again, or it drops them (a body added to a world that has run).
        if self.bodies.asleep.contains(&true) {
            self.fell_asleep = true;
        }
        let r_min = self
            .spheres
            .kin
            .iter()
            .map(|k| k.radius)
            .fold(f64::INFINITY, f64::min);
        self.skin_m =
            self.params
                .skin_m
                .unwrap_or(if r_min.is_finite() { 0.2 * r_min } else { 1e-3 });
        self.choose_time_step()?;
        self.sums.set_blocks(&self.bodies.sphere_start);
        let finest = self.levels.max_radius_m.first().copied().unwrap_or(1e-3);
        self.isolated_search_m = self
            .params
            .isolated_search_m
            .unwrap_or(2.0 * finest + self.skin_m);
        self.activity_dirty = true;
        self.structure_dirty = false;
        self.needs_rebuild = true;
        Ok(())
    }

    fn build_input(&self) -> BuildInput<'_> {
        BuildInput {
            kin: &self.spheres.kin,
            body: &self.spheres.body,
            collision_group: &self.spheres.collision_group,
            walls: &self.walls,
            skin_m: self.skin_m,
            asleep: &self.sphere_asleep,
            isolated_search_m: self.isolated_search_m,
            any_asleep: self.sphere_asleep.contains(&1),
            halo_m: self.isolated_search_m,
        }
    }

    fn rebuild_lists(&mut self) {
        let t = Instant::now();
        self.activity_before_rebuild();
        let mut lists = std::mem::take(&mut self.lists);
        let mut levels = std::mem::take(&mut self.levels);
        lists.rebuild(&self.build_input(), &mut levels);
        self.lists = lists;
        self.levels = levels;
        self.pos_at_build.clear();
        self.pos_at_build
            .extend(self.spheres.kin.iter().map(|k| k.pos));
        self.wall_travel_m = 0.0;
        self.free_travel_m = 0.0;
        self.build_half_skin_m = 0.5 * self.skin_m;
        self.needs_rebuild = false;
        self.counters.rebuilds += 1;
        self.counters.neighbor += t.elapsed();
    }

    /// Contact forces at the current state into the per-sphere sums. `history_dt_s` is the
    /// step for a real step and 0 for the set-up pass, which must not advance the tangential
    /// history.
    fn contact_forces(&mut self, history_dt_s: f64, team: &Team) {
        let t = Instant::now();
        let counting = self.count_contacts && history_dt_s > 0.0;
        if counting {
            self.contact_count
                .resize_with(self.spheres.len(), Default::default);
            for c in &mut self.contact_count {
                *c.get_mut() = 0;
            }
        }
        let inp = ForceInput {
            kin: &self.spheres.kin,
            material: &self.spheres.material,
            materials: &self.materials,
            walls: &self.walls,
            dt_s: history_dt_s,
            law: self.params.normal_dashpot,
            asleep: &self.sphere_asleep,
            any_asleep: self.awake.len() < self.bodies.len(),
            awake_block: &self.awake_block,
            wake: self.params.sleep.enabled.then_some(self.params.sleep),
            contact_count: counting.then_some(&self.contact_count[..]),
        };
        contact_pass(&mut self.lists, &mut self.sums, &inp, team);
        // The walls' totals are summed by the body pass that follows, beside its blocks.
        self.counters.contacts += t.elapsed();
    }

    /// Bond forces at the current state into the per-body bond sums.
    fn bond_forces(&mut self, dt_s: f64) {
        if self.bonds.is_empty() {
            return;
        }
        let nb = self.bodies.len();
        self.bond_force.resize(nb, Vec3::zeros());
        self.bond_torque.resize(nb, Vec3::zeros());
        let (index_of, start, kin) = (&self.index_of, &self.bodies.sphere_start, &self.spheres.kin);
        bond_pass(
            &mut self.bonds,
            |id| {
                let b = index_of[id.0 as usize] as usize;
                (b, kin[start[b] as usize])
            },
            dt_s,
            &mut self.bond_force,
            &mut self.bond_torque,
        );
    }

    /// Advances one step.
    pub fn step(&mut self) -> DemResult<()> {
        self.run(1)
    }

    /// Advances `steps` steps. Bit-identical to calling [`World::step`] that many times.
    pub fn run(&mut self, steps: u64) -> DemResult<()> {
        if steps == 0 {
            return Ok(());
        }
        let pool = self.pool.clone();
        pool.install(|| self.run_on_pool(steps))
    }

    /// Advances until `stop(world)` returns true (checked every `check_every` steps) or
    /// `max_steps` have run. Returns the number of steps taken.
    pub fn run_until<F: FnMut(&World) -> bool>(
        &mut self,
        max_steps: u64,
        check_every: u64,
        mut stop: F,
    ) -> DemResult<u64> {
        let every = check_every.max(1);
        let mut done = 0;
        while done < max_steps {
            let n = every.min(max_steps - done);
            self.run(n)?;
            done += n;
            if stop(self) {
                break;
            }
        }
        Ok(done)
    }

    fn run_on_pool(&mut self, steps: u64) -> DemResult<()> {
        self.prepare()?;
        // A zero applied force may be left out where `+0 + m·g` is `m·g` to the bit: unless
        // a component of m·g is −0 (a −0 in g, or one that underflows).
        let g = self.params.gravity_mps2;
        let nonzero = |v: &Vec3| v.iter().any(|c| c.to_bits() != 0);
        let negative_zero = |v: &Vec3| v.iter().any(|c| c.to_bits() == (-0.0f64).to_bits());
        self.any_applied_force = (self.bodies.applied_force.iter())
            .zip(&self.bodies.mass)
            .any(|(a, &m)| nonzero(a) || negative_zero(&(g * m)));
        // A world of one force block has nothing to share out: no helper is woken for it.
        let threads = if self.sums.block_count() > 1 {
            rayon::current_num_threads()
        } else {
            1
        };
        with_team(threads, |team| {
            let done = self.run_steps(steps, team);
            self.counters.team += team.times();
            done
        })
    }

    /// The step loop of [`World::run`] (prepared, on the pool, with its team).
    fn run_steps(&mut self, steps: u64, team: &Team) -> DemResult<()> {
        if self.kin_stale || !self.forces_valid {
            self.refresh_kinematics();
            self.kin_stale = false;
        }
        if !self.forces_valid {
            if self.needs_rebuild {
                self.rebuild_lists();
            }
            self.contact_forces(0.0, team);
            self.bond_forces(0.0);
            self.refresh_activity();
            self.body_pass(BodyPass::GATHER, team, f64::NEG_INFINITY)?;
            self.forces_valid = true;
        }
        self.refresh_activity();
        // The walls' speeds hold through a run. The rebuild test after a drift is
        // `excess + wall_travel + wall_speed·dt > 0`: an excess at or below `skip_below` cannot
        // pass it (the same sum, bit for bit, as the one the test adds).
        let wall_speed = self
            .walls
            .iter()
            .map(|w| w.velocity_mps.norm())
            .fold(0.0, f64::max);
        let wall_step_m = wall_speed * self.dt_s;
        let skip_below = |wall_travel_m: f64| -(wall_travel_m + wall_step_m);
        let mut excess = self.body_pass(BodyPass::OPEN, team, skip_below(self.wall_travel_m))?;
        for k in 0..steps {
            for w in &mut self.walls {
                w.advance(self.dt_s);
            }
            self.wall_travel_m += wall_step_m;
            if self.needs_rebuild || excess + self.wall_travel_m > 0.0 {
                if self.needs_rebuild {
                    self.counters.forced_rebuilds += 1;
                }
                self.rebuild_lists();
            }
            self.contact_forces(self.dt_s, team);
            self.bond_forces(self.dt_s);
            self.time_s += self.dt_s;
            self.steps += 1;
            self.counters.steps += 1;
            // An interrupt makes this step the run's last, so the world ends consistent.
            let interrupted = (self.interrupt.as_ref())
                .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed));
            let last = k + 1 == steps || interrupted;
            self.apply_wake_requests();
            self.refresh_activity();
            let pass = if last {
                BodyPass::CLOSE
            } else {
                BodyPass::CLOSE_OPEN
            };
            excess = self.body_pass(pass, team, skip_below(self.wall_travel_m))?;
            if interrupted {
                return Err(DemError::Interrupted {
                    step: self.steps,
                    time_s: self.time_s,
                });
            }
        }
        Ok(())
    }
}
