//! A recorded descent replayed through the node's rules and the predictor, on the bag's clock:
//! what `lunar-dust replay` does, through the library.
//!
//! `cargo run --release --example replay_bag [BAG] [OUT.mcap]`
//!
//! The default is the sample bag `bags/descent-vertical-2mps.mcap` over the reduced test bed
//! (`bags/replay.yaml`); the output bag holds the inputs and the predictions the node would
//! have published, when.

use std::path::PathBuf;

use lunar_dust::bag::replay::ReplayPlan;
use lunar_dust::config::LandingConfig;
use lunar_dust::predict::Predictor;
use lunar_dust::ros::config::NodeConfig;

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut args = std::env::args().skip(1);
    let bag = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("bags/descent-vertical-2mps.mcap"));
    let out = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("replayed.mcap"));

    // The node's configuration: topics, touchdown model, thresholds, rate, the landing config.
    let node = NodeConfig::load(&root.join("bags/replay.yaml"))?;
    // The bag is checked (topics, types, damage) before the bed is loaded.
    let plan = ReplayPlan::open(&bag, &node, &[])?;
    let predictor = Predictor::new(LandingConfig::load(&node.predictor_config)?, &mut |_| {})?;
    let report = plan.run(&out, &predictor, &mut |_| {})?;
    print!("{}", report.table());
    println!("wrote {}", out.display());
    Ok(())
}
