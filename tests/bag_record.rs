//! The node's recording (`lunar-dust node --record`), driven by a third-party DDS peer (Cyclone
//! DDS, `tests/interop/peer.py`) inside a loopback-only network namespace: on SIGTERM the bag
//! is complete and Python's MCAP reader decodes every topic; a replay of it publishes the
//! predictions the node published; after a kill -9 every closed chunk is still readable.

mod interop;
mod netns;

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use lunar_dust::bag::read::Bag;
use lunar_dust::bag::replay::ReplayPlan;
use lunar_dust::bag::{cdr, write::ROS_DISTRO};
use lunar_dust::config::LandingConfig;
use lunar_dust::predict::Predictor;
use lunar_dust::ros::config::NodeConfig;
use lunar_dust::ros::msgs::DustPrediction;

const NODE_CFG: &str = "tests/data/node_tiny_node.yaml";

/// The two tests run one at a time: each node's predictions use both cores, and the first
/// test needs its node to finish a prediction before the next touchdown is due.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lunar-dust-rec-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn start_node(domain: u16, record: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args([
            "node",
            "--config",
            NODE_CFG,
            "--domain-id",
            &domain.to_string(),
            "--record",
            record.to_str().unwrap(),
        ])
        .env("RUST_LOG", "lunar_dust=info")
        .spawn()
        .expect("node")
}

fn wait_exit(node: &mut Child) -> std::process::ExitStatus {
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        if let Some(s) = node.try_wait().unwrap() {
            return s;
        }
        assert!(Instant::now() < deadline, "node did not stop");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn payloads(bag: &Bag, topic: &str) -> Vec<Vec<u8>> {
    bag.payloads(topic)
        .into_iter()
        .map(<[u8]>::to_vec)
        .collect()
}

/// The messages of `raw` whose status is (or, with `ok` false, is not) OK, re-encoded with
/// their wall times zeroed (the one field that depends on the machine's speed).
fn statuses(raw: &[Vec<u8>], ok: bool) -> Vec<Vec<u8>> {
    raw.iter()
        .filter_map(|d| {
            let mut m: DustPrediction = cdr::decode(d).unwrap();
            m.wall_time_s = 0.0;
            ((m.status == DustPrediction::STATUS_OK) == ok).then(|| cdr::encode(&m).unwrap())
        })
        .collect()
}

#[test]
fn the_node_records_every_topic_and_a_replay_of_the_recording_predicts_the_same() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
        interop::ensure_python_mcap();
    }
    if !netns::enter("the_node_records_every_topic_and_a_replay_of_the_recording_predicts_the_same")
    {
        return;
    }
    let domain = netns::domain();
    let rec = tmp("node.mcap");
    let mut node = start_node(domain, &rec);
    // 12 s of a slowly steepening descent: a new touchdown about every 5 s, each prediction
    // done (about 2 s) well before the next is due, so the node keeps up.
    let (report, code) = interop::peer(
        domain,
        &[
            "--vz",
            "-1.5",
            "--ramp-vz-mps-per-s",
            "-0.02",
            "--count",
            "120",
            "--period-s",
            "0.1",
            "--wait-s",
            "30",
        ],
    );
    assert_eq!(code, 0, "{report}");
    std::thread::sleep(Duration::from_secs(3)); // the last prediction finishes
    interop::kill(node.id(), 15);
    assert!(wait_exit(&mut node).success());

    // Python's reader: a complete file (summary, statistics), every topic decoded.
    let py = interop::read_bag(&rec, false);
    assert_eq!(py["profile"], "ros2");
    assert_eq!(py["summary"], true);
    assert_eq!(py["errors"], serde_json::json!([]));
    assert_eq!(py["chunk_compression"], serde_json::json!(["zstd"]));
    assert_eq!(py["metadata"][0]["metadata"]["ROS_DISTRO"], ROS_DISTRO);
    let channels = py["channels"].as_object().unwrap();
    for t in [
        "/lander/velocity",
        "/lander/attitude",
        "/lander/altitude",
        "/dust/prediction",
        "/dust/height_histogram",
        "/diagnostics",
    ] {
        assert!(channels.contains_key(t), "no channel {t}: {channels:?}");
    }
    let n_vel = py["topics"]["/lander/velocity"]["count"].as_u64().unwrap();
    assert!(
        (100..=120).contains(&n_vel),
        "{n_vel} velocities recorded of 120 sent"
    );
    assert!(py["topics"]["/diagnostics"]["count"].as_u64().unwrap() >= 5);
    // What the peer received is what was recorded.
    let recorded: Vec<f64> = py["topics"]["/dust/prediction"]["messages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["value"]["status"] == 0)
        .map(|m| m["value"]["max_height_m"].as_f64().unwrap())
        .collect();
    assert!(recorded.len() >= 2, "{recorded:?}");
    for p in report["predictions"].as_array().unwrap() {
        if p["status"] == 0 {
            let h = p["max_height_m"].as_f64().unwrap();
            assert!(recorded.contains(&h), "received {h}, recorded {recorded:?}");
        }
    }

    // The replay: the same predictions, byte for byte, and the same refusals.
    let cfg = NodeConfig::load(Path::new(NODE_CFG)).unwrap();
    let predictor = Predictor::new(
        LandingConfig::load(&cfg.predictor_config).unwrap(),
        &mut |_| {},
    )
    .unwrap();
    let out = tmp("node-replay.mcap");
    ReplayPlan::open(&rec, &cfg, &[])
        .unwrap()
        .run(&out, &predictor, &mut |_| {})
        .unwrap();
    let (a, b) = (
        payloads(&Bag::open(&rec).unwrap(), "/dust/prediction"),
        payloads(&Bag::open(&out).unwrap(), "/dust/prediction"),
    );
    assert_eq!(
        statuses(&a, true),
        statuses(&b, true),
        "OK predictions differ"
    );
    assert_eq!(statuses(&a, false), statuses(&b, false), "refusals differ");
}

#[test]
fn a_recording_killed_outright_keeps_every_closed_chunk() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if std::env::var_os("LUNAR_DUST_IN_NETNS").is_none() {
        interop::ensure_cyclonedds();
        interop::ensure_python_mcap();
    }
    if !netns::enter("a_recording_killed_outright_keeps_every_closed_chunk") {
        return;
    }
    let domain = netns::domain();
    let rec = tmp("killed.mcap");
    let mut node = start_node(domain, &rec);
    let (report, _) = interop::peer(
        domain,
        &[
            "--vz",
            "-2.0",
            "--count",
            "40",
            "--period-s",
            "0.05",
            "--wait-s",
            "20",
        ],
    );
    assert!(
        !report["predictions"].as_array().unwrap().is_empty(),
        "{report}"
    );
    // Everything the node received was queued over a second ago: a chunk has closed on it
    // (chunks close every 0.5 s). Diagnostics go on being written until the kill.
    std::thread::sleep(Duration::from_millis(1500));
    interop::kill(node.id(), 9);
    let _ = wait_exit(&mut node);

    let bag = Bag::open(&rec).unwrap();
    let damage = bag
        .damage
        .clone()
        .expect("a killed recording has no summary or end");
    // Killed between chunks, the file ends inside a record; killed while a chunk was being
    // written, inside that chunk: either way the reader says where it stopped.
    assert!(damage.starts_with("reading stopped after"), "{damage}");
    let (_, vel) = bag.topic("/lander/velocity").expect("velocities survive");
    assert!(
        vel.count >= 36,
        "{} velocities of 40 sent survive",
        vel.count
    );
    assert!(bag.topic("/dust/prediction").is_some());
    // Python's streaming reader reads the same messages, then reports the cut.
    let py = interop::read_bag(&rec, true);
    let total: u64 = py["topics"]
        .as_object()
        .unwrap()
        .values()
        .map(|t| t["count"].as_u64().unwrap())
        .sum();
    assert_eq!(total as usize, bag.messages.len(), "{py}");
    assert!(!py["errors"].as_array().unwrap().is_empty());
    // And it replays.
    let cfg = NodeConfig::load(Path::new(NODE_CFG)).unwrap();
    assert!(ReplayPlan::open(&rec, &cfg, &[]).is_ok());
}
