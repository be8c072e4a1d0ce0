//! The discrete-element engine: rigid clumps of spheres, walls, the linear spring–dashpot
//! contact law with no tension and Coulomb slip, cell-list neighbour search and a fixed-step
//! velocity-Verlet integrator with exact-per-axis rotation.
//!
//! The engine knows nothing of scenarios, ROS or MCAP: it takes bodies and walls and advances
//! them. Every concept is one small module (rapier's layout; LAMMPS' one-style-per-law):
//!
//! | module | concept |
//! |---|---|
//! | [`material`] | contact materials, mixing rule |
//! | [`shape`] | clump templates, union mass properties |
//! | [`body`] | body and sphere arrays, motion kinds, collision groups |
//! | [`bond`] | bonds between spheres (a flexible membrane) |
//! | [`wall`] | planes, boxes, cylinders, prescribed motion |
//! | [`contact`] | the force law |
//! | [`lanes`] | one law, evaluated one or four contacts at a time |
//! | [`grid`], [`neighbor`] | cell lists, Verlet lists, contact history |
//! | [`forces`] | force passes over the lists |
//! | [`integrate`] | translation and rotation |
//! | [`timestep`] | stable bound and default step |
//! | [`activity`] | sleeping and waking |
//! | [`world`] | the step pipeline |
//! | [`parallel`] | the thread team of a run, disjoint writes, fixed-order sums |
//! | [`checkpoint`] | save / load with contact history |

pub mod activity;
pub mod body;
pub mod bond;
pub mod checkpoint;
pub mod contact;
pub mod error;
pub mod forces;
pub mod grid;
pub mod integrate;
pub mod lanes;
pub mod material;
pub mod neighbor;
pub mod parallel;
pub mod shape;
pub mod timestep;
pub mod wall;
pub mod world;

/// 3-vector of f64 (SI units).
pub type Vec3 = nalgebra::Vector3<f64>;

pub use activity::SleepParams;
pub use body::{BodyId, BodyInit, Motion};
pub use bond::BondParams;
pub use contact::NormalDashpot;
pub use error::{DemError, DemResult};
pub use material::{Material, MaterialId};
pub use shape::{ClumpTemplate, ScaledClump, ShapeLibrary, UnitShape};
pub use timestep::StepEstimate;
pub use wall::{Wall, WallShape};
pub use world::{Counters, TimeStep, World, WorldParams};
