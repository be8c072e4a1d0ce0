//! Rigid bodies (clumps of spheres) and their spheres, stored as structure-of-arrays.
//!
//! A body's spheres are contiguous (`sphere_start[b]..sphere_start[b+1]`). A one-sphere clump
//! centred on its centre of mass is flagged `single`: its sphere sits at the body position and
//! its isotropic inertia needs no orientation update, so plain spheres cost no more than in a
//! sphere-only code.

use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

use super::Vec3;
use super::material::MaterialId;

/// How a body moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Motion {
    /// Integrated from the forces on it (a grain, a falling lander).
    #[default]
    Free,
    /// Moves at a prescribed velocity and angular velocity whatever the forces (a platen, a
    /// fixed obstacle); counts as infinitely heavy in contacts. The forces on it are recorded.
    Prescribed,
}

/// Identifies a body for the whole life of a world (stable across re-ordering).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct BodyId(pub u32);

/// Initial state of a body being added.
#[derive(Clone, Copy, Debug)]
pub struct BodyInit {
    /// Centre of mass, m.
    pub position_m: Vec3,
    /// Rotation of the template (or sphere list) frame into the world.
    pub orientation: UnitQuaternion<f64>,
    /// Velocity, m/s (the prescribed one for a prescribed body).
    pub velocity_mps: Vec3,
    /// Angular velocity, world frame, rad/s.
    pub angular_velocity_radps: Vec3,
    /// Free or prescribed.
    pub motion: Motion,
    /// Bodies sharing a non-zero collision group never touch each other (the overlapping
    /// spheres of a bonded membrane); 0 touches everything.
    pub collision_group: u32,
}

impl BodyInit {
    /// A free body at rest at `position_m` with the template's orientation.
    pub fn at(position_m: Vec3) -> Self {
        BodyInit {
            position_m,
            orientation: UnitQuaternion::identity(),
            velocity_mps: Vec3::zeros(),
            angular_velocity_radps: Vec3::zeros(),
            motion: Motion::Free,
            collision_group: 0,
        }
    }
}

/// Body arrays.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Bodies {
    /// Centre of mass, m.
    pub com: Vec<Vec3>,
    /// Velocity, m/s.
    pub vel: Vec<Vec3>,
    /// Angular momentum about the centre of mass, world frame, kg·m²/s.
    pub ang_mom: Vec<Vec3>,
    /// Angular velocity, world frame, rad/s.
    pub omega: Vec<Vec3>,
    /// Orientation, body (principal) frame → world.
    pub orient: Vec<UnitQuaternion<f64>>,
    /// Mass, kg.
    pub mass: Vec<f64>,
    /// 1/mass for free bodies, 0 for prescribed ones.
    pub inv_mass: Vec<f64>,
    /// Principal moments, kg·m².
    pub inertia: Vec<Vec3>,
    /// Reciprocal principal moments (0 for prescribed bodies).
    pub inv_inertia: Vec<Vec3>,
    /// Total force of the last force pass (contacts + gravity + applied), N.
    pub force: Vec<Vec3>,
    /// Total torque of the last force pass about the centre of mass, N·m.
    pub torque: Vec<Vec3>,
    /// Constant force applied by the user (a membrane load, a thrust), N.
    pub applied_force: Vec<Vec3>,
    /// First sphere of each body (len = bodies + 1).
    pub sphere_start: Vec<u32>,
    /// One centred sphere.
    pub single: Vec<bool>,
    /// Free or prescribed.
    pub motion: Vec<Motion>,
    /// Distance from the centre of mass to the farthest sphere surface, m.
    pub bounding_radius: Vec<f64>,
    /// Largest distance of a sphere surface from each principal axis, m.
    pub axis_lever: Vec<Vec3>,
    /// Stable id of the body at each index.
    pub id: Vec<BodyId>,
    /// Sleeping (not integrated; see [`super::activity`]).
    pub asleep: Vec<bool>,
    /// How long the body has been at rest, s.
    pub rest_s: Vec<f64>,
}

impl Bodies {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.com.len()
    }

    /// True if there are none.
    pub fn is_empty(&self) -> bool {
        self.com.is_empty()
    }

    /// Spheres of body `b`.
    #[inline(always)]
    pub fn spheres(&self, b: usize) -> std::ops::Range<usize> {
        self.sphere_start[b] as usize..self.sphere_start[b + 1] as usize
    }
}

/// What the force pass needs of a sphere, packed so that a partner costs one or two cache
/// lines: centre, radius, velocity of the centre and angular velocity of its body (both at the
/// half step while forces are evaluated). The velocity of any material point `c` of the
/// sphere's body is `vel + omega × (c − pos)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct SphereKin {
    /// Centre, world frame, m.
    pub pos: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Velocity of the centre, m/s.
    pub vel: Vec3,
    /// Angular velocity of the body, world frame, rad/s.
    pub omega: Vec3,
    /// Inverse mass of the body (0 for a prescribed body), 1/kg: sets the dashpots.
    pub inv_mass: f64,
}

/// Sphere arrays.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Spheres {
    /// Centre, radius and velocities.
    pub kin: Vec<SphereKin>,
    /// Owning body index.
    pub body: Vec<u32>,
    /// Centre in the body frame relative to the centre of mass, m.
    pub offset: Vec<Vec3>,
    /// Contact material.
    pub material: Vec<MaterialId>,
    /// Collision group of the owning body (see [`BodyInit::collision_group`]).
    pub collision_group: Vec<u32>,
}

impl Spheres {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.kin.len()
    }

    /// True if there are none.
    pub fn is_empty(&self) -> bool {
        self.kin.is_empty()
    }

    /// Centre of sphere `i`, m.
    #[inline(always)]
    pub fn pos(&self, i: usize) -> Vec3 {
        self.kin[i].pos
    }

    /// Radius of sphere `i`, m.
    #[inline(always)]
    pub fn radius(&self, i: usize) -> f64 {
        self.kin[i].radius
    }
}
