//! The wall time of one triaxial run, phase by phase (`bench --triaxial`).

use serde::Serialize;

use crate::config::TriaxialConfig;
use crate::dem::DemResult;
use crate::scenario::triaxial::{self, TriaxialProgress, TriaxialSummary};

/// One phase of the run.
#[derive(Clone, Debug, Serialize)]
pub struct PhaseTiming {
    /// `compaction`, `consolidation` or `shearing`.
    pub phase: &'static str,
    /// Steps.
    pub steps: u64,
    /// Wall time, s (the compaction's when it was computed, if cached).
    pub wall_s: f64,
    /// Simulated time, s.
    pub simulated_s: f64,
}

/// A timed triaxial run.
#[derive(Clone, Debug)]
pub struct TriaxialTiming {
    /// Threads used.
    pub threads: usize,
    /// Whether the compacted specimen came from the cache.
    pub compaction_cached: bool,
    /// The compaction's wall time in this run (loading or computing it), s.
    pub compaction_this_run_s: f64,
    /// The phases.
    pub phases: Vec<PhaseTiming>,
    /// The run's summary.
    pub summary: TriaxialSummary,
}

/// Compacts (or loads) the specimen of `cfg` and runs it to the configured strain, timing
/// each phase; `progress` sees the run's reports.
pub fn time_run(
    cfg: &TriaxialConfig,
    progress: &mut dyn FnMut(TriaxialProgress),
) -> DemResult<TriaxialTiming> {
    let t = std::time::Instant::now();
    let mut cached = false;
    let specimen = triaxial::load_or_compact(cfg, &mut |p| {
        cached |= matches!(p, TriaxialProgress::Cached(_));
        progress(p)
    })?;
    let compaction_this_run_s = t.elapsed().as_secs_f64();
    let s = triaxial::run(cfg, &specimen, progress)?.summary;
    let threads = if cfg.threads > 0 {
        cfg.threads
    } else {
        rayon::current_num_threads()
    };
    let phase = |phase, steps: u64, wall_s| PhaseTiming {
        phase,
        steps,
        wall_s,
        simulated_s: steps as f64 * s.dt_s,
    };
    let phases = vec![
        phase(
            "compaction",
            specimen.compaction_steps,
            specimen.compaction_wall_s,
        ),
        phase(
            "consolidation",
            s.consolidation_steps,
            s.consolidation_wall_s,
        ),
        phase("shearing", s.steps, s.shear_wall_s),
    ];
    Ok(TriaxialTiming {
        threads,
        compaction_cached: cached,
        compaction_this_run_s,
        phases,
        summary: s,
    })
}
