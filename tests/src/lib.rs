//! Shared helpers for the cross-crate tests: a small world of true trunks, a set of symbolic
//! stimuli, and a harness that turns them into [`Event`]s for a real [`Navigator`].
//!
//! The stimuli are what the transition table in `docs/mission.md` is written in. The `Tick>X`
//! stimuli are a single `Tick` arriving just after timeout X, with no other event in between;
//! the test configuration orders the timeouts search (10 s) < goal (20 s) < task (40 s) <
//! sensor (100 s), so each one also passes the ones before it.

pub mod fuzz;
pub mod logs;

use vinepilot_core::config::Config;
use vinepilot_core::mission::{Command, Event, StateId};
use vinepilot_core::{Duration, Instant, Navigator, Observation, Point2, Pose2};

/// A symbolic input of the transition table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stim {
    /// `Tick` 100 ms later.
    Tick,
    /// A `Tick` just after the search timeout.
    TickSearch,
    /// A `Tick` just after the goal timeout.
    TickGoal,
    /// A `Tick` just after the task timeout.
    TickTask,
    /// A `Tick` just after the sensor timeout.
    TickSensor,
    /// A frame with depth that sees every trunk of the world.
    See,
    /// A frame without valid depth (fog).
    Blind,
    /// The same pose again.
    Pose,
    /// The pose 5 m to the side: an odometry jump (the trunks move with the odometry frame, as
    /// they would for a real robot).
    PoseJump,
    /// Locomotion reached the goal (the robot is then at the last goal).
    GoalReached,
    /// Locomotion gave up.
    GoalFailed,
    /// The task finished.
    TaskDone,
    /// The task failed.
    TaskFailed,
    /// Operator start.
    Start,
    /// Operator pause.
    Pause,
    /// Operator resume.
    Resume,
    /// Operator reset.
    Reset,
    /// Emergency stop.
    EStop,
}

impl Stim {
    /// Every stimulus, in table order.
    pub const ALL: [Stim; 18] = [
        Stim::Tick,
        Stim::TickSearch,
        Stim::TickGoal,
        Stim::TickTask,
        Stim::TickSensor,
        Stim::See,
        Stim::Blind,
        Stim::Pose,
        Stim::PoseJump,
        Stim::GoalReached,
        Stim::GoalFailed,
        Stim::TaskDone,
        Stim::TaskFailed,
        Stim::Start,
        Stim::Pause,
        Stim::Resume,
        Stim::Reset,
        Stim::EStop,
    ];

    /// The name used in `docs/mission.md`.
    pub const fn name(self) -> &'static str {
        match self {
            Stim::Tick => "Tick",
            Stim::TickSearch => "Tick>search",
            Stim::TickGoal => "Tick>goal",
            Stim::TickTask => "Tick>task",
            Stim::TickSensor => "Tick>sensor",
            Stim::See => "Observations",
            Stim::Blind => "Observations(no depth)",
            Stim::Pose => "Pose",
            Stim::PoseJump => "Pose(jump)",
            Stim::GoalReached => "GoalReached",
            Stim::GoalFailed => "GoalFailed",
            Stim::TaskDone => "TaskDone",
            Stim::TaskFailed => "TaskFailed",
            Stim::Start => "Start",
            Stim::Pause => "Pause",
            Stim::Resume => "Resume",
            Stim::Reset => "Reset",
            Stim::EStop => "EStop",
        }
    }

    /// The stimulus called `name` in `docs/mission.md`.
    pub fn from_name(name: &str) -> Option<Stim> {
        Stim::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The configuration the table is written for: robust algorithms, timeouts spread apart.
pub fn table_config() -> Config {
    let mut c = Config::robust();
    c.mission.search_timeout = Duration::from_secs(10);
    c.mission.goal_timeout = Duration::from_secs(20);
    c.mission.task_timeout = Duration::from_secs(40);
    c.mission.sensor_timeout = Duration::from_secs(100);
    // The table shows the decision itself; the dwell before it has its own test.
    c.mission.search_dwell = Duration::ZERO;
    // One frame of `See` confirms every trunk, near or far (range weighting has its own tests).
    c.cluster.range_weight_m = f32::MAX;
    c
}

/// A navigator, its clock, and a world of true trunks it can "see".
pub struct Harness {
    /// The navigator under test.
    pub nav: Navigator,
    /// The current time.
    pub now: Instant,
    /// The robot's true pose.
    pub robot: Pose2,
    /// The true trunks.
    pub trunks: Vec<Point2>,
    /// How far the odometry frame has jumped (`PoseJump`): the trunks are seen this far off
    /// their true places, metres.
    pub odom_offset: Point2,
    /// The last goal commanded.
    pub last_goal: Option<Pose2>,
    /// How many of the last `fire`'s commands came from the step before the event itself
    /// (the pose at the goal that precedes `GoalReached`; 0 otherwise).
    pub pre_step_commands: usize,
    /// The state the step before the event ended in (the current state if there was none).
    pub pre_step_state: StateId,
}

impl Harness {
    /// The paper's lab set-up: five trunks 0.8 m apart on a line at y = 1 m, robot at the start
    /// of the row facing along it.
    pub fn paper_row(cfg: Config) -> Self {
        Self::with_trunks(
            cfg,
            (0..5).map(|i| Point2::new(0.8 * i as f32, 1.0)).collect(),
            Pose2::new(-0.6, 0.1, 0.0),
        )
    }

    /// A harness with `trunks`, the robot at `robot`.
    pub fn with_trunks(cfg: Config, trunks: Vec<Point2>, robot: Pose2) -> Self {
        let mut h = Self {
            nav: Navigator::new(cfg).expect("valid config"),
            now: Instant::from_secs(1),
            robot,
            trunks,
            odom_offset: Point2::new(0.0, 0.0),
            last_goal: None,
            pre_step_commands: 0,
            pre_step_state: StateId::Idle,
        };
        h.nav.step(h.now, &Event::Pose(robot));
        h
    }

    /// Fires `s` and returns the commands it produced (for `GoalReached`, also those of the
    /// pose at the goal that precedes it).
    pub fn fire(&mut self, s: Stim) -> Vec<Command> {
        let mut before = Vec::new();
        self.pre_step_state = self.nav.state();
        let m = self.nav.config().mission;
        let late = |d: Duration| d + Duration::from_millis(1);
        let (dt, batch, event): (Duration, Vec<Observation>, Option<Event<'static>>) = match s {
            Stim::Tick => (Duration::from_millis(100), vec![], Some(Event::Tick)),
            Stim::TickSearch => (late(m.search_timeout), vec![], Some(Event::Tick)),
            Stim::TickGoal => (late(m.goal_timeout), vec![], Some(Event::Tick)),
            Stim::TickTask => (late(m.task_timeout), vec![], Some(Event::Tick)),
            Stim::TickSensor => (late(m.sensor_timeout), vec![], Some(Event::Tick)),
            Stim::See => (Duration::from_millis(100), self.see(), None),
            Stim::Blind => (Duration::from_millis(100), vec![], None),
            Stim::Pose => (
                Duration::from_millis(100),
                vec![],
                Some(Event::Pose(self.robot)),
            ),
            Stim::PoseJump => {
                self.robot.y += 5.0;
                self.odom_offset.y += 5.0;
                (
                    Duration::from_millis(100),
                    vec![],
                    Some(Event::Pose(self.robot)),
                )
            }
            Stim::GoalReached => {
                if let Some(g) = self.last_goal {
                    // Walk there at 0.5 m/s: the pose arrives when the robot does.
                    let d = self.robot.position().distance(g.position());
                    self.now = self.now + Duration::from_micros((d / 0.5 * 1e6) as u64);
                    self.robot = g;
                    before = self.nav.step(self.now, &Event::Pose(g)).to_vec();
                    self.pre_step_state = self.nav.state();
                }
                (Duration::from_millis(50), vec![], Some(Event::GoalReached))
            }
            Stim::GoalFailed => (Duration::from_millis(100), vec![], Some(Event::GoalFailed)),
            Stim::TaskDone => (Duration::from_millis(100), vec![], Some(Event::TaskDone)),
            Stim::TaskFailed => (Duration::from_millis(100), vec![], Some(Event::TaskFailed)),
            Stim::Start => (Duration::from_millis(100), vec![], Some(Event::Start)),
            Stim::Pause => (Duration::from_millis(100), vec![], Some(Event::Pause)),
            Stim::Resume => (Duration::from_millis(100), vec![], Some(Event::Resume)),
            Stim::Reset => (Duration::from_millis(100), vec![], Some(Event::Reset)),
            Stim::EStop => (Duration::from_millis(100), vec![], Some(Event::EStop)),
        };
        self.now = self.now + dt;
        self.pre_step_commands = before.len();
        let cmds = before.into_iter().chain(match event {
            Some(e) => self.nav.step(self.now, &e).to_vec(),
            None => {
                let e = Event::Observations {
                    batch: &batch,
                    depth_ok: s == Stim::See,
                };
                self.nav.step(self.now, &e).to_vec()
            }
        });
        let cmds: Vec<Command> = cmds.collect();
        for c in &cmds {
            if let Command::GoTo(g) = c {
                self.last_goal = Some(g.pose);
            }
        }
        cmds
    }

    /// Fires each stimulus in turn; returns the commands of the last.
    pub fn run(&mut self, stims: &[Stim]) -> Vec<Command> {
        let mut last = vec![];
        for s in stims {
            last = self.fire(*s);
        }
        last
    }

    /// The world as a camera frame sees it: every trunk, three times over (three detections a
    /// frame, as if from consecutive images), so one frame confirms a trunk.
    fn see(&self) -> Vec<Observation> {
        let mut v = Vec::new();
        for _ in 0..3 {
            v.extend(self.trunks.iter().map(|p| {
                let (x, y) = (p.x + self.odom_offset.x, p.y + self.odom_offset.y);
                Observation::new(x, y, self.now, 0.9)
            }));
        }
        v
    }

    /// The current state.
    pub fn state(&self) -> StateId {
        self.nav.state()
    }
}

/// The names of `cmds`, joined as in `docs/mission.md` (`-` for none).
pub fn names(cmds: &[Command]) -> String {
    if cmds.is_empty() {
        return "-".into();
    }
    cmds.iter()
        .map(Command::name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Stimuli that bring a fresh [`Harness::paper_row`] (or, for `Selecting`, a robot past the
/// row's end) into `state`.
pub fn path_to(state: StateId) -> (Pose2, &'static [Stim]) {
    let start = Pose2::new(-0.6, 0.1, 0.0);
    match state {
        StateId::Idle => (start, &[]),
        StateId::Searching => (start, &[Stim::Start]),
        StateId::Selecting => (Pose2::new(5.0, 0.1, 0.0), &[Stim::Start, Stim::See]),
        StateId::Approaching => (start, &[Stim::Start, Stim::See]),
        StateId::Working => (start, &[Stim::Start, Stim::See, Stim::GoalReached]),
        StateId::RowComplete => (start, &[Stim::Start, Stim::TickSearch]),
        StateId::Paused => (start, &[Stim::Start, Stim::See, Stim::Pause]),
        StateId::Degraded => (start, &[Stim::Start, Stim::See, Stim::TickSensor]),
        StateId::EStopped => (start, &[Stim::Start, Stim::EStop]),
    }
}

/// A fresh harness brought into `state` (asserted).
pub fn harness_in(state: StateId) -> Harness {
    let (pose, stims) = path_to(state);
    let trunks = (0..5).map(|i| Point2::new(0.8 * i as f32, 1.0)).collect();
    let mut h = Harness::with_trunks(table_config(), trunks, pose);
    h.run(stims);
    assert_eq!(
        h.state(),
        state,
        "path to {state:?} ended in {:?}",
        h.state()
    );
    h
}
