//! # vinepilot (host)
//!
//! vinepilot on the companion computer: the command line over the simulator
//! ([`vinepilot_sim`], re-exported as [`sim`], with its scenario files as [`scenario`]) and
//! perception ([`vinepilot_perception`], re-exported as [`perception`]). This crate wires the
//! two together: the runner that runs trials with the shipped trunk model and writes the
//! outputs ([`run`]), `report.json` ([`report`]) and `map.svg` ([`map`]), recorded event logs
//! and their replay ([`vplog`]), and the `demo` ([`demo`]).

pub mod bag;
pub mod cli;
pub mod demo;
pub mod map;
pub mod report;
pub mod run;
pub mod vplog;

pub use vinepilot_perception as perception;
pub use vinepilot_sim as sim;
pub use vinepilot_sim::scenario;
