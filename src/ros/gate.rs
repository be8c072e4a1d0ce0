//! The node's decisions, on an explicit clock: which messages are refused (and which refusals
//! are worth publishing), when the touchdown has changed enough to predict again, and when the
//! next prediction may start. The node drives it with the wall clock; the bag replay with the
//! recorded log times, so both decide alike (no DDS, no threads here).

use std::collections::BTreeMap;

use super::config::{NodeConfig, Thresholds};
use super::input::{Candidate, InputRules, Inputs, Refusal, Rejection, differs, kinds};
use super::msgs::{
    CraterPrediction, DustPrediction, Header, HeightHistogram, PredictorStatus, QuaternionStamped,
    Range, Stddevs, TwistStamped, WrenchStamped,
};
use crate::atlas::Atlas;
use crate::config::{LandingConfig, Touchdown};
use crate::predict::Prediction;

/// One input message.
#[derive(Clone, Debug)]
pub enum Input {
    /// `geometry_msgs/msg/TwistStamped` on the velocity topic.
    Velocity(TwistStamped),
    /// `geometry_msgs/msg/QuaternionStamped` on the attitude topic.
    Attitude(QuaternionStamped),
    /// `sensor_msgs/msg/Range` on the altitude topic.
    Altitude(Range),
    /// `geometry_msgs/msg/WrenchStamped` on the thrust topic (the plume path's).
    Thrust(WrenchStamped),
}

/// What a thrust must be for the plume path: in the lander's body frame, finite, its `force.z`
/// (along the body's up axis, the engine's push) between 0 (engine off) and the lander's
/// maximum.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrustRules {
    /// The body frame's name.
    pub frame_id: String,
    /// The plume configuration's `lander.max_thrust_n`, N.
    pub max_thrust_n: f64,
}

/// A refusal of the same kind ([`crate::ros::input::kinds`]) is published at most once per this
/// interval, s; a bad stream at 100 Hz would otherwise flood the status topic. Every refusal is
/// counted.
pub const REJECTION_REPEAT_S: f64 = 1.0;

/// The `kind` of a [`PredictorStatus::PREDICTING`]: a DEM run started.
pub const KIND_DEM_RUN: &str = "dem_run";
/// The `kind` of a [`PredictorStatus::FAILED`] for a DEM run that ended in an error.
pub const KIND_PREDICTION_FAILED: &str = "prediction_failed";

/// The decision state.
#[derive(Clone, Debug)]
pub struct Gate {
    rules: InputRules,
    thresholds: Thresholds,
    min_gap_s: f64,
    inputs: Inputs,
    last_started: Option<(f64, Touchdown)>,
    pending: Option<(f64, Candidate)>,
    /// Inputs taken and not yet judged: the time of the last and whether one was a velocity.
    unsettled: Option<(f64, bool)>,
    last_rejection: Option<(f64, Rejection)>,
    last_published: BTreeMap<&'static str, f64>,
    rejected: BTreeMap<&'static str, u64>,
    /// None: thrust messages are not the node's concern (no plume path) and are ignored.
    thrust_rules: Option<ThrustRules>,
    /// When the last thrust was taken, if it has not been settled ([`Gate::take_thrust`]).
    thrust_taken: Option<f64>,
}

impl Gate {
    /// The node's rules for `landing`.
    pub fn new(cfg: &NodeConfig, landing: &LandingConfig) -> Self {
        Gate {
            rules: InputRules {
                frame_id: cfg.frame_id.clone(),
                limits: cfg.input.clone(),
                touchdown: landing.touchdown.clone(),
                model: cfg.touchdown_model,
                gravity_mps2: landing.gravity_mps2,
            },
            thresholds: cfg.thresholds.clone(),
            min_gap_s: 1.0 / cfg.max_rate_hz,
            inputs: Inputs::default(),
            last_started: None,
            pending: None,
            unsettled: None,
            last_rejection: None,
            last_published: BTreeMap::new(),
            rejected: BTreeMap::new(),
            thrust_rules: None,
            thrust_taken: None,
        }
    }

    /// Takes thrust messages under `rules` (the plume path's); without, they are ignored.
    pub fn with_thrust(mut self, rules: ThrustRules) -> Self {
        self.thrust_rules = Some(rules);
        self
    }

    /// The latest accepted inputs.
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// When a thrust was taken since the last call (s since the epoch), if one was: the plume
    /// path answers the instant ([`crate::ros::plume::PlumeTrack::settle`]).
    pub fn take_thrust(&mut self) -> Option<f64> {
        self.thrust_taken.take()
    }

    /// Counts and rate-limits `r`, a refusal from outside the input rules (the plume path's):
    /// returns it if it is to be published, as [`Gate::receive`] does.
    pub fn refused(&mut self, r: Rejection, now_s: f64) -> Option<Rejection> {
        self.refuse(r, now_s)
    }

    /// Checks a thrust on arrival.
    fn check_thrust(
        &self,
        rules: &ThrustRules,
        m: &WrenchStamped,
        now_s: f64,
    ) -> Result<(), Refusal> {
        if m.header.frame_id != rules.frame_id {
            return Err((
                kinds::UNKNOWN_FRAME,
                format!(
                    "thrust: header.frame_id {:?} is not the lander's body frame {:?}",
                    m.header.frame_id, rules.frame_id
                ),
            ));
        }
        let f = m.wrench.force;
        if ![f.x, f.y, f.z].iter().all(|c| c.is_finite()) {
            return Err((
                kinds::NOT_FINITE,
                format!(
                    "thrust: wrench.force ({}, {}, {}) is not finite",
                    f.x, f.y, f.z
                ),
            ));
        }
        if f.z < 0.0 {
            return Err((
                kinds::THRUST_NEGATIVE,
                format!(
                    "thrust: wrench.force.z {} N is negative (the engine pushes along the body's +z)",
                    f.z
                ),
            ));
        }
        if f.z > rules.max_thrust_n {
            return Err((
                kinds::THRUST_ABOVE_LIMIT,
                format!(
                    "thrust: wrench.force.z {} N is above the lander's maximum {} N",
                    f.z, rules.max_thrust_n
                ),
            ));
        }
        super::input::stamp_check(&self.rules.limits, "thrust", m.header.stamp, now_s)
    }

    /// Takes a thrust (the plume path's; ignored without [`ThrustRules`]): checked, kept for
    /// [`Gate::take_thrust`]; the touchdown is not its concern.
    fn receive_thrust(&mut self, w: WrenchStamped, now_s: f64) -> Option<Rejection> {
        let rules = self.thrust_rules.as_ref()?;
        if let Err((kind, message)) = self.check_thrust(rules, &w, now_s) {
            return self.refuse(Rejection::of(kind, message, w.header.stamp), now_s);
        }
        self.inputs.thrust = Some(w);
        self.thrust_taken = Some(now_s);
        None
    }

    /// Takes the run-time parameters of `cfg` (input limits, touchdown model, thresholds, rate;
    /// [`crate::ros::parameters`]); what was received and decided so far stays.
    pub fn reconfigure(&mut self, cfg: &NodeConfig) {
        self.rules.limits = cfg.input.clone();
        self.rules.model = cfg.touchdown_model;
        self.thresholds = cfg.thresholds.clone();
        self.min_gap_s = 1.0 / cfg.max_rate_hz;
    }

    /// Takes one message received at `now_s` (s since the epoch). Returns a refusal to publish,
    /// if the message is refused and no refusal of its kind went out in the last
    /// [`REJECTION_REPEAT_S`]. The touchdown it implies is judged by [`Gate::settle`].
    pub fn receive(&mut self, m: Input, now_s: f64) -> Option<Rejection> {
        let v_now = self.inputs.velocity.as_ref().map(|v| v.twist.linear);
        let q_now = self.inputs.attitude.as_ref().map(|a| a.quaternion);
        let (checked, stamp, v, q) = match &m {
            Input::Velocity(v) => (
                self.rules.check_velocity(v, now_s),
                v.header.stamp,
                v.twist.linear,
                q_now.unwrap_or_default(),
            ),
            Input::Attitude(a) => (
                self.rules.check_attitude(a, now_s),
                a.header.stamp,
                v_now.unwrap_or_default(),
                a.quaternion,
            ),
            Input::Altitude(r) => (
                self.rules.check_altitude(r, now_s),
                r.header.stamp,
                Default::default(),
                Default::default(),
            ),
            Input::Thrust(w) => return self.receive_thrust(w.clone(), now_s),
        };
        if let Err((kind, message)) = checked {
            return self.refuse(
                Rejection {
                    kind,
                    message,
                    velocity: v,
                    attitude: q,
                    stamp,
                },
                now_s,
            );
        }
        let is_velocity = matches!(m, Input::Velocity(_));
        match m {
            Input::Velocity(v) => self.inputs.velocity = Some(v),
            Input::Attitude(a) => self.inputs.attitude = Some(a),
            Input::Altitude(r) => self.inputs.altitude = Some(r),
            // Taken by `receive_thrust` above; nothing of the touchdown's.
            Input::Thrust(_) => return None,
        }
        let had_velocity = self.unsettled.is_some_and(|(_, v)| v);
        self.unsettled = Some((now_s, had_velocity || is_velocity));
        None
    }

    /// Judges the touchdown that the inputs taken since the last call imply, as one instant
    /// (at the time of the last of them): whether it has changed enough to predict again, or
    /// is refused. Called once every input of an instant is in (the node: after each input on
    /// the wall clock, at the next `/clock` with simulated time; the replay: before the next
    /// log time), so the order in which an instant's inputs arrive over their separate topics
    /// does not change the decision. Returns a refusal to publish, as [`Gate::receive`] does.
    /// The touchdown is judged once per instant, from the latest inputs: with a `/clock`
    /// slower than the inputs, of several velocities in one instant only the last is judged
    /// (each is still checked on its own by `receive`).
    pub fn settle(&mut self) -> Option<Rejection> {
        let (now_s, has_velocity) = self.unsettled.take()?;
        // The velocity drives predictions; attitude and altitude refine the next one.
        if self.inputs.velocity.is_none() || (!has_velocity && self.inputs.attitude.is_none()) {
            return None;
        }
        match self.rules.candidate(&self.inputs, now_s) {
            Err(r) if has_velocity => self.refuse(r, now_s),
            Err(_) => None,
            Ok(c) => {
                let changed = self
                    .last_started
                    .as_ref()
                    .is_none_or(|(_, td)| differs(td, &c.touchdown, &self.thresholds));
                if changed {
                    self.pending = Some((now_s, c));
                }
                None
            }
        }
    }

    /// Refuses `m` unjudged, for a reason outside the input rules (of `kind`, in `message`):
    /// counted and rate-limited like any refusal.
    pub fn refuse_input(
        &mut self,
        m: &Input,
        kind: &'static str,
        message: String,
        now_s: f64,
    ) -> Option<Rejection> {
        let (velocity, attitude, stamp) = match m {
            Input::Velocity(v) => (v.twist.linear, Default::default(), v.header.stamp),
            Input::Attitude(a) => (Default::default(), a.quaternion, a.header.stamp),
            Input::Altitude(r) => (Default::default(), Default::default(), r.header.stamp),
            Input::Thrust(w) => (Default::default(), Default::default(), w.header.stamp),
        };
        self.refuse(
            Rejection {
                kind,
                message,
                velocity,
                attitude,
                stamp,
            },
            now_s,
        )
    }

    fn refuse(&mut self, r: Rejection, now_s: f64) -> Option<Rejection> {
        *self.rejected.entry(r.kind).or_default() += 1;
        self.last_rejection = Some((now_s, r.clone()));
        let repeat = self
            .last_published
            .get(r.kind)
            .is_some_and(|t| now_s - t < REJECTION_REPEAT_S);
        if repeat {
            tracing::debug!("input rejected (again): {}", r.message);
            return None;
        }
        self.last_published.insert(r.kind, now_s);
        Some(r)
    }

    /// When the pending prediction may start (s since the epoch): once it is there and the
    /// last one started `1 / max_rate_hz` ago. None if nothing is pending.
    pub fn due_s(&self) -> Option<f64> {
        let (arrived, _) = self.pending.as_ref()?;
        Some(match &self.last_started {
            Some((t, _)) => arrived.max(t + self.min_gap_s),
            None => *arrived,
        })
    }

    /// Takes the pending prediction if it is due at `now_s`. The rate limit counts from the
    /// due time, not from `now_s`, so a node that starts it a moment late (its timer) and a
    /// replay that starts it on time go on to decide alike.
    pub fn start(&mut self, now_s: f64) -> Option<Candidate> {
        let due = self.due_s()?;
        if due > now_s {
            return None;
        }
        let (_, c) = self.pending.take()?;
        self.last_started = Some((due, c.touchdown));
        Some(c)
    }

    /// Whether a touchdown predicted earlier has been superseded: it differs, by more than the
    /// thresholds, from the latest touchdown started.
    pub fn superseded(&self, td: &Touchdown) -> bool {
        self.last_started
            .as_ref()
            .is_some_and(|(_, last)| differs(last, td, &self.thresholds))
    }

    /// Messages refused so far.
    pub fn rejected(&self) -> u64 {
        self.rejected.values().sum()
    }

    /// Messages refused so far, by kind.
    pub fn rejected_by_kind(&self) -> &BTreeMap<&'static str, u64> {
        &self.rejected
    }

    /// The newest refusal: when (s since the epoch) and why.
    pub fn last_rejection(&self) -> Option<&(f64, Rejection)> {
        self.last_rejection.as_ref()
    }
}

/// How a touchdown was answered.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The prediction, or why there is none.
    pub prediction: Result<Prediction, String>,
    /// [`DustPrediction::SOURCE_DEM`] or [`DustPrediction::SOURCE_ATLAS`].
    pub source: u8,
    /// Standard deviations of the headline figures.
    pub stddevs: Stddevs,
    /// A note for the message's `message` field (say, why the DEM answered).
    pub note: String,
}

impl Outcome {
    /// A DEM run's outcome.
    pub fn dem(prediction: Result<Prediction, String>, note: String) -> Self {
        Outcome {
            prediction,
            source: DustPrediction::SOURCE_DEM,
            stddevs: Stddevs::UNKNOWN,
            note,
        }
    }
}

/// A finished prediction's messages: the answer and the histogram at peak count (for the
/// prediction and histogram topics), or, for a failure, a [`PredictorStatus::FAILED`] (for the
/// status topic: the latched prediction topic keeps the last valid answer). One function for
/// the node and the replay, so both publish the same bytes.
// The answer (Ok) is the larger variant; the failure is no heavier than it.
#[allow(clippy::result_large_err)]
pub fn outcome_messages(
    job: &Candidate,
    outcome: &Outcome,
    frame_id: &str,
) -> Result<(DustPrediction, Option<HeightHistogram>), PredictorStatus> {
    let header = Header {
        stamp: job.stamp,
        frame_id: frame_id.to_string(),
    };
    match &outcome.prediction {
        Ok(p) => {
            let mut msg = DustPrediction::from_prediction(
                p,
                header,
                job.velocity,
                job.attitude,
                outcome.source,
                outcome.stddevs,
            );
            msg.message = outcome.note.clone();
            let hist = msg.snapshots.last().cloned();
            Ok((msg, hist))
        }
        Err(e) => Err(PredictorStatus {
            header,
            status: PredictorStatus::FAILED,
            kind: KIND_PREDICTION_FAILED.into(),
            message: if outcome.note.is_empty() {
                format!("prediction failed: {e}")
            } else {
                format!("prediction failed ({}): {e}", outcome.note)
            },
            touchdown_velocity: job.velocity,
            attitude: job.attitude,
        }),
    }
}

/// The status a DEM run publishes when it starts for `job` (`note`: why the DEM answers).
pub fn predicting_message(job: &Candidate, note: &str, frame_id: &str) -> PredictorStatus {
    PredictorStatus {
        header: Header {
            stamp: job.stamp,
            frame_id: frame_id.to_string(),
        },
        status: PredictorStatus::PREDICTING,
        kind: KIND_DEM_RUN.into(),
        message: if note.is_empty() {
            "DEM run started".into()
        } else {
            format!("DEM run started: {note}")
        },
        touchdown_velocity: job.velocity,
        attitude: job.attitude,
    }
}

/// The node's atlas: answers a touchdown from it, or says why the DEM must.
pub struct AtlasPath {
    atlas: Atlas,
    cfg: LandingConfig,
    index: [usize; 4],
    /// A blown-bed atlas's crater values: depth, centre depth, radius, grains handed off, the
    /// gas's start altitude and time on the bed, and the un-blown touchdown's peak count,
    /// highest grain and cloud top.
    crater: Option<[usize; 9]>,
}

impl AtlasPath {
    /// Loads `path`, refusing an atlas built from another configuration than `cfg` (read from
    /// `what`). A blown-bed atlas needs `plume`, the node's plume configuration on its blown-bed
    /// path, to be the one it was built from.
    pub fn load(
        path: &std::path::Path,
        cfg: &LandingConfig,
        what: &str,
        plume: Option<&crate::plume::config::PlumeConfig>,
    ) -> Result<Self, String> {
        let atlas = Atlas::load(path).map_err(|e| e.to_string())?;
        atlas
            .check_config(cfg, what)
            .map_err(|e| format!("atlas {}: {e}", path.display()))?;
        let key = |k: &str| {
            atlas
                .scalar_index(k)
                .ok_or_else(|| format!("atlas {}: no {k} in it", path.display()))
        };
        let index = [
            key("max_height_m")?,
            key("peak_levitated_count")?,
            key("scale_height_m")?,
            key("cloud_top_at_peak_m")?,
        ];
        let crater = if atlas.has_cutoff_axis() {
            let Some(plume) = plume else {
                return Err(format!(
                    "atlas {}: a blown-bed atlas (its {} axis) needs the blown-bed path (plume_with_bed)",
                    path.display(),
                    crate::atlas::landing::CUTOFF_AXIS
                ));
            };
            let given = crate::atlas::landing::plume_hash(plume);
            if atlas.plume_config_hash() != Some(given.as_str()) {
                return Err(format!(
                    "atlas {}: built from plume configuration {}, not from the node's plume_config ({given}): rebuild it or use the one it names",
                    path.display(),
                    atlas.plume_config_hash().unwrap_or("(none)")
                ));
            }
            Some([
                key("crater_depth_m")?,
                key("crater_centre_depth_m")?,
                key("crater_radius_m")?,
                key("grains_handed_off")?,
                key("bed_start_altitude_m")?,
                key("blown_time_s")?,
                key("unblown.peak_levitated_count")?,
                key("unblown.max_height_m")?,
                key("unblown.cloud_top_at_peak_m")?,
            ])
        } else {
            None
        };
        Ok(AtlasPath {
            atlas,
            cfg: cfg.clone(),
            index,
            crater,
        })
    }

    /// The atlas.
    pub fn atlas(&self) -> &Atlas {
        &self.atlas
    }

    /// The atlas's answer for `job`, or why it has none (a point outside the grid).
    pub fn answer(&self, job: &Candidate) -> Result<Outcome, String> {
        self.answer_blown(job, None, "").map(|(o, _)| o)
    }

    /// The atlas's answer for `job` and, from a blown-bed atlas, its crater (headline figures
    /// with their standard deviations) for the engine cut at `descent`'s newest powered
    /// instant; or why it has none (outside the grid, or no thrust yet for a blown-bed atlas).
    pub fn answer_blown(
        &self,
        job: &Candidate,
        descent: Option<&[crate::plume::descent::DescentSample]>,
        frame_id: &str,
    ) -> Result<(Outcome, Option<CraterPrediction>), String> {
        let t = std::time::Instant::now();
        let none = crate::predict::Overrides::default();
        let cutoff = descent.and_then(super::blown::cutoff_altitude_m);
        if self.crater.is_some() && cutoff.is_none() {
            return Err("no thrust yet: the blown-bed atlas needs the engine's cut".into());
        }
        let a = self
            .atlas
            .answer_touchdown(&self.cfg, &job.touchdown, &none, cutoff)
            .map_err(|e| format!("outside the atlas ({e})"))?;
        let wall = t.elapsed().as_secs_f64();
        let p = self
            .atlas
            .prediction(&job.touchdown, &a, wall)
            .map_err(|e| e.to_string())?;
        let crater = self.crater.map(|[d, cd, r, h, st, bt, un, uh, uc]| {
            let count = |i: usize| a.mean[i].round().clamp(0.0, f64::from(u32::MAX)) as u32;
            CraterPrediction {
                header: Header {
                    stamp: job.stamp,
                    frame_id: frame_id.to_string(),
                },
                touchdown_velocity: job.velocity,
                attitude: job.attitude,
                source: CraterPrediction::SOURCE_ATLAS,
                descent_instants: descent.map_or(0, |d| u32::try_from(d.len()).unwrap_or(u32::MAX)),
                cutoff_altitude_m: cutoff.unwrap_or(f64::NAN),
                start_altitude_m: a.mean[st],
                contact_time_s: f64::NAN,
                blown_time_s: a.mean[bt],
                contact_speed_mps: f64::NAN,
                crater_depth_m: a.mean[d],
                crater_centre_depth_m: a.mean[cd],
                crater_radius_m: a.mean[r],
                crater_depth_m_stddev: a.stddev(d),
                crater_radius_m_stddev: a.stddev(r),
                crater_reaches_edge: false,
                bed_width_m: f64::NAN,
                grains_total: u32::try_from(p.grains_total).unwrap_or(u32::MAX),
                grains_handed_off: count(h),
                handoff_angle_median_deg: f64::NAN,
                handoff_speed_median_mps: f64::NAN,
                peak_levitated_count_unblown: count(un),
                max_height_m_unblown: a.mean[uh],
                cloud_top_at_peak_m_unblown: a.mean[uc],
                wall_time_s: wall,
                ..Default::default()
            }
        });
        let [h, n, s, c] = self.index;
        Ok((
            Outcome {
                prediction: Ok(p),
                source: DustPrediction::SOURCE_ATLAS,
                stddevs: Stddevs {
                    max_height_m: a.stddev(h),
                    peak_levitated_count: a.stddev(n),
                    scale_height_m: a.stddev(s),
                    cloud_top_at_peak_m: a.stddev(c),
                },
                note: cutoff
                    .filter(|_| crater.is_some())
                    .map_or(String::new(), |c| {
                        format!("on the bed blown with the engine cut at {c:.2} m")
                    }),
            },
            crater,
        ))
    }
}

/// The status message of a refusal.
pub fn rejection_message(r: &Rejection, frame_id: &str) -> PredictorStatus {
    PredictorStatus {
        header: Header {
            stamp: r.stamp,
            frame_id: frame_id.to_string(),
        },
        status: PredictorStatus::REJECTED_INPUT,
        kind: r.kind.into(),
        message: r.message.clone(),
        touchdown_velocity: r.velocity,
        attitude: r.attitude,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{Quaternion, Time, Twist, Vector3};

    const T0: f64 = 1.8e9;

    fn gate() -> Gate {
        Gate::new(&NodeConfig::default(), &LandingConfig::default())
    }

    fn vel(t: f64, vz: f64) -> Input {
        Input::Velocity(TwistStamped {
            header: Header {
                stamp: Time::from_secs_f64(t),
                frame_id: "surface".into(),
            },
            twist: Twist {
                linear: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: vz,
                },
                angular: Vector3::default(),
            },
        })
    }

    fn att(t: f64) -> Input {
        Input::Attitude(QuaternionStamped {
            header: Header {
                stamp: Time::from_secs_f64(t),
                frame_id: "surface".into(),
            },
            quaternion: Quaternion::default(),
        })
    }

    /// One input as its own instant: taken, then judged.
    fn take(g: &mut Gate, m: Input, t: f64) -> Option<Rejection> {
        let r = g.receive(m, t);
        r.or_else(|| g.settle())
    }

    fn tilted(t: f64, tilt_rad: f64) -> Input {
        Input::Attitude(QuaternionStamped {
            header: Header {
                stamp: Time::from_secs_f64(t),
                frame_id: "surface".into(),
            },
            quaternion: Quaternion {
                x: (tilt_rad / 2.0).sin(),
                y: 0.0,
                z: 0.0,
                w: (tilt_rad / 2.0).cos(),
            },
        })
    }

    #[test]
    fn an_instant_is_judged_alike_whatever_the_order_of_its_inputs() {
        // After a prediction at -2 m/s, level: an instant brings a faster velocity and a tilt;
        // another a velocity back within the threshold of the last prediction, and a tilt.
        let instants: [[Input; 2]; 2] = [
            [vel(T0 + 1.0, -2.5), tilted(T0 + 1.0, 0.2)],
            [vel(T0 + 2.0, -2.05), tilted(T0 + 2.0, 0.0)],
        ];
        for (k, instant) in instants.iter().enumerate() {
            let t = T0 + 1.0 + k as f64;
            let judged = |order: [usize; 2]| {
                let mut g = gate();
                take(&mut g, att(T0), T0);
                take(&mut g, vel(T0, -2.0), T0);
                g.start(T0).unwrap();
                for i in order {
                    assert!(g.receive(instant[i].clone(), t).is_none());
                }
                assert!(g.settle().is_none());
                (
                    g.due_s(),
                    g.start(t + 10.0).map(|c| format!("{:?}", c.touchdown)),
                )
            };
            assert_eq!(judged([0, 1]), judged([1, 0]), "instant {k}");
        }
    }

    #[test]
    fn predictions_start_at_most_at_the_rate_and_only_on_change() {
        let mut g = gate(); // 1 Hz, 0.1 m/s
        assert!(take(&mut g, att(T0), T0).is_none());
        assert!(take(&mut g, vel(T0, -2.0), T0).is_none());
        assert_eq!(g.due_s(), Some(T0));
        assert!(g.start(T0).is_some());
        // A small change: nothing pending.
        take(&mut g, vel(T0 + 0.2, -2.05), T0 + 0.2);
        assert_eq!(g.due_s(), None);
        // A large change 0.3 s later waits for the 1 s gap; a newer one replaces it.
        take(&mut g, vel(T0 + 0.3, -2.5), T0 + 0.3);
        assert_eq!(g.due_s(), Some(T0 + 1.0));
        assert!(g.start(T0 + 0.5).is_none());
        take(&mut g, vel(T0 + 0.6, -2.6), T0 + 0.6);
        let c = g.start(T0 + 1.0).unwrap();
        assert_eq!(c.touchdown.velocity_mps.z, -2.6);
    }

    #[test]
    fn refusals_of_one_kind_are_published_once_a_second() {
        let mut g = gate();
        take(&mut g, att(T0), T0);
        let bad = |t: f64| vel(t, f64::NAN);
        assert!(take(&mut g, bad(T0), T0).is_some());
        assert!(take(&mut g, bad(T0 + 0.01), T0 + 0.01).is_none());
        // Another kind goes out at once.
        assert!(take(&mut g, vel(T0 + 0.02, 3.0), T0 + 0.02).is_some());
        // Future stamps with changing offsets are one kind.
        let r = take(&mut g, vel(T0 + 9.0, -2.0), T0 + 0.03).unwrap();
        assert_eq!(r.kind, crate::ros::input::kinds::STAMP_IN_FUTURE);
        assert!(take(&mut g, vel(T0 + 9.5, -2.0), T0 + 0.04).is_none());
        assert_eq!(g.rejected(), 5);
        let by_kind: Vec<_> = g.rejected_by_kind().iter().map(|(k, n)| (*k, *n)).collect();
        assert_eq!(
            by_kind,
            [
                ("not_finite", 2),
                ("stamp_in_future", 2),
                ("velocity_upward", 1)
            ]
        );
        assert_eq!(g.last_rejection().unwrap().1.kind, "stamp_in_future");
        assert!(g.receive(bad(T0 + 1.2), T0 + 1.2).is_some());
    }
}
