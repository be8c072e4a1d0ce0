//! The landing atlas: its axes, the grid file, the runner that predicts each case, and the
//! mapping from a touchdown to a point of the grid.
//!
//! **Axes** (in this order; an axis left out of the grid file is fixed at its default):
//! `speed_mps`; `angle_deg`, the velocity from the downward vertical; `tilt_deg`, the disc's
//! normal from the vertical; `tilt_azimuth_deg`, the azimuth of the normal's horizontal part
//! relative to the velocity's, folded into [0, 180]; and optionally `dust_stiffness_n_per_m`.
//!
//! **Symmetries used**: on a flat bed that is statistically isotropic, rotating the whole
//! touchdown about the vertical changes nothing but the realization, so the velocity's
//! azimuth matters only through its difference with the tilt's, and mirroring it in the
//! velocity's vertical plane changes nothing either (hence [0, 180]). The disc's spin about
//! its own normal is taken not to matter (its sphere lattice is nearly round). A square trough
//! is isotropic only statistically for rotations by 90° and mirrors; for other azimuths the
//! walls break the symmetry by a bias that falls as the trough widens (`docs/atlas.md`).
//!
//! **Realizations**: different bed seeds, so that each node's spread is the variation from one
//! random bed to the next: the uncertainty a landing team faces on an unknown patch of
//! regolith. Different touchdown points on one bed would mix that with the walls' distance.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use sha2::Digest as _;

use super::{Answer, Atlas, AtlasError, Layout};
use crate::config::{ConfigError, LandingConfig, Touchdown, parse_yaml, read_text};
use crate::dem::Vec3;
use crate::predict::{Overrides, Prediction, Predictor};
use crate::study::{Axis, Case, Plan, Runner, StudyError};

/// The study kind of a landing atlas.
pub const KIND: &str = "landing-atlas";

/// Axis names, in grid order.
pub const AXES: [&str; 5] = [
    "speed_mps",
    "angle_deg",
    "tilt_deg",
    "tilt_azimuth_deg",
    "dust_stiffness_n_per_m",
];

/// The grid file (`config/atlas_paper.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridFile {
    /// Touchdown speeds, m/s.
    pub speed_mps: Vec<f64>,
    /// Velocity angles from the downward vertical, degrees.
    pub angle_deg: Vec<f64>,
    /// Disc tilts from horizontal, degrees (default: level only).
    #[serde(default = "zero")]
    pub tilt_deg: Vec<f64>,
    /// Tilt azimuths relative to the velocity's, degrees in [0, 180] (default: 0 only).
    #[serde(default = "zero")]
    pub tilt_azimuth_deg: Vec<f64>,
    /// Dust contact stiffnesses, N/m (default: the configuration's only).
    #[serde(default)]
    pub dust_stiffness_n_per_m: Option<Vec<f64>>,
    /// The realizations: one settled bed per seed.
    pub bed_seeds: Vec<u64>,
    /// Per axis name, how far outside its range a query is still answered at the edge
    /// (default 0: not at all).
    #[serde(default)]
    pub tolerance: BTreeMap<String, f64>,
    /// Notes carried into the atlas's header (known biases, how it was built).
    #[serde(default)]
    pub metadata: BTreeMap<String, serde_json::Value>,
}

fn zero() -> Vec<f64> {
    vec![0.0]
}

impl GridFile {
    /// Reads a grid file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        parse_yaml(&read_text(path)?, &path.display().to_string())
    }

    /// The axes (the stiffness axis only if given).
    pub fn axes(&self, cfg: &LandingConfig) -> Vec<Axis> {
        let stiffness = self
            .dust_stiffness_n_per_m
            .clone()
            .unwrap_or_else(|| vec![cfg.dust.normal_stiffness_n_per_m]);
        [
            self.speed_mps.clone(),
            self.angle_deg.clone(),
            self.tilt_deg.clone(),
            self.tilt_azimuth_deg.clone(),
            stiffness,
        ]
        .into_iter()
        .zip(AXES)
        .map(|(values, name)| Axis {
            name: name.into(),
            values,
        })
        .collect()
    }
}

/// The configuration's hash: SHA-256 (first 16 hex digits) of its JSON without the keys
/// that do not shape a prediction (`cache_dir`, `numerics.threads`).
pub fn config_hash(cfg: &LandingConfig) -> String {
    let mut c = cfg.clone();
    c.cache_dir = None;
    c.numerics.threads = None;
    let json = serde_json::to_vec(&c).expect("a configuration serialises");
    let digest = sha2::Sha256::digest(&json);
    digest[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The plan of a landing atlas: every node of the grid on every bed seed. Every case's
/// touchdown is checked against the configuration's limits first.
pub fn plan(cfg: &LandingConfig, grid: &GridFile) -> Result<Plan, StudyError> {
    let usage = |e: String| StudyError::Usage(e);
    cfg.validate().map_err(|e| usage(e.to_string()))?;
    if grid.bed_seeds.is_empty() {
        return Err(usage("bed_seeds: needs at least one seed".into()));
    }
    let mut seeds = grid.bed_seeds.clone();
    seeds.sort_unstable();
    seeds.dedup();
    if seeds.len() != grid.bed_seeds.len() {
        return Err(usage("bed_seeds: the seeds must differ".into()));
    }
    let axes = grid.axes(cfg);
    let mut tolerance = Vec::new();
    for a in &axes {
        tolerance.push(grid.tolerance.get(&a.name).copied().unwrap_or(0.0));
    }
    for (name, t) in &grid.tolerance {
        if !AXES.contains(&name.as_str()) {
            return Err(usage(format!(
                "tolerance.{name}: not an axis ({})",
                AXES.join(", ")
            )));
        }
        if !(t.is_finite() && *t >= 0.0) {
            return Err(usage(format!(
                "tolerance.{name} = {t}: must be finite and >= 0"
            )));
        }
    }
    if grid
        .tilt_azimuth_deg
        .iter()
        .any(|&a| !(0.0..=180.0).contains(&a))
    {
        return Err(usage(
            "tilt_azimuth_deg: values must lie in [0, 180] (mirror symmetry)".into(),
        ));
    }
    let mut metadata: serde_json::Map<String, serde_json::Value> =
        grid.metadata.clone().into_iter().collect();
    metadata.insert(
        "tolerance".into(),
        serde_json::to_value(&tolerance).expect("numbers"),
    );
    let plan = Plan::new(
        KIND,
        config_hash(cfg),
        serde_json::to_value(cfg).expect("a configuration serialises"),
        axes,
        grid.bed_seeds
            .iter()
            .map(|s| serde_json::json!({ "bed_seed": s }))
            .collect(),
        serde_json::Value::Object(metadata),
        &|p, r| {
            format!(
                "v{:.2}_a{:.1}_t{:.1}_p{:.0}_k{:.3e}_s{}",
                p[0], p[1], p[2], p[3], p[4], grid.bed_seeds[r]
            )
        },
    )?;
    for c in &plan.cases {
        let (td, o) = case_touchdown(cfg, &c.point);
        td.validate(&cfg.touchdown)
            .and_then(|_| o.validate())
            .map_err(|e| usage(format!("case {}: {e}", c.id)))?;
    }
    Ok(plan)
}

/// The touchdown and overrides of a grid point: the configuration's velocity azimuth, the
/// disc tilted towards `azimuth + tilt_azimuth`.
pub fn case_touchdown(cfg: &LandingConfig, point: &[f64]) -> (Touchdown, Overrides) {
    let (speed, angle, tilt, rel, k) = (point[0], point[1], point[2], point[3], point[4]);
    let az = cfg.touchdown.azimuth_deg;
    let phi = (az + rel).to_radians();
    let half = 0.5 * tilt.to_radians();
    let attitude = [
        half.cos(),
        -phi.sin() * half.sin(),
        phi.cos() * half.sin(),
        0.0,
    ];
    (
        Touchdown::from_speed_angle(speed, angle, az, attitude),
        Overrides {
            dust_stiffness_n_per_m: Some(k),
        },
    )
}

/// The grid point of a touchdown (see the module docs for the symmetries).
pub fn touchdown_point(cfg: &LandingConfig, td: &Touchdown, o: &Overrides) -> Vec<f64> {
    let v = td.velocity_mps;
    let tilt = td.tilt_deg();
    let n: Vec3 = td.attitude().transform_vector(&Vector3::z());
    let rel = if tilt < 1e-9 {
        0.0
    } else {
        let v_az = if v.x.hypot(v.y) > 1e-12 * v.norm() {
            v.y.atan2(v.x).to_degrees()
        } else {
            cfg.touchdown.azimuth_deg
        };
        let r = (n.y.atan2(n.x).to_degrees() - v_az).rem_euclid(360.0);
        if r > 180.0 { 360.0 - r } else { r }
    };
    vec![
        td.speed_mps(),
        td.angle_deg(),
        tilt,
        rel,
        o.dust_stiffness_n_per_m
            .unwrap_or(cfg.dust.normal_stiffness_n_per_m),
    ]
}

/// The layout of a landing atlas from its cases and configuration.
pub fn layout(cfg: &LandingConfig, outputs: &[&serde_json::Value]) -> Result<Layout, AtlasError> {
    let p = &cfg.prediction;
    Layout::infer(
        outputs,
        p.sample_interval_s,
        p.horizon_s,
        &p.snapshot_times_s,
        p.height_band_m,
    )
    .map_err(AtlasError::Build)
}

/// Merges the finished plan in `dir` into an atlas.
pub fn merge(dir: &Path) -> Result<Atlas, crate::study::StudyError> {
    let plan = Plan::read(dir)?;
    if plan.kind != KIND {
        return Err(StudyError::Usage(format!(
            "{} is a {} plan, not a {KIND}",
            dir.display(),
            plan.kind
        )));
    }
    let cases = plan.gather(dir)?;
    let cfg: LandingConfig = serde_json::from_value(plan.config.clone())
        .map_err(|e| StudyError::Usage(format!("the plan's configuration: {e}")))?;
    let outputs: Vec<&serde_json::Value> = cases.iter().map(|c| &c.output).collect();
    let layout = layout(&cfg, &outputs).map_err(|e| StudyError::Usage(e.to_string()))?;
    let tolerance: Vec<f64> = plan
        .metadata
        .get("tolerance")
        .and_then(|t| serde_json::from_value(t.clone()).ok())
        .unwrap_or_else(|| vec![0.0; plan.axes.len()]);
    // Where the beds were cached is the builder's business, not the atlas's.
    let mut plan = plan;
    if let Some(m) = plan.config.as_object_mut() {
        m.insert("cache_dir".into(), serde_json::Value::Null);
    }
    Atlas::build(&plan, &cases, layout, tolerance).map_err(|e| StudyError::Usage(e.to_string()))
}

/// Predicts the cases of a landing plan: one predictor (one settled bed) per bed seed.
pub struct LandingRunner;

impl Runner for LandingRunner {
    type Shared = Predictor;

    fn prepare(
        &self,
        plan: &Plan,
        realization: usize,
        threads: usize,
    ) -> Result<Predictor, String> {
        let mut cfg: LandingConfig =
            serde_json::from_value(plan.config.clone()).map_err(|e| e.to_string())?;
        let seed = plan.realizations[realization]
            .get("bed_seed")
            .and_then(serde_json::Value::as_u64)
            .ok_or("the realization names no bed_seed")?;
        cfg.bed.seed = seed;
        cfg.numerics.threads = Some(threads.max(1));
        Predictor::new(cfg, &mut |_| {}).map_err(|e| e.to_string())
    }

    fn run(
        &self,
        plan: &Plan,
        predictor: &Predictor,
        case: &Case,
    ) -> Result<serde_json::Value, String> {
        let _ = plan;
        let (td, o) = case_touchdown(predictor.config(), &case.point);
        let p = predictor
            .predict(&td, &o, &mut |_| {})
            .map_err(|e| e.to_string())?;
        serde_json::to_value(&p).map_err(|e| e.to_string())
    }
}

impl Atlas {
    /// Refuses to serve `cfg` (from `what`) unless the atlas was built from it.
    pub fn check_config(&self, cfg: &LandingConfig, what: &str) -> Result<(), AtlasError> {
        let given = config_hash(cfg);
        if given == self.header.config_hash {
            return Ok(());
        }
        Err(AtlasError::OtherConfiguration {
            atlas: self.header.config_hash.clone(),
            atlas_what: "its header holds that configuration".into(),
            given,
            given_what: what.into(),
        })
    }

    /// The configuration the atlas was built from.
    pub fn landing_config(&self) -> Result<LandingConfig, AtlasError> {
        serde_json::from_value(self.header.config.clone()).map_err(|e| AtlasError::Damaged {
            path: "atlas header".into(),
            why: format!("its configuration does not read: {e}"),
        })
    }

    /// Answers a touchdown (after its validation against the configuration's limits).
    pub fn answer_touchdown(
        &self,
        cfg: &LandingConfig,
        td: &Touchdown,
        o: &Overrides,
    ) -> Result<Answer, AtlasError> {
        let mut point = touchdown_point(cfg, td, o);
        // An atlas of level discs answers a disc within its tilt tolerance as level, and the
        // azimuth of a level disc's tilt means nothing.
        let axes = &self.header.axes;
        if axes.len() == AXES.len() && axes[2].values == [0.0] {
            point[3] = axes[3].values[0];
        }
        self.answer(&point)
    }

    /// The answer as JSON in the shape of `prediction.json` (see [`Atlas::answer_json`]),
    /// with the touchdown's own speed, angle, azimuth and tilt (not interpolated) and the
    /// query's wall time.
    pub fn touchdown_json(
        &self,
        td: &Touchdown,
        a: &Answer,
        wall_time_s: f64,
    ) -> serde_json::Value {
        let mut v = self.answer_json(a);
        if let Some(m) = v.as_object_mut() {
            let vel = td.velocity_mps;
            for (k, x) in [
                ("touchdown_speed_mps", td.speed_mps()),
                ("touchdown_angle_deg", td.angle_deg()),
                ("touchdown_azimuth_deg", vel.y.atan2(vel.x).to_degrees()),
                ("lander_tilt_deg", td.tilt_deg()),
            ] {
                m.insert(k.into(), serde_json::json!(x));
                m.insert(format!("{k}_stddev"), serde_json::json!(0.0));
            }
            m.insert("wall_time_s".into(), serde_json::json!(wall_time_s));
        }
        v
    }

    /// The answer as a [`Prediction`] (the means; counts rounded), so that the node and the
    /// replay build their messages from it as from a DEM run.
    pub fn prediction(
        &self,
        td: &Touchdown,
        a: &Answer,
        wall_time_s: f64,
    ) -> Result<Prediction, AtlasError> {
        let l = &self.header.layout;
        let mut v = self.touchdown_json(td, a, wall_time_s);
        fn round_at(v: &mut serde_json::Value, path: &str) {
            let mut cur = v;
            let parts: Vec<&str> = path.split('.').collect();
            for (i, p) in parts.iter().enumerate() {
                let Some(next) = cur.get_mut(*p) else { return };
                if i + 1 == parts.len() {
                    if let Some(x) = next.as_f64() {
                        *next = serde_json::json!(x.round().max(0.0) as u64);
                    }
                    return;
                }
                cur = next;
            }
        }
        for k in &l.integer_scalars {
            round_at(&mut v, k);
        }
        for k in &l.integer_series {
            if let Some(a) = v.get_mut(k).and_then(serde_json::Value::as_array_mut) {
                for x in a {
                    *x = serde_json::json!(x.as_f64().unwrap_or(0.0).round().max(0.0) as u64);
                }
            }
        }
        if let Some(hs) = v
            .get_mut(&l.histogram_key)
            .and_then(serde_json::Value::as_array_mut)
        {
            for h in hs {
                if let Some(c) = h.get_mut("count").and_then(serde_json::Value::as_array_mut) {
                    for x in c {
                        *x = serde_json::json!(x.as_f64().unwrap_or(0.0).round().max(0.0) as u64);
                    }
                }
            }
        }
        serde_json::from_value(v)
            .map_err(|e| AtlasError::Build(format!("the atlas's answer is not a prediction: {e}")))
    }
}
