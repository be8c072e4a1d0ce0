//! `lunar-dust`: command-line front end over the library's predictor and engine.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use lunar_dust::bench;
use lunar_dust::calibrate::{self, TriaxialOverrides};
use lunar_dust::config::{LandingConfig, TriaxialConfig};
use lunar_dust::plot::{self, Series};
use lunar_dust::predict::{Overrides, Prediction, Predictor, Progress, Touchdown};
use lunar_dust::report;
use lunar_dust::scenario::bed::BedProgress;
use lunar_dust::scenario::triaxial::{self, TriaxialProgress, TriaxialSample};

#[derive(Parser)]
#[command(
    name = "lunar-dust",
    version,
    about = "Predicts the dust a lunar lander raises on touchdown (3-D DEM)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct TouchdownArgs {
    /// Touchdown speed, m/s (default: the config's).
    #[arg(long)]
    speed_mps: Option<f64>,
    /// Angle of the velocity from the downward vertical, degrees.
    #[arg(long)]
    angle_deg: Option<f64>,
    /// Azimuth of the velocity's horizontal part, degrees from +x.
    #[arg(long)]
    azimuth_deg: Option<f64>,
    /// Disc attitude quaternion w,x,y,z (default: the config's, horizontal).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 4,
        allow_negative_numbers = true
    )]
    attitude: Option<Vec<f64>>,
    /// Dust contact stiffness, N/m (normal and tangential).
    #[arg(long)]
    dust_stiffness: Option<f64>,
}

#[derive(Args, Clone)]
struct TriaxialArgs {
    /// Triaxial configuration (YAML).
    #[arg(long, default_value = "config/triaxial_paper.yaml")]
    config: PathBuf,
    /// Confining stress sigma2, kPa (default: the config's).
    #[arg(long)]
    confining_kpa: Option<f64>,
    /// Threads (default: the config's, else all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Simulates the triaxial compression test: writes the stress-strain curve as CSV and PNG.
    Triaxial {
        #[command(flatten)]
        common: TriaxialArgs,
        /// Grain contact stiffness kn = ks, N/m.
        #[arg(long)]
        kn: Option<f64>,
        /// Grain friction coefficient.
        #[arg(long)]
        mu: Option<f64>,
        /// CSV of the curve (axial_strain, deviator_kpa, volumetric_strain, confining_kpa,
        /// mean_radius_m).
        #[arg(long, default_value = "triaxial.csv")]
        out: PathBuf,
        /// PNG of the stress-strain curve with the lab points (default: the CSV's name, .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print the run's figures as JSON instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Calibrates kn = ks and mu against the lab curve over a grid of triaxial runs, and writes
    /// the best fit as a landing configuration.
    Calibrate {
        #[command(flatten)]
        common: TriaxialArgs,
        /// Stiffness values kn = ks, N/m.
        #[arg(long, value_delimiter = ',', default_value = "1e5,2.5e5,5e5")]
        kn: Vec<f64>,
        /// Friction values.
        #[arg(long, value_delimiter = ',', default_value = "0.2,0.3,0.4,0.5")]
        mu: Vec<f64>,
        /// Print the table as JSON (an array of objects).
        #[arg(long)]
        json: bool,
        /// The landing configuration the fit is written into.
        #[arg(long, default_value = "config/paper_disc.yaml")]
        landing_config: PathBuf,
        /// Where the fitted landing configuration is written.
        #[arg(long, default_value = "fitted_landing.yaml")]
        out_config: PathBuf,
        /// Directory for each run's CSV and a PNG of all curves (optional).
        #[arg(long)]
        out_dir: Option<PathBuf>,
    },
    /// Predicts the dust raised by one touchdown.
    Predict {
        /// Landing configuration (YAML).
        #[arg(long, default_value = "config/paper_disc.yaml")]
        config: PathBuf,
        #[command(flatten)]
        touchdown: TouchdownArgs,
        /// Write prediction.json, CSV series and PNG plots here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the prediction as JSON on stdout instead of the table.
        #[arg(long)]
        json: bool,
        /// Also write the run as a ROS 2 bag (MCAP): the touchdown on the node's input topics
        /// and the prediction and histogram exactly as the node would publish them.
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
    },
    /// Replays a recorded descent (a ROS 2 MCAP with the velocity and attitude topics)
    /// through the node's rules and predictor on the bag's clock, and writes the inputs plus
    /// what the node would have published, when, to OUTPUT.
    Replay {
        /// The recorded bag (an .mcap file, or a rosbag2 directory holding one).
        input: PathBuf,
        /// Bag to write: the inputs, the predictions and the histograms.
        #[arg(long, value_name = "OUTPUT.mcap")]
        out: PathBuf,
        /// Node configuration (topics, touchdown model, thresholds, rate, input limits, the
        /// landing configuration).
        #[arg(long, default_value = "config/node.yaml")]
        config: PathBuf,
        /// Read the bag's topic /old as the node's /new (repeatable).
        #[arg(long, value_name = "/old=/new")]
        remap: Vec<String>,
        /// Draw predicted max height, cloud top and levitated count against descent time here.
        #[arg(long, value_name = "DIR")]
        plots: Option<PathBuf>,
        /// Print the report as JSON on stdout instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Writes a synthetic recorded descent (ROS 2 MCAP): a powered approach at 1 m/s, the
    /// engine cut, free fall to the touchdown speed; velocity, attitude and altitude at 20 Hz
    /// with sensor noise.
    SynthDescent {
        /// vertical-2mps, vertical-3mps or oblique-15deg (2 m/s at 15 deg from vertical).
        #[arg(long)]
        profile: String,
        /// File to write.
        #[arg(long, value_name = "FILE.mcap")]
        out: PathBuf,
        /// Noise seed (default: the profile's).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Runs a grid of touchdowns on one settled bed and compares them.
    Sweep {
        /// Landing configuration (YAML).
        #[arg(long, default_value = "config/paper_disc.yaml")]
        config: PathBuf,
        /// Touchdown speeds, m/s.
        #[arg(long, value_delimiter = ',', default_value = "2")]
        speeds: Vec<f64>,
        /// Velocity angles from vertical, degrees.
        #[arg(long, value_delimiter = ',', default_value = "0")]
        angles: Vec<f64>,
        /// Dust stiffnesses, N/m (default: the config's).
        #[arg(long = "dust-stiffness", value_delimiter = ',')]
        stiffness: Option<Vec<f64>>,
        /// Output directory (sweep.csv, overlaid plots, one folder per case).
        #[arg(long, default_value = "sweep-out")]
        out: PathBuf,
        /// Cases run at once (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Runs the ROS 2 node: subscribes to the lander's velocity, attitude and (optional)
    /// altitude, publishes dust predictions, the histogram at peak count and diagnostics.
    /// ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST / SUBNET / OFF) and
    /// ROS_LOCALHOST_ONLY are honoured unless the config sets domain_id / discovery_range.
    /// Stops cleanly on SIGINT or SIGTERM.
    Node {
        /// Node configuration (YAML): topics, domain, discovery range, touchdown model,
        /// re-prediction thresholds, maximum rate, input limits, and the landing
        /// configuration the predictor uses.
        #[arg(long, default_value = "config/node.yaml")]
        config: PathBuf,
        /// Override the configuration's domain id.
        #[arg(long)]
        domain_id: Option<u16>,
        /// Record every input and output topic to this ROS 2 bag (MCAP); SIGINT/SIGTERM
        /// finish it, and after a kill all but the last half second stays readable.
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
    },
    /// Throughput benchmark on the standard "settle" problem (see ../shared/bench/README.md);
    /// with --predict, the wall time of the base-case prediction on a cached bed.
    Bench {
        /// A small version that runs in a few seconds (2 000 spheres, 200 timed steps).
        #[arg(long)]
        quick: bool,
        /// Print the table as a JSON array instead.
        #[arg(long)]
        json: bool,
        /// Sphere counts (default 10000,50000).
        #[arg(long, value_delimiter = ',')]
        sizes: Option<Vec<usize>>,
        /// Thread counts (default 1,2).
        #[arg(long, value_delimiter = ',')]
        threads: Option<Vec<usize>>,
        /// Timed steps (default 2000).
        #[arg(long)]
        steps: Option<u64>,
        /// Untimed warm-up steps (default 200).
        #[arg(long)]
        warm: Option<u64>,
        /// Time the base-case prediction instead (config below; the bed is built first if it
        /// is not cached, and that build is not timed).
        #[arg(long)]
        predict: bool,
        /// Configuration for --predict.
        #[arg(long, default_value = "config/paper_disc.yaml")]
        config: PathBuf,
        /// Predictions timed with --predict.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Time one triaxial run to the configured strain instead (the compaction is timed
        /// too unless the specimen is cached; its time when it was computed is shown).
        #[arg(long)]
        triaxial: bool,
        /// Configuration for --triaxial.
        #[arg(long, default_value = "config/triaxial_paper.yaml")]
        triaxial_config: PathBuf,
        /// Measure parallel scaling instead: each size on one thread and on each thread
        /// count above one, in alternating chunks of steps, with the threads' busy and
        /// waiting time.
        #[arg(long)]
        scaling: bool,
        /// Steps per chunk with --scaling.
        #[arg(long, default_value_t = 100)]
        chunk: u64,
    },
}

fn bar(len: u64, msg: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(
            "{msg:>24} [{bar:40}] {percent:>3}% {elapsed_precise} {wide_msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b.set_message(msg.to_string());
    b
}

/// Progress bars on stderr for bed building and the landing.
struct Bars {
    bed: Option<ProgressBar>,
    landing: Option<ProgressBar>,
    quiet: bool,
}

impl Bars {
    fn new(quiet: bool) -> Self {
        Bars {
            bed: None,
            landing: None,
            quiet,
        }
    }

    fn update(&mut self, p: Progress) {
        if self.quiet {
            return;
        }
        match p {
            Progress::Bed(BedProgress::Cached(path)) => {
                eprintln!("using the settled bed cached at {}", path.display());
            }
            Progress::Bed(BedProgress::Building { grains, spheres }) => {
                eprintln!(
                    "building the settled bed ({grains} grains, {spheres} spheres): done once per configuration, then cached"
                );
                self.bed = Some(bar(1000, "settling bed"));
            }
            Progress::Bed(BedProgress::Settling {
                time_s,
                over_threshold,
                max_time_s,
                awake,
            }) => {
                if let Some(b) = &self.bed {
                    b.set_position((1000.0 * time_s / max_time_s) as u64);
                    b.set_message(format!("settling bed t={time_s:.3}s KE/threshold={over_threshold:.1e} awake={awake}"));
                }
            }
            Progress::Bed(BedProgress::Saved(path)) => {
                if let Some(b) = self.bed.take() {
                    b.finish_and_clear();
                }
                eprintln!("settled bed cached at {}", path.display());
            }
            Progress::Landing {
                time_s,
                horizon_s,
                levitated,
                awake,
                ..
            } => {
                let b = self.landing.get_or_insert_with(|| bar(1000, "landing"));
                b.set_position((1000.0 * time_s / horizon_s) as u64);
                b.set_message(format!(
                    "t={time_s:.3}s levitated={levitated} awake={awake}"
                ));
            }
        }
    }

    fn finish(&mut self) {
        for b in [self.bed.take(), self.landing.take()].into_iter().flatten() {
            b.finish_and_clear();
        }
    }
}

fn touchdown(cfg: &LandingConfig, a: &TouchdownArgs) -> Result<Touchdown> {
    let t = &cfg.touchdown;
    let attitude = match &a.attitude {
        Some(v) if v.len() == 4 => [v[0], v[1], v[2], v[3]],
        Some(v) => bail!("--attitude needs four numbers w,x,y,z, got {}", v.len()),
        None => t.attitude_wxyz,
    };
    Ok(Touchdown::from_speed_angle(
        a.speed_mps.unwrap_or(t.speed_mps),
        a.angle_deg.unwrap_or(t.angle_deg),
        a.azimuth_deg.unwrap_or(t.azimuth_deg),
        attitude,
    ))
}

fn load(config: &Path) -> Result<LandingConfig> {
    Ok(LandingConfig::load(config)?)
}

/// Errors are printed as one chain of causes (`error: what: why`), never as a backtrace, and
/// exit with status 1.
fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Predict {
            config,
            touchdown: args,
            out,
            json,
            record,
        } => {
            let t0_s = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            let cfg = load(&config)?;
            let td = touchdown(&cfg, &args)?;
            td.validate(&cfg.touchdown)?;
            let mut bars = Bars::new(false);
            let predictor = Predictor::new(cfg, &mut |p| bars.update(p))?;
            let overrides = Overrides {
                dust_stiffness_n_per_m: args.dust_stiffness,
            };
            let p = predictor.predict(&td, &overrides, &mut |p| bars.update(p))?;
            bars.finish();
            if json {
                println!("{}", serde_json::to_string_pretty(&p)?);
            } else {
                println!("lunar-dust prediction ({})", config.display());
                print!("{}", report::summary(&p));
            }
            if let Some(dir) = out {
                report::write_prediction(&dir, &p, &label(&p))
                    .with_context(|| format!("writing {}", dir.display()))?;
                eprintln!("wrote {}", dir.display());
            }
            if let Some(path) = record {
                let node = lunar_dust::ros::config::NodeConfig::default();
                lunar_dust::bag::record::write_offline(
                    &path,
                    &node.topics,
                    &node.frame_id,
                    &td,
                    &p,
                    t0_s,
                )?;
                eprintln!("recorded {}", path.display());
            }
        }
        Command::Replay {
            input,
            out,
            config,
            remap,
            plots,
            json,
        } => replay(&input, &out, &config, &remap, plots.as_deref(), json)?,
        Command::SynthDescent { profile, out, seed } => {
            let mut p = lunar_dust::bag::synth::named(&profile).map_err(anyhow::Error::msg)?;
            if let Some(s) = seed {
                p.seed = s;
            }
            let topics = lunar_dust::ros::config::Topics::default();
            let s = p.write(&out, &topics)?;
            println!(
                "{}: {} samples per topic at {} Hz over {:.2} s; engine cut at {:.2} m, touchdown {} m/s at {} deg ({:.3} m/s down)",
                out.display(),
                s.samples,
                p.rate_hz,
                s.duration_s,
                s.cutoff_height_m,
                p.touchdown_speed_mps,
                p.angle_deg,
                s.touchdown_vz_mps
            );
        }
        Command::Sweep {
            config,
            speeds,
            angles,
            stiffness,
            out,
            jobs,
        } => sweep(&config, &speeds, &angles, stiffness, &out, jobs)?,
        Command::Node {
            config,
            domain_id,
            record,
        } => {
            let mut cfg = lunar_dust::ros::config::NodeConfig::load(&config)?;
            if domain_id.is_some() {
                cfg.domain_id = domain_id;
                cfg.validate()?;
            }
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()?;
            rt.block_on(lunar_dust::ros::node::run(
                cfg,
                record.as_deref(),
                lunar_dust::ros::node::shutdown_signal(),
            ))?;
        }
        Command::Triaxial {
            common,
            kn,
            mu,
            out,
            plot,
            json,
        } => triaxial_cmd(&common, kn, mu, &out, plot.as_deref(), json)?,
        Command::Calibrate {
            common,
            kn,
            mu,
            json,
            landing_config,
            out_config,
            out_dir,
        } => calibrate_cmd(
            &common,
            &kn,
            &mu,
            json,
            &landing_config,
            &out_config,
            out_dir.as_deref(),
        )?,
        Command::Bench {
            quick,
            json,
            sizes,
            threads,
            steps,
            warm,
            predict,
            config,
            repeat,
            triaxial,
            triaxial_config,
            scaling,
            chunk,
        } => {
            if triaxial {
                return bench_triaxial(&triaxial_config, json);
            }
            if predict {
                return bench_predict(&config, repeat, json);
            }
            let sizes = sizes.unwrap_or(if quick {
                vec![2000]
            } else {
                vec![10_000, 50_000]
            });
            let threads = threads.unwrap_or(vec![1, 2]);
            let steps = steps.unwrap_or(if quick { 200 } else { 2000 });
            let warm = warm.unwrap_or(if quick { 20 } else { 200 });
            if scaling {
                let threads = threads
                    .iter()
                    .copied()
                    .filter(|&t| t > 1)
                    .collect::<Vec<_>>();
                if threads.is_empty() {
                    bail!("--scaling needs a thread count above 1 in --threads");
                }
                let mut rows = Vec::new();
                for &n in &sizes {
                    for &t in &threads {
                        rows.push(bench::scaling_case(n, t, warm, steps, chunk)?);
                    }
                }
                if json {
                    println!("{}", serde_json::to_string_pretty(&rows)?);
                } else {
                    print!("{}", bench::scaling_table(&rows));
                }
                return Ok(());
            }
            let mut rows = Vec::new();
            for &n in &sizes {
                for &t in &threads {
                    let row = bench::run_case(n, t, warm, steps)?;
                    if !json {
                        eprintln!(
                            "n={n} threads={t}: {:.3e} sphere-steps/s",
                            row.sphere_steps_per_s
                        );
                    }
                    rows.push(row);
                }
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                print!("{}", bench::table(&rows));
            }
        }
    }
    Ok(())
}

/// Progress bars for a triaxial run.
struct TriaxialBars {
    bar: Option<ProgressBar>,
    quiet: bool,
    prefix: String,
}

impl TriaxialBars {
    fn new(quiet: bool) -> Self {
        TriaxialBars {
            bar: None,
            quiet,
            prefix: String::new(),
        }
    }

    fn update(&mut self, p: TriaxialProgress) {
        if self.quiet {
            return;
        }
        match p {
            TriaxialProgress::Cached(path) => {
                eprintln!("using the compacted specimen cached at {}", path.display());
            }
            TriaxialProgress::Compacting { height_m, target_m } => {
                let b = self
                    .bar
                    .get_or_insert_with(|| bar(1000, "compacting specimen"));
                b.set_message(format!(
                    "{}height {:.1} mm -> {:.1} mm",
                    self.prefix,
                    1e3 * height_m,
                    1e3 * target_m
                ));
                b.tick();
            }
            TriaxialProgress::Consolidating { sigma1_kpa } => {
                let b = self.bar.get_or_insert_with(|| bar(1000, "consolidating"));
                b.set_message(format!("{}sigma1 {sigma1_kpa:.1} kPa", self.prefix));
                b.tick();
            }
            TriaxialProgress::Shearing { strain, max_strain } => {
                if self.bar.as_ref().is_some_and(|b| b.length() != Some(1001)) {
                    self.finish();
                }
                let b = self.bar.get_or_insert_with(|| {
                    let b = bar(1001, "shearing");
                    b.set_length(1001);
                    b
                });
                b.set_position((1000.0 * strain / max_strain) as u64);
                b.set_message(format!("{}strain {:.2} %", self.prefix, 100.0 * strain));
            }
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

fn triaxial_config(a: &TriaxialArgs) -> Result<TriaxialConfig> {
    let mut cfg = TriaxialConfig::load(&a.config)?;
    if let Some(t) = a.threads {
        cfg.threads = t;
    }
    cfg.validate()?;
    Ok(cfg)
}

fn curve_series(label: String, samples: &[TriaxialSample]) -> Series {
    Series {
        label,
        points: samples
            .iter()
            .map(|s| (100.0 * s.axial_strain, s.deviator_kpa))
            .collect(),
    }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    lunar_dust::fsutil::write_atomic(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

fn triaxial_cmd(
    a: &TriaxialArgs,
    kn: Option<f64>,
    mu: Option<f64>,
    out: &Path,
    plot_path: Option<&Path>,
    json: bool,
) -> Result<()> {
    let base = triaxial_config(a)?;
    let cfg = calibrate::with_overrides(
        &base,
        &TriaxialOverrides {
            kn_n_per_m: kn,
            mu,
            confining_kpa: a.confining_kpa,
        },
    )?;
    let mut bars = TriaxialBars::new(a.quiet);
    let run = calibrate::run_on(&base, &cfg, &mut |p| bars.update(p));
    bars.finish();
    let run = run?;
    write_file(out, &triaxial::to_csv(&run.samples))?;
    let png = plot_path
        .map(Path::to_path_buf)
        .unwrap_or_else(|| out.with_extension("png"));
    let s = &run.summary;
    plot::stress_strain(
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
    if json {
        println!("{}", serde_json::to_string_pretty(s)?);
    } else {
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
        println!("wrote {} and {}", out.display(), png.display());
    }
    Ok(())
}

fn calibrate_cmd(
    a: &TriaxialArgs,
    kns: &[f64],
    mus: &[f64],
    json: bool,
    landing_config: &Path,
    out_config: &Path,
    out_dir: Option<&Path>,
) -> Result<()> {
    let mut base = triaxial_config(a)?;
    if let Some(s) = a.confining_kpa {
        base.loading.confining_kpa = s;
        base.validate()?;
    }
    // Check the landing configuration before hours of runs.
    let landing = load(landing_config)?;
    for (k, m) in kns.iter().flat_map(|k| mus.iter().map(move |m| (*k, *m))) {
        calibrate::with_overrides(
            &base,
            &TriaxialOverrides {
                kn_n_per_m: Some(k),
                mu: Some(m),
                confining_kpa: None,
            },
        )
        .with_context(|| format!("grid point kn = {k}, mu = {m}"))?;
    }
    let mut bars = TriaxialBars::new(a.quiet);
    let c = calibrate::calibrate(&base, kns, mus, &mut |k, n, p| {
        bars.prefix = format!("run {}/{n}: ", k + 1);
        bars.update(p)
    });
    bars.finish();
    let c = c?;
    if let Some(dir) = out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut series = Vec::new();
        for (r, run) in c.rows.iter().zip(&c.runs) {
            let name = format!("triaxial_kn{:.0e}_mu{:.2}.csv", r.kn, r.mu);
            write_file(&dir.join(name), &triaxial::to_csv(&run.samples))?;
            series.push(curve_series(
                format!("kn {:.1e}, mu {}", r.kn, r.mu),
                &run.samples,
            ));
        }
        let png = dir.join("calibration.png");
        plot::stress_strain(
            &png,
            &format!("calibration at sigma2 = {} kPa", base.loading.confining_kpa),
            &series,
            &base.lab_curve.name,
            &base.lab_curve.points,
        )
        .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", png.display()))?;
    }
    let best = &c.rows[c.best];
    let edge = |v: f64, all: &[f64]| {
        all.len() > 1
            && (v == all.iter().copied().fold(f64::INFINITY, f64::min)
                || v == all.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    };
    if edge(best.kn, kns) || edge(best.mu, mus) {
        eprintln!(
            "warning: the best fit (kn = {:.3e} N/m, mu = {}) lies on the grid's edge: the lab curve may be outside the grid; widen it",
            best.kn, best.mu
        );
    }
    let fitted = calibrate::fitted_landing(&landing, best.kn, best.mu);
    calibrate::write_landing(
        out_config,
        &fitted,
        &format!(
            "Landing configuration with the dust contact law fitted by `lunar-dust calibrate`\n\
             against {} at sigma2 = {} kPa: kn = ks = {:.3e} N/m, mu = {} (misfit {:.1} kPa).\n\
             Everything else from {}.",
            base.lab_curve.name,
            base.loading.confining_kpa,
            best.kn,
            best.mu,
            best.misfit_kpa,
            landing_config.display()
        ),
    )?;
    if json {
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
            out_config.display()
        );
    }
    Ok(())
}

fn label(p: &Prediction) -> String {
    format!(
        "{:.1} m/s, {:.0} deg, k = {:.2e} N/m",
        p.touchdown_speed_mps, p.touchdown_angle_deg, p.dust_stiffness_n_per_m
    )
}

fn sweep(
    config: &Path,
    speeds: &[f64],
    angles: &[f64],
    stiffness: Option<Vec<f64>>,
    out: &Path,
    jobs: Option<usize>,
) -> Result<()> {
    let cfg = load(config)?;
    let stiffness = stiffness.unwrap_or(vec![cfg.dust.normal_stiffness_n_per_m]);
    let mut cases = Vec::new();
    for &k in &stiffness {
        for &a in angles {
            for &v in speeds {
                let td = Touchdown::from_speed_angle(
                    v,
                    a,
                    cfg.touchdown.azimuth_deg,
                    cfg.touchdown.attitude_wxyz,
                );
                td.validate(&cfg.touchdown)
                    .with_context(|| format!("case speed {v} m/s, angle {a} deg"))?;
                if !(k.is_finite() && k > 0.0) {
                    bail!("--dust-stiffness {k}: must be finite and > 0");
                }
                cases.push((td, k));
            }
        }
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs.unwrap_or(cores).clamp(1, cases.len().max(1));
    let mut cfg_run = cfg.clone();
    // Cases run side by side, each on its share of the cores.
    cfg_run.numerics.threads = Some((cores / jobs).max(1));
    let mut bars = Bars::new(false);
    let predictor = Predictor::new(cfg_run, &mut |p| bars.update(p))?;
    bars.finish();
    eprintln!("sweep: {} cases, {jobs} at a time", cases.len());
    let overall = bar(cases.len() as u64, "sweep");
    let results: Mutex<Vec<Option<Prediction>>> = Mutex::new(vec![None; cases.len()]);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    if i >= cases.len() {
                        break;
                    }
                    let (td, k) = cases[i];
                    let o = Overrides {
                        dust_stiffness_n_per_m: Some(k),
                    };
                    match predictor.predict(&td, &o, &mut |_| {}) {
                        Ok(p) => results.lock().unwrap()[i] = Some(p),
                        Err(e) => {
                            *failure.lock().unwrap() = Some(anyhow::anyhow!("case {i}: {e}"));
                        }
                    }
                    overall.inc(1);
                }
            });
        }
    });
    overall.finish_and_clear();
    if let Some(e) = failure.into_inner().unwrap() {
        return Err(e);
    }
    let results: Vec<Prediction> = results
        .into_inner()
        .unwrap()
        .into_iter()
        .flatten()
        .collect();
    std::fs::create_dir_all(out)?;
    let mut csv = format!("{}\n", report::SWEEP_COLUMNS);
    println!(
        "{:>8} {:>7} {:>11} {:>11} {:>7} {:>8} {:>8} {:>9}",
        "speed", "angle", "k (N/m)", "max h (mm)", "peak N", "t_peak", "H (mm)", "flight"
    );
    for p in &results {
        csv += &report::sweep_row(p);
        csv.push('\n');
        println!(
            "{:>8.2} {:>7.1} {:>11.3e} {:>11.1} {:>7} {:>8.3} {:>8.1} {:>9.3}",
            p.touchdown_speed_mps,
            p.touchdown_angle_deg,
            p.dust_stiffness_n_per_m,
            p.max_height_m * 1e3,
            p.peak_levitated_count,
            p.peak_time_s,
            p.scale_height_m * 1e3,
            p.flight_time_s
        );
        let dir = out.join(format!(
            "v{:.2}_a{:.0}_k{:.2e}",
            p.touchdown_speed_mps, p.touchdown_angle_deg, p.dust_stiffness_n_per_m
        ));
        report::write_prediction(&dir, p, &label(p))?;
    }
    lunar_dust::fsutil::write_atomic(&out.join("sweep.csv"), csv.as_bytes())?;
    let curves = |f: &dyn Fn(&Prediction) -> Vec<(f64, f64)>| -> Vec<Series> {
        results
            .iter()
            .map(|p| Series {
                label: label(p),
                points: f(p),
            })
            .collect()
    };
    let plots = || -> Result<(), Box<dyn std::error::Error>> {
        plot::lines(
            &out.join("sweep_max_height.png"),
            "Maximum height of levitated dust",
            "time after first contact (s)",
            "max height (mm)",
            &curves(&|p| {
                p.time_s
                    .iter()
                    .zip(&p.max_height_series_m)
                    .map(|(a, b)| (*a, b * 1e3))
                    .collect()
            }),
        )?;
        plot::lines(
            &out.join("sweep_levitated_count.png"),
            "Levitated grains",
            "time after first contact (s)",
            "grains",
            &curves(&|p| {
                p.time_s
                    .iter()
                    .zip(&p.levitated_count)
                    .map(|(a, b)| (*a, *b as f64))
                    .collect()
            }),
        )?;
        plot::lines(
            &out.join("sweep_mean_vz.png"),
            "Mean vertical velocity of levitated dust",
            "time after first contact (s)",
            "mean vz (m/s)",
            &curves(&|p| {
                p.time_s
                    .iter()
                    .zip(&p.mean_vz_mps)
                    .map(|(a, b)| (*a, *b))
                    .collect()
            }),
        )?;
        plot::histograms(
            &out.join("sweep_count_vs_height.png"),
            "Levitated grains per height band at peak count",
            &curves(&|p| {
                p.snapshots
                    .last()
                    .map(plot::step_points)
                    .unwrap_or_default()
            }),
        )?;
        Ok(())
    };
    plots().map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn bench_triaxial(config: &Path, json: bool) -> Result<()> {
    let cfg = TriaxialConfig::load(config)?;
    let mut bars = TriaxialBars::new(false);
    let t = std::time::Instant::now();
    let mut cached = false;
    let specimen = triaxial::load_or_compact(&cfg, &mut |p| {
        cached |= matches!(p, TriaxialProgress::Cached(_));
        bars.update(p)
    });
    let specimen = specimen?;
    let compaction_this_run = t.elapsed().as_secs_f64();
    let run = triaxial::run(&cfg, &specimen, &mut |p| bars.update(p));
    bars.finish();
    let s = run?.summary;
    let spheres = s.grain_spheres + s.membrane_spheres;
    let threads = if cfg.threads > 0 {
        cfg.threads
    } else {
        rayon::current_num_threads()
    };
    let rows = [
        (
            "compaction",
            specimen.compaction_steps,
            specimen.compaction_wall_s,
        ),
        (
            "consolidation",
            s.consolidation_steps,
            s.consolidation_wall_s,
        ),
        ("shearing", s.steps, s.shear_wall_s),
    ];
    if json {
        let phases: Vec<_> = rows
            .iter()
            .map(|(name, steps, wall)| {
                serde_json::json!({"phase": name, "steps": steps, "wall_s": wall,
                    "simulated_s": *steps as f64 * s.dt_s})
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "config": config.display().to_string(), "threads": threads,
                "grains": s.grains, "grain_spheres": s.grain_spheres,
                "membrane_spheres": s.membrane_spheres, "dt_s": s.dt_s,
                "compaction_cached": cached, "phases": phases,
                "run_wall_s": s.wall_s, "deviator_at_4pct_kpa": s.deviator_at_4pct_kpa,
            }))?
        );
        return Ok(());
    }
    println!(
        "triaxial benchmark: {} ({} grains, {} grain spheres + {} membrane spheres, dt {:.3e} s, {threads} threads)",
        config.display(),
        s.grains,
        s.grain_spheres,
        s.membrane_spheres,
        s.dt_s
    );
    println!(
        "{:>14} {:>9} {:>12} {:>9} {:>16}",
        "phase", "steps", "simulated s", "wall s", "sphere-steps/s"
    );
    for (name, steps, wall) in rows {
        println!(
            "{name:>14} {steps:>9} {:>12.4} {wall:>9.1} {:>16.3e}",
            steps as f64 * s.dt_s,
            (spheres as f64 * steps as f64) / wall.max(1e-9)
        );
    }
    println!(
        "run to {:.0} % strain (consolidation + shearing): {:.1} s wall; compaction {} ({:.1} s when computed{})",
        100.0 * cfg.loading.max_axial_strain,
        s.wall_s,
        if cached { "cached" } else { "computed now" },
        specimen.compaction_wall_s,
        if cached {
            String::new()
        } else {
            format!(", {compaction_this_run:.1} s with loading")
        }
    );
    println!(
        "deviator at 4 %: {:.1} kPa, peak {:.1} kPa at {:.2} %, {} (drop after peak {:.1} %); porosity {:.3} in the mould, {:.3} under the membrane; inertial number {:.1e}",
        s.deviator_at_4pct_kpa,
        s.peak_kpa,
        100.0 * s.peak_strain,
        s.behaviour(),
        100.0 * s.drop_after_peak,
        s.porosity_compacted,
        s.porosity_initial,
        s.inertial_number
    );
    Ok(())
}

fn bench_predict(config: &Path, repeat: usize, json: bool) -> Result<()> {
    let cfg = load(config)?;
    let mut bars = Bars::new(false);
    let predictor = Predictor::new(cfg.clone(), &mut |p| bars.update(p))?;
    bars.finish();
    let td = Touchdown::from_config(&cfg.touchdown);
    let mut rows = Vec::new();
    for _ in 0..repeat.max(1) {
        // A fresh predictor from the cache: the timed path is input → result on a cached bed.
        let t = std::time::Instant::now();
        let pr = Predictor::new(cfg.clone(), &mut |_| {})?;
        let p = pr.predict(&td, &Overrides::default(), &mut |_| {})?;
        let wall = t.elapsed().as_secs_f64();
        rows.push(serde_json::json!({
            "wall_s": wall,
            "bed_load_s": p.phases.bed_s,
            "setup_s": p.phases.setup_s,
            "contact_phase_s": p.phases.contact_phase_s,
            "free_flight_phase_s": p.phases.free_flight_phase_s,
            "statistics_s": p.phases.statistics_s,
            "simulated_s": p.simulated_time_s,
            "steps": p.steps,
            "grains": p.grains_total,
            "threads": rayon::current_num_threads(),
        }));
    }
    drop(predictor);
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "   wall_s  bed_load_s  setup_s  contact_s  flight_s  stats_s  simulated_s  grains"
        );
        for r in &rows {
            println!(
                "{:>9.2} {:>11.2} {:>8.2} {:>10.2} {:>9.2} {:>8.2} {:>12.3} {:>7}",
                r["wall_s"].as_f64().unwrap_or(0.0),
                r["bed_load_s"].as_f64().unwrap_or(0.0),
                r["setup_s"].as_f64().unwrap_or(0.0),
                r["contact_phase_s"].as_f64().unwrap_or(0.0),
                r["free_flight_phase_s"].as_f64().unwrap_or(0.0),
                r["statistics_s"].as_f64().unwrap_or(0.0),
                r["simulated_s"].as_f64().unwrap_or(0.0),
                r["grains"].as_u64().unwrap_or(0)
            );
        }
    }
    Ok(())
}

/// `lunar-dust replay`: check the bag, load the predictor, replay with a progress bar, print
/// the table (or JSON), draw the plots.
fn replay(
    input: &Path,
    out: &Path,
    config: &Path,
    remap: &[String],
    plots: Option<&Path>,
    json: bool,
) -> Result<()> {
    use lunar_dust::bag::replay::{ReplayPlan, ReplayProgress, parse_remap};
    let cfg = lunar_dust::ros::config::NodeConfig::load(config)?;
    let remap = remap
        .iter()
        .map(|r| parse_remap(r))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)?;
    if out
        .canonicalize()
        .is_ok_and(|o| input.canonicalize().is_ok_and(|i| i == o))
    {
        bail!(
            "--out {} is the input bag: write the replay elsewhere",
            out.display()
        );
    }
    // The bag is checked before the (possibly long) bed load.
    let plan = ReplayPlan::open(input, &cfg, &remap)?;
    if let Some(d) = plan.damage() {
        eprintln!("warning: {}: {d}; replaying what precedes", input.display());
    }
    let landing = LandingConfig::load(&cfg.predictor_config)
        .with_context(|| format!("predictor_config {}", cfg.predictor_config.display()))?;
    let mut bars = Bars::new(json);
    let predictor = Predictor::new(landing, &mut |p| bars.update(p))?;
    bars.finish();
    let pb = if json {
        ProgressBar::hidden()
    } else {
        bar(plan.input_messages() as u64, "replaying")
    };
    let report = plan.run(out, &predictor, &mut |p| match p {
        ReplayProgress::Messages { done, .. } => pb.set_position(done as u64),
        ReplayProgress::Predicting { bag_time_s } => {
            pb.set_message(format!("predicting at bag t={bag_time_s:.2}s"))
        }
    })?;
    pb.finish_and_clear();
    if json {
        let rows: Vec<_> = report
            .rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "bag_time_s": r.bag_time_s,
                    "status": r.message.status,
                    "message": r.message.message,
                    "touchdown_velocity_mps": [r.message.touchdown_velocity.x, r.message.touchdown_velocity.y, r.message.touchdown_velocity.z],
                    "max_height_m": r.message.max_height_m,
                    "peak_levitated_count": r.message.peak_levitated_count,
                    "scale_height_m": r.message.scale_height_m,
                    "cloud_top_at_peak_m": r.prediction.as_ref().map(|p| p.cloud_top_at_peak_m),
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "input": report.input,
                "output": report.output,
                "predictions": report.predictions().count(),
                "rejected_inputs": report.rejected_inputs,
                "damage": report.damage,
                "bag_duration_s": report.bag_duration_s,
                "wall_s": report.wall_s,
                "bag_s_per_wall_s": report.speed(),
                "rows": rows,
            }))?
        );
    } else {
        print!("{}", report.table());
    }
    if let Some(dir) = plots {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let ok: Vec<_> = report.predictions().collect();
        let pts = |f: &dyn Fn(&lunar_dust::bag::replay::ReplayRow) -> f64| {
            ok.iter().map(|r| (r.bag_time_s, f(r))).collect::<Vec<_>>()
        };
        plot::lines(
            &dir.join("replay_height.png"),
            "Predicted dust height during the descent",
            "bag time, s",
            "height, m",
            &[
                Series {
                    label: "highest grain (max_height_m)".into(),
                    points: pts(&|r| r.message.max_height_m),
                },
                Series {
                    label: "cloud top at peak count".into(),
                    points: pts(&|r| {
                        r.prediction
                            .as_ref()
                            .map_or(f64::NAN, |p| p.cloud_top_at_peak_m)
                    }),
                },
            ],
        )
        .map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
        plot::lines(
            &dir.join("replay_levitated.png"),
            "Predicted peak levitated count during the descent",
            "bag time, s",
            "grains levitated at peak",
            &[Series {
                label: "peak_levitated_count".into(),
                points: pts(&|r| r.message.peak_levitated_count as f64),
            }],
        )
        .map_err(|e| anyhow::anyhow!("plotting: {e}"))?;
        eprintln!("plots in {}", dir.display());
    }
    Ok(())
}
