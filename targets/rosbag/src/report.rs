//! `report.json` of `vinepilot bag` ([`BagReport`], schema `vinepilot.bag.v1`,
//! `docs/report.md`): the types it is written as, the frames and why any was skipped, the
//! goals with their stamps, the states with their reasons, the confirmed trunks and the tasks
//! scored against a simulated recording's ground truth ([`GroundTruth`]). Types only, no
//! gathering: [`crate::summary`] fills them, and re-exports them, so `summary::BagReport` and
//! the others name them too.

use crate::index::TopicInfo;
use serde::Serialize;
use std::collections::BTreeMap;
use vinepilot_vision::Unmeasured;

/// A goal the navigator sent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoalOut {
    /// Seconds after the first pose.
    pub t_s: f64,
    /// Position in `odom`, metres.
    pub x_m: f32,
    /// Position in `odom`, metres.
    pub y_m: f32,
    /// Heading, radians.
    pub yaw_rad: f32,
    /// The trunk it serves (`None`: a walk ahead).
    pub trunk: Option<u32>,
}

/// A state the navigator entered.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StateOut {
    /// Seconds after the first pose.
    pub t_s: f64,
    /// The state.
    pub state: &'static str,
    /// Trunks visited, skipped and pending then.
    pub visited: u16,
    /// Skipped.
    pub skipped: u16,
    /// Pending.
    pub pending: u16,
    /// The reason, if the change had one.
    pub reason: Option<String>,
}

/// A confirmed trunk at the end.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrunkOut {
    /// The trunk's id.
    pub id: u32,
    /// Position in `odom`, metres.
    pub x_m: f32,
    /// Position in `odom`, metres.
    pub y_m: f32,
    /// Spread of its observations, metres.
    pub spread_m: f32,
    /// `pending`, `visited`, or `skipped: <why>`.
    pub visit: String,
}

/// The frames.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Frames {
    /// Colour images in the bag.
    pub colour: u64,
    /// Depth images in the bag.
    pub depth: u64,
    /// Frames run through the detector.
    pub processed: u64,
    /// Frames skipped, by reason.
    pub skipped: BTreeMap<String, u64>,
    /// The stamps of the first skipped frames (at most 20), seconds after the first pose (0
    /// for a frame before it).
    pub first_skipped_s: Vec<f64>,
    /// Frames on which the detector failed: fed as frames without depth.
    pub detector_failed: u64,
}

/// `report.json` of `vinepilot bag`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BagReport {
    /// `vinepilot.bag.v1`.
    pub schema: &'static str,
    /// The bag's topics.
    pub topics: Vec<TopicInfo>,
    /// The topics read: colour, depth, camera info, pose.
    pub read: BTreeMap<&'static str, String>,
    /// The camera: width, height, fx, fy, cx, cy (pixels) and the distortion model named.
    pub camera: BTreeMap<&'static str, serde_json::Value>,
    /// The camera's mount in the body frame: x, y, z (metres), quaternion x, y, z, w.
    pub mount: [f32; 7],
    /// Seconds from the first pose to the last.
    pub duration_s: f64,
    /// The frames.
    pub frames: Frames,
    /// Trunk points the detector found.
    pub detections: u64,
    /// Of those, dropped as farther than the trunk range.
    pub beyond_range: u64,
    /// Of those, dropped because the point would not carry into `odom` (non-finite).
    pub unmappable: u64,
    /// Trunk instances the detector found that gave no trunk point, by cause.
    pub unmeasured: Unmeasured,
    /// Observations fed to the navigator.
    pub observations: u64,
    /// Observations beyond a frame's capacity, lost (reported, never silent).
    pub overflowed: u64,
    /// Tasks started and done (each took `--task-s`).
    pub tasks_started: u64,
    /// Tasks done.
    pub tasks_done: u64,
    /// The goals, in order.
    pub goals: Vec<GoalOut>,
    /// The states, in order.
    pub states: Vec<StateOut>,
    /// The state at the end.
    pub final_state: &'static str,
    /// The confirmed trunks at the end (the table's; retired ones are counted in `states`).
    pub trunks: Vec<TrunkOut>,
    /// The row's primary line at the end, in `odom`: a point and a unit direction.
    pub row: Option<[f32; 4]>,
    /// The robot's path in `odom` (a point every 0.1 m), metres.
    pub path_m: Vec<[f32; 2]>,
    /// Notes on the input that did not stop the run (e.g. a distortion that is not undone).
    pub notes: Vec<String>,
    /// Scored against the ground truth a simulated recording carries (`sim --bag`); `None`
    /// for a recording without it.
    pub ground_truth: Option<GroundTruth>,
}

/// The tasks done, against a simulated recording's ground truth: each task's trunk, carried
/// from `odom` into `world` with the true and recorded poses at the task's end (as the
/// simulator scores), matched to the nearest true vine or post within the association gate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroundTruth {
    /// True vines (both sides of every aisle).
    pub vines: usize,
    /// True posts.
    pub posts: usize,
    /// Distinct true vines a task was done at.
    pub vines_visited: usize,
    /// Tasks done at a post.
    pub tasks_at_posts: usize,
    /// Tasks done at nothing within the gate.
    pub tasks_at_nothing: usize,
    /// Tasks whose end has no true or recorded pose to carry it with.
    pub tasks_unscored: usize,
}
