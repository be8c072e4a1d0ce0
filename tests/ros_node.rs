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
