//! The wall time of a prediction from input to result on a cached bed (`bench --predict`).

use serde::Serialize;

use crate::config::{LandingConfig, Touchdown};
use crate::predict::{Overrides, PredictError, Predictor};

/// One timed prediction, s unless named otherwise.
#[derive(Clone, Debug, Serialize)]
pub struct PredictTiming {
    /// Input to result, the bed's load from the cache included.
    pub wall_s: f64,
    /// Loading the settled bed.
    pub bed_load_s: f64,
    /// Building the landing world.
    pub setup_s: f64,
    /// Until the lander came to rest.
    pub contact_phase_s: f64,
    /// After that.
    pub free_flight_phase_s: f64,
    /// Computing the statistics.
    pub statistics_s: f64,
    /// Simulated time.
    pub simulated_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Grains in the bed.
    pub grains: usize,
    /// Threads of the pool.
    pub threads: usize,
}

/// Times `repeat` (at least one) predictions of the configuration's own touchdown, each with a
/// fresh predictor, so that each timed path is input → result on a cached bed. The bed must
/// be in the cache already ([`Predictor::new`] builds it once, untimed, before).
pub fn time_predictions(
    cfg: &LandingConfig,
    repeat: usize,
) -> Result<Vec<PredictTiming>, PredictError> {
    let td = Touchdown::from_config(&cfg.touchdown);
    let mut rows = Vec::new();
    for _ in 0..repeat.max(1) {
        let t = std::time::Instant::now();
        let pr = Predictor::new(cfg.clone(), &mut |_| {})?;
        let p = pr.predict(&td, &Overrides::default(), &mut |_| {})?;
        let wall_s = t.elapsed().as_secs_f64();
        rows.push(PredictTiming {
            wall_s,
            bed_load_s: p.phases.bed_s,
            setup_s: p.phases.setup_s,
            contact_phase_s: p.phases.contact_phase_s,
            free_flight_phase_s: p.phases.free_flight_phase_s,
            statistics_s: p.phases.statistics_s,
            simulated_s: p.simulated_time_s,
            steps: p.steps,
            grains: p.grains_total,
            threads: rayon::current_num_threads(),
        });
    }
    Ok(rows)
}

/// The table `bench --predict` prints.
pub fn table(rows: &[PredictTiming]) -> String {
    let mut s = String::from(
        "   wall_s  bed_load_s  setup_s  contact_s  flight_s  stats_s  simulated_s  grains\n",
    );
    for r in rows {
        s += &format!(
            "{:>9.2} {:>11.2} {:>8.2} {:>10.2} {:>9.2} {:>8.2} {:>12.3} {:>7}\n",
            r.wall_s,
            r.bed_load_s,
            r.setup_s,
            r.contact_phase_s,
            r.free_flight_phase_s,
            r.statistics_s,
            r.simulated_s,
            r.grains
        );
    }
    s
}
