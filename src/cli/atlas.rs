//! `lunar-dust atlas`: plan, run (in shards), merge, query and validate a prediction atlas.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

use lunar_dust::atlas::landing::{self, GridFile, LandingRunner};
use lunar_dust::atlas::{Atlas, validate};
use lunar_dust::config::LandingConfig;
use lunar_dust::predict::Overrides;
use lunar_dust::study::{Plan, Shard, ShardProgress, run_shard, sweep_schedule};

use super::TouchdownArgs;
use super::progress::bar;

/// Arguments of `atlas`.
#[derive(Args)]
pub struct AtlasArgs {
    #[command(subcommand)]
    pub command: AtlasCommand,
}

/// The atlas's subcommands.
#[derive(Subcommand)]
pub enum AtlasCommand {
    /// Writes the plan (every case with an id) of an atlas over GRID for CONFIG into OUT.
    Plan {
        /// Landing configuration (YAML).
        #[arg(long, default_value = "config/paper_disc.yaml")]
        config: PathBuf,
        /// Grid file: the axes' values, the bed seeds, tolerances, notes.
        #[arg(long, default_value = "config/atlas_paper.yaml")]
        grid: PathBuf,
        /// Plan directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Runs the pending cases of a plan (or of one shard of it); a rerun resumes.
    Run {
        /// Plan directory.
        dir: PathBuf,
        /// Only the cases whose index is K modulo N (0 <= K < N).
        #[arg(long, value_name = "K/N", default_value = "0/1")]
        shard: Shard,
        /// Cases run at once, each on its share of the cores (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Merges a finished plan into an atlas file.
    Merge {
        /// Plan directory.
        dir: PathBuf,
        /// Atlas file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Answers one touchdown from an atlas (the keys of prediction.json, K_stddev for each).
    Query {
        /// Atlas file.
        file: PathBuf,
        #[command(flatten)]
        touchdown: TouchdownArgs,
        /// A blown-bed atlas's engine cut-off altitude (nozzle exit), m.
        #[arg(long)]
        cutoff_altitude_m: Option<f64>,
        /// Print the whole answer as JSON instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Leaves each interior node out in turn and compares its prediction with its DEM
    /// realizations.
    Validate {
        /// Atlas file.
        file: PathBuf,
        /// Print every scalar's row as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `atlas`.
pub fn run(a: AtlasArgs) -> Result<()> {
    match a.command {
        AtlasCommand::Plan { config, grid, out } => {
            let cfg = LandingConfig::load(&config)?;
            let g = GridFile::load(&grid)?;
            let plan =
                landing::plan(&cfg, &g).with_context(|| format!("grid {}", grid.display()))?;
            plan.write(&out)?;
            println!(
                "{}: {} cases ({} nodes x {} bed seeds) of configuration {} ({})",
                out.display(),
                plan.cases.len(),
                plan.node_count(),
                plan.realizations.len(),
                plan.config_hash,
                config.display()
            );
        }
        AtlasCommand::Run {
            dir,
            shard,
            jobs,
            quiet,
        } => run_plan(&dir, shard, jobs, quiet)?,
        AtlasCommand::Merge { dir, out } => {
            let atlas = landing::merge(&dir)?;
            atlas.save(&out)?;
            println!(
                "{}: {} nodes, {} values each, from {}",
                out.display(),
                atlas.body.mean.len(),
                atlas.header.layout.len(),
                dir.display()
            );
        }
        AtlasCommand::Query {
            file,
            touchdown,
            cutoff_altitude_m,
            json,
        } => {
            let atlas = Atlas::load(&file)?;
            let cfg = atlas.landing_config()?;
            let v = answer(&atlas, &cfg, &touchdown, cutoff_altitude_m)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                print!("{}", summary(&v));
            }
        }
        AtlasCommand::Validate { file, json } => {
            let atlas = Atlas::load(&file)?;
            let rows = validate::validate(&atlas);
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                println!(
                    "leave-one-out on {} ({} nodes, {} realizations each)",
                    file.display(),
                    atlas.body.mean.len(),
                    atlas.header.realizations.len()
                );
                print!("{}", validate::table(&rows, None));
            }
        }
    }
    Ok(())
}

/// The atlas's answer for the touchdown flags (and a blown-bed atlas's cut-off altitude), as
/// JSON (shared with `predict --atlas`).
pub fn answer(
    atlas: &Atlas,
    cfg: &LandingConfig,
    t: &TouchdownArgs,
    cutoff_altitude_m: Option<f64>,
) -> Result<serde_json::Value> {
    let start = Instant::now();
    let td = t.touchdown(cfg)?;
    td.validate(&cfg.touchdown)?;
    let o = Overrides {
        dust_stiffness_n_per_m: t.dust_stiffness,
    };
    o.validate()?;
    let a = atlas.answer_touchdown(cfg, &td, &o, cutoff_altitude_m)?;
    Ok(atlas.touchdown_json(&td, &a, start.elapsed().as_secs_f64()))
}

/// The summary of an atlas answer: the main scalars with their standard deviations.
pub fn summary(v: &serde_json::Value) -> String {
    let mut s = String::from("lunar-dust prediction (source: atlas)\n");
    for (key, label, scale, unit) in [
        ("cloud_top_at_peak_m", "cloud top at peak count", 1e3, "mm"),
        (
            "peak_levitated_count",
            "peak levitated count",
            1.0,
            "grains",
        ),
        ("peak_time_s", "at", 1.0, "s"),
        ("scale_height_m", "scale height H", 1e3, "mm"),
        ("max_height_m", "highest grain", 1e3, "mm"),
        ("flight_time_s", "flight time", 1.0, "s"),
        ("lander_penetration_m", "disc sank", 1e3, "mm"),
        ("lander_slide_m", "disc slid", 1e3, "mm"),
        ("crater_depth_m", "crater depth (blown bed)", 1e3, "mm"),
        ("crater_radius_m", "crater radius", 1e3, "mm"),
        (
            "unblown.cloud_top_at_peak_m",
            "un-blown bed's cloud top",
            1e3,
            "mm",
        ),
    ] {
        let get = |k: &str| lunar_dust::atlas::layout::get(v, k).and_then(|x| x.as_f64());
        // The crater's lines only from a blown-bed atlas.
        if (key.starts_with("crater") || key.starts_with("unblown")) && get(key).is_none() {
            continue;
        }
        let x = get(key).unwrap_or(f64::NAN) * scale;
        let sd = get(&format!("{key}_stddev")).unwrap_or(f64::NAN) * scale;
        s += &format!("  {label:<26} {x:>10.3} ± {sd:<10.3} {unit}\n");
    }
    s
}

fn run_plan(dir: &Path, shard: Shard, jobs: Option<usize>, quiet: bool) -> Result<()> {
    let plan = Plan::read(dir)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mine = (0..plan.cases.len())
        .filter(|&i| Plan::in_shard(i, shard))
        .count();
    let (jobs, threads) = sweep_schedule(mine, jobs, cores);
    let pb = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        bar(mine as u64, "atlas cases")
    };
    let t = Instant::now();
    let r = run_shard(
        dir,
        &plan,
        &LandingRunner,
        shard,
        jobs,
        threads,
        &|p| match p {
            ShardProgress::Start { done, .. } => pb.set_position(done as u64),
            ShardProgress::Preparing { realization } => {
                pb.set_message(format!("bed {}", plan.realizations[realization]))
            }
            ShardProgress::Finished { id, ok, wall_s } => {
                pb.inc(1);
                if !ok {
                    pb.println(format!("case {id} failed"));
                } else if quiet {
                    eprintln!("case {id}: {wall_s:.1} s");
                }
            }
        },
    );
    pb.finish_and_clear();
    let ran = r?;
    println!(
        "{}: shard {}/{}: {ran} cases run in {:.0} s ({jobs} at a time, {threads} threads each); {mine} in the shard",
        dir.display(),
        shard.index,
        shard.count,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
