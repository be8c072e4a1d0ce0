//! # lunar-dust
//!
//! Predicts the dust a lander throws up when it touches down on the Moon, with a 3-D
//! discrete-element (DEM) model of the regolith: grains are rigid clumps of spheres, contacts
//! follow a linear spring–dashpot law with no tension and Coulomb slip (Lu et al., *Spacecraft
//! Engineering* 2011).
//!
//! Layers, each knowing only those above it in this list (`ARCHITECTURE.md` has the whole
//! picture):
//! - [`dem`]: the engine (bodies, contacts, bonds, walls, integration, checkpoints); it knows
//!   nothing of scenarios, ROS or MCAP;
//! - [`fsutil`]: atomic file writes;
//! - [`config`]: the YAML configurations, validated, and the [`config::Touchdown`] input;
//! - [`scenario`]: the settled bed, the lander, the triaxial test;
//! - [`stats`], [`predict`]: the levitation statistics, the predictor and the sweep;
//! - [`study`], [`atlas`]: grids of runs planned, run in shards and merged; the prediction
//!   atlas answered by interpolation;
//! - [`calibrate`]: the contact law fitted to a lab triaxial curve;
//! - [`plume`]: the exhaust plume's gas field, surface loading and drag on grains (it uses only
//!   the engine's vector type; the engine does not depend on it);
//! - [`ros`]: the ROS 2 messages and the node's rules, without DDS;
//! - `bag` (feature `bag`): ROS 2 bags in MCAP, the recorder and the replay;
//! - `node` (feature `node`): the ROS 2 node over DDS;
//! - [`bench`](mod@bench), [`report`], `plot` (feature `plots`): benchmarks, tables, figures.
//!
//! `cargo build --no-default-features` builds the engine and the predictor alone.
//!
//! ```
//! use lunar_dust::dem::{BodyInit, Material, Vec3, Wall, World, WorldParams};
//!
//! // One 1 mm grain dropped 2 mm onto a floor under lunar gravity.
//! let mut world = World::new(WorldParams::default()).unwrap();
//! let dust = world
//!     .add_material(Material {
//!         name: "dust".into(),
//!         density_kg_per_m3: 2770.0,
//!         normal_stiffness_n_per_m: 1e5,
//!         tangential_stiffness_n_per_m: 1e5,
//!         friction_coefficient: 0.3,
//!         normal_damping_ratio: 0.7,
//!         tangential_damping_ratio: 0.0,
//!         rolling_friction_coefficient: 0.0,
//!         rolling_damping_ratio: 0.0,
//!     })
//!     .unwrap();
//! world.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), dust)).unwrap();
//! let grain = world.add_sphere(1e-3, dust, BodyInit::at(Vec3::new(0.0, 0.0, 3e-3))).unwrap();
//! world.prepare().unwrap();
//! let steps = (0.2 / world.dt_s()) as u64; // 0.2 s of physical time
//! world.run(steps).unwrap();
//! let z = world.position(grain).z;
//! assert!((z - 1e-3).abs() < 1e-5, "the grain rests on the floor, z = {z}");
//! ```

#![warn(missing_docs)]

pub mod atlas;
#[cfg(feature = "bag")]
pub mod bag;
pub mod bench;
pub mod calibrate;
pub mod config;
pub mod dem;
pub mod fsutil;
#[cfg(feature = "node")]
pub mod node;
#[cfg(feature = "plots")]
pub mod plot;
pub mod plume;
pub mod predict;
pub mod report;
pub mod ros;
pub mod scenario;
pub mod stats;
pub mod study;
