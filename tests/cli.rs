//! The command line's parsing and its errors: flags take the forms the help shows, and a bad
//! value is named before any bed is loaded.

#[cfg(feature = "node")]
#[allow(dead_code)] // the DDS domain helper is for the node tests
mod netns;

use std::process::{Command, Output};

fn lunar_dust(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn the_attitude_takes_four_comma_separated_numbers() {
    // The comma form reaches the touchdown's checks (a speed above the limit, named), so it
    // parsed; nothing is simulated.
    let o = lunar_dust(&[
        "predict",
        "--config",
        "tests/data/small_bed.yaml",
        "--speed-mps",
        "99",
        "--attitude",
        "0.9962,0.0872,0,0",
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("touchdown.speed_mps"), "{e}");
    // So does the space-separated form.
    let o = lunar_dust(&[
        "predict",
        "--config",
        "tests/data/small_bed.yaml",
        "--speed-mps",
        "99",
        "--attitude",
        "1",
        "0",
        "0",
        "0",
    ]);
    assert!(stderr(&o).contains("touchdown.speed_mps"), "{}", stderr(&o));
    // Three numbers are refused with the reason.
    let o = lunar_dust(&[
        "predict",
        "--config",
        "tests/data/small_bed.yaml",
        "--attitude",
        "1,0,0",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--attitude needs four numbers"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_bad_sweep_case_is_named_before_any_run() {
    let o = lunar_dust(&[
        "sweep",
        "--config",
        "tests/data/small_bed.yaml",
        "--speeds",
        "2,80",
        "--out",
        env!("CARGO_TARGET_TMPDIR"),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("speed 80 m/s"), "{e}");
    assert!(!e.contains("settled bed"), "no bed was loaded: {e}");
    let o = lunar_dust(&[
        "sweep",
        "--config",
        "tests/data/small_bed.yaml",
        "--dust-stiffness",
        "1e5,-3",
        "--out",
        env!("CARGO_TARGET_TMPDIR"),
    ]);
    assert!(
        stderr(&o).contains("dust.normal_stiffness_n_per_m"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_bad_calibration_grid_is_named_before_any_run() {
    for (args, needle) in [
        (
            &["calibrate", "--mu-r", "0,-0.1", "--quiet"][..],
            "grains.rolling_friction_coefficient",
        ),
        (
            &["calibrate", "--shard", "2/2", "--quiet"][..],
            "0 <= K < N",
        ),
        (
            &["calibrate", "--shard", "0/2", "--quiet"][..],
            "--shard needs --out-dir",
        ),
        (
            &["calibrate", "--membrane", "rubber", "--quiet"][..],
            "physical or stiff",
        ),
        (
            &["triaxial", "--membrane", "rubber", "--quiet"][..],
            "physical or stiff",
        ),
    ] {
        let o = lunar_dust(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_missing_file_is_named_with_its_reason_once() {
    for args in [
        &["calibrate", "--landing-config", "no/such.yaml", "--quiet"][..],
        &["predict", "--config", "no/such.yaml"][..],
        &["triaxial", "--config", "no/such.yaml", "--quiet"][..],
    ] {
        let o = lunar_dust(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let e = stderr(&o);
        assert!(e.contains("no/such.yaml"), "{args:?}: {e}");
        // The operating system's reason, once (not repeated as its own cause).
        assert_eq!(e.matches("(os error 2)").count(), 1, "{args:?}: {e}");
    }
}

#[test]
fn every_subcommand_has_help() {
    let o = lunar_dust(&["--help"]);
    let top = String::from_utf8_lossy(&o.stdout).into_owned();
    for sub in [
        "predict",
        "sweep",
        "triaxial",
        "calibrate",
        "bench",
        "plume",
        "descend",
        #[cfg(feature = "node")]
        "node",
        #[cfg(feature = "bag")]
        "replay",
        #[cfg(feature = "bag")]
        "synth-descent",
    ] {
        assert!(top.contains(sub), "{sub} missing from --help: {top}");
        let o = lunar_dust(&[sub, "--help"]);
        assert!(o.status.success(), "{sub} --help: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Usage: lunar-dust"), "{sub}: {text}");
        assert!(
            !text.contains("../"),
            "{sub} --help points outside the repository: {text}"
        );
    }
}

/// ROS arguments and parameters the node cannot take are refused, naming what is wrong, before
/// any DDS participant exists. Inside a loopback-only namespace all the same: an argument
/// wrongly accepted would start a node, which a timeout then stops.
#[cfg(feature = "node")]
#[test]
fn bad_ros_arguments_and_parameters_are_refused_by_name() {
    if !netns::enter("bad_ros_arguments_and_parameters_are_refused_by_name") {
        return;
    }
    for (ros, needle) in [
        (&["-p", "max_rate_hz:=-1"][..], "max_rate_hz"),
        (&["-p", "thresholds.speed_mps:=fast"], "parameters"),
        (&["-p", "no_such_key:=1"], "no_such_key"),
        (&["-p", "thresholds:=1"], "names a group"),
        (&["-p", "use_sim_time:=maybe"], "use_sim_time"),
        (&["-r", "__ns:=lander_a"], "absolute"),
        (&["-r", "lander/velocity:=9bad"], "topics.velocity"),
        (
            &["--params-file", "/no/such/params.yaml"],
            "/no/such/params.yaml",
        ),
        (&["--log-level", "loud"], "loud"),
        (&["--frobnicate"], "unknown ROS argument"),
    ] {
        let mut args = vec![
            "20",
            env!("CARGO_BIN_EXE_lunar-dust"),
            "node",
            "--config",
            "config/node.yaml",
            "--ros-args",
        ];
        args.extend_from_slice(ros);
        let o = Command::new("timeout")
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("timeout (coreutils)");
        assert_ne!(o.status.code(), Some(124), "{ros:?} started a node");
        assert!(!o.status.success(), "{ros:?} accepted");
        let e = stderr(&o);
        assert!(e.contains(needle), "{ros:?}: {e}");
        assert!(!e.contains("panicked"), "{ros:?}: {e}");
    }
    // The shipped parameters file and the launch file's forms are accepted: the node starts
    // (and runs until the timeout stops it).
    let o = Command::new("timeout")
        .args([
            "3",
            env!("CARGO_BIN_EXE_lunar-dust"),
            "node",
            "--config",
            "config/node.yaml",
        ])
        .args([
            "--ros-args",
            "-r",
            "__ns:=/lander_a",
            "-r",
            "__node:=dust_a",
        ])
        .args([
            "--params-file",
            "config/node_params.yaml",
            "--log-level",
            "info",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(124), "{}", stderr(&o));
    assert!(stderr(&o).contains("/lander_a/dust_a"), "{}", stderr(&o));
    let o = lunar_dust(&["predict", "--ros-args", "-p", "x:=1"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("only `lunar-dust node`"),
        "{}",
        stderr(&o)
    );
}

/// `plume` gives the steady state as JSON with units in its keys; bad inputs (negative or
/// infinite altitude, NaN, negative or excessive thrust, an engine tilted upward) are refused,
/// naming what is wrong, without a panic.
#[test]
fn plume_answers_in_json_and_refuses_bad_inputs_by_name() {
    let o = lunar_dust(&["plume", "--altitude-m", "10", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "erosion_rate_kg_per_s",
        "onset_altitude_m",
        "surface_force_n",
        "stagnation_pressure_pa",
        "peak_shear_stress_pa",
    ] {
        assert!(v[key].is_number(), "{key}: {v}");
    }
    for key in ["ejecta_angle_median_deg", "ejecta_angle_p90_deg"] {
        let a = v[key].as_f64().unwrap_or(f64::NAN);
        assert!(a > -5.0 && a < 45.0, "{key}: {a}");
    }
    // Diameter in micrometres to speed in m/s: every size class that leaves the gas, finer
    // grains faster.
    let speeds = v["ejecta_speed_by_diameter"].as_object().unwrap();
    let mut by_size: Vec<(f64, f64)> = speeds
        .iter()
        .map(|(d, s)| (d.parse::<f64>().unwrap(), s.as_f64().unwrap()))
        .collect();
    by_size.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(by_size.len() >= 5, "{speeds:?}");
    assert!(by_size.windows(2).all(|w| w[0].1 > w[1].1), "{by_size:?}");
    assert!(v["ejecta_range_by_diameter_m"].is_object());
    // The surface carries the lunar weight of the lander (7300 kg at 1.62 m/s^2) within 1 %.
    let f = v["surface_force_n"].as_f64().unwrap();
    assert!((f / 11_826.0 - 1.0).abs() < 0.01, "{f}");
    for (args, names) in [
        (vec!["--altitude-m", "-1"], "altitude_m"),
        (vec!["--altitude-m", "inf"], "altitude_m"),
        (vec!["--altitude-m", "5", "--thrust-n", "NaN"], "thrust_n"),
        (vec!["--altitude-m", "5", "--thrust-n", "-10"], "thrust_n"),
        (
            vec!["--altitude-m", "5", "--thrust-n", "90000"],
            "max_thrust_n",
        ),
        (vec!["--altitude-m", "5", "--tilt-deg", "100"], "attitude"),
    ] {
        let mut a = vec!["plume", "--no-onset"];
        a.extend(args.iter());
        let o = lunar_dust(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.contains(names) && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
    let o = lunar_dust(&[
        "plume",
        "--config",
        "config/no_such.yaml",
        "--altitude-m",
        "5",
    ]);
    assert!(stderr(&o).contains("config/no_such.yaml"), "{}", stderr(&o));
}

/// `descend` writes the descent's JSON and CSV (and figures), and its eroded mass is the sum of
/// its steps.
#[test]
fn descend_writes_the_descent_s_erosion() {
    let out = std::env::temp_dir().join(format!("lunar-dust-descend-{}", std::process::id()));
    let o = lunar_dust(&[
        "descend",
        "--config",
        "config/plume_change4.yaml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("descent.json")).unwrap()).unwrap();
    let steps = v["steps"].as_array().unwrap();
    let sum: f64 = steps
        .iter()
        .map(|s| s["erosion_rate_kg_per_s"].as_f64().unwrap() * 0.1)
        .sum();
    let total = v["eroded_mass_kg"].as_f64().unwrap();
    assert!(
        total > 0.0 && (sum / total - 1.0).abs() < 0.02,
        "{sum} vs {total}"
    );
    assert!(v["mean_depth_in_band_m"].as_f64().unwrap() > 0.0);
    let csv = std::fs::read_to_string(out.join("descent.csv")).unwrap();
    assert_eq!(csv.lines().count(), steps.len() + 1);
    // The ejecta: sampled once a second from the onset down, each with its cloud.
    let ejecta = v["ejecta_steps"].as_array().unwrap();
    assert!(ejecta.len() >= 5, "{} samples", ejecta.len());
    let csv = std::fs::read_to_string(out.join("ejecta.csv")).unwrap();
    assert_eq!(csv.lines().count(), ejecta.len() + 1);
    // The eroded mass flux against radius at each sample integrates to its erosion rate.
    // (Geometric rings: a ring of mid-radius r spans pi r^2 (q - 1/q), q the radii's ratio.)
    for e in ejecta {
        let rows: Vec<(f64, f64)> = e["mass_flux_by_radius"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| (r[0].as_f64().unwrap(), r[1].as_f64().unwrap()))
            .collect();
        assert!(rows.len() >= 2 && rows.iter().all(|r| r.1 > 0.0));
        let q = rows[1].0 / rows[0].0;
        let total: f64 = rows
            .iter()
            .map(|(r, m)| m * std::f64::consts::PI * r * r * (q - 1.0 / q))
            .sum();
        let rate = e["ejecta"]["mass_rate_kg_per_s"].as_f64().unwrap();
        assert!(
            (total / rate - 1.0).abs() < 1e-6,
            "{total} against {rate} kg/s"
        );
    }
    let flux = std::fs::read_to_string(out.join("mass_flux.csv")).unwrap();
    assert!(flux.lines().count() > ejecta.len());
    let hist: f64 = v["ejecta_angle_histogram"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["mass_kg"].as_f64().unwrap())
        .sum();
    assert!(hist > 0.0 && hist < total, "{hist} kg of {total} kg");
    #[cfg(feature = "plots")]
    for png in [
        "erosion_rate.png",
        "depth.png",
        "angle_histogram.png",
        "speed_by_size.png",
        "cloud.png",
    ] {
        assert_eq!(
            &std::fs::read(out.join(png)).unwrap()[..4],
            b"\x89PNG",
            "{png}"
        );
    }
    // Over a recorded descent: the sample bag's thrust and altitude.
    #[cfg(feature = "bag")]
    {
        let o = lunar_dust(&[
            "descend",
            "--config",
            "config/plume_change4.yaml",
            "--bag",
            "bags/descent-vertical-2mps.mcap",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("descent.json")).unwrap())
                .unwrap();
        assert_eq!(v["source"], "bags/descent-vertical-2mps.mcap");
        assert_eq!(v["steps"].as_array().unwrap().len(), 133);
        assert!(v["eroded_mass_kg"].as_f64().unwrap() > 0.0);
        let o = lunar_dust(&[
            "descend",
            "--bag",
            "tests/data/small_bed.yaml",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("not an MCAP file"), "{}", stderr(&o));
        // A named synthetic profile: the same descent as its sample bag, written beside.
        let from_bag = v["eroded_mass_kg"].as_f64().unwrap();
        let o = lunar_dust(&[
            "descend",
            "--config",
            "config/plume_change4.yaml",
            "--profile",
            "vertical-2mps",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(out.join("vertical-2mps.mcap")).unwrap(),
            std::fs::read("bags/descent-vertical-2mps.mcap").unwrap()
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("descent.json")).unwrap())
                .unwrap();
        assert_eq!(v["eroded_mass_kg"].as_f64().unwrap(), from_bag);
        let o = lunar_dust(&[
            "descend",
            "--profile",
            "sideways",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("unknown profile"), "{}", stderr(&o));
    }
    let o = lunar_dust(&[
        "descend",
        "--config",
        "tests/data/small_bed.yaml",
        "--out",
        std::env::temp_dir()
            .join("lunar-dust-descend-x")
            .to_str()
            .unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("small_bed.yaml"), "{}", stderr(&o));
}

/// `descend --with-bed` blows the DEM bed, lands the disc on it and on the un-blown bed, and
/// writes the crater, both touchdowns, the hand-offs and their figures; a bad `bed` key is
/// named before any bed is loaded.
#[test]
fn descend_with_bed_writes_the_crater_and_both_touchdowns() {
    let dir = std::env::temp_dir().join(format!("lunar-dust-with-bed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plume = dir.join("change4_bed.yaml");
    let text = std::fs::read_to_string("config/plume_change4.yaml").unwrap();
    std::fs::write(&plume, format!("{text}\nbed:\n  start_altitude_m: 0.9\n")).unwrap();
    let out = dir.join("out");
    let o = lunar_dust(&[
        "descend",
        "--config",
        plume.to_str().unwrap(),
        "--with-bed",
        "--landing",
        "tests/data/small_bed.yaml",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is the JSON");
    assert!(v["crater_depth_m"].as_f64().unwrap() >= 0.0);
    assert!(v["crater_radius_m"].as_f64().unwrap() >= 0.0);
    for key in ["touchdown", "touchdown_unblown"] {
        assert!(
            v[key]["peak_levitated_count"].as_u64().unwrap() > 0,
            "{key}"
        );
        assert!((v[key]["touchdown_speed_mps"].as_f64().unwrap() - 1.9).abs() < 1e-3);
    }
    let grains = v["grains"].as_u64().unwrap();
    let samples = v["samples"].as_array().unwrap();
    let last = samples.last().unwrap();
    assert_eq!(
        last["grains_in_bed"].as_u64().unwrap() + last["grains_handed_off"].as_u64().unwrap(),
        grains
    );
    let csv = std::fs::read_to_string(out.join("bed.csv")).unwrap();
    assert_eq!(csv.lines().count(), samples.len() + 1);
    let csv = std::fs::read_to_string(out.join("handoffs.csv")).unwrap();
    assert_eq!(
        csv.lines().count() as u64,
        v["grains_handed_off"].as_u64().unwrap() + 1
    );
    assert!(out.join("crater_profile.csv").exists());
    #[cfg(feature = "plots")]
    for png in ["crater_profile.png", "crater_depth.png", "touchdowns.png"] {
        assert_eq!(
            &std::fs::read(out.join(png)).unwrap()[..4],
            b"\x89PNG",
            "{png}"
        );
    }
    // A bad coupling key is refused with its name, before the bed.
    std::fs::write(&plume, format!("{text}\nbed:\n  force_update_s: 0\n")).unwrap();
    let o = lunar_dust(&[
        "descend",
        "--config",
        plume.to_str().unwrap(),
        "--with-bed",
        "--landing",
        "tests/data/small_bed.yaml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("bed.force_update_s"), "{}", stderr(&o));
}
