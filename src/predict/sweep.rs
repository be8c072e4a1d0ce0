//! A sweep: a grid of touchdowns (speed × angle from vertical × dust stiffness) predicted on
//! one settled bed, several cases at a time, each on its share of the cores.
//!
//! The cases share the cores as [`crate::study::sweep_schedule`] says.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::{Overrides, PredictError, Prediction, Predictor, Progress, Touchdown};
use crate::config::{ConfigError, LandingConfig};

/// One case of a sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepCase {
    /// The touchdown.
    pub touchdown: Touchdown,
    /// What the case changes in the configuration.
    pub overrides: Overrides,
}

/// The grid: stiffness outermost, then angle, then speed (the order of `sweep.csv`). The
/// azimuth and attitude are the configuration's. Every case is checked before any runs, and
/// an error names the case.
pub fn grid(
    cfg: &LandingConfig,
    speeds_mps: &[f64],
    angles_deg: &[f64],
    stiffness_n_per_m: &[f64],
) -> Result<Vec<SweepCase>, ConfigError> {
    let mut cases = Vec::new();
    for &k in stiffness_n_per_m {
        let overrides = Overrides {
            dust_stiffness_n_per_m: Some(k),
        };
        overrides.validate()?;
        for &a in angles_deg {
            for &v in speeds_mps {
                let touchdown = Touchdown::from_speed_angle(
                    v,
                    a,
                    cfg.touchdown.azimuth_deg,
                    cfg.touchdown.attitude_wxyz,
                );
                touchdown
                    .validate(&cfg.touchdown)
                    .map_err(|e| ConfigError::Invalid {
                        key: format!("sweep case speed {v} m/s, angle {a} deg"),
                        value: String::new(),
                        requirement: e.to_string(),
                    })?;
                cases.push(SweepCase {
                    touchdown,
                    overrides,
                });
            }
        }
    }
    Ok(cases)
}

pub use crate::study::sweep_schedule as schedule;

/// Runs `cases` on `predictor`, `jobs` at a time (each job takes the next case when it is
/// free), and returns the predictions in case order. `done` is called after each case with
/// its index. The first failure is returned, naming its case, after the running ones finish.
pub fn run(
    predictor: &Predictor,
    cases: &[SweepCase],
    jobs: usize,
    done: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Prediction>, SweepError> {
    let results: Mutex<Vec<Option<Prediction>>> = Mutex::new(vec![None; cases.len()]);
    let next = AtomicUsize::new(0);
    let failure: Mutex<Option<SweepError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= cases.len() {
                        break;
                    }
                    let c = &cases[i];
                    match predictor.predict(&c.touchdown, &c.overrides, &mut |_: Progress| {}) {
                        Ok(p) => results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(p),
                        Err(source) => {
                            *failure.lock().unwrap_or_else(|e| e.into_inner()) =
                                Some(SweepError { case: i, source });
                        }
                    }
                    done(i);
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    Ok(results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .flatten()
        .collect())
}

/// A case of a sweep that failed.
#[derive(Debug, thiserror::Error)]
#[error("case {case}: {source}")]
pub struct SweepError {
    /// Its index in the grid.
    pub case: usize,
    /// Why.
    #[source]
    pub source: PredictError,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_orders_stiffness_then_angle_then_speed() {
        let cfg = LandingConfig::default();
        let g = grid(&cfg, &[1.0, 2.0], &[0.0, 15.0], &[1e5, 2e5]).unwrap();
        assert_eq!(g.len(), 8);
        assert_eq!(g[0].overrides.dust_stiffness_n_per_m, Some(1e5));
        assert_eq!(g[4].overrides.dust_stiffness_n_per_m, Some(2e5));
        assert!((g[1].touchdown.speed_mps() - 2.0).abs() < 1e-12);
        assert!((g[2].touchdown.angle_deg() - 15.0).abs() < 1e-9);
    }

    #[test]
    fn grid_refuses_a_bad_case_and_names_it() {
        let cfg = LandingConfig::default();
        let e = grid(&cfg, &[2.0, 99.0], &[0.0], &[1e5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed 99 m/s"), "{e}");
        let e = grid(&cfg, &[2.0], &[0.0], &[-1.0]).unwrap_err().to_string();
        assert!(e.contains("dust.normal_stiffness_n_per_m"), "{e}");
    }

    #[test]
    fn schedule_shares_the_cores() {
        assert_eq!(schedule(7, None, 2), (2, 1));
        assert_eq!(schedule(1, None, 2), (1, 2));
        assert_eq!(schedule(5, Some(8), 4), (5, 1));
        assert_eq!(schedule(0, None, 2), (1, 2));
    }
}
