//! The ROS 2 side that needs no DDS: the messages and their definitions, the node's
//! configuration, its input rules and its decisions on an explicit clock. The DDS node
//! ([`crate::node`]) and the bag replay ([`crate::bag`]) both build on it, so they decide alike.
//!
//! | module | what |
//! |---|---|
//! | [`msgs`] | the messages, mirroring `msg/msg/*.msg` and the standard ROS 2 types used |
//! | [`config`] | `config/node.yaml`: topics, domain, discovery range, thresholds, input limits, frames, diagnostics |
//! | [`input`] | from the latest messages to a touchdown, or a reason to refuse (pure logic) |
//! | [`gate`] | the node's decisions on an explicit clock (shared with the bag replay) |
//! | [`diagnostics`] | the node's `/diagnostics` statuses and their levels, on an explicit clock |
//! | [`args`] | `--ros-args`: node name, namespace, remappings, parameters (rcl's grammar) |
//! | [`markers`] | the dust cloud as RViz / Foxglove markers (`visualization_msgs/MarkerArray`) |
//! | [`parameters`] | the declared ROS parameters: types, ranges, descriptions, which may change at run time |
//! | [`plume`] | the plume path: each thrust answered with the plume's steady state, on an explicit clock |
//! | [`blown`] | the DEM jobs of node and replay: the touchdown, on the bed the descent so far has blown, and its crater |
//! | [`tf`] | the frames stated on `/tf_static` (surface frame, touchdown frame) |
//! | [`definitions`] | the `.msg` texts of every type used (bag schemas, schema checks) |

pub mod args;
pub mod blown;
pub mod config;
pub mod definitions;
pub mod diagnostics;
pub mod gate;
pub mod input;
pub mod markers;
pub mod msgs;
pub mod parameters;
pub mod plume;
pub mod tf;

/// The node's default ROS name (`-r __node:=NAME` renames it).
pub const NODE_NAME: &str = "lunar_dust_predictor";
