//! `lunar-dust descend --with-bed`: the plume on the DEM bed, then the touchdown on it beside
//! the same touchdown on the un-blown bed (JSON keys, CSV and figures).

use std::path::Path;

use anyhow::{Context, Result};

use lunar_dust::config::LandingConfig;
use lunar_dust::plume::config::PlumeConfig;
use lunar_dust::plume::descent::DescentSample;
use lunar_dust::predict::Predictor;
use lunar_dust::predict::blown::{BlownPrediction, predict_blown};

use super::progress::Bars;
use super::write_file;

/// Runs the blown-bed prediction of `samples` on the bed of `landing`, writes its CSV and
/// figures into `out`, and returns its JSON keys.
pub fn run(
    cfg: &PlumeConfig,
    landing: &Path,
    samples: &[DescentSample],
    out: &Path,
    quiet: bool,
) -> Result<(BlownPrediction, serde_json::Value)> {
    let lc = LandingConfig::load(landing)?;
    let mut bars = Bars::new(quiet);
    let predictor = Predictor::new(lc, &mut |p| bars.update(p))?;
    let b = predict_blown(&predictor, cfg, samples, &mut |p| bars.update(p))
        .with_context(|| format!("the plume on the bed of {}", landing.display()))?;
    bars.finish();
    let json = serde_json::to_value(&b)?;
    let mut csv = String::from(
        "time_s,altitude_m,thrust_n,crater_depth_m,crater_centre_depth_m,crater_radius_m,crater_reaches_edge,grains_in_bed,grains_handed_off,handed_off_per_s,exposed,awake\n",
    );
    for s in &b.samples {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            s.time_s,
            s.altitude_m,
            s.thrust_n,
            s.crater_depth_m,
            s.crater_centre_depth_m,
            s.crater_radius_m,
            s.crater_reaches_edge,
            s.grains_in_bed,
            s.grains_handed_off,
            s.handed_off_per_s,
            s.exposed,
            s.awake
        ));
    }
    write_file(&out.join("bed.csv"), &csv)?;
    let mut csv = String::from("time_s,altitude_m");
    for r in &b.ring_radius_m {
        csv.push_str(&format!(",depth_m_at_{r:.4}_m"));
    }
    csv.push('\n');
    for (s, p) in b.samples.iter().zip(&b.crater_profiles_m) {
        csv.push_str(&format!("{},{}", s.time_s, s.altitude_m));
        for d in p {
            csv.push_str(&format!(",{d}"));
        }
        csv.push('\n');
    }
    write_file(&out.join("crater_profile.csv"), &csv)?;
    let mut csv = String::from(
        "time_s,altitude_m,diameter_m,exit_angle_deg,exit_speed_mps,launch_angle_deg,launch_speed_mps,range_m,peak_height_m\n",
    );
    for h in &b.handoffs {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            h.time_s,
            h.altitude_m,
            h.diameter_m,
            h.exit_angle_deg,
            h.exit_speed_mps,
            h.launch_angle_deg,
            h.launch_speed_mps,
            h.range_m,
            h.peak_height_m
        ));
    }
    write_file(&out.join("handoffs.csv"), &csv)?;
    #[cfg(feature = "plots")]
    figures(cfg, &b, out)?;
    Ok((b, json))
}

#[cfg(feature = "plots")]
fn figures(cfg: &PlumeConfig, b: &BlownPrediction, out: &Path) -> Result<()> {
    use lunar_dust::plot::{Series, lines};
    let short = cfg.lander.name.split(" (").next().unwrap_or_default();
    // The crater's profile at about six instants of the descent, the last at contact.
    let n = b.samples.len();
    let picks: Vec<usize> = if n <= 6 {
        (0..n).collect()
    } else {
        (0..6).map(|k| k * (n - 1) / 5).collect()
    };
    let series: Vec<Series> = picks
        .iter()
        .map(|&k| Series {
            label: format!(
                "t = {:.2} s, nozzle at {:.2} m",
                b.samples[k].time_s, b.samples[k].altitude_m
            ),
            points: b
                .ring_radius_m
                .iter()
                .zip(&b.crater_profiles_m[k])
                .map(|(r, d)| (100.0 * r, -100.0 * d))
                .collect(),
        })
        .collect();
    lines(
        &out.join("crater_profile.png"),
        &format!("{short}: the crater in the DEM bed"),
        "distance from the point under the nozzle, cm",
        "surface change, cm",
        &series,
    )
    .map_err(|e| anyhow::anyhow!("crater_profile.png: {e}"))?;
    lines(
        &out.join("crater_depth.png"),
        &format!("{short}: crater depth against the nozzle's altitude"),
        "nozzle-exit altitude, m",
        "crater depth, cm",
        &[Series {
            label: String::new(),
            points: b
                .samples
                .iter()
                .map(|s| (s.altitude_m, 100.0 * s.crater_depth_m))
                .collect(),
        }],
    )
    .map_err(|e| anyhow::anyhow!("crater_depth.png: {e}"))?;
    let count = |p: &lunar_dust::predict::Prediction| {
        p.time_s
            .iter()
            .zip(&p.levitated_count)
            .map(|(t, c)| (*t, *c as f64))
            .collect::<Vec<_>>()
    };
    lines(
        &out.join("touchdowns.png"),
        &format!("{short}: levitated grains after touchdown"),
        "time after first contact, s",
        "levitated grains",
        &[
            Series {
                label: "blown bed".into(),
                points: count(&b.touchdown),
            },
            Series {
                label: "un-blown bed".into(),
                points: count(&b.touchdown_unblown),
            },
        ],
    )
    .map_err(|e| anyhow::anyhow!("touchdowns.png: {e}"))?;
    Ok(())
}
