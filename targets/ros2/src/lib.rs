//! # vinepilot-ros2
//!
//! vinepilot on a live ROS 2 robot, in pure Rust (ros2-client over RustDDS; no ROS
//! installation): [`node`] is the navigator as a ROS 2 node (`vinepilot node`), its decisions
//! in [`brain`] without DDS; [`robot`] is the simulator as a ROS 2 robot
//! (`vinepilot sim-robot`). `docs/ros2.md` has the graph, the parameters and the tests.
//!
//! Modules, lowest first: [`msgs`], [`params`], [`dds`], [`status`], [`frames`], [`brain`], `calls` and [`node`],
//! `ends` and [`robot`].
#![deny(unsafe_code)]

pub mod brain;
pub mod calls;
pub mod dds;
mod ends;
pub mod frames;
pub mod msgs;
pub mod node;
pub mod params;
pub mod robot;
pub mod status;
