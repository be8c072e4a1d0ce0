//! From the lander's latest messages to a touchdown the predictor can run, or a reason to
//! refuse: pure logic, no DDS, so that every rule is unit-tested.

use nalgebra::{Quaternion as NQuaternion, UnitQuaternion};

use super::config::{InputLimits, Thresholds, TouchdownModel};
use super::msgs::{
    Quaternion, QuaternionStamped, Range, Time, TwistStamped, Vector3, WrenchStamped,
};
use crate::config::{Touchdown, TouchdownConfig};
use crate::dem::Vec3;

/// The newest accepted message of each input.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    /// Velocity.
    pub velocity: Option<TwistStamped>,
    /// Attitude.
    pub attitude: Option<QuaternionStamped>,
    /// Height above the surface.
    pub altitude: Option<Range>,
    /// The engine's thrust (body frame), when the node has a plume path.
    pub thrust: Option<WrenchStamped>,
}

/// A touchdown ready to predict, with what the message reports as used.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// For the predictor.
    pub touchdown: Touchdown,
    /// Stamp of the newest input used.
    pub stamp: Time,
    /// Touchdown velocity as used, m/s.
    pub velocity: Vector3,
    /// Attitude as used (normalised).
    pub attitude: Quaternion,
}

/// Why an input was refused.
#[derive(Clone, Debug, PartialEq)]
pub struct Rejection {
    /// The kind of refusal, a snake_case token (see [`kinds`]).
    pub kind: &'static str,
    /// What is wrong, naming the input.
    pub message: String,
    /// The velocity in the message (as received) for the report.
    pub velocity: Vector3,
    /// The attitude in the message (as received).
    pub attitude: Quaternion,
    /// The stamp of the offending message.
    pub stamp: Time,
}

impl Rejection {
    /// A refusal of a message that carries no velocity or attitude (a thrust).
    pub fn of(kind: &'static str, message: String, stamp: Time) -> Self {
        Rejection {
            kind,
            message,
            velocity: Vector3::default(),
            attitude: Quaternion::default(),
            stamp,
        }
    }
}

/// The kinds of refusal: the `kind` of a refusal's `PredictorStatus`, the key of its count in
/// the diagnostics, and what refusals are rate-limited by.
pub mod kinds {
    /// `header.frame_id` is not the surface frame (nor one of `input.accepted_frames`).
    pub const UNKNOWN_FRAME: &str = "unknown_frame";
    /// A NaN or infinite component.
    pub const NOT_FINITE: &str = "not_finite";
    /// A quaternion whose norm is not 1 within the tolerance (a zero one among them).
    pub const QUATERNION_NOT_UNIT: &str = "quaternion_not_unit";
    /// A negative or non-finite range.
    pub const RANGE_INVALID: &str = "range_invalid";
    /// `use_sim_time` is set and no `/clock` has arrived yet: there is no "now" to judge by.
    pub const CLOCK_MISSING: &str = "clock_missing";
    /// A stamp further in the future than `input.max_future_s`.
    pub const STAMP_IN_FUTURE: &str = "stamp_in_future";
    /// A stamp older than `input.max_age_s`.
    pub const STAMP_TOO_OLD: &str = "stamp_too_old";
    /// A velocity before any attitude.
    pub const ATTITUDE_MISSING: &str = "attitude_missing";
    /// The newest attitude is older than `input.max_age_s`.
    pub const ATTITUDE_STALE: &str = "attitude_stale";
    /// The free-fall model without an altitude.
    pub const ALTITUDE_MISSING: &str = "altitude_missing";
    /// The newest altitude is older than `input.max_age_s`.
    pub const ALTITUDE_STALE: &str = "altitude_stale";
    /// A zero touchdown speed.
    pub const SPEED_NOT_POSITIVE: &str = "speed_not_positive";
    /// A touchdown speed above the predictor's `touchdown.max_speed_mps`.
    pub const SPEED_ABOVE_LIMIT: &str = "speed_above_limit";
    /// A velocity that does not point down.
    pub const VELOCITY_UPWARD: &str = "velocity_upward";
    /// A velocity further from vertical than `touchdown.max_angle_deg`.
    pub const ANGLE_ABOVE_LIMIT: &str = "angle_above_limit";
    /// A disc tilted more than `touchdown.max_tilt_deg`.
    pub const TILT_ABOVE_LIMIT: &str = "tilt_above_limit";
    /// Any other touchdown the predictor refuses.
    pub const TOUCHDOWN_REFUSED: &str = "touchdown_refused";
    /// A thrust whose `force.z` (along the body's up axis) is negative: an engine pulls no one
    /// down.
    pub const THRUST_NEGATIVE: &str = "thrust_negative";
    /// A thrust above the plume configuration's `lander.max_thrust_n`.
    pub const THRUST_ABOVE_LIMIT: &str = "thrust_above_limit";
    /// A plume the gas model refuses: the nozzle at or below the surface, an engine pointing up.
    pub const PLUME_REFUSED: &str = "plume_refused";
}

/// The kind of a touchdown the predictor's limits refuse.
fn touchdown_kind(e: &crate::config::ConfigError) -> &'static str {
    let crate::config::ConfigError::Invalid {
        key, requirement, ..
    } = e
    else {
        return kinds::TOUCHDOWN_REFUSED;
    };
    match key.as_str() {
        "touchdown.speed_mps" if requirement.contains("> 0") => kinds::SPEED_NOT_POSITIVE,
        "touchdown.speed_mps" => kinds::SPEED_ABOVE_LIMIT,
        "touchdown.velocity_mps" if requirement.contains("downwards") => kinds::VELOCITY_UPWARD,
        "touchdown.velocity_mps" => kinds::NOT_FINITE,
        "touchdown.angle_deg" => kinds::ANGLE_ABOVE_LIMIT,
        "touchdown.attitude_wxyz" if requirement.contains("tilt") => kinds::TILT_ABOVE_LIMIT,
        "touchdown.attitude_wxyz" => kinds::QUATERNION_NOT_UNIT,
        _ => kinds::TOUCHDOWN_REFUSED,
    }
}

/// A refusal of one message on arrival: its kind and what is wrong.
pub type Refusal = (&'static str, String);

/// The rules.
#[derive(Clone, Debug)]
pub struct InputRules {
    /// The surface frame's name (the node's `frame_id`); inputs must be in it or in one of
    /// `limits.accepted_frames`.
    pub frame_id: String,
    /// Stamps, quaternion norm, other accepted frames.
    pub limits: InputLimits,
    /// Speed, angle and tilt limits (the predictor's).
    pub touchdown: TouchdownConfig,
    /// Touchdown model.
    pub model: TouchdownModel,
    /// Gravity for the free-fall model, m/s².
    pub gravity_mps2: f64,
}

pub(crate) fn stamp_check(
    limits: &InputLimits,
    what: &str,
    stamp: Time,
    now_s: f64,
) -> Result<(), Refusal> {
    let t = stamp.as_secs_f64();
    if t > now_s + limits.max_future_s {
        return Err((
            kinds::STAMP_IN_FUTURE,
            format!(
                "{what}: stamp {t:.3} s is {:.3} s in the future (limit {} s)",
                t - now_s,
                limits.max_future_s
            ),
        ));
    }
    if t < now_s - limits.max_age_s {
        return Err((
            kinds::STAMP_TOO_OLD,
            format!(
                "{what}: stamp {t:.3} s is {:.3} s old (limit {} s)",
                now_s - t,
                limits.max_age_s
            ),
        ));
    }
    Ok(())
}

impl InputRules {
    /// The frames inputs may be in: the surface frame, then `limits.accepted_frames`.
    pub fn accepted_frames(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.frame_id.as_str())
            .chain(self.limits.accepted_frames.iter().map(String::as_str))
    }

    /// Refuses a message whose `header.frame_id` is not a frame the node knows.
    fn frame_check(&self, what: &str, frame: &str) -> Result<(), Refusal> {
        if self.accepted_frames().any(|f| f == frame) {
            return Ok(());
        }
        Err((
            kinds::UNKNOWN_FRAME,
            format!(
                "{what}: header.frame_id {frame:?} is not a frame the node knows (accepted: {})",
                self.accepted_frames().collect::<Vec<_>>().join(", ")
            ),
        ))
    }

    /// Checks one velocity message on arrival.
    pub fn check_velocity(&self, m: &TwistStamped, now_s: f64) -> Result<(), Refusal> {
        self.frame_check("velocity", &m.header.frame_id)?;
        let v = m.twist.linear;
        if ![v.x, v.y, v.z].iter().all(|c| c.is_finite()) {
            return Err((
                kinds::NOT_FINITE,
                format!(
                    "velocity: twist.linear ({}, {}, {}) is not finite",
                    v.x, v.y, v.z
                ),
            ));
        }
        stamp_check(&self.limits, "velocity", m.header.stamp, now_s)
    }

    /// Checks one attitude message on arrival.
    pub fn check_attitude(&self, m: &QuaternionStamped, now_s: f64) -> Result<(), Refusal> {
        self.frame_check("attitude", &m.header.frame_id)?;
        let q = m.quaternion;
        if ![q.x, q.y, q.z, q.w].iter().all(|c| c.is_finite()) {
            return Err((
                kinds::NOT_FINITE,
                format!(
                    "attitude: quaternion ({}, {}, {}, {}) is not finite",
                    q.x, q.y, q.z, q.w
                ),
            ));
        }
        let n = norm(q);
        if (n - 1.0).abs() > self.limits.quaternion_norm_tolerance {
            return Err((
                kinds::QUATERNION_NOT_UNIT,
                format!(
                    "attitude: quaternion norm {n:.6} is not 1 within {} (a zero quaternion is no attitude)",
                    self.limits.quaternion_norm_tolerance
                ),
            ));
        }
        stamp_check(&self.limits, "attitude", m.header.stamp, now_s)
    }

    /// Checks one altitude message on arrival.
    pub fn check_altitude(&self, m: &Range, now_s: f64) -> Result<(), Refusal> {
        self.frame_check("altitude", &m.header.frame_id)?;
        if !m.range.is_finite() || m.range < 0.0 {
            return Err((
                kinds::RANGE_INVALID,
                format!("altitude: range {} must be finite and >= 0", m.range),
            ));
        }
        stamp_check(&self.limits, "altitude", m.header.stamp, now_s)
    }

    /// The touchdown the inputs imply, or why not.
    pub fn candidate(&self, inputs: &Inputs, now_s: f64) -> Result<Candidate, Rejection> {
        let vel = inputs.velocity.as_ref();
        let v_msg = vel.map(|m| m.twist.linear).unwrap_or_default();
        let q_msg = inputs
            .attitude
            .as_ref()
            .map(|m| m.quaternion)
            .unwrap_or_default();
        let reject = |kind: &'static str, message: String, stamp: Time| Rejection {
            kind,
            message,
            velocity: v_msg,
            attitude: q_msg,
            stamp,
        };
        let Some(vel) = vel else {
            return Err(reject(
                kinds::TOUCHDOWN_REFUSED,
                "no velocity received yet".into(),
                Time::default(),
            ));
        };
        let stamp_v = vel.header.stamp;
        let Some(att) = inputs.attitude.as_ref() else {
            return Err(reject(
                kinds::ATTITUDE_MISSING,
                "attitude missing: no /lander/attitude message received".into(),
                stamp_v,
            ));
        };
        if let Err((_, e)) = stamp_check(&self.limits, "attitude", att.header.stamp, now_s) {
            return Err(reject(
                kinds::ATTITUDE_STALE,
                format!("attitude missing (stale): {e}"),
                stamp_v,
            ));
        }
        let mut newest = if att.header.stamp.as_secs_f64() > stamp_v.as_secs_f64() {
            att.header.stamp
        } else {
            stamp_v
        };
        let mut v = Vec3::new(v_msg.x, v_msg.y, v_msg.z);
        if self.model == TouchdownModel::FreeFall {
            let Some(alt) = inputs.altitude.as_ref() else {
                return Err(reject(
                    kinds::ALTITUDE_MISSING,
                    "touchdown_model free_fall needs /lander/altitude: none received".into(),
                    stamp_v,
                ));
            };
            if let Err((_, e)) = stamp_check(&self.limits, "altitude", alt.header.stamp, now_s) {
                return Err(reject(
                    kinds::ALTITUDE_STALE,
                    format!("altitude stale: {e}"),
                    stamp_v,
                ));
            }
            if alt.header.stamp.as_secs_f64() > newest.as_secs_f64() {
                newest = alt.header.stamp;
            }
            // Under constant gravity from height h: vz² grows by 2·g·h.
            let h = alt.range as f64;
            v.z = -(v.z * v.z + 2.0 * self.gravity_mps2 * h).sqrt();
        }
        let qn = normalised(att.quaternion);
        let touchdown = Touchdown {
            velocity_mps: v,
            attitude_wxyz: [qn.w, qn.x, qn.y, qn.z],
        };
        if let Err(e) = touchdown.validate(&self.touchdown) {
            return Err(reject(
                touchdown_kind(&e),
                format!("touchdown refused: {e}"),
                newest,
            ));
        }
        Ok(Candidate {
            touchdown,
            stamp: newest,
            velocity: Vector3 {
                x: v.x,
                y: v.y,
                z: v.z,
            },
            attitude: qn,
        })
    }
}

fn norm(q: Quaternion) -> f64 {
    (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt()
}

/// `q / |q|`: the attitude as used (the input rules have checked `|q|` is near 1).
fn normalised(q: Quaternion) -> Quaternion {
    let n = norm(q);
    Quaternion {
        x: q.x / n,
        y: q.y / n,
        z: q.z / n,
        w: q.w / n,
    }
}

/// The touchdown of a what-if request (the `~/predict` service): the velocity as given, the
/// attitude normalised (within `quaternion_norm_tolerance` of unit), checked against the
/// predictor's limits as a topic input is. The error says what is wrong with which value.
pub fn what_if(
    velocity: Vector3,
    attitude: Quaternion,
    limits: &InputLimits,
    touchdown: &TouchdownConfig,
    stamp: Time,
) -> Result<Candidate, String> {
    let q = attitude;
    let parts = [velocity.x, velocity.y, velocity.z, q.x, q.y, q.z, q.w];
    if parts.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "touchdown_velocity ({}, {}, {}) or attitude ({}, {}, {}, {}) is not finite",
            velocity.x, velocity.y, velocity.z, q.x, q.y, q.z, q.w
        ));
    }
    let n = norm(q);
    if (n - 1.0).abs() > limits.quaternion_norm_tolerance {
        return Err(format!(
            "attitude (x {}, y {}, z {}, w {}) has norm {n:.6}, not 1 within {}",
            q.x, q.y, q.z, q.w, limits.quaternion_norm_tolerance
        ));
    }
    let qn = normalised(q);
    let td = Touchdown {
        velocity_mps: Vec3::new(velocity.x, velocity.y, velocity.z),
        attitude_wxyz: [qn.w, qn.x, qn.y, qn.z],
    };
    td.validate(touchdown)
        .map_err(|e| format!("touchdown refused: {e}"))?;
    Ok(Candidate {
        touchdown: td,
        stamp,
        velocity,
        attitude: qn,
    })
}

/// True if `new` differs from `old` by more than a threshold (speed, direction, attitude).
pub fn differs(old: &Touchdown, new: &Touchdown, th: &Thresholds) -> bool {
    let (a, b) = (old.velocity_mps, new.velocity_mps);
    if (a.norm() - b.norm()).abs() > th.speed_mps {
        return true;
    }
    let cos = (a.dot(&b) / (a.norm() * b.norm())).clamp(-1.0, 1.0);
    if cos.acos().to_degrees() > th.angle_deg {
        return true;
    }
    let qa = unit(old.attitude_wxyz);
    let qb = unit(new.attitude_wxyz);
    qa.angle_to(&qb).to_degrees() > th.attitude_deg
}

fn unit(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(NQuaternion::new(q[0], q[1], q[2], q[3]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{Header, Twist};

    fn rules(model: TouchdownModel) -> InputRules {
        InputRules {
            frame_id: "surface".into(),
            limits: InputLimits::default(),
            touchdown: TouchdownConfig::default(),
            model,
            gravity_mps2: 1.62,
        }
    }

    fn at(t: f64) -> Header {
        Header {
            stamp: Time::from_secs_f64(t),
            frame_id: "surface".into(),
        }
    }

    fn vel(t: f64, x: f64, y: f64, z: f64) -> TwistStamped {
        TwistStamped {
            header: at(t),
            twist: Twist {
                linear: Vector3 { x, y, z },
                angular: Vector3::default(),
            },
        }
    }

    fn att(t: f64, w: f64, x: f64, y: f64, z: f64) -> QuaternionStamped {
        QuaternionStamped {
            header: at(t),
            quaternion: Quaternion { x, y, z, w },
        }
    }

    const NOW: f64 = 1.8e9;

    #[test]
    fn a_valid_descent_gives_its_touchdown() {
        let r = rules(TouchdownModel::Constant);
        let inputs = Inputs {
            velocity: Some(vel(NOW, 0.0, 0.0, -2.0)),
            attitude: Some(att(NOW - 0.1, 1.0, 0.0, 0.0, 0.0)),
            ..Inputs::default()
        };
        let c = r.candidate(&inputs, NOW).unwrap();
        assert_eq!(c.touchdown.velocity_mps, Vec3::new(0.0, 0.0, -2.0));
        assert!((c.stamp.as_secs_f64() - NOW).abs() < 1e-6);
    }

    #[test]
    fn free_fall_adds_two_g_h_to_the_vertical_speed_squared() {
        let r = rules(TouchdownModel::FreeFall);
        let inputs = Inputs {
            velocity: Some(vel(NOW, 0.5, 0.0, -1.0)),
            attitude: Some(att(NOW, 1.0, 0.0, 0.0, 0.0)),
            altitude: Some(Range {
                header: at(NOW),
                range: 0.5,
                ..Range::default()
            }),
            thrust: None,
        };
        let c = r.candidate(&inputs, NOW).unwrap();
        let vz = -(1.0f64 + 2.0 * 1.62 * 0.5).sqrt();
        assert!((c.touchdown.velocity_mps.z - vz).abs() < 1e-7);
        assert_eq!(c.touchdown.velocity_mps.x, 0.5);
        // Without an altitude, free fall refuses.
        let no_alt = Inputs {
            altitude: None,
            ..inputs
        };
        assert!(
            r.candidate(&no_alt, NOW)
                .unwrap_err()
                .message
                .contains("altitude")
        );
    }

    #[test]
    fn every_kind_of_bad_input_is_refused_with_its_kind_and_a_reason() {
        let r = rules(TouchdownModel::Constant);
        let is = |got: Result<(), Refusal>, kind: &str, needle: &str| {
            let (k, m) = got.unwrap_err();
            assert_eq!(k, kind, "{m}");
            assert!(m.contains(needle), "{m}");
        };
        is(
            r.check_velocity(&vel(NOW, f64::NAN, 0.0, -2.0), NOW),
            kinds::NOT_FINITE,
            "not finite",
        );
        is(
            r.check_velocity(&vel(NOW, f64::INFINITY, 0.0, -2.0), NOW),
            kinds::NOT_FINITE,
            "velocity",
        );
        is(
            r.check_velocity(&vel(NOW + 10.0, 0.0, 0.0, -2.0), NOW),
            kinds::STAMP_IN_FUTURE,
            "future",
        );
        is(
            r.check_velocity(&vel(NOW - 100.0, 0.0, 0.0, -2.0), NOW),
            kinds::STAMP_TOO_OLD,
            "old",
        );
        is(
            r.check_attitude(&att(NOW, 0.0, 0.0, 0.0, 0.0), NOW),
            kinds::QUATERNION_NOT_UNIT,
            "norm",
        );
        assert!(
            r.check_attitude(&att(NOW, 1.1, 0.0, 0.0, 0.0), NOW)
                .is_err()
        );
        assert!(r.check_attitude(&att(NOW, 1.0, 0.0, 0.0, 0.0), NOW).is_ok());
        let bad_range = Range {
            header: at(NOW),
            range: -1.0,
            ..Range::default()
        };
        is(
            r.check_altitude(&bad_range, NOW),
            kinds::RANGE_INVALID,
            "range",
        );
        let with = |v: TwistStamped, a: Option<QuaternionStamped>| Inputs {
            velocity: Some(v),
            attitude: a,
            ..Inputs::default()
        };
        let ok_att = Some(att(NOW, 1.0, 0.0, 0.0, 0.0));
        let refusal = |i: &Inputs| {
            let e = r.candidate(i, NOW).unwrap_err();
            (e.kind, e.message)
        };
        let (s30, c30) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        for (inputs, kind, needle) in [
            (
                with(vel(NOW, 0.0, 0.0, 2.0), ok_att.clone()),
                kinds::VELOCITY_UPWARD,
                "downwards",
            ),
            (
                with(vel(NOW, 0.0, 0.0, -500.0), ok_att.clone()),
                kinds::SPEED_ABOVE_LIMIT,
                "max_speed",
            ),
            (
                with(vel(NOW, 0.0, 0.0, 0.0), ok_att.clone()),
                kinds::SPEED_NOT_POSITIVE,
                "> 0",
            ),
            (
                with(vel(NOW, 2.0, 0.0, -0.35), ok_att.clone()),
                kinds::ANGLE_ABOVE_LIMIT,
                "angle",
            ),
            (
                with(vel(NOW, 0.0, 0.0, -2.0), None),
                kinds::ATTITUDE_MISSING,
                "attitude missing",
            ),
            (
                with(
                    vel(NOW, 0.0, 0.0, -2.0),
                    Some(att(NOW - 100.0, 1.0, 0.0, 0.0, 0.0)),
                ),
                kinds::ATTITUDE_STALE,
                "stale",
            ),
            // 60° tilt about x, beyond the default 30°.
            (
                with(vel(NOW, 0.0, 0.0, -2.0), Some(att(NOW, c30, s30, 0.0, 0.0))),
                kinds::TILT_ABOVE_LIMIT,
                "tilt",
            ),
        ] {
            let (k, m) = refusal(&inputs);
            assert_eq!(k, kind, "{m}");
            assert!(m.contains(needle), "{m}");
        }
    }

    #[test]
    fn inputs_in_an_unknown_frame_are_refused_naming_it() {
        let mut r = rules(TouchdownModel::Constant);
        let in_frame = |frame: &str| TwistStamped {
            header: Header {
                stamp: Time::from_secs_f64(NOW),
                frame_id: frame.into(),
            },
            ..vel(NOW, 0.0, 0.0, -2.0)
        };
        assert!(r.check_velocity(&in_frame("surface"), NOW).is_ok());
        for frame in ["map", "", "Surface"] {
            let (k, m) = r.check_velocity(&in_frame(frame), NOW).unwrap_err();
            assert_eq!(k, kinds::UNKNOWN_FRAME);
            assert!(
                m.contains(&format!("{frame:?}")) && m.contains("accepted: surface"),
                "{m}"
            );
        }
        // An extra name of the surface frame is accepted once configured, for every input.
        r.limits.accepted_frames = vec!["sim_ground".into()];
        assert!(r.check_velocity(&in_frame("sim_ground"), NOW).is_ok());
        let a = QuaternionStamped {
            header: Header {
                stamp: Time::from_secs_f64(NOW),
                frame_id: "lander_base".into(),
            },
            quaternion: Quaternion::default(),
        };
        let (k, m) = r.check_attitude(&a, NOW).unwrap_err();
        assert_eq!(k, kinds::UNKNOWN_FRAME);
        assert!(m.contains("accepted: surface, sim_ground"), "{m}");
    }

    #[test]
    fn small_changes_do_not_trigger_a_new_prediction() {
        let th = Thresholds::default();
        let td = |v: [f64; 3], q: [f64; 4]| Touchdown {
            velocity_mps: Vec3::new(v[0], v[1], v[2]),
            attitude_wxyz: q,
        };
        let base = td([0.0, 0.0, -2.0], [1.0, 0.0, 0.0, 0.0]);
        assert!(!differs(
            &base,
            &td([0.0, 0.0, -2.05], [1.0, 0.0, 0.0, 0.0]),
            &th
        ));
        assert!(differs(
            &base,
            &td([0.0, 0.0, -2.2], [1.0, 0.0, 0.0, 0.0]),
            &th
        ));
        // 5° of direction change at the same speed.
        let a = 5f64.to_radians();
        assert!(differs(
            &base,
            &td([2.0 * a.sin(), 0.0, -2.0 * a.cos()], [1.0, 0.0, 0.0, 0.0]),
            &th
        ));
        // 1° and 4° of attitude change.
        let q = |deg: f64| {
            let h = 0.5 * deg.to_radians();
            [h.cos(), h.sin(), 0.0, 0.0]
        };
        assert!(!differs(&base, &td([0.0, 0.0, -2.0], q(1.0)), &th));
        assert!(differs(&base, &td([0.0, 0.0, -2.0], q(4.0)), &th));
    }
}
