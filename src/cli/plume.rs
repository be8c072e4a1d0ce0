//! `lunar-dust plume`: the engine plume's steady state at one altitude and thrust.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use nalgebra::{Unit, UnitQuaternion, Vector3};

use lunar_dust::plume::config::PlumeConfig;
use lunar_dust::plume::steady::{PlumeInput, steady_state};

/// Arguments of `plume`.
#[derive(Args)]
pub struct PlumeArgs {
    /// Plume configuration (YAML): config/plume_apollo_lm.yaml or config/plume_change4.yaml.
    #[arg(long, default_value = "config/plume_apollo_lm.yaml")]
    pub config: PathBuf,
    /// Height of the nozzle exit above the surface, m.
    #[arg(long, allow_negative_numbers = true)]
    pub altitude_m: f64,
    /// Total thrust, N (default: the lander's lunar weight, as in a hover).
    #[arg(long, allow_negative_numbers = true)]
    pub thrust_n: Option<f64>,
    /// Tilt of the lander from upright, degrees (about the body x axis).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub tilt_deg: f64,
    /// Skip the onset altitude's bisection (about 22 more surface fields).
    #[arg(long)]
    pub no_onset: bool,
    /// Print the whole steady state as JSON instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// Runs `plume`.
pub fn run(a: PlumeArgs) -> Result<()> {
    let cfg = PlumeConfig::load(&a.config)?;
    let input = PlumeInput {
        altitude_m: a.altitude_m,
        thrust_n: a.thrust_n.unwrap_or_else(|| cfg.hover_thrust_n()),
        attitude: UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::x()),
            a.tilt_deg.to_radians(),
        ),
    };
    let s = steady_state(&cfg, &input, !a.no_onset)
        .with_context(|| format!("the plume of {}", a.config.display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    println!(
        "{}: nozzle exit at {:.2} m, thrust {:.0} N, tilt {:.1} deg",
        cfg.lander.name, s.altitude_m, s.thrust_n, a.tilt_deg
    );
    println!(
        "surface force {:.0} N, stagnation pressure {:.2} Pa, peak shear {:.3} Pa",
        s.surface_force_n, s.stagnation_pressure_pa, s.peak_shear_stress_pa
    );
    println!("erosion {:.1} kg/s", s.erosion_rate_kg_per_s);
    if let Some(e) = &s.ejecta {
        let deg = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
        println!(
            "ejecta: {:.0} % of the mass leaves the gas; launch angle median {} deg, p90 {} deg; \
             fastest {:.0} m/s (gas limit {:.0} m/s)",
            100.0 * e.escaped_fraction,
            deg(e.angle_median_deg),
            deg(e.angle_p90_deg),
            e.max_speed_mps,
            e.limiting_speed_mps
        );
        println!("  diameter um   median speed m/s   median angle deg   median range m");
        for c in &e.by_size {
            let f = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |v| format!("{v:.p$}"));
            println!(
                "  {:>11.1}   {:>16}   {:>16}   {:>14}",
                c.diameter_um,
                f(c.median_speed_mps, 0),
                f(c.median_angle_deg, 2),
                f(c.median_range_m, 0)
            );
        }
    }
    match s.onset_altitude_m {
        Some(h) => println!(
            "onset of erosion at this thrust: nozzle exit at {:.2} m ({:.2} m above the footpads)",
            h,
            h - cfg.lander.reference_above_footpads_m
        ),
        None if !a.no_onset => println!("no erosion at this thrust from 0.1 m up"),
        None => {}
    }
    println!("({:.1} ms)", s.wall_time_s * 1e3);
    Ok(())
}
