//! `lunar-dust replay`: a recorded descent through the node's rules and predictor, on the
//! bag's clock.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::ProgressBar;

use lunar_dust::bag::replay::{ReplayPlan, ReplayProgress, parse_remap};
use lunar_dust::config::LandingConfig;
use lunar_dust::predict::Predictor;
use lunar_dust::ros::config::NodeConfig;

use super::progress::{Bars, bar};

/// Arguments of `replay`.
#[derive(Args)]
pub struct ReplayArgs {
    /// The recorded bag (an .mcap file, or a rosbag2 directory holding one).
    pub input: PathBuf,
    /// Bag to write: the inputs, and the predictions, histograms and statuses the node would
    /// publish. A path ending in .mcap is one MCAP file; any other is a new rosbag2 bag
    /// directory (DIR/DIR_0.mcap and DIR/metadata.yaml).
    #[arg(long, value_name = "DIR|OUTPUT.mcap")]
    pub out: PathBuf,
    /// Node configuration (topics, touchdown model, thresholds, rate, input limits, the
    /// landing configuration).
    #[arg(long, default_value = "config/node.yaml")]
    pub config: PathBuf,
    /// Read the bag's topic /old as the node's /new (repeatable).
    #[arg(long, value_name = "/old=/new")]
    pub remap: Vec<String>,
    /// Draw predicted max height, cloud top and levitated count against descent time here.
    #[cfg(feature = "plots")]
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Print the report as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// With an atlas and DEM refinement: how long a DEM run takes on the node, s (default: as
    /// long as it takes here). A refinement the node would not have finished within the
    /// recording is not published, and with this set not even run.
    #[arg(long, value_name = "S")]
    pub dem_duration_s: Option<f64>,
}

/// Runs `replay`: checks the bag, loads the predictor, replays with a progress bar, prints the
/// table (or JSON), draws the plots.
pub fn run(a: ReplayArgs) -> Result<()> {
    let cfg = NodeConfig::load(&a.config)?;
    let remap = a
        .remap
        .iter()
        .map(|r| parse_remap(r))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)?;
    if a.out
        .canonicalize()
        .is_ok_and(|o| a.input.canonicalize().is_ok_and(|i| i == o))
    {
        bail!(
            "--out {} is the input bag: write the replay elsewhere",
            a.out.display()
        );
    }
    // The bags are checked before the (possibly long) bed load.
    lunar_dust::bag::write::bag_layout(&a.out)?;
    let mut plan = ReplayPlan::open(&a.input, &cfg, &remap)?;
    if let Some(d) = a.dem_duration_s {
        if !(d.is_finite() && d >= 0.0) {
            bail!("--dem-duration-s {d}: must be finite and >= 0");
        }
        plan.options.dem_duration_s = Some(d);
    }
    if let Some(d) = plan.damage() {
        eprintln!(
            "warning: {}: {d}; replaying what precedes",
            a.input.display()
        );
    }
    let landing = LandingConfig::load(&cfg.predictor_config)
        .with_context(|| format!("predictor_config {}", cfg.predictor_config.display()))?;
    let mut bars = Bars::new(a.json);
    let predictor = Predictor::new(landing, &mut |p| bars.update(p))?;
    bars.finish();
    let pb = if a.json {
        ProgressBar::hidden()
    } else {
        bar(plan.input_messages() as u64, "replaying")
    };
    let report = plan.run(&a.out, &predictor, &mut |p| match p {
        ReplayProgress::Messages { done, .. } => pb.set_position(done as u64),
        ReplayProgress::Predicting { bag_time_s } => {
            pb.set_message(format!("predicting at bag t={bag_time_s:.2}s"))
        }
    })?;
    pb.finish_and_clear();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report.json())?);
    } else {
        print!("{}", report.table());
    }
    #[cfg(feature = "plots")]
    if let Some(dir) = &a.plots {
        plots(dir, &report)?;
    }
    Ok(())
}

/// Predicted height (highest grain, cloud top at peak) and peak count against bag time.
#[cfg(feature = "plots")]
fn plots(dir: &std::path::Path, report: &lunar_dust::bag::replay::ReplayReport) -> Result<()> {
    use lunar_dust::bag::replay::ReplayRow;
    use lunar_dust::plot::{self, Series};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let ok: Vec<_> = report.predictions().collect();
    let pts =
        |f: &dyn Fn(&ReplayRow) -> f64| ok.iter().map(|r| (r.bag_time_s, f(r))).collect::<Vec<_>>();
    plot::lines(
        &dir.join("replay_height.png"),
        "Predicted dust height during the descent",
        "bag time, s",
        "height, m",
        &[
            Series {
                label: "highest grain (max_height_m)".into(),
                points: pts(&|r| r.message.max_height_m),
            },
            Series {
                label: "cloud top at peak count".into(),
                points: pts(&|r| {
                    r.prediction
                        .as_ref()
                        .map_or(f64::NAN, |p| p.cloud_top_at_peak_m)
                }),
            },
        ],
    )
    .map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
    plot::lines(
        &dir.join("replay_levitated.png"),
        "Predicted peak levitated count during the descent",
        "bag time, s",
        "grains levitated at peak",
        &[Series {
            label: "peak_levitated_count".into(),
            points: pts(&|r| r.message.peak_levitated_count as f64),
        }],
    )
    .map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
    eprintln!("plots in {}", dir.display());
    Ok(())
}
