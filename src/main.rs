//! `lunar-dust`: command-line front end over the library's predictor and engine.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use lunar_dust::bench;
use lunar_dust::config::LandingConfig;
use lunar_dust::plot::{self, Series};
use lunar_dust::predict::{Overrides, Prediction, Predictor, Progress, Touchdown};
use lunar_dust::report;
use lunar_dust::scenario::bed::BedProgress;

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

#[derive(Subcommand)]
enum Command {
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
        } => {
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
    report::write_atomic(&out.join("sweep.csv"), csv.as_bytes())?;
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
