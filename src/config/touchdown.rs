//! The touchdown a prediction answers (the lander's velocity at first contact and its
//! attitude) and the limits an input must respect. It lives with the configuration because a
//! configuration names a default touchdown and its limits, and every front end (command line,
//! node, replay) builds one before it calls the predictor.

use nalgebra::{Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::ConfigError;
use crate::dem::Vec3;

/// The touchdown: velocity and attitude, and the limits an input must respect.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TouchdownConfig {
    /// Touchdown speed, m/s.
    pub speed_mps: f64,
    /// Angle of the velocity from the downward vertical, degrees.
    pub angle_deg: f64,
    /// Azimuth of the velocity's horizontal part, from +x towards +y, degrees.
    pub azimuth_deg: f64,
    /// Attitude of the disc as a quaternion `[w, x, y, z]` (identity: disc horizontal).
    pub attitude_wxyz: [f64; 4],
    /// Largest speed accepted, m/s.
    pub max_speed_mps: f64,
    /// Largest velocity angle from vertical accepted, degrees.
    pub max_angle_deg: f64,
    /// Largest tilt of the disc from horizontal accepted, degrees.
    pub max_tilt_deg: f64,
}

impl Default for TouchdownConfig {
    fn default() -> Self {
        TouchdownConfig {
            speed_mps: 2.0,
            angle_deg: 0.0,
            azimuth_deg: 0.0,
            attitude_wxyz: [1.0, 0.0, 0.0, 0.0],
            max_speed_mps: 6.0,
            max_angle_deg: 60.0,
            max_tilt_deg: 30.0,
        }
    }
}

/// A touchdown: the lander's velocity at first contact and its attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touchdown {
    /// Velocity, world frame (z up), m/s.
    pub velocity_mps: Vec3,
    /// Attitude quaternion `[w, x, y, z]` (disc frame → world), as given (not yet normalised).
    pub attitude_wxyz: [f64; 4],
}

impl Touchdown {
    /// From speed, angle from the downward vertical and azimuth (degrees).
    pub fn from_speed_angle(
        speed_mps: f64,
        angle_deg: f64,
        azimuth_deg: f64,
        attitude_wxyz: [f64; 4],
    ) -> Self {
        let (a, z) = (angle_deg.to_radians(), azimuth_deg.to_radians());
        Touchdown {
            velocity_mps: Vec3::new(a.sin() * z.cos(), a.sin() * z.sin(), -a.cos()) * speed_mps,
            attitude_wxyz,
        }
    }

    /// The touchdown a configuration describes.
    pub fn from_config(t: &TouchdownConfig) -> Self {
        Self::from_speed_angle(t.speed_mps, t.angle_deg, t.azimuth_deg, t.attitude_wxyz)
    }

    /// Speed, m/s.
    pub fn speed_mps(&self) -> f64 {
        self.velocity_mps.norm()
    }

    /// Angle of the velocity from the downward vertical, degrees.
    pub fn angle_deg(&self) -> f64 {
        (-self.velocity_mps.z / self.speed_mps())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    /// The attitude as a unit quaternion (after [`Touchdown::validate`]).
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        let [w, x, y, z] = self.attitude_wxyz;
        UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z))
    }

    /// Tilt of the disc from horizontal, degrees.
    pub fn tilt_deg(&self) -> f64 {
        self.attitude()
            .transform_vector(&Vec3::z())
            .z
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    /// Refuses NaN or infinite components, a speed that is not positive or above the limit, a
    /// velocity that does not point down, an angle or tilt beyond the limits, and a zero
    /// quaternion; the error names the input.
    pub fn validate(&self, limits: &TouchdownConfig) -> Result<(), ConfigError> {
        let bad = |key: &str, value: String, req: &str| ConfigError::Invalid {
            key: key.into(),
            value,
            requirement: req.into(),
        };
        let v = self.velocity_mps;
        if !v.iter().all(|c| c.is_finite()) {
            return Err(bad(
                "touchdown.velocity_mps",
                format!("{v:?}"),
                "must be finite (no NaN)",
            ));
        }
        let speed = v.norm();
        if speed <= 0.0 {
            return Err(bad(
                "touchdown.speed_mps",
                format!("{speed}"),
                "must be > 0",
            ));
        }
        if speed > limits.max_speed_mps {
            return Err(bad(
                "touchdown.speed_mps",
                format!("{speed}"),
                &format!(
                    "must not exceed touchdown.max_speed_mps = {}",
                    limits.max_speed_mps
                ),
            ));
        }
        if v.z >= 0.0 {
            return Err(bad(
                "touchdown.velocity_mps",
                format!("{v:?}"),
                "must point downwards (negative z): the lander is descending",
            ));
        }
        if self.angle_deg() > limits.max_angle_deg + 1e-9 {
            return Err(bad(
                "touchdown.angle_deg",
                format!("{:.3}", self.angle_deg()),
                &format!(
                    "must not exceed touchdown.max_angle_deg = {}",
                    limits.max_angle_deg
                ),
            ));
        }
        let q = self.attitude_wxyz;
        if !q.iter().all(|c| c.is_finite()) {
            return Err(bad(
                "touchdown.attitude_wxyz",
                format!("{q:?}"),
                "must be finite",
            ));
        }
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if norm < 1e-9 {
            return Err(bad(
                "touchdown.attitude_wxyz",
                format!("{q:?}"),
                "is a zero quaternion: no attitude (identity is [1, 0, 0, 0])",
            ));
        }
        if self.tilt_deg() > limits.max_tilt_deg + 1e-9 {
            return Err(bad(
                "touchdown.attitude_wxyz",
                format!("tilt {:.3} deg", self.tilt_deg()),
                &format!(
                    "tilt must not exceed touchdown.max_tilt_deg = {}",
                    limits.max_tilt_deg
                ),
            ));
        }
        Ok(())
    }
}
