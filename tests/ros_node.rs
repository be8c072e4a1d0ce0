//! The node in-process, driven by a ros2-client publisher on its own DDS domain, inside a
//! loopback-only network namespace: a valid descent gives the same prediction as the
//! predictor called directly, and every kind of bad input gives REJECTED_INPUT with a reason.

mod common;
mod netns;

use std::path::Path;
use std::time::{Duration, Instant};

use futures::StreamExt;
use lunar_dust::config::LandingConfig;
use lunar_dust::node;
use lunar_dust::predict::{Overrides, Predictor};
use lunar_dust::ros::config::{DiscoveryRange, NodeConfig};
use lunar_dust::ros::msgs::*;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};

fn stamped(t: f64) -> Header {
    Header {
        stamp: Time::from_secs_f64(t),
        frame_id: "surface".into(),
    }
}

fn now() -> f64 {
    Time::now().as_secs_f64()
}

#[test]
fn node_predicts_for_valid_input_and_rejects_bad_input() {
    if !netns::enter("node_predicts_for_valid_input_and_rejects_bad_input") {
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

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(node::run(cfg, None, async {
            let _ = stop_rx.await;
        }));

        // The test's own participant, on loopback.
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
        let reliable = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(100)),
            })
            .history(History::KeepLast { depth: 10 });
        let latched = reliable
            .clone()
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 });
        let vt = peer
            .create_topic(
                &Name::new("/lander", "velocity").unwrap(),
                MessageTypeName::new("geometry_msgs", "TwistStamped"),
                &reliable,
            )
            .unwrap();
        let at = peer
            .create_topic(
                &Name::new("/lander", "attitude").unwrap(),
                MessageTypeName::new("geometry_msgs", "QuaternionStamped"),
                &reliable,
            )
            .unwrap();
        let pt = peer
            .create_topic(
                &Name::new("/dust", "prediction").unwrap(),
                MessageTypeName::new("lunar_dust_msgs", "DustPrediction"),
                &latched,
            )
            .unwrap();
        let vel_pub = peer
            .create_publisher::<TwistStamped>(&vt, Some(reliable.clone()))
            .unwrap();
        let att_pub = peer
            .create_publisher::<QuaternionStamped>(&at, Some(reliable.clone()))
            .unwrap();
        let pred_sub = peer
            .create_subscription::<DustPrediction>(&pt, Some(latched.clone()))
            .unwrap();
        let mut preds = Box::pin(pred_sub.async_stream());
        // Diagnostics, collected in the background for the whole test.
        let dt = peer
            .create_topic(
                &Name::new("/", "diagnostics").unwrap(),
                MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
                &reliable,
            )
            .unwrap();
        let diag_sub = peer
            .create_subscription::<DiagnosticArray>(&dt, Some(reliable.clone()))
            .unwrap();
        let diags = std::sync::Arc::new(std::sync::Mutex::new(Vec::<DiagnosticArray>::new()));
        let sink = diags.clone();
        tokio::spawn(async move {
            let mut s = Box::pin(diag_sub.async_stream());
            while let Some(Ok((d, _))) = s.next().await {
                sink.lock().unwrap().push(d);
            }
        });

        let velocity = |z: f64, x: f64, dt: f64| TwistStamped {
            header: stamped(now() + dt),
            twist: Twist {
                linear: Vector3 { x, y: 0.0, z },
                angular: Vector3::default(),
            },
        };
        let attitude = |w: f64| QuaternionStamped {
            header: stamped(now()),
            quaternion: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w,
            },
        };

        // Sends `send` every 100 ms until a prediction whose status and message match arrives.
        macro_rules! expect {
            ($send:expr, $status:expr, $needle:expr) => {{
                let deadline = Instant::now() + Duration::from_secs(60);
                loop {
                    assert!(
                        Instant::now() < deadline,
                        "no {} containing {:?}",
                        $status,
                        $needle
                    );
                    $send;
                    let got = tokio::time::timeout(Duration::from_millis(100), preds.next()).await;
                    if let Ok(Some(Ok((p, _)))) = got {
                        let p: DustPrediction = p;
                        if p.status == $status && p.message.contains($needle) {
                            break p;
                        }
                    }
                }
            }};
        }
        let rejected = DustPrediction::STATUS_REJECTED_INPUT;
        // Velocity before any attitude.
        let p = expect!(
            vel_pub.publish(velocity(-2.0, 0.0, 0.0)).unwrap(),
            rejected,
            "attitude missing"
        );
        assert_eq!(p.touchdown_velocity.z, -2.0);
        expect!(
            att_pub.publish(attitude(0.0)).unwrap(),
            rejected,
            "zero quaternion"
        );
        expect!(att_pub.publish(attitude(1.5)).unwrap(), rejected, "norm");
        // A valid attitude from now on.
        att_pub.publish(attitude(1.0)).unwrap();
        expect!(
            {
                att_pub.publish(attitude(1.0)).unwrap();
                vel_pub.publish(velocity(f64::NAN, 0.0, 0.0)).unwrap()
            },
            rejected,
            "not finite"
        );
        expect!(
            vel_pub.publish(velocity(2.0, 0.0, 0.0)).unwrap(),
            rejected,
            "downwards"
        );
        expect!(
            vel_pub.publish(velocity(-500.0, 0.0, 0.0)).unwrap(),
            rejected,
            "max_speed"
        );
        expect!(
            vel_pub.publish(velocity(-2.0, 0.0, 30.0)).unwrap(),
            rejected,
            "future"
        );
        expect!(
            vel_pub.publish(velocity(-2.0, 0.0, -600.0)).unwrap(),
            rejected,
            "old"
        );
        // 80° from vertical: beyond the angle limit.
        expect!(
            vel_pub.publish(velocity(-0.35, 2.0, 0.0)).unwrap(),
            rejected,
            "angle"
        );
        // Valid: the node's answer equals the predictor's.
        let ok = expect!(
            {
                att_pub.publish(attitude(1.0)).unwrap();
                vel_pub.publish(velocity(-2.0, 0.0, 0.0)).unwrap()
            },
            DustPrediction::STATUS_OK,
            ""
        );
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
        // Diagnostics keep coming (1 Hz, also while predicting) and report the rejections as a
        // warning; wait for one that has counted all nine kinds above.
        let status = |d: &DiagnosticArray| d.status[0].clone();
        let rejected = |d: &DiagnosticArray| {
            status(d)
                .values
                .iter()
                .find(|v| v.key == "rejected_inputs")
                .and_then(|v| v.value.parse::<u64>().ok())
                .unwrap_or(0)
        };
        let deadline = Instant::now() + Duration::from_secs(15);
        // (at least two of them, to see them keep coming).
        while !{
            let d = diags.lock().unwrap();
            d.len() >= 2 && d.iter().any(|d| rejected(d) >= 9)
        } {
            assert!(
                Instant::now() < deadline,
                "no diagnostic counting the rejections"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let diags = diags.lock().unwrap().clone();
        assert!(diags.len() >= 2, "{} diagnostics", diags.len());
        assert!(
            diags
                .iter()
                .any(|d| status(d).level == DiagnosticStatus::WARN
                    && status(d).message.contains("input rejected")),
            "no WARN diagnostic for rejected input"
        );
        let _ = stop_tx.send(());
        node_task.await.unwrap().unwrap();
    });
}

/// A ros2-client peer on the node's domain: publishes velocity and attitude, collects the
/// predictions and diagnostics the node publishes.
struct Peer {
    /// Kept for the peer's lifetime: its publishers and subscriptions live in it.
    _node: ros2_client::Node,
    _ctx: Context,
    vel: ros2_client::Publisher<TwistStamped>,
    att: ros2_client::Publisher<QuaternionStamped>,
    preds: tokio::sync::mpsc::UnboundedReceiver<DustPrediction>,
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
                NodeName::new("/", "lunar_dust_atlas_peer").unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap();
        tokio::spawn(peer.spinner().unwrap().spin());
        let reliable = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Wait(Duration::from_millis(100)),
            })
            .history(History::KeepLast { depth: 10 });
        let latched = reliable
            .clone()
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 });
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
        let dt = topic(
            "/",
            "diagnostics",
            "diagnostic_msgs",
            "DiagnosticArray",
            &reliable,
        );
        let vel = peer.create_publisher(&vt, Some(reliable.clone())).unwrap();
        let att = peer.create_publisher(&at, Some(reliable.clone())).unwrap();
        let pred_sub = peer
            .create_subscription::<DustPrediction>(&pt, Some(latched.clone()))
            .unwrap();
        let diag_sub = peer
            .create_subscription::<DiagnosticArray>(&dt, Some(reliable.clone()))
            .unwrap();
        let (tx, preds) = tokio::sync::mpsc::unbounded_channel();
        tokio::spawn(async move {
            let mut s = Box::pin(pred_sub.async_stream());
            while let Some(Ok((p, _))) = s.next().await {
                if tx.send(p).is_err() {
                    break;
                }
            }
        });
        let diags = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let sink = diags.clone();
        tokio::spawn(async move {
            let mut s = Box::pin(diag_sub.async_stream());
            while let Some(Ok((d, _))) = s.next().await {
                sink.lock().unwrap().push(d);
            }
        });
        Peer {
            _node: peer,
            _ctx: ctx,
            vel,
            att,
            preds,
            diags,
        }
    }

    /// Sends a level attitude and the velocity `(0, 0, vz)` every 100 ms until a prediction
    /// that `want` accepts arrives (within 60 s).
    async fn until(&mut self, vz: f64, want: impl Fn(&DustPrediction) -> bool) -> DustPrediction {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            assert!(
                Instant::now() < deadline,
                "no such prediction for vz = {vz}"
            );
            self.att
                .publish(QuaternionStamped {
                    header: stamped(now()),
                    quaternion: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: 1.0,
                    },
                })
                .unwrap();
            self.vel
                .publish(TwistStamped {
                    header: stamped(now()),
                    twist: Twist {
                        linear: Vector3 {
                            x: 0.0,
                            y: 0.0,
                            z: vz,
                        },
                        angular: Vector3::default(),
                    },
                })
                .unwrap();
            let end = Instant::now() + Duration::from_millis(100);
            while let Ok(Some(p)) = tokio::time::timeout_at(end.into(), self.preds.recv()).await {
                if want(&p) {
                    return p;
                }
            }
        }
    }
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
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async move {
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
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async move {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(node::run(cfg, None, async {
            let _ = stop_rx.await;
        }));
        let mut peer = Peer::new(domain);
        let p = peer
            .until(-2.0, |p| p.status == DustPrediction::STATUS_OK)
            .await;
        assert_eq!(p.source, DustPrediction::SOURCE_DEM);
        let deadline = Instant::now() + Duration::from_secs(15);
        loop {
            let found = peer.diags.lock().unwrap().iter().any(|d| {
                d.status[0].level == DiagnosticStatus::ERROR
                    && d.status[0].message.contains("truncated")
            });
            if found {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "no ERROR diagnostic naming the damaged atlas"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let _ = stop_tx.send(());
        node_task.await.unwrap().unwrap();
    });
}
