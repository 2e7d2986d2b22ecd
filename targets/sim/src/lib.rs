//! # vinepilot-sim
//!
//! The simulator: a seeded, deterministic, faster-than-real-time vineyard that drives the real
//! navigation core. No neural-network runtime: the `render` detector runs whatever
//! [`vinepilot_vision::TrunkDetector`] the caller gives ([`MakeDetector`]).
//!
//! Modules, lowest first: [`rng`] (seeded draws), [`scenario`] (scenario files), [`world`] (the
//! vineyard and its ground truth), [`robot`] (body, camera mount, walking and odometry
//! models), [`render`] and [`scenes`] (images and training scenes), [`detector`] (the oracle)
//! and [`rendered`] (the `render` detector), [`walker`] (the walking robot and arm as hal's
//! `Locomotion`, `PoseSource` and `TaskTool`), [`camera`] (a detector as hal's
//! `ObservationSource`, through hal's fault injector), [`driver`] (hal answers into the
//! navigator's events), [`score`] (a trial against the ground truth), [`trial`] (one trial)
//! and [`run`] (trials in parallel); [`remote`] is the trial's robot alone, for a navigator
//! elsewhere (`vinepilot sim-robot`).
#![deny(unsafe_code)]

pub mod camera;
pub mod detector;
pub mod driver;
pub mod pose;
pub mod remote;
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
pub use score::describe;
pub use score::{GoalRecord, Injected, Trial, VineResult};
pub use trial::{
    EventSink, Press, STEP_MS, Tap, run_trial, run_trial_recorded, run_trial_tapped, step_recorded,
};
