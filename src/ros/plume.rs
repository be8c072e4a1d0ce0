//! The node's plume path, on an explicit clock: each instant that brings a thrust is answered,
//! at most `plume_rate_hz` times a second, with the plume's steady state
//! ([`crate::plume::steady::steady_state`]) at the newest accepted thrust, altitude and
//! attitude, as a [`PlumePrediction`]; the erosion rate of each answer is held until the next,
//! so `eroded_mass_kg` is the mass eroded since the first. The node drives it with its clock,
//! the bag replay with the recorded log times, so both answer alike.
//!
//! The thrust is checked on arrival by the [`Gate`] ([`super::gate::ThrustRules`]); what the
//! gas model refuses (the nozzle at or below the surface, an engine pointing up) is refused
//! here, counted and rate-limited with every other refusal. The decisions ([`PlumeTrack`]) are
//! cheap and taken where the gate's are; the answers ([`PlumeSolver`], tens of milliseconds)
//! are computed in the order they were due, on the node's plume thread or inline in the
//! replay, so both publish the same answers.

use nalgebra::{Quaternion as NQuaternion, UnitQuaternion};

use super::config::NodeConfig;
use super::gate::{Gate, ThrustRules};
use super::input::{Rejection, kinds};
use super::msgs::{Header, PlumePrediction, PredictorStatus, Quaternion, Time};
use crate::plume::config::PlumeConfig;
use crate::plume::descent::{DescentInstant, DescentSample, held_samples};
use crate::plume::steady::{PlumeInput, steady_state};

/// What an instant with a thrust gave.
#[derive(Clone, Debug, PartialEq)]
pub enum PlumeEvent {
    /// An answer to compute ([`PlumeSolver::answer`]), in the order given.
    Due(PlumeJob),
    /// A refusal to publish on the status topic (already counted and rate-limited).
    Refused(Rejection),
}

/// One instant to answer: when, and the plume's input there.
#[derive(Clone, Debug, PartialEq)]
pub struct PlumeJob {
    /// The instant, s since the epoch.
    pub now_s: f64,
    /// The thrust message's stamp.
    pub stamp: Time,
    /// The nozzle's altitude, the thrust (zero: the engine is off) and the attitude.
    pub input: PlumeInput,
    /// The attitude as received.
    pub attitude: Quaternion,
}

/// The plume path's decisions: which instants are answered (at most `plume_rate_hz` a
/// second), and what is refused. Cheap: it runs where the gate does.
pub struct PlumeTrack {
    cfg: PlumeConfig,
    min_gap_s: f64,
    /// When the last answer was due, s since the epoch.
    last_s: Option<f64>,
    /// Every instant the plume took, for the blown bed (None: the node has no blown-bed path).
    descent: Option<Vec<DescentInstant>>,
}

/// The plume path's answers, computed in the order the instants were due (in the node, on a
/// thread of its own, so the inputs' loop does not wait for them); holds the eroded mass.
pub struct PlumeSolver {
    cfg: PlumeConfig,
    frame_id: String,
    /// The last answer: when (s since the epoch) and its erosion rate, kg/s.
    last: Option<(f64, f64)>,
    eroded_mass_kg: f64,
    /// One thread: the answer does not wait for the DEM's threads, and is the same on any.
    pool: rayon::ThreadPool,
}

/// The plume configuration `cfg` with the node's ejecta numerics.
fn node_plume(node: &NodeConfig, mut cfg: PlumeConfig) -> Result<PlumeConfig, String> {
    cfg.ejecta.launch_sites = node.plume_launch_sites as usize;
    cfg.ejecta.launch_heights = node.plume_launch_heights as usize;
    cfg.validate("the node's plume parcels")
        .map_err(|e| e.to_string())?;
    Ok(cfg)
}

/// The plume path of `node` with the plume configuration `cfg` (the node's ejecta numerics
/// applied): its decisions and its solver.
pub fn plume_path(
    node: &NodeConfig,
    cfg: PlumeConfig,
) -> Result<(PlumeTrack, PlumeSolver), String> {
    let cfg = node_plume(node, cfg)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .thread_name(|_| "plume".into())
        .build()
        .map_err(|e| format!("the plume's thread: {e}"))?;
    Ok((
        PlumeTrack {
            cfg: cfg.clone(),
            min_gap_s: 1.0 / node.plume_rate_hz,
            last_s: None,
            descent: node.plume_with_bed.then(Vec::new),
        },
        PlumeSolver {
            cfg,
            frame_id: node.frame_id.clone(),
            last: None,
            eroded_mass_kg: 0.0,
            pool,
        },
    ))
}

/// The plume configuration of `node`'s blown-bed path as its file says (without the node's
/// ejecta numerics: a blown-bed atlas is checked against it); None without a blown-bed path.
pub fn bed_plume(node: &NodeConfig) -> Result<Option<PlumeConfig>, String> {
    match (&node.plume_config, node.plume_with_bed) {
        (Some(path), true) => PlumeConfig::load(path)
            .map(Some)
            .map_err(|e| format!("plume_config: {e}")),
        _ => Ok(None),
    }
}

/// Loads `node.plume_config`; None if the node has no plume path.
pub fn load_plume_path(node: &NodeConfig) -> Result<Option<(PlumeTrack, PlumeSolver)>, String> {
    let Some(path) = &node.plume_config else {
        return Ok(None);
    };
    let cfg = PlumeConfig::load(path).map_err(|e| format!("plume_config: {e}"))?;
    plume_path(node, cfg).map(Some)
}

impl PlumeTrack {
    /// The rules the gate checks thrust messages by.
    pub fn thrust_rules(&self, node: &NodeConfig) -> ThrustRules {
        ThrustRules {
            frame_id: node.plume_thrust_frame_id.clone(),
            max_thrust_n: self.cfg.lander.max_thrust_n,
        }
    }

    /// The plume configuration, as the node uses it.
    pub fn config(&self) -> &PlumeConfig {
        &self.cfg
    }

    /// The descent so far as the blown bed takes it ([`held_samples`]: every instant with a
    /// thrust the plume took, whatever the plume rate), or None without a blown-bed path.
    pub fn descent(&self) -> Option<Vec<DescentSample>> {
        self.descent.as_deref().map(held_samples)
    }

    /// Takes the run-time parameters of `node` (the plume rate).
    pub fn reconfigure(&mut self, node: &NodeConfig) {
        self.min_gap_s = 1.0 / node.plume_rate_hz;
    }

    /// Judges the instant `gate` has just judged, if it brought a thrust: due for an answer if
    /// the last was `1 / plume_rate_hz` ago and the gas model takes the input, else refused;
    /// called where [`Gate::settle`] is, after it.
    pub fn settle(&mut self, gate: &mut Gate) -> Option<PlumeEvent> {
        let now_s = gate.take_thrust()?;
        let too_soon = self
            .last_s
            .is_some_and(|t| now_s - t < self.min_gap_s * (1.0 - 1e-9));
        if too_soon && self.descent.is_none() {
            return None;
        }
        let inputs = gate.inputs();
        let thrust = inputs.thrust.clone()?;
        let stamp = thrust.header.stamp;
        // The instant as the plume takes it (None: no altitude yet), and whether the gas model
        // takes it (an engine that is off always is).
        let taken = inputs.altitude.as_ref().map(|altitude| {
            let q = inputs
                .attitude
                .as_ref()
                .map_or(Quaternion::default(), |a| a.quaternion);
            let input = PlumeInput {
                altitude_m: f64::from(altitude.range) + self.cfg.lander.reference_above_footpads_m,
                thrust_n: thrust.wrench.force.z,
                attitude: UnitQuaternion::from_quaternion(NQuaternion::new(q.w, q.x, q.y, q.z)),
            };
            let valid = if input.thrust_n > 0.0 {
                input.validate(&self.cfg).map_err(|e| e.to_string())
            } else {
                Ok(())
            };
            (input, q, valid)
        });
        if let Some((input, _, Ok(()))) = &taken {
            if let Some(log) = self.descent.as_mut() {
                log.push(DescentInstant {
                    time_s: now_s,
                    altitude_m: input.altitude_m,
                    thrust_n: input.thrust_n,
                    attitude: input.attitude,
                });
            }
        }
        if too_soon {
            return None;
        }
        let refuse = |gate: &mut Gate, kind: &'static str, message: String| {
            gate.refused(Rejection::of(kind, message, stamp), now_s)
                .map(PlumeEvent::Refused)
        };
        let Some((input, q, valid)) = taken else {
            return refuse(
                gate,
                kinds::ALTITUDE_MISSING,
                "thrust: no altitude yet, the plume needs the nozzle's height".into(),
            );
        };
        if let Err(e) = valid {
            return refuse(gate, kinds::PLUME_REFUSED, format!("thrust: {e}"));
        }
        self.last_s = Some(now_s);
        Some(PlumeEvent::Due(PlumeJob {
            now_s,
            stamp,
            input,
            attitude: q,
        }))
    }
}

/// The `kind` of the [`PredictorStatus::FAILED`] for a plume answer that could not be
/// computed.
pub const KIND_PLUME_FAILED: &str = "plume_failed";

/// The status of a plume answer that could not be computed (`why`).
pub fn plume_failure(job: &PlumeJob, why: &str, frame_id: &str) -> PredictorStatus {
    PredictorStatus {
        header: Header {
            stamp: job.stamp,
            frame_id: frame_id.to_string(),
        },
        status: PredictorStatus::FAILED,
        kind: KIND_PLUME_FAILED.into(),
        message: format!("plume answer failed: {why}"),
        touchdown_velocity: Default::default(),
        attitude: job.attitude,
    }
}

impl PlumeSolver {
    /// The answer to `job` (the jobs in the order they were due): the steady state, and the
    /// mass eroded since the first answer, each answer's rate held until the next.
    pub fn answer(&mut self, job: &PlumeJob) -> Result<PlumePrediction, String> {
        let input = &job.input;
        let mut msg = PlumePrediction {
            header: Header {
                stamp: job.stamp,
                frame_id: self.frame_id.clone(),
            },
            state: PlumePrediction::ENGINE_OFF,
            nozzle_altitude_m: input.altitude_m,
            thrust_n: input.thrust_n,
            attitude: job.attitude,
            onset_altitude_m: f64::NAN,
            ejecta_angle_median_deg: f64::NAN,
            ejecta_angle_p90_deg: f64::NAN,
            capture_radius_m: self.cfg.ejecta.capture_radius_m,
            height_band_edges_m: self.cfg.ejecta.height_bands_m.clone(),
            grains_per_height_band: vec![0.0; self.cfg.ejecta.height_bands_m.len() - 1],
            ..Default::default()
        };
        let rate = if input.thrust_n > 0.0 {
            let s = self
                .pool
                .install(|| steady_state(&self.cfg, input, true))
                .map_err(|e| e.to_string())?;
            msg.state = if s.erosion_rate_kg_per_s > 0.0 {
                PlumePrediction::ERODING
            } else {
                PlumePrediction::NOT_ERODING
            };
            msg.surface_force_n = s.surface_force_n;
            msg.stagnation_pressure_pa = s.stagnation_pressure_pa;
            msg.peak_shear_stress_pa = s.peak_shear_stress_pa;
            msg.erosion_rate_kg_per_s = s.erosion_rate_kg_per_s;
            msg.onset_altitude_m = s.onset_altitude_m.unwrap_or(f64::NAN);
            if let Some(e) = &s.ejecta {
                let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
                msg.ejecta_escaped_fraction = e.escaped_fraction;
                msg.ejecta_angle_median_deg = nan(e.angle_median_deg);
                msg.ejecta_angle_p90_deg = nan(e.angle_p90_deg);
                msg.ejecta_max_speed_mps = e.max_speed_mps;
                msg.diameters_um = e.by_size.iter().map(|c| c.diameter_um).collect();
                msg.ejecta_speed_mps = e.by_size.iter().map(|c| nan(c.median_speed_mps)).collect();
                msg.ejecta_range_m = e.by_size.iter().map(|c| nan(c.median_range_m)).collect();
                msg.grains_per_height_band = e.grains_per_height_band.clone();
            }
            s.erosion_rate_kg_per_s
        } else {
            0.0
        };
        if let Some((t, r)) = self.last {
            self.eroded_mass_kg += r * (job.now_s - t);
        }
        self.last = Some((job.now_s, rate));
        msg.eroded_mass_kg = self.eroded_mass_kg;
        Ok(msg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::LandingConfig;
    use crate::plume::config::CHANGE4_YAML;
    use crate::ros::gate::Input;
    use crate::ros::msgs::{QuaternionStamped, Range, Time, Vector3, Wrench, WrenchStamped};

    const T0: f64 = 1.8e9;

    struct Path {
        track: PlumeTrack,
        solver: PlumeSolver,
    }

    fn track() -> (Path, Gate) {
        let node = NodeConfig::default();
        let cfg = PlumeConfig::from_yaml(CHANGE4_YAML, "ce4").unwrap();
        let (track, solver) = plume_path(&node, cfg).unwrap();
        let gate =
            Gate::new(&node, &LandingConfig::default()).with_thrust(track.thrust_rules(&node));
        (Path { track, solver }, gate)
    }

    /// What an instant gave: a refusal, or the answer.
    #[derive(Debug)]
    enum Got {
        Refused(Rejection),
        Answer(Box<PlumePrediction>),
    }

    fn header(t: f64, frame: &str) -> Header {
        Header {
            stamp: Time::from_secs_f64(t),
            frame_id: frame.into(),
        }
    }

    fn thrust(t: f64, fz: f64) -> Input {
        Input::Thrust(WrenchStamped {
            header: header(t, "base_link"),
            wrench: Wrench {
                force: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: fz,
                },
                torque: Vector3::default(),
            },
        })
    }

    fn altitude(t: f64, m: f32) -> Input {
        Input::Altitude(Range {
            header: header(t, "surface"),
            range: m,
            ..Range::default()
        })
    }

    fn tilted(t: f64, deg: f64) -> Input {
        let h = deg.to_radians() / 2.0;
        Input::Attitude(QuaternionStamped {
            header: header(t, "surface"),
            quaternion: Quaternion {
                x: h.sin(),
                y: 0.0,
                z: 0.0,
                w: h.cos(),
            },
        })
    }

    /// One instant: its inputs taken, then judged (touchdown, then plume), and answered.
    fn instant(p: &mut Path, g: &mut Gate, inputs: &[Input], t: f64) -> Vec<Got> {
        let mut out = Vec::new();
        for m in inputs {
            if let Some(r) = g.receive(m.clone(), t) {
                out.push(Got::Refused(r));
            }
        }
        g.settle();
        match p.track.settle(g) {
            Some(PlumeEvent::Due(job)) => {
                out.push(Got::Answer(Box::new(p.solver.answer(&job).unwrap())))
            }
            Some(PlumeEvent::Refused(r)) => out.push(Got::Refused(r)),
            None => {}
        }
        out
    }

    fn kind(e: &[Got]) -> Vec<&'static str> {
        e.iter()
            .map(|e| match e {
                Got::Refused(r) => r.kind,
                Got::Answer(_) => "answer",
            })
            .collect()
    }

    #[test]
    fn bad_thrusts_are_refused_by_name_and_a_good_one_is_answered() {
        let (mut p, mut g) = track();
        // Before any altitude: the plume cannot place the nozzle.
        let e = instant(&mut p, &mut g, &[thrust(T0, 2000.0)], T0);
        assert_eq!(kind(&e), ["altitude_missing"]);
        let mut t = T0 + 2.0;
        for (bad, expected, word) in [
            (thrust(t, f64::NAN), "not_finite", "not finite"),
            (thrust(t, -5.0), "thrust_negative", "negative"),
            (thrust(t, 9000.0), "thrust_above_limit", "7500"),
        ] {
            let e = instant(&mut p, &mut g, &[altitude(t, 3.0), bad], t);
            assert_eq!(kind(&e), [expected]);
            let Got::Refused(r) = &e[0] else {
                unreachable!()
            };
            assert!(
                r.message.contains("thrust") && r.message.contains(word),
                "{}",
                r.message
            );
            t += 2.0;
        }
        let mut sideways = thrust(t, 2000.0);
        if let Input::Thrust(w) = &mut sideways {
            w.header.frame_id = "surface".into();
        }
        assert_eq!(
            kind(&instant(&mut p, &mut g, &[sideways], t)),
            ["unknown_frame"]
        );
        // The lander on its side points the engine sideways: the gas model refuses it.
        t += 2.0;
        let e = instant(&mut p, &mut g, &[tilted(t, 100.0), thrust(t, 2000.0)], t);
        assert_eq!(kind(&e), ["plume_refused"]);
        // A good instant after all of that is answered, at the nozzle's height.
        t += 2.0;
        let e = instant(
            &mut p,
            &mut g,
            &[tilted(t, 3.0), altitude(t, 4.0), thrust(t, 2000.0)],
            t,
        );
        let [Got::Answer(a)] = e.as_slice() else {
            panic!("{:?}", kind(&e))
        };
        let reference = p.track.config().lander.reference_above_footpads_m;
        assert!((a.nozzle_altitude_m - (4.0 + reference)).abs() < 1e-9);
        assert_eq!(a.state, PlumePrediction::ERODING);
        assert!(a.erosion_rate_kg_per_s > 0.0 && a.onset_altitude_m > a.nozzle_altitude_m);
        assert!((a.surface_force_n / (2000.0 * 3f64.to_radians().cos()) - 1.0).abs() < 0.01);
        assert!(a.ejecta_angle_median_deg > 0.0 && a.diameters_um.len() == 9);
        assert_eq!(a.eroded_mass_kg, 0.0, "the first answer");
        assert_eq!(g.rejected(), 6);
    }

    #[test]
    fn answers_come_at_most_at_the_rate_and_the_eroded_mass_adds_up() {
        let (mut p, mut g) = track();
        let mut answers = Vec::new();
        // Thrust at 20 Hz for 3 s, descending from 6 m at 1 m/s; then the engine cut.
        for k in 0..70 {
            let t = T0 + 0.05 * k as f64;
            let fz = if k < 60 { 2000.0 } else { 0.0 };
            let h = (6.0 - 0.05 * k as f64) as f32;
            for e in instant(&mut p, &mut g, &[altitude(t, h), thrust(t, fz)], t) {
                match e {
                    Got::Answer(a) => answers.push((t, *a)),
                    Got::Refused(r) => panic!("{}", r.message),
                }
            }
        }
        let times: Vec<f64> = answers.iter().map(|(t, _)| t - T0).collect();
        assert_eq!(times.len(), 4, "{times:?}");
        for (i, t) in times.iter().enumerate() {
            assert!((t - i as f64).abs() < 1e-6, "{times:?}");
        }
        let mut mass = 0.0;
        for w in answers.windows(2) {
            mass += w[0].1.erosion_rate_kg_per_s * (w[1].0 - w[0].0);
            assert!((w[1].1.eroded_mass_kg - mass).abs() < 1e-9 * mass);
        }
        let (_, off) = answers.last().unwrap();
        assert_eq!(off.state, PlumePrediction::ENGINE_OFF);
        assert_eq!(off.erosion_rate_kg_per_s, 0.0);
        assert!(off.eroded_mass_kg > 0.0 && off.onset_altitude_m.is_nan());
    }
}
