//! `lunar-dust`: the command line over the library's predictor and engine. This file holds the
//! top-level parser and the dispatch; each subcommand lives in its own file under `cli/`.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "lunar-dust",
    version,
    about = "Predicts the dust a lunar lander raises on touchdown (3-D DEM)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Predicts the dust raised by one touchdown.
    Predict(cli::predict::PredictArgs),
    /// Runs a grid of touchdowns on one settled bed and compares them.
    Sweep(cli::sweep::SweepArgs),
    /// A prediction atlas: DEM predictions over a grid of touchdowns, run ahead of time
    /// (locally or in Slurm shards), answered in microseconds with their uncertainty.
    Atlas(cli::atlas::AtlasArgs),
    /// Runs the ROS 2 node: subscribes to the lander's velocity, attitude and (optional)
    /// altitude, publishes dust predictions, the histogram at peak count and diagnostics.
    /// ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST / SUBNET / OFF) and
    /// ROS_LOCALHOST_ONLY are honoured unless the config sets domain_id / discovery_range.
    /// Stops cleanly on SIGINT or SIGTERM.
    #[cfg(feature = "node")]
    Node(cli::node::NodeArgs),
    /// Replays a recorded descent (a ROS 2 MCAP with the velocity and attitude topics)
    /// through the node's rules and predictor on the bag's clock, and writes the inputs plus
    /// what the node would have published, when, to OUTPUT.
    #[cfg(feature = "bag")]
    Replay(cli::replay::ReplayArgs),
    /// Writes a synthetic recorded descent (ROS 2 MCAP): a powered approach at 1 m/s, the
    /// engine cut, free fall to the touchdown speed; velocity, attitude and altitude at 20 Hz
    /// with sensor noise.
    #[cfg(feature = "bag")]
    SynthDescent(cli::synth_descent::SynthDescentArgs),
    /// The engine plume's steady state at one altitude and thrust: the surface pressure and
    /// shear, the erosion rate (Metzger 2024) and the onset altitude of erosion.
    Plume(cli::plume::PlumeArgs),
    /// The plume's erosion over the configured descent (constant speed to engine cut-off) or a
    /// recorded one (--bag: its thrust, altitude and attitude): erosion rate against time and
    /// altitude, eroded mass and depth against radius, as JSON, CSV and PNG in --out.
    Descend(cli::descend::DescendArgs),
    /// Simulates the triaxial compression test: writes the stress-strain curve as CSV and PNG.
    Triaxial(cli::triaxial::TriaxialArgs),
    /// Calibrates kn = ks, mu and mu_r against the lab curve over a grid of triaxial runs, and
    /// writes the best fit as a landing configuration.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Throughput benchmark on the standard "settle" problem (docs/benchmark.md); with
    /// --predict, the wall time of the base-case prediction on a cached bed.
    Bench(cli::bench::BenchArgs),
}

/// Errors are printed as one chain of causes (`error: what: why`), never as a backtrace, and
/// exit with status 1.
///
/// ROS arguments (`--ros-args ... [--]`, as `ros2 run` and `ros2 launch` append them) are split
/// off before the command line is parsed and go to `node`; `--log-level` sets the log filter
/// unless `RUST_LOG` does.
fn main() -> std::process::ExitCode {
    let argv: Vec<String> = std::env::args().collect();
    let (own, ros) = lunar_dust::ros::args::split_ros_args(&argv);
    let ros_level = lunar_dust::ros::args::RosArgs::parse(&ros, lunar_dust::ros::NODE_NAME)
        .ok()
        .and_then(|a| a.log_level)
        .and_then(|l| lunar_dust::ros::args::log_filter(&l, lunar_dust::ros::NODE_NAME).ok());
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new(ros_level.unwrap_or("warn"))
            }),
        )
        .init();
    let command = Cli::parse_from(own).command;
    #[cfg(feature = "node")]
    let command = match command {
        Command::Node(mut a) => {
            a.ros_args = ros;
            Command::Node(a)
        }
        other if !ros.is_empty() => {
            let _ = other;
            eprintln!("error: --ros-args: only `lunar-dust node` takes ROS arguments");
            return std::process::ExitCode::from(2);
        }
        other => other,
    };
    #[cfg(not(feature = "node"))]
    if !ros.is_empty() {
        eprintln!("error: --ros-args: this build has no ROS 2 node (feature `node`)");
        return std::process::ExitCode::from(2);
    }
    let result = match command {
        Command::Predict(a) => cli::predict::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
        Command::Atlas(a) => cli::atlas::run(a),
        #[cfg(feature = "node")]
        Command::Node(a) => cli::node::run(a),
        #[cfg(feature = "bag")]
        Command::Replay(a) => cli::replay::run(a),
        #[cfg(feature = "bag")]
        Command::SynthDescent(a) => cli::synth_descent::run(a),
        Command::Plume(a) => cli::plume::run(a),
        Command::Descend(a) => cli::descend::run(a),
        Command::Triaxial(a) => cli::triaxial::run(a),
        Command::Calibrate(a) => cli::calibrate::run(a),
        Command::Bench(a) => cli::bench::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cli::error_chain(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
