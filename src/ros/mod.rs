//! The ROS 2 front end: a node over the same [`crate::predict::Predictor`] the CLI uses.
//!
//! | module | what |
//! |---|---|
//! | [`msgs`] | the messages, mirroring `msg/msg/*.msg` and the standard ROS 2 types used |
//! | [`config`] | `config/node.yaml`: topics, domain, discovery range, thresholds, input limits |
//! | [`input`] | from the latest messages to a touchdown, or a reason to refuse (pure logic) |
//! | [`node`] | DDS participant, subscriptions, publications, the prediction worker |

pub mod config;
pub mod input;
pub mod msgs;
pub mod node;
