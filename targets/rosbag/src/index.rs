//! What reading a rosbag2 MCAP deals in (`vinepilot bag`): why a bag could not be used
//! ([`BagError`]), one topic of a bag ([`TopicInfo`]), the topics to read ([`Topics`], the pose
//! from [`PoseInput`]), and the [`Index`] one streaming pass finds: the poses, where each
//! image is, the operator's presses, the camera info, the static transforms and a simulated
//! recording's ground truth ([`Truth`]). Types only, no reading: [`crate::read`] fills them,
//! and re-exports them, so `read::Index` and the others name them too.

use crate::msgs::{CameraInfo, TransformStamped};
use vinepilot_core::Pose2;
use vinepilot_sim::Press;

/// Why a bag could not be used. `Input` is the bag's or the options' fault (exit code 2),
/// `Work` a failure on valid input (exit code 1).
#[derive(Debug, Clone, PartialEq)]
pub enum BagError {
    /// The bag or an option is wrong.
    Input(String),
    /// The work failed.
    Work(String),
}

impl std::fmt::Display for BagError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BagError::Input(m) | BagError::Work(m) => f.write_str(m),
        }
    }
}

/// `Input` error.
pub(crate) fn input(m: impl Into<String>) -> BagError {
    BagError::Input(m.into())
}

/// One topic of a bag.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TopicInfo {
    /// The topic.
    pub topic: String,
    /// Its ROS type (`pkg/msg/Type`), or `?` without a schema.
    pub type_name: String,
    /// Its message encoding (`cdr` for ROS 2).
    pub encoding: String,
    /// Messages on it.
    pub messages: u64,
}

/// Where the robot's pose comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseInput {
    /// `nav_msgs/Odometry` on this topic (its twist tells when the robot stands).
    Odom(String),
    /// `tf2_msgs/TFMessage` on `topic`: the transform `parent` → `child`.
    Tf {
        /// The TF topic.
        topic: String,
        /// The odometry frame.
        parent: String,
        /// The body frame.
        child: String,
    },
}

/// The topics to read.
#[derive(Clone, Debug, PartialEq)]
pub struct Topics {
    /// Colour images.
    pub colour: String,
    /// Depth images registered to the colour ones.
    pub depth: String,
    /// The colour camera's info.
    pub info: String,
    /// The pose.
    pub pose: PoseInput,
    /// Static transforms (the camera's mount).
    pub tf_static: String,
    /// The body frame the mount is found from.
    pub base_frame: String,
    /// The operator's presses (optional in a bag: without it `Start` is pressed at the first
    /// pose).
    pub operator: String,
}

/// A pose of the robot at a stamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// Nanoseconds since the epoch.
    pub ns: u64,
    /// Order in the file.
    pub seq: u64,
    /// The pose in the odometry frame.
    pub pose: Pose2,
    /// Body-frame velocity (forward, left m/s; yaw rad/s), if the bag gives one.
    pub twist: Option<[f64; 3]>,
}

/// Where one image is.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageRef {
    /// Header stamp, nanoseconds since the epoch.
    pub ns: u64,
    /// Order in the file.
    pub seq: u64,
    /// Compressed (`sensor_msgs/CompressedImage`) or raw.
    pub compressed: bool,
    /// The camera frame named in its header.
    pub frame: String,
}

/// What one pass over a bag found.
#[derive(Debug, Default)]
pub struct Index {
    /// Every topic.
    pub topics: Vec<TopicInfo>,
    /// The poses, in stamp order.
    pub poses: Vec<PoseSample>,
    /// The operator's presses: log time (a `std_msgs/String` has no header), file order,
    /// press.
    pub presses: Vec<(u64, u64, Press)>,
    /// Colour images, in stamp order.
    pub colour: Vec<ImageRef>,
    /// Depth images, in stamp order.
    pub depth: Vec<ImageRef>,
    /// The first camera info.
    pub info: Option<CameraInfo>,
    /// Every static transform.
    pub statics: Vec<TransformStamped>,
    /// Operator messages that were not `start` or `estop`, skipped.
    pub unknown_presses: u64,
    /// Poses (odometry or transforms) with a coordinate, heading or twist that is not finite,
    /// skipped: the navigator would refuse them, and they would poison the interpolation
    /// between their neighbours.
    pub poses_not_finite: u64,
    /// A simulated recording's ground truth (`sim --bag`), if the bag has it.
    pub truth: Truth,
}

/// The ground truth a simulated recording carries ([`crate::topics::TRUTH_POSE`] and the
/// others): the robot's true poses, and where the vines and posts truly are, in `world`.
#[derive(Debug, Default)]
pub struct Truth {
    /// The true poses, in stamp order (stamp in ns, pose; `seq` unused).
    pub poses: Vec<PoseSample>,
    /// The vines (x, y metres).
    pub vines: Vec<(f64, f64)>,
    /// The posts (x, y metres).
    pub posts: Vec<(f64, f64)>,
}
