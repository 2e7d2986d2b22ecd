//! The node's decisions, without DDS (paper steps 1–5 on live messages; DESIGN.md, "Data
//! flow for one camera frame"): the messages that came in, each with its stamp, become the
//! navigator's events in stamp order, and its commands become what goes out ([`Out`]).
//!
//! - Time is the message stamps, from the first odometry on: nothing here reads a clock. Only
//!   the node's watchdog ([`Brain::silence`]) turns the wall time of a silence into a `Tick`,
//!   and that `Tick` is recorded like any event, so a run replays exactly.
//! - Each odometry message is a `Pose` event. A colour image is paired with the depth image
//!   nearest in stamp (within `pair_tolerance_ms`), and held until odometry at or after its
//!   stamp has come, so its pose can be interpolated ([`vinepilot_rosbag::tf::pose_at`]); then
//!   it runs through the trunk detector, the camera's mount from static TF, and
//!   [`vinepilot_sim::rendered::to_observations`], as `vinepilot bag` does. At one stamp the
//!   pose goes first, then the frame, then the goal's and the task's outcomes, as the
//!   simulator feeds them.
//! - `topic` mode judges arrival from the odometry: the robot stands within
//!   `arrival_tolerance_m` of the goal. `nav2` mode takes the action's result. The task call's
//!   reply is the task's outcome; no reply within `task_timeout_s` of message time fails it.
//! - A message that cannot be used is counted by kind with its first reason
//!   ([`crate::status::Counts`]), never fed, never fatal.

use crate::frames::Frames;
use crate::params::{GoalMode, Params};
use crate::status::{Bad, Counts};
use std::collections::VecDeque;
use vinepilot_core::depth::DepthImage;
use vinepilot_core::mission::{Command, Event, Reason};
use vinepilot_core::observation::CameraPose;
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Config, Instant, Navigator, Pose2};
use vinepilot_rosbag::images::{Colour, Depth};
use vinepilot_rosbag::msgs::{CameraInfo, Image, Odometry, TransformStamped, yaw_of};
use vinepilot_rosbag::read::PoseSample;
use vinepilot_rosbag::tf;
use vinepilot_sim::EventSink;
use vinepilot_sim::camera::FRAME_CAPACITY;
use vinepilot_vision::{Rgb, TrunkDetector};

/// Odometry samples kept for interpolation.
pub const MAX_POSES: usize = 512;
/// The watchdog's ticks are at least this far apart, µs of navigator time (the control
/// period).
pub const TICK_STEP_US: u64 = 100_000;

/// What goes out after an input: the node sends it.
#[derive(Clone, Debug, PartialEq)]
pub enum Out {
    /// Walk to this goal (a trunk's, or a walk ahead), number `n` of the goals sent.
    Goal(Goal, u64),
    /// Stop: `topic` mode sends a goal at `at`, the latest odometry pose; `nav2` mode cancels.
    Stop {
        /// Where the robot stands, in `odom`.
        at: Pose2,
    },
    /// Call the arm's task service: call number `n`.
    CallTask(u64),
    /// The running task is abandoned (its reply will be ignored).
    AbortTask,
}

/// An operator's service call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Press {
    /// `start`.
    Start,
    /// `pause`.
    Pause,
    /// `resume`.
    Resume,
    /// `estop` (latched until `reset`).
    EStop,
    /// `reset`.
    Reset,
}

/// The node's decisions.
pub struct Brain {
    nav: Navigator,
    p: Params,
    rec: Option<Box<dyn EventSink>>,
    detector: Box<dyn TrunkDetector>,
    t0_ns: Option<u64>,
    /// The latest event time, µs.
    last_us: u64,
    /// The latest time that came from a message (not a watchdog tick), µs.
    message_us: u64,
    poses: VecDeque<PoseSample>,
    frames: Frames,
    /// The goal walked to, and its number.
    goal: Option<(Goal, u64)>,
    /// The task running: the time it was called (µs) and its number.
    task: Option<(u64, u64)>,
    /// What came in and went out, for the status.
    pub counts: Counts,
    /// The latest reason the navigator gave.
    pub last_reason: Option<Reason>,
    out: Vec<Out>,
}

impl Brain {
    /// A brain with the navigator's `config`, the parameters, a trunk detector, and a recorder
    /// for every event fed (a `.vplog`).
    pub fn new(
        config: Config,
        p: Params,
        detector: Box<dyn TrunkDetector>,
        rec: Option<Box<dyn EventSink>>,
    ) -> Result<Self, String> {
        let nav = Navigator::new(config).map_err(|e| format!("invalid configuration: {e}"))?;
        Ok(Self {
            frames: Frames::new(&p),
            nav,
            p,
            rec,
            detector,
            t0_ns: None,
            last_us: 0,
            message_us: 0,
            poses: VecDeque::new(),
            goal: None,
            task: None,
            counts: Counts::default(),
            last_reason: None,
            out: Vec::new(),
        })
    }

    /// The navigator.
    pub fn nav(&self) -> &Navigator {
        &self.nav
    }

    /// The latest event time, µs since the first odometry.
    pub fn now_us(&self) -> u64 {
        self.last_us
    }

    /// The first odometry's stamp, nanoseconds since the epoch (time 0).
    pub fn t0_ns(&self) -> Option<u64> {
        self.t0_ns
    }

    /// The latest event time as a stamp, nanoseconds since the epoch (0 before any odometry).
    pub fn stamp_ns(&self) -> u64 {
        self.t0_ns.map_or(0, |t0| t0 + self.last_us * 1000)
    }

    /// The latest odometry pose.
    pub fn pose(&self) -> Option<Pose2> {
        self.poses.back().map(|p| p.pose)
    }

    /// The recorder, back (at shutdown).
    pub fn take_recorder(&mut self) -> Option<Box<dyn EventSink>> {
        self.rec.take()
    }

    /// What the inputs so far asked to send; drained.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Out> {
        self.out.drain(..)
    }

    /// Feeds `e` at `t_us` (never before the last event) and turns the commands into outs.
    fn feed(&mut self, t_us: u64, e: &Event<'_>) {
        let t_us = t_us.max(self.last_us);
        self.last_us = t_us;
        if !matches!(e, Event::Tick) {
            self.message_us = t_us;
        }
        let now = Instant::from_micros(t_us);
        let cmds =
            vinepilot_sim::step_recorded(&mut self.nav, self.rec.as_deref_mut(), now, e).to_vec();
        for c in cmds {
            match c {
                Command::GoTo(g) => {
                    self.counts
                        .goal_sent(if g.trunk.is_some() { 't' } else { 'w' });
                    self.goal = Some((g, self.counts.goals_out));
                    self.out.push(Out::Goal(g, self.counts.goals_out));
                }
                Command::Stop => {
                    let active = self.goal.take().is_some();
                    if let Some(at) = self.pose()
                        && (self.p.goal_mode == GoalMode::Topic || active)
                    {
                        self.counts.goal_sent('s');
                        self.out.push(Out::Stop { at });
                    }
                }
                Command::StartTask(id) => {
                    self.counts.tasks_out += 1;
                    // The trunk's estimate in `odom` goes in the status, for the arm's side.
                    self.counts.task_trunk = self.nav.table().get(id).map(|tr| {
                        let p = self.nav.correction().to_odom(tr.position());
                        [p.x, p.y]
                    });
                    self.task = Some((t_us, self.counts.tasks_out));
                    self.out.push(Out::CallTask(self.counts.tasks_out));
                }
                Command::AbortTask => {
                    if self.task.take().is_some() {
                        self.out.push(Out::AbortTask);
                    }
                }
                Command::Status(s) => {
                    if s.reason.is_some() {
                        self.last_reason = s.reason;
                    }
                }
                Command::Scan => {}
            }
        }
    }

    /// Time of a stamp, µs since the first odometry (0 before it).
    fn us(&self, ns: u64) -> u64 {
        self.t0_ns.map_or(0, |t0| ns.saturating_sub(t0) / 1000)
    }

    /// A `nav_msgs/Odometry`.
    pub fn odometry(&mut self, o: &Odometry) {
        self.counts.odom_in += 1;
        let Some(ns) = o.header.stamp.nanos() else {
            return self
                .counts
                .bad(Bad::Odometry, "odometry with an invalid stamp");
        };
        let (p, tw) = (&o.pose.pose, &o.twist.twist);
        let pose = Pose2::new(
            p.position.x as f32,
            p.position.y as f32,
            yaw_of(&p.orientation),
        );
        let twist = [tw.linear.x, tw.linear.y, tw.angular.z];
        if !pose.is_finite() || twist.iter().any(|v| !v.is_finite()) {
            return self
                .counts
                .bad(Bad::Odometry, "odometry that is not finite");
        }
        if self.poses.back().is_some_and(|b| ns <= b.ns) {
            return self
                .counts
                .bad(Bad::Odometry, "odometry stamp not after the previous one");
        }
        self.t0_ns.get_or_insert(ns);
        self.poses.push_back(PoseSample {
            ns,
            seq: 0,
            pose,
            twist: Some(twist),
        });
        if self.poses.len() > MAX_POSES {
            self.poses.pop_front();
        }
        // Frames taken before this pose first, then the pose, then those at its stamp.
        self.feed_held(|f| f < ns);
        let t = self.us(ns);
        self.feed(t, &Event::Pose(pose));
        self.feed_held(|f| f <= ns);
        self.judge(t, pose, twist);
    }

    /// The goal's arrival (`topic` mode) and the task's timeout, after the pose at `t`.
    fn judge(&mut self, t: u64, pose: Pose2, twist: [f64; 3]) {
        // The goal held now, even one refined by this stamp's frame: the walking controller
        // that stopped there reached what it walked to, as the simulator's reports it.
        if self.p.goal_mode == GoalMode::Topic
            && let Some((g, _)) = self.goal
        {
            let s = self.p.standing_mps;
            let still = twist[0].hypot(twist[1]) <= s && twist[2].abs() <= s;
            let d = f64::from(pose.x - g.pose.x).hypot(f64::from(pose.y - g.pose.y));
            if still && d <= self.p.arrival_tolerance_m {
                self.goal = None;
                self.counts.arrivals += 1;
                self.feed(t, &Event::GoalReached);
            }
        }
        let limit = (self.p.task_timeout_s * 1e6) as u64;
        if let Some((since, _)) = self.task
            && t.saturating_sub(since) >= limit
        {
            self.task = None;
            self.counts.task_timeouts += 1;
            self.out.push(Out::AbortTask);
            self.feed(t, &Event::TaskFailed);
        }
    }

    /// A `NavigateToPose` result for goal number `seq`: reached or not (`nav2` mode).
    pub fn goal_outcome(&mut self, seq: u64, reached: bool) {
        if self.goal.is_some_and(|g| g.1 == seq) {
            self.goal = None;
            let e = if reached {
                Event::GoalReached
            } else {
                Event::GoalFailed
            };
            self.feed(self.last_us, &e);
        } else {
            self.counts.stale_outcomes += 1;
        }
    }

    /// The arm's reply to task call number `seq`.
    pub fn task_reply(&mut self, seq: u64, success: bool) {
        if self.task.is_some_and(|t| t.1 == seq) {
            self.task = None;
            let e = if success {
                Event::TaskDone
            } else {
                Event::TaskFailed
            };
            self.feed(self.last_us, &e);
        } else {
            self.counts.stale_outcomes += 1;
        }
    }

    /// An operator's press; `Err` (not fed) before any odometry.
    pub fn press(&mut self, p: Press) -> Result<(), String> {
        if self.t0_ns.is_none() {
            return Err(format!("no odometry on {} yet", self.p.odom_topic));
        }
        let e = match p {
            Press::Start => Event::Start,
            Press::Pause => Event::Pause,
            Press::Resume => Event::Resume,
            Press::EStop => Event::EStop,
            Press::Reset => Event::Reset,
        };
        self.feed(self.last_us, &e);
        Ok(())
    }

    /// The watchdog, with the wall time since the last odometry and the last colour image,
    /// seconds: odometry silent past its timeout lets the held frames go as frames without
    /// depth (they cannot be placed), so the navigator's sensor failsafe sees the loss; both
    /// silent past theirs advance the navigator's time by a `Tick` at the last message's time
    /// plus the silence (the shorter of the two), at most one every [`TICK_STEP_US`].
    pub fn silence(&mut self, odom_s: f64, colour_s: f64) {
        if self.t0_ns.is_none() {
            return;
        }
        if odom_s > self.p.odom_timeout_s {
            while let Some((ns, _, _)) = self.frames.next_due(|_| true) {
                self.counts.frames_unplaced += 1;
                let t = self.us(ns);
                self.feed(
                    t,
                    &Event::Observations {
                        batch: &[],
                        depth_ok: false,
                    },
                );
            }
            if colour_s > self.p.camera_timeout_s {
                let t = self.message_us + (odom_s.min(colour_s) * 1e6) as u64;
                if t >= self.last_us + TICK_STEP_US {
                    self.counts.ticks += 1;
                    self.feed(t, &Event::Tick);
                }
            }
        }
    }

    /// A `sensor_msgs/CameraInfo`.
    pub fn camera_info(&mut self, info: &CameraInfo) {
        self.frames.camera_info(info, &mut self.counts);
    }

    /// A `tf2_msgs/TFMessage` of static transforms.
    pub fn tf_static(&mut self, t: Vec<TransformStamped>) {
        self.frames.tf_static(t, &mut self.counts);
    }

    /// A colour `sensor_msgs/Image`; its frame is fed if its pose is there.
    pub fn colour_image(&mut self, m: &Image) {
        self.frames.colour_image(m, &mut self.counts);
        self.feed_ready();
    }

    /// A depth `sensor_msgs/Image`; its frame is fed if its pose is there.
    pub fn depth_image(&mut self, m: &Image) {
        self.frames.depth_image(m, &mut self.counts);
        self.feed_ready();
    }

    /// Feeds the held frames whose pose is there.
    fn feed_ready(&mut self) {
        if let Some(l) = self.poses.back().map(|p| p.ns) {
            self.feed_held(|f| f <= l);
        }
    }

    /// Feeds the held frames whose stamps pass `due`, in order.
    fn feed_held(&mut self, due: impl Fn(u64) -> bool) {
        while let Some((ns, c, d)) = self.frames.next_due(&due) {
            self.frame(ns, &c, &d);
        }
    }

    /// One paired frame with its pose: detect, place, feed.
    fn frame(&mut self, ns: u64, colour: &Colour, depth: &Depth) {
        let t = self.us(ns);
        // The poses as one slice without a copy (the deque is made contiguous in place).
        let odom = tf::pose_at(self.poses.make_contiguous(), ns);
        let placed = match (self.frames.camera(), self.frames.mount(), odom) {
            (Some(cam), Some(mount), Ok(odom)) => Some((*cam, *mount, odom)),
            (_, None, _) => {
                // The missing link of the static chain, once the camera's frame is known.
                let why = self
                    .frames
                    .mount_error()
                    .unwrap_or("no static transform to the camera yet");
                self.counts.note_skip(why);
                None
            }
            _ => {
                self.counts
                    .note_skip("no odometry around the frame's stamp");
                None
            }
        };
        let Some((cam, mount, odom)) = placed else {
            self.counts.frames_skipped += 1;
            return;
        };
        let (Ok(d), Ok(cam_pose)) = (
            DepthImage::metres(&depth.metres, depth.width, depth.height),
            CameraPose::new(&mount, odom),
        ) else {
            self.counts.frames_skipped += 1;
            self.counts.note_skip("depth or pose unusable");
            return;
        };
        let rgb = Rgb {
            width: colour.width,
            height: colour.height,
            data: &colour.rgb,
        };
        let (found, depth_ok) = match self
            .detector
            .detect(&rgb, &d, &cam, &self.nav.config().depth)
        {
            Ok(f) => {
                self.counts.unmeasured.add(f.unmeasured);
                (f.trunks, true)
            }
            Err(e) => {
                // Fed without depth, not skipped: its reason is the detector's own.
                self.counts.detector_failed += 1;
                self.counts.last_detector_error = Some(e);
                (Vec::new(), false)
            }
        };
        let mut kept = vinepilot_sim::rendered::to_observations(
            &found,
            &cam_pose,
            Instant::from_micros(t),
            self.p.trunk_range_m,
        );
        self.counts.beyond_range += kept.beyond_range;
        self.counts.unmappable += kept.unmappable;
        if kept.observations.len() > FRAME_CAPACITY {
            self.counts.observations_over += (kept.observations.len() - FRAME_CAPACITY) as u64;
            kept.observations.truncate(FRAME_CAPACITY);
        }
        self.counts.frames_fed += 1;
        self.counts.last_frame_ns = ns;
        self.feed(
            t,
            &Event::Observations {
                batch: &kept.observations,
                depth_ok,
            },
        );
    }
}
