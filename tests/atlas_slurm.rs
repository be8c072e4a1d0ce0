//! The atlas built through Slurm is byte for byte the atlas built locally: the same plan run
//! by `atlas run` on this machine, and by scripts/slurm/submit_atlas.sh on a real one-node
//! Slurm cluster (a job array, one shard per task, then a merge job held until every task
//! has succeeded), inside a loopback-only network namespace.

#[allow(dead_code)]
mod netns;
mod slurm;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Array tasks: more than the node's two CPUs, so tasks also wait for a free CPU.
const SHARDS: u32 = 3;

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs lunar-dust from the repository's root, and fails the test unless it succeeds.
fn lunar_dust<S: AsRef<OsStr>>(args: &[S]) {
    let shown: Vec<_> = args.iter().map(|a| a.as_ref().to_string_lossy()).collect();
    let o = Command::new(env!("CARGO_BIN_EXE_lunar-dust"))
        .args(args)
        .current_dir(manifest_dir())
        .output()
        .expect("runs lunar-dust");
    assert!(
        o.status.success(),
        "lunar-dust {} failed ({}):\n{}{}",
        shown.join(" "),
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every file of the jobs' log folder, for a failure's message.
fn job_logs(dir: &Path) -> String {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).unwrap_or_else(|e| format!("({e})"));
            format!("--- {}:\n{text}\n", f.display())
        })
        .collect()
}

#[test]
fn atlas_built_through_slurm_equals_the_local_build() {
    // Outside the namespace too, so that a machine without Slurm is told what to install.
    slurm::require_installed();
    if !netns::enter("atlas_built_through_slurm_equals_the_local_build") {
        return;
    }
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("atlas-slurm-{}", std::process::id()));
    if root.exists() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    let local = root.join("local");
    let batch = root.join("slurm");
    std::fs::create_dir_all(&root).unwrap();
    for dir in [&local, &batch] {
        lunar_dust(&[
            OsStr::new("atlas"),
            OsStr::new("plan"),
            OsStr::new("--config"),
            OsStr::new("tests/data/node_tiny.yaml"),
            OsStr::new("--grid"),
            OsStr::new("tests/data/atlas_tiny_grid.yaml"),
            OsStr::new("--out"),
            dir.as_os_str(),
        ]);
    }

    let t = Instant::now();
    let local_atlas = root.join("local.atlas");
    lunar_dust(&[OsStr::new("atlas"), OsStr::new("run"), local.as_os_str()]);
    lunar_dust(&[
        OsStr::new("atlas"),
        OsStr::new("merge"),
        local.as_os_str(),
        OsStr::new("--out"),
        local_atlas.as_os_str(),
    ]);
    let local_time = t.elapsed();

    let cluster = slurm::Cluster::start("atlas");
    let slurm_atlas = root.join("slurm.atlas");
    let t = Instant::now();
    // The jobs get LUNAR_DUST (and SLURM_CONF) through sbatch's default --export=ALL.
    let o = cluster
        .command(manifest_dir().join("scripts/slurm/submit_atlas.sh"))
        .arg(&batch)
        .arg(SHARDS.to_string())
        .arg(&slurm_atlas)
        .env("LUNAR_DUST", env!("CARGO_BIN_EXE_lunar-dust"))
        .current_dir(manifest_dir())
        .output()
        .expect("runs scripts/slurm/submit_atlas.sh");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        cluster.fail(&format!(
            "submit_atlas.sh failed ({}):\n{stdout}{stderr}",
            o.status
        ));
    }
    let ids: Vec<&str> = stdout.split_whitespace().collect();
    let [array, merge] = ids[..] else {
        cluster.fail(&format!(
            "submit_atlas.sh printed {stdout:?}, not \"ARRAY_ID MERGE_ID\""
        ));
    };
    // The tasks share two CPUs with nothing else: a generous multiple of the local build.
    let timeout = Duration::from_secs(120) + local_time * 5;
    cluster.wait_for(&[array, merge], timeout);
    let slurm_time = t.elapsed();

    let logs = batch.join("slurm-logs");
    let tasks = cluster.jobs(array);
    let mut seen: Vec<u32> = tasks.iter().filter_map(|j| j.array_task).collect();
    seen.sort_unstable();
    let merged = cluster.jobs(merge);
    let all_ok = seen == (0..SHARDS).collect::<Vec<_>>()
        && tasks.len() == SHARDS as usize
        && tasks.iter().all(slurm::Job::succeeded)
        && merged.len() == 1
        && merged[0].succeeded();
    if !all_ok {
        let lines: Vec<&str> = tasks
            .iter()
            .chain(&merged)
            .map(|j| j.raw.as_str())
            .collect();
        cluster.fail(&format!(
            "every array task and the merge must end COMPLETED with exit code 0:\n{}\n{}",
            lines.join("\n"),
            job_logs(&logs)
        ));
    }
    eprintln!(
        "atlas: local run + merge {:.1} s; through Slurm ({SHARDS} tasks + merge) {:.1} s \
         from submission, the node idle {:.2} s after munged started",
        local_time.as_secs_f64(),
        slurm_time.as_secs_f64(),
        cluster.started_in.as_secs_f64()
    );
    drop(cluster);

    let a = std::fs::read(&local_atlas).expect("the local atlas");
    let b = std::fs::read(&slurm_atlas).expect("the atlas merged by the Slurm job");
    if a != b {
        let at = a.iter().zip(&b).position(|(x, y)| x != y);
        panic!(
            "the atlas built through Slurm differs from the local one ({} and {} bytes, first \
             difference at byte {}); kept in {}",
            a.len(),
            b.len(),
            at.map_or("(one is a prefix of the other)".into(), |i| i.to_string()),
            root.display()
        );
    }
    std::fs::remove_dir_all(&root).unwrap();
}
