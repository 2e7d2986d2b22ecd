//! The navigator as a recording feeds it (paper steps 4–5 driven from a bag): every event
//! goes to the `.vplog` recorder too, every command is noted for the report and the Foxglove
//! view, and the stand-ins for what a recording cannot do judge the goals and the tasks: the
//! walking controller's (has the recorded robot arrived? [`Arrival`]) and the arm's (a task
//! takes `task_s`). Both judge from the first stamp after the command that began them, goal
//! before task, as the simulator's devices answer ([`crate::replay`]).

use crate::decisions::Decisions;
use crate::index::{PoseSample, Topics};
use crate::summary::Outcome;
use vinepilot_core::mission::{Command, Event};
use vinepilot_core::{Config, Instant, Navigator};
use vinepilot_sim::EventSink;

/// How a goal's arrival is judged from the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    /// The robot stands (its odometry's twist, or its poses, say it moves less than
    /// [`REST_MPS`] and [`REST_RPS`]) within `reach_m` of the goal: a recording of a robot
    /// that walked to vinepilot's goals (`sim --bag`).
    Rest,
    /// The robot passes the goal: it is ahead of the goal along the goal's heading, within
    /// `reach_m` of its line. For a recording walked without vinepilot (teleoperated).
    Pass,
}

/// Below this speed the robot stands, metres per second.
pub const REST_MPS: f64 = 0.02;
/// Below this turning rate the robot stands, radians per second.
pub const REST_RPS: f64 = 0.02;
/// What `vinepilot bag` runs with.
#[derive(Clone, Debug)]
pub struct Options {
    /// The topics.
    pub topics: Topics,
    /// Colour and depth further apart than this are not a pair, nanoseconds.
    pub pair_tolerance_ns: u64,
    /// How long a task takes, seconds (the arm's stand-in).
    pub task_s: f64,
    /// How arrival is judged.
    pub arrival: Arrival,
    /// How near the goal the robot must be to arrive, metres.
    pub reach_m: f64,
    /// Trunks found farther than this are dropped, metres (as the simulator's `trunk_range_m`).
    pub trunk_range_m: f64,
    /// The navigator's configuration.
    pub config: Config,
}

/// The navigator as the recording feeds it, with the stand-ins for the walking controller
/// and the arm.
pub(crate) struct Feed<'r> {
    pub(crate) nav: Navigator,
    pub(crate) rec: Option<&'r mut dyn EventSink>,
    pub(crate) view: Option<&'r mut Decisions>,
    /// The recording's first pose, nanoseconds since the epoch (time 0).
    pub(crate) t0: u64,
    /// The goal being walked to, and the stamp of the command that sent it (µs).
    pub(crate) goal: Option<(vinepilot_core::waypoint::Goal, u64)>,
    /// The task running, since (µs).
    pub(crate) task: Option<u64>,
    /// The running task's trunk in `odom`, metres.
    pub(crate) task_at: Option<[f32; 2]>,
    pub(crate) out: Outcome,
}

impl Feed<'_> {
    pub(crate) fn feed(&mut self, t_us: u64, e: &Event<'_>) {
        let now = Instant::from_micros(t_us);
        let cmds =
            vinepilot_sim::step_recorded(&mut self.nav, self.rec.as_deref_mut(), now, e).to_vec();
        for c in cmds {
            match c {
                Command::GoTo(g) => {
                    self.goal = Some((g, t_us));
                    self.out.goal(t_us, &g);
                    if let Some(v) = self.view.as_deref_mut() {
                        v.goal(g.pose);
                    }
                }
                Command::Stop => self.goal = None,
                Command::StartTask(id) => {
                    self.task = Some(t_us);
                    self.out.tasks_started += 1;
                    // Where the trunk is in `odom`, for the ground truth's score.
                    self.task_at = self.nav.trunk_in_odom(id).map(|p| [p.x, p.y]);
                }
                Command::AbortTask => self.task = None,
                Command::Status(s) => {
                    self.out.status(t_us, &s);
                    if let Some(v) = self.view.as_deref_mut() {
                        v.status(self.t0 + t_us * 1000, &s);
                    }
                }
                Command::Scan => {}
            }
        }
    }

    /// The walking controller's and the arm's stand-ins, after the stamp `t_us` whose pose is
    /// `now` (`prev` the one before).
    pub(crate) fn progress(
        &mut self,
        t_us: u64,
        now: &PoseSample,
        prev: Option<&PoseSample>,
        o: &Options,
    ) {
        if let Some((g, since)) = self.goal
            && since < t_us
            && arrived(&g, now, prev, o)
        {
            self.goal = None;
            self.feed(t_us, &Event::GoalReached);
        }
        let task_us = (o.task_s * 1e6) as u64;
        if let Some(since) = self.task
            && since < t_us
            && t_us - since >= task_us
        {
            self.task = None;
            self.out.tasks_done += 1;
            if let Some(p) = self.task_at.take() {
                self.out.visit(t_us, p);
            }
            self.feed(t_us, &Event::TaskDone);
        }
    }
}

/// Has the robot at `now` arrived at `g`?
fn arrived(
    g: &vinepilot_core::waypoint::Goal,
    now: &PoseSample,
    prev: Option<&PoseSample>,
    o: &Options,
) -> bool {
    let (dx, dy) = (
        f64::from(now.pose.x - g.pose.x),
        f64::from(now.pose.y - g.pose.y),
    );
    match o.arrival {
        Arrival::Rest => {
            let still = match (now.twist, prev) {
                (Some(t), _) => t[0].hypot(t[1]) <= REST_MPS && t[2].abs() <= REST_RPS,
                (None, Some(p)) if now.ns > p.ns => {
                    let dt = (now.ns - p.ns) as f64 / 1e9;
                    let v = f64::from(now.pose.x - p.pose.x)
                        .hypot(f64::from(now.pose.y - p.pose.y))
                        / dt;
                    let w = f64::from(vinepilot_core::geometry::wrap_angle(
                        now.pose.yaw - p.pose.yaw,
                    ))
                    .abs()
                        / dt;
                    v <= REST_MPS && w <= REST_RPS
                }
                _ => false,
            };
            still && dx.hypot(dy) <= o.reach_m
        }
        Arrival::Pass => {
            let (c, s) = (f64::from(g.pose.yaw).cos(), f64::from(g.pose.yaw).sin());
            dx * c + dy * s >= 0.0 && (-dx * s + dy * c).abs() <= o.reach_m
        }
    }
}
