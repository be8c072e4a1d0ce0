//! The world: bodies, spheres, walls, materials and contacts, advanced by a fixed time step.
//!
//! One step is a pipeline over plain arrays (the order LAMMPS and rapier use):
//! 1. **initial integrate** (per body, parallel): half kick `v += F·dt/2m`, `L += T·dt/2`;
//!    drift `x += v·dt`; free rotation of the orientation with `L` fixed; world positions of the
//!    body's spheres; largest sphere displacement since the last neighbour build.
//! 2. walls move by their prescribed velocity.
//! 3. **neighbour lists** are rebuilt if any sphere may have closed the skin.
//! 4. **forces** (per contact, parallel): the contact law for every listed pair and wall pair.
//! 5. **gather + final integrate** (per body, parallel): sum the body's contact forces and
//!    torques in list order, add gravity and applied forces, second half kick.
//!
//! Nothing in a step allocates once the lists have reached their working size, and no result
//! depends on the number of threads.
//!
//! | file | what it owns |
//! |---|---|
//! | `mod.rs` | the world's type, its parameters and its stage counters |
//! | `build.rs` | making a world and adding materials, walls, bodies and bonds to it |
//! | `step.rs` | the step pipeline: preparing, neighbour rebuilds, force passes, runs of steps |
//! | `body_pass.rs` | the pass over the bodies: gather, kicks, drift, turn, sphere kinematics |
//! | `reorder.rs` | re-ordering the bodies along a Morton curve |
//! | `state.rs` | reading and setting the state between steps: accessors, energies, counts |
//!
//! Two concepts keep their `impl World` halves beside their own types: sleeping and waking
//! in [`super::activity`], the step bound and the choice of the step in [`super::timestep`].
//! Saving and loading are in [`super::checkpoint`].

mod activity;
mod body_pass;
mod build;
mod reorder;
mod state;
mod step;
mod stress;
mod time_step;

use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::Vec3;
use super::activity::SleepParams;
use super::body::{Bodies, Spheres};
use super::bond::Bonds;
use super::contact::NormalDashpot;
use super::error::{DemError, DemResult, require_finite_vec, require_positive};
use super::forces::SphereSums;
use super::material::MaterialTable;
use super::neighbor::{ContactLists, LevelSet};
use super::parallel::TeamTimes;
pub use super::timestep::TimeStep;
use super::timestep::{DEFAULT_DESIGN_CONTACTS, DEFAULT_SAFETY, StepEstimate};
use super::wall::Wall;

/// Physical and numerical parameters of a world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldParams {
    /// Gravitational acceleration, m/s² (lunar: `[0, 0, -1.62]`).
    pub gravity_mps2: Vec3,
    /// Time-step choice.
    pub time_step: TimeStep,
    /// Normal dashpot variant (default: no tension).
    pub normal_dashpot: NormalDashpot,
    /// Verlet skin, m; `None` = 0.2 × the smallest sphere radius.
    pub skin_m: Option<f64>,
    /// Contacts per body assumed by the critical-step estimate.
    pub design_contacts: f64,
    /// Safety fraction of the critical step.
    pub safety: f64,
    /// Sleeping of bodies at rest (off by default).
    pub sleep: SleepParams,
    /// How far a sphere with nothing within its skin looks for its nearest neighbour, m
    /// (`None`: the finest level's cell); it may fly half that far between
    /// neighbour rebuilds.
    pub isolated_search_m: Option<f64>,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            gravity_mps2: Vec3::new(0.0, 0.0, -1.62),
            time_step: TimeStep::Auto,
            normal_dashpot: NormalDashpot::NoTension,
            skin_m: None,
            design_contacts: DEFAULT_DESIGN_CONTACTS,
            safety: DEFAULT_SAFETY,
            sleep: SleepParams::default(),
            isolated_search_m: None,
        }
    }
}

impl WorldParams {
    /// Checks every field.
    pub fn validate(&self) -> DemResult<()> {
        require_finite_vec("gravity_mps2", &self.gravity_mps2)?;
        if let TimeStep::Fixed(dt) = self.time_step {
            require_positive("time_step", dt)?;
        }
        if let Some(s) = self.skin_m {
            require_positive("skin_m", s)?;
        }
        require_positive("design_contacts", self.design_contacts)?;
        self.sleep.validate()?;
        if let Some(s) = self.isolated_search_m {
            require_positive("isolated_search_m", s)?;
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return Err(DemError::InvalidParameter {
                name: "safety".into(),
                value: self.safety,
                requirement: "must lie in (0, 1]".into(),
            });
        }
        Ok(())
    }
}

/// Where the time went, per stage (rapier's `counters`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
    /// Of which forced by structure changes or bodies waking (the rest: something moved
    /// half its clearance).
    pub forced_rebuilds: u64,
    /// Initial integration.
    pub integrate: Duration,
    /// Neighbour-list rebuilds.
    pub neighbor: Duration,
    /// Contact force pass (sphere–sphere and sphere–wall).
    pub contacts: Duration,
    /// Gather and final integration.
    pub gather: Duration,
    /// What the threads did inside the parallel passes (busy and waiting).
    pub team: TeamTimes,
}

impl Counters {
    /// Total time of all stages.
    pub fn total(&self) -> Duration {
        self.integrate + self.neighbor + self.contacts + self.gather
    }
}

/// The simulated system.
pub struct World {
    pub(crate) params: WorldParams,
    pub(crate) materials: MaterialTable,
    pub(crate) walls: Vec<Wall>,
    pub(crate) wall_force: Vec<Vec3>,
    /// Per force block, the body pass's largest excess over the rebuild trigger and largest
    /// squared move of a free sphere (scratch).
    block_excess: Vec<(f64, f64)>,
    pub(crate) bodies: Bodies,
    pub(crate) spheres: Spheres,
    pub(crate) index_of: Vec<u32>,
    pub(crate) lists: ContactLists,
    pub(crate) bonds: Bonds,
    /// Sum of the bond forces and torques on each body (body index), from the last force pass.
    bond_force: Vec<Vec3>,
    bond_torque: Vec<Vec3>,
    pub(super) sums: SphereSums,
    pub(crate) levels: LevelSet,
    pos_at_build: Vec<Vec3>,
    wall_travel_m: f64,
    /// Largest distance any free one-sphere body can have moved since the last build, m:
    /// the sum over drifts of the largest move (see [`TriggerBound`]).
    free_travel_m: f64,
    /// Half the skin of the last build, m (every clearance is at least the skin).
    build_half_skin_m: f64,
    /// Test support: check every free sphere's rebuild trigger, never the bound.
    exact_trigger: bool,
    /// Whether the free-sphere loop must read the applied forces: some body has one, or a
    /// component of some body's weight is −0 (see [`free_sphere_load`]); set at the start of
    /// each run.
    any_applied_force: bool,
    pub(crate) dt_s: f64,
    pub(super) estimate: Option<StepEstimate>,
    skin_m: f64,
    pub(crate) time_s: f64,
    pub(crate) steps: u64,
    structure_dirty: bool,
    pub(super) needs_rebuild: bool,
    pub(crate) forces_valid: bool,
    /// The body arrays changed since the sphere kinematics were derived from them.
    kin_stale: bool,
    /// Awake bodies, ascending.
    pub(super) awake: Vec<u32>,
    /// Start of each force block's bodies in `awake`.
    pub(super) awake_block: Vec<u32>,
    /// 1 per sphere of a sleeping body.
    pub(super) sphere_asleep: Vec<u8>,
    /// Sleep states changed: the awake lists need rebuilding.
    pub(super) activity_dirty: bool,
    /// Bodies fell asleep since the last neighbour build: freeze their pair histories first.
    pub(super) fell_asleep: bool,
    isolated_search_m: f64,
    /// Touching contacts per sphere, filled by the force pass when `count_contacts` is set.
    contact_count: Vec<std::sync::atomic::AtomicU32>,
    count_contacts: bool,
    counters: Counters,
    pool: Arc<rayon::ThreadPool>,
    threads: usize,
    /// When set and true, a run ends after the step under way ([`World::set_interrupt`]).
    interrupt: Option<Arc<std::sync::atomic::AtomicBool>>,
}
