//! One prediction through the library, the way every front end makes it: a configuration, a
//! touchdown, the predictor, the answer.
//!
//! `cargo run --release --example predict_once [CONFIG] [SPEED_MPS] [ANGLE_DEG]`
//!
//! The default configuration is the reduced test bed, whose settled bed is committed, so the
//! run takes about half a minute; `config/paper_disc.yaml` is the paper's base case (minutes).

use std::path::PathBuf;

use lunar_dust::config::{LandingConfig, Touchdown};
use lunar_dust::predict::{Overrides, Predictor};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let config = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/small_bed.yaml")
    });
    let speed_mps: f64 = args.next().map_or(Ok(2.0), |s| s.parse())?;
    let angle_deg: f64 = args.next().map_or(Ok(0.0), |s| s.parse())?;

    // The configuration: every key validated, the error naming the key.
    let cfg = LandingConfig::load(&config)?;
    // The touchdown: speed, angle from the downward vertical, azimuth, attitude [w, x, y, z].
    let touchdown = Touchdown::from_speed_angle(speed_mps, angle_deg, 0.0, [1.0, 0.0, 0.0, 0.0]);
    touchdown.validate(&cfg.touchdown)?;
    // The predictor loads (or builds and caches) the settled bed once; each prediction
    // copies it, drops the lander and follows the dust until it is down.
    let predictor = Predictor::new(cfg, &mut |_| {})?;
    let p = predictor.predict(&touchdown, &Overrides::default(), &mut |_| {})?;

    println!(
        "{speed_mps} m/s at {angle_deg} deg: peak {} grains levitated at {:.3} s, cloud top at peak {:.0} mm, \
         scale height {:.1} mm, highest grain {:.0} mm, dust down after {:.2} s ({:.1} s wall)",
        p.peak_levitated_count,
        p.peak_time_s,
        1e3 * p.cloud_top_at_peak_m,
        1e3 * p.scale_height_m,
        1e3 * p.max_height_m,
        p.flight_time_s,
        p.wall_time_s
    );
    Ok(())
}
