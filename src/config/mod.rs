//! The landing configuration, read from YAML (`config/paper_disc.yaml` is the paper's base
//! case; `config/landing_default.yaml` documents every key). Every field has a default, so a
//! file names only what it changes. Unknown keys are refused, and out-of-range values are
//! refused with the key's path (`bed.fine.r1_min_m`), before anything is built.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::dem::{Material, SleepParams};

pub mod touchdown;
pub mod triaxial;
pub use touchdown::{Touchdown, TouchdownConfig};
pub use triaxial::TriaxialConfig;

/// A configuration that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// Not valid YAML, an unknown key, or a value of the wrong type.
    #[error("{origin}: {message}")]
    Parse {
        /// File name or `<text>`.
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A value outside its range.
    #[error("{key} = {value}: {requirement}")]
    Invalid {
        /// Dotted path of the key.
        key: String,
        /// The value given.
        value: String,
        /// What it must satisfy.
        requirement: String,
    },
}

pub(crate) fn invalid(key: &str, value: impl std::fmt::Display, requirement: &str) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        requirement: requirement.to_string(),
    }
}

pub(crate) fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must be finite and > 0"))
    }
}

pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, v, what))
    }
}

/// Checks a material of a configuration: its fields by the engine's rules
/// ([`Material::validate_at`]), the errors named by the key `at`, and its name, which is the
/// material's role (`role`): a file may leave it out or give that.
pub(crate) fn validate_material(m: &Material, at: &str, role: &str) -> Result<(), ConfigError> {
    if !(m.name.is_empty() || m.name == role) {
        return Err(invalid(
            &format!("{at}.name"),
            &m.name,
            &format!("the material is named by its role: leave the key out or write \"{role}\""),
        ));
    }
    m.validate_at(at).map_err(|e| match e {
        crate::dem::DemError::InvalidParameter {
            name,
            value,
            requirement,
        } => invalid(&name, value, &requirement),
        other => invalid(at, "?", &other.to_string()),
    })
}

/// Gives a material left unnamed in a file its role's name.
pub(crate) fn name_material(m: &mut Material, role: &str) {
    if m.name.is_empty() {
        m.name = role.into();
    }
}

/// The fine upper layer: the dust that is raised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FineLayerConfig {
    /// Smallest circumscribed radius R1 of a grain, m.
    pub r1_min_m: f64,
    /// Largest R1, m (uniform between).
    pub r1_max_m: f64,
    /// Settled thickness aimed at, m.
    pub depth_m: f64,
    /// Clump shapes, in equal proportion (names in the shape library).
    pub shapes: Vec<String>,
}

impl Default for FineLayerConfig {
    fn default() -> Self {
        FineLayerConfig {
            r1_min_m: 2.5e-3,
            r1_max_m: 3.0e-3,
            depth_m: 0.015,
            shapes: vec![
                "angular".into(),
                "sub-angular".into(),
                "elongated".into(),
                "sub-rounded".into(),
            ],
        }
    }
}

/// The coarse lower layer, which carries the contact forces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoarseLayerConfig {
    /// Grain size over the fine layer's (the paper: 3).
    pub size_ratio: f64,
    /// Settled thickness aimed at, m.
    pub depth_m: f64,
    /// Clump shapes, in equal proportion.
    pub shapes: Vec<String>,
}

impl Default for CoarseLayerConfig {
    fn default() -> Self {
        CoarseLayerConfig {
            size_ratio: 3.0,
            depth_m: 0.03,
            shapes: FineLayerConfig::default().shapes,
        }
    }
}

/// When the settling of the bed counts as done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SettleConfig {
    /// At rest once the kinetic energy is below this fraction of the potential energy the
    /// grains have released since they were placed.
    pub kinetic_energy_ratio: f64,
    /// Give up (an error) after this much simulated time, s.
    pub max_time_s: f64,
}

impl Default for SettleConfig {
    fn default() -> Self {
        SettleConfig {
            kinetic_energy_ratio: 1e-6,
            max_time_s: 3.0,
        }
    }
}

/// The regolith bed: a square trough with two layers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BedConfig {
    /// Inner side of the square trough, in lander disc diameters.
    pub width_lander_diameters: f64,
    /// Upper layer.
    pub fine: FineLayerConfig,
    /// Lower layer.
    pub coarse: CoarseLayerConfig,
    /// Placement seed.
    pub seed: u64,
    /// Rest criterion.
    pub settle: SettleConfig,
    /// A shape library (YAML) to use instead of the built-in four shapes.
    pub shapes_file: Option<PathBuf>,
}

impl Default for BedConfig {
    fn default() -> Self {
        BedConfig {
            width_lander_diameters: 2.5,
            fine: FineLayerConfig::default(),
            coarse: CoarseLayerConfig::default(),
            seed: 1,
            settle: SettleConfig::default(),
            shapes_file: None,
        }
    }
}

/// The lander: a disc of spheres (the paper's section 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LanderConfig {
    /// Disc diameter, m.
    pub disc_diameter_m: f64,
    /// Diameter of the spheres it is built of, m.
    pub sphere_diameter_m: f64,
    /// Material (named `lander`).
    pub material: Material,
}

impl Default for LanderConfig {
    /// 0.15 m disc of 0.02 m spheres, 25 000 kg/m³, 1e6 N/m, μ = 0.7.
    fn default() -> Self {
        LanderConfig {
            disc_diameter_m: 0.15,
            sphere_diameter_m: 0.02,
            material: Material {
                name: "lander".into(),
                density_kg_per_m3: 25_000.0,
                normal_stiffness_n_per_m: 1e6,
                tangential_stiffness_n_per_m: 1e6,
                friction_coefficient: 0.7,
                normal_damping_ratio: 0.7,
                tangential_damping_ratio: 0.7,
                rolling_friction_coefficient: 0.0,
                rolling_damping_ratio: 0.0,
            },
        }
    }
}

/// What the prediction records and when it stops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictionConfig {
    /// Stop at this time after first contact at the latest, s.
    pub horizon_s: f64,
    /// Time between samples of the statistics, s.
    pub sample_interval_s: f64,
    /// The dust is back down when, after its peak, the levitated count is at or under
    /// `max(end_count, end_fraction × peak count)`.
    pub end_count: usize,
    /// See `end_count`.
    pub end_fraction: f64,
    /// Height bands of the histograms, m.
    pub height_band_m: f64,
    /// Instants of the count-per-height snapshots (besides the one at peak count), s; those
    /// after the run has ended are left out.
    pub snapshot_times_s: Vec<f64>,
}

impl Default for PredictionConfig {
    fn default() -> Self {
        PredictionConfig {
            horizon_s: 1.5,
            sample_interval_s: 2e-3,
            end_count: 2,
            end_fraction: 0.05,
            height_band_m: 0.01,
            snapshot_times_s: vec![0.05, 0.1, 0.2, 0.3],
        }
    }
}

/// Numerical choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NumericsConfig {
    /// A fixed time step, s (default: the engine's safe default).
    pub time_step_s: Option<f64>,
    /// Verlet skin, m (default: a fifth of the fine layer's smallest R1). A wider skin means
    /// fewer neighbour rebuilds and longer lists; grains thrown at a metre per second favour a
    /// wide one.
    pub skin_m: Option<f64>,
    /// Sleeping of grains at rest during the landing.
    pub sleep: SleepParams,
    /// Threads (default: all cores).
    pub threads: Option<usize>,
}

impl Default for NumericsConfig {
    fn default() -> Self {
        NumericsConfig {
            time_step_s: None,
            skin_m: None,
            sleep: SleepParams {
                enabled: true,
                ..SleepParams::default()
            },
            threads: None,
        }
    }
}

/// Everything a landing prediction is made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LandingConfig {
    /// Gravitational acceleration (downward), m/s². The Moon: 1.62; the paper used 1.68.
    pub gravity_mps2: f64,
    /// Dust material (named `dust`).
    pub dust: Material,
    /// The bed.
    pub bed: BedConfig,
    /// The lander.
    pub lander: LanderConfig,
    /// The touchdown (overridden per prediction by the caller).
    pub touchdown: TouchdownConfig,
    /// Outputs.
    pub prediction: PredictionConfig,
    /// Numerics.
    pub numerics: NumericsConfig,
    /// Where settled beds are cached (default: `$LUNAR_DUST_CACHE`, else the user cache
    /// directory `…/lunar-dust`); relative to the configuration file.
    pub cache_dir: Option<PathBuf>,
}

impl Default for LandingConfig {
    fn default() -> Self {
        LandingConfig {
            gravity_mps2: 1.62,
            dust: Material::default(),
            bed: BedConfig::default(),
            lander: LanderConfig::default(),
            touchdown: TouchdownConfig::default(),
            prediction: PredictionConfig::default(),
            numerics: NumericsConfig::default(),
            cache_dir: None,
        }
    }
}

/// Deserializes YAML; unknown keys and wrong types are a [`ConfigError::Parse`] naming
/// `origin` (with the parser's line and column).
pub fn parse_yaml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
) -> Result<T, ConfigError> {
    serde_saphyr::from_str(text).map_err(|e| ConfigError::Parse {
        origin: origin.to_string(),
        message: e.to_string(),
    })
}

/// Reads a configuration file.
pub fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        path: path.display().to_string(),
        source: e,
    })
}

impl LandingConfig {
    /// Parses YAML (`origin` names it in errors) and validates it.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let mut cfg: LandingConfig = parse_yaml(text, origin)?;
        name_material(&mut cfg.dust, "dust");
        name_material(&mut cfg.lander.material, "lander");
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and validates a YAML file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let mut cfg = Self::from_yaml(&read_text(path)?, &path.display().to_string())?;
        // Relative paths in a file are relative to the file.
        let base = path.parent().unwrap_or(Path::new("."));
        if let Some(f) = &cfg.bed.shapes_file {
            if f.is_relative() {
                cfg.bed.shapes_file = Some(base.join(f));
            }
        }
        if let Some(d) = &cfg.cache_dir {
            if d.is_relative() {
                cfg.cache_dir = Some(base.join(d));
            }
        }
        Ok(cfg)
    }

    /// Checks every range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "gravity_mps2",
            self.gravity_mps2,
            1e-3,
            100.0,
            "must lie in [0.001, 100] m/s^2",
        )?;
        validate_material(&self.dust, "dust", "dust")?;
        validate_material(&self.lander.material, "lander.material", "lander")?;
        let b = &self.bed;
        in_range(
            "bed.width_lander_diameters",
            b.width_lander_diameters,
            1.2,
            20.0,
            "must lie in [1.2, 20]",
        )?;
        positive("bed.fine.r1_min_m", b.fine.r1_min_m)?;
        positive("bed.fine.r1_max_m", b.fine.r1_max_m)?;
        if b.fine.r1_max_m < b.fine.r1_min_m {
            return Err(invalid(
                "bed.fine.r1_max_m",
                b.fine.r1_max_m,
                "must be >= bed.fine.r1_min_m",
            ));
        }
        positive("bed.fine.depth_m", b.fine.depth_m)?;
        in_range(
            "bed.coarse.size_ratio",
            b.coarse.size_ratio,
            1.0,
            10.0,
            "must lie in [1, 10]",
        )?;
        positive("bed.coarse.depth_m", b.coarse.depth_m)?;
        if b.fine.shapes.is_empty() {
            return Err(invalid("bed.fine.shapes", "[]", "needs at least one shape"));
        }
        if b.coarse.shapes.is_empty() {
            return Err(invalid(
                "bed.coarse.shapes",
                "[]",
                "needs at least one shape",
            ));
        }
        in_range(
            "bed.settle.kinetic_energy_ratio",
            b.settle.kinetic_energy_ratio,
            1e-12,
            0.1,
            "must lie in [1e-12, 0.1]",
        )?;
        positive("bed.settle.max_time_s", b.settle.max_time_s)?;
        let l = &self.lander;
        positive("lander.disc_diameter_m", l.disc_diameter_m)?;
        positive("lander.sphere_diameter_m", l.sphere_diameter_m)?;
        if l.sphere_diameter_m > l.disc_diameter_m {
            return Err(invalid(
                "lander.sphere_diameter_m",
                l.sphere_diameter_m,
                "must not exceed lander.disc_diameter_m",
            ));
        }
        let t = &self.touchdown;
        positive("touchdown.max_speed_mps", t.max_speed_mps)?;
        in_range(
            "touchdown.max_angle_deg",
            t.max_angle_deg,
            0.0,
            89.0,
            "must lie in [0, 89]",
        )?;
        in_range(
            "touchdown.max_tilt_deg",
            t.max_tilt_deg,
            0.0,
            89.0,
            "must lie in [0, 89]",
        )?;
        let p = &self.prediction;
        positive("prediction.horizon_s", p.horizon_s)?;
        positive("prediction.sample_interval_s", p.sample_interval_s)?;
        if p.sample_interval_s > p.horizon_s {
            return Err(invalid(
                "prediction.sample_interval_s",
                p.sample_interval_s,
                "must not exceed prediction.horizon_s",
            ));
        }
        positive("prediction.height_band_m", p.height_band_m)?;
        in_range(
            "prediction.end_fraction",
            p.end_fraction,
            0.0,
            0.9,
            "must lie in [0, 0.9]",
        )?;
        for (i, s) in p.snapshot_times_s.iter().enumerate() {
            // Instants past the end of a run are simply not reached.
            in_range(
                &format!("prediction.snapshot_times_s[{i}]"),
                *s,
                0.0,
                1e3,
                "must lie in [0, 1000] s",
            )?;
        }
        if let Some(dt) = self.numerics.time_step_s {
            positive("numerics.time_step_s", dt)?;
        }
        if let Some(s) = self.numerics.skin_m {
            positive("numerics.skin_m", s)?;
        }
        if let Some(n) = self.numerics.threads {
            if n == 0 || n > 1024 {
                return Err(invalid("numerics.threads", n, "must lie in [1, 1024]"));
            }
        }
        self.numerics.sleep.validate().map_err(|e| match e {
            crate::dem::DemError::InvalidParameter {
                name,
                value,
                requirement,
            } => invalid(&format!("numerics.{name}"), value, &requirement),
            other => invalid("numerics.sleep", "?", &other.to_string()),
        })?;
        // The touchdown given in the file is an input like any other.
        Touchdown::from_config(t).validate(t)?;
        Ok(())
    }
}
