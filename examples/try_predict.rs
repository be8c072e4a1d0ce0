use lunar_dust::config::LandingConfig;
use lunar_dust::predict::*;
fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let path = std::env::args().nth(1).unwrap();
    let speed: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(2.0);
    let cfg = LandingConfig::load(std::path::Path::new(&path)).unwrap();
    let t = std::time::Instant::now();
    let mut last = 0.0;
    let p = Predictor::new(cfg, &mut |pr| {
        if let Progress::Bed(b) = pr {
            if let lunar_dust::scenario::bed::BedProgress::Settling {
                time_s,
                over_threshold,
                awake,
                ..
            } = b
            {
                if time_s - last > 0.05 {
                    last = time_s;
                    eprintln!("settle t={time_s:.3} over={over_threshold:.3e} awake={awake}");
                }
            } else {
                eprintln!("{b:?}");
            }
        }
    })
    .unwrap();
    eprintln!(
        "bed ready in {:.1}s: {} fine, {} coarse, {} spheres, surface {:.4}",
        t.elapsed().as_secs_f64(),
        p.bed().fine_grains,
        p.bed().coarse_grains,
        p.bed().spheres,
        p.bed().surface_z_m
    );
    let td = Touchdown::from_speed_angle(speed, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0]);
    let t = std::time::Instant::now();
    let mut lastp = 0.0;
    let pred = p
        .predict(&td, &Overrides::default(), &mut |pr| {
            if let Progress::Landing {
                time_s,
                levitated,
                awake,
                rebuilds,
                ..
            } = pr
            {
                if time_s - lastp > 0.02 {
                    lastp = time_s;
                    eprintln!("t={time_s:.3} lev={levitated} awake={awake} rebuilds={rebuilds}");
                }
            }
        })
        .unwrap();
    eprintln!("predicted in {:.1}s", t.elapsed().as_secs_f64());
    println!(
        "max height {:.4} m at {:.3}s, peak count {} at {:.3}s, H {:.4} (r2 {:.2}), flight {:.3}s, end {}, pen {:.4} rest {:.3}, dt {:.2e}, steps {}, phases {:?}",
        pred.max_height_m,
        pred.max_height_time_s,
        pred.peak_levitated_count,
        pred.peak_time_s,
        pred.scale_height_m,
        pred.scale_height_fit_r2,
        pred.flight_time_s,
        pred.end_reason,
        pred.lander_penetration_m,
        pred.lander_rest_time_s,
        pred.time_step_s,
        pred.steps,
        pred.phases
    );
}
