//! `lunar-dust descend`: the plume's erosion over a whole descent, as JSON, CSV and figures.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use lunar_dust::plume::config::PlumeConfig;
use lunar_dust::plume::descent::{
    ConstantSpeedDescent, DescentSample, descent_ejecta, ejecta_over, erode_samples,
};
use lunar_dust::plume::ejecta::ANGLE_HISTOGRAM_FROM_DEG;

use super::write_file;

/// Arguments of `descend`.
#[derive(Args)]
pub struct DescendArgs {
    /// Plume configuration (YAML): the lander and, without --bag, its `descent` section.
    #[arg(long, default_value = "config/plume_apollo_lm.yaml")]
    pub config: PathBuf,
    /// A recorded descent (ROS 2 MCAP or bag directory) with the thrust on /lander/thrust
    /// (geometry_msgs/msg/WrenchStamped, body frame) and the altitude on /lander/altitude;
    /// the attitude on /lander/attitude if present.
    #[cfg(feature = "bag")]
    #[arg(long, value_name = "BAG", conflicts_with = "profile")]
    pub bag: Option<PathBuf>,
    /// A synthetic descent, as `lunar-dust synth-descent --profile NAME` writes it
    /// (vertical-2mps, vertical-3mps or oblique-15deg: the sample bags' lander, powered to the
    /// engine cut, then free fall): written to DIR/NAME.mcap, then integrated as --bag would.
    #[cfg(feature = "bag")]
    #[arg(long, value_name = "NAME")]
    pub profile: Option<String>,
    /// Directory for descent.json, descent.csv, depth.csv and the figures.
    #[arg(long)]
    pub out: PathBuf,
    /// The eroded depth is integrated out to this distance from the point under the nozzle, m.
    #[arg(long, default_value_t = 100.0)]
    pub outer_m: f64,
    /// Also blow the DEM bed of --landing through the descent, then land the disc on it (and
    /// on the un-blown bed): the crater, the grains handed to the tracers, both touchdowns
    /// (bed.csv, crater_profile.csv, handoffs.csv and figures).
    #[arg(long)]
    pub with_bed: bool,
    /// Landing configuration whose bed and disc --with-bed uses.
    #[arg(long, default_value = "config/paper_disc.yaml")]
    pub landing: PathBuf,
    /// Print descent.json on stdout too.
    #[arg(long)]
    pub json: bool,
}

/// Runs `descend`.
pub fn run(a: DescendArgs) -> Result<()> {
    let cfg = PlumeConfig::load(&a.config)?;
    let (samples, source) = samples(&a, &cfg)?;
    let bar = super::progress::bar(samples.len() as u64, "erosion over the descent");
    let t0 = std::time::Instant::now();
    let e = erode_samples(&cfg, &samples, a.outer_m, &mut |done, _| {
        bar.set_position(done as u64)
    })
    .with_context(|| format!("the descent of {source}"))?;
    bar.finish_and_clear();
    let every_s = cfg.descent.as_ref().map_or(1.0, |d| d.ejecta_every_s);
    let bar = super::progress::bar(0, "ejecta over the descent");
    let ejecta = ejecta_over(&cfg, &samples, every_s, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64)
    })
    .with_context(|| format!("the ejecta of {source}"))?;
    bar.finish_and_clear();
    let whole = descent_ejecta(&ejecta);
    let wall_s = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let bed = if a.with_bed {
        Some(super::descend_bed::run(
            &cfg, &a.landing, &samples, &a.out, a.json,
        )?)
    } else {
        None
    };
    let band = cfg
        .descent
        .as_ref()
        .and_then(|p| p.depth_band_m)
        .map(|[lo, hi]| (lo, hi, e.mean_depth_m(lo, hi)));
    let max_depth = e.depth_m.iter().copied().fold(0.0, f64::max);
    let first = samples.first().map_or(0.0, |s| s.altitude_m);
    let last = samples
        .iter()
        .rev()
        .find(|s| s.thrust_n > 0.0)
        .map_or(0.0, |s| s.altitude_m);
    let mut json = serde_json::json!({
        "lander": cfg.lander.name,
        "source": source,
        "start_altitude_m": first,
        "last_powered_altitude_m": last,
        "eroded_mass_kg": e.eroded_mass_kg,
        "max_depth_m": max_depth,
        "mean_depth_in_band_m": band.map(|b| b.2),
        "depth_band_m": band.map(|b| [b.0, b.1]),
        "wall_time_s": wall_s,
        "ejecta_angle_median_deg": whole.angle_median_deg,
        "ejecta_angle_histogram": whole.angle_histogram_kg.iter().enumerate()
            .map(|(k, m)| serde_json::json!({
                "from_deg": ANGLE_HISTOGRAM_FROM_DEG + k as f64,
                "mass_kg": m,
            }))
            .collect::<Vec<_>>(),
        "ejecta_speed_by_diameter": whole.speed_by_diameter.iter()
            .map(|(d, v)| (format!("{d:.3}"), *v))
            .collect::<std::collections::BTreeMap<_, _>>(),
        "ejecta_steps": ejecta,
        "steps": e.steps,
        "depth_by_radius": e.radius_m.iter().zip(&e.depth_m)
            .map(|(r, d)| serde_json::json!({"radius_m": r, "depth_m": d}))
            .collect::<Vec<_>>(),
    });
    if let (Some((_, keys)), Some(map)) = (&bed, json.as_object_mut()) {
        if let Some(keys) = keys.as_object() {
            for (k, v) in keys {
                map.insert(k.clone(), v.clone());
            }
        }
    }
    let text = serde_json::to_string_pretty(&json)?;
    write_file(&a.out.join("descent.json"), &text)?;
    if a.json {
        println!("{text}");
    }
    let mut csv = String::from("time_s,altitude_m,erosion_rate_kg_per_s,eroded_mass_kg\n");
    for s in &e.steps {
        csv.push_str(&format!(
            "{},{},{},{}\n",
            s.time_s, s.altitude_m, s.erosion_rate_kg_per_s, s.eroded_mass_kg
        ));
    }
    write_file(&a.out.join("descent.csv"), &csv)?;
    let mut csv = String::from("radius_m,depth_m\n");
    for (r, d) in e.radius_m.iter().zip(&e.depth_m) {
        csv.push_str(&format!("{r},{d}\n"));
    }
    write_file(&a.out.join("depth.csv"), &csv)?;
    let edges = &cfg.ejecta.height_bands_m;
    let mut csv = String::from(
        "time_s,altitude_m,erosion_rate_kg_per_s,escaped_fraction,angle_median_deg,angle_p90_deg",
    );
    for w in edges.windows(2) {
        csv.push_str(&format!(",grains_{}_{}_m", w[0], w[1]));
    }
    csv.push('\n');
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for s in &ejecta {
        let x = &s.ejecta;
        csv.push_str(&format!(
            "{},{},{},{},{},{}",
            s.time_s,
            s.altitude_m,
            x.mass_rate_kg_per_s,
            x.escaped_fraction,
            opt(x.angle_median_deg),
            opt(x.angle_p90_deg)
        ));
        for g in &x.grains_per_height_band {
            csv.push_str(&format!(",{g}"));
        }
        csv.push('\n');
    }
    write_file(&a.out.join("ejecta.csv"), &csv)?;
    let mut csv = String::from("time_s,altitude_m,radius_m,mass_flux_kg_per_m2_s\n");
    for s in &ejecta {
        for (r, m) in &s.mass_flux_by_radius {
            csv.push_str(&format!("{},{},{r},{m}\n", s.time_s, s.altitude_m));
        }
    }
    write_file(&a.out.join("mass_flux.csv"), &csv)?;
    #[cfg(feature = "plots")]
    {
        use lunar_dust::plot::{Series, lines};
        // The lander's name without its parenthesis, so that titles fit.
        let short = cfg.lander.name.split(" (").next().unwrap_or_default();
        // One curve per figure, named after its file.
        let figure = |file: &str, title: &str, x: &str, y: &str, points: Vec<(f64, f64)>| {
            let series = Series {
                label: String::new(),
                points,
            };
            lines(
                &a.out.join(file),
                &format!("{short}: {title}"),
                x,
                y,
                &[series],
            )
            .map_err(|e| anyhow::anyhow!("{file}: {e}"))
        };
        figure(
            "erosion_rate.png",
            "erosion rate",
            "nozzle-exit altitude, m",
            "erosion rate, kg/s",
            e.steps
                .iter()
                .map(|s| (s.altitude_m, s.erosion_rate_kg_per_s))
                .collect(),
        )?;
        figure(
            "depth.png",
            "eroded depth at cut-off",
            "distance from the centreline, m",
            "eroded depth, cm",
            e.radius_m
                .iter()
                .zip(&e.depth_m)
                .filter(|(r, _)| **r <= a.outer_m.min(40.0))
                .map(|(r, d)| (*r, 100.0 * d))
                .collect(),
        )?;
        figure(
            "angle_histogram.png",
            "ejecta launch angles over the descent",
            "launch angle above the horizon, deg",
            "mass leaving the gas, kg per degree",
            whole
                .angle_histogram_kg
                .iter()
                .enumerate()
                .map(|(k, m)| (ANGLE_HISTOGRAM_FROM_DEG + k as f64 + 0.5, *m))
                .collect(),
        )?;
        figure(
            "speed_by_size.png",
            "ejecta speed against grain size",
            "log10 grain diameter, um",
            "median launch speed, m/s",
            whole
                .speed_by_diameter
                .iter()
                .map(|(d, v)| (d.log10(), *v))
                .collect(),
        )?;
        // The cloud: grains aloft per height band within the capture radius, one curve per
        // band against the altitude of the nozzle.
        let series: Vec<Series> = edges
            .windows(2)
            .enumerate()
            .map(|(b, w)| Series {
                label: format!("{}-{} m", w[0], w[1]),
                points: ejecta
                    .iter()
                    .map(|s| {
                        (
                            s.altitude_m,
                            s.ejecta.grains_per_height_band[b].max(1.0).log10(),
                        )
                    })
                    .collect(),
            })
            .collect();
        lines(
            &a.out.join("cloud.png"),
            &format!(
                "{}: the cloud within {} m",
                short, cfg.ejecta.capture_radius_m
            ),
            "nozzle-exit altitude, m",
            "log10 grains aloft",
            &series,
        )
        .map_err(|e| anyhow::anyhow!("cloud.png: {e}"))?;
    }
    // With --json the summary goes to stderr, so that stdout is the JSON alone.
    let say = |line: String| {
        if a.json {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    };
    say(format!(
        "{} over {source}: {:.0} kg eroded from {:.1} m down to {:.2} m (nozzle exit); deepest {:.2} cm",
        cfg.lander.name,
        e.eroded_mass_kg,
        first,
        last,
        100.0 * max_depth
    ));
    if let Some(angle) = whole.angle_median_deg {
        say(format!(
            "ejecta over the descent: median launch angle {angle:.2} deg"
        ));
    }
    if let Some((lo, hi, d)) = band {
        say(format!(
            "mean eroded depth {:.2} cm between {lo} and {hi} m",
            100.0 * d
        ));
    }
    if let Some((b, _)) = &bed {
        say(format!(
            "on the bed: crater {:.2} cm deep, {:.2} m in radius{}; {} of {} grains blown out; touchdown peak {} grains (un-blown {}), cloud top {:.1} mm ({:.1})",
            100.0 * b.crater_depth_m,
            b.crater_radius_m,
            if b.crater_reaches_edge {
                " (the bed's edge)"
            } else {
                ""
            },
            b.grains_handed_off,
            b.grains,
            b.touchdown.peak_levitated_count,
            b.touchdown_unblown.peak_levitated_count,
            1e3 * b.touchdown.cloud_top_at_peak_m,
            1e3 * b.touchdown_unblown.cloud_top_at_peak_m
        ));
    }
    say(format!("{} ({:.2} s)", a.out.display(), wall_s));
    Ok(())
}

/// The samples to integrate, and where they come from.
fn samples(a: &DescendArgs, cfg: &PlumeConfig) -> Result<(Vec<DescentSample>, String)> {
    #[cfg(feature = "bag")]
    let profile_bag = match &a.profile {
        Some(name) => {
            let p = lunar_dust::bag::synth::named(name).map_err(anyhow::Error::msg)?;
            std::fs::create_dir_all(&a.out)
                .with_context(|| format!("cannot create {}", a.out.display()))?;
            let path = a.out.join(format!("{name}.mcap"));
            if path.exists() {
                std::fs::remove_file(&path)
                    .with_context(|| format!("cannot replace {}", path.display()))?;
            }
            p.write(&path, &lunar_dust::ros::config::Topics::default())
                .with_context(|| format!("writing the profile {name} to {}", path.display()))?;
            Some(path)
        }
        None => None,
    };
    #[cfg(feature = "bag")]
    if let Some(path) = a.bag.as_ref().or(profile_bag.as_ref()) {
        let bag = lunar_dust::bag::read::Bag::open(path)?;
        let s = lunar_dust::bag::thrust::descent_samples(
            &bag,
            cfg,
            &lunar_dust::bag::thrust::ThrustTopics::default(),
        )?;
        return Ok((s, path.display().to_string()));
    }
    let Some(p) = &cfg.descent else {
        bail!(
            "{}: no `descent` section to integrate (or give --bag)",
            a.config.display()
        );
    };
    let descent = ConstantSpeedDescent {
        start_altitude_m: p.start_altitude_m,
        cutoff_altitude_m: p.cutoff_altitude_m,
        speed_mps: p.descent_speed_mps,
        thrust_n: cfg.hover_thrust_n(),
        step_s: p.step_s,
    };
    let s = descent
        .samples()
        .with_context(|| format!("{}: descent", a.config.display()))?;
    Ok((s, format!("the descent of {}", a.config.display())))
}
