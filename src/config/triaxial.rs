//! The triaxial test configuration (`config/triaxial_paper.yaml` is the paper's lab test).
//! Every field has a default (the paper's), so a file names only what it changes; unknown keys
//! are refused and every range is checked with the key's path before anything is built.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{
    ConfigError, in_range, invalid, name_material, parse_yaml, positive, read_text,
    validate_material,
};
use crate::dem::Material;

/// The specimen: a cylinder of clumps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpecimenConfig {
    /// Diameter, m (the lab's 39 mm).
    pub diameter_m: f64,
    /// Height, m (80 mm).
    pub height_m: f64,
    /// Porosity in the mould the grain count is chosen for: solid volume = (1 − n)·π·D²/4·H.
    /// The default 0.37, compacted with friction 0.1, gives 0.353 at the start of shearing
    /// (solid over the membrane's enclosed volume; the membrane presses into the surface
    /// voids) on the reduced specimen, the paper's initial 0.35; the full-size specimen's
    /// finer grains pack denser (0.338 with friction 0.1: `config/triaxial_paper.yaml`
    /// compacts them with 0.15).
    pub target_porosity: f64,
    /// Smallest circumscribed radius R1, m.
    pub r1_min_m: f64,
    /// Largest circumscribed radius R1, m.
    pub r1_max_m: f64,
    /// Clump shapes, in equal proportion.
    pub shapes: Vec<String>,
    /// A shape library (YAML) instead of the built-in four shapes.
    pub shapes_file: Option<PathBuf>,
    /// Seed of the placement.
    pub seed: u64,
}

impl Default for SpecimenConfig {
    fn default() -> Self {
        SpecimenConfig {
            diameter_m: 0.039,
            height_m: 0.080,
            target_porosity: 0.37,
            r1_min_m: 0.001,
            r1_max_m: 0.0025,
            shapes: crate::config::FineLayerConfig::default().shapes,
            shapes_file: None,
            seed: 1,
        }
    }
}

/// What the membrane's bonds are made as.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MembraneModel {
    /// The lab's latex membrane: the bonds carry the sheet's tensile stiffness
    /// `tensile_stiffness_n_per_m` (E·t), translated by the strain-energy rule of
    /// `docs/method.md#the-membranes-stiffness`, from consolidation on.
    #[default]
    Physical,
    /// A stiff bonded-sphere boundary of the paper's kind (not a lab membrane): consolidated as
    /// the physical one, then re-bonded at rest around the consolidated specimen with bonds of
    /// `stiff_bond_stiffness_n_per_m`, whose hoop tension adds confinement as it bulges.
    Stiff,
}

impl MembraneModel {
    /// "physical" or "stiff", as in the configuration.
    pub fn as_str(self) -> &'static str {
        match self {
            MembraneModel::Physical => "physical",
            MembraneModel::Stiff => "stiff",
        }
    }
}

impl std::str::FromStr for MembraneModel {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "physical" => Ok(MembraneModel::Physical),
            "stiff" => Ok(MembraneModel::Stiff),
            _ => Err(format!("membrane {s:?}: expected physical or stiff")),
        }
    }
}

/// The flexible membrane: rings of bonded spheres pushed towards the axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MembraneConfig {
    /// Radius of a membrane sphere rb, m.
    pub sphere_radius_m: f64,
    /// Rings along the height.
    pub layers: usize,
    /// Centre spacing within the middle ring, in sphere diameters (< 1: neighbours overlap).
    pub middle_spacing: f64,
    /// Centre spacing within the end rings, in sphere diameters (larger: fewer spheres).
    pub end_spacing: f64,
    /// How the bonds are made: `physical` (the default) or `stiff`.
    pub model: MembraneModel,
    /// Tensile stiffness of the lab's membrane, Young's modulus times thickness E·t, N/m: latex
    /// of E = 1.4 MPa (the membrane modulus of ASTM D4767's membrane correction) and 0.3 mm,
    /// 420 N/m. Its hoop tension adds `E·t·εθ/R` to the confinement: 0.2 kPa at 1 % bulge.
    pub tensile_stiffness_n_per_m: f64,
    /// Bond stiffness (normal = shear) of the `stiff` model, N/m.
    pub stiff_bond_stiffness_n_per_m: f64,
    /// Damping ratio of the bonds.
    pub bond_damping_ratio: f64,
    /// Contact properties of the membrane spheres against grains (friction 0: a lubricated
    /// latex membrane that carries no axial load).
    pub material: Material,
}

impl Default for MembraneConfig {
    fn default() -> Self {
        MembraneConfig {
            sphere_radius_m: 0.001,
            layers: 79,
            middle_spacing: 0.6,
            end_spacing: 0.75,
            model: MembraneModel::Physical,
            tensile_stiffness_n_per_m: 420.0,
            stiff_bond_stiffness_n_per_m: 1.0e4,
            bond_damping_ratio: 0.7,
            material: Material {
                name: "membrane".into(),
                friction_coefficient: 0.0,
                ..Material::default()
            },
        }
    }
}

/// How the specimen is made before it is sheared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PreparationConfig {
    /// Grain friction while the top platen compacts the loose grains inside the rigid mould
    /// (0: frictionless grains slide into their densest packing). It sets the porosity: with
    /// the default 0.1 the reduced test specimen is at 0.353 when shearing starts; the paper's
    /// finer grains need 0.15 for 0.35 (`config/triaxial_paper.yaml`).
    pub compaction_friction: f64,
    /// Speed of the top platen during compaction, m/s.
    pub compaction_speed_mps: f64,
    /// Consolidation ends when the bodies' rms speed is below this rate times the specimen
    /// height, 1/s (0.1: a tenth of the shearing speed at the default 1 /s). It does not
    /// follow the loading rate, so every loading rate shears the same consolidated specimen.
    pub rest_strain_rate_per_s: f64,
    /// Consolidation ends when σ1 and the applied confining stress are within this fraction
    /// of σ2 (and the grains are at rest).
    pub stress_tolerance: f64,
    /// Longest simulated time a phase may take, s (beyond it the run stops with an error).
    pub max_phase_time_s: f64,
}

impl Default for PreparationConfig {
    fn default() -> Self {
        PreparationConfig {
            compaction_friction: 0.1,
            compaction_speed_mps: 0.2,
            rest_strain_rate_per_s: 0.1,
            stress_tolerance: 0.02,
            max_phase_time_s: 2.0,
        }
    }
}

/// Shearing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadingConfig {
    /// Confining stress σ2, kPa.
    pub confining_kpa: f64,
    /// Axial strain rate, 1/s: the bottom platen rises at `rate·H0`. Quasi-static while the
    /// inertial number `I = rate·d·sqrt(ρ/σ2)` stays small (reported with each run).
    pub axial_strain_rate_per_s: f64,
    /// Strain at which the run ends.
    pub max_axial_strain: f64,
    /// Strain between output rows (each row averages the platen force over its interval).
    pub sample_strain: f64,
    /// Steps between updates of the membrane forces and between force samples.
    pub update_every_steps: u64,
}

impl Default for LoadingConfig {
    fn default() -> Self {
        LoadingConfig {
            confining_kpa: 26.0,
            axial_strain_rate_per_s: 1.0,
            max_axial_strain: 0.10,
            sample_strain: 0.0025,
            update_every_steps: 20,
        }
    }
}

/// The lab curve the calibration fits: (axial strain, deviator kPa) points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LabCurveConfig {
    /// Name of the material tested.
    pub name: String,
    /// Reference points (axial strain, deviator stress kPa), ascending strain.
    pub points: Vec<[f64; 2]>,
}

impl Default for LabCurveConfig {
    /// The paper's lab simulant: 97 kPa at 4 %, a plateau near 100 kPa from 4–5 % on.
    fn default() -> Self {
        LabCurveConfig {
            name: "lunar regolith simulant (paper)".into(),
            points: vec![[0.04, 97.0], [0.05, 100.0], [0.075, 100.0], [0.10, 100.0]],
        }
    }
}

/// A whole triaxial test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TriaxialConfig {
    /// Gravity, m/s² (downwards; the lab's 9.81).
    pub gravity_mps2: f64,
    /// The specimen.
    pub specimen: SpecimenConfig,
    /// The grains' contact law (the parameters being calibrated: kn = ks and μ).
    pub grains: Material,
    /// The membrane.
    pub membrane: MembraneConfig,
    /// The rigid platens and the mould. Friction 1 by default: under the smaller-μ mixing rule
    /// the grains meet the platens with their own μ (rough ends, as the lab's porous
    /// stones); during compaction the grains' friction is the compaction friction anyway.
    pub platen: Material,
    /// Specimen preparation.
    pub preparation: PreparationConfig,
    /// Shearing.
    pub loading: LoadingConfig,
    /// The lab curve.
    pub lab_curve: LabCurveConfig,
    /// Threads (0: all cores).
    pub threads: usize,
    /// Where compacted specimens are cached (default: where beds are, `$LUNAR_DUST_CACHE`
    /// or `~/.cache/lunar-dust`).
    pub cache_dir: Option<PathBuf>,
}

impl Default for TriaxialConfig {
    fn default() -> Self {
        TriaxialConfig {
            gravity_mps2: 9.81,
            specimen: SpecimenConfig::default(),
            grains: Material {
                name: "grains".into(),
                ..Material::default()
            },
            membrane: MembraneConfig::default(),
            platen: Material {
                name: "platen".into(),
                friction_coefficient: 1.0,
                ..Material::default()
            },
            preparation: PreparationConfig::default(),
            loading: LoadingConfig::default(),
            lab_curve: LabCurveConfig::default(),
            threads: 0,
            cache_dir: None,
        }
    }
}

impl TriaxialConfig {
    /// Parses YAML (`origin` names it in errors) and validates it.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let mut cfg: TriaxialConfig = parse_yaml(text, origin)?;
        name_material(&mut cfg.grains, "grains");
        name_material(&mut cfg.platen, "platen");
        name_material(&mut cfg.membrane.material, "membrane");
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and validates a YAML file (relative paths in it are relative to the file).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let mut cfg = Self::from_yaml(&read_text(path)?, &path.display().to_string())?;
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [&mut cfg.specimen.shapes_file, &mut cfg.cache_dir]
            .into_iter()
            .flatten()
        {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        Ok(cfg)
    }

    /// Checks every range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "gravity_mps2",
            self.gravity_mps2,
            0.0,
            100.0,
            "must lie in [0, 100] m/s^2",
        )?;
        let s = &self.specimen;
        positive("specimen.diameter_m", s.diameter_m)?;
        positive("specimen.height_m", s.height_m)?;
        in_range(
            "specimen.target_porosity",
            s.target_porosity,
            0.2,
            0.8,
            "must lie in [0.2, 0.8]",
        )?;
        positive("specimen.r1_min_m", s.r1_min_m)?;
        positive("specimen.r1_max_m", s.r1_max_m)?;
        if s.r1_max_m < s.r1_min_m {
            return Err(invalid(
                "specimen.r1_max_m",
                s.r1_max_m,
                "must be >= specimen.r1_min_m",
            ));
        }
        if 4.0 * s.r1_max_m > s.diameter_m {
            return Err(invalid(
                "specimen.r1_max_m",
                s.r1_max_m,
                "a grain must be at most a quarter of the specimen's diameter",
            ));
        }
        if s.shapes.is_empty() {
            return Err(invalid("specimen.shapes", "[]", "needs at least one shape"));
        }
        validate_material(&self.grains, "grains", "grains")?;
        validate_material(&self.platen, "platen", "platen")?;
        let m = &self.membrane;
        validate_material(&m.material, "membrane.material", "membrane")?;
        positive("membrane.sphere_radius_m", m.sphere_radius_m)?;
        if m.layers < 3 {
            return Err(invalid("membrane.layers", m.layers, "must be >= 3"));
        }
        let layer_gap = (s.height_m - 2.0 * m.sphere_radius_m) / (m.layers - 1) as f64;
        if !(layer_gap > 0.0 && layer_gap < 2.0 * m.sphere_radius_m) {
            return Err(invalid(
                "membrane.layers",
                m.layers,
                "neighbouring rings must overlap (ring spacing below a sphere diameter) over \
                 the specimen's height",
            ));
        }
        for (k, v) in [
            ("membrane.middle_spacing", m.middle_spacing),
            ("membrane.end_spacing", m.end_spacing),
        ] {
            in_range(k, v, 0.2, 0.95, "must lie in [0.2, 0.95] sphere diameters")?;
        }
        in_range(
            "membrane.tensile_stiffness_n_per_m",
            m.tensile_stiffness_n_per_m,
            1.0,
            1e7,
            "must lie in [1, 1e7] N/m",
        )?;
        in_range(
            "membrane.stiff_bond_stiffness_n_per_m",
            m.stiff_bond_stiffness_n_per_m,
            1.0,
            1e9,
            "must lie in [1, 1e9] N/m",
        )?;
        if !(m.bond_damping_ratio.is_finite() && (0.0..1.0).contains(&m.bond_damping_ratio)) {
            return Err(invalid(
                "membrane.bond_damping_ratio",
                m.bond_damping_ratio,
                "must lie in [0, 1)",
            ));
        }
        let p = &self.preparation;
        in_range(
            "preparation.compaction_friction",
            p.compaction_friction,
            0.0,
            10.0,
            "must lie in [0, 10]",
        )?;
        positive("preparation.compaction_speed_mps", p.compaction_speed_mps)?;
        in_range(
            "preparation.rest_strain_rate_per_s",
            p.rest_strain_rate_per_s,
            1e-6,
            10.0,
            "must lie in [1e-6, 10]",
        )?;
        in_range(
            "preparation.stress_tolerance",
            p.stress_tolerance,
            1e-4,
            0.5,
            "must lie in [0.0001, 0.5]",
        )?;
        positive("preparation.max_phase_time_s", p.max_phase_time_s)?;
        let l = &self.loading;
        in_range(
            "loading.confining_kpa",
            l.confining_kpa,
            0.01,
            1e5,
            "must lie in [0.01, 100000] kPa",
        )?;
        in_range(
            "loading.axial_strain_rate_per_s",
            l.axial_strain_rate_per_s,
            1e-6,
            100.0,
            "must lie in [1e-6, 100] 1/s",
        )?;
        in_range(
            "loading.max_axial_strain",
            l.max_axial_strain,
            1e-3,
            0.5,
            "must lie in [0.001, 0.5]",
        )?;
        in_range(
            "loading.sample_strain",
            l.sample_strain,
            1e-5,
            l.max_axial_strain,
            "must lie in [1e-5, loading.max_axial_strain]",
        )?;
        if l.update_every_steps == 0 {
            return Err(invalid("loading.update_every_steps", 0, "must be >= 1"));
        }
        for (i, pt) in self.lab_curve.points.iter().enumerate() {
            if !pt.iter().all(|v| v.is_finite()) || pt[0] < 0.0 {
                return Err(invalid(
                    &format!("lab_curve.points[{i}]"),
                    format!("[{}, {}]", pt[0], pt[1]),
                    "needs a finite strain >= 0 and a finite stress",
                ));
            }
            if i > 0 && pt[0] <= self.lab_curve.points[i - 1][0] {
                return Err(invalid(
                    &format!("lab_curve.points[{i}]"),
                    pt[0],
                    "strains must ascend",
                ));
            }
        }
        if self.threads > 1024 {
            return Err(invalid("threads", self.threads, "must be <= 1024"));
        }
        Ok(())
    }
}
