//! `lunar-dust synth-descent`: a synthetic recorded descent for tests and demonstrations.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

/// Arguments of `synth-descent`.
#[derive(Args)]
pub struct SynthDescentArgs {
    /// vertical-2mps, vertical-3mps or oblique-15deg (2 m/s at 15 deg from vertical).
    #[arg(long)]
    pub profile: String,
    /// File to write.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: PathBuf,
    /// Noise seed (default: the profile's).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Runs `synth-descent`.
pub fn run(a: SynthDescentArgs) -> Result<()> {
    let mut p = lunar_dust::bag::synth::named(&a.profile).map_err(anyhow::Error::msg)?;
    if let Some(s) = a.seed {
        p.seed = s;
    }
    let topics = lunar_dust::ros::config::Topics::default();
    let s = p.write(&a.out, &topics)?;
    println!(
        "{}: {} samples per topic at {} Hz over {:.2} s; engine cut at {:.2} m, touchdown {} m/s at {} deg ({:.3} m/s down)",
        a.out.display(),
        s.samples,
        p.rate_hz,
        s.duration_s,
        s.cutoff_height_m,
        p.touchdown_speed_mps,
        p.angle_deg,
        s.touchdown_vz_mps
    );
    Ok(())
}
