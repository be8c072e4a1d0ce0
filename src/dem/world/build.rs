//! Making a world and adding to it: materials, walls, bodies (clumps and single spheres) and
//! bonds, each checked before it is stored (an error names the first bad parameter).

use std::sync::Arc;

use super::{Counters, World, WorldParams};
use crate::dem::Vec3;
use crate::dem::body::{Bodies, BodyId, BodyInit, Motion, SphereKin, Spheres};
use crate::dem::bond::{BondParams, Bonds};
use crate::dem::error::{
    DemError, DemResult, Lazy, ParamName, require_finite, require_finite_vec, require_positive,
};
use crate::dem::forces::SphereSums;
use crate::dem::material::{Material, MaterialId, MaterialTable};
use crate::dem::neighbor::{ContactLists, LevelSet};
use crate::dem::shape::ScaledClump;
use crate::dem::wall::Wall;

/// A pool of `threads` threads for a world's parallel loops.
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
            interrupt: None,
        })
    }

    /// A flag that ends a run early: when it turns true, [`World::run`] finishes the step under
    /// way and returns [`DemError::Interrupted`], the world as after that step (consistent,
    /// as if the run had been asked for fewer steps). Unset, or false, runs are unchanged to
    /// the bit: the flag is only read.
    pub fn set_interrupt(&mut self, flag: Option<Arc<std::sync::atomic::AtomicBool>>) {
        self.interrupt = flag;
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

    /// Sets every bond at rest where its bodies are now: the rest length becomes the present
    /// distance and the shear history is cleared; the stiffness stays (so the step does). A
    /// bonded membrane so conforms to a specimen that moves under it without carrying the
    /// hoop compression a thin membrane would wrinkle rather than bear.
    pub fn relax_bonds(&mut self) -> DemResult<()> {
        for k in 0..self.bonds.len() {
            let (a, b) = (self.bonds.a[k], self.bonds.b[k]);
            let len = (self.position(b) - self.position(a)).norm();
            require_positive(format!("bond[{k}].rest_length_m"), len)?;
            self.bonds.rest_length_m[k] = len;
            self.bonds.shear_m[k] = Vec3::zeros();
        }
        self.forces_valid = false;
        Ok(())
    }

    /// Makes every bond anew at rest where its bodies are now: the rest length becomes the
    /// present distance, the shear history is cleared and the parameters become `params`. A
    /// bonded boundary can so be set around a specimen that reached its state under other
    /// bonds (the step is re-estimated before the next step).
    pub fn remake_bonds(&mut self, params: BondParams) -> DemResult<()> {
        params.validate("remade bonds")?;
        self.relax_bonds()?;
        self.bonds.params.fill(params);
        self.structure_dirty = true;
        Ok(())
    }
}
