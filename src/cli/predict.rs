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
    /// Answer from this atlas instead of running the DEM (it must have been built from
    /// --config): the same answer as `atlas query`, in milliseconds.
    #[arg(long, value_name = "FILE")]
    pub atlas: Option<PathBuf>,
    /// Also write the run as a ROS 2 bag: the touchdown on the node's input topics and the
    /// status, prediction and histogram exactly as the node would publish them. A path ending
    /// in .mcap is one MCAP file; any other is a new rosbag2 bag directory (DIR/DIR_0.mcap and
    /// DIR/metadata.yaml).
    #[cfg(feature = "bag")]
    #[arg(long, value_name = "DIR|FILE.mcap")]
    pub record: Option<PathBuf>,
}

/// Runs `predict`.
pub fn run(a: PredictArgs) -> Result<()> {
    #[cfg(feature = "bag")]
    let t0_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    let cfg = load(&a.config)?;
    // A bag directory that exists already is refused before the run, not after it.
    #[cfg(feature = "bag")]
    if let Some(path) = &a.record {
        lunar_dust::bag::write::bag_layout(path)?;
    }
    if let Some(file) = &a.atlas {
        return from_atlas(&a, file, &cfg);
    }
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
        let disc = predictor.config().lander.disc_diameter_m;
        lunar_dust::bag::record::write_offline(
            &path,
            &node.topics,
            &node.frame_id,
            &td,
            &p,
            disc,
            t0_s,
        )?;
        eprintln!("recorded {}", path.display());
    }
    Ok(())
}

/// `predict --atlas`: the atlas's answer, after checking it was built from `--config`.
fn from_atlas(
    a: &PredictArgs,
    file: &std::path::Path,
    cfg: &lunar_dust::config::LandingConfig,
) -> Result<()> {
    #[cfg(feature = "bag")]
    if a.record.is_some() {
        anyhow::bail!("--record records a DEM run; it does not combine with --atlas");
    }
    let atlas = lunar_dust::atlas::Atlas::load(file)?;
    atlas
        .check_config(cfg, &a.config.display().to_string())
        .with_context(|| format!("atlas {}", file.display()))?;
    let v = super::atlas::answer(&atlas, cfg, &a.touchdown, None)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", super::atlas::summary(&v));
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        super::write_file(
            &dir.join("prediction.json"),
            &serde_json::to_string_pretty(&v)?,
        )?;
        eprintln!("wrote {}", dir.display());
    }
    Ok(())
}
