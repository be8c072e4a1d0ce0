//! The prediction atlas: exact at its nodes and for multilinear functions, identical bytes
//! however its cases were run (shards, a killed and resumed run), the configuration and the
//! grid guarded, every kind of bad input refused with a message, and the symmetry it relies
//! on held by the DEM within realization noise.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use lunar_dust::atlas::Atlas;
use lunar_dust::atlas::landing::{case_touchdown, touchdown_point};
use lunar_dust::config::{LandingConfig, Touchdown};
use lunar_dust::predict::{Overrides, Predictor};
use lunar_dust::study::{Axis, CaseResult, Plan};

const CONFIG: &str = "tests/data/node_tiny.yaml";
const GRID: &str = "tests/data/atlas_tiny_grid.yaml";

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("atlas-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn lunar_dust(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("runs")
}

fn ok(args: &[&str]) -> String {
    let o = lunar_dust(args);
    assert!(
        o.status.success(),
        "lunar-dust {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Fails unless `args` exits with an error status (1 from the program, 2 from the argument
/// parser; a panic would be 101) and its message holds every one of `needles`.
fn refused(args: &[&str], needles: &[&str]) {
    let o = lunar_dust(args);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        matches!(o.status.code(), Some(1 | 2)),
        "lunar-dust {}: {:?} {e}",
        args.join(" "),
        o.status
    );
    for n in needles {
        assert!(
            e.contains(n),
            "lunar-dust {}: {n:?} not in {e}",
            args.join(" ")
        );
    }
}

/// The atlas of `grid` over the tiny bed, planned, run uninterrupted and merged in a directory
/// of `name`: the plan's directory and the atlas file.
fn build(name: &str, grid: &str) -> (PathBuf, PathBuf) {
    let dir = tmp(name);
    let d = dir.to_str().unwrap();
    ok(&[
        "atlas", "plan", "--config", CONFIG, "--grid", grid, "--out", d,
    ]);
    ok(&["atlas", "run", d, "--quiet"]);
    let file = dir.join(format!("{name}.atlas"));
    ok(&["atlas", "merge", d, "--out", file.to_str().unwrap()]);
    (dir, file)
}

/// The tiny atlas, built once for every test of this file.
fn reference() -> &'static (PathBuf, PathBuf) {
    static R: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    R.get_or_init(|| build("reference", GRID))
}

#[test]
fn a_node_answers_its_realizations_mean_and_spread() {
    let (dir, file) = reference();
    let atlas = Atlas::load(file).unwrap();
    let plan = Plan::read(dir).unwrap();
    let cases = plan.gather(dir).unwrap();
    let cfg = atlas.landing_config().unwrap();
    for key in [
        "peak_levitated_count",
        "cloud_top_at_peak_m",
        "scale_height_m",
        "max_height_m",
    ] {
        let j = atlas.scalar_index(key).unwrap();
        for node in 0..plan.node_count() {
            let values: Vec<f64> = plan
                .cases
                .iter()
                .zip(&cases)
                .filter(|(c, _)| c.node == node)
                .map(|(_, r)| r.output[key].as_f64().unwrap())
                .collect();
            assert_eq!(values.len(), 3);
            let mean = values.iter().sum::<f64>() / 3.0;
            let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
            let c = plan.cases.iter().find(|c| c.node == node).unwrap();
            let (td, o) = case_touchdown(&cfg, &c.point);
            let a = atlas.answer_touchdown(&cfg, &td, &o, None).unwrap();
            assert_eq!(a.mean[j], mean, "{key} at node {node}");
            assert!(
                (a.spread[j] - sd).abs() <= 1e-12 * sd.max(1e-300),
                "{key}: {} vs {sd}",
                a.spread[j]
            );
            assert_eq!(a.interpolation_error[j], 0.0, "no interpolation at a node");
            assert_eq!(a.stddev(j), a.spread[j]);
        }
    }
}

#[test]
fn between_nodes_a_multilinear_output_is_interpolated_exactly() {
    // Synthetic cases whose every scalar is a multilinear function of the point.
    let cfg = LandingConfig::load(&root().join(CONFIG)).unwrap();
    let axes = vec![
        Axis {
            name: "speed_mps".into(),
            values: vec![1.0, 2.0, 3.5],
        },
        Axis {
            name: "angle_deg".into(),
            values: vec![0.0, 10.0, 30.0],
        },
    ];
    let plan = Plan::new(
        "landing-atlas",
        "h".into(),
        serde_json::to_value(&cfg).unwrap(),
        axes,
        vec![
            serde_json::json!({"bed_seed": 1}),
            serde_json::json!({"bed_seed": 2}),
        ],
        serde_json::json!({}),
        &|p, r| format!("{}_{}_{r}", p[0], p[1]),
    )
    .unwrap();
    let f = |v: f64, a: f64| 3.0 + 2.0 * v - 0.1 * a + 0.05 * v * a;
    let cases: Vec<CaseResult> = plan
        .cases
        .iter()
        .map(|c| CaseResult {
            id: c.id.clone(),
            config_hash: "h".into(),
            program_version: plan.program_version.clone(),
            output: serde_json::json!({
                "x": f(c.point[0], c.point[1]) + if c.realization == 0 { 0.5 } else { -0.5 },
                "time_s": [0.01],
                "snapshots": [],
            }),
            wall_s: 0.0,
        })
        .collect();
    let outputs: Vec<_> = cases.iter().map(|c| &c.output).collect();
    let layout = lunar_dust::atlas::Layout::infer(&outputs, 0.01, 0.01, &[], 0.01).unwrap();
    let atlas = Atlas::build(&plan, &cases, layout, vec![0.0, 0.0]).unwrap();
    let j = atlas.scalar_index("x").unwrap();
    for &(v, a) in &[
        (1.5, 5.0),
        (3.0, 29.0),
        (2.0, 20.0),
        (1.0, 0.0),
        (3.5, 30.0),
    ] {
        let ans = atlas.answer(&[v, a]).unwrap();
        assert!(
            (ans.mean[j] - f(v, a)).abs() < 1e-12,
            "({v}, {a}): {} vs {}",
            ans.mean[j],
            f(v, a)
        );
        assert!((ans.spread[j] - 2f64.sqrt() * 0.5).abs() < 1e-12);
    }
    // The interior nodes' leave-one-out residuals of a multilinear function are zero.
    let rows = lunar_dust::atlas::validate::validate(&atlas);
    let x = rows.iter().find(|r| r.key == "x").unwrap();
    assert!(x.rms_error < 1e-12 && x.nodes == 5, "{x:?}");
}

#[test]
fn the_committed_tiny_atlas_is_what_these_commands_build() {
    // The node and replay tests use tests/data/atlas_tiny.atlas; it must be this build.
    let (_, file) = reference();
    assert!(
        std::fs::read(file).unwrap()
            == std::fs::read(root().join("tests/data/atlas_tiny.atlas")).unwrap(),
        "tests/data/atlas_tiny.atlas is stale: rebuild it with `lunar-dust atlas plan --config {CONFIG} --grid {GRID} --out DIR`, `atlas run DIR`, `atlas merge DIR --out tests/data/atlas_tiny.atlas`"
    );
}

#[test]
fn shards_and_a_killed_run_resumed_give_the_same_bytes() {
    let (_, file) = reference();
    let want = std::fs::read(file).unwrap();
    // Three shards, one after the other.
    let dir = tmp("shards");
    let d = dir.to_str().unwrap();
    ok(&[
        "atlas", "plan", "--config", CONFIG, "--grid", GRID, "--out", d,
    ]);
    for k in 0..3 {
        ok(&[
            "atlas",
            "run",
            d,
            "--shard",
            &format!("{k}/3"),
            "--jobs",
            "1",
            "--quiet",
        ]);
    }
    let out = dir.join("a.atlas");
    ok(&["atlas", "merge", d, "--out", out.to_str().unwrap()]);
    assert!(
        std::fs::read(&out).unwrap() == want,
        "sharded build differs"
    );
    // A run killed once some cases are written, then resumed.
    let dir = tmp("killed");
    let d = dir.to_str().unwrap();
    ok(&[
        "atlas", "plan", "--config", CONFIG, "--grid", GRID, "--out", d,
    ]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args(["atlas", "run", d, "--quiet", "--jobs", "2"])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let cases = dir.join("cases");
    let t = std::time::Instant::now();
    while std::fs::read_dir(&cases).unwrap().count() < 3 {
        assert!(t.elapsed().as_secs() < 300, "no case written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let written: Vec<_> = std::fs::read_dir(&cases)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(
        written.len() < 18,
        "the kill came too late to test anything"
    );
    for p in &written {
        // Whole case files only (a temporary one may be left; it is not a case).
        let name = p.file_name().unwrap().to_string_lossy();
        if !name.starts_with('.') {
            let r: CaseResult = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
            assert!(r.output.is_object());
        }
    }
    refused(
        &["atlas", "merge", d, "--out", out.to_str().unwrap()],
        &["incomplete", "missing"],
    );
    ok(&["atlas", "run", d, "--quiet"]);
    ok(&["atlas", "merge", d, "--out", out.to_str().unwrap()]);
    assert!(
        std::fs::read(&out).unwrap() == want,
        "resumed build differs"
    );
}

#[test]
fn queries_and_predict_agree_and_bad_input_is_refused() {
    let (dir, file) = reference();
    let f = file.to_str().unwrap();
    let q = ok(&[
        "atlas",
        "query",
        f,
        "--speed-mps",
        "2.2",
        "--angle-deg",
        "15",
        "--json",
    ]);
    let p = ok(&[
        "predict",
        "--config",
        CONFIG,
        "--atlas",
        f,
        "--speed-mps",
        "2.2",
        "--angle-deg",
        "15",
        "--json",
    ]);
    let mut q: serde_json::Value = serde_json::from_str(&q).unwrap();
    let mut p: serde_json::Value = serde_json::from_str(&p).unwrap();
    for v in [&mut q, &mut p] {
        v.as_object_mut().unwrap().remove("wall_time_s");
    }
    assert_eq!(q, p);
    assert_eq!(q["source"], "atlas");
    for k in [
        "peak_levitated_count",
        "cloud_top_at_peak_m",
        "scale_height_m",
        "max_height_m",
    ] {
        let sd = q[format!("{k}_stddev")].as_f64().unwrap();
        let spread = q["spread"][k].as_f64().unwrap();
        let e = q["interpolation_error"][k].as_f64().unwrap();
        assert!((sd - spread.hypot(e)).abs() <= 1e-12 * sd, "{k}");
        assert!(e > 0.0, "{k}: between nodes the interpolation error counts");
    }
    // The angle axis has no interior node: its interpolation error is unmeasured (null), and
    // the standard deviation between its nodes is the spread alone.
    let between: serde_json::Value =
        serde_json::from_str(&ok(&["atlas", "query", f, "--angle-deg", "7", "--json"])).unwrap();
    assert!(between["interpolation_error"]["peak_levitated_count"].is_null());
    assert_eq!(
        between["peak_levitated_count_stddev"],
        between["spread"]["peak_levitated_count"]
    );
    assert_eq!(q["touchdown_speed_mps"].as_f64().unwrap(), 2.2);
    // Outside the grid: the axis and its range.
    refused(
        &["atlas", "query", f, "--speed-mps", "3.2"],
        &["speed_mps = 3.2", "[1.5, 2.5]"],
    );
    refused(
        &["atlas", "query", f, "--angle-deg", "20"],
        &["angle_deg = 20", "[0, 15]"],
    );
    // A tilt within the grid's tolerance is answered at the edge; beyond it, refused.
    ok(&["atlas", "query", f, "--attitude", "0.99998,0.00611,0,0"]);
    refused(
        &["atlas", "query", f, "--attitude", "0.9962,0.0872,0,0"],
        &["tilt_deg", "[0, 0]"],
    );
    // Another configuration.
    refused(
        &[
            "predict",
            "--config",
            "tests/data/small_bed.yaml",
            "--atlas",
            f,
        ],
        &["built from configuration", "small_bed.yaml"],
    );
    // Damaged and truncated files, and something that is not an atlas.
    let bytes = std::fs::read(file).unwrap();
    let bad = dir.join("damaged.atlas");
    let mut flipped = bytes.clone();
    let k = flipped.len() - 100;
    flipped[k] ^= 0x10;
    std::fs::write(&bad, &flipped).unwrap();
    refused(
        &["atlas", "query", bad.to_str().unwrap()],
        &["damaged.atlas", "checksum"],
    );
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    refused(&["atlas", "query", bad.to_str().unwrap()], &["truncated"]);
    std::fs::write(&bad, b"hello").unwrap();
    refused(
        &["atlas", "validate", bad.to_str().unwrap()],
        &["not a lunar-dust atlas"],
    );
    refused(&["atlas", "query", "no/such.atlas"], &["no/such.atlas"]);
}

#[test]
fn merge_refuses_cases_of_another_plan_and_plans_do_not_mix() {
    let (dir, _) = reference();
    let other = tmp("foreign");
    let o = other.to_str().unwrap();
    ok(&[
        "atlas", "plan", "--config", CONFIG, "--grid", GRID, "--out", o,
    ]);
    // Every case copied from the reference, one of them from another configuration, one from
    // another program version.
    for e in std::fs::read_dir(dir.join("cases")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, other.join("cases").join(p.file_name().unwrap())).unwrap();
    }
    let plan = Plan::read(&other).unwrap();
    let edit = |i: usize, f: &dyn Fn(&mut CaseResult)| {
        let p = other
            .join("cases")
            .join(format!("{}.json", plan.cases[i].id));
        let mut r: CaseResult =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        f(&mut r);
        std::fs::write(&p, serde_json::to_string(&r).unwrap()).unwrap();
    };
    edit(4, &|r| r.config_hash = "0123456789abcdef".into());
    edit(7, &|r| r.program_version = "0.0.9".into());
    refused(
        &[
            "atlas",
            "merge",
            o,
            "--out",
            other.join("x.atlas").to_str().unwrap(),
        ],
        &[
            "do not belong",
            &plan.cases[4].id,
            "configuration 0123456789abcdef",
            &plan.cases[7].id,
            "0.0.9",
        ],
    );
    // A directory holding one plan refuses another.
    refused(
        &[
            "atlas",
            "plan",
            "--config",
            "tests/data/small_bed.yaml",
            "--grid",
            GRID,
            "--out",
            o,
        ],
        &["holds another plan"],
    );
    // A grid outside the configuration's limits, or with a bad axis, is refused at planning.
    let g = other.join("bad_grid.yaml");
    std::fs::write(&g, "speed_mps: [2, 1]\nangle_deg: [0]\nbed_seeds: [1]\n").unwrap();
    refused(
        &[
            "atlas",
            "plan",
            "--config",
            CONFIG,
            "--grid",
            g.to_str().unwrap(),
            "--out",
            other.join("p2").to_str().unwrap(),
        ],
        &["speed_mps", "increasing"],
    );
    std::fs::write(&g, "speed_mps: [2, 9]\nangle_deg: [0]\nbed_seeds: [1]\n").unwrap();
    refused(
        &[
            "atlas",
            "plan",
            "--config",
            CONFIG,
            "--grid",
            g.to_str().unwrap(),
            "--out",
            other.join("p3").to_str().unwrap(),
        ],
        &["touchdown.speed_mps"],
    );
    refused(&["atlas", "run", o, "--shard", "3/3"], &["0 <= K < N"]);
}

#[test]
fn the_grid_point_of_a_touchdown_uses_only_relative_azimuths() {
    let cfg = LandingConfig::load(&root().join(CONFIG)).unwrap();
    let none = Overrides::default();
    // A grid point's own touchdown maps back onto it.
    let (td, o) = case_touchdown(&cfg, &[2.0, 20.0, 10.0, 60.0, 1e5]);
    let p = touchdown_point(&cfg, &td, &o);
    for (a, b) in p.iter().zip([2.0, 20.0, 10.0, 60.0, 1e5]) {
        assert!((a - b).abs() < 1e-9, "{p:?}");
    }
    // Rotating the whole touchdown about the vertical, or mirroring it, changes nothing.
    let rotated = |deg: f64, mirror: bool| {
        let r = nalgebra::UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::z_axis(),
            deg.to_radians(),
        );
        let q = td.attitude();
        let (mut v, mut q) = (r * td.velocity_mps, r * q);
        if mirror {
            v.y = -v.y;
            q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q.w, -q.i, q.j, -q.k,
            ));
        }
        Touchdown {
            velocity_mps: v,
            attitude_wxyz: [q.w, q.i, q.j, q.k],
        }
    };
    for (deg, mirror) in [(90.0, false), (37.0, false), (-120.0, true), (0.0, true)] {
        let p2 = touchdown_point(&cfg, &rotated(deg, mirror), &none);
        for (a, b) in p.iter().zip(&p2) {
            assert!((a - b).abs() < 1e-9, "{deg} {mirror}: {p:?} vs {p2:?}");
        }
    }
}

/// Welch's t of two samples.
fn welch_t(a: &[f64], b: &[f64]) -> f64 {
    let m = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let v = |x: &[f64]| {
        let mu = m(x);
        x.iter().map(|y| (y - mu).powi(2)).sum::<f64>() / (x.len() - 1) as f64
    };
    (m(a) - m(b))
        / (v(a) / a.len() as f64 + v(b) / b.len() as f64)
            .sqrt()
            .max(1e-300)
}

#[test]
fn the_dem_depends_on_azimuths_only_through_their_difference() {
    // On the square trough, a quarter turn of the whole touchdown and its mirror image are
    // symmetries of the statistics (not of one bed): over bed seeds the outputs agree within
    // realization noise (|Welch t| < 3).
    let base = LandingConfig::load(&root().join(CONFIG)).unwrap();
    let seeds = [1u64, 2, 3];
    let tilted = |az: f64, rel: f64| {
        let mut c = base.clone();
        c.touchdown.azimuth_deg = az;
        case_touchdown(&c, &[2.0, 15.0, 10.0, rel, 1e5]).0
    };
    let cases = [tilted(0.0, 60.0), tilted(90.0, 60.0), tilted(0.0, -60.0)];
    let mut out = vec![Vec::new(); cases.len()];
    for &s in &seeds {
        let mut c = base.clone();
        c.bed.seed = s;
        let p = Predictor::new(c, &mut |_| {}).unwrap();
        for (k, td) in cases.iter().enumerate() {
            out[k].push(p.predict(td, &Overrides::default(), &mut |_| {}).unwrap());
        }
    }
    for key in [
        "peak_levitated_count",
        "cloud_top_at_peak_m",
        "scale_height_m",
    ] {
        let get = |k: usize| -> Vec<f64> {
            out[k]
                .iter()
                .map(|p| serde_json::to_value(p).unwrap()[key].as_f64().unwrap())
                .collect()
        };
        let (a, b, m) = (get(0), get(1), get(2));
        assert_ne!(
            a, b,
            "{key}: different touchdowns on one bed are different runs"
        );
        for (name, other) in [("quarter turn", &b), ("mirror", &m)] {
            let t = welch_t(&a, other);
            assert!(
                t.abs() < 3.0,
                "{key}, {name}: t = {t:.2} ({a:?} vs {other:?})"
            );
        }
    }
}

/// The shipped atlas is the one `config/node.yaml` points at: built from
/// `config/paper_disc.yaml` over the grid of `config/atlas_paper.yaml` by this version, and it
/// answers inside its grid (and refuses outside, naming the axis). The check is a plan of the
/// grid file in a scratch directory: its cases must be the atlas's, one for one.
#[test]
fn the_shipped_atlas_is_built_from_the_shipped_configuration_and_grid() {
    let atlas = "data/atlas/paper_disc.atlas";
    let node = lunar_dust::ros::config::NodeConfig::load(&root().join("config/node.yaml")).unwrap();
    assert!(
        node.atlas.as_ref().is_some_and(|a| a.ends_with(atlas)),
        "config/node.yaml does not point at {atlas}"
    );
    let q = ok(&[
        "atlas",
        "query",
        atlas,
        "--speed-mps",
        "2.2",
        "--angle-deg",
        "12",
        "--json",
    ]);
    let a: serde_json::Value = serde_json::from_str(&q).unwrap();
    assert_eq!(a["source"], "atlas");
    assert!(a["cloud_top_at_peak_m"].as_f64().unwrap() > 0.0);
    assert!(a["cloud_top_at_peak_m_stddev"].as_f64().unwrap() > 0.0);
    refused(
        &[
            "atlas",
            "query",
            atlas,
            "--speed-mps",
            "3.4",
            "--angle-deg",
            "12",
        ],
        &["speed_mps", "3"],
    );
    // The atlas's header names the grid it was built over; a fresh plan of the shipped grid
    // file must have the same cases (configuration hash, axes, realizations).
    let dir = tmp("shipped-plan");
    ok(&[
        "atlas",
        "plan",
        "--config",
        "config/paper_disc.yaml",
        "--grid",
        "config/atlas_paper.yaml",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    let shipped = lunar_dust::atlas::Atlas::load(&root().join(atlas)).unwrap();
    let header = serde_json::to_value(&shipped.header).unwrap();
    for key in ["config_hash", "axes", "realizations", "program_version"] {
        assert_eq!(
            plan[key], header[key],
            "{key}: the shipped atlas is stale, rebuild it (docs/atlas.md)"
        );
    }
    assert!(
        header["metadata"]["bed_bias"].is_string(),
        "the bed's bias is noted"
    );
}

/// The blown-bed atlas over the tiny bed (`tests/data/atlas_tiny_blown_grid.yaml`), built once
/// for the tests of this file.
fn blown() -> &'static (PathBuf, PathBuf) {
    static R: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    R.get_or_init(|| build("blown", "tests/data/atlas_tiny_blown_grid.yaml"))
}

/// A blown-bed atlas holds the crater and the touchdown against the engine's cut-off altitude:
/// a case is the blown-bed prediction of the plume configuration's descent cut there (run
/// here directly); a node answers its realizations' mean; halfway between two cut-offs the
/// answer is the mean of the two nodes (linear along the axis); a query must give the cut-off,
/// inside the axis; a grid without its plume configuration, or cut above the descent's start,
/// is refused.
#[test]
fn a_blown_bed_atlas_holds_the_crater_against_the_cut_off_altitude() {
    use lunar_dust::atlas::landing::{CUTOFF_AXIS, cutoff_descent};
    use lunar_dust::plume::config::PlumeConfig;
    use lunar_dust::predict::blown::predict_blown_with;
    let (dir, file) = blown();
    let atlas = Atlas::load(file).unwrap();
    assert!(atlas.has_cutoff_axis());
    let plan = Plan::read(dir).unwrap();
    let cases = plan.gather(dir).unwrap();
    let cfg = atlas.landing_config().unwrap();
    let plume = PlumeConfig::load(&root().join("tests/data/plume_change4_bed.yaml")).unwrap();
    assert_eq!(
        atlas.plume_config_hash(),
        Some(lunar_dust::atlas::landing::plume_hash(&plume).as_str())
    );

    // Case 0 (seed 1, 0.9 m/s, cut at 0.8 m) is the blown-bed prediction of that descent.
    let c0 = &plan.cases[0];
    assert_eq!((c0.point[0], c0.point[5], c0.realization), (0.9, 0.8, 0));
    let mut landing = LandingConfig::load(&root().join(CONFIG)).unwrap();
    landing.bed.seed = 1;
    let predictor = Predictor::new(landing, &mut |_| {}).unwrap();
    let (td, _) = case_touchdown(&cfg, &c0.point);
    let samples = cutoff_descent(&plume, 0.8).unwrap();
    let b = predict_blown_with(&predictor, &plume, &samples, Some(&td), &mut |_| {}).unwrap();
    let out = &cases[0].output;
    assert_eq!(out["crater_depth_m"].as_f64(), Some(b.crater_depth_m));
    assert_eq!(
        out["grains_handed_off"].as_u64(),
        Some(b.grains_handed_off as u64)
    );
    assert_eq!(
        out["peak_levitated_count"].as_u64(),
        Some(b.touchdown.peak_levitated_count as u64)
    );
    assert_eq!(
        out["unblown"]["cloud_top_at_peak_m"].as_f64(),
        Some(b.touchdown_unblown.cloud_top_at_peak_m)
    );

    // Nodes answer their realizations' mean; halfway between cut-offs, the nodes' mean.
    let keys = [
        "crater_depth_m",
        "peak_levitated_count",
        "unblown.peak_levitated_count",
        "cloud_top_at_peak_m",
    ];
    let node_mean = |node: usize, key: &str| -> f64 {
        let v: Vec<f64> = plan
            .cases
            .iter()
            .zip(&cases)
            .filter(|(c, _)| c.node == node)
            .map(|(_, r)| {
                lunar_dust::atlas::layout::get(&r.output, key)
                    .and_then(serde_json::Value::as_f64)
                    .unwrap()
            })
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let none = Overrides::default();
    let level = |speed: f64| Touchdown {
        velocity_mps: lunar_dust::dem::Vec3::new(0.0, 0.0, -speed),
        attitude_wxyz: common::LEVEL,
    };
    for key in keys {
        let j = atlas.scalar_index(key).unwrap();
        // Nodes in grid order: (0.9, 0.8), (0.9, 1.6), (2.1, 0.8), (2.1, 1.6).
        for (node, speed, cut) in [(0, 0.9, 0.8), (1, 0.9, 1.6), (2, 2.1, 0.8), (3, 2.1, 1.6)] {
            let a = atlas
                .answer_touchdown(&cfg, &level(speed), &none, Some(cut))
                .unwrap();
            assert_eq!(a.mean[j], node_mean(node, key), "{key} at node {node}");
        }
        let mid = atlas
            .answer_touchdown(&cfg, &level(0.9), &none, Some(1.2))
            .unwrap();
        let want = 0.5 * (node_mean(0, key) + node_mean(1, key));
        assert!(
            (mid.mean[j] - want).abs() <= 1e-12 * want.abs().max(1e-12),
            "{key}: {} against {want}",
            mid.mean[j]
        );
    }

    // A query names the cut-off, inside the axis.
    let f = file.to_str().unwrap();
    refused(&["atlas", "query", f, "--speed-mps", "2"], &[CUTOFF_AXIS]);
    refused(
        &[
            "atlas",
            "query",
            f,
            "--speed-mps",
            "2",
            "--cutoff-altitude-m",
            "2.5",
        ],
        &[CUTOFF_AXIS, "2.5"],
    );
    let q = ok(&[
        "atlas",
        "query",
        f,
        "--speed-mps",
        "0.9",
        "--cutoff-altitude-m",
        "1.2",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&q).unwrap();
    let j = atlas.scalar_index("crater_depth_m").unwrap();
    let mid = atlas
        .answer_touchdown(&cfg, &level(0.9), &none, Some(1.2))
        .unwrap();
    assert_eq!(v["crater_depth_m"].as_f64(), Some(mid.mean[j]));
    assert!(v["crater_depth_m_stddev"].as_f64().is_some());

    // Grids that cannot make a blown-bed atlas.
    let bad = tmp("blown-bad");
    std::fs::create_dir_all(&bad).unwrap();
    let text = std::fs::read_to_string(root().join("tests/data/atlas_tiny_blown_grid.yaml"))
        .unwrap()
        .replace(
            "plume_config: plume_change4_bed.yaml",
            &format!(
                "plume_config: {}",
                root().join("tests/data/plume_change4_bed.yaml").display()
            ),
        );
    for (name, grid, needles) in [
        (
            "no-plume",
            text.lines()
                .filter(|l| !l.starts_with("plume_config"))
                .collect::<Vec<_>>()
                .join("\n"),
            vec!["cutoff_altitude_m", "plume_config"],
        ),
        (
            "above-start",
            text.replace("[0.8, 1.6]", "[0.8, 25.0]"),
            vec!["cutoff_altitude_m = 25", "start_altitude_m"],
        ),
    ] {
        let g = bad.join(format!("{name}.yaml"));
        std::fs::write(&g, grid).unwrap();
        refused(
            &[
                "atlas",
                "plan",
                "--config",
                CONFIG,
                "--grid",
                g.to_str().unwrap(),
                "--out",
                bad.join(name).to_str().unwrap(),
            ],
            &needles,
        );
    }
}

/// The node's side of a blown-bed atlas: loaded only on the blown-bed path with the plume
/// configuration it was built from; it answers a touchdown with the engine cut at the
/// descent's newest powered instant, and its crater is the atlas's; before any thrust it has
/// no answer (the DEM answers). A replay of a sample bag answers from it once the engine's cut
/// is inside the axis (DEM answers above), and each crater is then the atlas's at that cut.
#[test]
fn the_node_answers_the_crater_from_a_blown_bed_atlas() {
    use lunar_dust::plume::config::PlumeConfig;
    use lunar_dust::plume::descent::DescentSample;
    use lunar_dust::ros::config::NodeConfig;
    use lunar_dust::ros::gate::AtlasPath;
    use lunar_dust::ros::input::Candidate;
    use lunar_dust::ros::msgs::{CraterPrediction, Quaternion, Time, Vector3};
    let (_, file) = blown();
    let landing = LandingConfig::load(&root().join(CONFIG)).unwrap();
    let plume = PlumeConfig::load(&root().join("tests/data/plume_change4_bed.yaml")).unwrap();
    let apollo = PlumeConfig::load(&root().join("config/plume_apollo_lm.yaml")).unwrap();
    let e = AtlasPath::load(file, &landing, "t", None).err().unwrap();
    assert!(e.contains("plume_with_bed"), "{e}");
    let e = AtlasPath::load(file, &landing, "t", Some(&apollo))
        .err()
        .unwrap();
    assert!(e.contains("plume configuration"), "{e}");
    let path = AtlasPath::load(file, &landing, "t", Some(&plume)).unwrap();
    let v = Vector3 {
        x: 0.0,
        y: 0.0,
        z: -2.0,
    };
    let q = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
    let job = Candidate {
        touchdown: Touchdown {
            velocity_mps: lunar_dust::dem::Vec3::new(0.0, 0.0, -2.0),
            attitude_wxyz: common::LEVEL,
        },
        stamp: Time { sec: 7, nanosec: 0 },
        velocity: v,
        attitude: q,
    };
    let step = |t: f64, h: f64, thrust: f64| DescentSample {
        time_s: t,
        duration_s: 0.05,
        altitude_m: h,
        thrust_n: thrust,
        attitude: nalgebra::UnitQuaternion::identity(),
    };
    // Powered down to 1.3 m, then the engine off: the cut is at 1.3 m.
    let descent = [
        step(0.0, 1.4, 1944.0),
        step(0.05, 1.3, 1944.0),
        step(0.1, 1.2, 0.0),
    ];
    let e = path.answer_blown(&job, None, "surface").err().unwrap();
    assert!(e.contains("no thrust yet"), "{e}");
    let (outcome, crater) = path.answer_blown(&job, Some(&descent), "surface").unwrap();
    let crater = crater.expect("a crater");
    let cfg = path.atlas().landing_config().unwrap();
    let a = path
        .atlas()
        .answer_touchdown(&cfg, &job.touchdown, &Overrides::default(), Some(1.3))
        .unwrap();
    let at = |k: &str| a.mean[path.atlas().scalar_index(k).unwrap()];
    assert_eq!(crater.source, CraterPrediction::SOURCE_ATLAS);
    assert_eq!(crater.cutoff_altitude_m, 1.3);
    assert_eq!(crater.crater_depth_m, at("crater_depth_m"));
    assert_eq!(crater.crater_radius_m, at("crater_radius_m"));
    assert_eq!(
        crater.cloud_top_at_peak_m_unblown,
        at("unblown.cloud_top_at_peak_m")
    );
    assert_eq!(crater.header.stamp, job.stamp);
    let p = outcome.prediction.unwrap();
    assert_eq!(p.cloud_top_at_peak_m, at("cloud_top_at_peak_m"));

    // The replay: DEM answers while the cut is above the axis, the atlas's below.
    let mut node = NodeConfig::load(&root().join("tests/data/node_tiny_bed.yaml")).unwrap();
    node.plume_config = Some(root().join("tests/data/plume_change4_bed.yaml"));
    node.atlas = Some(file.clone());
    node.refine_with_dem = false;
    let predictor = Predictor::new(landing, &mut |_| {}).unwrap();
    let bag = root().join("bags/descent-vertical-2mps.mcap");
    let r = lunar_dust::bag::replay::ReplayPlan::open(&bag, &node, &[])
        .unwrap()
        .run(
            &tmp("blown-replay").with_extension("mcap"),
            &predictor,
            &mut |_| {},
        )
        .unwrap();
    let sources: Vec<u8> = r.craters.iter().map(|c| c.message.source).collect();
    assert!(
        sources.contains(&CraterPrediction::SOURCE_DEM)
            && sources.contains(&CraterPrediction::SOURCE_ATLAS),
        "{sources:?}"
    );
    for c in &r.craters {
        let m = &c.message;
        if m.source == CraterPrediction::SOURCE_ATLAS {
            assert!(m.cutoff_altitude_m <= 1.6, "{}", m.cutoff_altitude_m);
            let td = Touchdown {
                velocity_mps: lunar_dust::dem::Vec3::new(
                    m.touchdown_velocity.x,
                    m.touchdown_velocity.y,
                    m.touchdown_velocity.z,
                ),
                attitude_wxyz: [m.attitude.w, m.attitude.x, m.attitude.y, m.attitude.z],
            };
            let a = path
                .atlas()
                .answer_touchdown(&cfg, &td, &Overrides::default(), Some(m.cutoff_altitude_m))
                .unwrap();
            assert_eq!(m.crater_depth_m, at_of(&path, &a, "crater_depth_m"));
        } else {
            // Outside the atlas: the cut above its axis, or the touchdown outside its speeds.
            let v = &m.touchdown_velocity;
            let speed = (v.x * v.x + v.y * v.y + v.z * v.z).sqrt();
            assert!(
                m.cutoff_altitude_m > 1.6 || !(0.9..=2.1).contains(&speed),
                "{} m, {speed} m/s",
                m.cutoff_altitude_m
            );
        }
    }
}

fn at_of(path: &lunar_dust::ros::gate::AtlasPath, a: &lunar_dust::atlas::Answer, k: &str) -> f64 {
    a.mean[path.atlas().scalar_index(k).unwrap()]
}
