//! Sleeping: grains at rest far from any disturbance are not integrated, and nothing is
//! evaluated between two sleeping grains (rigid-body engines call this sleeping, or islands).
//!
//! A free body falls asleep when it has moved slower than [`SleepParams::sleep_speed_mps`]
//! (translation, and rotation at its bounding radius) for [`SleepParams::sleep_after_s`]; its
//! velocities are then zeroed and it stays put. It wakes when an awake body touches it faster
//! than [`SleepParams::wake_speed_mps`] (or pushes into it deeper than
//! [`SleepParams::wake_overlap_fraction`] of the smaller radius). The contact histories between
//! sleepers are kept aside and handed back when they wake. Sleeping is off by default; the
//! landing scenario turns it on, and a test shows its predictions agree with a run without it.
//!
//! Here are the thresholds ([`SleepParams`]) and the world's sleeping and waking: the awake
//! lists and per-sphere flags the passes read, putting bodies to sleep and waking them (by
//! hand, at rest, or struck). The force pass finds the struck sleepers and the body pass
//! counts each body's rest time; both only report, and these methods act.

use serde::{Deserialize, Serialize};

use super::error::{DemError, DemResult, require_positive};

/// When bodies sleep and wake.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SleepParams {
    /// Let bodies sleep at all.
    pub enabled: bool,
    /// Speed below which a body counts as at rest, m/s.
    pub sleep_speed_mps: f64,
    /// How long a body must stay at rest before it sleeps, s.
    pub sleep_after_s: f64,
    /// Contact speed of an awake body that wakes a sleeping one, m/s.
    pub wake_speed_mps: f64,
    /// Overlap (fraction of the smaller radius) past which an awake body wakes a sleeping one.
    pub wake_overlap_fraction: f64,
}

impl Default for SleepParams {
    fn default() -> Self {
        SleepParams {
            enabled: false,
            sleep_speed_mps: 2e-3,
            sleep_after_s: 0.02,
            wake_speed_mps: 2e-2,
            wake_overlap_fraction: 0.01,
        }
    }
}

impl SleepParams {
    /// Checks the thresholds.
    pub fn validate(&self) -> DemResult<()> {
        require_positive("sleep.sleep_speed_mps", self.sleep_speed_mps)?;
        require_positive("sleep.sleep_after_s", self.sleep_after_s)?;
        require_positive("sleep.wake_speed_mps", self.wake_speed_mps)?;
        require_positive("sleep.wake_overlap_fraction", self.wake_overlap_fraction)?;
        if self.wake_speed_mps < self.sleep_speed_mps {
            return Err(DemError::InvalidParameter {
                name: "sleep.wake_speed_mps".into(),
                value: self.wake_speed_mps,
                requirement: format!(
                    "must be at least sleep.sleep_speed_mps ({}), or bodies would wake each other forever",
                    self.sleep_speed_mps
                ),
            });
        }
        Ok(())
    }
}
