//! A calibration grid run through Slurm gives the local grid's table: the grid's points run by
//! scripts/slurm/calibrate.sbatch as the tasks of a job array on a real one-node Slurm
//! cluster (inside a loopback-only network namespace), then fitted by `calibrate` over the
//! shards' store, equal row for row to the same grid run locally.

#[allow(dead_code)]
mod netns;
mod slurm;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Array tasks: one per grid point.
const SHARDS: u32 = 2;

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The grid every run shares: two points of the reduced specimen, sheared to 1.5 %.
fn grid_args() -> Vec<&'static str> {
    vec![
        "--config",
        "tests/data/triaxial_small_short.yaml",
        "--mu",
        "0.3",
        "--mu-r",
        "0,0.2",
        "--landing-config",
        "config/paper_disc.yaml",
    ]
}

/// Runs lunar-dust calibrate from the repository's root with the shared specimen cache and
/// returns its standard output; fails the test unless it succeeds.
fn calibrate<S: AsRef<OsStr>>(extra: &[S], cache: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .arg("calibrate")
        .args(grid_args())
        .args(extra)
        .env("LUNAR_DUST_CACHE", cache)
        .current_dir(manifest_dir())
        .output()
        .expect("runs lunar-dust");
    assert!(
        o.status.success(),
        "lunar-dust calibrate failed ({}):\n{}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The rows of a `--json` table, without the wall times (which differ between runs).
fn rows(json: &str) -> Vec<serde_json::Value> {
    let mut v: Vec<serde_json::Value> = serde_json::from_str(json).expect("JSON rows");
    for r in &mut v {
        r.as_object_mut()
            .expect("a row is an object")
            .remove("wall_s");
    }
    v
}

#[test]
fn a_calibration_through_slurm_equals_the_local_one() {
    slurm::require_installed();
    if !netns::enter("a_calibration_through_slurm_equals_the_local_one") {
        return;
    }
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    // The specimen cache tests/triaxial.rs uses (the same specimen).
    let cache = tmp.join("triaxial-cache");
    let root = tmp.join(format!("calibrate-slurm-{}", std::process::id()));
    if root.exists() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    let (local, batch) = (root.join("local"), root.join("slurm"));
    std::fs::create_dir_all(batch.join("slurm-logs")).unwrap();
    let local_fit = root.join("local.yaml");
    let local_rows = rows(&calibrate(
        &[
            OsStr::new("--json"),
            OsStr::new("--quiet"),
            OsStr::new("--out-dir"),
            local.as_os_str(),
            OsStr::new("--out-config"),
            local_fit.as_os_str(),
        ],
        &cache,
    ));
    assert_eq!(local_rows.len(), 2);

    let cluster = slurm::Cluster::start("calibrate");
    let o = cluster
        .command("sbatch")
        .arg("--parsable")
        .arg(format!("--array=0-{}", SHARDS - 1))
        .arg(format!(
            "--output={}/%A_%a.out",
            batch.join("slurm-logs").display()
        ))
        .arg(manifest_dir().join("scripts/slurm/calibrate.sbatch"))
        .arg(&batch)
        .args(grid_args())
        .env("LUNAR_DUST", env!("CARGO_BIN_EXE_lunar-dust"))
        .env("LUNAR_DUST_CACHE", &cache)
        .current_dir(manifest_dir())
        .output()
        .expect("runs sbatch");
    let out = String::from_utf8_lossy(&o.stdout);
    if !o.status.success() {
        cluster.fail(&format!(
            "sbatch failed ({}): {out}{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    let array = out.trim().split(';').next().unwrap_or_default().to_string();
    cluster.wait_for(&[&array], Duration::from_secs(600));
    let tasks = cluster.jobs(&array);
    let mut seen: Vec<u32> = tasks.iter().filter_map(|j| j.array_task).collect();
    seen.sort_unstable();
    if seen != (0..SHARDS).collect::<Vec<_>>() || !tasks.iter().all(slurm::Job::succeeded) {
        let lines: Vec<&str> = tasks.iter().map(|j| j.raw.as_str()).collect();
        let logs: String = std::fs::read_dir(batch.join("slurm-logs"))
            .map(|r| {
                r.filter_map(|e| e.ok())
                    .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
                    .collect()
            })
            .unwrap_or_default();
        cluster.fail(&format!(
            "every array task must end COMPLETED with exit code 0:\n{}\n{logs}",
            lines.join("\n")
        ));
    }
    drop(cluster);
    assert_eq!(
        std::fs::read_dir(batch.join("points")).unwrap().count(),
        2,
        "the shards' points"
    );
    // The fit over the shards' store runs nothing again and gives the local table.
    let slurm_fit = root.join("slurm.yaml");
    let slurm_rows = rows(&calibrate(
        &[
            OsStr::new("--json"),
            OsStr::new("--quiet"),
            OsStr::new("--jobs"),
            OsStr::new("1"),
            OsStr::new("--out-dir"),
            batch.as_os_str(),
            OsStr::new("--out-config"),
            slurm_fit.as_os_str(),
        ],
        &cache,
    ));
    assert_eq!(slurm_rows, local_rows);
    assert_eq!(
        std::fs::read_to_string(&slurm_fit).unwrap(),
        std::fs::read_to_string(&local_fit).unwrap()
    );
    std::fs::remove_dir_all(&root).unwrap();
}
