//! The node's diagnostics, on an explicit clock (no DDS here, so every level is unit-tested).
//!
//! Two tasks, as ROS's `diagnostic_updater` names them (`"<node name>: <task>"`, one
//! `DiagnosticStatus` each, published about once a second with a `hardware_id`):
//!
//! - **inputs**: OK while inputs arrive; WARN for [`REJECTION_WARN_S`] after a refusal, with its
//!   reason; STALE when no input has arrived for `diagnostics.stale_after_s` after the first.
//!   Values: the rate of each input over the last [`RATE_WINDOW_S`], the stamp lag of each
//!   input's newest message and of the newest of all, the last input's age, and the refusals
//!   counted by kind.
//! - **predictor**: WARN while the settled bed or the atlas loads; ERROR while the bed or the
//!   atlas could not be loaded, or while the last prediction failed (until one succeeds); OK
//!   otherwise. Values: the worker's state, the predictions, atlas answers, failures and
//!   superseded refinements counted, the last answer's age and wall time.

use std::collections::VecDeque;

use super::config::NodeConfig;
use super::gate::Gate;
use super::msgs::{DiagnosticStatus, DustPrediction, KeyValue, Time};

/// The window of the input rates, s.
pub const RATE_WINDOW_S: f64 = 5.0;

/// How long after a refusal the inputs' status stays WARN, s.
pub const REJECTION_WARN_S: f64 = 5.0;

/// Which input a message came on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputTopic {
    /// `geometry_msgs/msg/TwistStamped`.
    Velocity,
    /// `geometry_msgs/msg/QuaternionStamped`.
    Attitude,
    /// `sensor_msgs/msg/Range`.
    Altitude,
    /// `geometry_msgs/msg/WrenchStamped` (the plume path's).
    Thrust,
}

impl InputTopic {
    const ALL: [InputTopic; 4] = [
        InputTopic::Velocity,
        InputTopic::Attitude,
        InputTopic::Altitude,
        InputTopic::Thrust,
    ];

    fn name(self) -> &'static str {
        match self {
            InputTopic::Velocity => "velocity",
            InputTopic::Attitude => "attitude",
            InputTopic::Altitude => "altitude",
            InputTopic::Thrust => "thrust",
        }
    }
}

/// What the DEM worker is doing.
#[derive(Clone, Debug, PartialEq)]
pub enum WorkerState {
    /// Loading (or building) the settled bed.
    LoadingBed,
    /// Ready for a touchdown.
    Idle,
    /// Running a prediction.
    Predicting,
    /// The bed could not be loaded: no DEM predictions.
    Failed(String),
}

/// The atlas, if the node has one.
#[derive(Clone, Debug, PartialEq)]
pub enum AtlasState {
    /// None configured.
    None,
    /// Being read.
    Loading,
    /// Answering.
    Ready,
    /// Could not be loaded (the node answers with the DEM only).
    Failed(String),
}

#[derive(Clone, Debug, Default)]
struct Arrivals {
    times_s: VecDeque<f64>,
    first_s: Option<f64>,
    lag_s: Option<f64>,
}

impl Arrivals {
    fn rate_hz(&self, now_s: f64) -> f64 {
        let Some(first) = self.first_s else {
            return 0.0;
        };
        let n = self
            .times_s
            .iter()
            .filter(|&&t| t > now_s - RATE_WINDOW_S)
            .count();
        n as f64 / (now_s - first).clamp(1.0, RATE_WINDOW_S)
    }
}

/// The diagnostics' state: what the node tells it, and the two statuses it reports.
#[derive(Clone, Debug)]
pub struct Diagnostics {
    node: String,
    stale_after_s: f64,
    atlas_path: Option<String>,
    recording: Option<String>,
    arrivals: [Arrivals; 4],
    first_input_s: Option<f64>,
    last_input_s: Option<f64>,
    newest_lag_s: Option<f64>,
    /// The DEM worker.
    pub worker: WorkerState,
    /// The atlas.
    pub atlas: AtlasState,
    last_failure: Option<String>,
    dem_predictions: u64,
    failures: u64,
    atlas_answers: u64,
    superseded: u64,
    last_answer: Option<(f64, f64)>,
}

fn kv(key: impl Into<String>, value: impl Into<String>) -> KeyValue {
    KeyValue {
        key: key.into(),
        value: value.into(),
    }
}

fn secs(v: Option<f64>) -> String {
    v.map_or("none".into(), |s| format!("{s:.3}"))
}

impl Diagnostics {
    /// Takes the run-time parameters of `cfg` (the stale time).
    pub fn reconfigure(&mut self, cfg: &NodeConfig) {
        self.stale_after_s = cfg.diagnostics.stale_after_s;
    }

    /// For the node `node` (its ROS name) run with `cfg`, recording to `recording` if set.
    pub fn new(node: &str, cfg: &NodeConfig, recording: Option<&std::path::Path>) -> Self {
        Diagnostics {
            node: node.to_string(),
            stale_after_s: cfg.diagnostics.stale_after_s,
            atlas_path: cfg.atlas.as_ref().map(|p| p.display().to_string()),
            recording: recording.map(|p| p.display().to_string()),
            arrivals: Default::default(),
            first_input_s: None,
            last_input_s: None,
            newest_lag_s: None,
            worker: WorkerState::LoadingBed,
            atlas: if cfg.atlas.is_some() {
                AtlasState::Loading
            } else {
                AtlasState::None
            },
            last_failure: None,
            dem_predictions: 0,
            failures: 0,
            atlas_answers: 0,
            superseded: 0,
            last_answer: None,
        }
    }

    /// A message arrived on `topic` at `now_s` (s since the epoch), stamped `stamp`.
    pub fn input(&mut self, topic: InputTopic, stamp: Time, now_s: f64) {
        let a = &mut self.arrivals[topic as usize];
        a.first_s.get_or_insert(now_s);
        a.times_s.push_back(now_s);
        while a
            .times_s
            .front()
            .is_some_and(|&t| t <= now_s - RATE_WINDOW_S)
        {
            a.times_s.pop_front();
        }
        let lag = now_s - stamp.as_secs_f64();
        a.lag_s = Some(lag);
        self.newest_lag_s = Some(lag);
        self.first_input_s.get_or_insert(now_s);
        self.last_input_s = Some(now_s);
    }

    /// A prediction succeeded: from `source` ([`DustPrediction::SOURCE_DEM`] or
    /// `SOURCE_ATLAS`), `wall_s` from input to answer; `published` unless superseded.
    pub fn succeeded(&mut self, source: u8, wall_s: f64, published: bool, now_s: f64) {
        self.last_failure = None;
        if source == DustPrediction::SOURCE_ATLAS {
            self.atlas_answers += 1;
        } else {
            self.dem_predictions += 1;
        }
        if published {
            self.last_answer = Some((now_s, wall_s));
        } else {
            self.superseded += 1;
        }
    }

    /// A prediction failed: ERROR until one succeeds.
    pub fn failed(&mut self, why: &str) {
        self.failures += 1;
        self.last_failure = Some(why.to_string());
    }

    /// The inputs' status.
    pub fn inputs_status(&self, gate: &Gate, now_s: f64) -> DiagnosticStatus {
        let recent_rejection = gate
            .last_rejection()
            .filter(|(t, _)| now_s - t < REJECTION_WARN_S);
        let silent_s = self.last_input_s.map(|t| now_s - t);
        let (level, message) = match (silent_s, recent_rejection) {
            (None, _) => (DiagnosticStatus::OK, "waiting for the first input".into()),
            (Some(s), _) if s > self.stale_after_s => (
                DiagnosticStatus::STALE,
                format!(
                    "no input for {s:.1} s (stale after {} s)",
                    self.stale_after_s
                ),
            ),
            (_, Some((_, r))) => (
                DiagnosticStatus::WARN,
                format!("input rejected ({}): {}", r.kind, r.message),
            ),
            _ => (DiagnosticStatus::OK, "receiving".into()),
        };
        let mut values = Vec::new();
        for t in InputTopic::ALL {
            let a = &self.arrivals[t as usize];
            values.push(kv(
                format!("{}_rate_hz", t.name()),
                format!("{:.2}", a.rate_hz(now_s)),
            ));
            values.push(kv(format!("{}_stamp_lag_s", t.name()), secs(a.lag_s)));
        }
        values.push(kv("newest_input_stamp_lag_s", secs(self.newest_lag_s)));
        values.push(kv("last_input_age_s", secs(silent_s)));
        values.push(kv("rejected_inputs", gate.rejected().to_string()));
        for (kind, n) in gate.rejected_by_kind() {
            values.push(kv(format!("rejected_{kind}"), n.to_string()));
        }
        if let Some((t, r)) = gate.last_rejection() {
            values.push(kv("last_rejection", r.message.clone()));
            values.push(kv("last_rejection_age_s", secs(Some(now_s - t))));
        }
        self.status("inputs", level, message, values)
    }

    /// The predictor's status.
    pub fn predictor_status(&self, now_s: f64) -> DiagnosticStatus {
        let loading: Vec<&str> = [
            (self.worker == WorkerState::LoadingBed).then_some("the settled bed"),
            (self.atlas == AtlasState::Loading).then_some("the atlas"),
        ]
        .into_iter()
        .flatten()
        .collect();
        let (level, message) = if let WorkerState::Failed(e) = &self.worker {
            (DiagnosticStatus::ERROR, e.clone())
        } else if let AtlasState::Failed(e) = &self.atlas {
            (DiagnosticStatus::ERROR, e.clone())
        } else if let Some(e) = &self.last_failure {
            (
                DiagnosticStatus::ERROR,
                format!("the last prediction failed: {e}"),
            )
        } else if !loading.is_empty() {
            (
                DiagnosticStatus::WARN,
                format!("loading {}", loading.join(" and ")),
            )
        } else if self.worker == WorkerState::Predicting {
            (DiagnosticStatus::OK, "predicting".into())
        } else {
            (DiagnosticStatus::OK, "ready".into())
        };
        let state = match &self.worker {
            WorkerState::LoadingBed => "loading_bed",
            WorkerState::Idle => "idle",
            WorkerState::Predicting => "predicting",
            WorkerState::Failed(_) => "failed",
        };
        let values = vec![
            kv("state", state),
            kv("predictions", self.dem_predictions.to_string()),
            kv("atlas_answers", self.atlas_answers.to_string()),
            kv("failed_predictions", self.failures.to_string()),
            kv("dem_refinements_superseded", self.superseded.to_string()),
            kv(
                "last_prediction_age_s",
                secs(self.last_answer.map(|(t, _)| now_s - t)),
            ),
            kv(
                "last_prediction_wall_s",
                secs(self.last_answer.map(|(_, w)| w)),
            ),
            kv("atlas", self.atlas_path.clone().unwrap_or("none".into())),
            kv("recording", self.recording.clone().unwrap_or("off".into())),
        ];
        self.status("predictor", level, message, values)
    }

    fn status(
        &self,
        task: &str,
        level: u8,
        message: String,
        values: Vec<KeyValue>,
    ) -> DiagnosticStatus {
        DiagnosticStatus {
            level,
            name: format!("{}: {task}", self.node),
            message,
            hardware_id: self.node.clone(),
            values,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::LandingConfig;
    use crate::ros::gate::Input;
    use crate::ros::msgs::{Header, TwistStamped};

    const T0: f64 = 1.8e9;

    fn value(s: &DiagnosticStatus, key: &str) -> String {
        s.values
            .iter()
            .find(|v| v.key == key)
            .unwrap_or_else(|| panic!("no {key} in {s:?}"))
            .value
            .clone()
    }

    #[test]
    fn the_predictor_warns_while_loading_errs_until_a_success_and_is_ok_otherwise() {
        let cfg = NodeConfig {
            atlas: Some("a.atlas".into()),
            ..NodeConfig::default()
        };
        let mut d = Diagnostics::new("n", &cfg, None);
        let s = d.predictor_status(T0);
        assert_eq!(s.name, "n: predictor");
        assert_eq!(s.hardware_id, "n");
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert_eq!(s.message, "loading the settled bed and the atlas");
        d.atlas = AtlasState::Ready;
        assert_eq!(d.predictor_status(T0).message, "loading the settled bed");
        d.worker = WorkerState::Idle;
        assert_eq!(d.predictor_status(T0).level, DiagnosticStatus::OK);
        d.failed("time step too large");
        let s = d.predictor_status(T0);
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(s.message.contains("time step too large"), "{}", s.message);
        assert_eq!(value(&s, "failed_predictions"), "1");
        // Still ERROR while predicting again; OK once one succeeds.
        d.worker = WorkerState::Predicting;
        assert_eq!(d.predictor_status(T0).level, DiagnosticStatus::ERROR);
        d.worker = WorkerState::Idle;
        d.succeeded(DustPrediction::SOURCE_DEM, 1.5, true, T0 + 1.0);
        let s = d.predictor_status(T0 + 3.0);
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(value(&s, "predictions"), "1");
        assert_eq!(value(&s, "last_prediction_age_s"), "2.000");
        assert_eq!(value(&s, "last_prediction_wall_s"), "1.500");
        // An atlas that could not be loaded, or a bed, is an ERROR for good.
        d.atlas = AtlasState::Failed("atlas a.atlas: truncated".into());
        assert_eq!(d.predictor_status(T0).level, DiagnosticStatus::ERROR);
        d.worker = WorkerState::Failed("settled bed: gone".into());
        assert_eq!(d.predictor_status(T0).message, "settled bed: gone");
    }

    #[test]
    fn the_inputs_report_rates_lags_refusals_and_go_stale() {
        let cfg = NodeConfig::default();
        let mut gate = Gate::new(&cfg, &LandingConfig::default());
        let mut d = Diagnostics::new("n", &cfg, None);
        let s = d.inputs_status(&gate, T0);
        assert_eq!(
            (s.level, s.name.as_str()),
            (DiagnosticStatus::OK, "n: inputs")
        );
        assert_eq!(s.message, "waiting for the first input");
        // 10 Hz of velocity for 3 s, each received 0.05 s after its stamp.
        for k in 0..30 {
            let t = T0 + k as f64 * 0.1;
            d.input(InputTopic::Velocity, Time::from_secs_f64(t - 0.05), t);
        }
        let now = T0 + 2.95;
        let s = d.inputs_status(&gate, now);
        assert_eq!(s.level, DiagnosticStatus::OK);
        let rate: f64 = value(&s, "velocity_rate_hz").parse().unwrap();
        assert!((rate - 10.0).abs() < 0.5, "{rate}");
        assert_eq!(value(&s, "attitude_rate_hz"), "0.00");
        let lag: f64 = value(&s, "velocity_stamp_lag_s").parse().unwrap();
        assert!((lag - 0.05).abs() < 1e-3, "{lag}");
        assert_eq!(value(&s, "attitude_stamp_lag_s"), "none");
        // A refusal: WARN with its kind, counted by kind.
        let bad = Input::Velocity(TwistStamped {
            header: Header {
                stamp: Time::from_secs_f64(now),
                frame_id: "map".into(),
            },
            ..TwistStamped::default()
        });
        assert!(gate.receive(bad, now).is_some());
        d.input(InputTopic::Velocity, Time::from_secs_f64(now), now);
        let s = d.inputs_status(&gate, now + 0.5);
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(s.message.contains("unknown_frame"), "{}", s.message);
        assert_eq!(value(&s, "rejected_unknown_frame"), "1");
        assert_eq!(value(&s, "rejected_inputs"), "1");
        // Silence beyond stale_after_s (2 s): STALE, whatever came before.
        let s = d.inputs_status(&gate, now + 2.5);
        assert_eq!(s.level, DiagnosticStatus::STALE);
        assert!(s.message.contains("no input for 2.5 s"), "{}", s.message);
        // Long after, the rate has decayed to nothing.
        let s = d.inputs_status(&gate, now + 60.0);
        assert_eq!(value(&s, "velocity_rate_hz"), "0.00");
        // Input again: no longer stale.
        d.input(
            InputTopic::Attitude,
            Time::from_secs_f64(now + 61.0),
            now + 61.0,
        );
        assert_eq!(
            d.inputs_status(&gate, now + 61.1).level,
            DiagnosticStatus::OK
        );
    }
}
