//! Calibration of the grains' contact law against a lab triaxial curve (the paper's route to
//! its landing parameters): run the triaxial test over a grid of kn = ks, μ and μr with one
//! membrane model ([`grid`]), compare each curve with the lab's, name the best fit and write
//! it into a landing configuration.
//!
//! **Misfit** of a run: the root mean square of the run's smoothed curve (running mean over
//! ±0.5 % strain, as the summary's) minus the lab curve (linear between its points), sampled
//! every 0.5 % strain from the lab curve's first point to its last, kPa. The whole measured
//! curve counts, so a run that reaches the lab's value at 4 % but not its plateau fits worse.
//! The row also gives the relative error at 4 % and the largest one over 6–10 % strain (the
//! two figures a fit is judged by).

pub mod grid;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::triaxial::MembraneModel;
use crate::config::{ConfigError, LandingConfig, TriaxialConfig};
use crate::dem::DemResult;
use crate::scenario::triaxial::{
    self, CompactedSpecimen, TriaxialProgress, TriaxialRun, TriaxialSample, smoothed,
};

pub use grid::{CalibrationGrid, GridPoint, run_grid};

/// Values a command line may put over the configuration's.
#[derive(Clone, Copy, Debug, Default)]
pub struct TriaxialOverrides {
    /// Grain contact stiffness kn = ks, N/m.
    pub kn_n_per_m: Option<f64>,
    /// Grain friction μ.
    pub mu: Option<f64>,
    /// Grain rolling friction μr (the cap of the rolling torque, `μr·R*·Fn`).
    pub mu_r: Option<f64>,
    /// The membrane's model.
    pub membrane: Option<MembraneModel>,
    /// Confining stress σ2, kPa.
    pub confining_kpa: Option<f64>,
    /// Grain friction while the specimen is compacted in the mould (its packing density).
    pub compaction_friction: Option<f64>,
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
    if let Some(m) = o.mu_r {
        c.grains.rolling_friction_coefficient = m;
    }
    if let Some(m) = o.membrane {
        c.membrane.model = m;
    }
    if let Some(s) = o.confining_kpa {
        c.loading.confining_kpa = s;
    }
    if let Some(f) = o.compaction_friction {
        c.preparation.compaction_friction = f;
    }
    c.validate()?;
    Ok(c)
}

/// The specimen configuration a run shares with the others of a grid: the compaction does not
/// depend on the run's kn, μ, μr, membrane or σ2, so it uses the base configuration's grains
/// (and the run's preparation, its compaction friction among it).
pub fn specimen_config(base: &TriaxialConfig, run: &TriaxialConfig) -> TriaxialConfig {
    TriaxialConfig {
        grains: base.grains.clone(),
        loading: base.loading.clone(),
        membrane: base.membrane.clone(),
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

/// The lab curve at strain `e`: linear between its points, constant beyond its ends.
pub fn lab_at(lab: &[[f64; 2]], e: f64) -> f64 {
    match lab {
        [] => f64::NAN,
        [only] => only[1],
        _ => {
            if e <= lab[0][0] {
                return lab[0][1];
            }
            for w in lab.windows(2) {
                if e <= w[1][0] {
                    let t = (e - w[0][0]) / (w[1][0] - w[0][0]);
                    return w[0][1] + t * (w[1][1] - w[0][1]);
                }
            }
            lab[lab.len() - 1][1]
        }
    }
}

/// The run's smoothed curve at strain `e` (the summary's smoothing, ±0.5 % strain).
fn smoothed_at(curve: &[(f64, f64)], e: f64) -> f64 {
    for w in curve.windows(2) {
        if e >= w[0].0 && e <= w[1].0 {
            let t = (e - w[0].0) / (w[1].0 - w[0].0).max(f64::MIN_POSITIVE);
            return w[0].1 + t * (w[1].1 - w[0].1);
        }
    }
    curve.last().map_or(f64::NAN, |p| p.1)
}

/// Strains the misfit samples: every 0.5 % from the lab curve's first point to its last.
fn misfit_strains(lab: &[[f64; 2]]) -> Vec<f64> {
    let (Some(first), Some(last)) = (lab.first(), lab.last()) else {
        return Vec::new();
    };
    let n = ((last[0] - first[0]) / 0.005).round().max(0.0) as usize;
    (0..=n)
        .map(|i| first[0] + (last[0] - first[0]) * i as f64 / n.max(1) as f64)
        .collect()
}

/// The curve smoothed over ±0.5 % strain, as the run's summary smooths it (the rows'
/// spacing read off the rows after the first, which stands for the consolidated state).
fn smoothed_curve(samples: &[TriaxialSample]) -> Vec<(f64, f64)> {
    let step = match samples {
        [_, a, b, ..] => (b.axial_strain - a.axial_strain).max(1e-6),
        _ => 0.0025,
    };
    smoothed(samples, ((0.005 / step).round() as usize).max(1))
}

/// Misfit against the lab curve, kPa (see the module docs).
pub fn misfit_kpa(samples: &[TriaxialSample], lab: &[[f64; 2]]) -> f64 {
    let strains = misfit_strains(lab);
    if strains.is_empty() || samples.is_empty() {
        return 0.0;
    }
    let curve = smoothed_curve(samples);
    let s: f64 = strains
        .iter()
        .map(|&e| (smoothed_at(&curve, e) - lab_at(lab, e)).powi(2))
        .sum();
    (s / strains.len() as f64).sqrt()
}

/// The run's smoothed curve against the lab's at 4 % strain, relative: `(q − q_lab)/q_lab`.
pub fn error_at_4pct(samples: &[TriaxialSample], lab: &[[f64; 2]]) -> f64 {
    let curve = smoothed_curve(samples);
    (smoothed_at(&curve, 0.04) - lab_at(lab, 0.04)) / lab_at(lab, 0.04)
}

/// The largest relative deviation of the run's smoothed curve from the lab's over 6–10 %
/// strain (sampled every 0.5 %), signed as the deviation it is.
pub fn error_6_to_10pct(samples: &[TriaxialSample], lab: &[[f64; 2]]) -> f64 {
    let curve = smoothed_curve(samples);
    (0..=8)
        .map(|i| 0.06 + 0.005 * i as f64)
        .map(|e| (smoothed_at(&curve, e) - lab_at(lab, e)) / lab_at(lab, e))
        .fold(0.0, |acc: f64, d| if d.abs() > acc.abs() { d } else { acc })
}

/// Mobilised friction angle φ of a cohesionless specimen at deviator `q_kpa` under confining
/// `sigma3_kpa`: `sin φ = q / (q + 2σ3)` (Mohr–Coulomb at σ1 = σ3 + q), degrees.
pub fn friction_angle_deg(q_kpa: f64, sigma3_kpa: f64) -> f64 {
    (q_kpa / (q_kpa + 2.0 * sigma3_kpa)).asin().to_degrees()
}

/// One row of the calibration table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRow {
    /// The compaction friction that made the specimen (its packing density).
    pub compaction_friction: f64,
    /// kn = ks, N/m.
    pub kn: f64,
    /// μ.
    pub mu: f64,
    /// Rolling friction μr.
    pub mu_r: f64,
    /// The membrane's model ("physical" or "stiff").
    pub membrane: String,
    /// Deviator at 4 % strain, kPa.
    pub deviator_at_4pct_kpa: f64,
    /// Mobilised friction angle at 4 %, degrees ([`friction_angle_deg`]).
    pub friction_angle_at_4pct_deg: f64,
    /// Peak deviator (smoothed curve), kPa.
    pub peak_kpa: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    /// "hardening" or "softening".
    pub behaviour: String,
    /// Misfit to the lab curve, kPa (module docs).
    pub misfit_kpa: f64,
    /// [`error_at_4pct`].
    pub error_at_4pct: f64,
    /// [`error_6_to_10pct`].
    pub error_6_to_10pct: f64,
    /// The measured confining stress at 4 % (σ2 plus what the membrane's tension adds), kPa.
    pub confining_at_4pct_kpa: f64,
    /// Porosity when shearing started (solid volume over the membrane's enclosed volume).
    pub porosity_initial: f64,
    /// Inertial number of the loading.
    pub inertial_number: f64,
    /// Wall time of the run, s.
    pub wall_s: f64,
}

impl CalibrationRow {
    /// The row of `run` at grid point `p` against `lab`.
    pub fn of(p: &GridPoint, membrane: MembraneModel, run: &TriaxialRun, lab: &[[f64; 2]]) -> Self {
        let s = &run.summary;
        CalibrationRow {
            compaction_friction: p.compaction_friction,
            kn: p.kn,
            mu: p.mu,
            mu_r: p.mu_r,
            membrane: membrane.as_str().into(),
            deviator_at_4pct_kpa: s.deviator_at_4pct_kpa,
            friction_angle_at_4pct_deg: friction_angle_deg(s.deviator_at_4pct_kpa, s.confining_kpa),
            peak_kpa: s.peak_kpa,
            peak_strain: s.peak_strain,
            behaviour: s.behaviour().into(),
            misfit_kpa: misfit_kpa(&run.samples, lab),
            error_at_4pct: error_at_4pct(&run.samples, lab),
            error_6_to_10pct: error_6_to_10pct(&run.samples, lab),
            confining_at_4pct_kpa: s.confining_at_4pct_kpa,
            porosity_initial: s.porosity_initial,
            inertial_number: s.inertial_number,
            wall_s: s.wall_s,
        }
    }
}

/// A grid point whose run failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailedPoint {
    /// The point.
    pub point: GridPoint,
    /// Why.
    pub error: String,
}

/// A finished calibration (or one shard of it).
pub struct Calibration {
    /// Rows of the runs that finished, in grid order (compaction friction outer, then kn, μ,
    /// μr inner).
    pub rows: Vec<CalibrationRow>,
    /// Their runs, same order.
    pub runs: Vec<TriaxialRun>,
    /// Grid points whose run failed (the others still count).
    pub failed: Vec<FailedPoint>,
    /// Index of the best fit (smallest misfit) in `rows`.
    pub best: usize,
}

/// Checks every point of the grid before hours of runs; the error names the point.
pub fn check_grid(base: &TriaxialConfig, grid: &CalibrationGrid) -> anyhow::Result<()> {
    use anyhow::Context as _;
    anyhow::ensure!(
        !grid.compaction_friction.is_empty()
            && !grid.kn.is_empty()
            && !grid.mu.is_empty()
            && !grid.mu_r.is_empty(),
        "the grid is empty: --compaction-friction, --kn, --mu and --mu-r each need at least one value"
    );
    for p in grid.points() {
        grid.config(base, &p)
            .with_context(|| format!("grid point {p}"))?;
    }
    Ok(())
}

impl Calibration {
    /// The best fit's row.
    pub fn best_row(&self) -> &CalibrationRow {
        &self.rows[self.best]
    }

    /// The grid's axes on whose edge the best fit lies, among those of more than one value
    /// (then the lab curve may lie outside the grid, and the grid should be widened there).
    pub fn best_on_edge(&self, grid: &CalibrationGrid) -> Vec<&'static str> {
        let edge = |v: f64, all: &[f64]| {
            all.len() > 1
                && (v == all.iter().copied().fold(f64::INFINITY, f64::min)
                    || v == all.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        };
        let b = self.best_row();
        [
            (
                "compaction friction",
                b.compaction_friction,
                &grid.compaction_friction,
            ),
            ("kn", b.kn, &grid.kn),
            ("mu", b.mu, &grid.mu),
            ("mu_r", b.mu_r, &grid.mu_r),
        ]
        .into_iter()
        .filter(|(_, v, all)| edge(*v, all))
        .map(|(name, _, _)| name)
        .collect()
    }

    /// The header of the fitted landing configuration: what it was fitted against, the
    /// parameters and the misfit, and where the rest came from.
    pub fn fitted_header(&self, base: &TriaxialConfig, landing_config: &Path) -> String {
        let b = self.best_row();
        format!(
            "Landing configuration with the dust contact law fitted by `lunar-dust calibrate`\n\
             against {} at sigma2 = {} kPa with the {} membrane: kn = ks = {:.3e} N/m,\n\
             mu = {}, mu_r = {} (misfit {:.1} kPa; {:+.1} % at 4 % strain, {:+.1} % at most\n\
             over 6-10 %), on a specimen compacted with friction {} (porosity {:.3} when\n\
             shearing started). Everything else from {}.",
            base.lab_curve.name,
            base.loading.confining_kpa,
            b.membrane,
            b.kn,
            b.mu,
            b.mu_r,
            b.misfit_kpa,
            100.0 * b.error_at_4pct,
            100.0 * b.error_6_to_10pct,
            b.compaction_friction,
            b.porosity_initial,
            landing_config.display()
        )
    }
}

/// Runs the whole grid on this machine, `jobs` runs at a time (see [`run_grid`]).
pub fn calibrate(
    base: &TriaxialConfig,
    grid: &CalibrationGrid,
    jobs: usize,
    progress: &(dyn Fn(usize, usize, TriaxialProgress) + Sync),
) -> anyhow::Result<Calibration> {
    run_grid(base, grid, crate::study::Shard::ALL, jobs, None, progress)
}

/// The calibration table as text.
pub fn table(c: &Calibration) -> String {
    let mut out = format!(
        "{:>5} {:>10} {:>5} {:>5} {:>8} {:>7} {:>6} {:>8} {:>7} {:>10} {:>7} {:>7} {:>8} {:>8} {:>6}\n",
        "cf",
        "kn N/m",
        "mu",
        "mu_r",
        "membrane",
        "q4 kPa",
        "phi4",
        "peak kPa",
        "at",
        "behaviour",
        "misfit",
        "err 4%",
        "err 6-10",
        "porosity",
        "wall s"
    );
    for (i, r) in c.rows.iter().enumerate() {
        out.push_str(&format!(
            "{:>5.2} {:>10.3e} {:>5.2} {:>5.2} {:>8} {:>7.1} {:>6.1} {:>8.1} {:>6.1}% {:>10} {:>7.1} {:>6.1}% {:>7.1}% {:>8.3} {:>6.0}{}\n",
            r.compaction_friction,
            r.kn,
            r.mu,
            r.mu_r,
            r.membrane,
            r.deviator_at_4pct_kpa,
            r.friction_angle_at_4pct_deg,
            r.peak_kpa,
            100.0 * r.peak_strain,
            r.behaviour,
            r.misfit_kpa,
            100.0 * r.error_at_4pct,
            100.0 * r.error_6_to_10pct,
            r.porosity_initial,
            r.wall_s,
            if i == c.best { "  <- best fit" } else { "" }
        ));
    }
    for f in &c.failed {
        out.push_str(&format!("{} failed: {}\n", f.point, f.error));
    }
    out
}

/// JSON rows with the keys of [`CalibrationRow`] (`kn`, `mu`, `mu_r`, `membrane`,
/// `deviator_at_4pct_kpa`, ...).
pub fn json(c: &Calibration) -> String {
    serde_json::to_string_pretty(&c.rows).expect("rows serialise")
}

/// A landing configuration with the fitted dust contact law (kn = ks, μ, μr and the grains'
/// rolling damping), everything else from `landing`.
pub fn fitted_landing(
    landing: &LandingConfig,
    base: &TriaxialConfig,
    row: &CalibrationRow,
) -> LandingConfig {
    let mut out = landing.clone();
    out.dust.normal_stiffness_n_per_m = row.kn;
    out.dust.tangential_stiffness_n_per_m = row.kn;
    out.dust.friction_coefficient = row.mu;
    out.dust.rolling_friction_coefficient = row.mu_r;
    out.dust.rolling_damping_ratio = if row.mu_r > 0.0 {
        base.grains.rolling_damping_ratio
    } else {
        0.0
    };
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lab_curve_is_linear_between_its_points() {
        let lab = [[0.04, 97.0], [0.05, 100.0], [0.10, 100.0]];
        assert!((lab_at(&lab, 0.045) - 98.5).abs() < 1e-12);
        assert_eq!(lab_at(&lab, 0.0), 97.0);
        assert_eq!(lab_at(&lab, 0.2), 100.0);
    }

    #[test]
    fn the_friction_angle_of_the_lab_is_41_degrees() {
        // sin φ = 97 / (97 + 52) = 0.651: φ = 40.6°.
        assert!((friction_angle_deg(97.0, 26.0) - 40.6).abs() < 0.05);
    }
}
