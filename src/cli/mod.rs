//! The subcommands, one file each; `main.rs` holds the top-level parser and the dispatch.
//! Each file defines its arguments (clap) and a `run` that calls the library and prints.

pub mod atlas;
pub mod bench;
pub mod calibrate;
pub mod descend;
pub mod descend_bed;
#[cfg(feature = "node")]
pub mod node;
pub mod plume;
pub mod predict;
pub mod progress;
#[cfg(feature = "bag")]
pub mod replay;
pub mod sweep;
#[cfg(feature = "bag")]
pub mod synth_descent;
pub mod triaxial;

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::Args;

use lunar_dust::config::{LandingConfig, Touchdown};

/// The touchdown flags shared by `predict` (each defaults to the configuration's).
#[derive(Args, Clone)]
pub struct TouchdownArgs {
    /// Touchdown speed, m/s (default: the config's).
    #[arg(long)]
    pub speed_mps: Option<f64>,
    /// Angle of the velocity from the downward vertical, degrees.
    #[arg(long)]
    pub angle_deg: Option<f64>,
    /// Azimuth of the velocity's horizontal part, degrees from +x.
    #[arg(long)]
    pub azimuth_deg: Option<f64>,
    /// Disc attitude quaternion w,x,y,z (default: the config's, horizontal).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1..=4,
        allow_negative_numbers = true
    )]
    pub attitude: Option<Vec<f64>>,
    /// Dust contact stiffness, N/m (normal and tangential).
    #[arg(long)]
    pub dust_stiffness: Option<f64>,
}

impl TouchdownArgs {
    /// The touchdown these flags give over `cfg`'s (not yet validated).
    pub fn touchdown(&self, cfg: &LandingConfig) -> Result<Touchdown> {
        let t = &cfg.touchdown;
        let attitude = match &self.attitude {
            Some(v) if v.len() == 4 => [v[0], v[1], v[2], v[3]],
            Some(v) => bail!("--attitude needs four numbers w,x,y,z, got {}", v.len()),
            None => t.attitude_wxyz,
        };
        Ok(Touchdown::from_speed_angle(
            self.speed_mps.unwrap_or(t.speed_mps),
            self.angle_deg.unwrap_or(t.angle_deg),
            self.azimuth_deg.unwrap_or(t.azimuth_deg),
            attitude,
        ))
    }
}

/// The error and its causes as one line, `what: why: ...`. A cause whose text the message
/// already ends with is not repeated (errors that show their source in their own message, as
/// `path: reason`, also return it as their source).
pub fn error_chain(e: &anyhow::Error) -> String {
    let mut message = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !message.ends_with(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}

/// Reads a landing configuration.
pub fn load(config: &Path) -> Result<LandingConfig> {
    Ok(LandingConfig::load(config)?)
}

/// Writes `text` to `path` atomically.
pub fn write_file(path: &Path, text: &str) -> Result<()> {
    lunar_dust::fsutil::write_atomic(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}
