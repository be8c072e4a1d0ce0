//! A plume study's configuration (`config/plume_*.yaml`): the lander's engines, the soil and
//! the numerics of the surface grid.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::gas::{Engine, PowerLawViscosity};
use super::soil::Soil;
use crate::dem::Vec3;

/// A configuration that cannot be used; the message names the key.
#[derive(Debug, thiserror::Error)]
pub enum PlumeConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The YAML does not parse into a configuration.
    #[error("{origin}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// The parser's message (it names the line and the key).
        message: String,
    },
    /// A value out of its range.
    #[error("{origin}: {key} = {value}: {requirement}")]
    Invalid {
        /// The file.
        origin: String,
        /// The key, dotted.
        key: String,
        /// Its value.
        value: String,
        /// What it must be.
        requirement: String,
    },
}

/// One engine of the lander, in the lander's body frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// Centre of the nozzle exit relative to the lander's plume reference point (the point whose
    /// height above the surface is the plume's altitude), body frame, m.
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Exhaust direction in the body frame (normalised on use).
    #[serde(default = "down")]
    pub axis: [f64; 3],
    /// This engine's share of the lander's total thrust (the shares are normalised).
    #[serde(default = "one")]
    pub thrust_share: f64,
    /// Radius of the nozzle exit, m.
    pub exit_radius_m: f64,
    /// Mach number at the exit.
    pub exit_mach: f64,
    /// Ratio of specific heats of the exhaust.
    pub gamma: f64,
    /// Chamber (stagnation) temperature, K.
    pub stagnation_temperature_k: f64,
    /// Mean molar mass of the exhaust, kg/mol.
    pub molar_mass_kg_per_mol: f64,
    /// Viscosity at `viscosity_reference_temperature_k`, Pa s.
    pub viscosity_reference_pa_s: f64,
    /// K.
    pub viscosity_reference_temperature_k: f64,
    /// Exponent of the power law `mu = mu_ref (T / T_ref)^omega`.
    pub viscosity_exponent: f64,
}

fn down() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}
fn one() -> f64 {
    1.0
}

/// The lander, as the plume needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LanderPlumeConfig {
    /// What it is (reports).
    pub name: String,
    /// Mass near touchdown, kg (its lunar weight is the default thrust: a hover).
    pub mass_kg: f64,
    /// Largest thrust accepted, N (inputs above it are refused).
    pub max_thrust_n: f64,
    /// Height of the plume reference point above the footpads' soles, m: the altitude of the
    /// reference point at touchdown.
    pub reference_above_footpads_m: f64,
    /// The engines.
    pub engines: Vec<EngineConfig>,
}

/// The numerics of the steady state's surface grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlumeNumerics {
    /// Radial cells (geometric, from `inner_radius_altitudes` to `outer_radius_altitudes` times
    /// the altitude, about the stagnation point).
    pub radial_cells: usize,
    /// Azimuthal sectors.
    pub sectors: usize,
    /// Innermost cell edge, in altitudes (inside it, the stagnation pressure).
    pub inner_radius_altitudes: f64,
    /// Outermost cell edge, in altitudes.
    pub outer_radius_altitudes: f64,
}

impl Default for PlumeNumerics {
    fn default() -> Self {
        Self {
            radial_cells: 160,
            sectors: 8,
            inner_radius_altitudes: 1e-3,
            outer_radius_altitudes: 40.0,
        }
    }
}

/// The descent `lunar-dust descend` integrates: vertical, at constant speed and at the lunar
/// weight's thrust, from above the onset of erosion to engine cut-off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlumeDescent {
    /// Nozzle-exit altitude where the integration starts, m.
    pub start_altitude_m: f64,
    /// Descent speed, m/s.
    pub descent_speed_mps: f64,
    /// Nozzle-exit altitude at engine cut-off, m.
    pub cutoff_altitude_m: f64,
    /// Time step, s.
    #[serde(default = "tenth")]
    pub step_s: f64,
    /// The eroded depth is reported as its mean between these distances from the point under
    /// the nozzle, m (where an observation measured it).
    #[serde(default)]
    pub depth_band_m: Option<[f64; 2]>,
    /// The ejecta are followed at powered steps at least this far apart, s.
    #[serde(default = "one")]
    pub ejecta_every_s: f64,
}

fn tenth() -> f64 {
    0.1
}

/// A plume study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlumeConfig {
    /// Gravity, m/s^2.
    #[serde(default = "lunar_gravity")]
    pub gravity_mps2: f64,
    /// The lander.
    pub lander: LanderPlumeConfig,
    /// The soil.
    #[serde(default)]
    pub soil: Soil,
    /// The numerics.
    #[serde(default)]
    pub numerics: PlumeNumerics,
    /// The descent of `lunar-dust descend` (None: none configured).
    #[serde(default)]
    pub descent: Option<PlumeDescent>,
    /// How the ejecta are followed.
    #[serde(default)]
    pub ejecta: super::ejecta::EjectaNumerics,
    /// How the plume drives a DEM bed (`lunar-dust descend --with-bed`).
    #[serde(default)]
    pub bed: BedCoupling,
}

/// How the plume drives a DEM bed under the nozzle (`docs/plume.md`, "The plume on the DEM
/// bed"): numerics and the bed's place, not physics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BedCoupling {
    /// Nozzle-exit altitude from which the gas acts on the bed, m. None: the highest altitude
    /// of the descent at which the gas could wake a grain of the bed (its force on an exposed
    /// grain at rest above `wake_weight_fraction` of its weight); above it nothing moves.
    pub start_altitude_m: Option<f64>,
    /// The gas forces on the grains (and who is exposed) are recomputed this often, s.
    pub force_update_s: f64,
    /// The gas field (the plume and its wall jet) is rebuilt for the current altitude and
    /// thrust this often, s.
    pub field_update_s: f64,
    /// The crater and the grain counts are sampled this often, s.
    pub sample_s: f64,
    /// Horizontal distance of the bed's centre from the point under the nozzle, m (along x).
    pub offset_m: f64,
    /// Grains higher than this above the undisturbed surface leave the DEM (to the tracers),
    /// m. None: the bed's width.
    pub ceiling_m: Option<f64>,
    /// A sleeping grain is woken when the gas pushes it with more than this fraction of its
    /// weight (below it, a grain resting in the bed cannot move: its pivot and friction
    /// thresholds are a third of its weight and more).
    pub wake_weight_fraction: f64,
}

impl Default for BedCoupling {
    fn default() -> Self {
        Self {
            start_altitude_m: None,
            force_update_s: 0.002,
            field_update_s: 0.02,
            sample_s: 0.02,
            offset_m: 0.0,
            ceiling_m: None,
            wake_weight_fraction: 0.1,
        }
    }
}

fn lunar_gravity() -> f64 {
    1.62
}

/// The Apollo lunar module's configuration, embedded (`config/plume_apollo_lm.yaml`).
pub const APOLLO_LM_YAML: &str = include_str!("../../config/plume_apollo_lm.yaml");
/// Chang'e-4's configuration, embedded (`config/plume_change4.yaml`).
pub const CHANGE4_YAML: &str = include_str!("../../config/plume_change4.yaml");

impl PlumeConfig {
    /// Parses and validates `text` (`origin` names it in errors).
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, PlumeConfigError> {
        let cfg: Self = serde_saphyr::from_str(text).map_err(|e| PlumeConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Reads, parses and validates a file.
    pub fn load(path: &Path) -> Result<Self, PlumeConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| PlumeConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_yaml(&text, &path.display().to_string())
    }

    /// Checks every range; the error names the key.
    pub fn validate(&self, origin: &str) -> Result<(), PlumeConfigError> {
        let bad = |key: String, value: String, requirement: &str| PlumeConfigError::Invalid {
            origin: origin.to_string(),
            key,
            value,
            requirement: requirement.to_string(),
        };
        let pos = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(
                    key.to_string(),
                    v.to_string(),
                    "must be finite and > 0",
                ))
            }
        };
        pos("gravity_mps2", self.gravity_mps2)?;
        let l = &self.lander;
        pos("lander.mass_kg", l.mass_kg)?;
        pos("lander.max_thrust_n", l.max_thrust_n)?;
        if !(l.reference_above_footpads_m.is_finite() && l.reference_above_footpads_m >= 0.0) {
            return Err(bad(
                "lander.reference_above_footpads_m".into(),
                l.reference_above_footpads_m.to_string(),
                "must be finite and >= 0",
            ));
        }
        if l.engines.is_empty() {
            return Err(bad("lander.engines".into(), "[]".into(), "needs an engine"));
        }
        for (i, e) in l.engines.iter().enumerate() {
            let k = |f: &str| format!("lander.engines[{i}].{f}");
            pos(&k("thrust_share"), e.thrust_share)?;
            pos(&k("exit_radius_m"), e.exit_radius_m)?;
            pos(&k("stagnation_temperature_k"), e.stagnation_temperature_k)?;
            pos(&k("molar_mass_kg_per_mol"), e.molar_mass_kg_per_mol)?;
            pos(&k("viscosity_reference_pa_s"), e.viscosity_reference_pa_s)?;
            pos(
                &k("viscosity_reference_temperature_k"),
                e.viscosity_reference_temperature_k,
            )?;
            if !(e.exit_mach.is_finite() && e.exit_mach >= 1.0) {
                return Err(bad(k("exit_mach"), e.exit_mach.to_string(), "must be >= 1"));
            }
            if !(e.gamma.is_finite() && e.gamma > 1.0 && e.gamma < 5.0 / 3.0 + 1e-9) {
                return Err(bad(k("gamma"), e.gamma.to_string(), "must lie in (1, 5/3]"));
            }
            let a = Vec3::from(e.axis);
            if !(a.iter().all(|c| c.is_finite()) && a.norm() > 0.0) {
                return Err(bad(
                    k("axis"),
                    format!("{:?}", e.axis),
                    "must be a finite, non-zero vector",
                ));
            }
            if !e.position_m.iter().all(|c| c.is_finite()) {
                return Err(bad(
                    k("position_m"),
                    format!("{:?}", e.position_m),
                    "must be finite",
                ));
            }
        }
        self.soil.validate().map_err(|e| {
            bad(
                format!("soil.{}", e.field),
                e.value.to_string(),
                e.requirement,
            )
        })?;
        if let Some(d) = &self.descent {
            pos("descent.start_altitude_m", d.start_altitude_m)?;
            pos("descent.descent_speed_mps", d.descent_speed_mps)?;
            pos("descent.cutoff_altitude_m", d.cutoff_altitude_m)?;
            pos("descent.step_s", d.step_s)?;
            pos("descent.ejecta_every_s", d.ejecta_every_s)?;
            if d.cutoff_altitude_m >= d.start_altitude_m {
                return Err(bad(
                    "descent.cutoff_altitude_m".into(),
                    d.cutoff_altitude_m.to_string(),
                    "must be below descent.start_altitude_m",
                ));
            }
            if let Some([a, b]) = d.depth_band_m {
                if !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a) {
                    return Err(bad(
                        "descent.depth_band_m".into(),
                        format!("[{a}, {b}]"),
                        "must be two finite distances, increasing from >= 0",
                    ));
                }
            }
        }
        self.ejecta
            .check()
            .map_err(|(key, value, requirement)| bad(key, value, requirement))?;
        let b = &self.bed;
        if let Some(h) = b.start_altitude_m {
            pos("bed.start_altitude_m", h)?;
        }
        pos("bed.force_update_s", b.force_update_s)?;
        pos("bed.field_update_s", b.field_update_s)?;
        pos("bed.sample_s", b.sample_s)?;
        if let Some(c) = b.ceiling_m {
            pos("bed.ceiling_m", c)?;
        }
        if !(b.offset_m.is_finite() && b.offset_m >= 0.0) {
            return Err(bad(
                "bed.offset_m".into(),
                b.offset_m.to_string(),
                "must be finite and >= 0",
            ));
        }
        pos("bed.wake_weight_fraction", b.wake_weight_fraction)?;
        let n = &self.numerics;
        if n.radial_cells < 16 || n.sectors < 1 {
            return Err(bad(
                "numerics".into(),
                format!("radial_cells {}, sectors {}", n.radial_cells, n.sectors),
                "needs radial_cells >= 16 and sectors >= 1",
            ));
        }
        pos("numerics.inner_radius_altitudes", n.inner_radius_altitudes)?;
        if n.outer_radius_altitudes.is_nan() || n.outer_radius_altitudes <= n.inner_radius_altitudes
        {
            return Err(bad(
                "numerics.outer_radius_altitudes".into(),
                n.outer_radius_altitudes.to_string(),
                "must exceed inner_radius_altitudes",
            ));
        }
        Ok(())
    }

    /// The engines for a total `thrust_n` with the plume reference point at `altitude_m` above
    /// the surface, rotated by the lander's `attitude` (body to surface frame).
    pub fn engines(
        &self,
        altitude_m: f64,
        thrust_n: f64,
        attitude: &nalgebra::UnitQuaternion<f64>,
    ) -> Vec<Engine> {
        let shares: f64 = self.lander.engines.iter().map(|e| e.thrust_share).sum();
        self.lander
            .engines
            .iter()
            .map(|e| Engine {
                position_m: Vec3::new(0.0, 0.0, altitude_m)
                    + attitude.transform_vector(&Vec3::from(e.position_m)),
                axis: attitude.transform_vector(&Vec3::from(e.axis).normalize()),
                thrust_n: thrust_n * e.thrust_share / shares,
                exit_radius_m: e.exit_radius_m,
                exit_mach: e.exit_mach,
                gamma: e.gamma,
                stagnation_temperature_k: e.stagnation_temperature_k,
                molar_mass_kg_per_mol: e.molar_mass_kg_per_mol,
                viscosity: PowerLawViscosity {
                    reference_pa_s: e.viscosity_reference_pa_s,
                    reference_temperature_k: e.viscosity_reference_temperature_k,
                    exponent: e.viscosity_exponent,
                },
            })
            .collect()
    }

    /// The lander's lunar weight, N: the thrust of a hover or a descent at constant speed.
    pub fn hover_thrust_n(&self) -> f64 {
        self.lander.mass_kg * self.gravity_mps2
    }
}
