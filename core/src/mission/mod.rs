//! The mission: the paper's higher-level control (Section III-A, Fig. 3) as a typed
//! hierarchical state machine, driven by one entry point, [`Navigator::step`].
//!
//! Search → determine the row → approach the closest unvisited trunk → pause for the task and
//! refresh the detections → the next closest → until no trunk is left in the row; with the
//! failsafes the paper did not have: sensor loss (fog: stop, wait, resume), goal and task
//! timeouts with retries and skips, odometry jumps, and a latched e-stop.
//!
//! [`Navigator`] owns everything: the configuration, the trunk table ([`crate::cluster`]), the
//! row estimate ([`crate::row`]), the failsafe arbiter ([`failsafe`]) and the statig machine
//! (`machine`, the state tree is drawn in its module doc and in `docs/mission.md`). One call of
//! `step(now, event)`:
//!
//! 1. feeds the data: a camera frame into the landmarks (`frame.rs`: the landmark correction,
//!    the passing and retirement of trunks behind the robot, the trunk table, the row
//!    re-estimate); a pose into the odometry-jump check (a jump is folded into the
//!    `odom → row` correction, and the row is dropped);
//! 2. hands the event to the machine;
//! 3. asks the arbiter for the most severe pending failsafe action and hands that over too,
//!    again while that changes the state (at most three rounds);
//! 4. keeps the step's net effect: a step that ends in `Paused`, `Degraded` or `EStopped`
//!    drops any `GoTo` or `StartTask` it made before it stopped;
//! 5. appends a [`Command::Status`] if the state changed or a reason was recorded (a skip, a
//!    fault), and returns the step's commands.
//!
//! **Frames.** The trunk table, the row and the targets live in the *row frame*: `odom`
//! corrected by the trunks ([`crate::correction`]; the identity until a correction or a
//! detected jump moves it). Observations and poses arrive in `odom` and are carried into it;
//! goals are carried back, so every [`Command::GoTo`] is in `odom`, where the walking
//! controller works.
//!
//! Time is the `now` argument, never read; a `now` earlier than the previous step's is treated
//! as the previous one and counted. Commands go into a queue of [`COMMAND_CAPACITY`]; no step
//! emits more than ten, and an overflow is counted, never a panic. No allocation anywhere.

mod context;
pub mod failsafe;
mod frame;
mod machine;
mod types;

pub use context::{Node, REASON_CAPACITY, TRACE_CAPACITY, Trace};
pub use frame::PASS_PER_STEP;
pub use types::{Command, Commands, Event, QueueFull, Reason, StateId, Status};

use crate::cluster::{TrunkId, TrunkTable, Visit};
use crate::config::{COMMAND_CAPACITY, Config, ConfigError};
use crate::correction::{Correction, Outcome};
use crate::geometry::{Point2, Pose2};
use crate::row::RowEstimate;
use crate::time::Instant;
use context::{Ctx, Input};
use failsafe::Failsafe;
use frame::Landmarks;
use machine::Mission;
use statig::blocking::{IntoStateMachineExt, StateMachine};

/// Counters of a navigator's life.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NavigatorStats {
    /// Calls of [`Navigator::step`].
    pub steps: u32,
    /// Observations the trunk table refused (non-finite, scored below `min_quality`, or the
    /// table full of confirmed trunks).
    pub observations_rejected: u32,
    /// Of those, refused because the table was full of confirmed trunks (each episode is
    /// reported by a `Status` with [`Reason::TableFull`]).
    pub table_full: u32,
    /// Poses refused for being non-finite.
    pub poses_rejected: u32,
    /// Steps whose `now` was earlier than the previous step's.
    pub time_regressions: u32,
    /// Odometry jumps detected.
    pub odometry_jumps: u32,
    /// Commands dropped because the queue was full.
    pub queue_overflows: u32,
}

/// Most failsafe decisions one step acts on (each must change the state to be followed by
/// another).
const FAILSAFE_ROUNDS: usize = 3;

/// The navigation core as one deterministic object: configuration and events in, commands
/// out.
pub struct Navigator {
    cfg: Config,
    table: TrunkTable,
    correction: Correction,
    row: Option<RowEstimate>,
    robot: Pose2,
    /// The previous frame had observations refused for a full table (a `TableFull` episode
    /// is reported once, when it starts).
    full_episode: bool,
    /// What the landmark correction did with the last frame.
    last_correction: Outcome,
    last_now: Instant,
    failsafe: Failsafe,
    machine: StateMachine<Mission>,
    out: Commands,
    reasons: heapless::Vec<Reason, REASON_CAPACITY>,
    trace: heapless::Vec<Trace, TRACE_CAPACITY>,
    stats: NavigatorStats,
}

impl Navigator {
    /// A navigator in `Idle`, with `cfg` validated.
    pub fn new(cfg: Config) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let mut nav = Self {
            cfg,
            table: TrunkTable::new(cfg.cluster),
            correction: Correction::new(),
            row: None,
            robot: Pose2::default(),
            full_episode: false,
            last_correction: Outcome::TooFew,
            last_now: Instant::ZERO,
            failsafe: Failsafe::new(),
            machine: Mission::new().state_machine(),
            out: Commands::new(),
            reasons: heapless::Vec::new(),
            trace: heapless::Vec::new(),
            stats: NavigatorStats::default(),
        };
        nav.with_machine(Instant::ZERO, |machine, ctx| machine.init_with_context(ctx));
        nav.out.clear();
        nav.trace.clear();
        Ok(nav)
    }

    /// Processes one event that happened at `now` and returns the commands it produced.
    pub fn step(&mut self, now: Instant, event: &Event<'_>) -> &[Command] {
        self.stats.steps = self.stats.steps.saturating_add(1);
        if now < self.last_now {
            self.stats.time_regressions = self.stats.time_regressions.saturating_add(1);
        }
        let now = now.max(self.last_now);
        self.last_now = now;
        self.out.clear();
        self.trace.clear();
        self.reasons.clear();
        let before = self.state();

        let input = match *event {
            Event::Tick => Some(Input::Tick),
            Event::Observations { batch, depth_ok } => {
                self.failsafe.frame(now, depth_ok);
                self.frame(batch);
                Some(Input::Observed { depth_ok })
            }
            Event::Pose(p) => self.pose(now, p),
            Event::GoalReached => Some(Input::GoalReached),
            Event::GoalFailed => Some(Input::GoalFailed),
            Event::TaskDone => Some(Input::TaskDone),
            Event::TaskFailed => Some(Input::TaskFailed),
            Event::Start => {
                if matches!(before, StateId::Idle | StateId::RowComplete) {
                    self.failsafe.arm(now);
                }
                if before == StateId::RowComplete {
                    // A new row, which may run the other way: what was done is in the last.
                    self.table.forget_retired();
                }
                Some(Input::Start)
            }
            Event::Pause => Some(Input::Pause),
            Event::Resume => Some(Input::Resume),
            Event::Reset => Some(Input::Reset),
            Event::EStop => Some(Input::EStop),
        };
        if let Some(input) = input {
            self.dispatch(now, input);
        }
        // The arbiter's decisions, until the state settles (a state entered during this step is
        // checked at once; at most FAILSAFE_ROUNDS rounds).
        for _ in 0..FAILSAFE_ROUNDS {
            let state = self.state();
            let timers = self.machine.inner().timers(state);
            let Some(action) = self.failsafe.decide(now, &timers, &self.cfg.mission) else {
                break;
            };
            self.dispatch(now, Input::Failsafe(action));
            if self.state() == state {
                break;
            }
        }
        let after = self.state();
        // Commands are the step's net effect: a step that ends stopped (paused, degraded,
        // e-stopped) does not send a goal or a task it made earlier in the same step.
        if matches!(
            after,
            StateId::Paused | StateId::Degraded | StateId::EStopped
        ) {
            self.out
                .retain(|c| !matches!(c, Command::GoTo(_) | Command::StartTask(_)));
        }
        // Every state change and every reason (a skip, a fault) is reported: one Status per
        // reason, or one without a reason for a plain state change.
        if self.reasons.is_empty() {
            if after != before {
                let status = self.status(after, None);
                let _ = self.out.push(Command::Status(status));
            }
        } else {
            for i in 0..self.reasons.len() {
                let status = self.status(after, self.reasons.get(i).copied());
                let _ = self.out.push(Command::Status(status));
            }
        }
        self.stats.queue_overflows = self.out.overflows();
        self.out.as_slice()
    }

    /// One camera frame into the landmarks; a full table is reported when an episode starts.
    fn frame(&mut self, batch: &[crate::Observation]) {
        // Paused or degraded, the target is the one the mission resumes to: kept all the same.
        let target = self
            .machine
            .state()
            .target()
            .or_else(|| self.machine.inner().resume_target());
        let runs = matches!(
            self.state(),
            StateId::Searching | StateId::Selecting | StateId::Approaching | StateId::Working
        );
        let result = Landmarks {
            cfg: &self.cfg,
            table: &mut self.table,
            correction: &mut self.correction,
            row: &mut self.row,
            reasons: &mut self.reasons,
        }
        .frame(batch, self.robot, target, runs);
        self.last_correction = result.correction;
        let s = &mut self.stats;
        s.observations_rejected = s.observations_rejected.saturating_add(result.rejected);
        s.table_full = s.table_full.saturating_add(result.table_full);
        if result.table_full == 0 {
            self.full_episode = false;
        } else if !self.full_episode {
            let refused = u16::try_from(result.table_full).unwrap_or(u16::MAX);
            // The frame is the step's first source of reasons and notes at most PASS_PER_STEP,
            // so there is room; were there not, the next frame would report it.
            self.full_episode = self.reasons.push(Reason::TableFull { refused }).is_ok();
        }
    }

    fn pose(&mut self, now: Instant, p: Pose2) -> Option<Input> {
        if !p.is_finite() {
            self.stats.poses_rejected = self.stats.poses_rejected.saturating_add(1);
            return None;
        }
        if let Some(jump) = self.failsafe.pose(now, p, &self.cfg.mission) {
            self.stats.odometry_jumps = self.stats.odometry_jumps.saturating_add(1);
            // The odometry frame moved under the robot: the correction takes the jump back, so
            // the trunks stay where they are in the row frame; the row is dropped, and the
            // mission searches for it again.
            self.correction.absorb_jump(jump.from, jump.to);
            self.row = None;
        }
        self.robot = p;
        Some(Input::Pose)
    }

    fn dispatch(&mut self, now: Instant, input: Input) {
        self.with_machine(now, |machine, ctx| machine.handle_with_context(&input, ctx));
    }

    /// Runs `f` on the machine with a context borrowing the navigator's data at time `now`.
    fn with_machine(
        &mut self,
        now: Instant,
        f: impl FnOnce(&mut StateMachine<Mission>, &mut Ctx<'_>),
    ) {
        let Self {
            machine,
            cfg,
            table,
            correction,
            row,
            robot,
            out,
            reasons,
            trace,
            ..
        } = self;
        let mut ctx = Ctx {
            now,
            robot: correction.pose_to_row(*robot),
            correction,
            cfg,
            table,
            row,
            out,
            reasons,
            trace,
        };
        f(machine, &mut ctx);
    }

    fn status(&self, state: StateId, reason: Option<Reason>) -> Status {
        let gone = self.table.retired().stats();
        let (mut visited, mut skipped, mut pending) = (
            u16::try_from(gone.visited).unwrap_or(u16::MAX),
            u16::try_from(gone.skipped).unwrap_or(u16::MAX),
            0u16,
        );
        for t in self.table.confirmed() {
            let c = match t.visit() {
                Visit::Visited => &mut visited,
                Visit::Skipped(_) => &mut skipped,
                Visit::Pending => &mut pending,
            };
            *c = c.saturating_add(1);
        }
        Status {
            state,
            visited,
            skipped,
            pending,
            reason,
        }
    }

    /// The current state.
    pub fn state(&self) -> StateId {
        self.machine.state().id()
    }
    /// The trunk table (positions in the row frame).
    pub fn table(&self) -> &TrunkTable {
        &self.table
    }
    /// The `odom → row` correction: [`Correction::to_odom`] carries a trunk of
    /// [`Navigator::table`] into `odom`.
    pub fn correction(&self) -> &Correction {
        &self.correction
    }
    /// Where trunk `id` of [`Navigator::table`] lies in `odom`, metres (its row-frame
    /// position carried through [`Navigator::correction`]); `None` if the table holds no such
    /// trunk. This is the point a [`Command::StartTask`] names for the arm.
    pub fn trunk_in_odom(&self, id: TrunkId) -> Option<Point2> {
        self.table
            .get(id)
            .map(|t| self.correction.to_odom(t.position()))
    }
    /// The current row estimate (row frame).
    pub fn row(&self) -> Option<&RowEstimate> {
        self.row.as_ref()
    }
    /// The latest accepted robot pose, in `odom`.
    pub fn robot(&self) -> Pose2 {
        self.robot
    }
    /// What the landmark correction did with the last camera frame.
    pub fn last_correction(&self) -> Outcome {
        self.last_correction
    }
    /// The latest accepted robot pose, in the row frame.
    pub fn robot_in_row(&self) -> Pose2 {
        self.correction.pose_to_row(self.robot)
    }
    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }
    /// Life counters.
    pub fn stats(&self) -> NavigatorStats {
        self.stats
    }
    /// The entries and exits of the last step, in order.
    pub fn trace(&self) -> &[Trace] {
        &self.trace
    }
    /// The reasons recorded in the last step, in order.
    pub fn last_reasons(&self) -> &[Reason] {
        &self.reasons
    }
}

/// `COMMAND_CAPACITY` must hold the most commands one step can emit: Stop, AbortTask, GoTo,
/// Scan, and a Status per reason.
const _: () = assert!(COMMAND_CAPACITY >= 4 + REASON_CAPACITY);
/// The frame's reasons (passes and a full table) leave room for the event's and the failsafe
/// rounds'.
const _: () = assert!(REASON_CAPACITY >= PASS_PER_STEP + 1 + 1 + FAILSAFE_ROUNDS);
