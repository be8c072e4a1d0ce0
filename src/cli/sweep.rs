//! `lunar-dust sweep`: a grid of touchdowns on one settled bed (`sweep.csv`, overlaid plots,
//! one folder per case).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use lunar_dust::predict::{Predictor, sweep};
use lunar_dust::report;

use super::load;
use super::progress::{Bars, bar};

/// Arguments of `sweep`.
#[derive(Args)]
pub struct SweepArgs {
    /// Landing configuration (YAML).
    #[arg(long, default_value = "config/paper_disc.yaml")]
    pub config: PathBuf,
    /// Touchdown speeds, m/s.
    #[arg(long, value_delimiter = ',', default_value = "2")]
    pub speeds: Vec<f64>,
    /// Velocity angles from vertical, degrees.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub angles: Vec<f64>,
    /// Dust stiffnesses, N/m (default: the config's).
    #[arg(long = "dust-stiffness", value_delimiter = ',')]
    pub stiffness: Option<Vec<f64>>,
    /// Output directory (sweep.csv, overlaid plots, one folder per case).
    #[arg(long, default_value = "sweep-out")]
    pub out: PathBuf,
    /// Cases run at once (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// Runs `sweep`.
pub fn run(a: SweepArgs) -> Result<()> {
    let cfg = load(&a.config)?;
    let stiffness = a
        .stiffness
        .unwrap_or(vec![cfg.dust.normal_stiffness_n_per_m]);
    let cases = sweep::grid(&cfg, &a.speeds, &a.angles, &stiffness)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (jobs, threads) = sweep::schedule(cases.len(), a.jobs, cores);
    let mut cfg_run = cfg.clone();
    cfg_run.numerics.threads = Some(threads);
    let mut bars = Bars::new(false);
    let predictor = Predictor::new(cfg_run, &mut |p| bars.update(p))?;
    bars.finish();
    eprintln!("sweep: {} cases, {jobs} at a time", cases.len());
    let overall = bar(cases.len() as u64, "sweep");
    let results = sweep::run(&predictor, &cases, jobs, &|_| overall.inc(1));
    overall.finish_and_clear();
    let results = results?;
    let out = &a.out;
    std::fs::create_dir_all(out)?;
    let mut csv = format!("{}\n", report::SWEEP_COLUMNS);
    println!(
        "{:>8} {:>7} {:>11} {:>11} {:>7} {:>8} {:>8} {:>9}",
        "speed", "angle", "k (N/m)", "max h (mm)", "peak N", "t_peak", "H (mm)", "flight"
    );
    for p in &results {
        csv += &report::sweep_row(p);
        csv.push('\n');
        println!(
            "{:>8.2} {:>7.1} {:>11.3e} {:>11.1} {:>7} {:>8.3} {:>8.1} {:>9.3}",
            p.touchdown_speed_mps,
            p.touchdown_angle_deg,
            p.dust_stiffness_n_per_m,
            p.max_height_m * 1e3,
            p.peak_levitated_count,
            p.peak_time_s,
            p.scale_height_m * 1e3,
            p.flight_time_s
        );
        let dir = out.join(format!(
            "v{:.2}_a{:.0}_k{:.2e}",
            p.touchdown_speed_mps, p.touchdown_angle_deg, p.dust_stiffness_n_per_m
        ));
        report::write_prediction(&dir, p, &report::label(p))?;
    }
    lunar_dust::fsutil::write_atomic(&out.join("sweep.csv"), csv.as_bytes())?;
    #[cfg(feature = "plots")]
    plots(out, &results).map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// The sweep's overlaid figures: max height, levitated count, mean vertical velocity against
/// time, and count against height at peak.
#[cfg(feature = "plots")]
fn plots(
    out: &std::path::Path,
    results: &[lunar_dust::predict::Prediction],
) -> Result<(), Box<dyn std::error::Error>> {
    use lunar_dust::plot::{self, Series};
    use lunar_dust::predict::Prediction;
    let curves = |f: &dyn Fn(&Prediction) -> Vec<(f64, f64)>| -> Vec<Series> {
        results
            .iter()
            .map(|p| Series {
                label: report::label(p),
                points: f(p),
            })
            .collect()
    };
    let against_time = |p: &Prediction, v: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..p.time_s.len()).map(|i| (p.time_s[i], v(i))).collect()
    };
    plot::lines(
        &out.join("sweep_max_height.png"),
        "Maximum height of levitated dust",
        "time after first contact (s)",
        "max height (mm)",
        &curves(&|p| against_time(p, &|i| p.max_height_series_m[i] * 1e3)),
    )?;
    plot::lines(
        &out.join("sweep_levitated_count.png"),
        "Levitated grains",
        "time after first contact (s)",
        "grains",
        &curves(&|p| against_time(p, &|i| p.levitated_count[i] as f64)),
    )?;
    plot::lines(
        &out.join("sweep_mean_vz.png"),
        "Mean vertical velocity of levitated dust",
        "time after first contact (s)",
        "mean vz (m/s)",
        &curves(&|p| against_time(p, &|i| p.mean_vz_mps[i])),
    )?;
    plot::histograms(
        &out.join("sweep_count_vs_height.png"),
        "Levitated grains per height band at peak count",
        &curves(&|p| {
            p.snapshots
                .last()
                .map(plot::step_points)
                .unwrap_or_default()
        }),
    )?;
    Ok(())
}
