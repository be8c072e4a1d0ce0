//! The node's configuration (`config/node.yaml`). Unknown keys and out-of-range values are
//! refused with the key's path, as for the landing configuration.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::args::RosArgs;
use crate::config::{ConfigError, parse_yaml, read_text};

/// How far DDS discovery reaches (ROS 2's `ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum DiscoveryRange {
    /// This host only: every socket and announcement on loopback.
    Localhost,
    /// The local network: every interface.
    Subnet,
    /// No discovery of other processes (loopback only, no same-host announcements).
    Off,
}

/// How the touchdown velocity follows from the current state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TouchdownModel {
    /// The current velocity is the touchdown velocity.
    Constant,
    /// Free fall from the current height (`/lander/altitude`) under the configured gravity:
    /// `vz_td = −sqrt(vz² + 2·g·h)`, horizontal velocity unchanged.
    FreeFall,
}

/// How a service's requests and replies map onto DDS topics: the RMW implementations differ
/// (ROS 2's RPC-over-DDS mappings), and a client only reaches a server of its own mapping.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ServiceMapping {
    /// rmw_fastrtps (ROS 2's default RMW) and rmw_connextdds: the request's identity in the
    /// RTPS inline QoS ("enhanced" RPC over DDS).
    Enhanced,
    /// rmw_cyclonedds: a 16-byte header (client GUID half, sequence number) before the payload.
    Cyclone,
}

/// Topic names (ROS names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Topics {
    /// `geometry_msgs/msg/TwistStamped` in.
    pub velocity: String,
    /// `geometry_msgs/msg/QuaternionStamped` in.
    pub attitude: String,
    /// `sensor_msgs/msg/Range` in (optional input).
    pub altitude: String,
    /// `lunar_dust_msgs/msg/DustPrediction` out.
    pub prediction: String,
    /// `lunar_dust_msgs/msg/HeightHistogram` out.
    pub height_histogram: String,
    /// `lunar_dust_msgs/msg/PredictorStatus` out: refusals, DEM runs started, failures.
    pub status: String,
    /// `diagnostic_msgs/msg/DiagnosticArray` out.
    pub diagnostics: String,
    /// `visualization_msgs/msg/MarkerArray` out: the cloud for RViz and Foxglove's 3-D view.
    pub markers: String,
    /// `geometry_msgs/msg/WrenchStamped` in (the plume path's): the engine's thrust on the
    /// lander, body frame.
    pub thrust: String,
    /// `lunar_dust_msgs/msg/PlumePrediction` out (latched): the plume's steady state.
    pub plume: String,
    /// `lunar_dust_msgs/msg/CraterPrediction` out (latched, the blown-bed path): the crater
    /// the exhaust dug in the DEM bed before each DEM touchdown.
    pub crater: String,
}

/// The engine's thrust (`geometry_msgs/msg/WrenchStamped`, body frame) in the synthetic
/// descents and for `lunar-dust descend --bag`.
pub const THRUST_TOPIC: &str = "lander/thrust";

impl Default for Topics {
    fn default() -> Self {
        Topics {
            velocity: "lander/velocity".into(),
            attitude: "lander/attitude".into(),
            altitude: "lander/altitude".into(),
            prediction: "dust/prediction".into(),
            height_histogram: "dust/height_histogram".into(),
            status: "dust/status".into(),
            diagnostics: "/diagnostics".into(),
            markers: "dust/markers".into(),
            thrust: THRUST_TOPIC.into(),
            plume: "dust/plume".into(),
            crater: "dust/crater".into(),
        }
    }
}

/// When a new input is worth a new prediction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    /// Change of touchdown speed, m/s.
    pub speed_mps: f64,
    /// Change of the velocity's direction, degrees.
    pub angle_deg: f64,
    /// Change of attitude (rotation angle between the two), degrees.
    pub attitude_deg: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            speed_mps: 0.1,
            angle_deg: 2.0,
            attitude_deg: 2.0,
        }
    }
}

/// What inputs are accepted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputLimits {
    /// Inputs stamped further in the future than this are refused, s.
    pub max_future_s: f64,
    /// Inputs stamped longer ago than this are refused (and an attitude this old is
    /// missing), s.
    pub max_age_s: f64,
    /// Largest |‖q‖ − 1| accepted; the quaternion is normalised before use.
    pub quaternion_norm_tolerance: f64,
    /// Frames accepted in the inputs' `header.frame_id` besides the node's `frame_id` (names
    /// of the same surface frame, say a simulator's); inputs in any other frame are refused.
    pub accepted_frames: Vec<String>,
}

impl Default for InputLimits {
    fn default() -> Self {
        InputLimits {
            max_future_s: 0.5,
            max_age_s: 5.0,
            quaternion_norm_tolerance: 0.01,
            accepted_frames: Vec::new(),
        }
    }
}

/// The node's diagnostics (`/diagnostics`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiagnosticsConfig {
    /// The inputs' status goes STALE when no input has arrived for this long (after the
    /// first), s.
    pub stale_after_s: f64,
}

impl Default for DiagnosticsConfig {
    fn default() -> Self {
        DiagnosticsConfig { stale_after_s: 2.0 }
    }
}

/// The node's configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeConfig {
    /// The landing configuration the predictor uses (relative to this file).
    pub predictor_config: PathBuf,
    /// DDS domain (default: `ROS_DOMAIN_ID`, else 0).
    pub domain_id: Option<u16>,
    /// Discovery range (default: `ROS_AUTOMATIC_DISCOVERY_RANGE`, else `ROS_LOCALHOST_ONLY=1`
    /// → LOCALHOST, else SUBNET as in ROS 2).
    pub discovery_range: Option<DiscoveryRange>,
    /// Topic names.
    pub topics: Topics,
    /// The surface frame's name: `frame_id` of published headers, and the frame inputs must
    /// be in (besides `input.accepted_frames`).
    pub frame_id: String,
    /// Touchdown model.
    pub touchdown_model: TouchdownModel,
    /// Re-prediction thresholds.
    pub thresholds: Thresholds,
    /// Predictions started per second at most.
    pub max_rate_hz: f64,
    /// Input acceptance.
    pub input: InputLimits,
    /// Diagnostics.
    pub diagnostics: DiagnosticsConfig,
    /// A prediction atlas built from `predictor_config` (relative to this file): each due
    /// input is answered from it at once. None: every answer is a DEM run.
    pub atlas: Option<PathBuf>,
    /// The `~/predict` service's mapping onto DDS (the RMW its clients use).
    pub service_mapping: ServiceMapping,
    /// With an atlas: also run the DEM for the latest touchdown whenever the DEM is free, and
    /// publish its answer when it is done (if no newer touchdown has superseded it).
    pub refine_with_dem: bool,
    /// The plume configuration (relative to this file: the lander's engines and soil) of the
    /// plume path: each thrust is answered with the plume's steady state. None: no plume path
    /// (thrust messages are ignored).
    pub plume_config: Option<PathBuf>,
    /// Plume answers per second at most, Hz.
    pub plume_rate_hz: f64,
    /// The body frame thrust messages must be in.
    pub plume_thrust_frame_id: String,
    /// The node's parcels: launch sites per sector (overrides the plume configuration's
    /// `ejecta.launch_sites`; fewer parcels answer faster).
    pub plume_launch_sites: u32,
    /// The node's parcels: launch heights per site (overrides `ejecta.launch_heights`).
    pub plume_launch_heights: u32,
    /// The blown-bed path (needs `plume_config`): each DEM touchdown lands on the bed the
    /// descent so far has blown (the plume configuration's `bed` section), as if the engine
    /// were cut at the newest thrust, and the crater is published beside it.
    pub plume_with_bed: bool,
}

impl Default for NodeConfig {
    fn default() -> Self {
        NodeConfig {
            predictor_config: PathBuf::from("paper_disc.yaml"),
            domain_id: None,
            discovery_range: None,
            topics: Topics::default(),
            frame_id: "surface".into(),
            touchdown_model: TouchdownModel::Constant,
            thresholds: Thresholds::default(),
            max_rate_hz: 1.0,
            input: InputLimits::default(),
            diagnostics: DiagnosticsConfig::default(),
            atlas: None,
            service_mapping: ServiceMapping::Enhanced,
            refine_with_dem: true,
            plume_config: None,
            plume_rate_hz: 1.0,
            plume_thrust_frame_id: "base_link".into(),
            plume_launch_sites: 4,
            plume_launch_heights: 4,
            plume_with_bed: false,
        }
    }
}

fn invalid(key: &str, value: impl ToString, requirement: &str) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        value: value.to_string(),
        requirement: requirement.into(),
    }
}

impl NodeConfig {
    /// Parses YAML and validates it (`origin` names it in errors).
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: NodeConfig = parse_yaml(text, origin)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads a file; `predictor_config` is made relative to it.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let mut cfg = Self::from_yaml(&read_text(path)?, &path.display().to_string())?;
        let base = path.parent().unwrap_or(Path::new("."));
        if cfg.predictor_config.is_relative() {
            cfg.predictor_config = base.join(&cfg.predictor_config);
        }
        if let Some(a) = &cfg.atlas {
            if a.is_relative() {
                cfg.atlas = Some(base.join(a));
            }
        }
        if let Some(p) = &cfg.plume_config {
            if p.is_relative() {
                cfg.plume_config = Some(base.join(p));
            }
        }
        Ok(cfg)
    }

    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // The ranges are the declared parameters' (`super::parameters::SPECS`), so the file
        // and `ros2 param set` accept the same values.
        for (key, v) in [
            ("max_rate_hz", self.max_rate_hz),
            ("thresholds.speed_mps", self.thresholds.speed_mps),
            ("thresholds.angle_deg", self.thresholds.angle_deg),
            ("thresholds.attitude_deg", self.thresholds.attitude_deg),
            ("input.max_future_s", self.input.max_future_s),
            ("input.max_age_s", self.input.max_age_s),
            (
                "input.quaternion_norm_tolerance",
                self.input.quaternion_norm_tolerance,
            ),
            ("diagnostics.stale_after_s", self.diagnostics.stale_after_s),
            ("plume_rate_hz", self.plume_rate_hz),
        ] {
            if let Some(super::parameters::Spec {
                kind: super::parameters::Kind::Double { from, to },
                ..
            }) = super::parameters::spec(key)
            {
                if !(v.is_finite() && (*from..=*to).contains(&v)) {
                    return Err(invalid(key, v, &format!("must be in [{from}, {to}]")));
                }
            }
        }
        check_frame("frame_id", &self.frame_id)?;
        check_frame("plume_thrust_frame_id", &self.plume_thrust_frame_id)?;
        for (key, n) in [
            ("plume_launch_sites", self.plume_launch_sites),
            ("plume_launch_heights", self.plume_launch_heights),
        ] {
            if !(1..=64).contains(&n) {
                return Err(invalid(key, n, "must be in [1, 64]"));
            }
        }
        if self.plume_with_bed && self.plume_config.is_none() {
            return Err(invalid(
                "plume_with_bed",
                true,
                "needs plume_config (the gas that blows the bed)",
            ));
        }
        for (i, f) in self.input.accepted_frames.iter().enumerate() {
            check_frame(&format!("input.accepted_frames[{i}]"), f)?;
        }
        if let Some(d) = self.domain_id {
            if d > 232 {
                return Err(invalid(
                    "domain_id",
                    d,
                    "must be 0..=232 (DDS port mapping)",
                ));
            }
        }
        let t = &self.topics;
        for (key, name) in [
            ("topics.velocity", &t.velocity),
            ("topics.attitude", &t.attitude),
            ("topics.altitude", &t.altitude),
            ("topics.prediction", &t.prediction),
            ("topics.height_histogram", &t.height_histogram),
            ("topics.status", &t.status),
            ("topics.diagnostics", &t.diagnostics),
            ("topics.markers", &t.markers),
            ("topics.thrust", &t.thrust),
            ("topics.plume", &t.plume),
            ("topics.crater", &t.crater),
        ] {
            // Relative and `~/` names are allowed: they resolve in the node's namespace.
            super::args::expand(name, "/", super::NODE_NAME)
                .map_err(|why| invalid(key, name, &why.0))?;
        }
        Ok(())
    }

    /// Applies ROS parameters (`--params-file`, `-p`; [`RosArgs::parameters`]): each name is a
    /// key of `config/node.yaml`, nested keys joined with `.` (`thresholds.speed_mps`), and the
    /// result is validated as the file is. `use_sim_time` is ROS's own and is read by
    /// the node; any other unknown name is refused.
    pub fn apply_parameters(
        &mut self,
        params: &[(String, serde_json::Value)],
    ) -> Result<(), ConfigError> {
        let mut doc =
            serde_json::to_value(&*self).map_err(|e| invalid("parameters", e, "serializable"))?;
        for (name, value) in params {
            if name == "use_sim_time" {
                continue;
            }
            let mut at = &mut doc;
            let parts: Vec<&str> = name.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let known = at.as_object().is_some_and(|m| m.contains_key(*part));
                // Optional keys (`domain_id`, `atlas`, ...) are present as null when unset.
                if !known {
                    return Err(invalid(
                        &format!("parameter {name}"),
                        value,
                        "is not a parameter of this node (the keys of config/node.yaml, nested keys joined with '.')",
                    ));
                }
                let next = &mut at[*part];
                if i + 1 < parts.len() && !next.is_object() {
                    return Err(invalid(
                        &format!("parameter {name}"),
                        value,
                        "is not a parameter of this node",
                    ));
                }
                at = next;
            }
            if at.is_object() {
                return Err(invalid(
                    &format!("parameter {name}"),
                    value,
                    "names a group: set its keys one by one",
                ));
            }
            *at = value.clone();
        }
        let cfg: NodeConfig = serde_json::from_value(doc)
            .map_err(|e| invalid("parameters", e, "each value of the type its key takes"))?;
        cfg.validate()?;
        *self = cfg;
        Ok(())
    }

    /// The topic names fully qualified: expanded in the node's namespace and remapped as
    /// `ros` says (rcl's rules, [`super::args`]).
    pub fn resolve_topics(&mut self, ros: &RosArgs) -> Result<(), ConfigError> {
        let t = &mut self.topics;
        for (key, name) in [
            ("topics.velocity", &mut t.velocity),
            ("topics.attitude", &mut t.attitude),
            ("topics.altitude", &mut t.altitude),
            ("topics.prediction", &mut t.prediction),
            ("topics.height_histogram", &mut t.height_histogram),
            ("topics.status", &mut t.status),
            ("topics.diagnostics", &mut t.diagnostics),
            ("topics.markers", &mut t.markers),
            ("topics.thrust", &mut t.thrust),
            ("topics.plume", &mut t.plume),
            ("topics.crater", &mut t.crater),
        ] {
            *name = ros
                .resolve(name, super::NODE_NAME)
                .map_err(|why| invalid(key, &*name, &why.0))?;
        }
        Ok(())
    }

    /// The domain: this config's, else `ROS_DOMAIN_ID`, else 0.
    pub fn resolved_domain(&self) -> Result<u16, ConfigError> {
        if let Some(d) = self.domain_id {
            return Ok(d);
        }
        match std::env::var("ROS_DOMAIN_ID") {
            Ok(s) if !s.trim().is_empty() => match s.trim().parse::<u16>() {
                Ok(d) if d <= 232 => Ok(d),
                _ => Err(invalid("ROS_DOMAIN_ID", s, "must be an integer 0..=232")),
            },
            _ => Ok(0),
        }
    }

    /// The discovery range: this config's, else the ROS 2 environment variables.
    pub fn resolved_discovery(&self) -> Result<DiscoveryRange, ConfigError> {
        if let Some(r) = self.discovery_range {
            return Ok(r);
        }
        if let Ok(s) = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            match s.trim().to_ascii_uppercase().as_str() {
                "" | "SYSTEM_DEFAULT" => {}
                "LOCALHOST" => return Ok(DiscoveryRange::Localhost),
                "SUBNET" => return Ok(DiscoveryRange::Subnet),
                "OFF" => return Ok(DiscoveryRange::Off),
                _ => {
                    return Err(invalid(
                        "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        s,
                        "must be LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT",
                    ));
                }
            }
        }
        if std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|s| s.trim() == "1") {
            return Ok(DiscoveryRange::Localhost);
        }
        Ok(DiscoveryRange::Subnet)
    }
}

/// A frame name as tf2 takes it: not empty, no whitespace, no leading `/`.
fn check_frame(key: &str, name: &str) -> Result<(), ConfigError> {
    if name.is_empty() || name.starts_with('/') || name.chars().any(char::is_whitespace) {
        return Err(invalid(
            key,
            format!("{name:?}"),
            "must be a frame name: not empty, no whitespace, no leading /",
        ));
    }
    Ok(())
}

/// A topic name of the configuration fully qualified in the root namespace, without remaps:
/// how the bag writer, the replay and `predict --record` name topics (the node applies its own
/// namespace and remaps, [`NodeConfig::resolve_topics`]). A name that does not expand is
/// returned as is, for the caller's own check to report.
pub fn root_name(name: &str) -> String {
    super::args::expand(name, "/", super::NODE_NAME).unwrap_or_else(|_| name.to_string())
}

/// Splits an absolute ROS topic name `/a/b/c` into namespace `/a/b` and base name `c`.
pub fn split_topic(name: &str) -> Result<(String, String), String> {
    if !name.starts_with('/') || name.ends_with('/') || name.contains("//") {
        return Err("must be an absolute ROS name like /lander/velocity".into());
    }
    let ok = |part: &str| {
        !part.is_empty()
            && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !part.starts_with(|c: char| c.is_ascii_digit())
    };
    if !name[1..].split('/').all(ok) {
        return Err(
            "each part must be letters, digits, underscores, not starting with a digit".into(),
        );
    }
    let i = name.rfind('/').unwrap_or(0);
    let ns = if i == 0 {
        "/".to_string()
    } else {
        name[..i].to_string()
    };
    Ok((ns, name[i + 1..].to_string()))
}
