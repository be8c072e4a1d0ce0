//! The node in-process, driven by a ros2-client peer on its own DDS domain, inside a
//! loopback-only network namespace: a valid descent gives the same prediction as the
//! predictor called directly; every kind of bad input is refused on the status topic with its
//! kind and reason, never on the latched prediction topic; the atlas answers; and the
//! diagnostics say WARN while the bed loads, ERROR after a failed prediction, STALE when the
//! inputs stop.

mod common;
mod netns;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use futures::StreamExt;
use lunar_dust::bag::cdr;
use lunar_dust::bag::read::Bag;
use lunar_dust::config::LandingConfig;
use lunar_dust::node;
use lunar_dust::predict::{Overrides, Predictor};
use lunar_dust::ros::config::{DiscoveryRange, NodeConfig};
use lunar_dust::ros::msgs::*;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use tokio::sync::mpsc;

fn stamped(t: f64) -> Header {
    Header {
        stamp: Time::from_secs_f64(t),
        frame_id: "surface".into(),
    }
}

fn now() -> f64 {
    Time::now().as_secs_f64()
}

fn velocity(z: f64, x: f64, dt: f64) -> TwistStamped {
    TwistStamped {
        header: stamped(now() + dt),
        twist: Twist {
            linear: Vector3 { x, y: 0.0, z },
            angular: Vector3::default(),
        },
    }
}

fn attitude(w: f64) -> QuaternionStamped {
    QuaternionStamped {
        header: stamped(now()),
        quaternion: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w,
        },
    }
}

fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        })
        .history(History::KeepLast { depth: 10 })
}

fn latched() -> QosProfile {
    reliable()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// Streams every sample of `sub` into a channel, from a task of its own.
fn stream<M>(sub: ros2_client::Subscription<M>) -> mpsc::UnboundedReceiver<M>
where
    M: 'static + Send + Sync + for<'de> serde::Deserialize<'de>,
{
    let (tx, rx) = mpsc::unbounded_channel();
    tokio::spawn(async move {
        let mut s = Box::pin(sub.async_stream());
        while let Some(Ok((m, _))) = s.next().await {
            if tx.send(m).is_err() {
                break;
            }
        }
    });
    rx
}

/// A ros2-client peer on the node's domain: publishes velocity and attitude, collects the
/// predictions, statuses and diagnostics the node publishes.
struct Peer {
    /// Kept for the peer's lifetime: its publishers and subscriptions live in it.
    node: ros2_client::Node,
    _ctx: Context,
    vel: ros2_client::Publisher<TwistStamped>,
    att: ros2_client::Publisher<QuaternionStamped>,
    preds: mpsc::UnboundedReceiver<DustPrediction>,
    statuses: mpsc::UnboundedReceiver<PredictorStatus>,
    /// Every status `until_status` has read.
    seen: Vec<PredictorStatus>,
    diags: std::sync::Arc<std::sync::Mutex<Vec<DiagnosticArray>>>,
}

impl Peer {
    fn new(domain: u16) -> Self {
        let ctx = Context::from_domain_participant(
            node::participant(domain, DiscoveryRange::Localhost).unwrap(),
        )
        .unwrap();
        let mut peer = ctx
            .new_node(
                NodeName::new("/", "lunar_dust_test_peer").unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap();
        tokio::spawn(peer.spinner().unwrap().spin());
        let (reliable, latched) = (reliable(), latched());
        let topic = |ns: &str, name: &str, pkg: &str, ty: &str, q: &QosProfile| {
            peer.create_topic(
                &Name::new(ns, name).unwrap(),
                MessageTypeName::new(pkg, ty),
                q,
            )
            .unwrap()
        };
        let vt = topic(
            "/lander",
            "velocity",
            "geometry_msgs",
            "TwistStamped",
            &reliable,
        );
        let at = topic(
            "/lander",
            "attitude",
            "geometry_msgs",
            "QuaternionStamped",
            &reliable,
        );
        let pt = topic(
            "/dust",
            "prediction",
            "lunar_dust_msgs",
            "DustPrediction",
            &latched,
        );
        let st = topic(
            "/dust",
            "status",
            "lunar_dust_msgs",
            "PredictorStatus",
            &reliable,
        );
        let dt = topic(
            "/",
            "diagnostics",
            "diagnostic_msgs",
            "DiagnosticArray",
            &reliable,
        );
        let vel = peer.create_publisher(&vt, Some(reliable.clone())).unwrap();
        let att = peer.create_publisher(&at, Some(reliable.clone())).unwrap();
        let preds = stream(
            peer.create_subscription::<DustPrediction>(&pt, Some(latched.clone()))
                .unwrap(),
        );
        let statuses = stream(
            peer.create_subscription::<PredictorStatus>(&st, Some(reliable.clone()))
                .unwrap(),
        );
        let mut diag_rx = stream(
            peer.create_subscription::<DiagnosticArray>(&dt, Some(reliable.clone()))
                .unwrap(),
        );
        let diags = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let sink = diags.clone();
        tokio::spawn(async move {
            while let Some(d) = diag_rx.recv().await {
                sink.lock().unwrap().push(d);
            }
        });
        Peer {
            node: peer,
            _ctx: ctx,
            vel,
            att,
            preds,
            statuses,
            seen: Vec::new(),
            diags,
        }
    }

    /// A new subscription to the latched prediction topic, as a subscriber joining late.
    fn late_prediction_subscriber(&mut self) -> mpsc::UnboundedReceiver<DustPrediction> {
        let pt = self
            .node
            .create_topic(
                &Name::new("/dust", "prediction").unwrap(),
                MessageTypeName::new("lunar_dust_msgs", "DustPrediction"),
                &latched(),
            )
            .unwrap();
        stream(
            self.node
                .create_subscription::<DustPrediction>(&pt, Some(latched()))
                .unwrap(),
        )
    }

    /// Sends a level attitude and the velocity `(0, 0, vz)`.
    fn send_level(&self, vz: f64) {
        self.att.publish(attitude(1.0)).unwrap();
        self.vel.publish(velocity(vz, 0.0, 0.0)).unwrap();
    }

    /// Sends a level attitude and the velocity `(0, 0, vz)` every 100 ms until a prediction
    /// that `want` accepts arrives (within 60 s). Every prediction must be a valid answer.
    async fn until(&mut self, vz: f64, want: impl Fn(&DustPrediction) -> bool) -> DustPrediction {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            assert!(
                Instant::now() < deadline,
                "no such prediction for vz = {vz}"
            );
            self.send_level(vz);
            let end = Instant::now() + Duration::from_millis(100);
            while let Ok(Some(p)) = tokio::time::timeout_at(end.into(), self.preds.recv()).await {
                assert_eq!(
                    p.status,
                    DustPrediction::STATUS_OK,
                    "a non-answer on the prediction topic: {p:?}"
                );
                if want(&p) {
                    return p;
                }
            }
        }
    }

    /// Calls `send` every 100 ms until a status that `want` accepts arrives (within 60 s).
    async fn until_status(
        &mut self,
        mut send: impl FnMut(&Self),
        want: impl Fn(&PredictorStatus) -> bool,
        what: &str,
    ) -> PredictorStatus {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            assert!(Instant::now() < deadline, "no status {what}");
            send(self);
            let end = Instant::now() + Duration::from_millis(100);
            while let Ok(Some(s)) = tokio::time::timeout_at(end.into(), self.statuses.recv()).await
            {
                self.seen.push(s.clone());
                if want(&s) {
                    return s;
                }
            }
        }
    }

    /// Waits (within `secs`) for a diagnostic that `want` accepts.
    async fn until_diagnostic(
        &self,
        secs: u64,
        want: impl Fn(&DiagnosticArray) -> bool,
        what: &str,
    ) -> DiagnosticArray {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            if let Some(d) = self.diags.lock().unwrap().iter().find(|d| want(d)) {
                return d.clone();
            }
            assert!(Instant::now() < deadline, "no diagnostic {what}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

/// The status of `task` (`inputs` or `predictor`) in a diagnostic.
fn task<'a>(d: &'a DiagnosticArray, task: &str) -> &'a DiagnosticStatus {
    let name = format!("{}: {task}", node::NODE_NAME);
    d.status
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no status {name} in {d:?}"))
}

fn value<'a>(s: &'a DiagnosticStatus, key: &str) -> Option<&'a str> {
    s.values
        .iter()
        .find(|v| v.key == key)
        .map(|v| v.value.as_str())
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

#[test]
fn node_answers_valid_input_and_refuses_bad_input_on_the_status_topic() {
    if !netns::enter("node_answers_valid_input_and_refuses_bad_input_on_the_status_topic") {
        return;
    }
    let domain = netns::domain();
    let mut cfg = NodeConfig::load(Path::new("tests/data/node_tiny_node.yaml")).unwrap();
    cfg.domain_id = Some(domain);
    cfg.discovery_range = Some(DiscoveryRange::Localhost);
    // The expected answer: the predictor the CLI uses, called directly.
    let landing = LandingConfig::load(&cfg.predictor_config).unwrap();
    let direct = Predictor::new(landing, &mut |_| {})
        .unwrap()
        .predict(&common::vertical_2mps(), &Overrides::default(), &mut |_| {})
        .unwrap();

    runtime().block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(node::run(cfg, None, async {
            let _ = stop_rx.await;
        }));
        let mut peer = Peer::new(domain);
        let rejected = |kind: &'static str, needle: &'static str| {
            move |s: &PredictorStatus| {
                s.status == PredictorStatus::REJECTED_INPUT
                    && s.kind == kind
                    && s.message.contains(needle)
            }
        };
        // Velocity before any attitude.
        let s = peer
            .until_status(
                |p| p.vel.publish(velocity(-2.0, 0.0, 0.0)).unwrap(),
                rejected("attitude_missing", "attitude missing"),
                "attitude_missing",
            )
            .await;
        assert_eq!(s.touchdown_velocity.z, -2.0);
        assert_eq!(s.header.frame_id, "surface");
        peer.until_status(
            |p| p.att.publish(attitude(0.0)).unwrap(),
            rejected("quaternion_not_unit", "zero quaternion"),
            "zero quaternion",
        )
        .await;
        peer.until_status(
            |p| p.att.publish(attitude(1.5)).unwrap(),
            rejected("quaternion_not_unit", "norm 1.5"),
            "norm 1.5",
        )
        .await;
        // A valid attitude from now on, with each bad velocity: (vz, vx, stamp offset s,
        // frame), stamped afresh at each send.
        for (vz, vx, dt, frame, kind, needle) in [
            (f64::NAN, 0.0, 0.0, "surface", "not_finite", "not finite"),
            (2.0, 0.0, 0.0, "surface", "velocity_upward", "downwards"),
            (
                -500.0,
                0.0,
                0.0,
                "surface",
                "speed_above_limit",
                "max_speed",
            ),
            (-2.0, 0.0, 30.0, "surface", "stamp_in_future", "future"),
            (-2.0, 0.0, -600.0, "surface", "stamp_too_old", "old"),
            // 80° from vertical: beyond the angle limit.
            (-0.35, 2.0, 0.0, "surface", "angle_above_limit", "angle"),
            // A frame the node does not know, named.
            (
                -2.0,
                0.0,
                0.0,
                "map",
                "unknown_frame",
                "\"map\" is not a frame the node knows",
            ),
        ] {
            peer.until_status(
                |p| {
                    p.att.publish(attitude(1.0)).unwrap();
                    let mut v = velocity(vz, vx, dt);
                    v.header.frame_id = frame.into();
                    p.vel.publish(v).unwrap()
                },
                rejected(kind, needle),
                kind,
            )
            .await;
        }
        // Valid: the node's answer equals the predictor's.
        let ok = peer.until(-2.0, |_| true).await;
        assert_eq!(ok.max_height_m, direct.max_height_m);
        assert_eq!(
            ok.peak_levitated_count as usize,
            direct.peak_levitated_count
        );
        assert_eq!(ok.scale_height_m, direct.scale_height_m);
        assert_eq!(ok.time_s, direct.time_s);
        assert_eq!(ok.snapshots.len(), direct.snapshots.len());
        assert!(ok.peak_levitated_count > 0);
        assert_eq!(
            ok.touchdown_velocity,
            Vector3 {
                x: 0.0,
                y: 0.0,
                z: -2.0
            }
        );
        assert_eq!(ok.header.frame_id, "surface");
        // The run was announced on the status topic before its answer, for the same input.
        // (It may have started during the refusals above: a valid attitude completes the
        // first velocity, which was refused only for want of one.)
        while let Ok(s) = peer.statuses.try_recv() {
            peer.seen.push(s);
        }
        assert!(
            peer.seen
                .iter()
                .any(|s| s.status == PredictorStatus::PREDICTING
                    && s.kind == "dem_run"
                    && s.header.stamp == ok.header.stamp
                    && s.touchdown_velocity == ok.touchdown_velocity),
            "no PREDICTING status for the run: {:?}",
            peer.seen
        );
        // A refusal after the answer leaves it latched: a subscriber joining now gets it.
        peer.until_status(
            |p| p.vel.publish(velocity(f64::NAN, 0.0, 0.0)).unwrap(),
            rejected("not_finite", "not finite"),
            "not_finite after the answer",
        )
        .await;
        let mut late = peer.late_prediction_subscriber();
        let latched = tokio::time::timeout(Duration::from_secs(30), late.recv())
            .await
            .expect("a late subscriber got nothing")
            .unwrap();
        assert_eq!(latched.status, DustPrediction::STATUS_OK);
        assert_eq!(latched.max_height_m, ok.max_height_m);
        assert_eq!(latched.header.stamp, ok.header.stamp);

        // Diagnostics keep coming (1 Hz, also while predicting); the inputs' status reports
        // the refusals as a warning and counts them by kind. Wait for one that has counted
        // all eleven above and the prediction.
        let d = peer
            .until_diagnostic(
                15,
                |d| {
                    let n = |task_name: &str, key: &str| {
                        value(task(d, task_name), key)
                            .and_then(|v| v.parse::<u64>().ok())
                            .unwrap_or(0)
                    };
                    n("inputs", "rejected_inputs") >= 11 && n("predictor", "predictions") >= 1
                },
                "counting the refusals and the prediction",
            )
            .await;
        let inputs = task(&d, "inputs");
        for kind in [
            "attitude_missing",
            "quaternion_not_unit",
            "not_finite",
            "velocity_upward",
            "speed_above_limit",
            "stamp_in_future",
            "stamp_too_old",
            "angle_above_limit",
            "unknown_frame",
        ] {
            let n: u64 = value(inputs, &format!("rejected_{kind}"))
                .unwrap_or_else(|| panic!("no count of {kind}: {inputs:?}"))
                .parse()
                .unwrap();
            assert!(n >= 1, "{kind}");
        }
        let rate: f64 = value(inputs, "velocity_rate_hz").unwrap().parse().unwrap();
        assert!(rate > 0.0, "{inputs:?}");
        assert_eq!(inputs.hardware_id, node::NODE_NAME);
        let diags = peer.diags.lock().unwrap().clone();
        assert!(diags.len() >= 2, "{} diagnostics", diags.len());
        assert!(
            diags.iter().any(|d| {
                let s = task(d, "inputs");
                s.level == DiagnosticStatus::WARN && s.message.contains("input rejected")
            }),
            "no WARN diagnostic for rejected input"
        );
        let predictor = task(&d, "predictor");
        assert_eq!(predictor.level, DiagnosticStatus::OK, "{predictor:?}");
        assert_eq!(value(predictor, "predictions"), Some("1"));
        assert_eq!(value(predictor, "failed_predictions"), Some("0"));
        assert_ne!(value(predictor, "last_prediction_wall_s"), Some("none"));
        let _ = stop_tx.send(());
        node_task.await.unwrap().unwrap();
    });
}

fn node_config(domain: u16, atlas: &Path) -> NodeConfig {
    let mut cfg = NodeConfig::load(Path::new("tests/data/node_tiny_node.yaml")).unwrap();
    cfg.domain_id = Some(domain);
    cfg.discovery_range = Some(DiscoveryRange::Localhost);
    cfg.atlas = Some(atlas.to_path_buf());
    cfg.refine_with_dem = true;
    cfg
}

/// `lunar-dust atlas query` for a vertical touchdown, as JSON.
fn atlas_query(atlas: &Path, speed_mps: f64) -> serde_json::Value {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args(["atlas", "query", atlas.to_str().unwrap(), "--json"])
        .args(["--speed-mps", &speed_mps.to_string(), "--angle-deg", "0"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn node_answers_from_the_atlas_as_atlas_query_does_then_refines() {
    if !netns::enter("node_answers_from_the_atlas_as_atlas_query_does_then_refines") {
        return;
    }
    let domain = netns::domain();
    let atlas = Path::new("tests/data/atlas_tiny.atlas");
    let cfg = node_config(domain, atlas);
    let want = atlas_query(atlas, 2.2);
    let landing = LandingConfig::load(&cfg.predictor_config).unwrap();
    let td = |vz: f64| lunar_dust::config::Touchdown {
        velocity_mps: lunar_dust::dem::Vec3::new(0.0, 0.0, vz),
        attitude_wxyz: common::LEVEL,
    };
    let predictor = Predictor::new(landing, &mut |_| {}).unwrap();
    let direct = predictor
        .predict(&td(-2.2), &Overrides::default(), &mut |_| {})
        .unwrap();
    let direct_out = predictor
        .predict(&td(-3.0), &Overrides::default(), &mut |_| {})
        .unwrap();
    runtime().block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(node::run(cfg, None, async {
            let _ = stop_rx.await;
        }));
        let mut peer = Peer::new(domain);
        let ok = DustPrediction::STATUS_OK;
        // The atlas's answer, field by field as `atlas query` gives it.
        let a = peer
            .until(-2.2, |p| {
                p.status == ok && p.source == DustPrediction::SOURCE_ATLAS
            })
            .await;
        let f = |k: &str| want[k].as_f64().unwrap();
        let n = |k: &str| f(k).round() as u32;
        assert_eq!(a.max_height_m, f("max_height_m"));
        assert_eq!(a.max_height_time_s, f("max_height_time_s"));
        assert_eq!(a.peak_levitated_count, n("peak_levitated_count"));
        assert_eq!(a.peak_time_s, f("peak_time_s"));
        assert_eq!(a.scale_height_m, f("scale_height_m"));
        assert_eq!(a.cloud_top_at_peak_m, f("cloud_top_at_peak_m"));
        assert_eq!(a.flight_time_s, f("flight_time_s"));
        assert_eq!(a.grains_total, n("grains_total"));
        for (got, k) in [
            (a.max_height_m_stddev, "max_height_m_stddev"),
            (a.peak_levitated_count_stddev, "peak_levitated_count_stddev"),
            (a.scale_height_m_stddev, "scale_height_m_stddev"),
            (a.cloud_top_at_peak_m_stddev, "cloud_top_at_peak_m_stddev"),
        ] {
            assert_eq!(got, f(k), "{k}");
            assert!(got > 0.0, "{k}");
        }
        let series = |k: &str| -> Vec<f64> {
            want[k]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        assert_eq!(a.time_s, series("time_s"));
        assert_eq!(a.max_height_series_m, series("max_height_series_m"));
        assert_eq!(a.mean_vz_mps, series("mean_vz_mps"));
        assert_eq!(a.cloud_top_series_m, series("cloud_top_series_m"));
        let counts: Vec<u32> = series("levitated_count")
            .iter()
            .map(|c| c.round() as u32)
            .collect();
        assert_eq!(a.levitated_count, counts);
        let snaps = want["snapshots"].as_array().unwrap();
        assert_eq!(a.snapshots.len(), snaps.len());
        for (h, s) in a.snapshots.iter().zip(snaps) {
            assert_eq!(h.time_s, s["time_s"].as_f64().unwrap());
            let c: Vec<u32> = s["count"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_f64().unwrap().round() as u32)
                .collect();
            assert_eq!(h.counts, c);
            assert_eq!(
                h.header.stamp, a.header.stamp,
                "a histogram answers its input"
            );
        }
        assert!(
            a.wall_time_s < 0.1,
            "an atlas answer took {} s",
            a.wall_time_s
        );
        // Then the DEM's answer for the same touchdown.
        let d = peer
            .until(-2.2, |p| {
                p.status == ok && p.source == DustPrediction::SOURCE_DEM
            })
            .await;
        assert!(d.message.contains("refined by the DEM"), "{}", d.message);
        assert_eq!(d.max_height_m, direct.max_height_m);
        assert_eq!(d.peak_levitated_count as usize, direct.peak_levitated_count);
        assert_eq!(d.cloud_top_at_peak_m, direct.cloud_top_at_peak_m);
        assert!(
            d.cloud_top_at_peak_m_stddev.is_nan(),
            "a DEM run has no measured spread"
        );
        // Outside the atlas (3 m/s): the DEM answers, saying why.
        let o = peer
            .until(-3.0, |p| p.status == ok && p.touchdown_velocity.z == -3.0)
            .await;
        assert_eq!(o.source, DustPrediction::SOURCE_DEM);
        assert!(
            o.message.contains("outside the atlas") && o.message.contains("speed_mps"),
            "{}",
            o.message
        );
        assert_eq!(o.max_height_m, direct_out.max_height_m);
        let _ = stop_tx.send(());
        node_task.await.unwrap().unwrap();
    });
}

#[test]
fn a_damaged_atlas_leaves_the_node_on_the_dem_saying_why() {
    if !netns::enter("a_damaged_atlas_leaves_the_node_on_the_dem_saying_why") {
        return;
    }
    let domain = netns::domain();
    let bad = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("damaged-{}.atlas", std::process::id()));
    let mut bytes = std::fs::read("tests/data/atlas_tiny.atlas").unwrap();
    bytes.truncate(bytes.len() - 10);
    std::fs::write(&bad, &bytes).unwrap();
    let cfg = node_config(domain, &bad);
    runtime().block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(node::run(cfg, None, async {
            let _ = stop_rx.await;
        }));
        let mut peer = Peer::new(domain);
        let p = peer
            .until(-2.0, |p| p.status == DustPrediction::STATUS_OK)
            .await;
        assert_eq!(p.source, DustPrediction::SOURCE_DEM);
        peer.until_diagnostic(
            15,
            |d| {
                let s = task(d, "predictor");
                s.level == DiagnosticStatus::ERROR && s.message.contains("truncated")
            },
            "ERROR naming the damaged atlas",
        )
        .await;
        let _ = stop_tx.send(());
        node_task.await.unwrap().unwrap();
    });
}

/// A landing configuration whose predictions the engine refuses to run: a fixed time step the
/// settled bed takes, but above the stable bound of the contact between a grain and a lander of
/// feather-light material (1 kg/m³). `cache_dir` is fresh, so the node builds its bed (266
/// grains, seconds) and the diagnostics are seen while it loads.
fn failing_landing(dir: &Path) -> PathBuf {
    let tiny = std::fs::read_to_string("tests/data/node_tiny.yaml").unwrap();
    assert!(tiny.contains("cache_dir: beds"));
    let text = tiny.replace("cache_dir: beds", "cache_dir: fresh-beds")
        + "numerics:\n  time_step_s: 2.0e-5\n"
        + "lander:\n  material: { density_kg_per_m3: 1.0, normal_stiffness_n_per_m: 1.0e6, \
           tangential_stiffness_n_per_m: 1.0e6, friction_coefficient: 0.7, \
           normal_damping_ratio: 0.7, tangential_damping_ratio: 0.7 }\n";
    let path = dir.join("failing_landing.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn diagnostics_warn_while_the_bed_loads_err_after_a_failed_prediction_and_go_stale() {
    if !netns::enter(
        "diagnostics_warn_while_the_bed_loads_err_after_a_failed_prediction_and_go_stale",
    ) {
        return;
    }
    let domain = netns::domain();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("diag-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut cfg = NodeConfig::load(Path::new("tests/data/node_tiny_node.yaml")).unwrap();
    cfg.predictor_config = failing_landing(&dir);
    cfg.domain_id = Some(domain);
    cfg.discovery_range = Some(DiscoveryRange::Localhost);
    let stale_after_s = cfg.diagnostics.stale_after_s;
    // Recorded as a bag directory: every diagnostic the node published, from the first.
    let rec = dir.join("run");
    let rec_in = rec.clone();
    runtime().block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(async move {
            node::run(cfg, Some(&rec_in), async {
                let _ = stop_rx.await;
            })
            .await
        });
        let mut peer = Peer::new(domain);
        // A valid touchdown whose run fails: reported on the status topic, with the reason.
        let failed = peer
            .until_status(
                |p| p.send_level(-2.0),
                |s| s.status == PredictorStatus::FAILED,
                "FAILED",
            )
            .await;
        assert_eq!(failed.kind, "prediction_failed");
        assert!(
            failed.message.contains("time step") && failed.message.contains("stable bound"),
            "{}",
            failed.message
        );
        assert_eq!(failed.touchdown_velocity.z, -2.0);
        // The predictor's status is ERROR, saying why, while inputs still arrive.
        let d = peer
            .until_diagnostic(
                15,
                |d| task(d, "predictor").level == DiagnosticStatus::ERROR,
                "ERROR after the failure",
            )
            .await;
        let p = task(&d, "predictor");
        assert!(p.message.contains("the last prediction failed"), "{p:?}");
        assert_eq!(value(p, "failed_predictions"), Some("1"));
        // The inputs stop: their status goes STALE (the predictor's stays ERROR).
        let d = peer
            .until_diagnostic(
                30,
                |d| task(d, "inputs").level == DiagnosticStatus::STALE,
                "STALE after the inputs stopped",
            )
            .await;
        let i = task(&d, "inputs");
        assert!(i.message.contains("no input for"), "{i:?}");
        let age: f64 = value(i, "last_input_age_s").unwrap().parse().unwrap();
        assert!(age > stale_after_s, "{i:?}");
        assert_eq!(task(&d, "predictor").level, DiagnosticStatus::ERROR);
        // Nothing but valid answers on the prediction topic: here, nothing at all.
        assert!(peer.preds.try_recv().is_err());
        let _ = stop_tx.send(());
        node_task.await.unwrap().unwrap();
    });

    // The recording holds what the peer could not see: the first diagnostics, published while
    // the bed was being built.
    assert!(rec.join("metadata.yaml").exists());
    let bag = Bag::open(&rec).unwrap();
    let diags: Vec<DiagnosticArray> = bag
        .payloads("/diagnostics")
        .iter()
        .map(|p| cdr::decode(p).unwrap())
        .collect();
    let levels: Vec<(u8, String)> = diags
        .iter()
        .map(|d| {
            let s = task(d, "predictor");
            (s.level, s.message.clone())
        })
        .collect();
    assert_eq!(
        levels[0],
        (
            DiagnosticStatus::WARN,
            "loading the settled bed".to_string()
        ),
        "{levels:?}"
    );
    let first_error = levels
        .iter()
        .position(|(l, _)| *l == DiagnosticStatus::ERROR)
        .expect("an ERROR recorded");
    assert!(
        levels[first_error..]
            .iter()
            .all(|(l, _)| *l == DiagnosticStatus::ERROR),
        "{levels:?}"
    );
    assert!(
        levels[..first_error]
            .iter()
            .all(|(l, m)| *l == DiagnosticStatus::OK || m == "loading the settled bed"),
        "{levels:?}"
    );
    // The run was announced, then its failure reported; nothing was latched.
    let statuses: Vec<PredictorStatus> = bag
        .payloads("/dust/status")
        .iter()
        .map(|p| cdr::decode(p).unwrap())
        .collect();
    // (An attitude overtaken by its velocity may have been refused as missing: refusals aside.)
    let kinds: Vec<&str> = statuses
        .iter()
        .filter(|s| s.status != PredictorStatus::REJECTED_INPUT)
        .map(|s| s.kind.as_str())
        .collect();
    assert_eq!(kinds, ["dem_run", "prediction_failed"], "{statuses:?}");
    assert!(bag.payloads("/dust/prediction").is_empty());
}
