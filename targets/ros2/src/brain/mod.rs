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
//!
//! This module holds the state and turns the navigator's commands into outs; `inputs` turns
//! each message, press and silence into events.

mod inputs;

use crate::frames::Frames;
use crate::params::{GoalMode, Params};
use crate::status::Counts;
use std::collections::VecDeque;
use vinepilot_core::mission::{Command, Event, Reason};
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Config, Instant, Navigator, Pose2};
use vinepilot_rosbag::read::PoseSample;
use vinepilot_sim::EventSink;
use vinepilot_vision::TrunkDetector;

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
                    self.counts.task_trunk = self.nav.trunk_in_odom(id).map(|p| [p.x, p.y]);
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
}
