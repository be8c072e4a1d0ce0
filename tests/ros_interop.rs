//! Interoperation with a real third-party DDS implementation: Eclipse Cyclone DDS (its Python
//! binding `cyclonedds` from PyPI, installed here if missing) publishes the lander's
//! TwistStamped and QuaternionStamped with ROS 2 naming and decodes our DustPrediction,
//! HeightHistogram, PredictorStatus, MarkerArray and TFMessage (`/tf_static`)
//! (`tests/interop/peer.py`). The node runs as the real binary; everything inside a
//! loopback-only network namespace.

mod common;
mod interop;
mod netns;

use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use lunar_dust::config::LandingConfig;
use lunar_dust::predict::{Overrides, Predictor, Touchdown};

/// The predictor's own answer on the tiny test landing for a level touchdown at
/// `(vx, 0, vz)` m/s: what the node must publish for it.
fn direct_prediction(vx: f64, vz: f64) -> lunar_dust::predict::Prediction {
    let landing = LandingConfig::load(Path::new("tests/data/node_tiny.yaml")).unwrap();
    Predictor::new(landing, &mut |_| {})
        .unwrap()
        .predict(
            &Touchdown {
                velocity_mps: [vx, 0.0, vz].into(),
                attitude_wxyz: common::LEVEL,
            },
            &Overrides::default(),
            &mut |_| {},
        )
        .unwrap()
}

/// Starts the node binary on the tiny test landing (`tests/data/node_tiny_node.yaml`) in
/// `domain`, with the ROS arguments `ros` (none if empty).
fn start_node(domain: u16, ros: &[&str]) -> Child {
    start_node_with("tests/data/node_tiny_node.yaml", domain, ros)
}

/// [`start_node`] with the node configuration `config`.
fn start_node_with(config: &str, domain: u16, ros: &[&str]) -> Child {
    start_node_recording(config, domain, None, ros)
}

/// [`start_node_with`], recording to `record` if set.
fn start_node_recording(config: &str, domain: u16, record: Option<&Path>, ros: &[&str]) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lunar-dust"));
    c.args(["node", "--config", config])
        .args(["--domain-id", &domain.to_string()]);
    if let Some(r) = record {
        c.arg("--record").arg(r);
    }
    if !ros.is_empty() {
        c.arg("--ros-args").args(ros);
    }
    c.env("RUST_LOG", "lunar_dust=info").spawn().expect("node")
}

/// SIGTERM, then a clean exit (status 0) within 10 s.
fn stop_node(node: &mut Child) {
    interop::kill(node.id(), 15);
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = node.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "node did not stop on SIGTERM");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "node exit {status:?}");
}

#[test]
fn cyclone_dds_peer_drives_the_node_and_decodes_its_predictions() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("cyclone_dds_peer_drives_the_node_and_decodes_its_predictions") {
        return;
    }
    let domain = netns::domain();
    let direct = direct_prediction(0.5, -2.0);

    let mut node = start_node(domain, &[]);

    // A NaN velocity first: refused on the status topic, with its kind and the reason, and
    // never on the latched prediction topic (nor a histogram).
    let (bad, _) = interop::peer(domain, &["--bad", "nan", "--wait-s", "6"]);
    let refusals = bad["statuses"].as_array().expect("statuses");
    assert!(!refusals.is_empty(), "no refusal of a NaN velocity: {bad}");
    assert!(refusals.iter().all(|s| s["status"] == 1), "{bad}");
    assert!(
        refusals.iter().any(|s| s["kind"] == "not_finite"
            && s["message"].as_str().unwrap().contains("not finite")
            && s["header"]["frame_id"] == "surface"),
        "{bad}"
    );
    assert_eq!(bad["predictions"], serde_json::json!([]), "{bad}");
    assert!(bad["histograms"].as_array().unwrap().is_empty());
    // Before any answer, /tf_static (latched) states the frames: the touchdown frame under the
    // surface frame, the disc level.
    let tf = bad["tf_static"]
        .as_array()
        .unwrap()
        .last()
        .unwrap_or_else(|| panic!("no /tf_static: {bad}"))["transforms"]
        .clone();
    assert_eq!(tf.as_array().unwrap().len(), 1, "{tf}");
    assert_eq!(tf[0]["header"]["frame_id"], "surface", "{tf}");
    assert_eq!(tf[0]["child_frame_id"], "surface_touchdown", "{tf}");
    assert_eq!(
        tf[0]["transform"]["rotation"],
        serde_json::json!({"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0})
    );
    assert_eq!(
        tf[0]["transform"]["translation"],
        serde_json::json!({"x": 0.0, "y": 0.0, "z": 0.0})
    );

    // Inputs in a frame the node does not know: refused, naming the frame.
    let (map, _) = interop::peer(domain, &["--frame-id", "map", "--wait-s", "4"]);
    assert!(
        map["statuses"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["kind"] == "unknown_frame"
                && s["message"].as_str().unwrap().contains("\"map\"")),
        "{map}"
    );
    assert_eq!(map["predictions"], serde_json::json!([]), "{map}");

    // A valid oblique descent: the prediction and histogram decode with the predictor's values.
    let (good, code) = interop::peer(domain, &["--vx", "0.5", "--vz", "-2.0", "--wait-s", "60"]);
    assert_eq!(code, 0, "{good}");
    let answers = good["predictions"].as_array().unwrap();
    assert!(answers.iter().all(|p| p["status"] == 0), "{good}");
    let ok = answers
        .first()
        .unwrap_or_else(|| panic!("no prediction: {good}"))
        .clone();
    // On the status topic: the run announced (unless that one sample went out before the
    // peer's reader had matched), and at most the refusal of a first velocity that overtook
    // its attitude (the inputs are two topics).
    let statuses = good["statuses"].as_array().unwrap();
    assert!(
        statuses
            .iter()
            .all(|s| (s["status"] == 3 && s["kind"] == "dem_run")
                || (s["status"] == 1
                    && (s["kind"] == "attitude_missing" || s["kind"] == "attitude_stale"))),
        "{good}"
    );
    assert_eq!(ok["max_height_m"].as_f64().unwrap(), direct.max_height_m);
    assert_eq!(
        ok["peak_levitated_count"].as_u64().unwrap() as usize,
        direct.peak_levitated_count
    );
    assert_eq!(
        ok["scale_height_m"].as_f64().unwrap(),
        direct.scale_height_m
    );
    assert_eq!(ok["time_s"].as_array().unwrap().len(), direct.time_s.len());
    assert_eq!(ok["touchdown_velocity"]["x"].as_f64().unwrap(), 0.5);
    assert_eq!(ok["attitude"]["w"].as_f64().unwrap(), 1.0);
    assert_eq!(ok["header"]["frame_id"], "surface");
    // Version 2 of the contract: the fields after `snapshots` decode in a third-party peer.
    assert_eq!(
        ok["grains_total"].as_u64().unwrap() as usize,
        direct.grains_total
    );
    assert_eq!(
        ok["cloud_top_at_peak_m"].as_f64().unwrap(),
        direct.cloud_top_at_peak_m
    );
    assert_eq!(ok["flight_time_s"].as_f64().unwrap(), direct.flight_time_s);
    assert_eq!(
        ok["cloud_top_series_m"].as_array().unwrap().len(),
        direct.cloud_top_series_m.len()
    );
    assert!(ok["wall_time_s"].as_f64().unwrap() > 0.0);
    assert_eq!(ok["source"], 0, "a DEM answer");
    // NaN (no spread measured for one DEM run) arrives as null in the peer's JSON.
    assert!(ok["cloud_top_at_peak_m_stddev"].is_null(), "{ok}");
    // The stamp is that of the newest input used: within the peer's publishing window.
    let stamp = ok["header"]["stamp"]["sec"].as_f64().unwrap()
        + 1e-9 * ok["header"]["stamp"]["nanosec"].as_f64().unwrap();
    let first = good["first_publish_wall_s"].as_f64().unwrap();
    assert!(
        stamp >= first - 0.01 && stamp <= ok["received_wall_s"].as_f64().unwrap(),
        "stamp {stamp}"
    );
    let peak = direct.snapshots.last().unwrap();
    let hist = &good["histograms"].as_array().unwrap()[0];
    let counts: Vec<usize> = hist["counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(counts, peak.count);
    assert_eq!(
        hist["bin_edges_m"].as_array().unwrap().len(),
        peak.count.len() + 1
    );
    // The 3-D markers (RViz / Foxglove): a DELETEALL, one disc per non-empty band of the
    // histogram at peak, and a label with the cloud top and the peak count.
    let arrays = good["markers"].as_array().unwrap();
    let m = arrays
        .last()
        .unwrap_or_else(|| panic!("no markers: {good}"))["markers"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(m[0]["action"], 3, "{m:?}");
    let bands = m.iter().filter(|x| x["ns"] == "dust_bands").count();
    assert_eq!(bands, counts.iter().filter(|&&c| c > 0).count());
    assert!(
        m.iter()
            .all(|x| x["action"] == 3 || x["header"]["frame_id"] == "surface")
    );
    let label = m
        .iter()
        .find(|x| x["ns"] == "dust_cloud_top" && x["type"] == 9)
        .expect("a label");
    assert!(
        label["text"]
            .as_str()
            .unwrap()
            .contains(&format!("{} grains (DEM)", direct.peak_levitated_count)),
        "{label}"
    );
    // And one column per snapshot at the configured times, beside the peak's, labelled with
    // its time and grain count.
    let (peak_snapshot, at_times) = direct.snapshots.split_last().unwrap();
    assert_eq!(peak_snapshot.count, peak.count);
    assert!(!at_times.is_empty());
    for (i, h) in at_times.iter().enumerate() {
        let ns = format!("dust_snapshot_{i}");
        let column: Vec<_> = m.iter().filter(|x| x["ns"] == ns.as_str()).collect();
        assert_eq!(
            column.len(),
            h.count.iter().filter(|&&c| c > 0).count(),
            "{ns}"
        );
        assert!(
            column
                .iter()
                .all(|x| x["pose"]["position"]["y"].as_f64().unwrap() > 0.0),
            "{ns}"
        );
        let label = m
            .iter()
            .find(|x| x["ns"] == "dust_snapshot_labels" && x["id"] == i)
            .unwrap_or_else(|| panic!("no label of {ns}"));
        let grains: usize = h.count.iter().sum();
        assert_eq!(
            label["text"],
            format!("t = {:.0} ms: {grains} grains", h.time_s * 1e3)
        );
    }
    // The frames again, with the answer's attitude (level here).
    let tf = &good["tf_static"].as_array().unwrap().last().unwrap()["transforms"][0];
    assert_eq!(tf["child_frame_id"], "surface_touchdown", "{tf}");
    assert_eq!(tf["transform"]["rotation"]["w"], 1.0, "{tf}");
    let latency =
        ok["received_wall_s"].as_f64().unwrap() - good["first_publish_wall_s"].as_f64().unwrap();
    println!(
        "input to published prediction through Cyclone DDS: {latency:.3} s (prediction wall time {:.3} s)",
        direct.wall_time_s - direct.phases.bed_s
    );

    // SIGTERM: a clean exit.
    stop_node(&mut node);
}

/// Two nodes side by side for two landers, told apart by their ROS arguments only (rcl's
/// grammar): namespaces, a node name, a remapped input and a parameter. Each Cyclone DDS peer
/// drives one node under its resolved names and hears that node's answer, and only that one.
#[test]
fn two_namespaced_nodes_answer_their_own_lander() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("two_namespaced_nodes_answer_their_own_lander") {
        return;
    }
    let domain = netns::domain();
    let start = |ros: &[&str]| start_node(domain, ros);
    let mut a = start(&[
        "-r",
        "__ns:=/lander_a",
        "-r",
        "__node:=dust_a",
        "-p",
        "max_rate_hz:=5.0",
    ]);
    let mut b = start(&["-r", "__ns:=/lander_b", "-r", "lander/velocity:=/gnc/vel_b"]);
    let (for_a, for_b) = std::thread::scope(|s| {
        let pa = s.spawn(|| {
            interop::peer(
                domain,
                &[
                    "--velocity-topic",
                    "/lander_a/lander/velocity",
                    "--attitude-topic",
                    "/lander_a/lander/attitude",
                    "--dust-ns",
                    "/lander_a",
                    "--vz",
                    "-2.0",
                    "--wait-s",
                    "60",
                ],
            )
        });
        let pb = s.spawn(|| {
            interop::peer(
                domain,
                &[
                    "--velocity-topic",
                    "/gnc/vel_b",
                    "--attitude-topic",
                    "/lander_b/lander/attitude",
                    "--dust-ns",
                    "/lander_b",
                    "--vx",
                    "0.3",
                    "--vz",
                    "-1.5",
                    "--wait-s",
                    "60",
                ],
            )
        });
        (pa.join().unwrap(), pb.join().unwrap())
    });
    for (node, (report, code), vx, vz) in [("a", &for_a, 0.0, -2.0), ("b", &for_b, 0.3, -1.5)] {
        assert_eq!(*code, 0, "node {node}: no prediction: {report}");
        let answers = report["predictions"].as_array().unwrap();
        assert!(!answers.is_empty(), "{report}");
        for p in answers {
            let v = &p["touchdown_velocity"];
            assert_eq!(
                (v["x"].as_f64().unwrap(), v["z"].as_f64().unwrap()),
                (vx, vz),
                "node {node} answered another lander: {p}"
            );
        }
    }
    for n in [&mut a, &mut b] {
        stop_node(n);
    }
}

/// Simulated time, as `ros2 bag play --clock` gives it: the peer plays a clock from 2001 on
/// `/clock` and stamps its inputs by it. With `use_sim_time` the node judges and stamps by that
/// clock and answers; without, the same inputs are 25 years old and all refused.
#[test]
fn with_use_sim_time_the_node_judges_inputs_by_clock() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("with_use_sim_time_the_node_judges_inputs_by_clock") {
        return;
    }
    let domain = netns::domain();
    let t0_s = 1.0e9; // 2001-09-09
    let run = |ros: &[&str], wait_s: &str| {
        let mut node = start_node(domain, ros);
        let report = interop::peer(
            domain,
            &["--sim-time-s", &t0_s.to_string(), "--wait-s", wait_s],
        );
        stop_node(&mut node);
        report
    };
    let (sim, code) = run(&["-p", "use_sim_time:=true"], "60");
    assert_eq!(code, 0, "no prediction under simulated time: {sim}");
    let p = &sim["predictions"][0];
    let stamp = p["header"]["stamp"]["sec"].as_f64().unwrap();
    assert!(
        (t0_s..t0_s + 120.0).contains(&stamp),
        "stamp {stamp}: not the simulated time"
    );
    for s in sim["statuses"].as_array().unwrap() {
        assert!(
            s["kind"] == "dem_run"
                || s["kind"] == "clock_missing"
                || s["kind"] == "attitude_missing",
            "{s}"
        );
    }
    let (wall, _) = run(&["-p", "use_sim_time:=false"], "4");
    assert_eq!(wall["predictions"], serde_json::json!([]), "{wall}");
    assert!(
        wall["statuses"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["kind"] == "stamp_too_old"),
        "{wall}"
    );
}

/// The `~/predict` service through a third-party client: Cyclone DDS's Python binding calls it
/// as rmw_cyclonedds does (request and reply topics, its 16-byte request header; the node runs
/// with `service_mapping: cyclone`). A what-if is answered with the predictor's own values and
/// nothing is published on the topics; bad requests are refused, saying why.
#[test]
fn the_predict_service_answers_what_ifs_and_refuses_bad_ones() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("the_predict_service_answers_what_ifs_and_refuses_bad_ones") {
        return;
    }
    let domain = netns::domain();
    let direct = direct_prediction(0.3, -1.8);
    let mut node = start_node(
        domain,
        &["-r", "__ns:=/lander_a", "-p", "service_mapping:=cyclone"],
    );
    let requests = serde_json::json!([
        {"vx": 0.3, "vz": -1.8},
        {"vz": 1.0},
        {"vz": -2.0, "qw": 0.5},
    ]);
    let (report, code) = interop::peer(
        domain,
        &[
            "--service",
            "/lander_a/lunar_dust_predictor/predict",
            "--requests",
            &requests.to_string(),
            "--wait-s",
            "60",
        ],
    );
    stop_node(&mut node);
    assert_eq!(code, 0, "{report}");
    let replies = report["replies"].as_array().unwrap();
    assert_eq!(replies.len(), 3, "{report}");
    let ok = &replies[0];
    assert_eq!(ok["accepted"], true, "{ok}");
    let p = &ok["prediction"];
    assert_eq!(p["max_height_m"].as_f64().unwrap(), direct.max_height_m);
    assert_eq!(
        p["peak_levitated_count"].as_u64().unwrap() as usize,
        direct.peak_levitated_count
    );
    assert_eq!(
        p["cloud_top_at_peak_m"].as_f64().unwrap(),
        direct.cloud_top_at_peak_m
    );
    assert_eq!(p["touchdown_velocity"]["x"].as_f64().unwrap(), 0.3);
    assert_eq!(p["source"], 0, "the tiny node has no atlas: a DEM answer");
    assert_eq!(replies[1]["accepted"], false);
    assert!(
        replies[1]["message"]
            .as_str()
            .unwrap()
            .contains("touchdown refused"),
        "{}",
        replies[1]
    );
    assert_eq!(replies[2]["accepted"], false);
    assert!(
        replies[2]["message"].as_str().unwrap().contains("norm"),
        "{}",
        replies[2]
    );
}

/// A ros2-client node for the tests' own clients, in `domain` on loopback, and its context.
fn client_node(domain: u16) -> (ros2_client::Context, ros2_client::Node) {
    let ctx = ros2_client::Context::from_domain_participant(
        lunar_dust::node::participant(domain, lunar_dust::ros::config::DiscoveryRange::Localhost)
            .unwrap(),
    )
    .unwrap();
    let node = ctx
        .new_node(
            ros2_client::NodeName::new("/", "test_client").unwrap(),
            ros2_client::NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    (ctx, node)
}

/// A client of `service` (type `pkg/srv/ty`) with the enhanced mapping (rmw_fastrtps's, what
/// `ros2 param` and `ros2 service call` use on ROS 2's default RMW).
fn enhanced_client<Q, P>(
    node: &mut ros2_client::Node,
    service: &str,
    pkg: &str,
    ty: &str,
) -> ros2_client::Client<Q, P>
where
    Q: ros2_client::Message + Clone + 'static,
    P: ros2_client::Message + 'static,
{
    let (ns, base) = lunar_dust::ros::config::split_topic(service).unwrap();
    let qos = ros2_client::QosProfile::publisher_default();
    node.create_client(
        ros2_client::ServiceMapping::Enhanced,
        &ros2_client::Name::new(&ns, &base).unwrap(),
        &ros2_client::ServiceTypeName::new(pkg, ty),
        qos.clone(),
        qos,
    )
    .unwrap()
}

/// Calls `client` once the service is there; panics after `timeout_s`.
async fn call<Q, P>(
    node: &ros2_client::Node,
    client: &ros2_client::Client<Q, P>,
    request: Q,
    timeout_s: u64,
) -> P
where
    Q: ros2_client::Message + 'static,
    P: ros2_client::Message + 'static,
{
    tokio::time::timeout(Duration::from_secs(timeout_s), async {
        client.wait_for_service(node).await;
        let id = client.async_send_request(request).await.unwrap();
        client.async_receive_response(id).await.unwrap()
    })
    .await
    .expect("no answer in time")
}

/// The node's parameters through ros2-client's own clients with the enhanced mapping (what
/// `ros2 param` uses on ROS 2's default RMW): each is described with its range, a set outside
/// the range or of a read-only one is refused with the reason, an accepted one is published on
/// `/parameter_events` and applies at once (a what-if the old tolerance refuses is answered
/// after the change). The `~/predict` service is reached through the same mapping.
#[test]
fn parameters_and_the_predict_service_through_ros2_clients() {
    use ros2_client::ParameterValue as V;
    use ros2_client::parameters::raw;
    use ros2_client::rcl_interfaces as rcl;
    if !netns::enter("parameters_and_the_predict_service_through_ros2_clients") {
        return;
    }
    let domain = netns::domain();
    let direct = direct_prediction(0.0, -1.8);
    let mut node = start_node(domain, &["-r", "__ns:=/lander_a", "-p", "max_rate_hz:=2.0"]);
    let rt = tokio::runtime::Runtime::new().unwrap();
    let base = "/lander_a/lunar_dust_predictor";
    let outcome = rt.block_on(async {
        let (ctx, mut me) = client_node(domain);
        tokio::spawn(me.spinner().unwrap().spin());
        let events = me
            .create_subscription::<raw::ParameterEvent>(&ctx.get_parameter_events_topic(), None)
            .unwrap();
        let describe =
            enhanced_client::<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>(
                &mut me,
                &format!("{base}/describe_parameters"),
                "rcl_interfaces",
                "DescribeParameters",
            );
        let get = enhanced_client::<rcl::GetParametersRequest, rcl::GetParametersResponse>(
            &mut me,
            &format!("{base}/get_parameters"),
            "rcl_interfaces",
            "GetParameters",
        );
        let set = enhanced_client::<rcl::SetParametersRequest, rcl::SetParametersResponse>(
            &mut me,
            &format!("{base}/set_parameters"),
            "rcl_interfaces",
            "SetParameters",
        );
        let list = enhanced_client::<rcl::ListParametersRequest, rcl::ListParametersResponse>(
            &mut me,
            &format!("{base}/list_parameters"),
            "rcl_interfaces",
            "ListParameters",
        );
        let predict = enhanced_client::<
            lunar_dust::ros::msgs::PredictRequest,
            lunar_dust::ros::msgs::PredictResponse,
        >(
            &mut me,
            &format!("{base}/predict"),
            "lunar_dust_msgs",
            "Predict",
        );

        let d = call(
            &me,
            &describe,
            rcl::DescribeParametersRequest {
                names: vec!["max_rate_hz".into(), "frame_id".into()],
            },
            60,
        )
        .await
        .values;
        assert_eq!(d.len(), 2);
        assert_eq!(d[0].r#type, raw::ParameterType::DOUBLE);
        assert!(
            d[0].description.contains("per second"),
            "{}",
            d[0].description
        );
        assert_eq!(
            (
                d[0].floating_point_range[0].from_value,
                d[0].floating_point_range[0].to_value
            ),
            (1e-3, 1e3)
        );
        assert!(!d[0].read_only && d[1].read_only);

        let v = call(
            &me,
            &get,
            rcl::GetParametersRequest {
                names: vec!["max_rate_hz".into(), "use_sim_time".into()],
            },
            10,
        )
        .await
        .values;
        assert_eq!(V::from(v[0].clone()), V::Double(2.0), "the -p value");
        assert_eq!(V::from(v[1].clone()), V::Boolean(false));

        let names = call(
            &me,
            &list,
            rcl::ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            },
            10,
        )
        .await
        .result
        .names;
        for n in [
            "thresholds.speed_mps",
            "input.max_age_s",
            "touchdown_model",
            "topics.velocity",
            "use_sim_time",
        ] {
            assert!(names.iter().any(|x| x == n), "{n} not listed: {names:?}");
        }

        let param = |name: &str, value: V| -> raw::Parameter {
            ros2_client::Parameter {
                name: name.into(),
                value,
            }
            .into()
        };
        let r = call(
            &me,
            &set,
            rcl::SetParametersRequest {
                parameter: vec![
                    param("max_rate_hz", V::Double(5000.0)),
                    param("frame_id", V::String("map".into())),
                    param("thresholds.speed_mps", V::Double(0.5)),
                ],
            },
            10,
        )
        .await
        .results;
        assert!(
            !r[0].successful && r[0].reason.contains("range [0.001, 1000]"),
            "{:?}",
            r[0]
        );
        assert!(
            !r[1].successful && r[1].reason.contains("read-only"),
            "{:?}",
            r[1]
        );
        assert!(r[2].successful, "{:?}", r[2]);
        let v = call(
            &me,
            &get,
            rcl::GetParametersRequest {
                names: vec!["thresholds.speed_mps".into(), "max_rate_hz".into()],
            },
            10,
        )
        .await
        .values;
        assert_eq!(V::from(v[0].clone()), V::Double(0.5));
        assert_eq!(
            V::from(v[1].clone()),
            V::Double(2.0),
            "a refused set leaves the value"
        );

        // The event of the accepted set.
        let mut stream = std::pin::pin!(events.async_stream());
        let event = tokio::time::timeout(Duration::from_secs(10), async {
            loop {
                let (e, _) = futures::StreamExt::next(&mut stream)
                    .await
                    .unwrap()
                    .unwrap();
                if e.changed_parameters
                    .iter()
                    .any(|p| p.name == "thresholds.speed_mps")
                {
                    break e;
                }
            }
        })
        .await
        .expect("no parameter event");
        assert_eq!(event.node, base);
        assert_eq!(
            V::from(event.changed_parameters[0].value.clone()),
            V::Double(0.5)
        );

        // An attitude of norm 1.2 is refused at the default tolerance (0.01), answered at 0.3.
        let what_if = lunar_dust::ros::msgs::PredictRequest {
            touchdown_velocity: lunar_dust::ros::msgs::Vector3 {
                x: 0.0,
                y: 0.0,
                z: -1.8,
            },
            attitude: lunar_dust::ros::msgs::Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.2,
            },
            use_dem: false,
        };
        let refused = call(&me, &predict, what_if, 10).await;
        assert!(
            !refused.accepted && refused.message.contains("norm"),
            "{refused:?}"
        );
        let r = call(
            &me,
            &set,
            rcl::SetParametersRequest {
                parameter: vec![param("input.quaternion_norm_tolerance", V::Double(0.3))],
            },
            10,
        )
        .await
        .results;
        assert!(r[0].successful, "{:?}", r[0]);
        let answered = call(&me, &predict, what_if, 120).await;
        assert!(answered.accepted, "{answered:?}");
        answered.prediction
    });
    stop_node(&mut node);
    assert_eq!(outcome.max_height_m, direct.max_height_m);
    assert_eq!(
        outcome.peak_levitated_count as usize,
        direct.peak_levitated_count
    );
}

type TouchdownClient = ros2_client::action::ActionClient<
    lunar_dust::ros::msgs::PredictTouchdownGoal,
    lunar_dust::ros::msgs::PredictTouchdownResult,
    lunar_dust::ros::msgs::PredictTouchdownFeedback,
>;

/// A client of the action `name` with the enhanced mapping and ROS 2's default action QoS.
fn touchdown_client(node: &mut ros2_client::Node, name: &str) -> TouchdownClient {
    use ros2_client::qos::{Durability, History};
    let (ns, base) = lunar_dust::ros::config::split_topic(name).unwrap();
    let volatile = ros2_client::QosProfile::publisher_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    node.create_action_client(
        ros2_client::ServiceMapping::Enhanced,
        &ros2_client::Name::new(&ns, &base).unwrap(),
        &ros2_client::ActionTypeName::new("lunar_dust_msgs", "PredictTouchdown"),
        ros2_client::action::ActionClientQosPolicies {
            goal_service: volatile.clone(),
            result_service: volatile.clone(),
            cancel_service: volatile.clone(),
            feedback_subscription: volatile,
            status_subscription: ros2_client::QosProfile::publisher_default()
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 1 }),
        },
    )
    .unwrap()
}

/// A DEM goal for a level touchdown at `vz` m/s.
fn dem_goal(vz: f64) -> lunar_dust::ros::msgs::PredictTouchdownGoal {
    lunar_dust::ros::msgs::PredictRequest {
        touchdown_velocity: lunar_dust::ros::msgs::Vector3 {
            x: 0.0,
            y: 0.0,
            z: vz,
        },
        attitude: lunar_dust::ros::msgs::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
        use_dem: true,
    }
}

/// Sends a DEM goal, waits for its first feedback at least `after_s` into the run, cancels
/// it: the seconds from the cancel request to the result, the result's status and message,
/// and that feedback.
async fn cancel_after_feedback(
    client: &TouchdownClient,
    vz: f64,
    after_s: f64,
) -> (
    f64,
    ros2_client::action::GoalStatusEnum,
    String,
    lunar_dust::ros::msgs::PredictTouchdownFeedback,
) {
    let (id, response) = client.async_send_goal(dem_goal(vz)).await.unwrap();
    assert!(response.accepted);
    let first = {
        let mut feedback = std::pin::pin!(client.feedback_stream(id));
        loop {
            let f = futures::StreamExt::next(&mut feedback)
                .await
                .unwrap()
                .unwrap();
            if f.wall_time_s >= after_s {
                break f;
            }
        }
    };
    let t = Instant::now();
    let cancel = client
        .async_cancel_goal(id, ros2_client::builtin_interfaces::Time::ZERO)
        .await
        .unwrap();
    assert_eq!(
        cancel.goals_canceling.len(),
        1,
        "the running goal is cancelling"
    );
    let (status, result) = client.async_request_result(id).await.unwrap();
    (t.elapsed().as_secs_f64(), status, result.message, first)
}

/// The `~/predict_touchdown` action through ros2-client's own action client (enhanced
/// mapping): a DEM goal reports feedback in simulated time and ends with the predictor's own
/// answer; a goal cancelled after its first feedback ends CANCELED before its horizon and frees
/// the worker (the next goal runs to its end); a bad touchdown ends ABORTED saying why.
#[test]
fn the_predict_touchdown_action_reports_progress_and_can_be_cancelled() {
    use ros2_client::action::GoalStatusEnum;
    if !netns::enter("the_predict_touchdown_action_reports_progress_and_can_be_cancelled") {
        return;
    }
    let domain = netns::domain();
    let direct = direct_prediction(0.0, -1.8);
    let mut node = start_node(domain, &["-r", "__ns:=/lander_a"]);
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let (_ctx, mut me) = client_node(domain);
        tokio::spawn(me.spinner().unwrap().spin());
        let client = touchdown_client(&mut me, "/lander_a/lunar_dust_predictor/predict_touchdown");
        tokio::time::timeout(Duration::from_secs(180), async {
            client.goal_client().wait_for_service(&me).await;
            // Cancelled after its first feedback.
            let (latency_s, status, message, first) =
                cancel_after_feedback(&client, -1.8, 0.0).await;
            eprintln!("cancel to result: {latency_s:.3} s ({message})");
            assert_eq!(status, GoalStatusEnum::Canceled, "{message}");
            assert!(message.starts_with("cancelled at"), "{message}");
            assert!(
                first.simulated_time_s > 0.0 && first.simulated_time_s < first.horizon_s,
                "{first:?}"
            );

            // The worker is free: the next goal runs to its end, with feedback on the way.
            let (id, response) = client.async_send_goal(dem_goal(-1.8)).await.unwrap();
            assert!(response.accepted);
            let (feedback, result) = tokio::join!(
                async {
                    let mut seen = Vec::new();
                    let mut s = std::pin::pin!(client.feedback_stream(id));
                    while let Ok(Some(Ok(f))) = tokio::time::timeout(
                        Duration::from_secs(5),
                        futures::StreamExt::next(&mut s),
                    )
                    .await
                    {
                        seen.push(f);
                    }
                    seen
                },
                client.async_request_result(id)
            );
            let (status, result) = result.unwrap();
            assert_eq!(status, GoalStatusEnum::Succeeded, "{}", result.message);
            assert!(result.accepted);
            assert_eq!(result.prediction.max_height_m, direct.max_height_m);
            assert_eq!(
                result.prediction.peak_levitated_count as usize,
                direct.peak_levitated_count
            );
            assert!(!feedback.is_empty(), "no feedback");
            assert!(
                feedback
                    .windows(2)
                    .all(|w| w[1].simulated_time_s > w[0].simulated_time_s),
                "feedback out of order"
            );
            let last = feedback.last().unwrap();
            assert!(last.peak_levitated_count as usize <= direct.peak_levitated_count);

            // A touchdown going up is refused, saying why.
            let (id, _) = client.async_send_goal(dem_goal(1.0)).await.unwrap();
            let (status, result) = client.async_request_result(id).await.unwrap();
            assert_eq!(status, GoalStatusEnum::Aborted);
            assert!(
                result.message.contains("touchdown refused"),
                "{}",
                result.message
            );
        })
        .await
        .expect("the action session did not end in time");
    });
    stop_node(&mut node);
}

/// Measurement (run by hand: `cargo test --profile opt-test --test ros_interop -- --ignored
/// cancel_latency`; needs the paper's settled bed, built or cached): a DEM goal on the shipped
/// node configuration (the paper's bed) cancelled 20, 40, ... 100 s into its run (the dust
/// rising: the costly steps); prints the seconds from each cancel request to its CANCELED
/// result.
#[test]
#[ignore]
fn cancel_latency_on_the_paper_bed() {
    use ros2_client::action::GoalStatusEnum;
    if !netns::enter("cancel_latency_on_the_paper_bed") {
        return;
    }
    let domain = netns::domain();
    let mut node = start_node_with("config/node.yaml", domain, &[]);
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let (_ctx, mut me) = client_node(domain);
        tokio::spawn(me.spinner().unwrap().spin());
        let client = touchdown_client(&mut me, "/lunar_dust_predictor/predict_touchdown");
        client.goal_client().wait_for_service(&me).await;
        for i in 0..5 {
            let (latency_s, status, message, first) =
                cancel_after_feedback(&client, -2.0, 20.0 * (i + 1) as f64).await;
            assert_eq!(status, GoalStatusEnum::Canceled, "{message}");
            eprintln!(
                "run {i}: first feedback at {:.4} s simulated, {:.2} s wall; cancel to result {latency_s:.3} s ({message})",
                first.simulated_time_s, first.wall_time_s
            );
        }
    });
    stop_node(&mut node);
}

/// What `lunar-dust replay` writes on `/dust/prediction` for `bag` with the node
/// configuration `config` (decoded by Foxglove's MCAP reader), written under `dir`.
fn replay_predictions(bag: &Path, config: &str, dir: &Path) -> Vec<serde_json::Value> {
    let replayed = dir.join("replay.mcap");
    let status = Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .arg("replay")
        .arg(bag)
        .args(["--config", config, "--out"])
        .arg(&replayed)
        .status()
        .unwrap();
    assert!(status.success());
    interop::read_bag(&replayed, false)["topics"]["/dust/prediction"]["messages"]
        .as_array()
        .map(|a| a.iter().map(|m| m["value"].clone()).collect())
        .unwrap_or_default()
}

/// The plume answers `got` equal `expected`, field for field (at least the 7 of a sample
/// bag's powered approach).
fn assert_same_plume_answers(got: &[serde_json::Value], expected: &[serde_json::Value]) {
    assert!(got.len() >= 7, "{} plume answers", got.len());
    assert_eq!(got.len(), expected.len());
    for (i, (g, e)) in got.iter().zip(expected).enumerate() {
        if let Some(d) = common::first_difference(g, e, &format!("plume answer {i}"), &[]) {
            panic!("{d}");
        }
    }
}

/// The messages on `topic` of a bag, as Foxglove's reader decodes them.
fn replay_topic(bag: &Path, topic: &str) -> Vec<serde_json::Value> {
    interop::read_bag(bag, false)["topics"][topic]["messages"]
        .as_array()
        .map(|a| a.iter().map(|m| m["value"].clone()).collect())
        .unwrap_or_default()
}

/// Starts `tests/interop/play_bag.py` playing `bag` to `domain`, its clock going on `tail_s`
/// after the last message (so that a prediction due by then starts, as in the replay).
fn start_player(domain: u16, bag: &str, tail_s: f64) -> Child {
    Command::new("python3")
        .args([
            "tests/interop/play_bag.py",
            "--domain",
            &domain.to_string(),
            "--bag",
            bag,
        ])
        .args(["--tail-s", &tail_s.to_string()])
        .env("CYCLONEDDS_URI", interop::cyclone_uri())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::inherit())
        .spawn()
        .expect("play_bag.py")
}

/// The player's report once it is done.
fn player_report(player: Child) -> serde_json::Value {
    let out = player.wait_with_output().unwrap();
    assert!(out.status.success(), "play_bag.py failed");
    let line = out
        .stdout
        .split(|&b| b == b'\n')
        .rfind(|l| !l.is_empty())
        .unwrap();
    serde_json::from_slice(line).unwrap()
}

/// The node's predictions equal the replay's, field for field but wall time.
fn assert_same_predictions(got: &[serde_json::Value], expected: &[serde_json::Value]) {
    let stamps = |v: &[serde_json::Value]| -> Vec<String> {
        v.iter().map(|p| p["header"]["stamp"].to_string()).collect()
    };
    assert_eq!(
        got.len(),
        expected.len(),
        "node {:?}\nreplay {:?}",
        stamps(got),
        stamps(expected)
    );
    for (i, (g, e)) in got.iter().zip(expected).enumerate() {
        if let Some(d) =
            common::first_difference(g, e, &format!("prediction {i}"), &["wall_time_s"])
        {
            panic!("{d}");
        }
    }
}

/// `use_sim_time` end to end: a Cyclone DDS peer plays a sample bag to the node with the bag's
/// time on `/clock` at the bag's pace (as `ros2 bag play --clock` does), and the node publishes,
/// field for field apart from wall times, the predictions `lunar-dust replay` writes for that
/// bag. The node answers from an atlas spanning the descent, without DEM refinement, so what it
/// publishes follows from the clock alone.
#[test]
fn a_bag_played_with_its_clock_gets_the_replay_s_predictions() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("a_bag_played_with_its_clock_gets_the_replay_s_predictions") {
        return;
    }
    let bag = "bags/descent-vertical-2mps.mcap";
    let config = "tests/data/node_tiny_descent.yaml";
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("sim-play-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let expected = replay_predictions(Path::new(bag), config, &dir);
    assert!(
        expected.len() >= 5,
        "the replay predicts the descent: {}",
        expected.len()
    );
    let expected_plumes = replay_topic(&dir.join("replay.mcap"), "/dust/plume");

    let domain = netns::domain();
    let mut node = start_node_with(config, domain, &["-p", "use_sim_time:=true"]);
    let report = player_report(start_player(domain, bag, 2.0));
    stop_node(&mut node);
    assert_eq!(
        report["played"],
        399 + 133,
        "velocity, attitude, altitude and thrust"
    );
    assert_same_predictions(report["predictions"].as_array().unwrap(), &expected);
    // The plume path: the node's answers to the thrust are the replay's, field for field.
    let plumes = report["plumes"].as_array().unwrap();
    assert_same_plume_answers(plumes, &expected_plumes);
    assert!(
        !report["statuses"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["kind"] == "clock_missing"),
        "an input arrived before the clock"
    );
}

/// A parameter set while the node runs is recorded on `/parameter_events` and the replay of
/// the recording applies it when it happened: the node (simulated time, recording) is played a
/// sample bag and its rate limit lowered to 0.25 Hz a few seconds in through ros2-client's
/// parameter client; the replay of its recording publishes what the node published, and fewer
/// predictions than the bag gets without the change.
#[test]
fn a_parameter_set_mid_run_is_recorded_and_replayed() {
    use ros2_client::rcl_interfaces as rcl;
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("a_parameter_set_mid_run_is_recorded_and_replayed") {
        return;
    }
    let bag = "bags/descent-vertical-2mps.mcap";
    let config = "tests/data/node_tiny_descent.yaml";
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("param-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let unchanged = replay_predictions(Path::new(bag), config, &dir).len();
    let rec = dir.join("run.mcap");
    let domain = netns::domain();
    let mut node = start_node_recording(config, domain, Some(&rec), &["-p", "use_sim_time:=true"]);
    // At 0.25 Hz the touchdown is due up to 4 s after its message.
    let player = start_player(domain, bag, 5.0);
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let (_ctx, mut me) = client_node(domain);
        tokio::spawn(me.spinner().unwrap().spin());
        let set = enhanced_client::<rcl::SetParametersRequest, rcl::SetParametersResponse>(
            &mut me,
            "/lunar_dust_predictor/set_parameters",
            "rcl_interfaces",
            "SetParameters",
        );
        tokio::time::sleep(Duration::from_secs(3)).await;
        let p: ros2_client::parameters::raw::Parameter = ros2_client::Parameter {
            name: "max_rate_hz".into(),
            value: ros2_client::ParameterValue::Double(0.25),
        }
        .into();
        let r = call(
            &me,
            &set,
            rcl::SetParametersRequest { parameter: vec![p] },
            10,
        )
        .await;
        assert!(r.results[0].successful, "{:?}", r.results[0]);
    });
    let report = player_report(player);
    stop_node(&mut node);
    let got = report["predictions"].as_array().unwrap();
    assert!(
        got.len() < unchanged,
        "{} predictions, {unchanged} without the change",
        got.len()
    );
    // The recording holds the change, as Foxglove's reader decodes it.
    let recorded = interop::read_bag(&rec, false);
    let events = recorded["topics"]["/parameter_events"]["messages"]
        .as_array()
        .unwrap();
    assert!(
        events.iter().any(
            |e| e["value"]["changed_parameters"][0]["name"] == "max_rate_hz"
                && e["value"]["changed_parameters"][0]["value"]["double_value"] == 0.25
        ),
        "{events:?}"
    );
    let replayed = replay_predictions(&rec, config, &dir);
    assert_same_predictions(got, &replayed);
    // The plume path is recorded too (the thrust in, the answers out), and the replay of the
    // recording answers as the node did.
    assert_eq!(
        recorded["topics"]["/lander/thrust"]["messages"]
            .as_array()
            .unwrap()
            .len(),
        133
    );
    let node_plumes = replay_topic(&rec, "/dust/plume");
    let replayed_plumes = replay_topic(&dir.join("replay.mcap"), "/dust/plume");
    assert_same_plume_answers(&node_plumes, &replayed_plumes);
}

/// Bad thrusts through DDS: a sample bag whose thrust goes NaN, negative and above the lander's
/// maximum at three instants is played to the node (simulated time). Each is refused on
/// `/dust/status`, naming the thrust, and the node goes on answering: its plume answers and
/// refusals are, field for field, those `lunar-dust replay` writes for that bag.
#[test]
fn bad_thrusts_are_refused_and_the_node_keeps_answering() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("bad_thrusts_are_refused_and_the_node_keeps_answering") {
        return;
    }
    let config = "tests/data/node_tiny_descent.yaml";
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bad-thrust-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("bad-thrust.mcap");
    common::with_bad_thrusts(
        Path::new("bags/descent-vertical-2mps.mcap"),
        &bag,
        &[(25, f64::NAN), (45, -100.0), (65, 9000.0)],
    );
    replay_predictions(&bag, config, &dir);
    let replayed = dir.join("replay.mcap");
    let expected_plumes = replay_topic(&replayed, "/dust/plume");
    let expected_statuses = replay_topic(&replayed, "/dust/status");
    let kinds: Vec<&str> = expected_statuses
        .iter()
        .filter_map(|s| s["kind"].as_str())
        .collect();
    assert_eq!(
        kinds,
        ["not_finite", "thrust_negative", "thrust_above_limit"]
    );

    let domain = netns::domain();
    let mut node = start_node_with(config, domain, &["-p", "use_sim_time:=true"]);
    let report = player_report(start_player(domain, bag.to_str().unwrap(), 2.0));
    stop_node(&mut node);
    let statuses = report["statuses"].as_array().unwrap();
    assert_eq!(statuses.len(), expected_statuses.len(), "{statuses:?}");
    for (i, (g, e)) in statuses.iter().zip(&expected_statuses).enumerate() {
        assert!(
            g["message"].as_str().unwrap().contains("thrust"),
            "{}",
            g["message"]
        );
        if let Some(d) = common::first_difference(g, e, &format!("status {i}"), &[]) {
            panic!("{d}");
        }
    }
    let plumes = report["plumes"].as_array().unwrap();
    assert_same_plume_answers(plumes, &expected_plumes);
}

/// The blown-bed path end to end: a Cyclone DDS peer plays a sample bag with its clock to the
/// node (`plume_with_bed`, no atlas: every due input goes to the DEM when it is free). Each
/// crater the node publishes on `/dust/crater` is, field for field but wall time, what the
/// library predicts for the thrust instants it names (read by `bag::thrust` from the node's
/// recording, which holds each input at the node's clock reading), and the touchdown the node
/// publishes beside it (same header) on `/dust/prediction` is that bed's.
#[test]
fn the_node_publishes_the_blown_bed_s_crater_beside_its_touchdown() {
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
    }
    if !netns::enter("the_node_publishes_the_blown_bed_s_crater_beside_its_touchdown") {
        return;
    }
    let bag = "bags/descent-vertical-2mps.mcap";
    let config = "tests/data/node_tiny_bed.yaml";
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("blown-node-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The node's recording holds each input at the clock reading the node took it at (an
    // instant's /clock and its inputs travel on separate topics, so under load an input may
    // beat its clock): the descent the node had is read from it.
    let rec = dir.join("run.mcap");
    let domain = netns::domain();
    let mut node = start_node_recording(config, domain, Some(&rec), &["-p", "use_sim_time:=true"]);
    // The clock goes on long enough after the bag for the last run to end.
    let report = player_report(start_player(domain, bag, 20.0));
    stop_node(&mut node);
    let craters = report["craters"].as_array().unwrap();
    let predictions = report["predictions"].as_array().unwrap();
    assert!(
        !craters.is_empty(),
        "no crater; statuses {:?}",
        report["statuses"]
    );
    for (k, c) in craters.iter().enumerate() {
        let beside = predictions
            .iter()
            .find(|p| p["header"] == c["header"])
            .unwrap_or_else(|| panic!("no touchdown beside crater {k}"));
        let n = c["descent_instants"].as_u64().unwrap();
        assert!(
            beside["message"].as_str().unwrap().contains(&format!(
                "on the bed blown by {n} of the descent's thrust instants"
            )),
            "{}",
            beside["message"]
        );
        if k == 0 || k + 1 == craters.len() {
            let (expected, touchdown) = common::library_crater(&rec, Path::new(config), c);
            if let Some(d) =
                common::first_difference(c, &expected, &format!("crater {k}"), &["wall_time_s"])
            {
                panic!("{d}");
            }
            if let Some(d) =
                common::first_difference(&touchdown, beside, &format!("touchdown {k}"), &[])
            {
                panic!("{d}");
            }
        }
    }
}
