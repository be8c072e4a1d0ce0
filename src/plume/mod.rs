//! The exhaust plume of a lander's engines, as a pure library: the gas field and the loading it
//! puts on the surface ([`gas`]), the drag the gas exerts on a grain ([`drag`]), the soil it
//! blows ([`soil`]: sizes, density against depth), Metzger's erosion law ([`erosion`]), the
//! steady surface field and the onset of erosion ([`steady`]), the erosion over a descent
//! ([`descent`]), the wall jet near the surface ([`wall_jet`]), the eroded mass as parcels of
//! real dust sizes flown through the gas ([`ejecta`]), and the configurations of real landers
//! ([`config`]).
//!
//! The field is quasi-steady and one-way coupled: it is an analytic function of the engines'
//! state at an instant, the grains do not change it. The gas and the drag are plain `f64` and
//! [`Vec3`](crate::dem::Vec3), `Send + Sync`, and allocate nothing per query, so a DEM force
//! pass can call [`gas::Plume::gas_at`] and [`drag::drag_force_n`] once per grain. The engine
//! ([`crate::dem`]) does not depend on this module; this module uses only the engine's vector type.
//!
//! `docs/plume.md` gives every formula with its source, its range of validity, and what is
//! derived here rather than published.
//!
//! ```
//! use lunar_dust::dem::Vec3;
//! use lunar_dust::plume::drag::{DragLaw, Sphere, drag_force_n};
//! use lunar_dust::plume::gas::{Engine, Plume};
//!
//! let plume = Plume::new(&[Engine::illustrative(Vec3::new(0.0, 0.0, 10.0), 13_000.0)]).unwrap();
//! let p0 = plume.surface_at(0.0, 0.0).unwrap().pressure_pa;
//! assert!(p0 > 100.0 && p0 < 1.0e4, "centreline wall pressure {p0} Pa");
//! let gas = plume.gas_at(Vec3::new(3.0, 0.0, 0.05)).unwrap();
//! let grain = Sphere { diameter_m: 70e-6, temperature_k: 250.0 };
//! let force = drag_force_n(DragLaw::Loth2008, &gas, &grain, Vec3::zeros()).unwrap();
//! assert!(force.x > 0.0, "the gas pushes the grain outward");
//! ```

pub mod config;
pub mod descent;
pub mod drag;
pub mod ejecta;
pub mod erosion;
pub mod gas;
pub mod soil;
pub mod steady;
pub mod wall_jet;

#[cfg(test)]
mod drag_tests;
#[cfg(test)]
mod ejecta_tests;
#[cfg(test)]
mod gas_tests;
#[cfg(test)]
mod soil_tests;
#[cfg(test)]
mod steady_tests;
