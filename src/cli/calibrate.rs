//! `lunar-dust calibrate`: a grid of triaxial runs against the lab curve, the best fit written
//! as a landing configuration.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use lunar_dust::calibrate;
use lunar_dust::config::triaxial::MembraneModel;
use lunar_dust::study::Shard;

use super::load;
use super::progress::TriaxialBars;
use super::triaxial::TriaxialCommon;

/// Arguments of `calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub common: TriaxialCommon,
    /// Compaction friction values: they set the specimen's packing density (more friction, a
    /// looser packing, where the grains can hold one), each value compacted once (default: the
    /// config's).
    #[arg(long, value_delimiter = ',')]
    pub compaction_friction: Option<Vec<f64>>,
    /// Stiffness values kn = ks, N/m (they set the initial modulus).
    #[arg(long, value_delimiter = ',', default_value = "1e5")]
    pub kn: Vec<f64>,
    /// Friction values.
    #[arg(long, value_delimiter = ',', default_value = "0.3,0.5,0.7")]
    pub mu: Vec<f64>,
    /// Rolling friction values (0: no rolling resistance).
    #[arg(long = "mu-r", value_delimiter = ',', default_value = "0,0.1,0.2,0.4")]
    pub mu_r: Vec<f64>,
    /// The membrane of every run: physical (the lab's latex) or stiff (a bonded boundary of the
    /// paper's kind) (default: the config's).
    #[arg(long)]
    pub membrane: Option<MembraneModel>,
    /// Runs at a time (default: one per core, each on one thread; results do not depend on it).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard K/N of the grid (point i when i mod N = K) into --out-dir; the whole
    /// grid over the same --out-dir then takes the shards' points and fits.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Print the table as JSON (an array of objects).
    #[arg(long)]
    pub json: bool,
    /// The landing configuration the fit is written into.
    #[arg(long, default_value = "config/paper_disc.yaml")]
    pub landing_config: PathBuf,
    /// Where the fitted landing configuration is written.
    #[arg(long, default_value = "fitted_landing.yaml")]
    pub out_config: PathBuf,
    /// Directory for each point's result (`points/`, reused by a later call), each run's CSV
    /// and a PNG of all curves.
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
    let grid = calibrate::CalibrationGrid {
        compaction_friction: a
            .compaction_friction
            .clone()
            .unwrap_or_else(|| vec![base.preparation.compaction_friction]),
        kn: a.kn.clone(),
        mu: a.mu.clone(),
        mu_r: a.mu_r.clone(),
        membrane: a.membrane.unwrap_or(base.membrane.model),
    };
    // Check the landing configuration and the grid before hours of runs.
    let landing = load(&a.landing_config)?;
    calibrate::check_grid(&base, &grid)?;
    let shard = a.shard.unwrap_or(Shard::ALL);
    if a.shard.is_some() && a.out_dir.is_none() {
        anyhow::bail!("--shard needs --out-dir: the shards' points meet there");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match a.jobs {
        Some(0) => anyhow::bail!("--jobs must be at least 1"),
        Some(j) => j,
        None if base.threads > 0 => (cores / base.threads).max(1),
        None => cores,
    };
    let bars = std::sync::Mutex::new(TriaxialBars::new(a.common.quiet || jobs > 1));
    let c = calibrate::run_grid(
        &base,
        &grid,
        shard,
        jobs,
        a.out_dir.as_deref(),
        &|k, n, p| {
            let mut b = bars.lock().unwrap_or_else(|e| e.into_inner());
            b.prefix = format!("run {}/{n}: ", k + 1);
            b.update(p)
        },
    );
    bars.lock().unwrap_or_else(|e| e.into_inner()).finish();
    let c = c?;
    if let Some(dir) = &a.out_dir {
        write_runs(dir, &c, &base)?;
    }
    if a.json {
        println!("{}", calibrate::json(&c));
        for f in &c.failed {
            eprintln!("failed: {}: {}", f.point, f.error);
        }
    } else {
        print!("{}", calibrate::table(&c));
    }
    if a.shard.is_some() {
        eprintln!(
            "shard {}/{}: {} points done; run the whole grid with the same --out-dir for the fit",
            shard.index,
            shard.count,
            c.rows.len()
        );
        return Ok(());
    }
    let best = c.best_row();
    let edges = c.best_on_edge(&grid);
    if !edges.is_empty() {
        eprintln!(
            "warning: the best fit (compaction friction {}, kn = {:.3e} N/m, mu = {}, mu_r = {}) lies on the grid's edge in {}: the lab curve may be outside the grid; widen it",
            best.compaction_friction,
            best.kn,
            best.mu,
            best.mu_r,
            edges.join(", ")
        );
    }
    let fitted = calibrate::fitted_landing(&landing, &base, best);
    calibrate::write_landing(
        &a.out_config,
        &fitted,
        &c.fitted_header(&base, &a.landing_config),
    )?;
    let msg = format!(
        "best fit ({} membrane): kn = ks = {:.3e} N/m, mu = {}, mu_r = {}, on the specimen of compaction friction {} (porosity {:.3}): deviator at 4 % {:.1} kPa ({:+.1} % against the lab), at most {:+.1} % over 6-10 %, misfit {:.1} kPa; written to {}",
        best.membrane,
        best.kn,
        best.mu,
        best.mu_r,
        best.compaction_friction,
        best.porosity_initial,
        best.deviator_at_4pct_kpa,
        100.0 * best.error_at_4pct,
        100.0 * best.error_6_to_10pct,
        best.misfit_kpa,
        a.out_config.display()
    );
    if a.json {
        eprintln!("{msg}");
    } else {
        println!("{msg}");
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
        let name = format!(
            "triaxial_cf{:.2}_kn{:.0e}_mu{:.2}_mur{:.2}_{}.csv",
            r.compaction_friction, r.kn, r.mu, r.mu_r, r.membrane
        );
        super::write_file(&dir.join(name), &triaxial::to_csv(&run.samples))?;
    }
    #[cfg(feature = "plots")]
    {
        let series: Vec<_> = c
            .rows
            .iter()
            .zip(&c.runs)
            .map(|(r, run)| {
                super::triaxial::curve_series(
                    format!(
                        "cf {}, kn {:.1e}, mu {}, mu_r {}",
                        r.compaction_friction, r.kn, r.mu, r.mu_r
                    ),
                    &run.samples,
                )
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
