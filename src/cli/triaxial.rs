//! `lunar-dust triaxial`: one triaxial compression test, the curve as CSV and PNG.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use lunar_dust::calibrate::{self, TriaxialOverrides};
use lunar_dust::config::TriaxialConfig;
use lunar_dust::scenario::triaxial;

use super::progress::TriaxialBars;
use super::write_file;

/// The flags every triaxial command shares.
#[derive(Args, Clone)]
pub struct TriaxialCommon {
    /// Triaxial configuration (YAML).
    #[arg(long, default_value = "config/triaxial_paper.yaml")]
    pub config: PathBuf,
    /// Confining stress sigma2, kPa (default: the config's).
    #[arg(long)]
    pub confining_kpa: Option<f64>,
    /// Threads (default: the config's, else all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

impl TriaxialCommon {
    /// The configuration with `--threads` applied, checked.
    pub fn load(&self) -> Result<TriaxialConfig> {
        let mut cfg = TriaxialConfig::load(&self.config)?;
        if let Some(t) = self.threads {
            cfg.threads = t;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Arguments of `triaxial`.
#[derive(Args)]
pub struct TriaxialArgs {
    #[command(flatten)]
    pub common: TriaxialCommon,
    /// Grain contact stiffness kn = ks, N/m.
    #[arg(long)]
    pub kn: Option<f64>,
    /// Grain friction coefficient.
    #[arg(long)]
    pub mu: Option<f64>,
    /// Grain rolling friction coefficient μr (0: no rolling resistance).
    #[arg(long)]
    pub mu_r: Option<f64>,
    /// The membrane: physical (the lab's latex) or stiff (a bonded boundary of the paper's
    /// kind) (default: the config's).
    #[arg(long)]
    pub membrane: Option<lunar_dust::config::triaxial::MembraneModel>,
    /// Grain friction while the specimen is compacted in the mould: it sets the packing
    /// density (more friction, a looser packing, where the grains can hold one; default: the
    /// config's).
    #[arg(long)]
    pub compaction_friction: Option<f64>,
    /// CSV of the curve (axial_strain, deviator_kpa, volumetric_strain, confining_kpa,
    /// mean_radius_m).
    #[arg(long, default_value = "triaxial.csv")]
    pub out: PathBuf,
    /// PNG of the stress-strain curve with the lab points (default: the CSV's name, .png).
    #[cfg(feature = "plots")]
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print the run's figures as JSON instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// The run's curve as a plot series (strain in %).
#[cfg(feature = "plots")]
pub fn curve_series(
    label: String,
    samples: &[lunar_dust::scenario::triaxial::TriaxialSample],
) -> lunar_dust::plot::Series {
    lunar_dust::plot::Series {
        label,
        points: samples
            .iter()
            .map(|s| (100.0 * s.axial_strain, s.deviator_kpa))
            .collect(),
    }
}

/// Runs `triaxial`.
pub fn run(a: TriaxialArgs) -> Result<()> {
    let base = a.common.load()?;
    let cfg = calibrate::with_overrides(
        &base,
        &TriaxialOverrides {
            kn_n_per_m: a.kn,
            mu: a.mu,
            mu_r: a.mu_r,
            membrane: a.membrane,
            confining_kpa: a.common.confining_kpa,
            compaction_friction: a.compaction_friction,
        },
    )?;
    let mut bars = TriaxialBars::new(a.common.quiet);
    let run = calibrate::run_on(&base, &cfg, &mut |p| bars.update(p));
    bars.finish();
    let run = run?;
    let out: &Path = &a.out;
    write_file(out, &triaxial::to_csv(&run.samples))?;
    let s = &run.summary;
    #[cfg(feature = "plots")]
    let png = {
        let png = a.plot.clone().unwrap_or_else(|| out.with_extension("png"));
        lunar_dust::plot::stress_strain(
            &png,
            &format!(
                "triaxial, sigma2 = {} kPa, kn = {:.2e} N/m, mu = {}",
                s.confining_kpa, s.kn_n_per_m, s.mu
            ),
            &[curve_series("simulated".into(), &run.samples)],
            &cfg.lab_curve.name,
            &cfg.lab_curve.points,
        )
        .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", png.display()))?;
        png
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(s)?);
        return Ok(());
    }
    println!(
        "{} grains ({} spheres), membrane {} spheres / {} bonds, dt {:.3e} s",
        s.grains, s.grain_spheres, s.membrane_spheres, s.bonds, s.dt_s
    );
    println!(
        "porosity {:.3} compacted, {:.3} consolidated; H0 {:.2} mm; platen {:.4} m/s, inertial number {:.1e}",
        s.porosity_compacted,
        s.porosity_initial,
        1e3 * s.height_initial_m,
        s.platen_speed_mps,
        s.inertial_number
    );
    println!(
        "deviator at 4 %: {:.1} kPa; peak {:.1} kPa at {:.2} %; {} (drop after peak {:.1} %)",
        s.deviator_at_4pct_kpa,
        s.peak_kpa,
        100.0 * s.peak_strain,
        s.behaviour(),
        100.0 * s.drop_after_peak
    );
    println!(
        "membrane pressure within {:.1} % of {} kPa; {} grains escaped; {} steps in {:.1} s",
        100.0 * s.confining_max_deviation,
        s.confining_kpa,
        s.escaped_grains,
        s.steps,
        s.wall_s
    );
    #[cfg(feature = "plots")]
    println!("wrote {} and {}", out.display(), png.display());
    #[cfg(not(feature = "plots"))]
    println!("wrote {}", out.display());
    Ok(())
}
