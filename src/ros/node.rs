//! The ROS 2 node: subscriptions to the lander's state, a prediction worker on its own thread
//! (the DEM runs on rayon inside it), publications of predictions, histograms and 1 Hz
//! diagnostics. The tokio side only moves messages and decides when to predict, so it stays
//! responsive while a prediction runs.

use std::net::Ipv4Addr;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use futures::StreamExt;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use tokio::sync::mpsc;

use super::config::{DiscoveryRange, NodeConfig, split_topic};
use super::input::{Candidate, InputRules, Inputs, Rejection, differs};
use super::msgs::{
    DiagnosticArray, DiagnosticStatus, DustPrediction, Header, HeightHistogram, KeyValue,
    QuaternionStamped, Range, Time, TwistStamped,
};
use crate::config::LandingConfig;
use crate::predict::{Overrides, Predictor, Touchdown};

/// The node's ROS name.
pub const NODE_NAME: &str = "lunar_dust_predictor";

/// Best-effort, keep last: matches both reliable and best-effort publishers.
fn input_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 10 })
}

/// Reliable, transient local, keep last 1: a late subscriber gets the latest.
fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// Diagnostics: reliable, volatile, keep last 10 (as ROS's diagnostic aggregator expects).
fn diagnostics_qos() -> QosProfile {
    QosProfile::publisher_default().history(History::KeepLast { depth: 10 })
}

/// A DDS participant on `domain`, confined as `range` says (see
/// `../shared/reference/ros2-mcap-notes.md`).
pub fn participant(
    domain: u16,
    range: DiscoveryRange,
) -> Result<ros2_client::dds::rustdds::DomainParticipant> {
    use ros2_client::dds::rustdds::DomainParticipantBuilder;
    let b = DomainParticipantBuilder::new(domain);
    let b = match range {
        DiscoveryRange::Localhost => b.with_only_networks([Ipv4Addr::LOCALHOST]),
        DiscoveryRange::Off => b
            .with_only_networks([Ipv4Addr::LOCALHOST])
            .same_host_loopback(false),
        DiscoveryRange::Subnet => b,
    };
    b.build().context("creating the DDS participant")
}

fn now_s() -> f64 {
    Time::now().as_secs_f64()
}

/// What the worker is doing.
#[derive(Clone, Debug, PartialEq)]
enum WorkerState {
    LoadingBed,
    Idle,
    Predicting,
    Failed(String),
}

/// The job slot: a newer job replaces a pending one, so no stale work queues.
#[derive(Default)]
struct Slot {
    job: Option<Candidate>,
    stop: bool,
}

enum WorkerEvent {
    State(WorkerState),
    Done(
        Candidate,
        Box<Result<crate::predict::Prediction, String>>,
        f64,
    ),
}

fn spawn_worker(
    cfg: LandingConfig,
    slot: Arc<(Mutex<Slot>, Condvar)>,
    events: mpsc::UnboundedSender<WorkerEvent>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let _ = events.send(WorkerEvent::State(WorkerState::LoadingBed));
        let predictor = match Predictor::new(cfg, &mut |_| {}) {
            Ok(p) => p,
            Err(e) => {
                let _ = events.send(WorkerEvent::State(WorkerState::Failed(format!(
                    "settled bed: {e}"
                ))));
                return;
            }
        };
        let _ = events.send(WorkerEvent::State(WorkerState::Idle));
        loop {
            let job = {
                let (lock, cv) = &*slot;
                let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
                while s.job.is_none() && !s.stop {
                    s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
                }
                if s.stop {
                    return;
                }
                s.job.take()
            };
            let Some(job) = job else { continue };
            let _ = events.send(WorkerEvent::State(WorkerState::Predicting));
            let t = Instant::now();
            let r = predictor
                .predict(&job.touchdown, &Overrides::default(), &mut |_| {})
                .map_err(|e| e.to_string());
            let wall = t.elapsed().as_secs_f64();
            let _ = events.send(WorkerEvent::Done(job, Box::new(r), wall));
            let _ = events.send(WorkerEvent::State(WorkerState::Idle));
        }
    })
}

enum InputMsg {
    Velocity(TwistStamped),
    Attitude(QuaternionStamped),
    Altitude(Range),
}

/// Streams `sub` into `tx` (wrapped by `wrap`) from a task of its own, until either side ends;
/// an undecodable message is logged and skipped.
fn forward<M>(
    sub: ros2_client::Subscription<M>,
    what: &'static str,
    wrap: fn(M) -> InputMsg,
    tx: mpsc::UnboundedSender<InputMsg>,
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
    rejected: u64,
    predictions: u64,
    last_input: Option<Instant>,
    last_prediction_wall_s: Option<f64>,
    last_rejection: Option<(Instant, String)>,
}

/// Runs the node until `shutdown` resolves. Returns after the worker has stopped.
pub async fn run(cfg: NodeConfig, shutdown: impl std::future::Future<Output = ()>) -> Result<()> {
    let landing = LandingConfig::load(&cfg.predictor_config)
        .with_context(|| format!("predictor_config {}", cfg.predictor_config.display()))?;
    let domain = cfg.resolved_domain()?;
    let range = cfg.resolved_discovery()?;
    tracing::info!("{NODE_NAME}: domain {domain}, discovery {range:?}");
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
    let (in_tx, mut in_rx) = mpsc::unbounded_channel::<InputMsg>();
    forward(vel_sub, "velocity", InputMsg::Velocity, in_tx.clone());
    forward(att_sub, "attitude", InputMsg::Attitude, in_tx.clone());
    forward(alt_sub, "altitude", InputMsg::Altitude, in_tx);

    let rules = InputRules {
        limits: cfg.input.clone(),
        touchdown: landing.touchdown.clone(),
        model: cfg.touchdown_model,
        gravity_mps2: landing.gravity_mps2,
    };
    let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
    let (ev_tx, mut ev_rx) = mpsc::unbounded_channel();
    let worker = spawn_worker(landing, slot.clone(), ev_tx);

    let header = |stamp: Time| Header {
        stamp,
        frame_id: cfg.frame_id.clone(),
    };
    let publish_rejection = |r: &Rejection, stats: &mut Stats| {
        stats.rejected += 1;
        let repeat = stats
            .last_rejection
            .as_ref()
            .is_some_and(|(t, m)| *m == r.message && t.elapsed() < Duration::from_secs(1));
        stats.last_rejection = Some((Instant::now(), r.message.clone()));
        tracing::warn!("input rejected: {}", r.message);
        if repeat {
            return;
        }
        let msg = DustPrediction::not_ok(
            DustPrediction::STATUS_REJECTED_INPUT,
            r.message.clone(),
            header(r.stamp),
            r.velocity,
            r.attitude,
        );
        if let Err(e) = pred_pub.publish(msg) {
            tracing::warn!("publishing a rejection: {e:?}");
        }
    };

    let mut inputs = Inputs::default();
    let mut stats = Stats::default();
    let mut state = WorkerState::LoadingBed;
    let mut last_started: Option<(Instant, Touchdown)> = None;
    let mut pending: Option<Candidate> = None;
    let min_gap = Duration::from_secs_f64(1.0 / cfg.max_rate_hz);
    let mut diag_tick = tokio::time::interval(Duration::from_secs(1));
    let mut rate_tick = tokio::time::interval(Duration::from_millis(20));
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(m) = in_rx.recv() => {
                let now = now_s();
                stats.last_input = Some(Instant::now());
                let (checked, stamp, v, q) = match &m {
                    InputMsg::Velocity(v) => (rules.check_velocity(v, now), v.header.stamp, v.twist.linear, inputs.attitude.as_ref().map(|a| a.quaternion).unwrap_or_default()),
                    InputMsg::Attitude(a) => (rules.check_attitude(a, now), a.header.stamp, inputs.velocity.as_ref().map(|v| v.twist.linear).unwrap_or_default(), a.quaternion),
                    InputMsg::Altitude(r) => (rules.check_altitude(r, now), r.header.stamp, Default::default(), Default::default()),
                };
                if let Err(message) = checked {
                    publish_rejection(&Rejection { message, velocity: v, attitude: q, stamp }, &mut stats);
                    continue;
                }
                let is_velocity = matches!(m, InputMsg::Velocity(_));
                match m {
                    InputMsg::Velocity(v) => inputs.velocity = Some(v),
                    InputMsg::Attitude(a) => inputs.attitude = Some(a),
                    InputMsg::Altitude(r) => inputs.altitude = Some(r),
                }
                // The velocity drives predictions; attitude and altitude refine the next one.
                if inputs.velocity.is_none() || (!is_velocity && inputs.attitude.is_none()) {
                    continue;
                }
                match rules.candidate(&inputs, now) {
                    Err(r) => {
                        if is_velocity {
                            publish_rejection(&r, &mut stats);
                        }
                    }
                    Ok(c) => {
                        let changed = last_started
                            .as_ref()
                            .is_none_or(|(_, td)| differs(td, &c.touchdown, &cfg.thresholds));
                        if changed {
                            pending = Some(c);
                        }
                    }
                }
            }
            Some(ev) = ev_rx.recv() => match ev {
                WorkerEvent::State(s) => {
                    if let WorkerState::Failed(e) = &s {
                        tracing::error!("{e}");
                    }
                    state = s;
                }
                WorkerEvent::Done(job, r, wall) => {
                    stats.last_prediction_wall_s = Some(wall);
                    match *r {
                        Ok(p) => {
                            stats.predictions += 1;
                            let msg = DustPrediction::from_prediction(&p, header(job.stamp), job.velocity, job.attitude);
                            let hist = msg.snapshots.last().cloned();
                            if let Err(e) = pred_pub.publish(msg) {
                                tracing::warn!("publishing a prediction: {e:?}");
                            }
                            if let Some(h) = hist {
                                if let Err(e) = hist_pub.publish(h) {
                                    tracing::warn!("publishing a histogram: {e:?}");
                                }
                            }
                            tracing::info!("prediction: max height {:.3} m, peak {} grains, {:.1} s", p.max_height_m, p.peak_levitated_count, wall);
                        }
                        Err(e) => {
                            let msg = DustPrediction::not_ok(DustPrediction::STATUS_FAILED, e.clone(), header(job.stamp), job.velocity, job.attitude);
                            tracing::error!("prediction failed: {e}");
                            if let Err(e) = pred_pub.publish(msg) {
                                tracing::warn!("publishing a failure: {e:?}");
                            }
                        }
                    }
                }
            },
            _ = rate_tick.tick() => {
                let ready = matches!(state, WorkerState::Idle | WorkerState::Predicting)
                    && last_started.as_ref().is_none_or(|(t, _)| t.elapsed() >= min_gap);
                if ready {
                    if let Some(c) = pending.take() {
                        last_started = Some((Instant::now(), c.touchdown));
                        let (lock, cv) = &*slot;
                        lock.lock().unwrap_or_else(|e| e.into_inner()).job = Some(c);
                        cv.notify_one();
                    }
                }
            }
            _ = diag_tick.tick() => {
                let (level, message) = match &state {
                    WorkerState::Failed(e) => (DiagnosticStatus::ERROR, e.clone()),
                    _ => match &stats.last_rejection {
                        Some((t, m)) if t.elapsed() < Duration::from_secs(5) => (DiagnosticStatus::WARN, format!("input rejected: {m}")),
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
                        kv("rejected_inputs", stats.rejected.to_string()),
                    ],
                };
                let msg = DiagnosticArray { header: header(Time::now()), status: vec![status] };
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
