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
//! # vinepilot-core
//!
//! The navigation core of vinepilot: it turns RGB-D trunk detections into waypoints that stop
//! a legged robot abreast of every vine in a row, so that the pruning arm it carries has the
//! whole plant in reach. The method is that of Milburn et al., *Computer-Vision Based Real Time
//! Waypoint Generation for Autonomous Vineyard Navigation with Quadruped Robots* (VINUM
//! project), Section III; each module names the algorithm or equation it implements.
//!
//! `DESIGN.md`, which the module docs cite by section and step, is the project's design
//! document. It is kept with the paper in the project's shared documents, outside this
//! repository; `docs/architecture.md` here shows the crates and the data flow it describes.
//!
//! ## Layers (DESIGN.md, "Data flow for one camera frame")
//!
//! 1. [`camera`] and [`depth`]: a trunk pixel and a depth image give a point in the camera
//!    optical frame (paper, Algorithm 2, or the robust mask median).
//!    [`instance`] splits a segmentation mask into trunk instances with reference pixels.
//! 2. [`geometry`] and [`observation`]: camera → `base_link` → `odom`; one observation is a
//!    trunk position in the odometry frame with a time and a quality.
//! 3. [`cluster`]: observations are clustered into a bounded trunk table (Algorithm 1,
//!    eq. (1)); trunks the robot is done with retire from it, so any row fits.
//!    [`correction`]: the trunks correct the odometry (`odom → row`).
//! 4. [`row`]: the row line from the confirmed trunks (eq. (2), Fig. 4).
//! 5. [`waypoint`]: the goal pose abreast of a trunk, and the choice of the next trunk.
//!
//! 6. [`mission`]: the mission state machine with its failsafes, behind one entry point,
//!    [`Navigator::step`]`(now, event) -> &[Command]`.
//!
//! 7. [`wire`]: the link to the co-processor (postcard + COBS + CRC frames) and recorded
//!    event logs with their replay, the loop host and firmware share.
//!
//! [`config`] holds every parameter, the capacities, and the `paper` / `robust` presets.
//!
//! ## Invariants
//!
//! - `no_std`, no `alloc`: every collection is a `heapless` one with a capacity named in
//!   [`config`]; overflow is an error value or a documented eviction.
//! - No panics on any input: bad numbers, sizes and pixels are error values (small `Copy`
//!   enums with `Display`). The crate denies `unwrap`, `expect`, indexing and `panic!` outside
//!   tests.
//! - Determinism: time is an argument ([`time::Instant`]); there is no global state; maths
//!   goes through `libm` (nalgebra with `libm-force`), so every target computes the same bits.

#[macro_use]
mod fmt;

pub mod camera;
pub mod cluster;
pub mod config;
pub mod correction;
pub mod depth;
pub mod geometry;
pub mod instance;
pub mod mission;
pub mod observation;
pub mod row;
pub mod time;
pub mod waypoint;
pub mod wire;

pub use config::{Config, Method, TRUNK_CAPACITY};
pub use geometry::{Point2, Point3, Pose2};
pub use mission::{Command, Event, Navigator, StateId};
pub use observation::Observation;
pub use time::{Duration, Instant};
