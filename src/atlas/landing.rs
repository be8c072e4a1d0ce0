//! The landing atlas: its axes, the grid file, the runner that predicts each case, and the
//! mapping from a touchdown to a point of the grid.
//!
//! **Axes** (in this order; an axis left out of the grid file is fixed at its default):
//! `speed_mps`; `angle_deg`, the velocity from the downward vertical; `tilt_deg`, the disc's
//! normal from the vertical; `tilt_azimuth_deg`, the azimuth of the normal's horizontal part
//! relative to the velocity's, folded into [0, 180]; and optionally `dust_stiffness_n_per_m`.
//! A **blown-bed atlas** adds `cutoff_altitude_m`, the nozzle-exit altitude of the engine's
//! cut: each case blows the bed through the plume configuration's constant-speed descent (its
//! `descent` speed at hover thrust, the gas on the bed from `bed.start_altitude_m`) down to that
//! altitude, free fall after it, then lands the touchdown of the other axes on the blown bed
//! ([`crate::predict::blown::predict_blown_with`]); the crater's figures and the same
//! touchdown on the un-blown bed (`unblown.*`) are interpolated with the touchdown's.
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
use crate::plume::config::PlumeConfig;
use crate::plume::descent::{ConstantSpeedDescent, DescentSample};
use crate::predict::blown::predict_blown_with;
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

/// The blown-bed atlas's axis: the nozzle-exit altitude of the engine's cut, m (last in grid
/// order).
pub const CUTOFF_AXIS: &str = "cutoff_altitude_m";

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
    /// Engine cut-off altitudes (nozzle exit), m: given, the atlas is a blown-bed atlas over
    /// the descent of `plume_config`.
    #[serde(default)]
    pub cutoff_altitude_m: Option<Vec<f64>>,
    /// The plume configuration of a blown-bed atlas (relative to the grid file): the lander,
    /// its `descent` (start altitude and speed) and its `bed` coupling.
    #[serde(default)]
    pub plume_config: Option<std::path::PathBuf>,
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
        let mut g: Self = parse_yaml(&read_text(path)?, &path.display().to_string())?;
        if let Some(p) = &g.plume_config {
            if p.is_relative() {
                g.plume_config = Some(path.parent().unwrap_or(Path::new(".")).join(p));
            }
        }
        Ok(g)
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
        .chain(self.cutoff_altitude_m.clone().map(|c| (c, CUTOFF_AXIS)))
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

/// The hash of a blown-bed atlas's plume configuration, as [`config_hash`]'s.
pub fn plume_hash(cfg: &PlumeConfig) -> String {
    let json = serde_json::to_vec(cfg).expect("a configuration serialises");
    let digest = sha2::Sha256::digest(&json);
    digest[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The descent a blown-bed case blows the bed by: `plume`'s `descent` start and speed at hover
/// thrust, the engine cut at `cutoff_altitude_m`.
pub fn cutoff_descent(
    plume: &PlumeConfig,
    cutoff_altitude_m: f64,
) -> Result<Vec<DescentSample>, String> {
    let d = plume
        .descent
        .as_ref()
        .ok_or("the plume configuration has no `descent` section (its start and speed)")?;
    ConstantSpeedDescent {
        start_altitude_m: d.start_altitude_m,
        cutoff_altitude_m,
        speed_mps: d.descent_speed_mps,
        thrust_n: plume.hover_thrust_n(),
        step_s: d.step_s,
    }
    .samples()
    .map_err(|e| e.to_string())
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
        if !axes.iter().any(|a| a.name == *name) {
            return Err(usage(format!(
                "tolerance.{name}: not an axis ({})",
                axes.iter()
                    .map(|a| a.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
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
    match (&grid.cutoff_altitude_m, &grid.plume_config) {
        (Some(cutoffs), Some(path)) => {
            let plume = PlumeConfig::load(path).map_err(|e| usage(e.to_string()))?;
            for &c in cutoffs {
                cutoff_descent(&plume, c)
                    .map_err(|e| usage(format!("cutoff_altitude_m = {c}: {e}")))?;
            }
            metadata.insert("plume_config_hash".into(), plume_hash(&plume).into());
            metadata.insert(
                "plume".into(),
                serde_json::to_value(&plume).expect("a configuration serialises"),
            );
        }
        (Some(_), None) => {
            return Err(usage(
                "cutoff_altitude_m: a blown-bed atlas needs plume_config (its lander, descent and bed)"
                    .into(),
            ));
        }
        (None, Some(_)) => {
            return Err(usage(
                "plume_config: only a blown-bed atlas takes one (give cutoff_altitude_m)".into(),
            ));
        }
        (None, None) => {}
    }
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
            let cut = p.get(5).map_or(String::new(), |c| format!("_c{c:.2}"));
            format!(
                "v{:.2}_a{:.1}_t{:.1}_p{:.0}_k{:.3e}{cut}_s{}",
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
        let (td, o) = case_touchdown(predictor.config(), &case.point);
        let Some(&cutoff) = case.point.get(5) else {
            let p = predictor
                .predict(&td, &o, &mut |_| {})
                .map_err(|e| e.to_string())?;
            return serde_json::to_value(&p).map_err(|e| e.to_string());
        };
        let plume: PlumeConfig = plan
            .metadata
            .get("plume")
            .ok_or("a blown-bed plan without its plume configuration")
            .and_then(|v| {
                serde_json::from_value(v.clone())
                    .map_err(|_| "the plan's plume configuration does not read")
            })?;
        if o.dust_stiffness_n_per_m != Some(predictor.config().dust.normal_stiffness_n_per_m) {
            return Err("a blown-bed atlas takes no dust stiffness axis".into());
        }
        let samples = cutoff_descent(&plume, cutoff)?;
        let b = predict_blown_with(predictor, &plume, &samples, Some(&td), &mut |_| {})
            .map_err(|e| e.to_string())?;
        let mut v = serde_json::to_value(&b.touchdown).map_err(|e| e.to_string())?;
        let m = v.as_object_mut().ok_or("a prediction is an object")?;
        for (k, x) in [
            ("crater_depth_m", b.crater_depth_m),
            ("crater_centre_depth_m", b.crater_centre_depth_m),
            ("crater_radius_m", b.crater_radius_m),
            ("blown_time_s", b.blown_time_s),
            ("bed_start_altitude_m", b.start_altitude_m),
        ] {
            m.insert(k.into(), serde_json::json!(x));
        }
        m.insert(
            "grains_handed_off".into(),
            serde_json::json!(b.grains_handed_off),
        );
        m.insert(
            "unblown".into(),
            serde_json::json!({
                "max_height_m": b.touchdown_unblown.max_height_m,
                "peak_levitated_count": b.touchdown_unblown.peak_levitated_count,
                "cloud_top_at_peak_m": b.touchdown_unblown.cloud_top_at_peak_m,
                "scale_height_m": b.touchdown_unblown.scale_height_m,
            }),
        );
        Ok(v)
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

    /// Whether this is a blown-bed atlas (its last axis [`CUTOFF_AXIS`]).
    pub fn has_cutoff_axis(&self) -> bool {
        self.header
            .axes
            .last()
            .is_some_and(|a| a.name == CUTOFF_AXIS)
    }

    /// The hash of a blown-bed atlas's plume configuration ([`plume_hash`]).
    pub fn plume_config_hash(&self) -> Option<&str> {
        self.header.metadata.get("plume_config_hash")?.as_str()
    }

    /// Answers a touchdown (after its validation against the configuration's limits); a
    /// blown-bed atlas needs the cut-off altitude `cutoff_altitude_m`, another ignores it.
    pub fn answer_touchdown(
        &self,
        cfg: &LandingConfig,
        td: &Touchdown,
        o: &Overrides,
        cutoff_altitude_m: Option<f64>,
    ) -> Result<Answer, AtlasError> {
        let mut point = touchdown_point(cfg, td, o);
        if self.has_cutoff_axis() {
            point.push(cutoff_altitude_m.ok_or(AtlasError::AxisNotGiven {
                axis: CUTOFF_AXIS.into(),
            })?);
        }
        // An atlas of level discs answers a disc within its tilt tolerance as level, and the
        // azimuth of a level disc's tilt means nothing.
        let axes = &self.header.axes;
        if axes.len() >= AXES.len() && axes[2].values == [0.0] {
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
