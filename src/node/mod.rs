//! The ROS 2 node over DDS (ros2-client): subscriptions to the lander's state, a prediction
//! worker on its own thread (the DEM runs on rayon inside it), publications of valid answers
//! (predictions, histograms, their 3-D markers and the frames on `/tf_static`, latched), of
//! everything else (refusals, runs started, failures) on the status topic, and of 1 Hz
//! diagnostics. The tokio side only moves messages and decides when to predict, so it stays
//! responsive while a prediction runs.

mod action;
mod dds;
mod parameters;
mod worker;

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use futures::StreamExt;
use ros2_client::action::GoalEndStatus;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use tokio::sync::mpsc;

pub use dds::participant;
use dds::{diagnostics_qos, input_qos, latched_qos, status_qos};
use worker::{Slot, WorkerEvent, WorkerState, spawn_worker};

use crate::bag::record::Recorder;
use crate::bag::s_from_ns;
use crate::bag::write::{OfferedQos, TopicId};
use crate::config::LandingConfig;
use crate::predict::PredictError;
use crate::ros::args::RosArgs;
use crate::ros::blown::DemJob;
use crate::ros::config::{NodeConfig, ServiceMapping, split_topic};
use crate::ros::definitions as defs;
use crate::ros::diagnostics::{AtlasState, Diagnostics, InputTopic};
use crate::ros::gate::{
    AtlasPath, Gate, Input, Outcome, outcome_messages, predicting_message, rejection_message,
};
use crate::ros::input::Candidate;
use crate::ros::markers::cloud_markers;
use crate::ros::msgs::{
    Clock, CraterPrediction, DiagnosticArray, DustPrediction, Header, HeightHistogram, MarkerArray,
    PlumePrediction, PredictRequest, PredictResponse, PredictorStatus, Quaternion,
    QuaternionStamped, Range, TfMessage, Time, TwistStamped, WrenchStamped,
};
use crate::ros::plume::{PlumeEvent, PlumeJob, load_plume_path, plume_failure};

pub use crate::ros::NODE_NAME;

impl ros2_client::Message for PredictRequest {}
impl ros2_client::Message for PredictResponse {}

/// Streams `sub` into `tx` (wrapped by `wrap`) from a task of its own, until either side ends;
/// an undecodable message is logged and skipped.
fn forward<M>(
    sub: ros2_client::Subscription<M>,
    what: &'static str,
    wrap: fn(M) -> Input,
    tx: mpsc::UnboundedSender<Input>,
) where
    M: 'static + Send + Sync + for<'de> serde::Deserialize<'de>,
{
    tokio::spawn(async move {
        let mut s = std::pin::pin!(sub.async_stream());
        while let Some(r) = s.next().await {
            match r {
                Ok((m, _)) => {
                    if tx.send(wrap(m)).is_err() {
                        break;
                    }
                }
                Err(e) => tracing::warn!("{what}: undecodable message: {e:?}"),
            }
        }
    });
}

/// The recording of a run: every input as received, every output as published.
struct Recording {
    rec: Recorder,
    velocity: TopicId,
    attitude: TopicId,
    altitude: TopicId,
    prediction: TopicId,
    histogram: TopicId,
    status: TopicId,
    diagnostics: TopicId,
    markers: TopicId,
    tf_static: TopicId,
    parameters: TopicId,
    /// The plume path's thrust in and answers out (None: no plume path).
    plume: Option<(TopicId, TopicId)>,
    /// The blown-bed path's craters out (None: no blown-bed path).
    crater: Option<TopicId>,
}

impl Recording {
    fn start(
        path: &Path,
        t: &crate::ros::config::Topics,
        tf_static: &str,
        with_plume: bool,
        with_bed: bool,
    ) -> Result<Self> {
        let mut topics: Vec<(&str, &str, OfferedQos)> = vec![
            (&t.velocity, defs::TWIST_STAMPED, OfferedQos::DEFAULT),
            (&t.attitude, defs::QUATERNION_STAMPED, OfferedQos::DEFAULT),
            (&t.altitude, defs::RANGE, OfferedQos::DEFAULT),
            (&t.prediction, defs::DUST_PREDICTION, OfferedQos::LATCHED),
            (
                &t.height_histogram,
                defs::HEIGHT_HISTOGRAM,
                OfferedQos::LATCHED,
            ),
            (&t.status, defs::PREDICTOR_STATUS, OfferedQos::DEFAULT),
            (&t.diagnostics, defs::DIAGNOSTIC_ARRAY, OfferedQos::DEFAULT),
            (&t.markers, defs::MARKER_ARRAY, OfferedQos::LATCHED),
            (tf_static, defs::TF_MESSAGE, OfferedQos::LATCHED),
            (
                crate::ros::parameters::PARAMETER_EVENTS,
                defs::PARAMETER_EVENT,
                OfferedQos::DEFAULT,
            ),
        ];
        if with_plume {
            topics.push((&t.thrust, defs::WRENCH_STAMPED, OfferedQos::DEFAULT));
            topics.push((&t.plume, defs::PLUME_PREDICTION, OfferedQos::LATCHED));
        }
        if with_bed {
            topics.push((&t.crater, defs::CRATER_PREDICTION, OfferedQos::LATCHED));
        }
        let (rec, ids) = Recorder::start(path, &topics)
            .with_context(|| format!("recording to {}", path.display()))?;
        Ok(Recording {
            rec,
            velocity: ids[0],
            attitude: ids[1],
            altitude: ids[2],
            prediction: ids[3],
            histogram: ids[4],
            status: ids[5],
            diagnostics: ids[6],
            markers: ids[7],
            tf_static: ids[8],
            parameters: ids[9],
            plume: with_plume.then(|| (ids[10], ids[11])),
            crater: with_bed.then(|| ids[ids.len() - 1]),
        })
    }

    fn input(&self, m: &Input, t_ns: u64) {
        match m {
            Input::Velocity(v) => self.rec.record(self.velocity, t_ns, v),
            Input::Attitude(a) => self.rec.record(self.attitude, t_ns, a),
            Input::Altitude(r) => self.rec.record(self.altitude, t_ns, r),
            Input::Thrust(w) => {
                if let Some((thrust, _)) = self.plume {
                    self.rec.record(thrust, t_ns, w)
                }
            }
        }
    }
}

/// Which input `m` is, and its stamp.
fn input_topic(m: &Input) -> (InputTopic, Time) {
    match m {
        Input::Velocity(v) => (InputTopic::Velocity, v.header.stamp),
        Input::Attitude(a) => (InputTopic::Attitude, a.header.stamp),
        Input::Altitude(r) => (InputTopic::Altitude, r.header.stamp),
        Input::Thrust(w) => (InputTopic::Thrust, w.header.stamp),
    }
}

fn wall_ns() -> u64 {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    d.as_nanos().min(u64::MAX as u128) as u64
}

/// The answer to a what-if (`~/predict`, `~/predict_touchdown`) of `outcome`.
fn response(c: &Candidate, outcome: &Outcome, frame_id: &str) -> PredictResponse {
    match outcome_messages(c, outcome, frame_id) {
        Ok((msg, _)) => PredictResponse {
            accepted: true,
            message: msg.message.clone(),
            prediction: msg,
        },
        Err(st) => refusal(st.message),
    }
}

fn refusal(message: String) -> PredictResponse {
    PredictResponse {
        accepted: false,
        message,
        ..PredictResponse::default()
    }
}

/// Where a what-if goes: answered now (from the atlas, or refused), or to the DEM worker.
enum WhatIfRoute {
    Answered(Box<PredictResponse>),
    Dem(Candidate),
}

/// Routes the what-if `req` (`what` names the service or action in logs): refused when the
/// input rules refuse it, answered from `atlas` when it covers the touchdown and the DEM is not
/// asked for, refused when the DEM worker has failed, else for the DEM.
#[allow(clippy::too_many_arguments)]
fn route_what_if(
    req: &PredictRequest,
    what: &str,
    live: &NodeConfig,
    touchdown: &crate::config::TouchdownConfig,
    atlas: Option<&AtlasPath>,
    worker: &WorkerState,
    frame_id: &str,
    stamp: Time,
) -> WhatIfRoute {
    let c = match crate::ros::input::what_if(
        req.touchdown_velocity,
        req.attitude,
        &live.input,
        touchdown,
        stamp,
    ) {
        Ok(c) => c,
        Err(why) => {
            tracing::warn!("{what} refused: {why}");
            return WhatIfRoute::Answered(Box::new(refusal(why)));
        }
    };
    match atlas.filter(|_| !req.use_dem).map(|a| a.answer(&c)) {
        Some(Ok(outcome)) => {
            return WhatIfRoute::Answered(Box::new(response(&c, &outcome, frame_id)));
        }
        Some(Err(why)) => tracing::info!("{what}: {why}: answered by the DEM"),
        None => {}
    }
    if let WorkerState::Failed(e) = worker {
        return WhatIfRoute::Answered(Box::new(refusal(format!("no DEM predictions: {e}"))));
    }
    WhatIfRoute::Dem(c)
}

/// Runs the node until `shutdown` resolves. Returns after the worker has stopped and the
/// recording (if `record` names a file or bag directory) is finished.
pub async fn run(
    cfg: NodeConfig,
    record: Option<&Path>,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<()> {
    run_with(cfg, &RosArgs::default(), record, shutdown).await
}

/// [`run`] under the ROS arguments `ros`: the node's name and namespace, its topics expanded
/// in that namespace and remapped (parameters are the caller's: [`NodeConfig::apply_parameters`]).
pub async fn run_with(
    mut cfg: NodeConfig,
    ros: &RosArgs,
    record: Option<&Path>,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<()> {
    cfg.resolve_topics(ros)?;
    let node_name = ros.node_name(NODE_NAME).to_string();
    let namespace = ros.namespace().to_string();
    let use_sim_time = match ros
        .parameters(NODE_NAME)?
        .iter()
        .rev()
        .find(|(k, _)| k == "use_sim_time")
    {
        None => false,
        Some((_, serde_json::Value::Bool(b))) => *b,
        Some((_, v)) => anyhow::bail!("parameter use_sim_time:={v}: must be true or false"),
    };
    // The node's clock (ROS's `use_sim_time`): the wall clock, or the latest `/clock` (0 until
    // one arrives). Everything that judges or records by time reads it, so a bag played with
    // `--clock` is judged by its own time and a recording replays as the node decided.
    let sim_ns = use_sim_time.then(|| Arc::new(AtomicU64::new(0)));
    let now_ns = || match &sim_ns {
        Some(t) => t.load(Ordering::Acquire),
        None => wall_ns(),
    };
    let landing = LandingConfig::load(&cfg.predictor_config)
        .with_context(|| format!("predictor_config {}", cfg.predictor_config.display()))?;
    let domain = cfg.resolved_domain()?;
    let range = cfg.resolved_discovery()?;
    tracing::info!("{namespace}/{node_name}: domain {domain}, discovery {range:?}");
    let tf_static_name = ros.resolve(crate::ros::tf::TF_STATIC, NODE_NAME)?;
    let plume_path = load_plume_path(&cfg).map_err(anyhow::Error::msg)?;
    let recording = record
        .map(|p| {
            Recording::start(
                p,
                &cfg.topics,
                &tf_static_name,
                plume_path.is_some(),
                cfg.plume_with_bed,
            )
        })
        .transpose()?;
    let context = Context::from_domain_participant(participant(domain, range)?)
        .context("creating the ROS 2 context")?;
    let mut node = context
        .new_node(
            NodeName::new(&namespace, &node_name).context("node name")?,
            // The node serves its own parameter services (`parameters`), with descriptions
            // and ranges.
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .context("creating the ROS 2 node")?;
    tokio::spawn(node.spinner().context("node spinner")?.spin());

    let topic = |node: &ros2_client::Node, name: &str, pkg: &str, ty: &str, qos: &QosProfile| {
        let (ns, base) = split_topic(name).map_err(|e| anyhow::anyhow!("topic {name}: {e}"))?;
        node.create_topic(
            &Name::new(&ns, &base).map_err(|e| anyhow::anyhow!("topic {name}: {e:?}"))?,
            MessageTypeName::new(pkg, ty),
            qos,
        )
        .with_context(|| format!("topic {name}"))
    };
    let t = &cfg.topics;
    let (iq, lq, sq, dq) = (input_qos(), latched_qos(), status_qos(), diagnostics_qos());
    let vel_topic = topic(&node, &t.velocity, "geometry_msgs", "TwistStamped", &iq)?;
    let att_topic = topic(
        &node,
        &t.attitude,
        "geometry_msgs",
        "QuaternionStamped",
        &iq,
    )?;
    let alt_topic = topic(&node, &t.altitude, "sensor_msgs", "Range", &iq)?;
    let pred_topic = topic(
        &node,
        &t.prediction,
        "lunar_dust_msgs",
        "DustPrediction",
        &lq,
    )?;
    let hist_topic = topic(
        &node,
        &t.height_histogram,
        "lunar_dust_msgs",
        "HeightHistogram",
        &lq,
    )?;
    let status_topic = topic(&node, &t.status, "lunar_dust_msgs", "PredictorStatus", &sq)?;
    let diag_topic = topic(
        &node,
        &t.diagnostics,
        "diagnostic_msgs",
        "DiagnosticArray",
        &dq,
    )?;
    let vel_sub = node.create_subscription::<TwistStamped>(&vel_topic, Some(iq.clone()))?;
    let att_sub = node.create_subscription::<QuaternionStamped>(&att_topic, Some(iq.clone()))?;
    let alt_sub = node.create_subscription::<Range>(&alt_topic, Some(iq.clone()))?;
    let pred_pub = node.create_publisher::<DustPrediction>(&pred_topic, Some(lq.clone()))?;
    let hist_pub = node.create_publisher::<HeightHistogram>(&hist_topic, Some(lq.clone()))?;
    let status_pub = node.create_publisher::<PredictorStatus>(&status_topic, Some(sq.clone()))?;
    let diag_pub = node.create_publisher::<DiagnosticArray>(&diag_topic, Some(dq.clone()))?;
    let marker_topic = topic(&node, &t.markers, "visualization_msgs", "MarkerArray", &lq)?;
    let marker_pub = node.create_publisher::<MarkerArray>(&marker_topic, Some(lq.clone()))?;
    // The plume path: thrust in, the plume's steady state out.
    let (thrust_sub, plume_pub) = match &plume_path {
        Some(_) => {
            let thrust = topic(&node, &t.thrust, "geometry_msgs", "WrenchStamped", &iq)?;
            let out = topic(&node, &t.plume, "lunar_dust_msgs", "PlumePrediction", &lq)?;
            (
                Some(node.create_subscription::<WrenchStamped>(&thrust, Some(iq.clone()))?),
                Some(node.create_publisher::<PlumePrediction>(&out, Some(lq.clone()))?),
            )
        }
        None => (None, None),
    };
    // The blown-bed path: the crater beside each DEM touchdown.
    let crater_pub = if cfg.plume_with_bed {
        let out = topic(&node, &t.crater, "lunar_dust_msgs", "CraterPrediction", &lq)?;
        Some(node.create_publisher::<CraterPrediction>(&out, Some(lq.clone()))?)
    } else {
        None
    };
    let tf_topic = topic(&node, &tf_static_name, "tf2_msgs", "TFMessage", &lq)?;
    let tf_pub = node.create_publisher::<TfMessage>(&tf_topic, Some(lq.clone()))?;
    let disc_diameter_m = landing.lander.disc_diameter_m;
    // The frames (`/tf_static`), published (and recorded) at start with the disc level and
    // again with each answer's attitude.
    let publish_frames = |header: &Header, attitude: Quaternion, t_ns: u64| {
        let tf = crate::ros::tf::frames(header, attitude);
        if let Some(r) = &recording {
            // Before the first /clock (use_sim_time) there is no time to record it at; each
            // answer states the frames again.
            if t_ns > 0 {
                r.rec.record(r.tf_static, t_ns, &tf);
            }
        }
        if let Err(e) = tf_pub.publish(tf) {
            tracing::warn!("publishing {tf_static_name}: {e:?}");
        }
    };
    {
        let t_ns = now_ns();
        let header = Header {
            stamp: Time::from_secs_f64(s_from_ns(t_ns)),
            frame_id: cfg.frame_id.clone(),
        };
        publish_frames(&header, Quaternion::default(), t_ns);
    }
    // What-if predictions on ~/predict; requests stream into the loop from a task of their own.
    let service_name = ros.resolve("~/predict", NODE_NAME)?;
    let (sns, sbase) =
        split_topic(&service_name).map_err(|e| anyhow::anyhow!("service {service_name}: {e}"))?;
    let mapping = match cfg.service_mapping {
        ServiceMapping::Enhanced => ros2_client::ServiceMapping::Enhanced,
        ServiceMapping::Cyclone => ros2_client::ServiceMapping::Cyclone,
    };
    let server = Arc::new(
        node.create_server::<PredictRequest, PredictResponse>(
            mapping,
            &Name::new(&sns, &sbase)
                .map_err(|e| anyhow::anyhow!("service {service_name}: {e:?}"))?,
            &ros2_client::ServiceTypeName::new("lunar_dust_msgs", "Predict"),
            sq.clone(),
            sq.clone(),
        )
        .with_context(|| format!("service {service_name}"))?,
    );
    let (req_tx, mut req_rx) = mpsc::unbounded_channel();
    parameters::forward(&server, "~/predict", |id, q| (id, q), req_tx);
    let what_if_touchdown = landing.touchdown.clone();
    let respond = |id: ros2_client::RmwRequestId, r: PredictResponse| {
        if let Err(e) = server.send_response(id, r) {
            tracing::warn!("~/predict: replying: {e:?}");
        }
    };

    // The parameter services; `live` is the configuration as the parameters now say.
    let (param_tx, mut param_rx) = mpsc::unbounded_channel();
    let param_services =
        parameters::ParameterServices::start(&mut node, &context, mapping, use_sim_time, param_tx)?;
    let mut live = cfg.clone();

    // Each subscription streams into one channel from its own task.
    let (in_tx, mut in_rx) = mpsc::unbounded_channel::<Input>();
    forward(vel_sub, "velocity", Input::Velocity, in_tx.clone());
    forward(att_sub, "attitude", Input::Attitude, in_tx.clone());
    if let Some(sub) = thrust_sub {
        forward(sub, "thrust", Input::Thrust, in_tx.clone());
    }
    forward(alt_sub, "altitude", Input::Altitude, in_tx);
    let (clock_tx, mut clock_rx) = mpsc::unbounded_channel::<u64>();
    if let Some(sim) = &sim_ns {
        let name = ros.resolve("/clock", NODE_NAME)?;
        let clock_topic = topic(&node, &name, "rosgraph_msgs", "Clock", &iq)?;
        let clock_sub = node.create_subscription::<Clock>(&clock_topic, Some(iq.clone()))?;
        let sim = sim.clone();
        tokio::spawn(async move {
            let mut s = std::pin::pin!(clock_sub.async_stream());
            while let Some(r) = s.next().await {
                match r {
                    Ok((c, _)) => {
                        let t = c.clock;
                        let ns = (t.sec.max(0) as u64) * 1_000_000_000 + t.nanosec as u64;
                        sim.store(ns, Ordering::Release);
                        if clock_tx.send(ns).is_err() {
                            break;
                        }
                    }
                    Err(e) => tracing::warn!("clock: undecodable message: {e:?}"),
                }
            }
        });
        tracing::info!("{node_name}: simulated time from {name}");
    }

    let mut gate = Gate::new(&cfg, &landing);
    // The plume path: its decisions here, its answers on a thread of its own in the order due
    // (tens of milliseconds each), so the inputs' loop and the atlas answers do not wait.
    let (plume_job_tx, plume_job_rx) = std::sync::mpsc::channel::<(PlumeJob, Instant)>();
    let (plume_done_tx, mut plume_done_rx) = mpsc::unbounded_channel();
    let mut plume = None;
    let mut plume_thread = None;
    if let Some((track, mut solver)) = plume_path {
        gate = gate.with_thrust(track.thrust_rules(&cfg));
        tracing::info!(
            "{node_name}: plume path for {} on {}",
            track.config().lander.name,
            cfg.topics.thrust
        );
        plume = Some(track);
        plume_thread = Some(
            std::thread::Builder::new()
                .name("plume-answers".into())
                .spawn(move || {
                    for (job, due) in plume_job_rx {
                        let answer = solver.answer(&job);
                        let ms = 1e3 * due.elapsed().as_secs_f64();
                        if plume_done_tx.send((job, answer, ms)).is_err() {
                            break;
                        }
                    }
                })
                .context("starting the plume thread")?,
        );
    }
    let announced = param_services.announce(&live, now_ns());
    if let Some(r) = &recording {
        r.rec.record(r.parameters, now_ns(), &announced);
    }
    let mut diag = Diagnostics::new(&node_name, &cfg, record);
    // The atlas loads off the async threads (diagnostics say so meanwhile); due inputs wait
    // for it. A bad one leaves the node on the DEM path, saying why.
    let mut atlas: Option<AtlasPath> = None;
    let mut atlas_load = cfg.atlas.clone().map(|path| {
        let landing = landing.clone();
        let what = cfg.predictor_config.display().to_string();
        let node_cfg = cfg.clone();
        tokio::task::spawn_blocking(move || {
            let plume = crate::ros::plume::bed_plume(&node_cfg)?;
            AtlasPath::load(&path, &landing, &what, plume.as_ref())
        })
    });
    let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
    // What-ifs with feedback and cancel on ~/predict_touchdown.
    let (goal_tx, mut goal_rx) = mpsc::unbounded_channel::<action::NewGoal>();
    let goals = action::start(
        &mut node,
        &ros.resolve("~/predict_touchdown", NODE_NAME)?,
        mapping,
        slot.clone(),
        goal_tx,
    )?;
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel();
    // The blown-bed path blows the bed with the plume path's gas.
    let bed_plume = plume
        .as_ref()
        .filter(|_| cfg.plume_with_bed)
        .map(|p| p.config().clone());
    let worker = spawn_worker(
        landing,
        bed_plume,
        cfg.frame_id.clone(),
        slot.clone(),
        ev_tx,
    );

    // Publishes (and records) an answer on the prediction topic, its histogram, its markers
    // (every snapshot and the peak) and the frames with its attitude.
    let publish = |msg: DustPrediction, hist: Option<HeightHistogram>| {
        let t_ns = now_ns();
        let markers = cloud_markers(&msg, disc_diameter_m);
        let (header, attitude) = (msg.header.clone(), msg.attitude);
        if let Some(r) = &recording {
            r.rec.record(r.prediction, t_ns, &msg);
        }
        if let Err(e) = pred_pub.publish(msg) {
            tracing::warn!("publishing a prediction: {e:?}");
        }
        if let Some(h) = hist {
            if let Some(r) = &recording {
                r.rec.record(r.histogram, t_ns, &h);
            }
            if let Err(e) = hist_pub.publish(h) {
                tracing::warn!("publishing a histogram: {e:?}");
            }
        }
        if let Some(r) = &recording {
            r.rec.record(r.markers, t_ns, &markers);
        }
        if let Err(e) = marker_pub.publish(markers) {
            tracing::warn!("publishing the markers: {e:?}");
        }
        publish_frames(&header, attitude, t_ns);
    };
    // Publishes (and records) a refusal, a run started or a failure on the status topic.
    let publish_status = |msg: PredictorStatus| {
        if let Some(r) = &recording {
            r.rec.record(r.status, now_ns(), &msg);
        }
        if let Err(e) = status_pub.publish(msg) {
            tracing::warn!("publishing a status: {e:?}");
        }
    };
    // Publishes (and records) a plume answer.
    let publish_plume = |msg: PlumePrediction| {
        if let (Some(r), Some((_, id))) = (&recording, recording.as_ref().and_then(|r| r.plume)) {
            r.rec.record(id, now_ns(), &msg);
        }
        if let Some(p) = &plume_pub {
            if let Err(e) = p.publish(msg) {
                tracing::warn!("publishing a plume answer: {e:?}");
            }
        }
    };
    // Publishes a plume answer computed on the plume thread, or its failure.
    let publish_plume_answer =
        |job: PlumeJob, answer: Result<PlumePrediction, String>, ms: f64| match answer {
            Ok(msg) => {
                tracing::info!(
                    "plume: {:.1} kg/s at {:.2} m, answered {ms:.1} ms after its thrust was judged",
                    msg.erosion_rate_kg_per_s,
                    msg.nozzle_altitude_m,
                );
                publish_plume(msg);
            }
            Err(e) => {
                tracing::error!("plume answer failed: {e}");
                publish_status(plume_failure(&job, &e, &cfg.frame_id));
            }
        };
    // A failure of the node itself (no bed, no atlas): stamped now, no touchdown concerned.
    let node_failure = |kind: &str, message: &str| PredictorStatus {
        header: Header {
            stamp: Time::from_secs_f64(s_from_ns(now_ns())),
            frame_id: cfg.frame_id.clone(),
        },
        status: PredictorStatus::FAILED,
        kind: kind.into(),
        message: message.into(),
        ..Default::default()
    };
    // Publishes (and records) a blown bed's crater.
    let publish_crater = |msg: CraterPrediction| {
        if let (Some(r), Some(id)) = (&recording, recording.as_ref().and_then(|r| r.crater)) {
            r.rec.record(id, now_ns(), &msg);
        }
        if let Some(p) = &crater_pub {
            if let Err(e) = p.publish(msg) {
                tracing::warn!("publishing a crater: {e:?}");
            }
        }
    };
    // Hands a job to the DEM worker; a newer one replaces a pending one.
    let to_dem = |job: DemJob| {
        let (lock, cv) = &*slot;
        lock.lock().unwrap_or_else(|e| e.into_inner()).job = Some(job);
        cv.notify_one();
    };

    let mut diag_tick = tokio::time::interval(Duration::from_secs(1));
    // Starts the pending prediction when it is due: on each input and when the rate limit
    // expires, so the node starts a job at the instant a replay of its recording would
    // (`crate::bag::replay`). With an atlas, every due input is answered from it at once and
    // the DEM refines the latest one when it is free (or answers one outside the atlas);
    // without, a job is handed over only to a free worker, so none is dropped, and while one
    // runs newer touchdowns replace each other in the gate.
    let mut in_flight = false;
    // The clock reading of the last input or parameter change taken: one instant.
    let mut instant_ns: Option<u64> = None;
    // Whether a due input may start now: with an atlas every due input is answered; without,
    // only when the DEM is free. While the atlas loads, due inputs wait for it.
    macro_rules! ready_now {
        () => {
            atlas_load.is_none()
                && (atlas.is_some() || (diag.worker == WorkerState::Idle && !in_flight))
        };
    }
    // Judges the inputs of the last instant (`Gate::settle`), publishing a refusal.
    // Then answers its thrust from the plume, if it brought one.
    macro_rules! settle {
        () => {
            if let Some(r) = gate.settle() {
                tracing::warn!("input rejected ({}): {}", r.kind, r.message);
                publish_status(rejection_message(&r, &cfg.frame_id));
            }
            if let Some(p) = plume.as_mut() {
                match p.settle(&mut gate) {
                    Some(PlumeEvent::Due(job)) => {
                        let _ = plume_job_tx.send((job, Instant::now()));
                    }
                    Some(PlumeEvent::Refused(r)) => {
                        tracing::warn!("input rejected ({}): {}", r.kind, r.message);
                        publish_status(rejection_message(&r, &cfg.frame_id));
                    }
                    None => {}
                }
            }
        };
    }
    macro_rules! start_due {
        ($now_ns:expr) => {
            if let Some(c) = gate.start(s_from_ns($now_ns)) {
                // The blown-bed path's descent so far (None without one), built once for the
                // atlas's answer and the DEM's job.
                let descent = plume.as_ref().and_then(|p| p.descent());
                match atlas
                    .as_ref()
                    .map(|a| a.answer_blown(&c, descent.as_deref(), &cfg.frame_id))
                {
                    Some(Ok((outcome, crater))) => {
                        let wall = outcome.prediction.as_ref().map_or(0.0, |p| p.wall_time_s);
                        diag.succeeded(
                            DustPrediction::SOURCE_ATLAS,
                            wall,
                            true,
                            s_from_ns(now_ns()),
                        );
                        match outcome_messages(&c, &outcome, &cfg.frame_id) {
                            Ok((msg, hist)) => publish(msg, hist),
                            Err(status) => publish_status(status),
                        }
                        if let Some(crater) = crater {
                            publish_crater(crater);
                        }
                        if live.refine_with_dem {
                            to_dem(DemJob::new(c, "refined by the DEM", descent));
                            in_flight = true;
                        }
                    }
                    Some(Err(why)) => {
                        to_dem(DemJob::new(
                            c,
                            &format!("{why}: answered by the DEM"),
                            descent,
                        ));
                        in_flight = true;
                    }
                    None => {
                        to_dem(DemJob::new(c, "", descent));
                        in_flight = true;
                    }
                }
            }
        };
    }
    tokio::pin!(shutdown);
    loop {
        let ready = ready_now!();
        // With simulated time only /clock advances the clock: no wall-clock timer.
        let due_in = gate
            .due_s()
            .filter(|_| ready && sim_ns.is_none())
            .map(|d| Duration::from_secs_f64((d - s_from_ns(now_ns())).clamp(0.0, 3600.0)));
        tokio::select! {
            _ = &mut shutdown => break,
            loaded = async {
                match atlas_load.as_mut() {
                    Some(h) => h.await,
                    None => std::future::pending().await,
                }
            }, if atlas_load.is_some() => {
                atlas_load = None;
                match loaded.map_err(|e| format!("loading the atlas: {e}")).and_then(|r| r) {
                    Ok(a) => {
                        if let Some(p) = &cfg.atlas {
                            tracing::info!("{node_name}: atlas {}", p.display());
                        }
                        atlas = Some(a);
                        diag.atlas = AtlasState::Ready;
                    }
                    Err(e) => {
                        tracing::error!("{e}; answering with the DEM only");
                        publish_status(node_failure(KIND_ATLAS_UNAVAILABLE, &e));
                        diag.atlas = AtlasState::Failed(e);
                    }
                }
            }
            Some((id, req)) = req_rx.recv() => {
                let stamp = Time::from_secs_f64(s_from_ns(now_ns()));
                match route_what_if(&req, "~/predict", &live, &what_if_touchdown, atlas.as_ref(), &diag.worker, &cfg.frame_id, stamp) {
                    WhatIfRoute::Answered(r) => respond(id, *r),
                    WhatIfRoute::Dem(c) => {
                        let (lock, cv) = &*slot;
                        lock.lock().unwrap_or_else(|e| e.into_inner()).what_if.push_back((id, c));
                        cv.notify_one();
                    }
                }
            }
            Some(g) = goal_rx.recv() => {
                let end = |status, r: PredictResponse| {
                    let _ = g.updates.send(action::GoalUpdate::Done(status, Box::new(r)));
                };
                if g.cancel.load(std::sync::atomic::Ordering::Relaxed) {
                    end(GoalEndStatus::Canceled, refusal("cancelled before it was answered".into()));
                    continue;
                }
                let stamp = Time::from_secs_f64(s_from_ns(now_ns()));
                match route_what_if(&g.goal, "~/predict_touchdown", &live, &what_if_touchdown, atlas.as_ref(), &diag.worker, &cfg.frame_id, stamp) {
                    WhatIfRoute::Answered(r) => {
                        let status = if r.accepted { GoalEndStatus::Succeeded } else { GoalEndStatus::Aborted };
                        end(status, *r);
                    }
                    WhatIfRoute::Dem(c) => {
                        let (lock, cv) = &*slot;
                        lock.lock().unwrap_or_else(|e| e.into_inner()).goals.push_back(worker::Goal {
                            candidate: c,
                            cancel: g.cancel,
                            updates: g.updates,
                        });
                        cv.notify_one();
                    }
                }
            }
            Some(req) = param_rx.recv() => {
                // What is due under the old values starts first, as the replay starts what is
                // due before it applies a recorded change; what the new values make due starts
                // at the timer (or the next /clock), as in the replay.
                let t_ns = now_ns();
                if instant_ns != Some(t_ns) {
                    settle!();
                    if ready {
                        start_due!(t_ns);
                    }
                }
                instant_ns = Some(t_ns);
                if let Some((next, changes, events)) = param_services.handle(req, &live, t_ns) {
                    for (name, value) in &changes {
                        tracing::info!("parameter {name} := {value}");
                    }
                    if let Some(r) = &recording {
                        for e in &events {
                            r.rec.record(r.parameters, t_ns, e);
                        }
                    }
                    gate.reconfigure(&next);
                    if let Some(p) = plume.as_mut() {
                        p.reconfigure(&next);
                    }
                    diag.reconfigure(&next);
                    live = next;
                }
            }
            Some(_) = clock_rx.recv() => {
                // Another instant (newer, or earlier after a jump back): the last one's inputs
                // are all in (its /clock came before them), so they are judged, and what is
                // due by now starts. The inputs of this instant may already have been taken
                // at this reading, before this message.
                let t_ns = now_ns();
                if instant_ns != Some(t_ns) {
                    settle!();
                    if ready {
                        start_due!(t_ns);
                    }
                }
            }
            Some(m) = in_rx.recv() => {
                // One clock reading for the rules and the recording, so a replay of the
                // recording decides exactly as the node did.
                let t_ns = now_ns();
                if sim_ns.is_some() && t_ns == 0 {
                    let why = "use_sim_time is set and no /clock has arrived yet: the input cannot be judged".to_string();
                    if let Some(r) = gate.refuse_input(&m, crate::ros::input::kinds::CLOCK_MISSING, why, 0.0) {
                        tracing::warn!("input rejected ({}): {}", r.kind, r.message);
                        publish_status(rejection_message(&r, &cfg.frame_id));
                    }
                    continue;
                }
                // What is due by now starts before the first input of an instant (one clock
                // reading) is taken, as in the replay; a change they bring starts at the timer,
                // or with simulated time at the next /clock, once every input of the instant is
                // in, whatever order they arrive in over their topics.
                if instant_ns != Some(t_ns) {
                    settle!();
                    if ready {
                        start_due!(t_ns);
                    }
                }
                instant_ns = Some(t_ns);
                let (which, stamp) = input_topic(&m);
                diag.input(which, stamp, s_from_ns(t_ns));
                if let Some(r) = &recording {
                    r.input(&m, t_ns);
                }
                if let Some(r) = gate.receive(m, s_from_ns(t_ns)) {
                    tracing::warn!("input rejected ({}): {}", r.kind, r.message);
                    publish_status(rejection_message(&r, &cfg.frame_id));
                }
                // On the wall clock every input is an instant of its own.
                if sim_ns.is_none() {
                    settle!();
                }
            }
            Some(ev) = ev_rx.recv() => match ev {
                WorkerEvent::State(s) => {
                    if let WorkerState::Failed(e) = &s {
                        tracing::error!("{e}");
                        publish_status(node_failure(KIND_BED_UNAVAILABLE, e));
                    }
                    diag.worker = s;
                }
                WorkerEvent::WhatIfDone((id, c), r, wall) => {
                    tracing::info!("~/predict: DEM answer in {wall:.1} s");
                    respond(id, response(&c, &Outcome::dem(*r, String::new()), &cfg.frame_id));
                }
                WorkerEvent::GoalDone(g, r, wall) => {
                    let (status, r) = match *r {
                        Ok(p) => {
                            let r = response(&g.candidate, &Outcome::dem(Ok(p), String::new()), &cfg.frame_id);
                            (if r.accepted { GoalEndStatus::Succeeded } else { GoalEndStatus::Aborted }, r)
                        }
                        Err(PredictError::Cancelled { simulated_s }) => (
                            GoalEndStatus::Canceled,
                            refusal(format!("cancelled at {simulated_s:.3} s of simulated time, {wall:.2} s after the run started")),
                        ),
                        Err(e) => (GoalEndStatus::Aborted, refusal(e.to_string())),
                    };
                    tracing::info!("~/predict_touchdown: {status:?} after {wall:.2} s");
                    let _ = g.updates.send(action::GoalUpdate::Done(status, Box::new(r)));
                }
                WorkerEvent::Started(job) => {
                    publish_status(predicting_message(&job.candidate, &job.note, &cfg.frame_id));
                }
                WorkerEvent::Done(job, r, wall) => {
                    in_flight = false;
                    // A refinement is published only while its touchdown is still the latest.
                    let superseded = atlas.is_some() && gate.superseded(&job.candidate.touchdown);
                    match &*r {
                        Ok(crate::ros::blown::DemAnswer { prediction: p, .. }) => {
                            diag.succeeded(DustPrediction::SOURCE_DEM, wall, !superseded, s_from_ns(now_ns()));
                            tracing::info!("DEM prediction: max height {:.3} m, peak {} grains, {:.1} s", p.max_height_m, p.peak_levitated_count, wall);
                        }
                        Err(e) => {
                            diag.failed(e);
                            tracing::error!("prediction failed: {e}");
                        }
                    }
                    if superseded {
                        tracing::info!("DEM refinement superseded by a newer touchdown: not published");
                    } else {
                        let (prediction, crater) = match *r {
                            Ok(a) => (Ok(a.prediction), a.crater),
                            Err(e) => (Err(e), None),
                        };
                        match outcome_messages(&job.candidate, &Outcome::dem(prediction, job.note), &cfg.frame_id) {
                            Ok((msg, hist)) => publish(msg, hist),
                            Err(status) => publish_status(status),
                        }
                        if let Some(c) = crater {
                            tracing::info!("blown bed: crater {:.1} mm deep, {:.3} m in radius; grains handed off: {}", 1e3 * c.crater_depth_m, c.crater_radius_m, c.grains_handed_off);
                            publish_crater(c);
                        }
                    }
                }
            },
            _ = tokio::time::sleep(due_in.unwrap_or(Duration::ZERO)), if due_in.is_some() => {
                start_due!(now_ns());
            }
            Some((job, answer, ms)) = plume_done_rx.recv() => {
                publish_plume_answer(job, answer, ms);
            }
            _ = diag_tick.tick() => {
                let now = s_from_ns(now_ns());
                let msg = DiagnosticArray {
                    header: Header { stamp: Time::from_secs_f64(s_from_ns(now_ns())), frame_id: cfg.frame_id.clone() },
                    status: vec![diag.inputs_status(&gate, now), diag.predictor_status(now)],
                };
                if let Some(r) = &recording {
                    r.rec.record(r.diagnostics, now_ns(), &msg);
                }
                if let Err(e) = diag_pub.publish(msg) {
                    tracing::warn!("publishing diagnostics: {e:?}");
                }
            }
        }
    }
    // The last instant's inputs are judged, as the replay judges them at the bag's end, and
    // the plume answers due by then are published before the recording ends.
    settle!();
    drop(plume_job_tx);
    if let Some(t) = plume_thread {
        let _ = tokio::task::spawn_blocking(move || t.join()).await;
        while let Ok((job, answer, ms)) = plume_done_rx.try_recv() {
            publish_plume_answer(job, answer, ms);
        }
    }
    tracing::info!("{node_name}: shutting down");
    // A goal's DEM run stops at its step; a topic's run is left to end (a few seconds' wait).
    goals.cancel_all();
    {
        let (lock, cv) = &*slot;
        lock.lock().unwrap_or_else(|e| e.into_inner()).stop = true;
        cv.notify_all();
    }
    if let Some(r) = recording {
        let n = r.rec.finish().context("finishing the recording")?;
        tracing::info!("recording finished: {} messages", n.messages);
    }
    // A running prediction is not interrupted; do not wait for it past a few seconds.
    let deadline = Instant::now() + Duration::from_secs(3);
    while !worker.is_finished() && Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    Ok(())
}

/// The `kind` of the [`PredictorStatus::FAILED`] the node publishes when its settled bed cannot
/// be loaded (it then makes no DEM predictions).
pub const KIND_BED_UNAVAILABLE: &str = "bed_unavailable";
/// The `kind` of the [`PredictorStatus::FAILED`] the node publishes when its atlas cannot be
/// loaded (it then answers with the DEM only).
pub const KIND_ATLAS_UNAVAILABLE: &str = "atlas_unavailable";

/// SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
