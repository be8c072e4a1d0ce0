//! The calibration grid: its points (compaction friction outer, then kn, μ, μr), the runs of
//! one shard of them, `jobs` at a time, and the store that lets a shard's finished points be
//! found by the others and by the merge.
//!
//! A point's result is kept as `DIR/points/<point>.json` (written atomically) with the
//! fingerprint of the configuration it ran; a later call over the same directory takes it
//! instead of running the point again, unless the configuration changed. Shards split the
//! points the way the atlas splits its cases ([`Shard`]: point i belongs to shard i mod N), so
//! N Slurm tasks of `calibrate --shard K/N --out-dir DIR` followed by one `calibrate --out-dir
//! DIR` over the whole grid give the table and the fit (`scripts/slurm/calibrate.sbatch`).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};

use super::{Calibration, CalibrationRow, FailedPoint, TriaxialOverrides, with_overrides};
use crate::config::triaxial::MembraneModel;
use crate::config::{ConfigError, TriaxialConfig};
use crate::scenario::bed::fnv1a;
use crate::scenario::triaxial::{self, TriaxialProgress, TriaxialRun};
use crate::study::Shard;

/// The axes of a calibration and its membrane.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationGrid {
    /// Compaction friction values (`preparation.compaction_friction`): the specimen's packing
    /// density, each value its own compacted specimen.
    pub compaction_friction: Vec<f64>,
    /// kn = ks values, N/m.
    pub kn: Vec<f64>,
    /// μ values.
    pub mu: Vec<f64>,
    /// μr values.
    pub mu_r: Vec<f64>,
    /// The membrane every run uses.
    pub membrane: MembraneModel,
}

/// One point of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// The compaction friction that made the specimen.
    pub compaction_friction: f64,
    /// kn = ks, N/m.
    pub kn: f64,
    /// μ.
    pub mu: f64,
    /// μr.
    pub mu_r: f64,
}

impl std::fmt::Display for GridPoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "compaction friction {}, kn = {:e}, mu = {}, mu_r = {}",
            self.compaction_friction, self.kn, self.mu, self.mu_r
        )
    }
}

impl GridPoint {
    /// The point's file name in the store (without the directory).
    fn file_name(&self, membrane: MembraneModel) -> String {
        format!(
            "cf{}_kn{:.4e}_mu{}_mur{}_{}.json",
            self.compaction_friction,
            self.kn,
            self.mu,
            self.mu_r,
            membrane.as_str()
        )
    }
}

impl CalibrationGrid {
    /// Every point, compaction friction outer, then kn, μ, μr inner.
    pub fn points(&self) -> Vec<GridPoint> {
        let mut out = Vec::new();
        for &compaction_friction in &self.compaction_friction {
            for &kn in &self.kn {
                for &mu in &self.mu {
                    for &mu_r in &self.mu_r {
                        out.push(GridPoint {
                            compaction_friction,
                            kn,
                            mu,
                            mu_r,
                        });
                    }
                }
            }
        }
        out
    }

    /// The run configuration of point `p`, checked.
    pub fn config(
        &self,
        base: &TriaxialConfig,
        p: &GridPoint,
    ) -> Result<TriaxialConfig, ConfigError> {
        with_overrides(
            base,
            &TriaxialOverrides {
                kn_n_per_m: Some(p.kn),
                mu: Some(p.mu),
                mu_r: Some(p.mu_r),
                membrane: Some(self.membrane),
                confining_kpa: None,
                compaction_friction: Some(p.compaction_friction),
            },
        )
    }
}

/// What the store keeps of a finished point.
#[derive(Serialize, Deserialize)]
struct StoredPoint {
    /// [`run_fingerprint`] of the configuration that ran.
    fingerprint: String,
    /// The row it gave (for readers of the file; a later call derives it from the run).
    row: CalibrationRow,
    run: TriaxialRun,
}

/// A run configuration's fingerprint: everything but the threads and the cache directory,
/// which do not change its results.
fn run_fingerprint(cfg: &TriaxialConfig) -> String {
    let key = TriaxialConfig {
        threads: 0,
        cache_dir: None,
        ..cfg.clone()
    };
    format!(
        "{:016x}",
        fnv1a(&serde_json::to_vec(&key).expect("config serialises"))
    )
}

fn stored(path: &Path, fingerprint: &str) -> Option<StoredPoint> {
    let text = std::fs::read_to_string(path).ok()?;
    match serde_json::from_str::<StoredPoint>(&text) {
        Ok(s) if s.fingerprint == fingerprint => Some(s),
        Ok(_) => {
            tracing::info!(
                "{}: made by another configuration; running it again",
                path.display()
            );
            None
        }
        Err(e) => {
            tracing::warn!("{}: unreadable ({e}); running it again", path.display());
            None
        }
    }
}

/// `dir/points`.
pub fn points_dir(dir: &Path) -> PathBuf {
    dir.join("points")
}

/// Runs the points of `shard` (those not already in `store`, when given), `jobs` at a time,
/// each with `base.threads` threads (0: the cores shared among the jobs), and returns the
/// shard's calibration. The compacted specimen is made (or read) once, before the runs (not at
/// all when the store holds every point). A
/// point whose run fails is recorded in [`Calibration::failed`] and the others go on; it is
/// an error only if every point fails. `progress` gets (point index in the shard, points in
/// the shard, progress).
pub fn run_grid(
    base: &TriaxialConfig,
    grid: &CalibrationGrid,
    shard: Shard,
    jobs: usize,
    store: Option<&Path>,
    progress: &(dyn Fn(usize, usize, TriaxialProgress) + Sync),
) -> anyhow::Result<Calibration> {
    super::check_grid(base, grid)?;
    let points: Vec<GridPoint> = grid
        .points()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % shard.count == shard.index)
        .map(|(_, p)| p)
        .collect();
    let total = points.len();
    anyhow::ensure!(
        total > 0,
        "shard {}/{} has no grid point",
        shard.index,
        shard.count
    );
    if let Some(dir) = store {
        std::fs::create_dir_all(points_dir(dir))
            .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", points_dir(dir).display()))?;
    }
    let jobs = jobs.clamp(1, total);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if base.threads > 0 {
        base.threads
    } else {
        (cores / jobs).max(1)
    };
    // The points the store holds for this configuration, read once.
    let held: Vec<Option<StoredPoint>> = points
        .iter()
        .map(|p| {
            let cfg = grid.config(base, p).ok()?;
            stored(
                &points_dir(store?).join(p.file_name(grid.membrane)),
                &run_fingerprint(&cfg),
            )
        })
        .collect();
    // One compacted specimen serves every point of its compaction friction: read (or made)
    // once, before the runs, for the points the store does not hold.
    let mut specimens: Vec<(f64, triaxial::CompactedSpecimen)> = Vec::new();
    for (k, p) in points.iter().enumerate() {
        if held[k].is_some() || specimens.iter().any(|s| s.0 == p.compaction_friction) {
            continue;
        }
        let specimen = triaxial::load_or_compact(
            &super::specimen_config(base, &grid.config(base, p)?),
            &mut |q| progress(k, total, q),
        )?;
        specimens.push((p.compaction_friction, specimen));
    }
    let results: Vec<Mutex<Option<PointResult>>> = (0..total).map(|_| Mutex::new(None)).collect();
    let runner = PointRunner {
        base,
        grid,
        threads,
        specimens: &specimens,
        store,
    };
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= total {
                        break;
                    }
                    let p = points[k];
                    let r = runner.point(&p, held[k].as_ref(), &|q| progress(k, total, q));
                    *results[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    let (mut rows, mut runs, mut failed) = (Vec::new(), Vec::new(), Vec::new());
    for (p, r) in points.iter().zip(results) {
        match r.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(Ok((row, run))) => {
                rows.push(row);
                runs.push(run);
            }
            Some(Err(error)) => {
                tracing::warn!("calibration point {p} failed: {error}");
                failed.push(FailedPoint { point: *p, error });
            }
            None => unreachable!("every point is taken by a job"),
        }
    }
    let Some(best) =
        (0..rows.len()).min_by(|&a, &b| rows[a].misfit_kpa.total_cmp(&rows[b].misfit_kpa))
    else {
        anyhow::bail!(
            "every calibration run failed; the first: {}: {}",
            failed[0].point,
            failed[0].error
        );
    };
    Ok(Calibration {
        rows,
        runs,
        failed,
        best,
    })
}

/// A point's row and run, or why it failed.
type PointResult = Result<(CalibrationRow, TriaxialRun), String>;

/// What every point of a grid's run shares.
struct PointRunner<'a> {
    base: &'a TriaxialConfig,
    grid: &'a CalibrationGrid,
    /// Threads of each run.
    threads: usize,
    /// The compacted specimen of each compaction friction the runs need.
    specimens: &'a [(f64, triaxial::CompactedSpecimen)],
    store: Option<&'a Path>,
}

impl PointRunner<'_> {
    /// One point: the store's (`held`, read for this configuration) if it has it, else run
    /// on the specimen (and stored).
    fn point(
        &self,
        p: &GridPoint,
        held: Option<&StoredPoint>,
        progress: &dyn Fn(TriaxialProgress),
    ) -> PointResult {
        let PointRunner {
            base,
            grid,
            threads,
            specimens,
            store,
        } = *self;
        let path = store.map(|d| points_dir(d).join(p.file_name(grid.membrane)));
        if let (Some(s), Some(f)) = (held, &path) {
            progress(TriaxialProgress::Stored(f.clone()));
            // The row is derived again from the stored run (the file's copy is for readers).
            let row = CalibrationRow::of(p, grid.membrane, &s.run, &base.lab_curve.points);
            return Ok((row, s.run.clone()));
        }
        let mut cfg = grid.config(base, p).map_err(|e| e.to_string())?;
        cfg.threads = threads;
        let fingerprint = run_fingerprint(&cfg);
        let specimen = specimens
            .iter()
            .find(|s| s.0 == p.compaction_friction)
            .map(|s| &s.1)
            .ok_or_else(|| format!("{p}: no compacted specimen"))?;
        let run = triaxial::run(&cfg, specimen, &mut |q| progress(q)).map_err(|e| e.to_string())?;
        let row = CalibrationRow::of(p, grid.membrane, &run, &base.lab_curve.points);
        if let Some(f) = &path {
            let s = StoredPoint {
                fingerprint,
                row,
                run,
            };
            let text = serde_json::to_vec_pretty(&s).expect("point serialises");
            crate::fsutil::write_atomic(f, &text)
                .map_err(|e| format!("cannot write {}: {e}", f.display()))?;
            return Ok((s.row, s.run));
        }
        Ok((row, run))
    }
}
