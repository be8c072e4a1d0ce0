//! `lunar-dust calibrate`: a grid of triaxial runs against the lab curve, the best fit written
//! as a landing configuration.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use lunar_dust::calibrate;

use super::load;
use super::progress::TriaxialBars;
use super::triaxial::TriaxialCommon;

/// Arguments of `calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub common: TriaxialCommon,
    /// Stiffness values kn = ks, N/m.
    #[arg(long, value_delimiter = ',', default_value = "1e5,2.5e5,5e5")]
    pub kn: Vec<f64>,
    /// Friction values.
    #[arg(long, value_delimiter = ',', default_value = "0.2,0.3,0.4,0.5")]
    pub mu: Vec<f64>,
    /// Print the table as JSON (an array of objects).
    #[arg(long)]
    pub json: bool,
    /// The landing configuration the fit is written into.
    #[arg(long, default_value = "config/paper_disc.yaml")]
    pub landing_config: PathBuf,
    /// Where the fitted landing configuration is written.
    #[arg(long, default_value = "fitted_landing.yaml")]
    pub out_config: PathBuf,
    /// Directory for each run's CSV and a PNG of all curves (optional).
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
}

/// Runs `calibrate`.
pub fn run(a: CalibrateArgs) -> Result<()> {
    let mut base = a.common.load()?;
    if let Some(s) = a.common.confining_kpa {
        base.loading.confining_kpa = s;
        base.validate()?;
    }
    // Check the landing configuration and the grid before hours of runs.
    let landing = load(&a.landing_config)?;
    calibrate::check_grid(&base, &a.kn, &a.mu)?;
    let mut bars = TriaxialBars::new(a.common.quiet);
    let c = calibrate::calibrate(&base, &a.kn, &a.mu, &mut |k, n, p| {
        bars.prefix = format!("run {}/{n}: ", k + 1);
        bars.update(p)
    });
    bars.finish();
    let c = c?;
    if let Some(dir) = &a.out_dir {
        write_runs(dir, &c, &base)?;
    }
    let best = c.best_row();
    if c.best_on_edge(&a.kn, &a.mu) {
        eprintln!(
            "warning: the best fit (kn = {:.3e} N/m, mu = {}) lies on the grid's edge: the lab curve may be outside the grid; widen it",
            best.kn, best.mu
        );
    }
    let fitted = calibrate::fitted_landing(&landing, best.kn, best.mu);
    calibrate::write_landing(
        &a.out_config,
        &fitted,
        &c.fitted_header(&base, &a.landing_config),
    )?;
    if a.json {
        println!("{}", calibrate::json(&c));
        for f in &c.failed {
            eprintln!("failed: kn = {}, mu = {}: {}", f.kn, f.mu, f.error);
        }
    } else {
        print!("{}", calibrate::table(&c));
        println!(
            "best fit: kn = ks = {:.3e} N/m, mu = {} (deviator at 4 % {:.1} kPa vs the lab's curve; misfit {:.1} kPa); written to {}",
            best.kn,
            best.mu,
            best.deviator_at_4pct_kpa,
            best.misfit_kpa,
            a.out_config.display()
        );
    }
    Ok(())
}

/// Each run's CSV and (feature `plots`) a PNG of every curve with the lab points.
fn write_runs(
    dir: &std::path::Path,
    c: &calibrate::Calibration,
    base: &lunar_dust::config::TriaxialConfig,
) -> Result<()> {
    use anyhow::Context as _;
    use lunar_dust::scenario::triaxial;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for (r, run) in c.rows.iter().zip(&c.runs) {
        let name = format!("triaxial_kn{:.0e}_mu{:.2}.csv", r.kn, r.mu);
        super::write_file(&dir.join(name), &triaxial::to_csv(&run.samples))?;
    }
    #[cfg(feature = "plots")]
    {
        let series: Vec<_> = c
            .rows
            .iter()
            .zip(&c.runs)
            .map(|(r, run)| {
                super::triaxial::curve_series(format!("kn {:.1e}, mu {}", r.kn, r.mu), &run.samples)
            })
            .collect();
        let png = dir.join("calibration.png");
        lunar_dust::plot::stress_strain(
            &png,
            &format!("calibration at sigma2 = {} kPa", base.loading.confining_kpa),
            &series,
            &base.lab_curve.name,
            &base.lab_curve.points,
        )
        .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", png.display()))?;
    }
    #[cfg(not(feature = "plots"))]
    let _ = base;
    Ok(())
}
