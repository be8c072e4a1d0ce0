//! The ROS 2 front end: a node over the same [`crate::predict::Predictor`] the CLI uses.
//!
//! | module | what |
//! |---|---|
//! | [`msgs`] | the messages, mirroring `msg/msg/*.msg` and the standard ROS 2 types used |
//! | [`config`] | `config/node.yaml`: topics, domain, discovery range, thresholds, input limits |
//! | [`input`] | from the latest messages to a touchdown, or a reason to refuse (pure logic) |
//! | [`gate`] | the node's decisions on an explicit clock (shared with the bag replay) |
//! | [`definitions`] | the `.msg` texts of every type used (bag schemas, schema checks) |
//! | [`node`] | DDS participant, subscriptions, publications, the prediction worker |

pub mod config;
pub mod definitions;
pub mod gate;
pub mod input;
pub mod msgs;
pub mod node;
