//! What the node tells: `/vinepilot/status` as a `diagnostic_msgs/DiagnosticArray` (the
//! mission's state and latest reason, and the counts of what came in, went out, was skipped
//! and was bad, [`Counts`]), and `/vinepilot/markers` for RViz ([`markers`]: trunks, the row
//! line, the goals). The counts are also how `vinepilot sim-robot` steps in lockstep with the
//! node (`docs/ros2.md`, "Lockstep").

use crate::msgs::{
    ColorRgba, DiagnosticArray, DiagnosticStatus, Header, KeyValue, Marker, MarkerArray, Pose,
    Quaternion, Vector3,
};
use vinepilot_core::mission::{Reason, StateId};
use vinepilot_core::{Navigator, Pose2};
use vinepilot_rosbag::msgs::{Time, yaw_quaternion};

/// The kinds of bad input counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bad {
    /// An image encoding that is not read.
    Encoding,
    /// An image whose size differs from the camera info's.
    Size,
    /// An image whose step or data length does not fit its size (or its stamp is invalid).
    Step,
    /// A camera info without a usable K.
    CameraInfo,
    /// Odometry that is not finite, or goes back in time.
    Odometry,
}

impl Bad {
    /// The kind of an image decoder's error.
    pub fn of(e: &str) -> Bad {
        if e.contains("encoding") {
            Bad::Encoding
        } else {
            Bad::Step
        }
    }
}

/// Goals' kinds kept in the status (`goal_log`), newest last.
pub const GOAL_LOG: usize = 16;

/// What came in and went out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counts {
    /// Odometry messages taken in.
    pub odom_in: u64,
    /// Colour images taken in (each new stamp once; bad ones included).
    pub colour_in: u64,
    /// Depth images taken in (each new stamp once; bad ones included).
    pub depth_in: u64,
    /// Camera infos taken in.
    pub info_in: u64,
    /// Task replies and Nav2 results taken in, every one (current, late or for a replaced
    /// goal).
    pub outcomes_in: u64,
    /// `topic` mode: arrivals judged from the odometry.
    pub arrivals: u64,
    /// Goals (and stops) sent.
    pub goals_out: u64,
    /// The kinds of the last [`GOAL_LOG`] goals: `t` a trunk's, `w` a walk ahead, `s` a stop.
    pub goal_log: String,
    /// Task calls made.
    pub tasks_out: u64,
    /// The trunk the last task call is for: its estimate in `odom`, metres.
    pub task_trunk: Option<[f32; 2]>,
    /// Calls in flight abandoned past [`crate::calls::MAX_CALLS`].
    pub calls_abandoned: u64,
    /// Task calls unanswered within the timeout (failed).
    pub task_timeouts: u64,
    /// Outcomes of a goal or task that was no longer current (ignored).
    pub stale_outcomes: u64,
    /// Frames fed to the navigator.
    pub frames_fed: u64,
    /// The stamp of the last frame fed, nanoseconds since the epoch.
    pub last_frame_ns: u64,
    /// Frames not fed (no camera info, mount or pose), with the first reason.
    pub frames_skipped: u64,
    /// The first reason a frame was skipped.
    pub first_skip: Option<String>,
    /// The latest reason a frame was skipped (the first is usually the start-up's).
    pub last_skip: Option<String>,
    /// Frames dropped because more than the held limit waited.
    pub frames_dropped: u64,
    /// Depth images dropped unpaired past the held limit.
    pub depth_dropped: u64,
    /// Static transforms dropped past [`crate::frames::MAX_STATICS`] frames.
    pub statics_over: u64,
    /// Frames fed without depth because the odometry was silent.
    pub frames_unplaced: u64,
    /// Frames the detector failed on (fed without depth).
    pub detector_failed: u64,
    /// The detector's latest error.
    pub last_detector_error: Option<String>,
    /// Observations beyond a frame's capacity (the wire's batch), dropped.
    pub observations_over: u64,
    /// Trunk points dropped as farther than `trunk_range_m`.
    pub beyond_range: u64,
    /// Trunk points that would not carry into `odom` (non-finite), dropped.
    pub unmappable: u64,
    /// Trunk instances the detector found that gave no point, by cause (no reliable depth;
    /// past a frame's capacity).
    pub unmeasured: vinepilot_vision::Unmeasured,
    /// Images at or before the stamp of the last one taken in (sent again, or out of order:
    /// ignored).
    pub duplicates: u64,
    /// Watchdog ticks fed while every sensor was silent.
    pub ticks: u64,
    /// Bad inputs by kind: encoding, size, step, camera info, odometry.
    pub bad: [u64; 5],
    /// The latest bad input's reason.
    pub last_bad: Option<String>,
}

impl Counts {
    /// A bad input of `kind`, for `why`.
    pub fn bad(&mut self, kind: Bad, why: &str) {
        self.bad[kind as usize] += 1;
        self.last_bad = Some(why.to_string());
    }

    /// Messages taken in (every kind, bad ones included).
    pub fn inputs(&self) -> u64 {
        self.odom_in + self.colour_in + self.depth_in + self.info_in + self.outcomes_in
    }

    /// Bad inputs in all.
    pub fn bad_total(&self) -> u64 {
        self.bad.iter().sum()
    }

    /// A frame skipped for `why` (the first and the latest reasons are kept).
    pub fn note_skip(&mut self, why: &str) {
        self.first_skip.get_or_insert_with(|| why.to_string());
        if self.last_skip.as_deref() != Some(why) {
            self.last_skip = Some(why.to_string());
        }
    }

    /// A goal of kind `k` sent.
    pub fn goal_sent(&mut self, k: char) {
        self.goals_out += 1;
        self.goal_log.push(k);
        if self.goal_log.len() > GOAL_LOG {
            self.goal_log.remove(0);
        }
    }
}

fn kv(key: &str, value: impl ToString) -> KeyValue {
    KeyValue {
        key: key.into(),
        value: value.to_string(),
    }
}

/// The status message: `stamp_ns` the last input's time, the navigator, the latest reason.
pub fn status(
    stamp_ns: u64,
    nav: &Navigator,
    reason: Option<Reason>,
    c: &Counts,
) -> DiagnosticArray {
    let state = nav.state();
    let stats = nav.stats();
    let reason_text = reason.map(vinepilot_sim::describe).unwrap_or_default();
    let level = match state {
        StateId::EStopped => 2,
        StateId::Degraded | StateId::Paused => 1,
        _ if c.bad_total() > 0 => 1,
        _ => 0,
    };
    let mut message = format!("{state:?}");
    if !reason_text.is_empty() {
        message += &format!(": {reason_text}");
    }
    if let Some(b) = &c.last_bad {
        message += &format!("; {} bad inputs (last: {b})", c.bad_total());
    }
    let (visited, skipped, pending) = nav.table().iter().fold((0, 0, 0), |a, t| {
        use vinepilot_core::cluster::Visit;
        match t.visit() {
            Visit::Visited => (a.0 + 1, a.1, a.2),
            Visit::Skipped(_) => (a.0, a.1 + 1, a.2),
            _ if t.is_confirmed() => (a.0, a.1, a.2 + 1),
            _ => a,
        }
    });
    let values = vec![
        kv("state", format!("{state:?}")),
        kv("reason", reason_text),
        kv("visited", visited),
        kv("skipped", skipped),
        kv("pending", pending),
        kv("table_full", stats.table_full),
        kv("odom_in", c.odom_in),
        kv("colour_in", c.colour_in),
        kv("depth_in", c.depth_in),
        kv("info_in", c.info_in),
        kv("outcomes_in", c.outcomes_in),
        kv("arrivals", c.arrivals),
        kv("goals_out", c.goals_out),
        kv("goal_log", &c.goal_log),
        kv("tasks_out", c.tasks_out),
        kv(
            "task_trunk",
            c.task_trunk
                .map(|p| format!("{},{}", p[0], p[1]))
                .unwrap_or_default(),
        ),
        kv("task_timeouts", c.task_timeouts),
        kv("stale_outcomes", c.stale_outcomes),
        kv("calls_abandoned", c.calls_abandoned),
        kv("frames_fed", c.frames_fed),
        kv("last_frame_ns", c.last_frame_ns),
        kv("frames_skipped", c.frames_skipped),
        kv("first_skip", c.first_skip.as_deref().unwrap_or("")),
        kv("last_skip", c.last_skip.as_deref().unwrap_or("")),
        kv("frames_dropped", c.frames_dropped),
        kv("depth_dropped", c.depth_dropped),
        kv("statics_over", c.statics_over),
        kv("frames_unplaced", c.frames_unplaced),
        kv("detector_failed", c.detector_failed),
        kv(
            "last_detector_error",
            c.last_detector_error.as_deref().unwrap_or(""),
        ),
        kv("observations_over", c.observations_over),
        kv("beyond_range", c.beyond_range),
        kv("unmappable", c.unmappable),
        kv("no_depth", c.unmeasured.no_depth),
        kv("over_capacity", c.unmeasured.over_capacity),
        kv("duplicates", c.duplicates),
        kv("watchdog_ticks", c.ticks),
        kv("bad_input", c.bad_total()),
        kv("bad_encoding", c.bad[Bad::Encoding as usize]),
        kv("bad_size", c.bad[Bad::Size as usize]),
        kv("bad_step", c.bad[Bad::Step as usize]),
        kv("bad_camera_info", c.bad[Bad::CameraInfo as usize]),
        kv("bad_odometry", c.bad[Bad::Odometry as usize]),
        kv("last_bad", c.last_bad.as_deref().unwrap_or("")),
    ];
    DiagnosticArray {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: "vinepilot".into(),
            message,
            hardware_id: String::new(),
            values,
        }],
    }
}

/// The value of `key` in a status (what `sim-robot` and the tests read).
pub fn value<'a>(s: &'a DiagnosticArray, key: &str) -> Option<&'a str> {
    s.status
        .first()?
        .values
        .iter()
        .find(|v| v.key == key)
        .map(|v| v.value.as_str())
}

/// The pose message of `p` at height `z_m`.
pub fn pose_msg(p: Pose2, z_m: f64) -> Pose {
    Pose {
        position: Vector3 {
            x: p.x.into(),
            y: p.y.into(),
            z: z_m,
        },
        orientation: yaw_quaternion(p.yaw),
    }
}

fn colour(r: f32, g: f32, b: f32, a: f32) -> ColorRgba {
    ColorRgba { r, g, b, a }
}

/// The markers: every trunk (confirmed green, tentative grey), the row line (blue), and the
/// `goals` sent (red arrows), in `frame` (`odom`), stamped `stamp_ns`.
pub fn markers(stamp_ns: u64, frame: &str, nav: &Navigator, goals: &[Pose2]) -> MarkerArray {
    let header = Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame.into(),
    };
    let mut out = vec![Marker {
        header: header.clone(),
        action: Marker::DELETEALL,
        ..Marker::default()
    }];
    let base = |ns: &str, id: i32, kind: i32| Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        kind,
        action: Marker::ADD,
        pose: Pose {
            orientation: Quaternion::default(),
            ..Pose::default()
        },
        ..Marker::default()
    };
    let c = nav.correction();
    for (i, t) in nav.table().iter().enumerate() {
        let p = c.to_odom(t.position());
        let mut m = base("trunks", i as i32, Marker::CYLINDER);
        m.pose = pose_msg(Pose2::new(p.x, p.y, 0.0), 0.5);
        let d = if t.is_confirmed() { 0.1 } else { 0.06 };
        m.scale = Vector3 { x: d, y: d, z: 1.0 };
        m.color = if t.is_confirmed() {
            colour(0.1, 0.8, 0.2, 1.0)
        } else {
            colour(0.6, 0.6, 0.6, 0.7)
        };
        out.push(m);
    }
    if let Some(r) = nav.row() {
        let o = c.to_odom(r.primary.origin);
        let (dx, dy) = (f64::from(r.primary.dir.0), f64::from(r.primary.dir.1));
        let (ox, oy) = (f64::from(o.x), f64::from(o.y));
        let mut m = base("row", 0, Marker::LINE_STRIP);
        m.scale.x = 0.03;
        m.color = colour(0.2, 0.4, 1.0, 1.0);
        m.points = [-20.0, 20.0]
            .iter()
            .map(|k| Vector3 {
                x: ox + k * dx,
                y: oy + k * dy,
                z: 0.0,
            })
            .collect();
        out.push(m);
    }
    for (i, g) in goals.iter().enumerate() {
        let mut m = base("goals", i as i32, Marker::ARROW);
        m.pose = pose_msg(*g, 0.05);
        m.scale = Vector3 {
            x: 0.3,
            y: 0.05,
            z: 0.05,
        };
        m.color = colour(0.9, 0.1, 0.1, 1.0);
        out.push(m);
    }
    MarkerArray { markers: out }
}
