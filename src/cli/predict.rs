//! `lunar-dust predict`: one touchdown, a summary table or JSON, optional output folder and bag.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use lunar_dust::predict::{Overrides, Predictor};
use lunar_dust::report;

use super::progress::Bars;
use super::{TouchdownArgs, load};

/// Arguments of `predict`.
#[derive(Args)]
pub struct PredictArgs {
    /// Landing configuration (YAML).
    #[arg(long, default_value = "config/paper_disc.yaml")]
    pub config: PathBuf,
    #[command(flatten)]
    pub touchdown: TouchdownArgs,
    /// Write prediction.json, CSV series and PNG plots here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the prediction as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the run as a ROS 2 bag (MCAP): the touchdown on the node's input topics
    /// and the prediction and histogram exactly as the node would publish them.
    #[cfg(feature = "bag")]
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
}

/// Runs `predict`.
pub fn run(a: PredictArgs) -> Result<()> {
    #[cfg(feature = "bag")]
    let t0_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    let cfg = load(&a.config)?;
    let td = a.touchdown.touchdown(&cfg)?;
    td.validate(&cfg.touchdown)?;
    let mut bars = Bars::new(false);
    let predictor = Predictor::new(cfg, &mut |p| bars.update(p))?;
    let overrides = Overrides {
        dust_stiffness_n_per_m: a.touchdown.dust_stiffness,
    };
    let p = predictor.predict(&td, &overrides, &mut |p| bars.update(p))?;
    bars.finish();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&p)?);
    } else {
        println!("lunar-dust prediction ({})", a.config.display());
        print!("{}", report::summary(&p));
    }
    if let Some(dir) = a.out {
        report::write_prediction(&dir, &p, &report::label(&p))
            .with_context(|| format!("writing {}", dir.display()))?;
        eprintln!("wrote {}", dir.display());
    }
    #[cfg(feature = "bag")]
    if let Some(path) = a.record {
        let node = lunar_dust::ros::config::NodeConfig::default();
        lunar_dust::bag::record::write_offline(&path, &node.topics, &node.frame_id, &td, &p, t0_s)?;
        eprintln!("recorded {}", path.display());
    }
    Ok(())
}
