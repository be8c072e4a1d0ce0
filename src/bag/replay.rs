//! A recorded descent through the node's pipeline: the bag's velocity, attitude and altitude
//! messages go, on the bag's own clock (log times), through the node's [`Gate`] and the same
//! [`Predictor`]; what the node would have published, and when, is written to a new bag beside
//! the inputs. The predictor is deterministic, so two replays write the same predictions.
//!
//! The one thing not modelled is the node's own latency: here a prediction is published at
//! the instant it starts, and the next may start as soon as the rate limit allows. A node that
//! keeps up (each prediction done before the next is due) publishes the same predictions, a
//! prediction's wall time later; a node that lags skips to the newest touchdown once free, so
//! it publishes fewer.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::read::{Bag, Topic};
use super::write::{BagWriter, OfferedQos, TopicId};
use super::{BagError, cdr, ns_from_s, s_from_ns};
use crate::predict::{Prediction, Predictor};
use crate::ros::blown::{DemAnswer, DemJob};
use crate::ros::config::{NodeConfig, TouchdownModel};
use crate::ros::definitions as defs;
use crate::ros::gate::{
    AtlasPath, Gate, Input, Outcome, outcome_messages, predicting_message, rejection_message,
};
use crate::ros::input::Candidate;
use crate::ros::msgs::{
    CraterPrediction, DustPrediction, ParameterEvent, PlumePrediction, PredictorStatus,
    QuaternionStamped, TwistStamped, WrenchStamped,
};
use crate::ros::plume::{PlumeEvent, PlumeSolver, PlumeTrack, load_plume_path, plume_failure};

/// `/old=/new`: the bag's `/old` is read as the node's `/new`.
pub fn parse_remap(s: &str) -> Result<(String, String), String> {
    let (a, b) = s
        .split_once('=')
        .ok_or_else(|| format!("--remap {s}: expected /old=/new"))?;
    let ok = |t: &str| t.starts_with('/') && t.len() > 1 && !t.contains(char::is_whitespace);
    if !ok(a) || !ok(b) {
        return Err(format!(
            "--remap {s}: both names must be absolute ROS names (start with /)"
        ));
    }
    Ok((a.to_string(), b.to_string()))
}

/// Which input a bag topic feeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Velocity,
    Attitude,
    Altitude,
    /// The engine's thrust (the plume path's).
    Thrust,
    /// `/parameter_events`: the node's parameter changes, applied at their times.
    Parameters,
}

/// How one input topic was read.
#[derive(Clone, Debug, PartialEq)]
pub struct InputTopic {
    /// The node's name for it.
    pub name: String,
    /// The name in the bag (differs under `--remap`).
    pub bag_name: String,
    /// Messages read.
    pub messages: usize,
    /// Messages that did not decode (skipped).
    pub undecodable: usize,
    /// Why the first of those did not.
    pub first_error: Option<String>,
}

/// One answer the replay published on the prediction topic (with its histogram).
#[derive(Clone, Debug)]
pub struct ReplayRow {
    /// When, s after the bag's first message.
    pub bag_time_s: f64,
    /// The message as published (status OK: the prediction topic carries valid answers only).
    pub message: DustPrediction,
    /// The full prediction (cloud top, fit, wall time...).
    pub prediction: Option<Prediction>,
}

/// One message the replay published on the status topic: a refusal, a DEM run started, a
/// failure.
#[derive(Clone, Debug)]
pub struct StatusRow {
    /// When, s after the bag's first message.
    pub bag_time_s: f64,
    /// The message as published.
    pub message: PredictorStatus,
}

/// One answer the replay published on the plume topic.
#[derive(Clone, Debug)]
pub struct PlumeRow {
    /// When, s after the bag's first message.
    pub bag_time_s: f64,
    /// The message as published.
    pub message: PlumePrediction,
}

/// One crater the replay published (the blown-bed path), beside the touchdown of its header.
#[derive(Clone, Debug)]
pub struct CraterRow {
    /// When, s after the bag's first message.
    pub bag_time_s: f64,
    /// The message as published.
    pub message: CraterPrediction,
}

/// What a replay did.
#[derive(Clone, Debug)]
pub struct ReplayReport {
    /// Input bag.
    pub input: PathBuf,
    /// Output bag.
    pub output: PathBuf,
    /// Input topics used.
    pub inputs: Vec<InputTopic>,
    /// Topics of the bag not used: name and message count.
    pub skipped_topics: Vec<(String, usize)>,
    /// Answers (prediction-topic messages), in order.
    pub rows: Vec<ReplayRow>,
    /// Status-topic messages, in order.
    pub statuses: Vec<StatusRow>,
    /// Plume-topic messages, in order (empty without a plume path).
    pub plumes: Vec<PlumeRow>,
    /// Crater-topic messages, in order (empty without a blown-bed path).
    pub craters: Vec<CraterRow>,
    /// Inputs refused by the node's rules (published or not).
    pub rejected_inputs: u64,
    /// Where a damaged bag stopped being readable.
    pub damage: Option<String>,
    /// Span of the bag's input messages, s.
    pub bag_duration_s: f64,
    /// Wall time of the replay, s (predictor already loaded).
    pub wall_s: f64,
}

/// How the replay models what the node's clock does not record.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayOptions {
    /// With an atlas and DEM refinement: how long a DEM run takes on the node, s (default:
    /// as long as it takes in the replay). A run that would end after the bag's last message
    /// is not published (the node had no time for it), and with this set is not even run.
    pub dem_duration_s: Option<f64>,
}

/// The messages the replay writes, and its rows.
struct Writes<'a> {
    out: &'a mut BagWriter,
    frame_id: &'a str,
    pred_id: TopicId,
    hist_id: TopicId,
    status_id: TopicId,
    marker_id: TopicId,
    tf_id: TopicId,
    disc_diameter_m: f64,
    t0_s: f64,
    rows: &'a mut Vec<ReplayRow>,
    statuses: &'a mut Vec<StatusRow>,
    plume_id: Option<TopicId>,
    plumes: &'a mut Vec<PlumeRow>,
    crater_id: Option<TopicId>,
    craters: &'a mut Vec<CraterRow>,
}

impl Writes<'_> {
    /// Writes what a finished prediction publishes at `t_s`: the answer, its histogram, its
    /// markers and the frames, or a failure on the status topic.
    fn outcome(&mut self, job: &Candidate, outcome: &Outcome, t_s: f64) -> Result<(), BagError> {
        match outcome_messages(job, outcome, self.frame_id) {
            Ok((msg, hist)) => {
                let t_ns = ns_from_s(t_s);
                self.out.write_msg(self.pred_id, t_ns, &msg)?;
                if let Some(h) = &hist {
                    self.out.write_msg(self.hist_id, t_ns, h)?;
                }
                let markers = crate::ros::markers::cloud_markers(&msg, self.disc_diameter_m);
                self.out.write_msg(self.marker_id, t_ns, &markers)?;
                let tf = crate::ros::tf::frames(&msg.header, msg.attitude);
                self.out.write_msg(self.tf_id, t_ns, &tf)?;
                self.rows.push(ReplayRow {
                    bag_time_s: t_s - self.t0_s,
                    message: msg,
                    prediction: outcome.prediction.clone().ok(),
                });
                Ok(())
            }
            Err(status) => self.status(status, t_s),
        }
    }

    /// Writes what a finished DEM job publishes at `t_s`: [`Writes::outcome`], then its crater.
    fn answer(
        &mut self,
        job: &DemJob,
        result: Result<DemAnswer, String>,
        t_s: f64,
    ) -> Result<(), BagError> {
        let (prediction, crater) = match result {
            Ok(a) => (Ok(a.prediction), a.crater),
            Err(e) => (Err(e), None),
        };
        self.outcome(
            &job.candidate,
            &Outcome::dem(prediction, job.note.clone()),
            t_s,
        )?;
        if let Some(c) = crater {
            self.crater(c, t_s)?;
        }
        Ok(())
    }

    /// Writes a crater at `t_s`.
    fn crater(&mut self, c: CraterPrediction, t_s: f64) -> Result<(), BagError> {
        if let Some(id) = self.crater_id {
            self.out.write_msg(id, ns_from_s(t_s), &c)?;
        }
        self.craters.push(CraterRow {
            bag_time_s: t_s - self.t0_s,
            message: c,
        });
        Ok(())
    }

    /// Writes what the plume path gave for the instant at `t_s`: its answer (computed now, in
    /// the order due, as the node's plume thread does), its refusal, or a failure.
    fn plume(
        &mut self,
        event: Option<PlumeEvent>,
        solver: &mut PlumeSolver,
        t_s: f64,
    ) -> Result<(), BagError> {
        match event {
            Some(PlumeEvent::Due(job)) => match solver.answer(&job) {
                Ok(msg) => {
                    if let Some(id) = self.plume_id {
                        self.out.write_msg(id, ns_from_s(t_s), &msg)?;
                    }
                    self.plumes.push(PlumeRow {
                        bag_time_s: t_s - self.t0_s,
                        message: msg,
                    });
                    Ok(())
                }
                Err(e) => self.status(plume_failure(&job, &e, self.frame_id), t_s),
            },
            Some(PlumeEvent::Refused(r)) => self.status(rejection_message(&r, self.frame_id), t_s),
            None => Ok(()),
        }
    }

    /// Writes a status-topic message at `t_s`.
    fn status(&mut self, msg: PredictorStatus, t_s: f64) -> Result<(), BagError> {
        self.out.write_msg(self.status_id, ns_from_s(t_s), &msg)?;
        self.statuses.push(StatusRow {
            bag_time_s: t_s - self.t0_s,
            message: msg,
        });
        Ok(())
    }
}

/// A DEM run of the modelled worker.
struct DemRun {
    job: DemJob,
    result: Result<DemAnswer, String>,
    done_s: f64,
}

/// The node's DEM worker on the bag's clock: one run at a time; a newer job replaces a
/// pending one.
#[derive(Default)]
struct DemModel {
    running: Option<DemRun>,
    pending: Option<DemJob>,
    /// The blown-bed path's plume (None: none).
    bed_plume: Option<crate::plume::config::PlumeConfig>,
}

impl DemModel {
    #[allow(clippy::too_many_arguments)]
    fn submit(
        &mut self,
        job: DemJob,
        now_s: f64,
        predictor: &Predictor,
        options: &ReplayOptions,
        t_end_s: f64,
        progress: &mut dyn FnMut(ReplayProgress),
        writes: &mut Writes,
    ) -> Result<(), BagError> {
        if self.running.is_some() {
            self.pending = Some(job);
            Ok(())
        } else {
            self.start(job, now_s, predictor, options, t_end_s, progress, writes)
        }
    }

    /// Starts `job` at `now_s`: the worker publishes that it runs, then runs it.
    #[allow(clippy::too_many_arguments)]
    fn start(
        &mut self,
        job: DemJob,
        now_s: f64,
        predictor: &Predictor,
        options: &ReplayOptions,
        t_end_s: f64,
        progress: &mut dyn FnMut(ReplayProgress),
        writes: &mut Writes,
    ) -> Result<(), BagError> {
        writes.status(
            predicting_message(&job.candidate, &job.note, writes.frame_id),
            now_s,
        )?;
        if let Some(d) = options.dem_duration_s {
            if now_s + d > t_end_s {
                // The node would not finish it within the recording: nothing to run.
                self.running = Some(DemRun {
                    job,
                    result: Err("not finished within the recording".into()),
                    done_s: now_s + d,
                });
                return Ok(());
            }
        }
        progress(ReplayProgress::Predicting {
            bag_time_s: now_s - writes.t0_s,
        });
        let t = Instant::now();
        let result = job.run(
            predictor,
            self.bed_plume.as_ref(),
            writes.frame_id,
            &mut |_| {},
        );
        let d = options
            .dem_duration_s
            .unwrap_or_else(|| t.elapsed().as_secs_f64());
        self.running = Some(DemRun {
            job,
            result,
            done_s: now_s + d,
        });
        Ok(())
    }
}

/// A bag checked and ready to replay.
pub struct ReplayPlan {
    bag: Bag,
    cfg: NodeConfig,
    /// How what the clock does not record is modelled.
    pub options: ReplayOptions,
    /// Bag topic index -> role and node name.
    roles: Vec<Option<(Role, String)>>,
}

/// What the replay reports while it runs.
#[derive(Clone, Copy, Debug)]
pub enum ReplayProgress {
    /// Input messages done of total.
    Messages {
        /// Done.
        done: usize,
        /// Total.
        total: usize,
    },
    /// A prediction starts at this bag time, s.
    Predicting {
        /// s after the bag's first message.
        bag_time_s: f64,
    },
}

impl ReplayPlan {
    /// Reads `input` and checks it has what the node `cfg` needs: the velocity and attitude
    /// topics (and altitude for the free-fall touchdown model) with their types.
    pub fn open(
        input: &Path,
        cfg: &NodeConfig,
        remap: &[(String, String)],
    ) -> Result<Self, BagError> {
        // The replay names topics as a node in the root namespace would.
        let mut cfg = cfg.clone();
        cfg.resolve_topics(&crate::ros::args::RosArgs::default())
            .map_err(|e| BagError::Other(e.to_string()))?;
        let cfg = &cfg;
        let bag = Bag::open(input)?;
        let path = bag.path.display().to_string();
        let node_name = |bag_name: &str| {
            remap
                .iter()
                .find(|(from, _)| from == bag_name)
                .map_or(bag_name.to_string(), |(_, to)| to.clone())
        };
        let wanted = [
            (
                Role::Velocity,
                &cfg.topics.velocity,
                defs::TWIST_STAMPED,
                true,
            ),
            (
                Role::Attitude,
                &cfg.topics.attitude,
                defs::QUATERNION_STAMPED,
                true,
            ),
            (
                Role::Altitude,
                &cfg.topics.altitude,
                defs::RANGE,
                cfg.touchdown_model == TouchdownModel::FreeFall,
            ),
        ];
        let parameter_events = crate::ros::parameters::PARAMETER_EVENTS.to_string();
        let thrust = cfg.plume_config.as_ref().map(|_| {
            (
                Role::Thrust,
                &cfg.topics.thrust,
                defs::WRENCH_STAMPED,
                false,
            )
        });
        let wanted = wanted.into_iter().chain(thrust).chain([(
            Role::Parameters,
            &parameter_events,
            defs::PARAMETER_EVENT,
            false,
        )]);
        let mut roles = vec![None; bag.topics.len()];
        let mut missing = Vec::new();
        for (role, name, ty, required) in wanted {
            let found: Vec<usize> = (0..bag.topics.len())
                .filter(|&i| node_name(&bag.topics[i].name) == *name)
                .collect();
            if found.is_empty() {
                if required {
                    missing.push(format!("{name} ({ty})"));
                }
                continue;
            }
            for i in found {
                check_topic(&bag.topics[i], ty).map_err(|why| BagError::Schema {
                    path: path.clone(),
                    topic: bag.topics[i].name.clone(),
                    why,
                })?;
                roles[i] = Some((role, name.clone()));
            }
        }
        if !missing.is_empty() {
            let hint = if remap.is_empty() {
                " (--remap /bag_name=/node_name reads another topic as one of these)"
            } else {
                ""
            };
            return Err(BagError::MissingTopic {
                path,
                what: format!(
                    "no {} in the bag{hint}; it has: {}",
                    missing.join(" and no "),
                    bag.topics_listed()
                ),
            });
        }
        Ok(ReplayPlan {
            bag,
            cfg: cfg.clone(),
            options: ReplayOptions::default(),
            roles,
        })
    }

    /// Where a damaged bag stopped being readable, if it did.
    pub fn damage(&self) -> Option<&str> {
        self.bag.damage.as_deref()
    }

    /// Input messages to replay.
    pub fn input_messages(&self) -> usize {
        self.inputs().count()
    }

    /// The input messages in log-time order, each with the input it feeds.
    fn inputs(&self) -> impl Iterator<Item = (&super::read::Message, Role)> {
        self.bag
            .messages
            .iter()
            .filter_map(|m| self.roles[m.topic].as_ref().map(|(r, _)| (m, *r)))
    }

    /// Replays into `output` with `predictor` (whose configuration is the node config's
    /// `predictor_config`).
    pub fn run(
        &self,
        output: &Path,
        predictor: &Predictor,
        progress: &mut dyn FnMut(ReplayProgress),
    ) -> Result<ReplayReport, BagError> {
        let wall = Instant::now();
        let cfg = &self.cfg;
        let mut gate = Gate::new(cfg, predictor.config());
        let mut plume = load_plume_path(cfg).map_err(BagError::Other)?;
        if let Some((track, _)) = &plume {
            gate = gate.with_thrust(track.thrust_rules(cfg));
        }
        let mut out = BagWriter::create(output)?;
        // Inputs keep their schema text; outputs get ours.
        let mut out_ids: Vec<Option<TopicId>> = vec![None; self.bag.topics.len()];
        for (i, r) in self.roles.iter().enumerate() {
            if let Some((_, name)) = r {
                let t = &self.bag.topics[i];
                let id = if t.schema_encoding == "ros2msg" && !t.schema_text.is_empty() {
                    let hash = t.metadata.get("topic_type_hash").map(String::as_str);
                    out.add_topic_with_schema(
                        name,
                        &t.ty,
                        &t.schema_text,
                        OfferedQos::DEFAULT,
                        hash,
                    )?
                } else {
                    out.add_topic(name, &t.ty, OfferedQos::DEFAULT)?
                };
                out_ids[i] = Some(id);
            }
        }
        let pred_id = out.add_topic(
            &cfg.topics.prediction,
            defs::DUST_PREDICTION,
            OfferedQos::LATCHED,
        )?;
        let hist_id = out.add_topic(
            &cfg.topics.height_histogram,
            defs::HEIGHT_HISTOGRAM,
            OfferedQos::LATCHED,
        )?;
        let status_id = out.add_topic(
            &cfg.topics.status,
            defs::PREDICTOR_STATUS,
            OfferedQos::DEFAULT,
        )?;
        let marker_id =
            out.add_topic(&cfg.topics.markers, defs::MARKER_ARRAY, OfferedQos::LATCHED)?;
        let tf_id = out.add_topic(
            crate::ros::tf::TF_STATIC,
            defs::TF_MESSAGE,
            OfferedQos::LATCHED,
        )?;
        let plume_id = match &plume {
            Some(_) => Some(out.add_topic(
                &cfg.topics.plume,
                defs::PLUME_PREDICTION,
                OfferedQos::LATCHED,
            )?),
            None => None,
        };

        let mut inputs: Vec<InputTopic> = Vec::new();
        let mut input_of = vec![usize::MAX; self.bag.topics.len()];
        for (i, r) in self.roles.iter().enumerate() {
            if let Some((_, name)) = r {
                input_of[i] = inputs.len();
                inputs.push(InputTopic {
                    name: name.clone(),
                    bag_name: self.bag.topics[i].name.clone(),
                    messages: 0,
                    undecodable: 0,
                    first_error: None,
                });
            }
        }
        let used: Vec<_> = self.inputs().collect();
        // The bag's span is its inputs' (a node's recording starts with its parameters).
        let mut input_times = used
            .iter()
            .filter(|(_, r)| *r != Role::Parameters)
            .map(|(m, _)| m.log_time_ns);
        let t0_ns = input_times.next().unwrap_or(0);
        let t_end_ns = input_times.next_back().unwrap_or(t0_ns);
        let mut rows = Vec::new();
        let mut statuses = Vec::new();
        let mut plumes = Vec::new();

        let atlas = match &cfg.atlas {
            Some(path) => Some(
                AtlasPath::load(
                    path,
                    predictor.config(),
                    &cfg.predictor_config.display().to_string(),
                    crate::ros::plume::bed_plume(cfg)
                        .map_err(BagError::Other)?
                        .as_ref(),
                )
                .map_err(BagError::Other)?,
            ),
            None => None,
        };
        let t_end_s = s_from_ns(t_end_ns);
        let mut dem = DemModel {
            bed_plume: plume
                .as_ref()
                .filter(|_| cfg.plume_with_bed)
                .map(|(track, _)| track.config().clone()),
            ..DemModel::default()
        };
        let crater_id = if cfg.plume_with_bed {
            Some(out.add_topic(
                &cfg.topics.crater,
                defs::CRATER_PREDICTION,
                OfferedQos::LATCHED,
            )?)
        } else {
            None
        };
        let mut craters = Vec::new();
        let mut writes = Writes {
            out: &mut out,
            frame_id: &cfg.frame_id,
            pred_id,
            hist_id,
            status_id,
            marker_id,
            tf_id,
            disc_diameter_m: predictor.config().lander.disc_diameter_m,
            t0_s: s_from_ns(t0_ns),
            rows: &mut rows,
            statuses: &mut statuses,
            plume_id,
            plumes: &mut plumes,
            crater_id,
            craters: &mut craters,
        };
        let mut run_due = |gate: &mut Gate,
                           track: Option<&PlumeTrack>,
                           until_s: f64,
                           refine_with_dem: bool,
                           writes: &mut Writes,
                           progress: &mut dyn FnMut(ReplayProgress)|
         -> Result<(), BagError> {
            loop {
                let due = gate.due_s().filter(|&d| d <= until_s);
                let done = dem
                    .running
                    .as_ref()
                    .map(|r| r.done_s)
                    .filter(|&d| d <= until_s);
                match (due, done) {
                    (None, None) => return Ok(()),
                    // A DEM run ends: published unless superseded; the next pending one starts.
                    (due, Some(t)) if due.is_none_or(|d| t <= d) => {
                        let r = dem.running.take().expect("running");
                        if r.done_s <= t_end_s
                            && !(atlas.is_some() && gate.superseded(&r.job.candidate.touchdown))
                        {
                            writes.answer(&r.job, r.result, t)?;
                        }
                        if let Some(job) = dem.pending.take() {
                            dem.start(job, t, predictor, &self.options, t_end_s, progress, writes)?;
                        }
                    }
                    (Some(d), _) => {
                        let Some(job) = gate.start(d) else {
                            return Ok(());
                        };
                        // The blown-bed path's descent so far (None without one), built once
                        // for the atlas's answer and the DEM's job.
                        let descent = track.and_then(PlumeTrack::descent);
                        let answer = atlas
                            .as_ref()
                            .map(|a| a.answer_blown(&job, descent.as_deref(), &cfg.frame_id));
                        match answer {
                            Some(Ok((outcome, crater))) => {
                                writes.outcome(&job, &outcome, d)?;
                                if let Some(c) = crater {
                                    writes.crater(c, d)?;
                                }
                                if refine_with_dem {
                                    dem.submit(
                                        DemJob::new(job, "refined by the DEM", descent),
                                        d,
                                        predictor,
                                        &self.options,
                                        t_end_s,
                                        progress,
                                        writes,
                                    )?;
                                }
                            }
                            // Outside the atlas, or without one, the replay runs the due
                            // prediction at once, at the time the node would have started it.
                            other => {
                                let note = match other {
                                    Some(Err(why)) => format!("{why}: answered by the DEM"),
                                    _ => String::new(),
                                };
                                let job = DemJob::new(job, &note, descent);
                                writes.status(
                                    predicting_message(&job.candidate, &job.note, &cfg.frame_id),
                                    d,
                                )?;
                                progress(ReplayProgress::Predicting {
                                    bag_time_s: d - writes.t0_s,
                                });
                                let result = job.run(
                                    predictor,
                                    dem.bed_plume.as_ref(),
                                    &cfg.frame_id,
                                    &mut |_| {},
                                );
                                writes.answer(&job, result, d)?;
                            }
                        }
                    }
                    (None, Some(_)) => unreachable!("handled above"),
                }
            }
        };

        let total = used.len();
        // The configuration as the recorded node's parameters say at each instant.
        let mut live = cfg.clone();
        let mut parameters_of: Option<String> = None;
        // Messages of one log time are one instant: its inputs are judged together once all
        // are in (`Gate::settle`, before the next instant), what is due by then starts before
        // the first of them, and a change they bring starts at its due time. The node takes an
        // instant alike, so the order in which its inputs reach it over their separate topics
        // does not matter.
        let mut instant_ns = None;
        for (k, &(m, role)) in used.iter().enumerate() {
            let now_s = s_from_ns(m.log_time_ns);
            if instant_ns != Some(m.log_time_ns) {
                if let Some(t) = instant_ns {
                    settle(&mut gate, &mut plume, &mut writes, s_from_ns(t))?;
                }
                instant_ns = Some(m.log_time_ns);
                run_due(
                    &mut gate,
                    plume.as_ref().map(|p| &p.0),
                    now_s,
                    live.refine_with_dem,
                    &mut writes,
                    progress,
                )?;
            }
            if let Some(id) = out_ids[m.topic] {
                writes
                    .out
                    .write(id, m.log_time_ns, m.publish_time_ns, &m.data)?;
            }
            let info = &mut inputs[input_of[m.topic]];
            info.messages += 1;
            if role == Role::Parameters {
                // The node's parameters (of the first node to announce this node's
                // parameters, or else of a node of the default name), applied as the node
                // applied them: its announced starting values of what may change at run time,
                // then each change. Another node's are not ours.
                let applied = cdr::decode::<ParameterEvent>(&m.data)
                    .map_err(|e| e.to_string())
                    .and_then(|e| {
                        use crate::ros::parameters as params;
                        let announce = e.new_parameters.iter().any(|p| p.name == "max_rate_hz");
                        let default_name = e.node.rsplit('/').next() == Some(crate::ros::NODE_NAME);
                        if parameters_of.is_none() && (announce || default_name) {
                            parameters_of = Some(e.node.clone());
                        }
                        if parameters_of.as_deref() != Some(e.node.as_str()) {
                            return Ok(());
                        }
                        let mut changes = Vec::new();
                        for p in &e.new_parameters {
                            if params::spec(&p.name).is_some_and(|s| !s.read_only) {
                                changes
                                    .push((p.name.clone(), params::from_ros(&p.name, &p.value)?));
                            }
                        }
                        changes.extend(params::changes_in(&e)?);
                        if changes.is_empty() {
                            return Ok(());
                        }
                        let (next, _) =
                            crate::ros::parameters::apply(&live, &changes).map_err(|r| r.0)?;
                        gate.reconfigure(&next);
                        if let Some((track, _)) = plume.as_mut() {
                            track.reconfigure(&next);
                        }
                        live = next;
                        Ok(())
                    });
                if let Err(e) = applied {
                    info.undecodable += 1;
                    info.first_error
                        .get_or_insert_with(|| format!("message at log time {now_s:.6} s: {e}"));
                }
                continue;
            }
            let decoded = match role {
                Role::Velocity => cdr::decode::<TwistStamped>(&m.data).map(Input::Velocity),
                Role::Attitude => cdr::decode::<QuaternionStamped>(&m.data).map(Input::Attitude),
                Role::Altitude => super::decode_range(&m.data).map(Input::Altitude),
                Role::Thrust => cdr::decode::<WrenchStamped>(&m.data).map(Input::Thrust),
                Role::Parameters => unreachable!("taken above"),
            };
            match decoded {
                Ok(input) => {
                    if let Some(r) = gate.receive(input, now_s) {
                        writes.status(rejection_message(&r, &cfg.frame_id), now_s)?;
                    }
                }
                Err(e) => {
                    info.undecodable += 1;
                    info.first_error
                        .get_or_insert_with(|| format!("message at log time {now_s:.6} s: {e}"));
                }
            }
            if k % 64 == 0 || k + 1 == total {
                progress(ReplayProgress::Messages { done: k + 1, total });
            }
        }
        if let Some(t) = instant_ns {
            settle(&mut gate, &mut plume, &mut writes, s_from_ns(t))?;
        }
        // What was still pending when the bag ended starts when the node would have run it.
        run_due(
            &mut gate,
            plume.as_ref().map(|p| &p.0),
            f64::INFINITY,
            live.refine_with_dem,
            &mut writes,
            progress,
        )?;
        out.finish()?;

        let skipped_topics = self
            .bag
            .topics
            .iter()
            .zip(&self.roles)
            .filter(|(_, r)| r.is_none())
            .map(|(t, _)| (t.name.clone(), t.count))
            .collect();
        Ok(ReplayReport {
            input: self.bag.path.clone(),
            output: output.to_path_buf(),
            inputs,
            skipped_topics,
            rows,
            statuses,
            plumes,
            craters,
            rejected_inputs: gate.rejected(),
            damage: self.bag.damage.clone(),
            bag_duration_s: s_from_ns(t_end_ns.saturating_sub(t0_ns)),
            wall_s: wall.elapsed().as_secs_f64(),
        })
    }
}

/// Judges the instant at `t_s` (as the node does when the next one begins): the touchdown's
/// refusal, then the plume's answer to its thrust.
fn settle(
    gate: &mut Gate,
    plume: &mut Option<(PlumeTrack, PlumeSolver)>,
    writes: &mut Writes,
    t_s: f64,
) -> Result<(), BagError> {
    if let Some(r) = gate.settle() {
        writes.status(rejection_message(&r, writes.frame_id), t_s)?;
    }
    if let Some((track, solver)) = plume.as_mut() {
        let event = track.settle(gate);
        writes.plume(event, solver, t_s)?;
    }
    Ok(())
}

/// The topic carries `ty` in CDR (checked against its schema's fields when it has one).
pub(crate) fn check_topic(t: &Topic, ty: &str) -> Result<(), String> {
    if t.message_encoding != "cdr" {
        return Err(format!(
            "message encoding is {:?}, expected cdr",
            t.message_encoding
        ));
    }
    if t.ty.is_empty() {
        return Err(format!("the channel has no schema, expected {ty}"));
    }
    if t.schema_encoding == "ros2msg" && !t.schema_text.is_empty() {
        defs::check_schema(ty, &t.ty, &t.schema_text)
    } else if defs::short_name(&t.ty) == defs::short_name(ty) {
        Ok(())
    } else {
        Err(format!("schema is {}, expected {ty}", t.ty))
    }
}

impl ReplayReport {
    /// Bag seconds replayed per wall second.
    pub fn speed(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.bag_duration_s / self.wall_s
        } else {
            f64::INFINITY
        }
    }

    /// Predictions published (status OK: the prediction topic carries nothing else).
    pub fn predictions(&self) -> impl Iterator<Item = &ReplayRow> {
        self.rows
            .iter()
            .filter(|r| r.message.status == DustPrediction::STATUS_OK)
    }

    /// Status-topic messages of `status` ([`PredictorStatus::REJECTED_INPUT`], ...).
    pub fn statuses_of(&self, status: u8) -> impl Iterator<Item = &StatusRow> {
        self.statuses
            .iter()
            .filter(move |r| r.message.status == status)
    }

    /// The report as the CLI's `--json` prints it: the bag, the counts, the speed, one row
    /// per prediction-topic message and one per status-topic message.
    pub fn json(&self) -> serde_json::Value {
        let rows: Vec<_> = self
            .rows
            .iter()
            .map(|r| {
                let v = &r.message.touchdown_velocity;
                serde_json::json!({
                    "bag_time_s": r.bag_time_s,
                    "status": r.message.status,
                    "message": r.message.message,
                    "touchdown_velocity_mps": [v.x, v.y, v.z],
                    "max_height_m": r.message.max_height_m,
                    "peak_levitated_count": r.message.peak_levitated_count,
                    "scale_height_m": r.message.scale_height_m,
                    "cloud_top_at_peak_m": r.prediction.as_ref().map(|p| p.cloud_top_at_peak_m),
                })
            })
            .collect();
        let statuses: Vec<_> = self
            .statuses
            .iter()
            .map(|r| {
                let v = &r.message.touchdown_velocity;
                serde_json::json!({
                    "bag_time_s": r.bag_time_s,
                    "status": r.message.status,
                    "kind": r.message.kind,
                    "message": r.message.message,
                    "touchdown_velocity_mps": [v.x, v.y, v.z],
                })
            })
            .collect();
        let plumes: Vec<_> = self
            .plumes
            .iter()
            .map(|r| {
                let m = &r.message;
                let finite = |v: f64| v.is_finite().then_some(v);
                serde_json::json!({
                    "bag_time_s": r.bag_time_s,
                    "state": m.state,
                    "nozzle_altitude_m": m.nozzle_altitude_m,
                    "thrust_n": m.thrust_n,
                    "erosion_rate_kg_per_s": m.erosion_rate_kg_per_s,
                    "eroded_mass_kg": m.eroded_mass_kg,
                    "ejecta_angle_median_deg": finite(m.ejecta_angle_median_deg),
                })
            })
            .collect();
        let craters: Vec<_> = self
            .craters
            .iter()
            .map(|r| {
                let m = &r.message;
                serde_json::json!({
                    "bag_time_s": r.bag_time_s,
                    "descent_instants": m.descent_instants,
                    "crater_depth_m": m.crater_depth_m,
                    "crater_radius_m": m.crater_radius_m,
                    "grains_handed_off": m.grains_handed_off,
                    "peak_levitated_count_unblown": m.peak_levitated_count_unblown,
                })
            })
            .collect();
        serde_json::json!({
            "input": self.input,
            "output": self.output,
            "predictions": self.predictions().count(),
            "plumes": plumes,
            "craters": craters,
            "statuses": statuses,
            "rejected_inputs": self.rejected_inputs,
            "damage": self.damage,
            "bag_duration_s": self.bag_duration_s,
            "wall_s": self.wall_s,
            "bag_s_per_wall_s": self.speed(),
            "rows": rows,
        })
    }

    /// The summary table the CLI prints.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(s, "replay of {}", self.input.display());
        for i in &self.inputs {
            let renamed = if i.bag_name != i.name {
                format!(" (bag: {})", i.bag_name)
            } else {
                String::new()
            };
            let _ = write!(s, "  {}{renamed}: {} messages", i.name, i.messages);
            if i.undecodable > 0 {
                let _ = write!(
                    s,
                    ", {} undecodable, skipped (first: {})",
                    i.undecodable,
                    i.first_error.as_deref().unwrap_or("")
                );
            }
            s.push('\n');
        }
        for (t, n) in &self.skipped_topics {
            let _ = writeln!(s, "  {t}: {n} messages, not an input (skipped)");
        }
        if let Some(d) = &self.damage {
            let _ = writeln!(s, "  DAMAGED BAG: {d}; replayed what precedes");
        }
        let _ = writeln!(
            s,
            "\n{:>8} {:>7} {:>6} {:>9} {:>10} {:>7} {:>8} {:>7}  status",
            "bag t s", "v m/s", "ang °", "max h m", "cloud top", "peak N", "H mm", "wall s"
        );
        // Answers and statuses in time order (a status first at the same time: a run is
        // announced before its answer).
        let mut order: Vec<(f64, usize, usize)> = self
            .statuses
            .iter()
            .enumerate()
            .map(|(i, r)| (r.bag_time_s, 0, i))
            .chain(
                self.rows
                    .iter()
                    .enumerate()
                    .map(|(i, r)| (r.bag_time_s, 1, i)),
            )
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let speed_angle = |v: &crate::ros::msgs::Vector3| {
            let speed = (v.x * v.x + v.y * v.y + v.z * v.z).sqrt();
            let angle = if speed > 0.0 {
                (v.x.hypot(v.y)).atan2(-v.z).to_degrees()
            } else {
                0.0
            };
            (speed, angle)
        };
        for (_, which, i) in order {
            if which == 1 {
                let r = &self.rows[i];
                let m = &r.message;
                let (speed, angle) = speed_angle(&m.touchdown_velocity);
                let p = r.prediction.as_ref();
                let _ = writeln!(
                    s,
                    "{:>8.3} {:>7.3} {:>6.1} {:>9.3} {:>10.3} {:>7} {:>8.1} {:>7.1}  ok",
                    r.bag_time_s,
                    speed,
                    angle,
                    m.max_height_m,
                    p.map_or(f64::NAN, |p| p.cloud_top_at_peak_m),
                    m.peak_levitated_count,
                    m.scale_height_m * 1e3,
                    p.map_or(f64::NAN, |p| p.wall_time_s),
                );
                continue;
            }
            let r = &self.statuses[i];
            let m = &r.message;
            let (speed, angle) = speed_angle(&m.touchdown_velocity);
            let what = match m.status {
                PredictorStatus::REJECTED_INPUT => "rejected",
                PredictorStatus::PREDICTING => "predicting",
                _ => "FAILED",
            };
            let _ = writeln!(
                s,
                "{:>8.3} {:>7.3} {:>6.1} {:>9} {:>10} {:>7} {:>8} {:>7}  {what} ({}): {}",
                r.bag_time_s, speed, angle, "-", "-", "-", "-", "-", m.kind, m.message
            );
        }
        let _ = writeln!(
            s,
            "\n{} predictions, {} inputs refused; {:.2} s of bag in {:.2} s wall ({:.3} bag s per wall s); written to {}",
            self.predictions().count(),
            self.rejected_inputs,
            self.bag_duration_s,
            self.wall_s,
            self.speed(),
            self.output.display()
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remaps_must_be_two_absolute_names() {
        assert_eq!(
            parse_remap("/a/v=/lander/velocity").unwrap(),
            ("/a/v".to_string(), "/lander/velocity".to_string())
        );
        assert!(parse_remap("/a").is_err());
        assert!(parse_remap("a=/b").is_err());
        assert!(parse_remap("/a=").is_err());
    }
}
