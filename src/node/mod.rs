//! The ROS 2 node over DDS (ros2-client): subscriptions to the lander's state, a prediction worker on its own thread
//! (the DEM runs on rayon inside it), publications of predictions, histograms and 1 Hz
//! diagnostics. The tokio side only moves messages and decides when to predict, so it stays
//! responsive while a prediction runs.

mod dds;
mod worker;

use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use futures::StreamExt;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use tokio::sync::mpsc;

pub use dds::participant;
use dds::{diagnostics_qos, input_qos, latched_qos};
use worker::{Job, Slot, WorkerEvent, WorkerState, spawn_worker};

use crate::bag::record::Recorder;
use crate::bag::s_from_ns;
use crate::bag::write::{OfferedQos, TopicId};
use crate::config::LandingConfig;
use crate::ros::config::{NodeConfig, split_topic};
use crate::ros::definitions as defs;
use crate::ros::gate::{AtlasPath, Gate, Input, Outcome, outcome_messages, rejection_message};
use crate::ros::msgs::{
    DiagnosticArray, DiagnosticStatus, DustPrediction, Header, HeightHistogram, KeyValue,
    QuaternionStamped, Range, Time, TwistStamped,
};

/// The node's ROS name.
pub const NODE_NAME: &str = "lunar_dust_predictor";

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

/// Counters and last values for the diagnostics.
#[derive(Default)]
struct Stats {
    predictions: u64,
    atlas_answers: u64,
    superseded: u64,
    last_input: Option<Instant>,
    last_prediction_wall_s: Option<f64>,
}

/// The recording of a run: every input as received, every output as published.
struct Recording {
    rec: Recorder,
    velocity: TopicId,
    attitude: TopicId,
    altitude: TopicId,
    prediction: TopicId,
    histogram: TopicId,
    diagnostics: TopicId,
}

impl Recording {
    fn start(path: &Path, t: &crate::ros::config::Topics) -> Result<Self> {
        let (rec, ids) = Recorder::start(
            path,
            &[
                (&t.velocity, defs::TWIST_STAMPED, OfferedQos::DEFAULT),
                (&t.attitude, defs::QUATERNION_STAMPED, OfferedQos::DEFAULT),
                (&t.altitude, defs::RANGE, OfferedQos::DEFAULT),
                (&t.prediction, defs::DUST_PREDICTION, OfferedQos::LATCHED),
                (
                    &t.height_histogram,
                    defs::HEIGHT_HISTOGRAM,
                    OfferedQos::LATCHED,
                ),
                (&t.diagnostics, defs::DIAGNOSTIC_ARRAY, OfferedQos::DEFAULT),
            ],
        )
        .with_context(|| format!("recording to {}", path.display()))?;
        Ok(Recording {
            rec,
            velocity: ids[0],
            attitude: ids[1],
            altitude: ids[2],
            prediction: ids[3],
            histogram: ids[4],
            diagnostics: ids[5],
        })
    }

    fn input(&self, m: &Input, t_ns: u64) {
        match m {
            Input::Velocity(v) => self.rec.record(self.velocity, t_ns, v),
            Input::Attitude(a) => self.rec.record(self.attitude, t_ns, a),
            Input::Altitude(r) => self.rec.record(self.altitude, t_ns, r),
        }
    }
}

fn now_ns() -> u64 {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    d.as_nanos().min(u64::MAX as u128) as u64
}

/// Runs the node until `shutdown` resolves. Returns after the worker has stopped and the
/// recording (if `record` names a file) is finished.
pub async fn run(
    cfg: NodeConfig,
    record: Option<&Path>,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<()> {
    let landing = LandingConfig::load(&cfg.predictor_config)
        .with_context(|| format!("predictor_config {}", cfg.predictor_config.display()))?;
    let domain = cfg.resolved_domain()?;
    let range = cfg.resolved_discovery()?;
    tracing::info!("{NODE_NAME}: domain {domain}, discovery {range:?}");
    let recording = record
        .map(|p| Recording::start(p, &cfg.topics))
        .transpose()?;
    let context = Context::from_domain_participant(participant(domain, range)?)
        .context("creating the ROS 2 context")?;
    let mut node = context
        .new_node(
            NodeName::new("/", NODE_NAME).context("node name")?,
            NodeOptions::new().enable_rosout(false),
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
    let (iq, lq, dq) = (input_qos(), latched_qos(), diagnostics_qos());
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
    let diag_pub = node.create_publisher::<DiagnosticArray>(&diag_topic, Some(dq.clone()))?;

    // Each subscription streams into one channel from its own task.
    let (in_tx, mut in_rx) = mpsc::unbounded_channel::<Input>();
    forward(vel_sub, "velocity", Input::Velocity, in_tx.clone());
    forward(att_sub, "attitude", Input::Attitude, in_tx.clone());
    forward(alt_sub, "altitude", Input::Altitude, in_tx);

    let mut gate = Gate::new(&cfg, &landing);
    // The atlas answers at once; a bad one leaves the node on the DEM path, saying why.
    let mut atlas_error: Option<String> = None;
    let atlas = cfg.atlas.as_ref().and_then(|path| {
        match AtlasPath::load(path, &landing, &cfg.predictor_config.display().to_string()) {
            Ok(a) => {
                tracing::info!("{NODE_NAME}: atlas {}", path.display());
                Some(a)
            }
            Err(e) => {
                tracing::error!("{e}; answering with the DEM only");
                atlas_error = Some(e);
                None
            }
        }
    });
    let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel();
    let worker = spawn_worker(landing, slot.clone(), ev_tx);

    // Publishes (and records) a prediction-topic message, and the histogram if there is one.
    let publish = |msg: DustPrediction, hist: Option<HeightHistogram>, what: &str| {
        if let Some(r) = &recording {
            r.rec.record(r.prediction, now_ns(), &msg);
        }
        if let Err(e) = pred_pub.publish(msg) {
            tracing::warn!("publishing {what}: {e:?}");
        }
        if let Some(h) = hist {
            if let Some(r) = &recording {
                r.rec.record(r.histogram, now_ns(), &h);
            }
            if let Err(e) = hist_pub.publish(h) {
                tracing::warn!("publishing a histogram: {e:?}");
            }
        }
    };
    // Hands a job to the DEM worker; a newer one replaces a pending one.
    let to_dem = |job: Job| {
        let (lock, cv) = &*slot;
        lock.lock().unwrap_or_else(|e| e.into_inner()).job = Some(job);
        cv.notify_one();
    };

    let mut stats = Stats::default();
    let mut state = WorkerState::LoadingBed;
    let mut diag_tick = tokio::time::interval(Duration::from_secs(1));
    // Starts the pending prediction when it is due: on each input and when the rate limit
    // expires, so the node starts a job at the instant a replay of its recording would
    // (`crate::bag::replay`). With an atlas, every due input is answered from it at once and
    // the DEM refines the latest one when it is free (or answers one outside the atlas);
    // without, a job is handed over only to a free worker, so none is dropped, and while one
    // runs newer touchdowns replace each other in the gate.
    let mut in_flight = false;
    let start_due = |gate: &mut Gate, now_ns: u64, in_flight: &mut bool, stats: &mut Stats| {
        let Some(c) = gate.start(s_from_ns(now_ns)) else {
            return;
        };
        match atlas.as_ref().map(|a| a.answer(&c)) {
            Some(Ok(outcome)) => {
                stats.atlas_answers += 1;
                let (msg, hist) = outcome_messages(&c, &outcome, &cfg.frame_id);
                publish(msg, hist, "an atlas answer");
                if cfg.refine_with_dem {
                    to_dem((c, "refined by the DEM".into()));
                    *in_flight = true;
                }
            }
            Some(Err(why)) => {
                to_dem((c, format!("{why}: answered by the DEM")));
                *in_flight = true;
            }
            None => {
                to_dem((c, String::new()));
                *in_flight = true;
            }
        }
    };
    tokio::pin!(shutdown);
    loop {
        // With an atlas every due input is answered; without, only when the DEM is free.
        let ready = atlas.is_some() || (state == WorkerState::Idle && !in_flight);
        let due_in = gate
            .due_s()
            .filter(|_| ready)
            .map(|d| Duration::from_secs_f64((d - s_from_ns(now_ns())).clamp(0.0, 3600.0)));
        tokio::select! {
            _ = &mut shutdown => break,
            Some(m) = in_rx.recv() => {
                // One clock reading for the rules and the recording, so a replay of the
                // recording decides exactly as the node did.
                let t_ns = now_ns();
                stats.last_input = Some(Instant::now());
                if let Some(r) = &recording {
                    r.input(&m, t_ns);
                }
                if let Some(r) = gate.receive(m, s_from_ns(t_ns)) {
                    tracing::warn!("input rejected: {}", r.message);
                    publish(rejection_message(&r, &cfg.frame_id), None, "a rejection");
                }
                if ready {
                    start_due(&mut gate, t_ns, &mut in_flight, &mut stats);
                }
            }
            Some(ev) = ev_rx.recv() => match ev {
                WorkerEvent::State(s) => {
                    if let WorkerState::Failed(e) = &s {
                        tracing::error!("{e}");
                    }
                    state = s;
                }
                WorkerEvent::Done((job, note), r, wall) => {
                    in_flight = false;
                    stats.last_prediction_wall_s = Some(wall);
                    match &*r {
                        Ok(p) => {
                            stats.predictions += 1;
                            tracing::info!("DEM prediction: max height {:.3} m, peak {} grains, {:.1} s", p.max_height_m, p.peak_levitated_count, wall);
                        }
                        Err(e) => tracing::error!("prediction failed: {e}"),
                    }
                    // A refinement is published only while its touchdown is still the latest.
                    if atlas.is_some() && gate.superseded(&job.touchdown) {
                        stats.superseded += 1;
                        tracing::info!("DEM refinement superseded by a newer touchdown: not published");
                    } else {
                        let (msg, hist) = outcome_messages(&job, &Outcome::dem(*r, note), &cfg.frame_id);
                        publish(msg, hist, "a prediction");
                    }
                }
            },
            _ = tokio::time::sleep(due_in.unwrap_or(Duration::ZERO)), if due_in.is_some() => {
                start_due(&mut gate, now_ns(), &mut in_flight, &mut stats);
            }
            _ = diag_tick.tick() => {
                let now = s_from_ns(now_ns());
                let (level, message) = match (&state, &atlas_error) {
                    (WorkerState::Failed(e), _) => (DiagnosticStatus::ERROR, e.clone()),
                    (_, Some(e)) => (DiagnosticStatus::ERROR, e.clone()),
                    _ => match gate.last_rejection() {
                        Some((t, m)) if now - t < 5.0 => (DiagnosticStatus::WARN, format!("input rejected: {m}")),
                        _ => (DiagnosticStatus::OK, "ok".to_string()),
                    },
                };
                let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
                let status = DiagnosticStatus {
                    level,
                    name: format!("{NODE_NAME}: prediction"),
                    message,
                    hardware_id: NODE_NAME.into(),
                    values: vec![
                        kv("state", format!("{state:?}")),
                        kv("last_input_age_s", stats.last_input.map_or("never".into(), |t| format!("{:.3}", t.elapsed().as_secs_f64()))),
                        kv("last_prediction_wall_s", stats.last_prediction_wall_s.map_or("none".into(), |w| format!("{w:.3}"))),
                        kv("predictions", stats.predictions.to_string()),
                        kv("atlas", cfg.atlas.as_ref().map_or("none".into(), |p| p.display().to_string())),
                        kv("atlas_answers", stats.atlas_answers.to_string()),
                        kv("dem_refinements_superseded", stats.superseded.to_string()),
                        kv("rejected_inputs", gate.rejected().to_string()),
                        kv("recording", record.map_or("off".into(), |p| p.display().to_string())),
                    ],
                };
                let msg = DiagnosticArray { header: Header { stamp: Time::now(), frame_id: cfg.frame_id.clone() }, status: vec![status] };
                if let Some(r) = &recording {
                    r.rec.record(r.diagnostics, now_ns(), &msg);
                }
                if let Err(e) = diag_pub.publish(msg) {
                    tracing::warn!("publishing diagnostics: {e:?}");
                }
            }
        }
    }
    tracing::info!("{NODE_NAME}: shutting down");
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
