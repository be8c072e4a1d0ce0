//! The node's configuration: bad YAML refused with the key, and the ROS 2 environment
//! variables resolved as ROS 2 does (one test, so the variables are not raced).

use lunar_dust::ros::config::{DiscoveryRange, NodeConfig};

#[test]
fn node_config_is_validated_and_ros_environment_is_honoured() {
    let shipped = NodeConfig::load(std::path::Path::new("config/node.yaml")).unwrap();
    assert_eq!(shipped.discovery_range, Some(DiscoveryRange::Localhost));
    assert!(
        shipped.predictor_config.ends_with("paper_disc.yaml") && shipped.predictor_config.exists()
    );
    let err = |y: &str| NodeConfig::from_yaml(y, "t.yaml").unwrap_err().to_string();
    assert!(err("topicz: {}\n").contains("topicz"));
    assert!(err("max_rate_hz: -1\n").contains("max_rate_hz"));
    assert!(err("thresholds: { speed_mps: .nan }\n").contains("thresholds.speed_mps"));
    // Relative names are allowed (they resolve in the node's namespace); bad names are not.
    assert!(err("topics: { velocity: lander//velocity }\n").contains("topics.velocity"));
    assert!(err("topics: { velocity: 9lander/velocity }\n").contains("topics.velocity"));
    assert!(err("domain_id: 300\n").contains("domain_id"));
    assert!(err("discovery_range: EVERYWHERE\n").contains("t.yaml"));
    assert!(err("input: { quaternion_norm_tolerance: 0 }\n").contains("quaternion_norm_tolerance"));
    assert!(err("topics: { status: dust/status/ }\n").contains("topics.status"));
    assert!(err("diagnostics: { stale_after_s: 0 }\n").contains("diagnostics.stale_after_s"));
    assert!(err("diagnostics: { stale: 1 }\n").contains("stale"));
    assert!(err("frame_id: /surface\n").contains("frame_id"));
    let e = err("input: { accepted_frames: [sim_ground, \"lander base\"] }\n");
    assert!(e.contains("input.accepted_frames[1]"), "{e}");
    // The blown-bed path needs the gas that blows the bed.
    let e = err("plume_with_bed: true\n");
    assert!(
        e.contains("plume_with_bed") && e.contains("plume_config"),
        "{e}"
    );
    assert!(err("topics: { crater: dust//crater }\n").contains("topics.crater"));
    // The shipped file spells out the defaults of the new keys.
    assert_eq!(shipped.topics.status, "dust/status");
    assert_eq!(shipped.frame_id, "surface");
    assert!(shipped.input.accepted_frames.is_empty());
    assert_eq!(shipped.diagnostics.stale_after_s, 2.0);
    // ROS parameters set configuration keys (nested with '.'), validated as the file is; the
    // shipped relative names resolve in the node's namespace, the absolute one does not move.
    let ros = lunar_dust::ros::args::RosArgs::parse(
        &[
            "--ros-args",
            "-r",
            "__ns:=/lander_a",
            "-r",
            "lander/altitude:=/radar/range",
        ]
        .map(String::from),
        lunar_dust::ros::NODE_NAME,
    )
    .unwrap();
    let mut c = shipped.clone();
    c.apply_parameters(&[
        ("max_rate_hz".into(), serde_json::json!(2.5)),
        ("thresholds.speed_mps".into(), serde_json::json!(0.3)),
        ("touchdown_model".into(), serde_json::json!("free_fall")),
    ])
    .unwrap();
    assert_eq!((c.max_rate_hz, c.thresholds.speed_mps), (2.5, 0.3));
    c.resolve_topics(&ros).unwrap();
    assert_eq!(c.topics.velocity, "/lander_a/lander/velocity");
    assert_eq!(c.topics.prediction, "/lander_a/dust/prediction");
    assert_eq!(c.topics.crater, "/lander_a/dust/crater");
    assert_eq!(c.topics.altitude, "/radar/range");
    assert_eq!(c.topics.diagnostics, "/diagnostics");
    let refused = |k: &str, v: serde_json::Value| {
        shipped
            .clone()
            .apply_parameters(&[(k.into(), v)])
            .unwrap_err()
            .to_string()
    };
    assert!(refused("max_rate_hz", serde_json::json!(0)).contains("max_rate_hz"));
    assert!(refused("thresholds.nope", serde_json::json!(1)).contains("thresholds.nope"));
    assert!(refused("touchdown_model", serde_json::json!("hover")).contains("parameters"));
    let extra =
        NodeConfig::from_yaml("input: { accepted_frames: [sim_ground] }\n", "t.yaml").unwrap();
    assert_eq!(extra.input.accepted_frames, ["sim_ground"]);

    let d = NodeConfig::default();
    let set = |k: &str, v: Option<&str>| unsafe {
        // SAFETY: this test is the only one in its process touching the environment.
        match v {
            Some(v) => std::env::set_var(k, v),
            None => std::env::remove_var(k),
        }
    };
    set("ROS_DOMAIN_ID", None);
    set("ROS_AUTOMATIC_DISCOVERY_RANGE", None);
    set("ROS_LOCALHOST_ONLY", None);
    assert_eq!(d.resolved_domain().unwrap(), 0);
    assert_eq!(d.resolved_discovery().unwrap(), DiscoveryRange::Subnet);
    set("ROS_DOMAIN_ID", Some("42"));
    assert_eq!(d.resolved_domain().unwrap(), 42);
    set("ROS_DOMAIN_ID", Some("forty"));
    assert!(
        d.resolved_domain()
            .unwrap_err()
            .to_string()
            .contains("ROS_DOMAIN_ID")
    );
    set("ROS_LOCALHOST_ONLY", Some("1"));
    assert_eq!(d.resolved_discovery().unwrap(), DiscoveryRange::Localhost);
    set("ROS_AUTOMATIC_DISCOVERY_RANGE", Some("OFF"));
    assert_eq!(d.resolved_discovery().unwrap(), DiscoveryRange::Off);
    set("ROS_AUTOMATIC_DISCOVERY_RANGE", Some("SUBNET"));
    assert_eq!(d.resolved_discovery().unwrap(), DiscoveryRange::Subnet);
    set("ROS_AUTOMATIC_DISCOVERY_RANGE", Some("nowhere"));
    assert!(d.resolved_discovery().is_err());
    // The config's keys win over the environment.
    let c = NodeConfig {
        domain_id: Some(7),
        discovery_range: Some(DiscoveryRange::Localhost),
        ..NodeConfig::default()
    };
    assert_eq!(c.resolved_domain().unwrap(), 7);
    assert_eq!(c.resolved_discovery().unwrap(), DiscoveryRange::Localhost);
}
