//! `lunar-dust node`: the ROS 2 node until SIGINT or SIGTERM.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::Args;

use lunar_dust::ros::NODE_NAME;
use lunar_dust::ros::args::RosArgs;
use lunar_dust::ros::config::NodeConfig;

/// Arguments of `node`.
#[derive(Args)]
pub struct NodeArgs {
    /// Node configuration (YAML): topics, domain, discovery range, touchdown model,
    /// re-prediction thresholds, maximum rate, input limits, and the landing
    /// configuration the predictor uses.
    #[arg(long, default_value = "config/node.yaml")]
    pub config: PathBuf,
    /// Override the configuration's domain id.
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// Record every input and output topic to this ROS 2 bag: a new rosbag2 bag directory
    /// (DIR/DIR_0.mcap, and DIR/metadata.yaml once SIGINT/SIGTERM finish it), or one MCAP file
    /// for a path ending in .mcap. After a kill all but the last half second of the .mcap stays
    /// readable.
    #[arg(long, value_name = "DIR|FILE.mcap")]
    pub record: Option<PathBuf>,
    /// ROS arguments after `--ros-args` (rcl's grammar): `-r __node:=NAME`, `-r __ns:=/NS`,
    /// `-r FROM:=TO`, `-p KEY:=VALUE` (a key of the configuration, nested keys joined by
    /// `.`), `--params-file FILE`, `--log-level LEVEL`. Split off the command line by `main`.
    #[arg(skip)]
    pub ros_args: Vec<String>,
}

/// Runs the node on a two-thread tokio runtime (the DEM runs on its own worker thread).
pub fn run(a: NodeArgs) -> Result<()> {
    let mut cfg = NodeConfig::load(&a.config)?;
    if a.domain_id.is_some() {
        cfg.domain_id = a.domain_id;
        cfg.validate()?;
    }
    let ros = RosArgs::parse(&a.ros_args, NODE_NAME)?;
    let params = ros.parameters(NODE_NAME)?;
    cfg.apply_parameters(&params)
        .with_context(|| format!("applying ROS parameters to {}", a.config.display()))?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(lunar_dust::node::run_with(
        cfg,
        &ros,
        a.record.as_deref(),
        lunar_dust::node::shutdown_signal(),
    ))
}
