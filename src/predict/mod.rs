//! The predictor: (touchdown velocity, attitude, configuration) → prediction of the dust the
//! landing raises. The one entry point the command line, the ROS 2 node and the bag replay
//! call, so that every front end gives the same answer; [`sweep`] runs a grid of them.

pub mod blown;
pub mod sweep;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

pub use crate::config::Touchdown;
use crate::config::{ConfigError, LandingConfig};
use crate::dem::{DemError, Motion, World};
use crate::scenario::bed::{self, BedProgress, DUST, SettledBed};
use crate::scenario::landing;
use crate::stats::{self, ExponentialFit, Histogram};

/// Overrides applied to the configuration for one prediction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Dust contact stiffness (normal and tangential), N/m.
    pub dust_stiffness_n_per_m: Option<f64>,
}

impl Overrides {
    /// Refuses a stiffness that is not finite and positive, naming the key it replaces.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.dust_stiffness_n_per_m {
            Some(k) if !(k.is_finite() && k > 0.0) => Err(ConfigError::Invalid {
                key: "dust.normal_stiffness_n_per_m".into(),
                value: k.to_string(),
                requirement: "must be finite and > 0".into(),
            }),
            _ => Ok(()),
        }
    }
}

/// How long each phase of a prediction took, s (wall clock).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Loading (or building) the settled bed.
    pub bed_s: f64,
    /// Building the landing world (bed copy, lander, sleep).
    pub setup_s: f64,
    /// Until the lander comes to rest.
    pub contact_phase_s: f64,
    /// After that: grains in free flight and landing.
    pub free_flight_phase_s: f64,
    /// Computing statistics.
    pub statistics_s: f64,
}

/// The prediction. Top-level keys follow the `DustPrediction` message where they overlap; the
/// others name their units.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Prediction {
    /// Highest height reached by a levitated grain (its lowest point above the surface), m.
    pub max_height_m: f64,
    /// When, s after first contact.
    pub max_height_time_s: f64,
    /// Largest number of grains levitated at once.
    pub peak_levitated_count: usize,
    /// When, s.
    pub peak_time_s: f64,
    /// Scale height H of the exponential fit N(h) ~ exp(−h/H) at peak count, m (0 if none).
    pub scale_height_m: f64,
    /// Weighted R² of that fit in log space.
    pub scale_height_fit_r2: f64,
    /// Sample times, s after first contact.
    pub time_s: Vec<f64>,
    /// Levitated grains at each sample.
    pub levitated_count: Vec<usize>,
    /// Height of the highest levitated grain at each sample, m.
    pub max_height_series_m: Vec<f64>,
    /// Mean vertical velocity of the levitated grains at each sample, m/s.
    pub mean_vz_mps: Vec<f64>,
    /// Top of the dust cloud at each sample: the height below which 95 % of the levitated
    /// grains lie, m.
    pub cloud_top_series_m: Vec<f64>,
    /// Cloud top at peak count, m: the height below which 95 % of the levitated grains lie
    /// then. This is the height a count-vs-height histogram shows (the paper's figures), where
    /// [`Prediction::max_height_m`] is the single highest grain at any time.
    pub cloud_top_at_peak_m: f64,
    /// Count per height band at the requested instants, then at peak count (last).
    pub snapshots: Vec<Histogram>,
    /// Grains in the bed.
    pub grains_total: usize,
    /// Wall time of the prediction from input to result, s (bed load included).
    pub wall_time_s: f64,
    /// From the first levitated grain to the dust being back down (the levitated count at or
    /// under `prediction.end_count` or `end_fraction` of its peak), s.
    pub flight_time_s: f64,
    /// First sample with a levitated grain, s.
    pub first_levitation_time_s: f64,
    /// Why the run ended: `dust_settled` or `horizon`.
    pub end_reason: String,
    /// Simulated time, s.
    pub simulated_time_s: f64,
    /// Touchdown speed, m/s.
    pub touchdown_speed_mps: f64,
    /// Velocity angle from vertical, degrees.
    pub touchdown_angle_deg: f64,
    /// Azimuth, degrees.
    pub touchdown_azimuth_deg: f64,
    /// Disc tilt from horizontal, degrees.
    pub lander_tilt_deg: f64,
    /// Dust contact stiffness used, N/m.
    pub dust_stiffness_n_per_m: f64,
    /// Gravity, m/s².
    pub gravity_mps2: f64,
    /// Lander penetration below its starting height when it came to rest, m.
    pub lander_penetration_m: f64,
    /// Lander horizontal travel from touchdown until it came to rest, m.
    pub lander_slide_m: f64,
    /// When the lander came to rest, s (or the end).
    pub lander_rest_time_s: f64,
    /// Undisturbed surface height, m.
    pub bed_surface_z_m: f64,
    /// Trough side, m.
    pub bed_width_m: f64,
    /// Fine grains.
    pub bed_fine_grains: usize,
    /// Coarse grains.
    pub bed_coarse_grains: usize,
    /// Time step, s.
    pub time_step_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Wall time per phase.
    pub phases: PhaseTimes,
    /// The whole fit.
    pub fit: ExponentialFit,
}

/// What a prediction reports as it goes.
#[derive(Clone, Debug)]
pub enum Progress {
    /// Bed loading or building.
    Bed(BedProgress),
    /// The plume blowing the bed before a touchdown: the descent's time done and in all, s.
    Blowing {
        /// s.
        done_s: f64,
        /// s.
        total_s: f64,
        /// Grains awake now.
        awake: usize,
    },
    /// Simulated time of the landing and its horizon, s.
    Landing {
        /// s.
        time_s: f64,
        /// s.
        horizon_s: f64,
        /// Grains levitated now.
        levitated: usize,
        /// Bodies awake now.
        awake: usize,
        /// Neighbour-list rebuilds so far.
        rebuilds: u64,
    },
}

/// An error of the prediction.
#[derive(Debug, thiserror::Error)]
pub enum PredictError {
    /// Bad configuration or input.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The engine refused or failed.
    #[error(transparent)]
    Engine(#[from] DemError),
    /// Stopped on request before its end ([`Predictor::predict_until_cancelled`]).
    #[error("cancelled at {simulated_s:.3} s of simulated time")]
    Cancelled {
        /// Simulated time reached, s after the first contact.
        simulated_s: f64,
    },
}

/// Makes predictions for one configuration, reusing its settled bed.
pub struct Predictor {
    cfg: LandingConfig,
    bed: Arc<SettledBed>,
    bed_s: f64,
}

impl Predictor {
    /// Loads the settled bed of `cfg` from the cache, or builds it (reported through
    /// `progress`).
    pub fn new(
        cfg: LandingConfig,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Self, PredictError> {
        cfg.validate()?;
        let t = Instant::now();
        let bed = bed::load_or_build(&cfg, &mut |p| progress(Progress::Bed(p)))?;
        Ok(Predictor {
            cfg,
            bed: Arc::new(bed),
            bed_s: t.elapsed().as_secs_f64(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &LandingConfig {
        &self.cfg
    }

    /// The settled bed.
    pub fn bed(&self) -> &SettledBed {
        &self.bed
    }

    /// Predicts the dust raised by `touchdown`.
    pub fn predict(
        &self,
        touchdown: &Touchdown,
        overrides: &Overrides,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Prediction, PredictError> {
        self.predict_until_cancelled(touchdown, overrides, progress, None)
    }

    /// [`Predictor::predict`], ending with [`PredictError::Cancelled`] at the end of the DEM
    /// step under way when `cancel` turns true (an action's cancel request: a step of the
    /// paper's bed is milliseconds). Not cancelled, the answer is `predict`'s to the bit.
    pub fn predict_until_cancelled(
        &self,
        touchdown: &Touchdown,
        overrides: &Overrides,
        progress: &mut dyn FnMut(Progress),
        cancel: Option<Arc<AtomicBool>>,
    ) -> Result<Prediction, PredictError> {
        let start = Instant::now();
        touchdown.validate(&self.cfg.touchdown)?;
        let world = self.bed_world(overrides)?;
        self.predict_on(
            world,
            touchdown,
            overrides,
            progress,
            cancel,
            start,
            f64::INFINITY,
        )
    }

    /// The world a touchdown starts from: the settled bed, rims lowered to just above the
    /// surface, the dust as `overrides` ask, every grain asleep until something touches it.
    pub fn bed_world(&self, overrides: &Overrides) -> Result<World, PredictError> {
        let cfg = &self.cfg;
        overrides.validate()?;
        let dust = self.dust(overrides);
        let mut world = World::from_checkpoint_bytes(
            &self.bed.checkpoint,
            Some(self.bed.fingerprint),
            "settled bed",
        )?;
        let mut params = world.params().clone();
        params.sleep = cfg.numerics.sleep;
        params.skin_m = Some(cfg.numerics.skin_m.unwrap_or(0.2 * cfg.bed.fine.r1_min_m));
        params.time_step = cfg
            .numerics
            .time_step_s
            .map_or(crate::dem::TimeStep::Auto, crate::dem::TimeStep::Fixed);
        world.set_params(params)?;
        if let Some(t) = cfg.numerics.threads {
            world.set_threads(t)?;
        }
        world.set_material(DUST, dust.clone())?;
        bed::set_rim_height(
            &mut world,
            self.bed.surface_z_m + 2.0 * cfg.bed.fine.r1_max_m,
        );
        if cfg.numerics.sleep.enabled {
            world.sleep_all();
        }
        Ok(world)
    }

    /// The dust material of a prediction under `overrides`.
    fn dust(&self, overrides: &Overrides) -> crate::dem::Material {
        let mut dust = self.cfg.dust.clone();
        if let Some(k) = overrides.dust_stiffness_n_per_m {
            dust.normal_stiffness_n_per_m = k;
            dust.tangential_stiffness_n_per_m = k;
        }
        dust
    }

    /// The touchdown of `touchdown` on `world` (a [`Predictor::bed_world`], or one prepared
    /// from it, such as a bed the plume has blown): the disc is placed over the bed touching
    /// its highest sphere whose top lies below `place_below_z_m` (grains still flying above
    /// a blown bed do not hold it up), then the landing runs as [`Predictor::predict`] says.
    /// `start` is when the prediction began (its wall time counts from there).
    #[allow(clippy::too_many_arguments)]
    pub fn predict_on(
        &self,
        mut world: World,
        touchdown: &Touchdown,
        overrides: &Overrides,
        progress: &mut dyn FnMut(Progress),
        cancel: Option<Arc<AtomicBool>>,
        start: Instant,
        place_below_z_m: f64,
    ) -> Result<Prediction, PredictError> {
        let cfg = &self.cfg;
        touchdown.validate(&cfg.touchdown)?;
        overrides.validate()?;
        let dust = self.dust(overrides);
        let lander_mat = world.add_material(cfg.lander.material.clone())?;
        let w = self.bed.width_m;
        let start_xy = landing::start_xy(
            w,
            cfg.lander.disc_diameter_m,
            2.0 * cfg.bed.fine.r1_max_m,
            touchdown.velocity_mps,
        );
        let lander = landing::add_disc(
            &mut world,
            &cfg.lander,
            lander_mat,
            start_xy,
            touchdown.attitude(),
            touchdown.velocity_mps,
            place_below_z_m,
        )?;
        world.prepare()?;
        if let Some(e) = world.step_estimate() {
            tracing::debug!(
                "time step {:.3e} s: critical {:.3e} s ({}), stable bound {:.3e} s ({})",
                world.dt_s(),
                e.critical_s,
                e.critical_mode,
                e.stable_bound_s,
                e.bound_mode
            );
        }
        world.set_count_contacts(false);
        if let Some(flag) = &cancel {
            if flag.load(Ordering::Relaxed) {
                return Err(PredictError::Cancelled { simulated_s: 0.0 });
            }
        }
        world.set_interrupt(cancel);
        let z0 = world.position(lander);
        let t0 = world.time_s();
        let steps0 = world.steps();
        let setup_s = start.elapsed().as_secs_f64();

        let p = &cfg.prediction;
        let dt = world.dt_s();
        let per_sample = ((p.sample_interval_s / dt).round() as u64).max(1);
        let surface = self.bed.surface_z_m;
        let speed0 = touchdown.speed_mps();
        let mut samples: Vec<stats::Sample> = Vec::new();
        let mut stats_s = 0.0;
        let (mut contact_s, mut flight_s) = (0.0, 0.0);
        let mut rest_time: Option<f64> = None;
        let mut penetration = 0.0;
        let mut slide = 0.0;
        let mut end_reason = "horizon";
        let mut peak = 0usize;
        let t_run = Instant::now();
        while world.time_s() - t0 < p.horizon_s - 0.5 * dt {
            let tick = Instant::now();
            let cancelled = |e: DemError| match e {
                DemError::Interrupted { time_s, .. } => PredictError::Cancelled {
                    simulated_s: time_s - t0,
                },
                e => e.into(),
            };
            world.run(per_sample - 1).map_err(cancelled)?;
            world.set_count_contacts(true);
            world.run(1).map_err(cancelled)?;
            world.set_count_contacts(false);
            let lander_moving = rest_time.is_none();
            let elapsed = tick.elapsed().as_secs_f64();
            if lander_moving {
                contact_s += elapsed;
            } else {
                flight_s += elapsed;
            }
            let ts = Instant::now();
            let s = stats::sample(&world, surface, lander, world.time_s() - t0);
            stats_s += ts.elapsed().as_secs_f64();
            if rest_time.is_none()
                && (world.is_asleep(lander) || world.velocity(lander).norm() < 0.01 * speed0)
            {
                rest_time = Some(world.time_s() - t0);
                penetration = z0.z - world.position(lander).z;
                let d = world.position(lander) - z0;
                slide = d.x.hypot(d.y);
            }
            tracing::trace!(
                "t {:.3} s: lander at {:?}, velocity {:?}, {} levitated, {} awake",
                world.time_s() - t0,
                world.position(lander),
                world.velocity(lander),
                s.count,
                world.awake_count()
            );
            peak = peak.max(s.count);
            progress(Progress::Landing {
                time_s: world.time_s() - t0,
                horizon_s: p.horizon_s,
                levitated: s.count,
                awake: world.awake_count(),
                rebuilds: world.counters().rebuilds,
            });
            let threshold = p
                .end_count
                .max((p.end_fraction * peak as f64).floor() as usize);
            let done = peak > threshold && s.count <= threshold && rest_time.is_some();
            samples.push(s);
            if done {
                end_reason = "dust_settled";
                break;
            }
        }
        let _ = t_run;
        let c = world.counters();
        tracing::debug!(
            "landing: {} steps, {} rebuilds ({} forced); integrate {:.2} s, neighbour {:.2} s, contacts {:.2} s, gather {:.2} s",
            c.steps,
            c.rebuilds,
            c.forced_rebuilds,
            c.integrate.as_secs_f64(),
            c.neighbor.as_secs_f64(),
            c.contacts.as_secs_f64(),
            c.gather.as_secs_f64()
        );
        let ts = Instant::now();
        let counts: Vec<usize> = samples.iter().map(|s| s.count).collect();
        let heights: Vec<f64> = samples.iter().map(|s| s.max_height_m).collect();
        let ip = stats::argmax(&counts).unwrap_or(0);
        let ih = stats::argmax(&heights).unwrap_or(0);
        let time_s: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
        let first = counts.iter().position(|&c| c > 0);
        let peak_count = counts.iter().copied().max().unwrap_or(0);
        let threshold = p
            .end_count
            .max((p.end_fraction * peak_count as f64).floor() as usize);
        let last = counts.iter().rposition(|&c| c > threshold);
        let mut snapshots: Vec<Histogram> = p
            .snapshot_times_s
            .iter()
            .filter_map(|&t| samples.iter().find(|s| s.time_s >= t - 0.5 * dt))
            .map(|s| Histogram::of(s.time_s, &s.heights_m, p.height_band_m))
            .collect();
        let at_peak = samples
            .get(ip)
            .map(|s| Histogram::of(s.time_s, &s.heights_m, p.height_band_m))
            .unwrap_or(Histogram::of(0.0, &[], p.height_band_m));
        let fit = stats::fit_exponential(&at_peak);
        snapshots.push(at_peak);
        stats_s += ts.elapsed().as_secs_f64();
        let sim_end = world.time_s() - t0;
        Ok(Prediction {
            max_height_m: heights.get(ih).copied().unwrap_or(0.0),
            max_height_time_s: time_s.get(ih).copied().unwrap_or(0.0),
            peak_levitated_count: counts.get(ip).copied().unwrap_or(0),
            peak_time_s: time_s.get(ip).copied().unwrap_or(0.0),
            scale_height_m: fit.scale_height_m.unwrap_or(0.0),
            scale_height_fit_r2: fit.r2,
            levitated_count: counts,
            max_height_series_m: heights,
            mean_vz_mps: samples.iter().map(|s| s.mean_vz_mps).collect(),
            cloud_top_at_peak_m: samples.get(ip).map_or(0.0, |s| s.quantile_height_m(0.95)),
            cloud_top_series_m: samples.iter().map(|s| s.quantile_height_m(0.95)).collect(),
            snapshots,
            grains_total: self.bed.fine_grains + self.bed.coarse_grains,
            wall_time_s: self.bed_s + start.elapsed().as_secs_f64(),
            flight_time_s: match (first, last) {
                (Some(a), Some(b)) if b >= a => time_s[b] - time_s[a] + p.sample_interval_s,
                _ => 0.0,
            },
            first_levitation_time_s: first.map_or(0.0, |a| time_s[a]),
            end_reason: end_reason.into(),
            simulated_time_s: sim_end,
            touchdown_speed_mps: speed0,
            touchdown_angle_deg: touchdown.angle_deg(),
            touchdown_azimuth_deg: touchdown
                .velocity_mps
                .y
                .atan2(touchdown.velocity_mps.x)
                .to_degrees(),
            lander_tilt_deg: touchdown.tilt_deg(),
            dust_stiffness_n_per_m: dust.normal_stiffness_n_per_m,
            gravity_mps2: cfg.gravity_mps2,
            lander_penetration_m: penetration,
            lander_slide_m: slide,
            lander_rest_time_s: rest_time.unwrap_or(sim_end),
            bed_surface_z_m: surface,
            bed_width_m: w,
            bed_fine_grains: self.bed.fine_grains,
            bed_coarse_grains: self.bed.coarse_grains,
            time_step_s: dt,
            steps: world.steps() - steps0,
            phases: PhaseTimes {
                bed_s: self.bed_s,
                setup_s,
                contact_phase_s: contact_s,
                free_flight_phase_s: flight_s,
                statistics_s: stats_s,
            },
            time_s,
            fit,
        })
    }
}

/// Checks that a world body is the free disc (a guard for callers holding ids).
pub fn is_free(world: &World, id: crate::dem::BodyId) -> bool {
    world.bodies().motion[world.index(id)] == Motion::Free
}
