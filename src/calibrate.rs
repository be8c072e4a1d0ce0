//! Calibration of the grains' contact law against a lab triaxial curve (the paper's route to
//! its landing parameters): run the triaxial test over a grid of kn = ks and μ, compare each
//! curve with the lab's reference points, name the best fit and write it into a landing
//! configuration.
//!
//! **Misfit** of a run: the root mean square, over the lab curve's points, of the run's
//! deviator (interpolated at the point's strain) minus the lab's, kPa.

use std::path::Path;

use serde::Serialize;

use crate::config::{ConfigError, LandingConfig, TriaxialConfig};
use crate::dem::DemResult;
use crate::scenario::triaxial::{
    self, CompactedSpecimen, TriaxialProgress, TriaxialRun, TriaxialSample, deviator_at,
};

/// Values a command line may put over the configuration's.
#[derive(Clone, Copy, Debug, Default)]
pub struct TriaxialOverrides {
    /// Grain contact stiffness kn = ks, N/m.
    pub kn_n_per_m: Option<f64>,
    /// Grain friction μ.
    pub mu: Option<f64>,
    /// Confining stress σ2, kPa.
    pub confining_kpa: Option<f64>,
}

/// `cfg` with the overrides applied (kn sets both kn and ks, as the paper's kn = ks), checked.
pub fn with_overrides(
    cfg: &TriaxialConfig,
    o: &TriaxialOverrides,
) -> Result<TriaxialConfig, ConfigError> {
    let mut c = cfg.clone();
    if let Some(k) = o.kn_n_per_m {
        c.grains.normal_stiffness_n_per_m = k;
        c.grains.tangential_stiffness_n_per_m = k;
    }
    if let Some(m) = o.mu {
        c.grains.friction_coefficient = m;
    }
    if let Some(s) = o.confining_kpa {
        c.loading.confining_kpa = s;
    }
    c.validate()?;
    Ok(c)
}

/// The specimen configuration a run shares with the others of a grid: the compaction does not
/// depend on the run's kn, μ or σ2, so it uses the base configuration's grains.
fn specimen_config(base: &TriaxialConfig, run: &TriaxialConfig) -> TriaxialConfig {
    TriaxialConfig {
        grains: base.grains.clone(),
        loading: base.loading.clone(),
        ..run.clone()
    }
}

/// One triaxial run of `run` on the compacted specimen of `base` (cached).
pub fn run_on(
    base: &TriaxialConfig,
    run: &TriaxialConfig,
    progress: &mut dyn FnMut(TriaxialProgress),
) -> DemResult<TriaxialRun> {
    let specimen: CompactedSpecimen =
        triaxial::load_or_compact(&specimen_config(base, run), progress)?;
    triaxial::run(run, &specimen, progress)
}

/// Misfit against the lab points, kPa (see the module docs).
pub fn misfit_kpa(samples: &[TriaxialSample], lab: &[[f64; 2]]) -> f64 {
    if lab.is_empty() {
        return 0.0;
    }
    let s: f64 = lab
        .iter()
        .map(|p| (deviator_at(samples, p[0]) - p[1]).powi(2))
        .sum();
    (s / lab.len() as f64).sqrt()
}

/// One row of the calibration table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationRow {
    /// kn = ks, N/m.
    pub kn: f64,
    /// μ.
    pub mu: f64,
    /// Deviator at 4 % strain, kPa.
    pub deviator_at_4pct_kpa: f64,
    /// Peak deviator (smoothed curve), kPa.
    pub peak_kpa: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    /// "hardening" or "softening".
    pub behaviour: String,
    /// Misfit to the lab curve, kPa.
    pub misfit_kpa: f64,
    /// Porosity when shearing started.
    pub porosity_initial: f64,
    /// Wall time of the run, s.
    pub wall_s: f64,
}

/// A grid point whose run failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailedPoint {
    /// kn = ks, N/m.
    pub kn: f64,
    /// μ.
    pub mu: f64,
    /// Why.
    pub error: String,
}

/// A finished calibration.
pub struct Calibration {
    /// Rows of the runs that finished, in grid order (kn outer, μ inner).
    pub rows: Vec<CalibrationRow>,
    /// Their runs, same order.
    pub runs: Vec<TriaxialRun>,
    /// Grid points whose run failed (the others still count).
    pub failed: Vec<FailedPoint>,
    /// Index of the best fit (smallest misfit) in `rows`.
    pub best: usize,
}

/// Checks every point of the grid before hours of runs; the error names the point.
pub fn check_grid(base: &TriaxialConfig, kns: &[f64], mus: &[f64]) -> anyhow::Result<()> {
    use anyhow::Context as _;
    for (k, m) in kns.iter().flat_map(|k| mus.iter().map(move |m| (*k, *m))) {
        with_overrides(
            base,
            &TriaxialOverrides {
                kn_n_per_m: Some(k),
                mu: Some(m),
                confining_kpa: None,
            },
        )
        .with_context(|| format!("grid point kn = {k}, mu = {m}"))?;
    }
    Ok(())
}

impl Calibration {
    /// The best fit's row.
    pub fn best_row(&self) -> &CalibrationRow {
        &self.rows[self.best]
    }

    /// Whether the best fit lies on the edge of a grid axis of more than one value (then the
    /// lab curve may lie outside the grid, and the grid should be widened).
    pub fn best_on_edge(&self, kns: &[f64], mus: &[f64]) -> bool {
        let edge = |v: f64, all: &[f64]| {
            all.len() > 1
                && (v == all.iter().copied().fold(f64::INFINITY, f64::min)
                    || v == all.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        };
        let b = self.best_row();
        edge(b.kn, kns) || edge(b.mu, mus)
    }

    /// The header of the fitted landing configuration: what it was fitted against, the
    /// parameters and the misfit, and where the rest came from.
    pub fn fitted_header(&self, base: &TriaxialConfig, landing_config: &Path) -> String {
        let b = self.best_row();
        format!(
            "Landing configuration with the dust contact law fitted by `lunar-dust calibrate`\n\
             against {} at sigma2 = {} kPa: kn = ks = {:.3e} N/m, mu = {} (misfit {:.1} kPa).\n\
             Everything else from {}.",
            base.lab_curve.name,
            base.loading.confining_kpa,
            b.kn,
            b.mu,
            b.misfit_kpa,
            landing_config.display()
        )
    }
}

/// Runs the grid. A point whose run fails is recorded in [`Calibration::failed`] and the grid
/// goes on; it is an error only if every point fails.
pub fn calibrate(
    base: &TriaxialConfig,
    kns: &[f64],
    mus: &[f64],
    progress: &mut dyn FnMut(usize, usize, TriaxialProgress),
) -> anyhow::Result<Calibration> {
    anyhow::ensure!(!kns.is_empty() && !mus.is_empty(), "the grid is empty");
    let total = kns.len() * mus.len();
    let mut rows = Vec::with_capacity(total);
    let mut runs = Vec::with_capacity(total);
    let mut failed = Vec::new();
    // One compacted specimen serves the whole grid: read (or made) once.
    let specimen = triaxial::load_or_compact(base, &mut |p| progress(0, total, p))?;
    for &kn in kns {
        for &mu in mus {
            let k = runs.len() + failed.len();
            let cfg = with_overrides(
                base,
                &TriaxialOverrides {
                    kn_n_per_m: Some(kn),
                    mu: Some(mu),
                    confining_kpa: None,
                },
            )?;
            let r = match triaxial::run(&cfg, &specimen, &mut |p| progress(k, total, p)) {
                Ok(r) => r,
                Err(e) => {
                    tracing::warn!("calibration point kn = {kn}, mu = {mu} failed: {e}");
                    failed.push(FailedPoint {
                        kn,
                        mu,
                        error: e.to_string(),
                    });
                    continue;
                }
            };
            let s = &r.summary;
            rows.push(CalibrationRow {
                kn,
                mu,
                deviator_at_4pct_kpa: s.deviator_at_4pct_kpa,
                peak_kpa: s.peak_kpa,
                peak_strain: s.peak_strain,
                behaviour: s.behaviour().into(),
                misfit_kpa: misfit_kpa(&r.samples, &base.lab_curve.points),
                porosity_initial: s.porosity_initial,
                wall_s: s.wall_s,
            });
            runs.push(r);
        }
    }
    let Some(best) =
        (0..rows.len()).min_by(|&a, &b| rows[a].misfit_kpa.total_cmp(&rows[b].misfit_kpa))
    else {
        anyhow::bail!(
            "every calibration run failed; the first: kn = {}, mu = {}: {}",
            failed[0].kn,
            failed[0].mu,
            failed[0].error
        );
    };
    Ok(Calibration {
        rows,
        runs,
        failed,
        best,
    })
}

/// The calibration table as text.
pub fn table(c: &Calibration) -> String {
    let mut out = format!(
        "{:>10} {:>5} {:>14} {:>10} {:>11} {:>10} {:>11} {:>9} {:>7}\n",
        "kn N/m",
        "mu",
        "q at 4% kPa",
        "peak kPa",
        "peak strain",
        "behaviour",
        "misfit kPa",
        "porosity",
        "wall s"
    );
    for (i, r) in c.rows.iter().enumerate() {
        out.push_str(&format!(
            "{:>10.3e} {:>5.2} {:>14.1} {:>10.1} {:>11.4} {:>10} {:>11.1} {:>9.3} {:>7.0}{}\n",
            r.kn,
            r.mu,
            r.deviator_at_4pct_kpa,
            r.peak_kpa,
            r.peak_strain,
            r.behaviour,
            r.misfit_kpa,
            r.porosity_initial,
            r.wall_s,
            if i == c.best { "  <- best fit" } else { "" }
        ));
    }
    for f in &c.failed {
        out.push_str(&format!(
            "{:>10.3e} {:>5.2} failed: {}\n",
            f.kn, f.mu, f.error
        ));
    }
    out
}

/// JSON rows with the keys `kn`, `mu`, `deviator_at_4pct_kpa`, `peak_kpa`, `peak_strain`
/// (and the others of [`CalibrationRow`]).
pub fn json(c: &Calibration) -> String {
    serde_json::to_string_pretty(&c.rows).expect("rows serialise")
}

/// A landing configuration with the fitted dust contact law (kn = ks, μ), everything else
/// from `landing`.
pub fn fitted_landing(landing: &LandingConfig, kn: f64, mu: f64) -> LandingConfig {
    let mut out = landing.clone();
    out.dust.normal_stiffness_n_per_m = kn;
    out.dust.tangential_stiffness_n_per_m = kn;
    out.dust.friction_coefficient = mu;
    out
}

/// Writes a landing configuration as YAML, with a header saying where it came from; the file
/// loads back with [`LandingConfig::load`].
pub fn write_landing(path: &Path, cfg: &LandingConfig, header: &str) -> anyhow::Result<()> {
    let body = serde_saphyr::to_string(cfg)?;
    let mut text = String::new();
    for line in header.lines() {
        text.push_str("# ");
        text.push_str(line);
        text.push('\n');
    }
    text.push_str(&body);
    // Refuse to write what would not load back.
    LandingConfig::from_yaml(&text, &path.display().to_string())?;
    crate::fsutil::write_atomic(path, text.as_bytes())
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    Ok(())
}
