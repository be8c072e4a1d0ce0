//! `lunar-dust bench`: the standard throughput benchmark, its parallel scaling, or the wall
//! time of a prediction or a triaxial run.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;

use lunar_dust::bench;
use lunar_dust::config::TriaxialConfig;
use lunar_dust::predict::Predictor;

use super::load;
use super::progress::{Bars, TriaxialBars};

/// Arguments of `bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// A small version that runs in a few seconds (2 000 spheres, 200 timed steps).
    #[arg(long)]
    pub quick: bool,
    /// Print the table as a JSON array instead.
    #[arg(long)]
    pub json: bool,
    /// Sphere counts (default 10000,50000).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Option<Vec<usize>>,
    /// Thread counts (default 1,2).
    #[arg(long, value_delimiter = ',')]
    pub threads: Option<Vec<usize>>,
    /// Timed steps (default 2000).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Untimed warm-up steps (default 200).
    #[arg(long)]
    pub warm: Option<u64>,
    /// Time the base-case prediction instead (config below; the bed is built first if it
    /// is not cached, and that build is not timed).
    #[arg(long)]
    pub predict: bool,
    /// Configuration for --predict.
    #[arg(long, default_value = "config/paper_disc.yaml")]
    pub config: PathBuf,
    /// Predictions timed with --predict.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Time one triaxial run to the configured strain instead (the compaction is timed
    /// too unless the specimen is cached; its time when it was computed is shown).
    #[arg(long)]
    pub triaxial: bool,
    /// Configuration for --triaxial.
    #[arg(long, default_value = "config/triaxial_paper.yaml")]
    pub triaxial_config: PathBuf,
    /// Measure parallel scaling instead: each size on one thread and on each thread
    /// count above one, in alternating chunks of steps, with the threads' busy and
    /// waiting time.
    #[arg(long)]
    pub scaling: bool,
    /// Steps per chunk with --scaling.
    #[arg(long, default_value_t = 100)]
    pub chunk: u64,
    /// Time queries of this atlas instead: random touchdowns inside its grid, each answered
    /// as `atlas query --json` answers it (interpolation and the JSON answer).
    #[arg(long, value_name = "FILE")]
    pub atlas: Option<PathBuf>,
    /// Queries timed with --atlas.
    #[arg(long, default_value_t = 10_000)]
    pub queries: usize,
}

/// Runs `bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    if let Some(file) = &a.atlas {
        let r = bench::atlas::time_queries(file, a.queries)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&r)?);
        } else {
            println!(
                "atlas {}: load {:.2} ms; {} queries: interpolation {:.1} µs median ({:.1} µs 99th percentile), with the JSON answer {:.1} µs median ({:.1} µs 99th percentile)",
                file.display(),
                1e3 * r.load_s,
                r.queries,
                1e6 * r.interpolate_s_p50,
                1e6 * r.interpolate_s_p99,
                1e6 * r.answer_s_p50,
                1e6 * r.answer_s_p99
            );
        }
        return Ok(());
    }
    if a.triaxial {
        return triaxial(&a.triaxial_config, a.json);
    }
    if a.predict {
        return predict(&a.config, a.repeat, a.json);
    }
    let sizes = a.sizes.unwrap_or(if a.quick {
        vec![2000]
    } else {
        vec![10_000, 50_000]
    });
    let threads = a.threads.unwrap_or(vec![1, 2]);
    let steps = a.steps.unwrap_or(if a.quick { 200 } else { 2000 });
    let warm = a.warm.unwrap_or(if a.quick { 20 } else { 200 });
    if a.scaling {
        let threads: Vec<_> = threads.iter().copied().filter(|&t| t > 1).collect();
        if threads.is_empty() {
            bail!("--scaling needs a thread count above 1 in --threads");
        }
        let mut rows = Vec::new();
        for &n in &sizes {
            for &t in &threads {
                rows.push(bench::scaling_case(n, t, warm, steps, a.chunk)?);
            }
        }
        if a.json {
            println!("{}", serde_json::to_string_pretty(&rows)?);
        } else {
            print!("{}", bench::scaling_table(&rows));
        }
        return Ok(());
    }
    let mut rows = Vec::new();
    for &n in &sizes {
        for &t in &threads {
            let row = bench::run_case(n, t, warm, steps)?;
            if !a.json {
                eprintln!(
                    "n={n} threads={t}: {:.3e} sphere-steps/s",
                    row.sphere_steps_per_s
                );
            }
            rows.push(row);
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", bench::table(&rows));
    }
    Ok(())
}

/// `bench --triaxial`.
fn triaxial(config: &Path, json: bool) -> Result<()> {
    let cfg = TriaxialConfig::load(config)?;
    let mut bars = TriaxialBars::new(false);
    let t = bench::triaxial::time_run(&cfg, &mut |p| bars.update(p));
    bars.finish();
    let t = t?;
    let s = &t.summary;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "config": config.display().to_string(), "threads": t.threads,
                "grains": s.grains, "grain_spheres": s.grain_spheres,
                "membrane_spheres": s.membrane_spheres, "dt_s": s.dt_s,
                "compaction_cached": t.compaction_cached, "phases": t.phases,
                "run_wall_s": s.wall_s, "deviator_at_4pct_kpa": s.deviator_at_4pct_kpa,
            }))?
        );
        return Ok(());
    }
    let spheres = s.grain_spheres + s.membrane_spheres;
    println!(
        "triaxial benchmark: {} ({} grains, {} grain spheres + {} membrane spheres, dt {:.3e} s, {} threads)",
        config.display(),
        s.grains,
        s.grain_spheres,
        s.membrane_spheres,
        s.dt_s,
        t.threads
    );
    println!(
        "{:>14} {:>9} {:>12} {:>9} {:>16}",
        "phase", "steps", "simulated s", "wall s", "sphere-steps/s"
    );
    for p in &t.phases {
        println!(
            "{:>14} {:>9} {:>12.4} {:>9.1} {:>16.3e}",
            p.phase,
            p.steps,
            p.simulated_s,
            p.wall_s,
            (spheres as f64 * p.steps as f64) / p.wall_s.max(1e-9)
        );
    }
    let compaction_wall_s = t.phases[0].wall_s;
    println!(
        "run to {:.0} % strain (consolidation + shearing): {:.1} s wall; compaction {} ({:.1} s when computed{})",
        100.0 * cfg.loading.max_axial_strain,
        s.wall_s,
        if t.compaction_cached {
            "cached"
        } else {
            "computed now"
        },
        compaction_wall_s,
        if t.compaction_cached {
            String::new()
        } else {
            format!(", {:.1} s with loading", t.compaction_this_run_s)
        }
    );
    println!(
        "deviator at 4 %: {:.1} kPa, peak {:.1} kPa at {:.2} %, {} (drop after peak {:.1} %); porosity {:.3} in the mould, {:.3} under the membrane; inertial number {:.1e}",
        s.deviator_at_4pct_kpa,
        s.peak_kpa,
        100.0 * s.peak_strain,
        s.behaviour(),
        100.0 * s.drop_after_peak,
        s.porosity_compacted,
        s.porosity_initial,
        s.inertial_number
    );
    Ok(())
}

/// `bench --predict`: the bed is loaded (or built) once untimed, then each timed prediction
/// starts from the cache.
fn predict(config: &Path, repeat: usize, json: bool) -> Result<()> {
    let cfg = load(config)?;
    let mut bars = Bars::new(false);
    let predictor = Predictor::new(cfg.clone(), &mut |p| bars.update(p))?;
    bars.finish();
    drop(predictor);
    let rows = bench::predict::time_predictions(&cfg, repeat)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", bench::predict::table(&rows));
    }
    Ok(())
}
