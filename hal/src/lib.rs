#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]
//! # vinepilot-hal
//!
//! The navigation-level hardware abstraction the vinepilot core is driven through: not pins
//! and buses, but the robot's capabilities as the mission sees them (pattern from
//! embassy-net-driver and embassy-time-driver).
//!
//! | trait | what it gives the mission |
//! |---|---|
//! | [`Clock`] | the time, as a [`vinepilot_core::Instant`] value |
//! | [`PoseSource`] | the robot pose in `odom` at a time (odometry / state estimator) |
//! | [`Locomotion`] | go to a goal pose, stop, report progress (the legged controller) |
//! | [`TaskTool`] | start the task (pruning) on a trunk, report progress (the arm) |
//! | [`ObservationSource`] | trunk observations in `odom` (perception, or a wire link) |
//! | [`Link`] | a byte stream to the other computer (UART, USB, TCP) |
//!
//! Every trait's error type exposes a [`ErrorKind`] through [`Error::kind`] (as embedded-hal
//! 1.0 does), so the core reacts to *what* went wrong, never to a driver's own type.
//!
//! [`fake`] has the deterministic clock and observation queue the simulator drives the core
//! with, and [`fault`] wraps observation and pose sources in seeded fault injectors (drop,
//! delay, stale, NaN; pattern from smoltcp's `phy::FaultInjector`), which the simulator
//! applies from a scenario's `[sensor_faults]`. Targets implement the traits on their own
//! hardware in their own crates: the simulator (`vinepilot-sim`) its walking robot, odometry,
//! arm and camera, the firmware its serial [`Link`].

pub mod fake;
pub mod fault;

use vinepilot_core::cluster::TrunkId;
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Instant, Observation, Pose2};

/// What kind of failure a hardware error is; the core reacts to this, not to driver types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ErrorKind {
    /// No answer in time.
    Timeout,
    /// The device or peer is gone (cable, power, process).
    Disconnected,
    /// An answer came but made no sense (corrupt frame, NaN, bad size).
    InvalidData,
    /// The device cannot take the request now (already moving, buffer full).
    Busy,
    /// The device refused the request (goal outside the map, tool not homed).
    Rejected,
    /// Anything else.
    Other,
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Timeout => "timeout",
            Self::Disconnected => "disconnected",
            Self::InvalidData => "invalid data",
            Self::Busy => "busy",
            Self::Rejected => "rejected",
            Self::Other => "other error",
        })
    }
}

impl core::error::Error for ErrorKind {}

/// A hardware error: any type, as long as it says its [`ErrorKind`].
pub trait Error: core::fmt::Debug {
    /// The kind of failure.
    fn kind(&self) -> ErrorKind;
}

impl Error for ErrorKind {
    fn kind(&self) -> ErrorKind {
        *self
    }
}

impl Error for core::convert::Infallible {
    fn kind(&self) -> ErrorKind {
        match *self {}
    }
}

/// A source of time. Only drivers read clocks; the core receives the value.
pub trait Clock {
    /// The current time.
    fn now(&mut self) -> Instant;
}

/// A robot pose with the time it is valid at.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StampedPose {
    /// The pose in `odom` (metres, radians).
    pub pose: Pose2,
    /// When it was valid.
    pub stamp: Instant,
}

/// The robot's pose in `odom` (odometry or a state estimator).
pub trait PoseSource {
    /// The driver's error.
    type Error: Error;
    /// The pose at (or as close as the source can get to) time `t`.
    fn pose_at(&mut self, t: Instant) -> Result<StampedPose, Self::Error>;
}

/// Progress of a locomotion goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum MotionStatus {
    /// Standing, no goal.
    Idle,
    /// Walking to the goal.
    Moving,
    /// Arrived at the goal.
    Reached,
    /// Gave up on the goal (blocked, slipped, unreachable).
    Failed,
}

/// The legged robot's walking controller.
pub trait Locomotion {
    /// The driver's error.
    type Error: Error;
    /// Starts walking to `goal` (replacing any previous goal).
    fn go_to(&mut self, goal: &Goal) -> Result<(), Self::Error>;
    /// Stops walking and stands.
    fn stop(&mut self) -> Result<(), Self::Error>;
    /// Progress of the current goal.
    fn status(&mut self) -> Result<MotionStatus, Self::Error>;
}

/// Progress of a task on a trunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TaskStatus {
    /// No task.
    Idle,
    /// Working.
    Running,
    /// Finished.
    Done,
    /// Failed.
    Failed,
}

/// The tool the robot carries (the pruning arm).
pub trait TaskTool {
    /// The driver's error.
    type Error: Error;
    /// Starts the task on `trunk`.
    fn start(&mut self, trunk: TrunkId) -> Result<(), Self::Error>;
    /// Aborts the current task.
    fn abort(&mut self) -> Result<(), Self::Error>;
    /// Progress of the current task.
    fn status(&mut self) -> Result<TaskStatus, Self::Error>;
}

/// Trunk observations in `odom`, from perception or a link.
pub trait ObservationSource {
    /// The driver's error.
    type Error: Error;
    /// The next observation available at time `now`, or `None` if there is none yet.
    fn poll(&mut self, now: Instant) -> Result<Option<Observation>, Self::Error>;
}

/// A byte stream to the other computer.
pub trait Link {
    /// The driver's error.
    type Error: Error;
    /// Writes some of `bytes`; returns how many were taken.
    fn write(&mut self, bytes: &[u8]) -> Result<usize, Self::Error>;
    /// Reads what is available into `buf`; returns how many bytes were read (0: nothing yet).
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error>;
}
