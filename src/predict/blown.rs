//! The touchdown on a bed the plume has blown: the descent's exhaust craters the settled bed
//! ([`crate::scenario::plume_bed::blow`]), then the disc lands on that bed with the descent's
//! velocity at contact; the same touchdown on the un-blown bed is run beside it.

use std::time::Instant;

use serde::Serialize;

use super::{Overrides, PredictError, Prediction, Predictor, Progress, Touchdown};
use crate::dem::Vec3;
use crate::plume::config::PlumeConfig;
use crate::plume::descent::{DescentProfile, DescentSample};
use crate::plume::steady::SteadyError;
use crate::scenario::plume_bed::{BedFrame, BedPlumeError, BedSample, BlowSettings, Blowing, blow};

/// An error of a blown-bed prediction.
#[derive(Debug, thiserror::Error)]
pub enum BlownError {
    /// The touchdown.
    #[error(transparent)]
    Predict(#[from] PredictError),
    /// The plume on the bed.
    #[error(transparent)]
    Bed(#[from] BedPlumeError),
    /// The descent.
    #[error(transparent)]
    Plume(#[from] SteadyError),
}

/// What a grain handed to the tracers did, in short.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HandoffRow {
    /// When, s (the descent's clock).
    pub time_s: f64,
    /// Nozzle-exit altitude, m.
    pub altitude_m: f64,
    /// Volume diameter, m.
    pub diameter_m: f64,
    /// Elevation of its velocity where it left the DEM domain, degrees.
    pub exit_angle_deg: f64,
    /// Its speed there, m/s.
    pub exit_speed_mps: f64,
    /// Elevation where it left the gas (the tracers' launch angle), degrees.
    pub launch_angle_deg: f64,
    /// Its speed there, m/s.
    pub launch_speed_mps: f64,
    /// Where it lands, from the point under the nozzle, m (flat Moon).
    pub range_m: f64,
    /// Highest point, m.
    pub peak_height_m: f64,
}

/// The blown-bed prediction.
#[derive(Debug, Clone, Serialize)]
pub struct BlownPrediction {
    /// Crater depth at touchdown (its deepest ring), m.
    pub crater_depth_m: f64,
    /// Depth at the point under the nozzle at touchdown, m.
    pub crater_centre_depth_m: f64,
    /// Crater radius at touchdown, m.
    pub crater_radius_m: f64,
    /// Whether the crater reaches the bed's edge (its radius is then a lower bound).
    pub crater_reaches_edge: bool,
    /// The touchdown both beds take: the footpads' velocity at contact and the attitude.
    #[serde(skip)]
    pub touchdown_input: Touchdown,
    /// The touchdown on the blown bed.
    pub touchdown: Prediction,
    /// The same touchdown on the same bed without the gas.
    pub touchdown_unblown: Prediction,
    /// Nozzle-exit altitude where the gas began to act on the bed, m.
    pub start_altitude_m: f64,
    /// Seconds the gas acted before contact (engine on, then the bed under gravity), s.
    pub blown_time_s: f64,
    /// The footpads' speed at contact, m/s.
    pub contact_speed_mps: f64,
    /// Grains in the bed.
    pub grains: usize,
    /// Grains handed to the tracers.
    pub grains_handed_off: usize,
    /// The bed's inner width, m.
    pub bed_width_m: f64,
    /// The bed over the descent.
    pub samples: Vec<BedSample>,
    /// The crater's rings' mid-radii, m.
    pub ring_radius_m: Vec<f64>,
    /// Crater depth by ring at each sample, m.
    pub crater_profiles_m: Vec<Vec<f64>>,
    /// The grains handed to the tracers.
    pub handoffs: Vec<HandoffRow>,
    /// Median launch angle of the handed-off grains where they left the gas, degrees.
    pub handoff_angle_median_deg: Option<f64>,
    /// Their median speed there, m/s.
    pub handoff_speed_median_mps: Option<f64>,
    /// DEM time step of the blowing, s.
    pub time_step_s: f64,
    /// Wall time of the blowing, s.
    pub blow_wall_s: f64,
    /// Wall time of the whole prediction (the blowing and both touchdowns), s.
    pub bed_wall_time_s: f64,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Blows `world`, a [`Predictor::bed_world`] of `predictor`, through the descent of `samples`
/// under `cfg`: the bed centred `cfg.bed.offset_m` from the point under the nozzle, its domain's
/// ceiling `cfg.bed.ceiling_m` (default: the bed's width), its fine grains the surface map's
/// cell. `progress(done_s, total_s, awake)` as it goes.
pub fn blow_bed(
    predictor: &Predictor,
    world: &mut crate::dem::World,
    cfg: &PlumeConfig,
    samples: &[DescentSample],
    progress: &mut dyn FnMut(f64, f64, usize),
) -> Result<Blowing, BlownError> {
    let lc = predictor.config();
    let bed = predictor.bed();
    let profile = DescentProfile::new(cfg, samples)?;
    let settings = BlowSettings {
        cfg,
        profile: &profile,
        frame: BedFrame::new(
            bed.width_m,
            bed.surface_z_m,
            cfg.bed.offset_m,
            cfg.bed.ceiling_m.unwrap_or(bed.width_m),
        ),
        fine_diameter_m: 2.0 * lc.bed.fine.r1_max_m,
        grain_density_kg_per_m3: lc.dust.density_kg_per_m3,
    };
    Ok(blow(world, &settings, progress)?)
}

/// Blows the predictor's bed through the descent of `samples` under `cfg`, lands the disc on
/// it with the footpads' velocity at contact (vertical, the attitude of the last sample), and
/// lands it on the un-blown bed alike.
pub fn predict_blown(
    predictor: &Predictor,
    cfg: &PlumeConfig,
    samples: &[DescentSample],
    progress: &mut dyn FnMut(Progress),
) -> Result<BlownPrediction, BlownError> {
    predict_blown_with(predictor, cfg, samples, None, progress)
}

/// [`predict_blown`], the disc landing with `touchdown` if given (the node's touchdown, from
/// its velocity and attitude inputs) instead of the descent's contact velocity: the bed is
/// blown until the descent's contact either way.
pub fn predict_blown_with(
    predictor: &Predictor,
    cfg: &PlumeConfig,
    samples: &[DescentSample],
    touchdown: Option<&Touchdown>,
    progress: &mut dyn FnMut(Progress),
) -> Result<BlownPrediction, BlownError> {
    let start = Instant::now();
    let overrides = Overrides::default();
    let mut world = predictor.bed_world(&overrides)?;
    let clock = world.time_s();
    // The highest grain top of the settled bed: the disc is placed on the blown bed below one
    // fine grain above it, so that grains still in flight do not hold it up.
    let highest = world
        .spheres()
        .kin
        .iter()
        .map(|k| k.pos.z + k.radius)
        .fold(f64::NEG_INFINITY, f64::max);
    let fine_d = 2.0 * predictor.config().bed.fine.r1_max_m;
    let t_blow = Instant::now();
    let blowing = blow_bed(
        predictor,
        &mut world,
        cfg,
        samples,
        &mut |done_s, total_s, awake| {
            progress(Progress::Blowing {
                done_s,
                total_s,
                awake,
            })
        },
    )?;
    let blow_wall_s = t_blow.elapsed().as_secs_f64();
    // The touchdown starts on the blown bed, in the same world, at the settled bed's clock.
    world.set_time_s(clock).map_err(PredictError::from)?;
    let blown_world = world;
    let attitude = samples
        .iter()
        .rev()
        .find(|s| s.time_s <= blowing.contact_s)
        .map_or(nalgebra::UnitQuaternion::identity(), |s| s.attitude);
    let q = attitude.quaternion();
    let touchdown = touchdown.copied().unwrap_or(Touchdown {
        velocity_mps: Vec3::new(0.0, 0.0, blowing.contact_velocity_mps.min(0.0)),
        attitude_wxyz: [q.w, q.i, q.j, q.k],
    });
    let t_td = Instant::now();
    let touchdown_blown = predictor.predict_on(
        blown_world,
        &touchdown,
        &overrides,
        progress,
        None,
        t_td,
        highest + fine_d,
    )?;
    let touchdown_unblown = predictor.predict(&touchdown, &overrides, progress)?;
    let handoffs: Vec<HandoffRow> = blowing
        .handoffs
        .iter()
        .map(|h| HandoffRow {
            time_s: h.time_s,
            altitude_m: h.altitude_m,
            diameter_m: h.diameter_m,
            exit_angle_deg: h.exit_angle_deg,
            exit_speed_mps: h.exit_speed_mps,
            launch_angle_deg: h.flight.launch_angle_deg,
            launch_speed_mps: h.flight.launch_speed_mps,
            range_m: h.flight.range_m,
            peak_height_m: h.flight.peak_height_m,
        })
        .collect();
    Ok(BlownPrediction {
        crater_depth_m: blowing.crater.depth_m,
        crater_centre_depth_m: blowing.crater.centre_depth_m,
        crater_radius_m: blowing.crater.radius_m,
        crater_reaches_edge: blowing.crater.reaches_edge,
        touchdown_input: touchdown,
        touchdown: touchdown_blown,
        touchdown_unblown,
        start_altitude_m: blowing.start_altitude_m,
        blown_time_s: blowing.contact_s - blowing.start_s,
        contact_speed_mps: -blowing.contact_velocity_mps,
        grains: blowing.grains,
        grains_handed_off: blowing.handoffs.len(),
        bed_width_m: predictor.bed().width_m,
        handoff_angle_median_deg: median(handoffs.iter().map(|h| h.launch_angle_deg).collect()),
        handoff_speed_median_mps: median(handoffs.iter().map(|h| h.launch_speed_mps).collect()),
        handoffs,
        samples: blowing.samples,
        ring_radius_m: blowing.ring_radius_m,
        crater_profiles_m: blowing.crater_profiles_m,
        time_step_s: blowing.time_step_s,
        blow_wall_s,
        bed_wall_time_s: start.elapsed().as_secs_f64(),
    })
}
