//! The discrete-element engine: rigid clumps of spheres, walls, the linear spring–dashpot
//! contact law with no tension and Coulomb slip, cell-list neighbour search and a fixed-step
//! velocity-Verlet integrator with exact-per-axis rotation.
//!
//! The engine knows nothing of scenarios, ROS or MCAP: it takes bodies and walls and advances
//! them. Every concept is one module, a folder of files by layer where it has layers (rapier's
//! layout; LAMMPS' one-style-per-law):
//!
//! | module | concept |
//! |---|---|
//! | [`vector`] | the vector type [`Vec3`] and its small helpers (a leaf) |
//! | [`error`] | the engine's error type and parameter checks |
//! | [`material`] | contact materials, mixing rule |
//! | [`shape`] | clump templates, union mass properties |
//! | [`body`] | body and sphere arrays, motion kinds, collision groups |
//! | [`bond`] | bonds between spheres (a flexible membrane) |
//! | [`wall`] | planes, boxes, cylinders, prescribed motion |
//! | [`contact`] | the force law |
//! | [`lanes`] | one law, evaluated one or several contacts at a time |
//! | [`grid`], [`neighbor`] | cell lists, Verlet lists, contact history |
//! | [`forces`] | the force pass, its fixed-order sums, phase-1 scan, law in lanes, dispatch |
//! | [`integrate`] | translation and rotation of one body or a run of spheres |
//! | [`timestep`] | stable bound and default step: the rules of a world's estimate (`world/time_step.rs`) |
//! | [`activity`] | sleeping and waking: the thresholds (a world's sleep states: `world/activity.rs`) |
//! | [`world`] | the world's type and building, step pipeline, body pass, re-ordering |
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
pub mod vector;
pub mod wall;
pub mod world;

pub use activity::SleepParams;
pub use body::{BodyId, BodyInit, Motion};
pub use bond::BondParams;
pub use contact::NormalDashpot;
pub use error::{DemError, DemResult};
pub use material::{Material, MaterialId};
pub use shape::{ClumpTemplate, ScaledClump, ShapeLibrary, UnitShape};
pub use timestep::{StepEstimate, TimeStep};
pub use vector::Vec3;
pub use wall::{Wall, WallShape};
pub use world::{Counters, World, WorldParams};
