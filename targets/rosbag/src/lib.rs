//! # vinepilot-rosbag
//!
//! vinepilot and ROS 2 recordings (`docs/foxglove.md`).
//!
//! - Reading a rosbag2 MCAP and running the navigator on it (`vinepilot bag`): [`read`] (the
//!   topics, and one streaming pass that indexes poses, images, camera info, static TF and the
//!   operator's presses; [`index`]: the types it fills), [`images`] (colour and depth out of
//!   `sensor_msgs/Image` and `CompressedImage`), [`tf`] (the camera's mount, poses at image
//!   stamps) and [`replay`] (the feeding, as the simulator feeds the navigator; [`feed`]: the
//!   navigator with the stand-ins for the walking controller and the arm), with [`summary`]
//!   its `report.json` ([`report`]: the report's types).
//! - Writing one (`vinepilot sim --bag`): [`write`] (a rosbag2 writer, and a simulated trial as
//!   the bag a RealSense-carrying ROS 2 robot would leave) and [`record`] (the trial's tap).
//! - [`decisions`]: what the navigator saw and decided, as an MCAP that Foxglove opens.
//!
//! Modules, lowest first: [`msgs`], [`schemas`] and [`topics`], [`cdr`], [`images`], [`index`],
//! [`read`], [`tf`], [`write`], [`report`], [`summary`], [`decisions`], [`feed`], [`replay`],
//! [`record`]. The container is the `mcap` crate; the payloads are CDR through `cdr-encoding`;
//! nothing here parses bytes by hand but the fixed 12-byte header of image_transport's
//! `compressedDepth`.
#![deny(unsafe_code)]

pub mod cdr;
pub mod decisions;
pub mod feed;
pub mod images;
pub mod index;
pub mod msgs;
pub mod read;
pub mod record;
pub mod replay;
pub mod report;
pub mod schemas;
pub mod summary;
pub mod tf;
pub mod topics;
pub mod write;

pub use index::BagError;
