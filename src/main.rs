//! `lunar-dust`: command-line front end.

use anyhow::Result;
use clap::{Parser, Subcommand};

use lunar_dust::bench;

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
    /// Throughput benchmark on the standard "settle" problem (see ../shared/bench/README.md).
    Bench {
        /// A small version that runs in a few seconds (2 000 spheres, 200 timed steps).
        #[arg(long)]
        quick: bool,
        /// Print the table as a JSON array instead.
        #[arg(long)]
        json: bool,
        /// Sphere counts (default 10000,50000).
        #[arg(long, value_delimiter = ',')]
        sizes: Option<Vec<usize>>,
        /// Thread counts (default 1,2).
        #[arg(long, value_delimiter = ',')]
        threads: Option<Vec<usize>>,
        /// Timed steps (default 2000).
        #[arg(long)]
        steps: Option<u64>,
        /// Untimed warm-up steps (default 200).
        #[arg(long)]
        warm: Option<u64>,
    },
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Bench {
            quick,
            json,
            sizes,
            threads,
            steps,
            warm,
        } => {
            let sizes = sizes.unwrap_or(if quick {
                vec![2000]
            } else {
                vec![10_000, 50_000]
            });
            let threads = threads.unwrap_or(vec![1, 2]);
            let steps = steps.unwrap_or(if quick { 200 } else { 2000 });
            let warm = warm.unwrap_or(if quick { 20 } else { 200 });
            let mut rows = Vec::new();
            for &n in &sizes {
                for &t in &threads {
                    let row = bench::run_case(n, t, warm, steps)?;
                    if !json {
                        eprintln!(
                            "n={n} threads={t}: {:.3e} sphere-steps/s",
                            row.sphere_steps_per_s
                        );
                    }
                    rows.push(row);
                }
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                print!("{}", bench::table(&rows));
            }
        }
    }
    Ok(())
}
