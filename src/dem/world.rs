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

use std::sync::Arc;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

use super::Vec3;
use super::activity::SleepParams;
use super::body::{Bodies, BodyId, BodyInit, Motion, SphereKin, Spheres};
use super::bond::{BondParams, Bonds, bond_pass};
use super::contact::NormalDashpot;
use super::error::{
    DemError, DemResult, Lazy, ParamName, require_finite, require_finite_vec, require_positive,
};
use super::forces::{ForceInput, SphereSum, SphereSums, contact_pass};
use super::integrate::{
    FreeSphereRun, TriggerBound, angular_speed_squared, angular_velocity, free_rotation_lanes,
    free_sphere_load, half_kick, kick_drift_free_spheres, nonfinite, past_trigger,
    prescribed_rotation, rotational_energy,
};
use super::material::{Material, MaterialId, MaterialTable};
use super::neighbor::{BuildInput, ContactLists, LevelSet};
use super::parallel::{SharedMut, Team, TeamTimes, fixed_chunk_sum, with_team};
use super::shape::ScaledClump;
use super::timestep::{
    BodyInertia, DEFAULT_DESIGN_CONTACTS, DEFAULT_SAFETY, Partner, StepEstimate, StepEstimator,
};
use super::wall::Wall;

/// Free clumps turned side by side in one call of [`free_rotation_lanes`].
const TURN_LANES: usize = 4;

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    /// The default: safety fraction × critical step ([`super::timestep`]).
    #[default]
    Auto,
    /// A fixed step in seconds; refused if above the stable bound.
    Fixed(f64),
}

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

/// Which parts of a step a body pass does. A step is "open" (half kick, drift, rotate,
/// sphere kinematics), forces, then "close" (gather, half kick); inside a run the close of one
/// step and the open of the next share a pass over the bodies, with exactly the same arithmetic
/// as two passes.
#[derive(Clone, Copy, Debug)]
struct BodyPass {
    gather: bool,
    final_kick: bool,
    drift: bool,
}

impl BodyPass {
    const GATHER: BodyPass = BodyPass {
        gather: true,
        final_kick: false,
        drift: false,
    };
    const OPEN: BodyPass = BodyPass {
        gather: false,
        final_kick: false,
        drift: true,
    };
    const CLOSE: BodyPass = BodyPass {
        gather: true,
        final_kick: true,
        drift: false,
    };
    const CLOSE_OPEN: BodyPass = BodyPass {
        gather: true,
        final_kick: true,
        drift: true,
    };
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
    sums: SphereSums,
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
    estimate: Option<StepEstimate>,
    skin_m: f64,
    pub(crate) time_s: f64,
    pub(crate) steps: u64,
    structure_dirty: bool,
    needs_rebuild: bool,
    pub(crate) forces_valid: bool,
    /// The body arrays changed since the sphere kinematics were derived from them.
    kin_stale: bool,
    /// Awake bodies, ascending.
    awake: Vec<u32>,
    /// Start of each force block's bodies in `awake`.
    awake_block: Vec<u32>,
    /// 1 per sphere of a sleeping body.
    sphere_asleep: Vec<u8>,
    /// Sleep states changed: the awake lists need rebuilding.
    activity_dirty: bool,
    /// Bodies fell asleep since the last neighbour build: freeze their pair histories first.
    fell_asleep: bool,
    isolated_search_m: f64,
    /// Touching contacts per sphere, filled by the force pass when `count_contacts` is set.
    contact_count: Vec<std::sync::atomic::AtomicU32>,
    count_contacts: bool,
    counters: Counters,
    pool: Arc<rayon::ThreadPool>,
    threads: usize,
}

fn build_pool(threads: usize) -> DemResult<Arc<rayon::ThreadPool>> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Arc::new)
        .map_err(|e| DemError::InvalidModel(format!("cannot start {threads} threads: {e}")))
}

impl World {
    /// An empty world.
    pub fn new(params: WorldParams) -> DemResult<Self> {
        params.validate()?;
        let threads = rayon::current_num_threads().max(1);
        Ok(World {
            params,
            materials: MaterialTable::default(),
            walls: Vec::new(),
            wall_force: Vec::new(),
            block_excess: Vec::new(),
            bodies: Bodies::default(),
            spheres: Spheres::default(),
            index_of: Vec::new(),
            lists: ContactLists::default(),
            bonds: Bonds::default(),
            bond_force: Vec::new(),
            bond_torque: Vec::new(),
            sums: SphereSums::default(),
            levels: LevelSet::default(),
            pos_at_build: Vec::new(),
            wall_travel_m: 0.0,
            free_travel_m: 0.0,
            build_half_skin_m: 0.0,
            exact_trigger: false,
            any_applied_force: true,
            dt_s: 0.0,
            estimate: None,
            skin_m: 0.0,
            time_s: 0.0,
            steps: 0,
            structure_dirty: true,
            needs_rebuild: true,
            forces_valid: false,
            kin_stale: false,
            awake: Vec::new(),
            awake_block: Vec::new(),
            sphere_asleep: Vec::new(),
            activity_dirty: true,
            fell_asleep: false,
            isolated_search_m: 0.0,
            contact_count: Vec::new(),
            count_contacts: false,
            counters: Counters::default(),
            pool: build_pool(threads)?,
            threads,
        })
    }

    /// Runs the world's parallel loops on `n` threads (results do not change).
    pub fn set_threads(&mut self, n: usize) -> DemResult<()> {
        if n == 0 {
            return Err(DemError::InvalidParameter {
                name: "threads".into(),
                value: 0.0,
                requirement: "must be >= 1".into(),
            });
        }
        self.pool = build_pool(n)?;
        self.threads = n;
        Ok(())
    }

    /// Threads used.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Adds a material (or finds the identical one of the same name).
    pub fn add_material(&mut self, m: Material) -> DemResult<MaterialId> {
        let id = self.materials.add(m)?;
        self.structure_dirty = true;
        Ok(id)
    }

    /// Changes a material's properties (say, a stiffer dust for a sweep). The time step is
    /// re-derived before the next step; contacts keep their history.
    pub fn set_material(&mut self, id: MaterialId, m: Material) -> DemResult<()> {
        self.materials.replace(id, m)?;
        self.structure_dirty = true;
        Ok(())
    }

    /// The material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }

    fn check_material(&self, id: MaterialId, what: impl ParamName) -> DemResult<()> {
        if (id as usize) < self.materials.len() {
            Ok(())
        } else {
            Err(DemError::InvalidModel(format!(
                "{}: unknown material id {id}",
                what.into_name()
            )))
        }
    }

    /// Adds a wall; returns its index.
    pub fn add_wall(&mut self, w: Wall) -> DemResult<usize> {
        w.validate()?;
        self.check_material(w.material, Lazy(|| format!("wall[{}]", w.name)))?;
        self.walls.push(w);
        self.wall_force.push(Vec3::zeros());
        self.structure_dirty = true;
        Ok(self.walls.len() - 1)
    }

    /// The checks of [`World::add_body`], with an error naming the first bad parameter (the
    /// names are formed only for an error: these run for every body added).
    fn check_body_input(
        &self,
        clump: &ScaledClump,
        material: MaterialId,
        init: &BodyInit,
    ) -> DemResult<()> {
        let what = || format!("body[{}]", self.bodies.len());
        self.check_material(material, Lazy(what))?;
        if clump.radii.is_empty() || clump.radii.len() != clump.offsets.len() {
            return Err(DemError::InvalidModel(format!(
                "{}: a body needs spheres",
                what()
            )));
        }
        require_positive(Lazy(|| format!("{}.mass_kg", what())), clump.mass_kg)?;
        for (a, i) in ["x", "y", "z"]
            .iter()
            .zip(clump.principal_inertia_kg_m2.iter())
        {
            require_positive(
                Lazy(|| format!("{}.principal_inertia_kg_m2.{a}", what())),
                *i,
            )?;
        }
        for (k, (r, offset)) in clump.radii.iter().zip(&clump.offsets).enumerate() {
            require_positive(Lazy(|| format!("{}.sphere[{k}].radius_m", what())), *r)?;
            require_finite_vec(Lazy(|| format!("{}.sphere[{k}].offset_m", what())), offset)?;
        }
        require_finite_vec(Lazy(|| format!("{}.position_m", what())), &init.position_m)?;
        require_finite_vec(
            Lazy(|| format!("{}.velocity_mps", what())),
            &init.velocity_mps,
        )?;
        require_finite_vec(
            Lazy(|| format!("{}.angular_velocity_radps", what())),
            &init.angular_velocity_radps,
        )?;
        let q = init.orientation.quaternion();
        for (c, v) in ["w", "i", "j", "k"].iter().zip([q.w, q.i, q.j, q.k]) {
            require_finite(Lazy(|| format!("{}.orientation.{c}", what())), v)?;
        }
        Ok(())
    }

    /// Adds a rigid body built from `clump` (its mass already set by its density), with every
    /// sphere of material `material`.
    pub fn add_body(
        &mut self,
        clump: &ScaledClump,
        material: MaterialId,
        init: BodyInit,
    ) -> DemResult<BodyId> {
        self.check_body_input(clump, material, &init)?;
        let orient = init.orientation * clump.body_to_template;
        let free = init.motion == Motion::Free;
        let inertia = clump.principal_inertia_kg_m2;
        let inv_inertia = if free {
            inertia.map(|i| 1.0 / i)
        } else {
            Vec3::zeros()
        };
        let ang_mom = if free {
            orient.transform_vector(
                &orient
                    .inverse_transform_vector(&init.angular_velocity_radps)
                    .component_mul(&inertia),
            )
        } else {
            Vec3::zeros()
        };
        let id = BodyId(self.index_of.len() as u32);
        let b = self.bodies.len() as u32;
        let bd = &mut self.bodies;
        bd.com.push(init.position_m);
        bd.vel.push(init.velocity_mps);
        bd.ang_mom.push(ang_mom);
        bd.omega.push(init.angular_velocity_radps);
        bd.orient.push(orient);
        bd.mass.push(clump.mass_kg);
        bd.inv_mass
            .push(if free { 1.0 / clump.mass_kg } else { 0.0 });
        bd.inertia.push(inertia);
        bd.inv_inertia.push(inv_inertia);
        bd.force.push(Vec3::zeros());
        bd.torque.push(Vec3::zeros());
        bd.applied_force.push(Vec3::zeros());
        if bd.sphere_start.is_empty() {
            bd.sphere_start.push(0);
        }
        let single = clump.is_single_sphere();
        bd.single.push(single);
        bd.motion.push(init.motion);
        bd.bounding_radius.push(clump.bounding_radius_m);
        let mut lever = Vec3::zeros();
        for (o, r) in clump.offsets.iter().zip(&clump.radii) {
            for a in 0..3 {
                let (j, k) = ((a + 1) % 3, (a + 2) % 3);
                lever[a] = lever[a].max((o[j] * o[j] + o[k] * o[k]).sqrt() + r);
            }
        }
        bd.axis_lever.push(lever);
        bd.id.push(id);
        bd.asleep.push(false);
        bd.rest_s.push(0.0);
        for (o, r) in clump.offsets.iter().zip(&clump.radii) {
            let arm = orient.transform_vector(o);
            self.spheres.kin.push(SphereKin {
                pos: init.position_m + arm,
                radius: *r,
                vel: init.velocity_mps + init.angular_velocity_radps.cross(&arm),
                omega: init.angular_velocity_radps,
                inv_mass: if free { 1.0 / clump.mass_kg } else { 0.0 },
            });
            self.spheres.body.push(b);
            self.spheres.offset.push(*o);
            self.spheres.material.push(material);
            self.spheres.collision_group.push(init.collision_group);
        }
        bd.sphere_start.push(self.spheres.len() as u32);
        self.index_of.push(b);
        self.structure_dirty = true;
        self.forces_valid = false;
        Ok(id)
    }

    /// Adds a free sphere of radius `radius_m` (mass from the material's density).
    pub fn add_sphere(
        &mut self,
        radius_m: f64,
        material: MaterialId,
        init: BodyInit,
    ) -> DemResult<BodyId> {
        self.check_material(material, "sphere")?;
        require_positive(
            Lazy(|| format!("body[{}].radius_m", self.bodies.len())),
            radius_m,
        )?;
        let rho = self.materials.get(material).density_kg_per_m3;
        self.add_body(&ScaledClump::sphere(radius_m, rho), material, init)
    }

    /// Joins two one-sphere bodies by a bond ([`super::bond`]) whose rest length is their
    /// present distance; returns its index. Bonded bodies should share a collision group if
    /// their spheres overlap. Sleeping is refused for a world with bonds (a bond does not wake
    /// its partner).
    pub fn add_bond(&mut self, a: BodyId, b: BodyId, params: BondParams) -> DemResult<usize> {
        let what = format!("bond[{}]", self.bonds.len());
        params.validate(&what)?;
        let nb = self.index_of.len() as u32;
        for id in [a, b] {
            if id.0 >= nb {
                return Err(DemError::InvalidModel(format!(
                    "{what}: unknown body {}",
                    id.0
                )));
            }
            if !self.bodies.single[self.index(id)] {
                return Err(DemError::InvalidModel(format!(
                    "{what}: body {} is not a one-sphere body (bonds join single spheres)",
                    id.0
                )));
            }
        }
        if a == b {
            return Err(DemError::InvalidModel(format!(
                "{what}: a body cannot be bonded to itself"
            )));
        }
        let len = (self.position(b) - self.position(a)).norm();
        require_positive(format!("{what}.rest_length_m"), len)?;
        self.bonds.push(a, b, len, params);
        self.structure_dirty = true;
        self.forces_valid = false;
        Ok(self.bonds.len() - 1)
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
        let est = self.estimate_time_step();
        self.dt_s = match self.params.time_step {
            TimeStep::Auto => est.default_s,
            TimeStep::Fixed(dt) => {
                if dt > est.stable_bound_s {
                    return Err(DemError::TimeStepTooLarge {
                        dt_s: dt,
                        bound_s: est.stable_bound_s,
                        default_s: est.default_s,
                        limiting: est.bound_mode.clone(),
                    });
                }
                dt
            }
        };
        if !self.dt_s.is_finite() {
            // No free body: any step is stable; pick the default of a world with nothing moving.
            self.dt_s = match self.params.time_step {
                TimeStep::Fixed(dt) => dt,
                TimeStep::Auto => 1e-5,
            };
        }
        self.estimate = Some(est);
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

    /// The stable bound, critical step and default step for the current model.
    pub fn estimate_time_step(&self) -> StepEstimate {
        let nm = self.materials.len();
        // Materials that grains and walls present can meet.
        let mut present = vec![false; nm];
        for &m in &self.spheres.material {
            present[m as usize] = true;
        }
        for w in &self.walls {
            present[w.material as usize] = true;
        }
        // The most mobile make of each material among free bodies, and whether a wall or a
        // body of prescribed motion (immovable for a contact) carries it.
        let mut inv_mass = vec![0.0f64; nm];
        let mut rot_inv = vec![0.0f64; nm];
        let mut fixed = vec![false; nm];
        for w in &self.walls {
            fixed[w.material as usize] = true;
        }
        for b in 0..self.bodies.len() {
            let bd = &self.bodies;
            let body_rot_inv = (0..3)
                .map(|a| bd.axis_lever[b][a].powi(2) / bd.inertia[b][a])
                .fold(0.0, f64::max);
            for s in bd.spheres(b) {
                let m = self.spheres.material[s] as usize;
                if bd.motion[b] == Motion::Free {
                    inv_mass[m] = inv_mass[m].max(bd.inv_mass[b]);
                    rot_inv[m] = rot_inv[m].max(body_rot_inv);
                } else {
                    fixed[m] = true;
                }
            }
        }
        let partners_of = |a: usize| -> Vec<Partner> {
            let mut out = Vec::new();
            for c in (0..nm).filter(|&c| present[c]) {
                let p = self.materials.pair(a as MaterialId, c as MaterialId);
                let mut kinds = Vec::new();
                if inv_mass[c] > 0.0 {
                    kinds.push((
                        format!("a free body of material {c}"),
                        inv_mass[c],
                        rot_inv[c],
                    ));
                }
                if fixed[c] {
                    kinds.push((format!("a fixed body or wall of material {c}"), 0.0, 0.0));
                }
                for (label, im, ri) in kinds {
                    out.push(Partner {
                        label,
                        kn: p.kn,
                        ks: p.ks,
                        beta_n: p.beta_n,
                        beta_s: p.beta_s,
                        inv_mass: im,
                        rot_inv: ri,
                    });
                }
            }
            out
        };
        let partners: Vec<Vec<Partner>> = (0..nm).map(partners_of).collect();
        let mut est = StepEstimator::new(self.params.design_contacts, self.params.safety);
        // Bodies of identical make give identical estimates: evaluate each make once.
        let mut seen: Vec<(u64, u64, MaterialId)> = Vec::new();
        let mut mine: Vec<Partner> = Vec::new();
        for b in 0..self.bodies.len() {
            if self.bodies.motion[b] != Motion::Free {
                continue;
            }
            let first_mat = self.spheres.material[self.bodies.sphere_start[b] as usize];
            let make = (
                self.bodies.mass[b].to_bits(),
                self.bodies.inertia[b].x.to_bits() ^ self.bodies.axis_lever[b].x.to_bits(),
                first_mat,
            );
            if seen.contains(&make) {
                continue;
            }
            if seen.len() < 64 {
                seen.push(make);
            }
            // The partners of all of the body's materials.
            mine.clear();
            let mut mats: Vec<MaterialId> = self
                .bodies
                .spheres(b)
                .map(|s| self.spheres.material[s])
                .collect();
            mats.sort_unstable();
            mats.dedup();
            for m in mats {
                mine.extend(partners[m as usize].iter().cloned());
            }
            let inertia = BodyInertia {
                mass_kg: self.bodies.mass[b],
                principal_inertia: self.bodies.inertia[b],
                axis_lever_m: self.bodies.axis_lever[b],
            };
            est.add_body(&format!("body {}", self.bodies.id[b].0), &inertia, &mine);
        }
        let mut est = est.finish();
        self.add_bond_modes(&mut est);
        est
    }

    /// Tightens the step estimate by the bonds. A bond's normal spring moves the two bond
    /// points along the line of centres: inverse mass `g = 1/ma + 1/mb`; its shear spring
    /// moves them apart sideways by translation *and* rotation of both spheres (the bond
    /// point sits at the radius r): `g = 1/ma + r_a²/Ia + 1/mb + r_b²/Ib`, 3.5 times the
    /// normal mode's for equal spheres. Each mode has `ω² = k·g` and a damping rate `c·g`;
    /// the dashpot `c = 2β·sqrt(m_eff·k)` is set with the translational `m_eff`, so a shear
    /// mode is damped at `β·sqrt(3.5)` (1.3 at β 0.7): over-damped, and the half-step
    /// scheme's limit for it is then set by the dashpot, `dt < 2/(c·g)` in the limit.
    /// The step of one mode is `stable_omega_dt(β_mode)/ω` with `β_mode = c·g/(2ω)`.
    /// Per bond, the smaller of its two modes' steps bounds a user's step. In a network the
    /// modes add: the default step takes, for each body, the sums over its bonds of `ω²` and
    /// of the damping rate (a row-sum bound of the network, tight both for one bond and for
    /// a sheet whose neighbours move in opposition), and adds the worst body's `ω²`-equivalent
    /// to the contact mode's.
    fn add_bond_modes(&self, est: &mut StepEstimate) {
        use super::timestep::mode_step;
        if self.bonds.is_empty() {
            return;
        }
        let (bd, sp) = (&self.bodies, &self.spheres);
        // A bonded body's inverse mass and its rotational mobility at the bond point r²/I
        // (bonds join one-sphere bodies: r is that sphere's radius); zero if it is not free.
        let mobility = |b: usize| -> (f64, f64) {
            if bd.motion[b] != Motion::Free {
                return (0.0, 0.0);
            }
            let r = sp.kin[bd.sphere_start[b] as usize].radius;
            (bd.inv_mass[b], r * r * bd.inv_inertia[b].max())
        };
        // Stable step of a mode of squared frequency `omega2` and damping rate `rate` (2βω).
        let step_of = |omega2: f64, rate: f64| -> f64 {
            if omega2 <= 0.0 {
                return f64::INFINITY;
            }
            let omega = omega2.sqrt();
            mode_step(omega, 0.5 * rate / omega)
        };
        // Per body: sums of its bonds' ω² and damping rates.
        let mut body_modes = vec![(0.0f64, 0.0f64); bd.len()];
        let mut worst_bound = (f64::INFINITY, 0usize);
        for k in 0..self.bonds.len() {
            let (ia, ib) = (self.index(self.bonds.a[k]), self.index(self.bonds.b[k]));
            let p = &self.bonds.params[k];
            let ((ma, ra), (mb, rb)) = (mobility(ia), mobility(ib));
            let m_eff = if ma + mb > 0.0 { 1.0 / (ma + mb) } else { 0.0 };
            let mode = |stiffness: f64, g: f64| (stiffness * g, p.dashpot(m_eff, stiffness) * g);
            let normal = mode(p.normal_stiffness_n_per_m, ma + mb);
            let shear = mode(p.shear_stiffness_n_per_m, ma + ra + mb + rb);
            let step = step_of(normal.0, normal.1).min(step_of(shear.0, shear.1));
            if step < worst_bound.0 {
                worst_bound = (step, k);
            }
            let (omega2, rate) = (normal.0.max(shear.0), normal.1.max(shear.1));
            for b in [ia, ib] {
                body_modes[b].0 += omega2;
                body_modes[b].1 += rate;
            }
        }
        if worst_bound.0 < est.stable_bound_s {
            est.stable_bound_s = worst_bound.0;
            est.bound_mode = format!("bond {}", worst_bound.1);
        }
        let bond_step = body_modes
            .iter()
            .map(|&(omega2, rate)| step_of(omega2, rate))
            .fold(f64::INFINITY, f64::min);
        if bond_step.is_finite() {
            est.critical_s = 1.0 / (est.critical_s.powi(-2) + bond_step.powi(-2)).sqrt();
        }
        est.default_s = est.safety * est.critical_s.min(est.stable_bound_s);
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
        self.refresh_activity();
        if self.fell_asleep {
            let n = self.spheres.len();
            self.lists.freeze_sleeping_pairs(n, &self.sphere_asleep);
            self.fell_asleep = false;
        }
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

    /// Sets the per-sphere kinematics from the body state (after bodies were added or a
    /// velocity was set).
    fn refresh_kinematics(&mut self) {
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

    /// Rebuilds the awake list, its split into force blocks, and the per-sphere sleep flags.
    fn refresh_activity(&mut self) {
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
    fn set_asleep_indices(&mut self, bodies: &[u32], asleep: bool) {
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
    fn apply_wake_requests(&mut self) {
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

    /// True if the body sleeps.
    pub fn is_asleep(&self, id: BodyId) -> bool {
        self.bodies.asleep[self.index(id)]
    }

    /// Number of awake bodies.
    pub fn awake_count(&self) -> usize {
        self.bodies.asleep.iter().filter(|a| !**a).count()
    }

    /// One pass over the awake bodies doing the parts of a step given by `pass`; when it
    /// drifts, returns how far past the rebuild trigger the worst sphere is: the largest
    /// `|x − x_build| − clearance/2` (negative while no rebuild is due), m, or for runs of
    /// free spheres a bound on it when that bound lies at or below `skip_below` (which the
    /// caller's rebuild test cannot reach: the decision is the same, see [`TriggerBound`]).
    fn body_pass(&mut self, pass: BodyPass, team: &Team, skip_below: f64) -> DemResult<f64> {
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
        let (excess, moved2) = if nblocks <= 1 || awake.len() < 2 * super::parallel::MIN_TASK_LEN {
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
            let last = k + 1 == steps;
            self.apply_wake_requests();
            self.refresh_activity();
            let pass = if last {
                BodyPass::CLOSE
            } else {
                BodyPass::CLOSE_OPEN
            };
            excess = self.body_pass(pass, team, skip_below(self.wall_travel_m))?;
        }
        Ok(())
    }

    // ----- accessors -------------------------------------------------------------------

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

    /// Re-orders bodies (and their spheres) along a Morton curve of their positions so that
    /// neighbours sit close in memory. Body ids, contact history and forces are kept.
    pub fn sort_bodies_spatially(&mut self) {
        let nb = self.bodies.len();
        if nb < 2 {
            return;
        }
        let (pairs, walls) = self.lists.export_history();
        let cell = 2.0
            * self
                .spheres
                .kin
                .iter()
                .map(|k| k.radius)
                .fold(f64::INFINITY, f64::min);
        let lo = self
            .bodies
            .com
            .iter()
            .fold(Vec3::repeat(f64::INFINITY), |a, x| a.inf(x));
        let morton = |x: &Vec3| -> u64 {
            let spread = |v: u64| {
                let mut v = v & 0x1F_FFFF;
                v = (v | (v << 32)) & 0x1F_0000_0000_FFFF;
                v = (v | (v << 16)) & 0x1F_0000_FF00_00FF;
                v = (v | (v << 8)) & 0x100F_00F0_0F00_F00F;
                v = (v | (v << 4)) & 0x10C3_0C30_C30C_30C3;
                v = (v | (v << 2)) & 0x1249_2492_4924_9249;
                v
            };
            let c = |a: f64| (a / cell).clamp(0.0, 2_097_151.0) as u64;
            let d = x - lo;
            spread(c(d.x)) | (spread(c(d.y)) << 1) | (spread(c(d.z)) << 2)
        };
        let mut order: Vec<usize> = (0..nb).collect();
        order.sort_by_key(|&b| (morton(&self.bodies.com[b]), b));
        let old = std::mem::take(&mut self.bodies);
        let old_sp = std::mem::take(&mut self.spheres);
        let mut sphere_map = vec![0u32; old_sp.len()];
        let old_bond = (
            std::mem::take(&mut self.bond_force),
            std::mem::take(&mut self.bond_torque),
        );
        let mut bd = Bodies::default();
        let mut sp = Spheres::default();
        bd.sphere_start.push(0);
        for (new_b, &b) in order.iter().enumerate() {
            bd.com.push(old.com[b]);
            bd.vel.push(old.vel[b]);
            bd.ang_mom.push(old.ang_mom[b]);
            bd.omega.push(old.omega[b]);
            bd.orient.push(old.orient[b]);
            bd.mass.push(old.mass[b]);
            bd.inv_mass.push(old.inv_mass[b]);
            bd.inertia.push(old.inertia[b]);
            bd.inv_inertia.push(old.inv_inertia[b]);
            bd.force.push(old.force[b]);
            bd.torque.push(old.torque[b]);
            bd.applied_force.push(old.applied_force[b]);
            bd.single.push(old.single[b]);
            bd.motion.push(old.motion[b]);
            bd.bounding_radius.push(old.bounding_radius[b]);
            bd.axis_lever.push(old.axis_lever[b]);
            bd.id.push(old.id[b]);
            bd.asleep.push(old.asleep[b]);
            bd.rest_s.push(old.rest_s[b]);
            self.index_of[old.id[b].0 as usize] = new_b as u32;
            if let (Some(f), Some(t)) = (old_bond.0.get(b), old_bond.1.get(b)) {
                self.bond_force.push(*f);
                self.bond_torque.push(*t);
            }
            for s in old.spheres(b) {
                sphere_map[s] = sp.len() as u32;
                sp.kin.push(old_sp.kin[s]);
                sp.body.push(new_b as u32);
                sp.offset.push(old_sp.offset[s]);
                sp.material.push(old_sp.material[s]);
                sp.collision_group.push(old_sp.collision_group[s]);
            }
            bd.sphere_start.push(sp.len() as u32);
        }
        self.bodies = bd;
        self.spheres = sp;
        let pairs: Vec<_> = pairs
            .iter()
            .map(|&(a, b, xi)| (sphere_map[a as usize], sphere_map[b as usize], xi))
            .collect();
        let walls: Vec<_> = walls
            .iter()
            .map(|&(s, w, xi)| (sphere_map[s as usize], w, xi))
            .collect();
        self.levels = LevelSet::new(&self.spheres.kin);
        self.lists
            .install_history(self.spheres.len(), &self.levels, &pairs, &walls);
        self.needs_rebuild = true;
        self.pos_at_build.clear();
        self.sums.set_blocks(&self.bodies.sphere_start);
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
