//! # vinepilot-sim
//!
//! The simulator: a seeded, deterministic, faster-than-real-time vineyard that drives the real
//! navigation core. No neural-network runtime: the `render` detector runs whatever
//! [`vinepilot_vision::TrunkDetector`] the caller gives ([`MakeDetector`]).
//!
//! Modules, lowest first: [`rng`] (seeded draws), [`scenario`] (scenario files), [`world`] (the
//! vineyard and its ground truth), [`robot`] (body, camera mount, walking and odometry
//! models), [`render`] and [`scenes`] (images and training scenes), [`detector`] (the oracle)
//! and [`rendered`] (the `render` detector), [`walker`] (the simulated robot as hal's `Locomotion` and `TaskTool`), [`score`] (a trial against the ground truth), [`trial`] (one trial) and [`run`]
//! (trials in parallel).
#![deny(unsafe_code)]

pub mod detector;
pub mod pose;
pub mod render;
pub mod rendered;
pub mod rng;
pub mod robot;
pub mod run;
pub mod scenario;
pub mod scenes;
pub mod score;
pub mod trial;
pub mod walker;
pub mod world;

pub use pose::SimPose;
pub use rendered::MakeDetector;
pub use rng::Rng;
pub use score::{GoalRecord, Trial, VineResult};
pub use trial::{EventSink, STEP_MS, describe, run_trial, run_trial_recorded};
