//! # vinepilot (host)
//!
//! vinepilot on the companion computer: the simulator that walks a simulated vineyard with the
//! real navigation core ([`sim`]), its scenario files ([`scenario`]), the runner that runs
//! trials in parallel and writes the outputs ([`run`]), `report.json` ([`report`]) and
//! `map.svg` ([`map`]), perception on real RGB-D frames ([`perception`]), recorded event logs and their replay
//! ([`vplog`]), and the `demo`
//! ([`demo`]). The binary `vinepilot` is the command line
//! over these.

pub mod demo;
pub mod map;
pub mod perception;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod vplog;
