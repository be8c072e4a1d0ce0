//! Running a shard of a plan: the pending cases of the shard, grouped by realization (what a
//! realization's cases share, a settled bed, is prepared once), several at a time.

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use super::{CaseResult, Plan, Shard, StudyError, case_path};

/// Runs the cases of one kind of study.
pub trait Runner: Sync {
    /// What a realization's cases share (a settled bed, ...).
    type Shared: Sync;

    /// Prepares realization `realization` of `plan` for `threads_per_case` threads per case.
    fn prepare(
        &self,
        plan: &Plan,
        realization: usize,
        threads_per_case: usize,
    ) -> Result<Self::Shared, String>;

    /// Runs one case; the output is written as the case's result.
    fn run(
        &self,
        plan: &Plan,
        shared: &Self::Shared,
        case: &super::Case,
    ) -> Result<serde_json::Value, String>;
}

/// What a shard's run reports.
#[derive(Clone, Debug)]
pub enum ShardProgress {
    /// Before anything runs: the shard's cases and how many are already done.
    Start {
        /// Cases of the shard.
        cases: usize,
        /// Of which already written.
        done: usize,
    },
    /// A realization is being prepared.
    Preparing {
        /// Its index.
        realization: usize,
    },
    /// A case finished (or failed).
    Finished {
        /// Its id.
        id: String,
        /// Whether it succeeded.
        ok: bool,
        /// Its wall time, s.
        wall_s: f64,
    },
}

/// How many cases run at once and how many threads each gets: `jobs` (default: one per core)
/// clamped to the number of cases, and the cores shared out among them (at least one each).
/// Cases run side by side rather than one after another on all cores because one landing
/// keeps several threads only partly busy; the answers do not depend on the split, since the
/// engine is bit-identical at any thread count.
pub fn sweep_schedule(cases: usize, jobs: Option<usize>, cores: usize) -> (usize, usize) {
    let jobs = jobs.unwrap_or(cores).clamp(1, cases.max(1));
    (jobs, (cores / jobs).max(1))
}

/// Runs the pending cases of `shard` of the plan in `dir`, `jobs` at a time, each case on
/// `threads_per_case` threads. Each finished case is written atomically. Failed cases are
/// reported at the end (the others are written); a rerun retries them.
pub fn run_shard<R: Runner>(
    dir: &Path,
    plan: &Plan,
    runner: &R,
    shard: Shard,
    jobs: usize,
    threads_per_case: usize,
    progress: &(dyn Fn(ShardProgress) + Sync),
) -> Result<usize, StudyError> {
    let mine: Vec<usize> = (0..plan.cases.len())
        .filter(|&i| Plan::in_shard(i, shard))
        .collect();
    let pending: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&i| !case_path(dir, &plan.cases[i].id).exists())
        .collect();
    progress(ShardProgress::Start {
        cases: mine.len(),
        done: mine.len() - pending.len(),
    });
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let mut ran = 0;
    for realization in 0..plan.realizations.len() {
        let todo: Vec<usize> = pending
            .iter()
            .copied()
            .filter(|&i| plan.cases[i].realization == realization)
            .collect();
        if todo.is_empty() {
            continue;
        }
        progress(ShardProgress::Preparing { realization });
        let shared = match runner.prepare(plan, realization, threads_per_case) {
            Ok(s) => s,
            Err(e) => {
                let mut f = failures.lock().unwrap_or_else(|p| p.into_inner());
                for &i in &todo {
                    f.push(format!(
                        "{}: realization {realization}: {e}",
                        plan.cases[i].id
                    ));
                }
                continue;
            }
        };
        let next = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..jobs.clamp(1, todo.len()) {
                s.spawn(|| {
                    loop {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        let Some(&i) = todo.get(k) else { break };
                        let case = &plan.cases[i];
                        let t = Instant::now();
                        let r = runner.run(plan, &shared, case).and_then(|output| {
                            let result = CaseResult {
                                id: case.id.clone(),
                                config_hash: plan.config_hash.clone(),
                                program_version: plan.program_version.clone(),
                                output,
                                wall_s: t.elapsed().as_secs_f64(),
                            };
                            let path = case_path(dir, &case.id);
                            let text = serde_json::to_string(&result).map_err(|e| e.to_string())?;
                            crate::fsutil::write_atomic(&path, text.as_bytes())
                                .map_err(|e| format!("{}: {e}", path.display()))
                        });
                        let ok = r.is_ok();
                        if let Err(e) = r {
                            failures
                                .lock()
                                .unwrap_or_else(|p| p.into_inner())
                                .push(format!("{}: {e}", case.id));
                        }
                        progress(ShardProgress::Finished {
                            id: case.id.clone(),
                            ok,
                            wall_s: t.elapsed().as_secs_f64(),
                        });
                    }
                });
            }
        });
        ran += todo.len();
    }
    let failures = failures.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(first) = failures.first() {
        return Err(StudyError::Failed {
            failed: failures.len(),
            first: first.clone(),
        });
    }
    Ok(ran)
}
