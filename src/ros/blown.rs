//! The node's DEM jobs, run alike by its worker and by the bag replay: the touchdown, a note for
//! its message, and on the blown-bed path (`plume_with_bed`) the descent so far. Such a job
//! blows the settled bed through that descent, as if the engine were cut at its newest thrust
//! ([`crate::predict::blown::predict_blown_with`]), lands the touchdown on it and on the
//! un-blown bed, and answers with the touchdown on the blown bed and the crater
//! ([`CraterPrediction`]).

use super::input::Candidate;
use super::msgs::{CraterPrediction, Header};
use crate::plume::config::PlumeConfig;
use crate::plume::descent::DescentSample;
use crate::predict::blown::{BlownPrediction, predict_blown_with};
use crate::predict::{Overrides, Prediction, Predictor};

/// One DEM job.
#[derive(Clone, Debug)]
pub struct DemJob {
    /// The touchdown.
    pub candidate: Candidate,
    /// A note for its message (why the DEM answers, and on which bed).
    pub note: String,
    /// The descent the bed is blown by (None: the un-blown bed).
    pub descent: Option<Vec<DescentSample>>,
}

/// A DEM job's answer.
#[derive(Clone, Debug)]
pub struct DemAnswer {
    /// The touchdown (on the blown bed for a job with a descent).
    pub prediction: Prediction,
    /// The crater, for a job with a descent.
    pub crater: Option<CraterPrediction>,
}

/// Joins two notes with "; ", leaving out an empty one.
fn joined(a: &str, b: &str) -> String {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.into(),
        (_, true) => a.into(),
        _ => format!("{a}; {b}"),
    }
}

impl DemJob {
    /// The job of `candidate` with `note`, blown by `descent` if given (the blown-bed path's
    /// descent so far; without a thrust yet the bed is not blown, and the note says so).
    pub fn new(candidate: Candidate, note: &str, descent: Option<Vec<DescentSample>>) -> Self {
        let (note, descent) = match descent {
            Some(d) if !d.is_empty() => (
                joined(
                    note,
                    &format!(
                        "on the bed blown by {} of the descent's thrust instants",
                        d.len()
                    ),
                ),
                Some(d),
            ),
            Some(_) => (joined(note, "no thrust yet: on the un-blown bed"), None),
            None => (note.to_string(), None),
        };
        DemJob {
            candidate,
            note,
            descent,
        }
    }

    /// Runs the job with `predictor` (and the plume of `plume` for a job with a descent).
    pub fn run(
        &self,
        predictor: &Predictor,
        plume: Option<&PlumeConfig>,
        frame_id: &str,
        progress: &mut dyn FnMut(crate::predict::Progress),
    ) -> Result<DemAnswer, String> {
        let c = &self.candidate;
        match (&self.descent, plume) {
            (Some(descent), Some(cfg)) => {
                let b = predict_blown_with(predictor, cfg, descent, Some(&c.touchdown), progress)
                    .map_err(|e| format!("the blown bed: {e}"))?;
                let crater = crater_message(c, &b, descent, frame_id);
                Ok(DemAnswer {
                    prediction: b.touchdown,
                    crater: Some(crater),
                })
            }
            _ => predictor
                .predict(&c.touchdown, &Overrides::default(), progress)
                .map(|prediction| DemAnswer {
                    prediction,
                    crater: None,
                })
                .map_err(|e| e.to_string()),
        }
    }
}

/// The nozzle-exit altitude of the engine's cut in `descent`: its newest powered instant's
/// (None: the engine never fired).
pub fn cutoff_altitude_m(descent: &[DescentSample]) -> Option<f64> {
    descent
        .iter()
        .rev()
        .find(|s| s.thrust_n > 0.0)
        .map(|s| s.altitude_m)
}

/// The crater message of `b`, the blown-bed prediction of `c` over `descent`.
pub fn crater_message(
    c: &Candidate,
    b: &BlownPrediction,
    descent: &[DescentSample],
    frame_id: &str,
) -> CraterPrediction {
    let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let s = &b.samples;
    CraterPrediction {
        header: Header {
            stamp: c.stamp,
            frame_id: frame_id.to_string(),
        },
        touchdown_velocity: c.velocity,
        attitude: c.attitude,
        source: CraterPrediction::SOURCE_DEM,
        descent_instants: count(descent.len()),
        cutoff_altitude_m: cutoff_altitude_m(descent).unwrap_or(f64::NAN),
        start_altitude_m: b.start_altitude_m,
        contact_time_s: s.last().map_or(f64::NAN, |x| x.time_s),
        blown_time_s: b.blown_time_s,
        contact_speed_mps: b.contact_speed_mps,
        crater_depth_m: b.crater_depth_m,
        crater_centre_depth_m: b.crater_centre_depth_m,
        crater_radius_m: b.crater_radius_m,
        crater_depth_m_stddev: f64::NAN,
        crater_radius_m_stddev: f64::NAN,
        crater_reaches_edge: b.crater_reaches_edge,
        bed_width_m: b.bed_width_m,
        grains_total: count(b.grains),
        grains_handed_off: count(b.grains_handed_off),
        handoff_angle_median_deg: b.handoff_angle_median_deg.unwrap_or(f64::NAN),
        handoff_speed_median_mps: b.handoff_speed_median_mps.unwrap_or(f64::NAN),
        time_s: s.iter().map(|x| x.time_s).collect(),
        nozzle_altitude_m: s.iter().map(|x| x.altitude_m).collect(),
        crater_depth_series_m: s.iter().map(|x| x.crater_depth_m).collect(),
        crater_radius_series_m: s.iter().map(|x| x.crater_radius_m).collect(),
        grains_handed_off_series: s.iter().map(|x| count(x.grains_handed_off)).collect(),
        ring_radius_m: b.ring_radius_m.clone(),
        crater_profile_m: b.crater_profiles_m.last().cloned().unwrap_or_default(),
        peak_levitated_count_unblown: count(b.touchdown_unblown.peak_levitated_count),
        max_height_m_unblown: b.touchdown_unblown.max_height_m,
        cloud_top_at_peak_m_unblown: b.touchdown_unblown.cloud_top_at_peak_m,
        wall_time_s: b.bed_wall_time_s,
    }
}
