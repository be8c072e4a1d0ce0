//! ROS 2 MCAP bags: the sample bags and every bag we write decode with a third-party reader
//! (Python `mcap` + `mcap-ros2-support`, by the bag's own schema text); bags from third-party
//! writers (`mcap-ros2-support`, `rosbags`) replay, under remapped names; replays are
//! deterministic and give the predictor's own answer; bad bags get clear errors.

mod common;
mod interop;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use lunar_dust::bag::cdr;
use lunar_dust::bag::read::Bag;
use lunar_dust::bag::replay::ReplayPlan;
use lunar_dust::bag::synth;
use lunar_dust::bag::write::{BagWriter, OfferedQos, ROS_DISTRO};
use lunar_dust::config::LandingConfig;
use lunar_dust::predict::{Overrides, Predictor, Touchdown};
use lunar_dust::ros::config::{NodeConfig, Topics};
use lunar_dust::ros::definitions as defs;
use lunar_dust::ros::msgs::{
    DustPrediction, Header, PredictorStatus, Quaternion, QuaternionStamped, Time, Twist,
    TwistStamped, Vector3,
};
use serde_json::Value;

const REPLAY_CFG: &str = "tests/data/node_tiny_replay.yaml";
const PROFILES: [&str; 3] = ["vertical-2mps", "vertical-3mps", "oblique-15deg"];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lunar-dust-bag-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("lunar-dust")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The payloads of one topic, in order.
fn payloads(bag: &Bag, topic: &str) -> Vec<Vec<u8>> {
    bag.payloads(topic)
        .into_iter()
        .map(<[u8]>::to_vec)
        .collect()
}

/// The predictions on `topic`, their wall times zeroed (the one field that depends on the
/// machine's speed), re-encoded.
fn predictions_but_wall_times(bag: &Bag, topic: &str) -> Vec<Vec<u8>> {
    bag.payloads(topic)
        .into_iter()
        .map(|p| {
            let mut m: DustPrediction = cdr::decode(p).unwrap();
            m.wall_time_s = 0.0;
            cdr::encode(&m).unwrap()
        })
        .collect()
}

fn header(t_s: f64) -> Header {
    Header {
        stamp: Time::from_secs_f64(t_s),
        frame_id: "surface".into(),
    }
}

fn velocity(t_s: f64, vz: f64) -> TwistStamped {
    TwistStamped {
        header: header(t_s),
        twist: Twist {
            linear: Vector3 {
                x: 0.0,
                y: 0.0,
                z: vz,
            },
            angular: Vector3::default(),
        },
    }
}

fn attitude(t_s: f64) -> QuaternionStamped {
    QuaternionStamped {
        header: header(t_s),
        quaternion: Quaternion::default(),
    }
}

const T0: f64 = 1.8e9;

/// A bag of `n` samples at 20 Hz of a constant 2 m/s descent, written with one chunk per
/// `per_chunk` samples; `velocity_type` lets a test record the velocity as another type.
fn descent_bag(path: &Path, n: usize, per_chunk: usize, velocity_type: &str) {
    let mut w = BagWriter::create(path).unwrap();
    let t = Topics::default();
    let v = w
        .add_topic(&t.velocity, velocity_type, OfferedQos::DEFAULT)
        .unwrap();
    let a = w
        .add_topic(&t.attitude, defs::QUATERNION_STAMPED, OfferedQos::DEFAULT)
        .unwrap();
    for k in 0..n {
        let ts = T0 + k as f64 * 0.05;
        let ns = lunar_dust::bag::ns_from_s(ts);
        w.write_msg(a, ns, &attitude(ts)).unwrap();
        w.write_msg(v, ns, &velocity(ts, -2.0)).unwrap();
        if (k + 1) % per_chunk == 0 {
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
}

fn tiny_predictor() -> Predictor {
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    Predictor::new(
        LandingConfig::load(&cfg.predictor_config).unwrap(),
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn sample_bags_are_what_synth_descent_writes_and_third_party_readers_decode_them() {
    interop::ensure_python_mcap();
    // The type hashes rosbag2 would write, computed by rosbags.
    let hashes = interop::type_hashes(&[
        defs::TWIST_STAMPED,
        defs::QUATERNION_STAMPED,
        defs::RANGE,
        defs::WRENCH_STAMPED,
        defs::DUST_PREDICTION,
        defs::HEIGHT_HISTOGRAM,
        defs::PREDICTOR_STATUS,
        defs::PLUME_PREDICTION,
        defs::DIAGNOSTIC_ARRAY,
        defs::MARKER_ARRAY,
        defs::TF_MESSAGE,
    ]);
    for ty in [
        defs::WRENCH_STAMPED,
        defs::DUST_PREDICTION,
        defs::HEIGHT_HISTOGRAM,
        defs::PREDICTOR_STATUS,
        defs::PLUME_PREDICTION,
        defs::DIAGNOSTIC_ARRAY,
        defs::MARKER_ARRAY,
        defs::TF_MESSAGE,
    ] {
        assert_eq!(
            defs::rihs01(ty).unwrap(),
            hashes[ty].as_str().unwrap(),
            "{ty}"
        );
    }
    for name in PROFILES {
        let committed = PathBuf::from(format!("bags/descent-{name}.mcap"));
        let bytes = std::fs::read(&committed).unwrap();
        assert!(bytes.len() < 1 << 20, "{name}: {} bytes", bytes.len());
        // The documented command regenerates the committed file byte for byte.
        let regenerated = tmp(&format!("{name}.mcap"));
        let o = cli(&[
            "synth-descent",
            "--profile",
            name,
            "--out",
            regenerated.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            std::fs::read(&regenerated).unwrap() == bytes,
            "bags/descent-{name}.mcap differs from `lunar-dust synth-descent --profile {name}`"
        );

        let py = interop::read_bag(&committed, false);
        assert_eq!(py["profile"], "ros2");
        assert_eq!(py["summary"], true);
        assert_eq!(py["chunk_compression"], serde_json::json!(["zstd"]));
        assert_eq!(
            py["metadata"],
            serde_json::json!([{"name": "rosbag2", "metadata": {"ROS_DISTRO": ROS_DISTRO}}])
        );
        assert_eq!(py["errors"], serde_json::json!([]));
        for (topic, ty) in [
            ("/lander/velocity", defs::TWIST_STAMPED),
            ("/lander/attitude", defs::QUATERNION_STAMPED),
            ("/lander/altitude", defs::RANGE),
            ("/lander/thrust", defs::WRENCH_STAMPED),
        ] {
            let ch = &py["channels"][topic];
            assert_eq!(ch["schema"], ty);
            assert_eq!(ch["schema_encoding"], "ros2msg");
            assert_eq!(ch["message_encoding"], "cdr");
            let qos = ch["metadata"]["offered_qos_profiles"].as_str().unwrap();
            assert!(qos.contains("reliability: reliable"), "{qos}");
            if ROS_DISTRO != "humble" {
                assert_eq!(ch["metadata"]["topic_type_hash"], hashes[ty], "{topic}");
            }
        }
        // Every value Python decodes equals the Rust decoding of the same payload.
        let bag = Bag::open(&committed).unwrap();
        let ours: Vec<TwistStamped> = payloads(&bag, "/lander/velocity")
            .iter()
            .map(|d| cdr::decode(d).unwrap())
            .collect();
        let theirs = py["topics"]["/lander/velocity"]["messages"]
            .as_array()
            .unwrap();
        assert_eq!(ours.len(), theirs.len());
        for (o, t) in ours.iter().zip(theirs) {
            let l = &t["value"]["twist"]["linear"];
            assert_eq!(l["z"].as_f64().unwrap(), o.twist.linear.z);
            assert_eq!(l["x"].as_f64().unwrap(), o.twist.linear.x);
            assert_eq!(
                t["value"]["header"]["stamp"]["nanosec"].as_u64().unwrap(),
                o.header.stamp.nanosec as u64
            );
        }
        // The descent ends at its touchdown velocity (noise 0.01 m/s per axis).
        let p = synth::named(name).unwrap();
        let last = ours.last().unwrap().twist.linear;
        let th = p.angle_deg.to_radians();
        assert!(
            (last.z + p.touchdown_speed_mps * th.cos()).abs() < 0.05,
            "{name}: {last:?}"
        );
        assert!(
            (last.x - p.touchdown_speed_mps * th.sin()).abs() < 0.05,
            "{name}: {last:?}"
        );
        // It starts in the powered approach at twice the approach rate.
        assert!((ours[0].twist.linear.z + 2.0 * p.approach_speed_mps).abs() < 0.05);
    }
}

#[test]
fn a_replay_is_deterministic_decodes_in_python_and_is_the_predictor_s_answer() {
    interop::ensure_python_mcap();
    let input = "bags/descent-vertical-2mps.mcap";
    let (a, b) = (tmp("replay-a.mcap"), tmp("replay-b.mcap"));
    let plots = tmp("replay-plots");
    let o = cli(&[
        "replay",
        input,
        "--out",
        a.to_str().unwrap(),
        "--config",
        REPLAY_CFG,
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("bag s per wall s"), "{table}");
    for png in ["replay_height.png", "replay_levitated.png"] {
        let img = std::fs::read(plots.join(png)).unwrap();
        assert_eq!(&img[..4], b"\x89PNG", "{png}");
    }
    // The second replay through the library: same bytes on the prediction topics.
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    let predictor = tiny_predictor();
    let plan = ReplayPlan::open(Path::new(input), &cfg, &[]).unwrap();
    let report = plan.run(&b, &predictor, &mut |_| {}).unwrap();
    let (ra, rb) = (Bag::open(&a).unwrap(), Bag::open(&b).unwrap());
    let pa = payloads(&ra, "/dust/prediction");
    assert!(pa.len() >= 3, "{} predictions", pa.len());
    assert_eq!(
        predictions_but_wall_times(&ra, "/dust/prediction"),
        predictions_but_wall_times(&rb, "/dust/prediction"),
        "two replays published different predictions"
    );
    assert_eq!(
        payloads(&ra, "/dust/height_histogram"),
        payloads(&rb, "/dust/height_histogram")
    );
    // Each run announced on the status topic, alike in both; the prediction topic carries
    // answers only.
    let sa = payloads(&ra, "/dust/status");
    assert_eq!(sa, payloads(&rb, "/dust/status"));
    let runs = sa
        .iter()
        .map(|p| cdr::decode::<PredictorStatus>(p).unwrap())
        .filter(|s| s.status == PredictorStatus::PREDICTING)
        .count();
    assert_eq!(runs, pa.len());
    assert_eq!(report.statuses.len(), sa.len());
    // The inputs are copied as recorded.
    let input_bag = Bag::open(Path::new(input)).unwrap();
    for t in ["/lander/velocity", "/lander/attitude", "/lander/altitude"] {
        assert_eq!(payloads(&ra, t), payloads(&input_bag, t), "{t}");
    }
    // Python decodes what we published, with our values.
    let py = interop::read_bag(&a, false);
    let preds = py["topics"]["/dust/prediction"]["messages"]
        .as_array()
        .unwrap();
    assert_eq!(preds.len(), pa.len());
    for (raw, p) in pa.iter().zip(preds) {
        let ours: DustPrediction = cdr::decode(raw).unwrap();
        let v = &p["value"];
        assert_eq!(v["max_height_m"].as_f64().unwrap(), ours.max_height_m);
        assert_eq!(
            v["peak_levitated_count"].as_u64().unwrap(),
            ours.peak_levitated_count as u64
        );
        assert_eq!(
            v["levitated_count"].as_array().unwrap().len(),
            ours.levitated_count.len()
        );
        assert_eq!(
            v["touchdown_velocity"]["z"].as_f64().unwrap(),
            ours.touchdown_velocity.z
        );
    }
    // The last prediction is the predictor's answer for its touchdown, bit for bit.
    let last: DustPrediction = cdr::decode(pa.last().unwrap()).unwrap();
    assert_eq!(last.status, DustPrediction::STATUS_OK);
    assert!((last.touchdown_velocity.z + 2.0).abs() < 0.05, "{last:?}");
    let q = last.attitude;
    let direct = predictor
        .predict(
            &Touchdown {
                velocity_mps: [
                    last.touchdown_velocity.x,
                    last.touchdown_velocity.y,
                    last.touchdown_velocity.z,
                ]
                .into(),
                attitude_wxyz: [q.w, q.x, q.y, q.z],
            },
            &Overrides::default(),
            &mut |_| {},
        )
        .unwrap();
    assert_eq!(last.max_height_m, direct.max_height_m);
    assert_eq!(
        last.peak_levitated_count as usize,
        direct.peak_levitated_count
    );
    assert_eq!(last.time_s, direct.time_s);
    assert_eq!(last.scale_height_m, direct.scale_height_m);
    // The report's rows are the published messages.
    assert_eq!(report.rows.len(), pa.len());
    assert!(report.speed() > 0.0);
}

#[test]
fn bags_from_third_party_writers_replay_under_remapped_names() {
    interop::ensure_python_mcap();
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    let file = tmp("mcap-ros2.mcap");
    interop::write_bag("mcap-ros2", &file);
    let dir = tmp("rosbags-bag");
    let _ = std::fs::remove_dir_all(&dir);
    interop::write_bag("rosbags", &dir);

    // Under their own names the inputs are missing: the error says which, and what is there.
    let e = ReplayPlan::open(&file, &cfg, &[])
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("no /lander/velocity (geometry_msgs/msg/TwistStamped)")
            && e.contains("/nav/velocity (geometry_msgs/msg/TwistStamped, 40 messages)")
            && e.contains("--remap"),
        "{e}"
    );
    let predictor = tiny_predictor();
    let direct = predictor
        .predict(&common::vertical_2mps(), &Overrides::default(), &mut |_| {})
        .unwrap();
    let remap = vec![
        ("/nav/velocity".to_string(), "/lander/velocity".to_string()),
        ("/nav/attitude".to_string(), "/lander/attitude".to_string()),
    ];
    for input in [&file, &dir] {
        let plan = ReplayPlan::open(input, &cfg, &remap).unwrap();
        let out = tmp("third-party-replay.mcap");
        let r = plan.run(&out, &predictor, &mut |_| {}).unwrap();
        assert_eq!(r.skipped_topics, vec![("/nav/status".to_string(), 40)]);
        assert!(
            r.inputs
                .iter()
                .all(|i| i.messages == 40 && i.undecodable == 0)
        );
        assert_eq!(r.rejected_inputs, 0, "{}", r.table());
        let ok: Vec<_> = r.predictions().collect();
        assert_eq!(
            ok.len(),
            1,
            "a constant descent predicts once: {}",
            r.table()
        );
        let m = &ok[0].message;
        assert_eq!(m.touchdown_velocity.z, -2.0);
        assert_eq!(
            m.header.stamp,
            Time {
                sec: 1_800_000_000,
                nanosec: 0
            }
        );
        assert_eq!(m.max_height_m, direct.max_height_m);
        assert_eq!(m.peak_levitated_count as usize, direct.peak_levitated_count);
        // The replay's output carries the inputs under the node's names.
        let b = Bag::open(&out).unwrap();
        assert_eq!(payloads(&b, "/lander/velocity").len(), 40);
    }
}

#[test]
fn bad_bags_get_clear_errors_and_never_a_panic() {
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    let open = |p: &Path| ReplayPlan::open(p, &cfg, &[]).err().map(|e| e.to_string());

    // Not an MCAP, empty, missing.
    let text = tmp("notes.mcap");
    std::fs::write(&text, "velocity: -2.0\n").unwrap();
    let e = open(&text).unwrap();
    assert!(
        e.contains("not an MCAP file") && e.contains("notes.mcap"),
        "{e}"
    );
    let empty = tmp("empty.mcap");
    std::fs::write(&empty, "").unwrap();
    assert!(open(&empty).unwrap().contains("empty"));
    assert!(open(&tmp("absent.mcap")).unwrap().contains("absent.mcap"));

    // A topic of another type: named, with both types.
    let wrong = tmp("wrong-type.mcap");
    descent_bag(&wrong, 20, 20, "geometry_msgs/msg/Twist");
    let e = open(&wrong).unwrap();
    assert!(
        e.contains("topic /lander/velocity")
            && e.contains("geometry_msgs/msg/Twist")
            && e.contains("expected geometry_msgs/msg/TwistStamped"),
        "{e}"
    );

    // Missing attitude.
    let only_v = tmp("only-velocity.mcap");
    {
        let mut w = BagWriter::create(&only_v).unwrap();
        let v = w
            .add_topic("/lander/velocity", defs::TWIST_STAMPED, OfferedQos::DEFAULT)
            .unwrap();
        w.write_msg(v, 1, &velocity(T0, -2.0)).unwrap();
        w.finish().unwrap();
    }
    let e = open(&only_v).unwrap();
    assert!(
        e.contains("no /lander/attitude (geometry_msgs/msg/QuaternionStamped)")
            && e.contains("it has: /lander/velocity"),
        "{e}"
    );
    // The free-fall model needs the altitude too.
    let ff = NodeConfig {
        touchdown_model: lunar_dust::ros::config::TouchdownModel::FreeFall,
        ..cfg.clone()
    };
    let good = tmp("good.mcap");
    descent_bag(&good, 20, 20, defs::TWIST_STAMPED);
    let e = ReplayPlan::open(&good, &ff, &[]).err().unwrap().to_string();
    assert!(
        e.contains("no /lander/altitude (sensor_msgs/msg/Range)"),
        "{e}"
    );

    // Through the CLI: one line naming the file, exit 1, no panic, no backtrace.
    for (args, want) in [
        (vec!["replay", text.to_str().unwrap()], "not an MCAP file"),
        (
            vec!["replay", wrong.to_str().unwrap()],
            "expected geometry_msgs/msg/TwistStamped",
        ),
        (
            vec!["replay", good.to_str().unwrap(), "--remap", "/a"],
            "expected /old=/new",
        ),
        (
            vec![
                "replay",
                good.to_str().unwrap(),
                "--out",
                good.to_str().unwrap(),
            ],
            "is the input bag",
        ),
    ] {
        let mut a = args.clone();
        if !a.contains(&"--out") {
            a.extend(["--out", "/tmp/lunar-dust-never-written.mcap"]);
        }
        a.extend(["--config", REPLAY_CFG]);
        let o = cli(&a);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("backtrace"),
            "{err}"
        );
    }
}

#[test]
fn a_truncated_bag_replays_what_is_readable_and_says_where_it_stopped() {
    let full = tmp("full.mcap");
    descent_bag(&full, 240, 40, defs::TWIST_STAMPED); // 6 chunks of 40 samples
    let bytes = std::fs::read(&full).unwrap();
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let bag = Bag::open(&cut).unwrap();
    let damage = bag.damage.clone().expect("damage reported");
    assert!(
        damage.contains("reading stopped after") && damage.contains("truncated"),
        "{damage}"
    );
    // Whole chunks survive: a prefix of the messages, in multiples of a chunk.
    let n = bag.messages.len();
    assert!(n > 0 && n < 480 && n % 80 == 0, "{n} messages");
    let all = Bag::open(&full).unwrap();
    assert!(all.damage.is_none());
    assert_eq!(bag.messages[..], all.messages[..n]);

    let o = cli(&[
        "replay",
        cut.to_str().unwrap(),
        "--out",
        tmp("cut-replay.mcap").to_str().unwrap(),
        "--config",
        REPLAY_CFG,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("DAMAGED BAG: reading stopped after"),
        "{table}"
    );
    assert!(table.contains("1 predictions"), "{table}");
    assert!(stderr(&o).contains("warning:"));
}

#[test]
fn undecodable_messages_are_skipped_counted_and_reported() {
    let path = tmp("garbled.mcap");
    {
        let mut w = BagWriter::create(&path).unwrap();
        let t = Topics::default();
        let v = w
            .add_topic(&t.velocity, defs::TWIST_STAMPED, OfferedQos::DEFAULT)
            .unwrap();
        let a = w
            .add_topic(&t.attitude, defs::QUATERNION_STAMPED, OfferedQos::DEFAULT)
            .unwrap();
        for k in 0..40 {
            let ts = T0 + k as f64 * 0.05;
            let ns = lunar_dust::bag::ns_from_s(ts);
            w.write_msg(a, ns, &attitude(ts)).unwrap();
            if k % 8 == 3 {
                w.write(v, ns, ns, &[0, 1, 0, 0, 7, 7]).unwrap(); // cut short
            } else {
                w.write_msg(v, ns, &velocity(ts, -2.0)).unwrap();
            }
        }
        w.finish().unwrap();
    }
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    let plan = ReplayPlan::open(&path, &cfg, &[]).unwrap();
    let r = plan
        .run(&tmp("garbled-replay.mcap"), &tiny_predictor(), &mut |_| {})
        .unwrap();
    let v = r
        .inputs
        .iter()
        .find(|i| i.name == "/lander/velocity")
        .unwrap();
    assert_eq!((v.messages, v.undecodable), (40, 5));
    assert!(v.first_error.as_ref().unwrap().contains("log time"));
    assert!(
        r.table().contains("5 undecodable, skipped"),
        "{}",
        r.table()
    );
    assert_eq!(r.predictions().count(), 1);
}

#[test]
fn predict_record_writes_the_node_s_topics_and_python_reads_them() {
    interop::ensure_python_mcap();
    let rec = tmp("predict.mcap");
    let json_out = cli(&[
        "predict",
        "--config",
        "tests/data/node_tiny.yaml",
        "--speed-mps",
        "2.0",
        "--json",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(json_out.status.success(), "{}", stderr(&json_out));
    let p: Value = serde_json::from_slice(&json_out.stdout).unwrap();
    let py = interop::read_bag(&rec, false);
    assert_eq!(py["profile"], "ros2");
    let pred = &py["topics"]["/dust/prediction"]["messages"][0]["value"];
    assert_eq!(pred["status"], 0);
    assert_eq!(pred["max_height_m"], p["max_height_m"]);
    assert_eq!(pred["peak_levitated_count"], p["peak_levitated_count"]);
    assert_eq!(pred["scale_height_m"], p["scale_height_m"]);
    assert_eq!(pred["levitated_count"], p["levitated_count"]);
    let vel = &py["topics"]["/lander/velocity"]["messages"][0]["value"];
    assert_eq!(vel["twist"]["linear"]["z"].as_f64().unwrap(), -2.0);
    let hist = &py["topics"]["/dust/height_histogram"]["messages"][0]["value"];
    let peak = p["snapshots"].as_array().unwrap().last().unwrap();
    assert_eq!(hist["counts"], peak["count"]);
    // A replay of that recording predicts the same touchdown identically.
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    let r = ReplayPlan::open(&rec, &cfg, &[])
        .unwrap()
        .run(&tmp("predict-replay.mcap"), &tiny_predictor(), &mut |_| {})
        .unwrap();
    let ok: Vec<_> = r.predictions().collect();
    assert_eq!(ok.len(), 1);
    let mut replayed = ok[0].message.clone();
    replayed.wall_time_s = 0.0;
    assert_eq!(
        cdr::encode(&replayed).unwrap(),
        predictions_but_wall_times(&Bag::open(&rec).unwrap(), "/dust/prediction")[0]
    );
}

#[test]
fn predict_record_to_a_directory_writes_a_rosbag2_bag_that_rosbags_reads() {
    interop::ensure_python_mcap();
    let dir = tmp("predict-bag");
    let _ = std::fs::remove_dir_all(&dir);
    let record = |path: &Path| {
        cli(&[
            "predict",
            "--config",
            "tests/data/node_tiny.yaml",
            "--speed-mps",
            "2.0",
            "--json",
            "--record",
            path.to_str().unwrap(),
        ])
    };
    let o = record(&dir);
    assert!(o.status.success(), "{}", stderr(&o));
    // rosbag2's layout: DIR/DIR_0.mcap and DIR/metadata.yaml with rosbag2's fields.
    let file = dir.join("predict-bag_0.mcap");
    assert!(file.is_file());
    let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    for key in [
        "rosbag2_bagfile_information:",
        "storage_identifier: mcap",
        "topics_with_message_count:",
        "serialization_format: cdr",
        "offered_qos_profiles:",
        "compression_format:",
        "compression_mode:",
        "relative_file_paths:",
        "files:",
    ] {
        assert!(yaml.contains(key), "no {key} in\n{yaml}");
    }
    if ROS_DISTRO != "humble" {
        for key in [
            "version: 9",
            "type_description_hash:",
            "custom_data:",
            "ros_distro: jazzy",
        ] {
            assert!(yaml.contains(key), "no {key} in\n{yaml}");
        }
    }
    // rosbags' rosbag2 reader takes it, and says what we wrote.
    let ours = Bag::open(&dir).unwrap();
    assert_eq!(ours.path, file);
    let meta = interop::read_bag_dir(&dir);
    assert!(meta.get("error").is_none(), "{meta}");
    // Attitude, velocity, run started, prediction, histogram, markers, frames.
    assert_eq!(meta["message_count"].as_u64().unwrap(), 7);
    assert_eq!(ours.messages.len(), 7);
    let first = ours.messages.first().unwrap().log_time_ns;
    let last = ours.messages.last().unwrap().log_time_ns;
    assert!(last > first);
    assert_eq!(meta["start_time"].as_u64().unwrap(), first);
    assert_eq!(meta["duration"].as_u64().unwrap(), last - first + 1);
    let conns: Vec<(String, String, u64)> = meta["connections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["topic"].as_str().unwrap().to_string(),
                c["msgtype"].as_str().unwrap().to_string(),
                c["msgcount"].as_u64().unwrap(),
            )
        })
        .collect();
    let ours_listed: Vec<(String, String, u64)> = ours
        .topics
        .iter()
        .map(|t| (t.name.clone(), t.ty.clone(), t.count as u64))
        .collect();
    let mut sorted = conns.clone();
    sorted.sort();
    let mut ours_sorted = ours_listed;
    ours_sorted.sort();
    assert_eq!(sorted, ours_sorted);
    assert!(conns.contains(&(
        "/dust/status".to_string(),
        defs::PREDICTOR_STATUS.to_string(),
        1
    )));
    for t in ["/lander/velocity", "/dust/prediction", "/dust/status"] {
        assert_eq!(meta["read"][t], 1, "{t}");
    }
    // Written once: a second recording into the same directory is refused, before the run.
    let again = record(&dir);
    assert_eq!(again.status.code(), Some(1));
    assert!(
        stderr(&again).contains("already exists"),
        "{}",
        stderr(&again)
    );
    // The directory replays as the file would.
    let cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    let out = tmp("predict-bag-replay");
    let _ = std::fs::remove_dir_all(&out);
    let r = ReplayPlan::open(&dir, &cfg, &[])
        .unwrap()
        .run(&out, &tiny_predictor(), &mut |_| {})
        .unwrap();
    assert_eq!(r.predictions().count(), 1);
    assert!(out.join("metadata.yaml").is_file());
    let mut replayed = r.rows[0].message.clone();
    replayed.wall_time_s = 0.0;
    assert_eq!(
        cdr::encode(&replayed).unwrap(),
        predictions_but_wall_times(&ours, "/dust/prediction")[0]
    );
    let replayed = Bag::open(&out).unwrap();
    assert_eq!(
        payloads(&replayed, "/dust/status"),
        payloads(&ours, "/dust/status")
    );
    // The markers and the frames too: what `predict --record` drew, the replay draws.
    for t in ["/dust/markers", "/tf_static"] {
        assert_eq!(payloads(&ours, t).len(), 1, "{t}");
        assert_eq!(payloads(&replayed, t), payloads(&ours, t), "{t}");
    }
}

#[test]
fn a_replay_over_an_atlas_answers_from_it_and_refines_where_the_node_had_time() {
    let atlas_file = Path::new("tests/data/atlas_tiny.atlas");
    let mut cfg = NodeConfig::load(Path::new(REPLAY_CFG)).unwrap();
    cfg.atlas = Some(atlas_file.to_path_buf());
    cfg.refine_with_dem = false;
    let predictor = tiny_predictor();
    let atlas = lunar_dust::atlas::Atlas::load(atlas_file).unwrap();
    // The 3 m/s descent eases from 2 m/s to 1 m/s, then falls to 3 m/s: in and out of the tiny
    // atlas's speeds (1.5 to 2.5 m/s).
    let input = Path::new("bags/descent-vertical-3mps.mcap");
    let run = |cfg: &NodeConfig, dem_s: Option<f64>, out: &str| {
        let mut plan = ReplayPlan::open(input, cfg, &[]).unwrap();
        plan.options.dem_duration_s = dem_s;
        plan.run(&tmp(out), &predictor, &mut |_| {}).unwrap()
    };
    let r = run(&cfg, None, "atlas-replay.mcap");
    let ok: Vec<_> = r.predictions().collect();
    let from_atlas: Vec<_> = ok
        .iter()
        .filter(|row| row.message.source == DustPrediction::SOURCE_ATLAS)
        .collect();
    let from_dem: Vec<_> = ok
        .iter()
        .filter(|row| row.message.source == DustPrediction::SOURCE_DEM)
        .collect();
    assert!(!from_atlas.is_empty(), "no atlas answer");
    // Outside the atlas the DEM answers, saying why.
    assert!(!from_dem.is_empty(), "no DEM answer outside the atlas");
    for row in &from_dem {
        assert!(
            row.message.message.contains("outside the atlas"),
            "{}",
            row.message.message
        );
        let v = &row.message.touchdown_velocity;
        assert!(
            v.z.abs() < 1.5 || v.z.abs() > 2.5,
            "{v:?} is inside the atlas"
        );
    }
    // Each atlas answer is the atlas's, for the touchdown the node's rules chose.
    let landing = predictor.config();
    for row in &from_atlas {
        let m = &row.message;
        let td = Touchdown {
            velocity_mps: [
                m.touchdown_velocity.x,
                m.touchdown_velocity.y,
                m.touchdown_velocity.z,
            ]
            .into(),
            attitude_wxyz: [m.attitude.w, m.attitude.x, m.attitude.y, m.attitude.z],
        };
        let a = atlas
            .answer_touchdown(landing, &td, &Overrides::default(), None)
            .unwrap();
        let k = |key: &str| atlas.scalar_index(key).unwrap();
        assert_eq!(m.max_height_m, a.mean[k("max_height_m")]);
        assert_eq!(
            m.peak_levitated_count,
            a.mean[k("peak_levitated_count")].round() as u32
        );
        assert_eq!(
            m.cloud_top_at_peak_m_stddev,
            a.stddev(k("cloud_top_at_peak_m"))
        );
    }
    // With refinement, each atlas answer is followed by the DEM's when the node had time for
    // it: 0.2 s later here; a DEM that takes longer than the recording publishes nothing.
    cfg.refine_with_dem = true;
    let quick = run(&cfg, Some(0.2), "atlas-refined.mcap");
    let refined: Vec<_> = quick
        .predictions()
        .filter(|row| row.message.message.contains("refined by the DEM"))
        .collect();
    assert!(!refined.is_empty(), "no refinement published");
    for d in &refined {
        let a = quick
            .predictions()
            .find(|row| {
                row.message.source == DustPrediction::SOURCE_ATLAS
                    && row.message.header.stamp == d.message.header.stamp
            })
            .expect("a refinement follows an atlas answer for the same input");
        assert!(
            (d.bag_time_s - a.bag_time_s - 0.2).abs() < 1e-6,
            "{} vs {}",
            d.bag_time_s,
            a.bag_time_s
        );
        assert_eq!(d.message.source, DustPrediction::SOURCE_DEM);
    }
    let slow = run(&cfg, Some(1e6), "atlas-slow.mcap");
    assert!(
        slow.predictions()
            .all(|row| !row.message.message.contains("refined"))
    );
    assert_eq!(
        slow.predictions()
            .filter(|row| row.message.source == DustPrediction::SOURCE_ATLAS)
            .count(),
        from_atlas.len()
    );
}

/// Messages of one log time are one instant: the replay starts what is due before the first of
/// them and takes a change they bring once all of them are in, so their order in the bag (for
/// the node, the order they arrive in over their separate topics) does not change what it
/// publishes. The sample descent rewritten with each instant's messages reversed replays to
/// the same predictions.
#[test]
fn the_order_of_an_instant_s_messages_does_not_change_the_replay() {
    let input = Path::new("bags/descent-vertical-2mps.mcap");
    let bytes = std::fs::read(input).unwrap();
    let mut messages: Vec<mcap::Message> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    messages.sort_by_key(|m| m.log_time);
    let mut reversed = Vec::with_capacity(messages.len());
    for instant in messages.chunk_by(|a, b| a.log_time == b.log_time) {
        assert_eq!(
            instant.len(),
            4,
            "the sample descent's instants hold 3 inputs and the thrust"
        );
        reversed.extend(instant.iter().rev().cloned());
    }
    assert_ne!(
        reversed.iter().map(|m| m.channel.id).collect::<Vec<_>>(),
        messages.iter().map(|m| m.channel.id).collect::<Vec<_>>()
    );
    let other = tmp("instants-reversed.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .create(std::io::BufWriter::new(
                std::fs::File::create(&other).unwrap(),
            ))
            .unwrap();
        for m in &reversed {
            w.write(m).unwrap();
        }
        w.finish().unwrap();
    }
    let cfg = NodeConfig::load(Path::new("tests/data/node_tiny_descent.yaml")).unwrap();
    let predictor = tiny_predictor();
    let predictions = |bag: &Path, out: &str| {
        let out = tmp(out);
        ReplayPlan::open(bag, &cfg, &[])
            .unwrap()
            .run(&out, &predictor, &mut |_| {})
            .unwrap();
        predictions_but_wall_times(&Bag::open(&out).unwrap(), "/dust/prediction")
    };
    let a = predictions(input, "in-order-replay.mcap");
    assert!(a.len() >= 5, "{} predictions", a.len());
    let b = predictions(&other, "reversed-replay.mcap");
    let decoded = |v: &[Vec<u8>]| -> Vec<String> {
        v.iter()
            .map(|p| format!("{:?}", cdr::decode::<DustPrediction>(p).unwrap()))
            .collect()
    };
    for (x, y) in decoded(&a).iter().zip(decoded(&b)) {
        assert_eq!(x, &y);
    }
    assert_eq!(a.len(), b.len());
}

/// The plume over a recorded descent: the sample bags carry the thrust while the engine burns
/// and none after the cut; a constant-speed descent written into a bag (altitude and thrust)
/// and read back erodes what the profile erodes; a bag without the thrust, or with a bad
/// thrust, is refused naming the topic (and the message's log time).
#[test]
fn a_recorded_descent_drives_the_plume_s_erosion() {
    use lunar_dust::bag::thrust::{ThrustTopics, descent_samples};
    use lunar_dust::plume::config::{CHANGE4_YAML, PlumeConfig};
    use lunar_dust::plume::descent::{ConstantSpeedDescent, erode, erode_samples};
    use lunar_dust::ros::msgs::{Range, Wrench, WrenchStamped};
    let cfg = PlumeConfig::from_yaml(CHANGE4_YAML, "ce4").unwrap();
    let topics = ThrustTopics::default();

    // The sample bag: 133 thrust samples, powered for the approach's 6 s, then off.
    let bag = Bag::open(Path::new("bags/descent-vertical-2mps.mcap")).unwrap();
    let s = descent_samples(&bag, &cfg, &topics).unwrap();
    assert_eq!(s.len(), 133);
    assert!(
        s.iter()
            .filter(|x| x.time_s < 5.9)
            .all(|x| x.thrust_n > 1.0e3)
    );
    assert!(
        s.iter()
            .filter(|x| x.time_s > 6.1)
            .all(|x| x.thrust_n == 0.0)
    );
    let e = erode_samples(&cfg, &s, 100.0, &mut |_, _| {}).unwrap();
    assert!(e.eroded_mass_kg > 0.0);
    for (step, x) in e.steps.iter().zip(&s) {
        if x.thrust_n == 0.0 {
            assert_eq!(
                step.erosion_rate_kg_per_s, 0.0,
                "engine off at {} s",
                x.time_s
            );
        }
    }

    // A profile through a bag and back.
    let profile = ConstantSpeedDescent {
        start_altitude_m: 12.0,
        cutoff_altitude_m: 1.0,
        speed_mps: 1.9,
        thrust_n: cfg.hover_thrust_n(),
        step_s: 0.1,
    };
    let samples = profile.samples().unwrap();
    let write = |name: &str, thrust: &dyn Fn(usize) -> f64, with_thrust: bool| {
        let path = tmp(name);
        let mut w = BagWriter::create(&path).unwrap();
        let alt = w
            .add_topic("/lander/altitude", defs::RANGE, OfferedQos::DEFAULT)
            .unwrap();
        let th = w
            .add_topic("/lander/thrust", defs::WRENCH_STAMPED, OfferedQos::DEFAULT)
            .unwrap();
        // Each step at its start time, then the cut at the end: every step lasts until the next.
        let end = samples.last().unwrap();
        let cut = lunar_dust::plume::descent::DescentSample {
            time_s: end.time_s + end.duration_s,
            thrust_n: 0.0,
            ..*end
        };
        for (k, x) in samples.iter().chain([&cut]).enumerate() {
            let t_ns = 1_800_000_000_000_000_000 + (x.time_s * 1e9).round() as u64;
            let header = Header {
                stamp: Time::from_secs_f64(t_ns as f64 * 1e-9),
                frame_id: "base_link".into(),
            };
            let range = Range {
                header: header.clone(),
                range: (x.altitude_m - cfg.lander.reference_above_footpads_m) as f32,
                max_range: 100.0,
                ..Default::default()
            };
            w.write_msg(alt, t_ns, &range).unwrap();
            if with_thrust {
                let f = WrenchStamped {
                    header,
                    wrench: Wrench {
                        force: Vector3 {
                            x: 0.0,
                            y: 0.0,
                            z: if k < samples.len() { thrust(k) } else { 0.0 },
                        },
                        torque: Vector3::default(),
                    },
                };
                w.write_msg(th, t_ns, &f).unwrap();
            }
        }
        w.finish().unwrap();
        Bag::open(&path).unwrap()
    };
    let hover = cfg.hover_thrust_n();
    let read = descent_samples(&write("profile.mcap", &|_| hover, true), &cfg, &topics).unwrap();
    assert_eq!(read.len(), samples.len() + 1);
    let a = erode(&cfg, &profile, 100.0).unwrap().eroded_mass_kg;
    let b = erode_samples(&cfg, &read, 100.0, &mut |_, _| {})
        .unwrap()
        .eroded_mass_kg;
    // The altitude passes through a float32 Range.
    assert!(
        a > 0.0 && (b / a - 1.0).abs() < 1e-3,
        "{a} kg from the profile, {b} from the bag"
    );

    // Refusals.
    let nan = write("nan.mcap", &|k| if k == 7 { f64::NAN } else { hover }, true);
    let e = descent_samples(&nan, &cfg, &topics)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/lander/thrust at log time") && e.contains("NaN"),
        "{e}"
    );
    let big = write("big.mcap", &|_| 1e5, true);
    let e = descent_samples(&big, &cfg, &topics)
        .unwrap_err()
        .to_string();
    assert!(e.contains("max_thrust_n"), "{e}");
    let none = write("no-thrust.mcap", &|_| hover, false);
    let e = descent_samples(&none, &cfg, &topics)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no /lander/thrust (geometry_msgs/msg/WrenchStamped)")
            && e.contains("/lander/altitude (sensor_msgs/msg/Range"),
        "{e}"
    );
}

/// The replay's blown-bed path over a sample bag (`plume_with_bed`): each DEM touchdown lands on
/// the bed the descent so far has blown, as if the engine were cut at its newest thrust. Each
/// crater the replay publishes names more of the descent than the one before; the first and the
/// last are, field for field but wall time, what the library predicts for the instants they
/// name (read from the bag by `bag::thrust`, not by the node's plume path), and the touchdown
/// beside each (same header) is that bed's. The output bag decodes with Foxglove's reader.
#[test]
fn the_replay_lands_each_touchdown_on_the_bed_the_descent_has_blown() {
    let config = Path::new("tests/data/node_tiny_bed.yaml");
    let cfg = NodeConfig::load(config).unwrap();
    let predictor = Predictor::new(
        LandingConfig::load(&cfg.predictor_config).unwrap(),
        &mut |_| {},
    )
    .unwrap();
    let bag_path = Path::new("bags/descent-vertical-2mps.mcap");
    let out = tmp("blown-replay.mcap");
    let r = ReplayPlan::open(bag_path, &cfg, &[])
        .unwrap()
        .run(&out, &predictor, &mut |_| {})
        .unwrap();
    assert!(r.craters.len() >= 2, "{} craters", r.craters.len());
    assert_eq!(r.craters.len(), r.rows.len(), "a crater for each touchdown");
    for w in r.craters.windows(2) {
        assert!(w[1].message.descent_instants > w[0].message.descent_instants);
    }
    for (c, row) in r.craters.iter().zip(&r.rows) {
        assert_eq!(c.message.header, row.message.header);
        assert!(
            row.message.message.contains(&format!(
                "on the bed blown by {} of the descent's thrust instants",
                c.message.descent_instants
            )),
            "{}",
            row.message.message
        );
    }
    let decoded = interop::read_bag(&out, false);
    let replayed: Vec<serde_json::Value> = decoded["topics"]["/dust/crater"]["messages"]
        .as_array()
        .expect("the crater topic, decoded")
        .iter()
        .map(|m| m["value"].clone())
        .collect();
    assert_eq!(replayed.len(), r.craters.len());
    for k in [0, r.craters.len() - 1] {
        let got = serde_json::to_value(&r.craters[k].message).unwrap();
        let (crater, touchdown) = common::library_crater(bag_path, config, &got);
        assert_eq!(
            common::first_difference(&got, &crater, "crater", &["wall_time_s"]),
            None
        );
        // Foxglove's reader decodes what the replay wrote.
        assert_eq!(
            common::first_difference(&replayed[k], &crater, "decoded", &["wall_time_s"]),
            None
        );
        let m = &r.rows[k].message;
        assert_eq!(m.max_height_m, touchdown["max_height_m"].as_f64().unwrap());
        assert_eq!(
            u64::from(m.peak_levitated_count),
            touchdown["peak_levitated_count"].as_u64().unwrap()
        );
        assert_eq!(
            m.cloud_top_at_peak_m,
            touchdown["cloud_top_at_peak_m"].as_f64().unwrap()
        );
    }
}

/// The replay's plume path over a sample bag: with a plume configuration the node's rules
/// answer the recorded thrust once a second during the powered descent, each answer the plume's
/// steady state (computed here directly) at that instant's thrust and altitude; after the cut
/// the engine is off. A bad thrust in the bag is refused, naming it, and the answers go on.
#[test]
fn the_replay_answers_a_recorded_thrust_from_the_plume() {
    use lunar_dust::bag::thrust::{ThrustTopics, descent_samples};
    use lunar_dust::plume::config::PlumeConfig;
    use lunar_dust::plume::steady::{PlumeInput, steady_state};
    use lunar_dust::ros::msgs::PlumePrediction;
    let cfg = NodeConfig::load(Path::new("tests/data/node_tiny_descent.yaml")).unwrap();
    let predictor = Predictor::new(
        LandingConfig::load(&cfg.predictor_config).unwrap(),
        &mut |_| {},
    )
    .unwrap();
    let bag_path = Path::new("bags/descent-vertical-2mps.mcap");
    let out = tmp("plume-replay.mcap");
    let r = ReplayPlan::open(bag_path, &cfg, &[])
        .unwrap()
        .run(&out, &predictor, &mut |_| {})
        .unwrap();
    let mut plume = PlumeConfig::load(cfg.plume_config.as_ref().unwrap()).unwrap();
    plume.ejecta.launch_sites = cfg.plume_launch_sites as usize;
    plume.ejecta.launch_heights = cfg.plume_launch_heights as usize;
    let samples = descent_samples(
        &Bag::open(bag_path).unwrap(),
        &plume,
        &ThrustTopics::default(),
    )
    .unwrap();
    let powered: Vec<_> = r
        .plumes
        .iter()
        .filter(|p| p.message.state != PlumePrediction::ENGINE_OFF)
        .collect();
    // The approach burns for 6 s: an answer at 0, 1, ..., 6 s.
    assert_eq!(powered.len(), 7, "{:?}", r.plumes.len());
    for w in powered.windows(2) {
        let gap = w[1].bag_time_s - w[0].bag_time_s;
        assert!((gap - 1.0).abs() < 1e-6, "answers {gap} s apart");
    }
    for p in &powered {
        let s = samples
            .iter()
            .find(|s| (s.time_s - p.bag_time_s).abs() < 1e-9)
            .expect("an answer at a thrust's instant");
        let direct = steady_state(
            &plume,
            &PlumeInput {
                altitude_m: s.altitude_m,
                thrust_n: s.thrust_n,
                attitude: s.attitude,
            },
            true,
        )
        .unwrap();
        let m = &p.message;
        assert_eq!(m.thrust_n, s.thrust_n);
        assert!((m.nozzle_altitude_m - s.altitude_m).abs() < 1e-12);
        assert_eq!(m.erosion_rate_kg_per_s, direct.erosion_rate_kg_per_s);
        assert_eq!(
            Some(m.ejecta_angle_median_deg),
            direct.ejecta_angle_median_deg
        );
        assert_eq!(Some(m.onset_altitude_m), direct.onset_altitude_m);
    }
    // The output bag carries the answers on the plume topic, with their schema.
    let written = Bag::open(&out).unwrap();
    let (_, t) = written.topic("/dust/plume").expect("the plume topic");
    assert_eq!(t.ty, defs::PLUME_PREDICTION);
    assert_eq!(t.count, r.plumes.len());

    // A bag whose thrust goes bad mid-descent: refused by name, the next good one answered.
    let bad = tmp("plume-bad-thrust.mcap");
    common::with_bad_thrusts(bag_path, &bad, &[(30, f64::NAN)]);
    let r2 = ReplayPlan::open(&bad, &cfg, &[])
        .unwrap()
        .run(&tmp("plume-bad-out.mcap"), &predictor, &mut |_| {})
        .unwrap();
    let refusal = r2
        .statuses
        .iter()
        .find(|s| s.message.kind == "not_finite")
        .expect("the NaN thrust refused");
    assert!(
        refusal.message.message.contains("thrust"),
        "{}",
        refusal.message.message
    );
    assert!(
        r2.plumes.iter().any(|p| p.bag_time_s > refusal.bag_time_s),
        "answers after the refusal"
    );
}
