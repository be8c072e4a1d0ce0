//! The command line's parsing and its errors: flags take the forms the help shows, and a bad
//! value is named before any bed is loaded.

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
fn every_subcommand_has_help() {
    let o = lunar_dust(&["--help"]);
    let top = String::from_utf8_lossy(&o.stdout).into_owned();
    for sub in [
        "predict",
        "sweep",
        "triaxial",
        "calibrate",
        "bench",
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
