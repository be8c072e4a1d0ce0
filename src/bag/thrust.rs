//! A recorded descent as the plume sees it: the engine's thrust (`/lander/thrust`,
//! `geometry_msgs/msg/WrenchStamped`, body frame), the altitude (`sensor_msgs/msg/Range`) and
//! the attitude, turned into the samples `plume::descent` integrates the erosion over.

use nalgebra::{Quaternion as NQuaternion, UnitQuaternion};

use super::read::Bag;
use super::replay::check_topic;
use super::{BagError, cdr, decode_range, s_from_ns};
use crate::plume::config::PlumeConfig;
use crate::plume::descent::{DescentInstant, DescentSample, held_samples};
use crate::plume::steady::PlumeInput;
use crate::ros::definitions as defs;
use crate::ros::msgs::{QuaternionStamped, WrenchStamped};

/// The topics read, as recorded (absolute names).
#[derive(Debug, Clone)]
pub struct ThrustTopics {
    /// `geometry_msgs/msg/WrenchStamped`.
    pub thrust: String,
    /// `sensor_msgs/msg/Range`: the height of the footpads above the surface.
    pub altitude: String,
    /// `geometry_msgs/msg/QuaternionStamped` (optional: level if absent).
    pub attitude: String,
}

impl Default for ThrustTopics {
    fn default() -> Self {
        let root = crate::ros::config::root_name;
        let t = crate::ros::config::Topics::default();
        Self {
            thrust: root(crate::ros::config::THRUST_TOPIC),
            altitude: root(&t.altitude),
            attitude: root(&t.attitude),
        }
    }
}

/// The descent of `bag`: one sample per instant (log time) with a thrust message, once an
/// altitude has been seen, held until the next such instant (the last for no time); within an
/// instant the altitude and attitude apply before the thrust, whatever their order in the
/// file. The nozzle exit is at the measured altitude plus the lander's
/// `reference_above_footpads_m`; the thrust is the body frame's `force.z` (zero: the engine is
/// off). A bad message is refused with its topic and log time.
pub fn descent_samples(
    bag: &Bag,
    cfg: &PlumeConfig,
    topics: &ThrustTopics,
) -> Result<Vec<DescentSample>, BagError> {
    let path = bag.path.display();
    let find = |name: &str, ty: &str| -> Result<usize, BagError> {
        let Some((i, t)) = bag.topic(name) else {
            return Err(BagError::Other(format!(
                "{path}: no {name} ({ty}); the bag has {}",
                bag.topics_listed()
            )));
        };
        check_topic(t, ty).map_err(|why| BagError::Other(format!("{path}: {name}: {why}")))?;
        Ok(i)
    };
    let thrust = find(&topics.thrust, defs::WRENCH_STAMPED)?;
    let altitude = find(&topics.altitude, defs::RANGE)?;
    let attitude = match bag.topic(&topics.attitude) {
        Some(_) => Some(find(&topics.attitude, defs::QUATERNION_STAMPED)?),
        None => None,
    };
    let bad = |topic: &str, t_ns: u64, why: String| {
        BagError::Other(format!(
            "{path}: {topic} at log time {:.6} s: {why}",
            s_from_ns(t_ns)
        ))
    };
    let (mut height, mut q) = (None, UnitQuaternion::identity());
    // One instant per log time with a thrust, on the node's clock (s since the epoch).
    let mut raw: Vec<DescentInstant> = Vec::new();
    for instant in bag.messages.chunk_by(|a, b| a.log_time_ns == b.log_time_ns) {
        let mut thrust_n = None;
        for m in instant {
            if m.topic == altitude {
                let r =
                    decode_range(&m.data).map_err(|e| bad(&topics.altitude, m.log_time_ns, e))?;
                let h = f64::from(r.range);
                if !(h.is_finite() && h >= 0.0) {
                    return Err(bad(
                        &topics.altitude,
                        m.log_time_ns,
                        format!("range {h} m: must be finite and >= 0"),
                    ));
                }
                height = Some(h);
            } else if Some(m.topic) == attitude {
                let a = cdr::decode::<QuaternionStamped>(&m.data)
                    .map_err(|e| bad(&topics.attitude, m.log_time_ns, e))?;
                let w = a.quaternion;
                let n = NQuaternion::new(w.w, w.x, w.y, w.z);
                if !(n.norm().is_finite() && n.norm() > 1e-9) {
                    return Err(bad(
                        &topics.attitude,
                        m.log_time_ns,
                        "a zero or non-finite quaternion".into(),
                    ));
                }
                q = UnitQuaternion::from_quaternion(n);
            } else if m.topic == thrust {
                let f = cdr::decode::<WrenchStamped>(&m.data)
                    .map_err(|e| bad(&topics.thrust, m.log_time_ns, e))?;
                thrust_n = Some((m.log_time_ns, f.wrench.force.z));
            }
        }
        let (Some((t_ns, thrust_n)), Some(h)) = (thrust_n, height) else {
            continue;
        };
        let altitude_m = h + cfg.lander.reference_above_footpads_m;
        // An engine that is off is a valid state; any other thrust is judged as the plume
        // judges its inputs (finite, positive, under the maximum; the engine pointing down).
        if thrust_n != 0.0 {
            PlumeInput {
                altitude_m,
                thrust_n,
                attitude: q,
            }
            .validate(cfg)
            .map_err(|e| bad(&topics.thrust, t_ns, e.to_string()))?;
        }
        raw.push(DescentInstant {
            time_s: s_from_ns(t_ns),
            altitude_m,
            thrust_n,
            attitude: q,
        });
    }
    if raw.is_empty() {
        return Err(BagError::Other(format!(
            "{path}: no {} message at or after an {} message",
            topics.thrust, topics.altitude
        )));
    }
    Ok(held_samples(&raw))
}
