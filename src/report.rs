//! Writing predictions out: `prediction.json`, CSV series, the summary table, and for a sweep
//! `sweep.csv` with one row per case.

use std::path::Path;

use crate::fsutil::write_atomic;
use crate::predict::Prediction;

/// Creates `dir` and writes `prediction.json`, `series.csv`, `snapshots.csv` and (feature
/// `plots`) the figures, titled `label`.
pub fn write_prediction(dir: &Path, p: &Prediction, label: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_atomic(
        &dir.join("prediction.json"),
        serde_json::to_string_pretty(p)?.as_bytes(),
    )?;
    let mut s = String::from("time_s,levitated_count,max_height_m,cloud_top_m,mean_vz_mps\n");
    for i in 0..p.time_s.len() {
        s += &format!(
            "{:.6},{},{:.6},{:.6},{:.6}\n",
            p.time_s[i],
            p.levitated_count[i],
            p.max_height_series_m[i],
            p.cloud_top_series_m[i],
            p.mean_vz_mps[i]
        );
    }
    write_atomic(&dir.join("series.csv"), s.as_bytes())?;
    let mut s = String::from("time_s,band_bottom_m,band_top_m,count\n");
    for h in &p.snapshots {
        for (b, c) in h.band_bottom_m.iter().zip(&h.count) {
            s += &format!("{:.6},{:.4},{:.4},{}\n", h.time_s, b, b + h.band_m, c);
        }
    }
    write_atomic(&dir.join("snapshots.csv"), s.as_bytes())?;
    #[cfg(feature = "plots")]
    crate::plot::prediction_figures(dir, p, label).map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
    #[cfg(not(feature = "plots"))]
    let _ = label;
    Ok(())
}

/// A short label of a prediction's case for legends and titles: speed, angle, stiffness.
pub fn label(p: &Prediction) -> String {
    format!(
        "{:.1} m/s, {:.0} deg, k = {:.2e} N/m",
        p.touchdown_speed_mps, p.touchdown_angle_deg, p.dust_stiffness_n_per_m
    )
}

/// The summary table of one prediction.
pub fn summary(p: &Prediction) -> String {
    let mut s = String::new();
    let mut row = |k: &str, v: String| s += &format!("  {k:<34} {v}\n");
    row(
        "touchdown",
        format!(
            "{:.3} m/s, {:.1} deg from vertical, azimuth {:.1} deg, disc tilt {:.1} deg",
            p.touchdown_speed_mps,
            p.touchdown_angle_deg,
            p.touchdown_azimuth_deg,
            p.lander_tilt_deg
        ),
    );
    row(
        "dust stiffness",
        format!("{:.3e} N/m", p.dust_stiffness_n_per_m),
    );
    row(
        "bed",
        format!(
            "{} fine + {} coarse grains, {:.3} m wide, surface at {:.4} m",
            p.bed_fine_grains, p.bed_coarse_grains, p.bed_width_m, p.bed_surface_z_m
        ),
    );
    row(
        "max height",
        format!(
            "{:.1} mm at {:.3} s",
            p.max_height_m * 1e3,
            p.max_height_time_s
        ),
    );
    row(
        "peak levitated count",
        format!("{} at {:.3} s", p.peak_levitated_count, p.peak_time_s),
    );
    row(
        "scale height H (fit at peak)",
        format!(
            "{:.1} mm (R^2 = {:.3}, {} bands)",
            p.scale_height_m * 1e3,
            p.scale_height_fit_r2,
            p.fit.bands
        ),
    );
    row(
        "flight time",
        format!(
            "{:.3} s (first levitation at {:.3} s)",
            p.flight_time_s, p.first_levitation_time_s
        ),
    );
    row(
        "lander",
        format!(
            "sank {:.1} mm, slid {:.1} mm, at rest at {:.3} s",
            p.lander_penetration_m * 1e3,
            p.lander_slide_m * 1e3,
            p.lander_rest_time_s
        ),
    );
    row(
        "run",
        format!(
            "{:.3} s simulated, ended: {}, dt {:.3e} s, {} steps",
            p.simulated_time_s, p.end_reason, p.time_step_s, p.steps
        ),
    );
    row(
        "wall time",
        format!(
            "{:.2} s (bed {:.2}, setup {:.2}, contact phase {:.2}, free flight {:.2}, statistics {:.2})",
            p.wall_time_s,
            p.phases.bed_s,
            p.phases.setup_s,
            p.phases.contact_phase_s,
            p.phases.free_flight_phase_s,
            p.phases.statistics_s
        ),
    );
    s
}

/// Column names of `sweep.csv` (the prediction's own key names).
pub const SWEEP_COLUMNS: &str = "touchdown_speed_mps,touchdown_angle_deg,dust_stiffness_n_per_m,max_height_m,max_height_time_s,cloud_top_at_peak_m,peak_levitated_count,peak_time_s,scale_height_m,scale_height_fit_r2,flight_time_s,lander_penetration_m,lander_slide_m,grains_total,wall_time_s";

/// One `sweep.csv` row.
pub fn sweep_row(p: &Prediction) -> String {
    format!(
        "{:.4},{:.4},{},{:.6},{:.4},{:.6},{},{:.4},{:.6},{:.4},{:.4},{:.5},{:.5},{},{:.2}",
        p.touchdown_speed_mps,
        p.touchdown_angle_deg,
        p.dust_stiffness_n_per_m,
        p.max_height_m,
        p.max_height_time_s,
        p.cloud_top_at_peak_m,
        p.peak_levitated_count,
        p.peak_time_s,
        p.scale_height_m,
        p.scale_height_fit_r2,
        p.flight_time_s,
        p.lander_penetration_m,
        p.lander_slide_m,
        p.grains_total,
        p.wall_time_s
    )
}
