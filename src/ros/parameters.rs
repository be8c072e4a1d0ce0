//! The node's ROS parameters: every key of `config/node.yaml` (nested keys joined with `.`)
//! and ROS's own `use_sim_time`, each declared with its type, a description, its range and
//! whether it may change while the node runs, so `ros2 param describe` and `ros2 param set`
//! tell a user what a value means and refuse a wrong one with the reason.
//!
//! Values are JSON values here (the node converts them to and from `rcl_interfaces`' types):
//! the table is the one source of the ranges, which [`NodeConfig::validate`] also applies to
//! the file, so a value the file accepts is one `ros2 param set` accepts.

use serde_json::Value;

use super::config::NodeConfig;
use super::msgs::{Parameter, ParameterEvent, ParameterValue, Time};

/// The topic parameter changes go out on (global, as in ROS 2); recorded in bags, and
/// applied by the replay at their times.
pub const PARAMETER_EVENTS: &str = "/parameter_events";

/// A parameter's type and, for a number, its inclusive range (ROS's `FloatingPointRange`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A double in `[from, to]`.
    Double {
        /// Smallest value accepted.
        from: f64,
        /// Largest value accepted.
        to: f64,
    },
    /// An integer (read-only ones only).
    Integer,
    /// A boolean.
    Bool,
    /// A string, one of `choices` unless empty.
    Text {
        /// The values accepted (empty: any).
        choices: &'static [&'static str],
    },
    /// A list of strings.
    TextList,
}

/// One declared parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// Its name: the configuration key (`thresholds.speed_mps`).
    pub name: &'static str,
    /// Type and range.
    pub kind: Kind,
    /// What it means, with its unit.
    pub description: &'static str,
    /// True: set once at start (the file, `-p`, `--params-file`), refused afterwards.
    pub read_only: bool,
}

impl Spec {
    /// The constraints ROS's `additional_constraints` carries: what the type and range do not
    /// say (the choices of a string; why a read-only one is).
    pub fn additional_constraints(&self) -> String {
        match (self.kind, self.read_only) {
            (Kind::Text { choices }, _) if !choices.is_empty() => {
                format!("one of: {}", choices.join(", "))
            }
            (Kind::TextList, _) => "frame names: not empty, no whitespace, no leading /".into(),
            (_, true) => "read-only: set at start (config file, -p, --params-file)".into(),
            _ => String::new(),
        }
    }
}

const fn double(name: &'static str, from: f64, to: f64, description: &'static str) -> Spec {
    Spec {
        name,
        kind: Kind::Double { from, to },
        description,
        read_only: false,
    }
}

const fn fixed(name: &'static str, kind: Kind, description: &'static str) -> Spec {
    Spec {
        name,
        kind,
        description,
        read_only: true,
    }
}

const ANY: Kind = Kind::Text { choices: &[] };

/// Every parameter of the node. Those that may change at run time come first: the rate, the
/// thresholds, the input limits, the touchdown model, the DEM refinement; the names, frames,
/// files and middleware settings are fixed for the node's life (changing them would mean new
/// topics, a new bed or a new atlas).
pub const SPECS: &[Spec] = &[
    double(
        "max_rate_hz",
        1e-3,
        1e3,
        "Predictions started per second at most, Hz",
    ),
    double(
        "thresholds.speed_mps",
        1e-6,
        100.0,
        "Re-predict when the touchdown speed changed by more than this, m/s",
    ),
    double(
        "thresholds.angle_deg",
        1e-6,
        180.0,
        "Re-predict when the velocity's direction changed by more than this, deg",
    ),
    double(
        "thresholds.attitude_deg",
        1e-6,
        180.0,
        "Re-predict when the attitude changed by more than this rotation, deg",
    ),
    double(
        "input.max_future_s",
        1e-6,
        3600.0,
        "Inputs stamped further ahead of the node's clock are refused, s",
    ),
    double(
        "input.max_age_s",
        1e-6,
        86400.0,
        "Inputs stamped longer ago than this are refused (an attitude this old is missing), s",
    ),
    double(
        "input.quaternion_norm_tolerance",
        1e-9,
        0.499,
        "Largest |‖q‖ − 1| of an attitude accepted (it is normalised before use)",
    ),
    Spec {
        name: "input.accepted_frames",
        kind: Kind::TextList,
        description: "Other names of the surface frame the inputs' header.frame_id may carry",
        read_only: false,
    },
    double(
        "diagnostics.stale_after_s",
        1e-3,
        86400.0,
        "The inputs' diagnostic goes STALE after this long without an input, s",
    ),
    Spec {
        name: "touchdown_model",
        kind: Kind::Text {
            choices: &["constant", "free_fall"],
        },
        description: "How the touchdown velocity follows from the state: constant (the current \
                      velocity) or free_fall (from the current height, needs the altitude)",
        read_only: false,
    },
    Spec {
        name: "refine_with_dem",
        kind: Kind::Bool,
        description: "With an atlas: also run the DEM for the latest touchdown when it is free, \
                      and publish its answer",
        read_only: false,
    },
    double(
        "plume_rate_hz",
        1e-3,
        1e3,
        "Plume answers per second at most, Hz",
    ),
    fixed(
        "use_sim_time",
        Kind::Bool,
        "Judge and stamp by /clock (rosgraph_msgs/Clock, as ros2 bag play --clock publishes)",
    ),
    fixed(
        "predictor_config",
        ANY,
        "The landing configuration the predictor uses (its bed, lander, dust)",
    ),
    fixed(
        "atlas",
        ANY,
        "The prediction atlas answering due inputs at once (empty: every answer is a DEM run)",
    ),
    fixed(
        "domain_id",
        Kind::Integer,
        "DDS domain (-1: from ROS_DOMAIN_ID, else 0)",
    ),
    fixed(
        "discovery_range",
        Kind::Text {
            choices: &["", "LOCALHOST", "SUBNET", "OFF"],
        },
        "How far DDS discovery reaches (empty: from the ROS 2 environment variables)",
    ),
    fixed(
        "frame_id",
        ANY,
        "The surface frame: frame_id of published headers and the inputs' frame",
    ),
    fixed(
        "service_mapping",
        Kind::Text {
            choices: &["enhanced", "cyclone"],
        },
        "How ~/predict and the parameter services map onto DDS (the clients' RMW)",
    ),
    fixed("topics.velocity", ANY, "geometry_msgs/msg/TwistStamped in"),
    fixed(
        "topics.attitude",
        ANY,
        "geometry_msgs/msg/QuaternionStamped in",
    ),
    fixed(
        "topics.altitude",
        ANY,
        "sensor_msgs/msg/Range in (optional input)",
    ),
    fixed(
        "topics.prediction",
        ANY,
        "lunar_dust_msgs/msg/DustPrediction out (latched)",
    ),
    fixed(
        "topics.height_histogram",
        ANY,
        "lunar_dust_msgs/msg/HeightHistogram out (latched)",
    ),
    fixed(
        "topics.status",
        ANY,
        "lunar_dust_msgs/msg/PredictorStatus out: refusals, runs started, failures",
    ),
    fixed(
        "topics.diagnostics",
        ANY,
        "diagnostic_msgs/msg/DiagnosticArray out",
    ),
    fixed(
        "topics.markers",
        ANY,
        "visualization_msgs/msg/MarkerArray out (RViz, Foxglove 3-D)",
    ),
    fixed(
        "topics.thrust",
        ANY,
        "geometry_msgs/msg/WrenchStamped in: the engine's thrust, body frame (plume path)",
    ),
    fixed(
        "topics.plume",
        ANY,
        "lunar_dust_msgs/msg/PlumePrediction out (latched): the plume's steady state",
    ),
    fixed(
        "topics.crater",
        ANY,
        "lunar_dust_msgs/msg/CraterPrediction out (latched): the blown bed's crater",
    ),
    fixed(
        "plume_config",
        ANY,
        "The plume configuration: the lander's engines and soil (empty: no plume path)",
    ),
    fixed(
        "plume_thrust_frame_id",
        ANY,
        "The lander's body frame, the frame thrust messages must be in",
    ),
    fixed(
        "plume_launch_sites",
        Kind::Integer,
        "Ejecta launch sites per sector the node flies (fewer answer faster)",
    ),
    fixed(
        "plume_launch_heights",
        Kind::Integer,
        "Ejecta launch heights per site the node flies (fewer answer faster)",
    ),
    fixed(
        "plume_with_bed",
        Kind::Bool,
        "Land each DEM touchdown on the bed the descent so far has blown, and publish its crater",
    ),
];

/// The declared parameter `name`.
pub fn spec(name: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.name == name)
}

/// Checks `value` against `spec`'s type and range; integers are taken for doubles. Returns
/// the value as stored (a double for a double) or the reason it is refused.
pub fn check(spec: &Spec, value: &Value) -> Result<Value, String> {
    let what = |v: &Value| match v {
        Value::Null => "not set".to_string(),
        Value::Bool(_) => "a bool".into(),
        Value::Number(n) if n.is_f64() => "a double".into(),
        Value::Number(_) => "an integer".into(),
        Value::String(_) => "a string".into(),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "a group".into(),
    };
    let wrong = |want: &str| format!("{} is {want}; {} is {}", spec.name, value, what(value));
    match spec.kind {
        Kind::Double { from, to } => {
            let x = value.as_f64().ok_or_else(|| wrong("a double"))?;
            if !(x.is_finite() && (from..=to).contains(&x)) {
                return Err(format!(
                    "{} = {x} is out of its range [{from}, {to}]",
                    spec.name
                ));
            }
            Ok(Value::from(x))
        }
        Kind::Integer => value
            .as_i64()
            .map(Value::from)
            .ok_or_else(|| wrong("an integer")),
        Kind::Bool => value
            .as_bool()
            .map(Value::from)
            .ok_or_else(|| wrong("a bool")),
        Kind::Text { choices } => {
            let s = value.as_str().ok_or_else(|| wrong("a string"))?;
            if !choices.is_empty() && !choices.contains(&s) {
                return Err(format!(
                    "{} = {s:?} is not one of: {}",
                    spec.name,
                    choices.join(", ")
                ));
            }
            Ok(Value::from(s))
        }
        Kind::TextList => match value {
            Value::Array(a) if a.iter().all(Value::is_string) => Ok(value.clone()),
            _ => Err(wrong("a list of strings")),
        },
    }
}

/// The value of every parameter of `cfg` (and `use_sim_time`), in [`SPECS`]' order: unset
/// optional keys as ROS shows them (`domain_id` −1, `atlas` and `discovery_range` empty).
pub fn values(cfg: &NodeConfig, use_sim_time: bool) -> Vec<(&'static str, Value)> {
    let doc = serde_json::to_value(cfg).unwrap_or(Value::Null);
    SPECS
        .iter()
        .map(|s| {
            let v = if s.name == "use_sim_time" {
                Value::from(use_sim_time)
            } else {
                let ptr = format!("/{}", s.name.replace('.', "/"));
                match (doc.pointer(&ptr), s.kind) {
                    (Some(Value::Null) | None, Kind::Integer) => Value::from(-1),
                    (Some(Value::Null) | None, _) => Value::from(""),
                    (Some(v), _) => v.clone(),
                }
            };
            (s.name, v)
        })
        .collect()
}

/// Why a set of parameters is refused: the parameter and the reason.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

/// Applies `changes` to `cfg` at run time, all or none: each must be declared, not
/// read-only, of its type and in its range, and the result must validate as the file would.
/// Returns the new configuration and the changes as stored.
pub fn apply(
    cfg: &NodeConfig,
    changes: &[(String, Value)],
) -> Result<(NodeConfig, Vec<(String, Value)>), Refused> {
    let mut stored = Vec::with_capacity(changes.len());
    for (name, value) in changes {
        let s = spec(name).ok_or_else(|| {
            Refused(format!(
                "{name} is not a parameter of this node (ros2 param list shows them)"
            ))
        })?;
        if s.read_only {
            return Err(Refused(format!(
                "{name} is read-only: it is set when the node starts (config file, -p, \
                 --params-file)"
            )));
        }
        stored.push((name.clone(), check(s, value).map_err(Refused)?));
    }
    let mut next = cfg.clone();
    next.apply_parameters(&stored)
        .map_err(|e| Refused(e.to_string()))?;
    Ok((next, stored))
}

/// `rcl_interfaces/msg/ParameterType` values.
pub mod ros_type {
    /// Not set.
    pub const NOT_SET: u8 = 0;
    /// bool.
    pub const BOOL: u8 = 1;
    /// int64.
    pub const INTEGER: u8 = 2;
    /// float64.
    pub const DOUBLE: u8 = 3;
    /// string.
    pub const STRING: u8 = 4;
    /// string[].
    pub const STRING_ARRAY: u8 = 9;
}

/// The ROS type of a parameter of `kind`.
pub fn ros_type_of(kind: Kind) -> u8 {
    match kind {
        Kind::Double { .. } => ros_type::DOUBLE,
        Kind::Integer => ros_type::INTEGER,
        Kind::Bool => ros_type::BOOL,
        Kind::Text { .. } => ros_type::STRING,
        Kind::TextList => ros_type::STRING_ARRAY,
    }
}

/// `v` as the ROS value of a parameter of `kind` (not set if it is not of that kind).
pub fn to_ros(kind: Kind, v: &Value) -> ParameterValue {
    let mut out = ParameterValue::default();
    let set = match (kind, v) {
        (Kind::Double { .. }, v) => v.as_f64().map(|x| out.double_value = x),
        (Kind::Integer, v) => v.as_i64().map(|x| out.integer_value = x),
        (Kind::Bool, v) => v.as_bool().map(|x| out.bool_value = x),
        (Kind::Text { .. }, v) => v.as_str().map(|x| out.string_value = x.into()),
        (Kind::TextList, Value::Array(a)) => {
            out.string_array_value = a
                .iter()
                .filter_map(|s| s.as_str().map(String::from))
                .collect();
            Some(())
        }
        (Kind::TextList, _) => None,
    };
    if set.is_some() {
        out.type_ = ros_type_of(kind);
    }
    out
}

/// The parameter `name`'s ROS value `v` as a JSON value, or why it is none of this node's
/// types.
pub fn from_ros(name: &str, v: &ParameterValue) -> Result<Value, String> {
    Ok(match v.type_ {
        ros_type::BOOL => Value::from(v.bool_value),
        ros_type::INTEGER => Value::from(v.integer_value),
        ros_type::DOUBLE => serde_json::Number::from_f64(v.double_value)
            .map(Value::Number)
            .ok_or_else(|| format!("{name} = {} is not a finite number", v.double_value))?,
        ros_type::STRING => Value::from(v.string_value.clone()),
        ros_type::STRING_ARRAY => Value::from(v.string_array_value.clone()),
        ros_type::NOT_SET => {
            return Err(format!(
                "{name}: a declared parameter cannot be deleted (unset)"
            ));
        }
        t => {
            return Err(format!(
                "{name}: a value of ROS parameter type {t} is no type of this node's parameters"
            ));
        }
    })
}

/// A `ParameterEvent` of the node `node` at `stamp`: `new` declared, `changed` set.
pub fn event(
    stamp: Time,
    node: &str,
    new: &[(&str, Value)],
    changed: &[(String, Value)],
) -> ParameterEvent {
    let p = |name: &str, v: &Value| Parameter {
        name: name.into(),
        value: to_ros(spec(name).map_or(ANY, |s| s.kind), v),
    };
    ParameterEvent {
        stamp,
        node: node.into(),
        new_parameters: new.iter().map(|(n, v)| p(n, v)).collect(),
        changed_parameters: changed.iter().map(|(n, v)| p(n, v)).collect(),
        deleted_parameters: Vec::new(),
    }
}

/// The changes an event reports, as names and JSON values (for [`apply`]).
pub fn changes_in(e: &ParameterEvent) -> Result<Vec<(String, Value)>, String> {
    e.changed_parameters
        .iter()
        .map(|p| Ok((p.name.clone(), from_ros(&p.name, &p.value)?)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key of the configuration, nested keys joined with `.`.
    fn keys(v: &Value, prefix: &str, out: &mut Vec<String>) {
        if let Value::Object(m) = v {
            for (k, v) in m {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                if v.is_object() {
                    keys(v, &name, out);
                } else {
                    out.push(name);
                }
            }
        }
    }

    #[test]
    fn every_configuration_key_is_declared_once() {
        let mut all = Vec::new();
        keys(
            &serde_json::to_value(NodeConfig::default()).unwrap(),
            "",
            &mut all,
        );
        for k in &all {
            assert!(spec(k).is_some(), "{k} is not declared");
        }
        assert_eq!(SPECS.len(), all.len() + 1, "declared = keys + use_sim_time");
        let mut names: Vec<_> = SPECS.iter().map(|s| s.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), SPECS.len(), "a name declared twice");
    }

    #[test]
    fn a_change_in_range_applies_and_one_outside_is_refused_with_its_range() {
        let cfg = NodeConfig::default();
        let (next, stored) = apply(
            &cfg,
            &[
                ("max_rate_hz".into(), Value::from(4)),
                ("touchdown_model".into(), Value::from("free_fall")),
            ],
        )
        .unwrap();
        assert_eq!(next.max_rate_hz, 4.0);
        assert_eq!(
            stored[0].1,
            Value::from(4.0),
            "an integer is stored as a double"
        );
        assert_eq!(
            next.touchdown_model,
            super::super::config::TouchdownModel::FreeFall
        );
        let e = apply(&cfg, &[("max_rate_hz".into(), Value::from(0.0))]).unwrap_err();
        assert_eq!(e.0, "max_rate_hz = 0 is out of its range [0.001, 1000]");
        let e = apply(&cfg, &[("frame_id".into(), Value::from("map"))]).unwrap_err();
        assert!(e.0.starts_with("frame_id is read-only"), "{e}");
        let e = apply(&cfg, &[("touchdown_model".into(), Value::from("rocket"))]).unwrap_err();
        assert_eq!(
            e.0,
            "touchdown_model = \"rocket\" is not one of: constant, free_fall"
        );
        let e = apply(&cfg, &[("max_rate".into(), Value::from(1.0))]).unwrap_err();
        assert!(e.0.starts_with("max_rate is not a parameter"), "{e}");
        let e = apply(&cfg, &[("refine_with_dem".into(), Value::from(1))]).unwrap_err();
        assert_eq!(e.0, "refine_with_dem is a bool; 1 is an integer");
        let bad_frame = Value::from(vec!["sim surface"]);
        let e = apply(&cfg, &[("input.accepted_frames".into(), bad_frame)]).unwrap_err();
        assert!(e.0.contains("input.accepted_frames[0]"), "{e}");
    }

    #[test]
    fn values_go_to_ros_types_and_back() {
        for (name, v) in values(&NodeConfig::default(), false) {
            let kind = spec(name).unwrap().kind;
            let r = to_ros(kind, &v);
            assert_eq!(r.type_, ros_type_of(kind), "{name}");
            assert_eq!(from_ros(name, &r).unwrap(), v, "{name}");
        }
        let e = event(
            Time::default(),
            "/n",
            &[],
            &[("max_rate_hz".into(), Value::from(2.0))],
        );
        assert_eq!(
            changes_in(&e).unwrap(),
            [("max_rate_hz".to_string(), Value::from(2.0))]
        );
        assert!(
            from_ros(
                "x",
                &ParameterValue {
                    type_: 5,
                    ..Default::default()
                }
            )
            .is_err()
        );
    }

    #[test]
    fn a_set_with_one_bad_change_is_refused_whole() {
        let cfg = NodeConfig::default();
        let r = apply(
            &cfg,
            &[
                ("max_rate_hz".into(), Value::from(4.0)),
                ("thresholds.speed_mps".into(), Value::from(-1.0)),
            ],
        );
        assert!(r.is_err());
    }

    #[test]
    fn values_show_unset_keys_as_ros_does() {
        let v = values(&NodeConfig::default(), true);
        let get = |n: &str| v.iter().find(|(k, _)| *k == n).unwrap().1.clone();
        assert_eq!(get("use_sim_time"), Value::from(true));
        assert_eq!(get("domain_id"), Value::from(-1));
        assert_eq!(get("atlas"), Value::from(""));
        assert_eq!(get("thresholds.speed_mps"), Value::from(0.1));
        assert_eq!(get("topics.velocity"), Value::from("lander/velocity"));
        for (name, value) in &v {
            check(spec(name).unwrap(), value)
                .unwrap_or_else(|e| panic!("the default {name} fails its own check: {e}"));
        }
    }
}
