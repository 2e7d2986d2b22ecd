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
//! 1. feeds the data: observations into the trunk table and the row re-estimate, poses into
//!    the odometry-jump check (a jump remaps the table by the jump and drops the row);
//! 2. hands the event to the machine;
//! 3. asks the arbiter for the most severe pending failsafe action and hands that over too,
//!    again while that changes the state (at most three rounds);
//! 4. keeps the step's net effect: a step that ends in `Paused`, `Degraded` or `EStopped`
//!    drops any `GoTo` or `StartTask` it made before it stopped;
//! 5. appends a [`Command::Status`] if the state changed or a reason was recorded (a skip, a
//!    fault), and returns the step's commands.
//!
//! Time is the `now` argument, never read; a `now` earlier than the previous step's is treated
//! as the previous one and counted. Commands go into a queue of [`COMMAND_CAPACITY`]; no step
//! emits more than five, and an overflow is counted, never a panic. No allocation anywhere.

pub mod failsafe;
mod machine;
mod types;

pub use machine::{Node, REASON_CAPACITY, TRACE_CAPACITY, Trace};
pub use types::{Command, Commands, Event, QueueFull, Reason, StateId, Status};

use crate::cluster::{TrunkTable, Visit};
use crate::config::{COMMAND_CAPACITY, Config, ConfigError};
use crate::geometry::{Point2, Pose2};
use crate::row::{self, RowEstimate};
use crate::time::Instant;
use failsafe::Failsafe;
use machine::{Ctx, Input, Mission};
use statig::blocking::{IntoStateMachineExt, StateMachine};

/// Counters of a navigator's life.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NavigatorStats {
    /// Calls of [`Navigator::step`].
    pub steps: u32,
    /// Observations the trunk table refused (non-finite, or the table full of confirmed trunks).
    pub observations_rejected: u32,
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
    row: Option<RowEstimate>,
    robot: Pose2,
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
            row: None,
            robot: Pose2::default(),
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
                for o in batch {
                    if self.table.observe(o).is_err() {
                        self.stats.observations_rejected =
                            self.stats.observations_rejected.saturating_add(1);
                    }
                }
                if let Some(prev) = self.row {
                    self.row = row::refine(&prev, &self.table, self.robot, &self.cfg.row)
                        .ok()
                        .or(Some(prev));
                }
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

    fn pose(&mut self, now: Instant, p: Pose2) -> Option<Input> {
        if !p.is_finite() {
            self.stats.poses_rejected = self.stats.poses_rejected.saturating_add(1);
            return None;
        }
        if let Some(jump) = self.failsafe.pose(now, p, &self.cfg.mission) {
            self.stats.odometry_jumps = self.stats.odometry_jumps.saturating_add(1);
            // The odometry frame moved under the robot: carry the trunks along (p_new = T_to ·
            // T_from⁻¹ · p_old) and drop the row, which the mission searches for again.
            let (dyaw, from, to) = (jump.to.yaw - jump.from.yaw, jump.from, jump.to);
            let (c, s) = (libm::cosf(dyaw), libm::sinf(dyaw));
            self.table.remap(|q| {
                let (dx, dy) = (q.x - from.x, q.y - from.y);
                Point2::new(to.x + c * dx - s * dy, to.y + s * dx + c * dy)
            });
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
            row,
            robot,
            out,
            reasons,
            trace,
            ..
        } = self;
        let mut ctx = Ctx {
            now,
            robot: *robot,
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
        let (mut visited, mut skipped, mut pending) = (0u16, 0u16, 0u16);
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
    /// The trunk table.
    pub fn table(&self) -> &TrunkTable {
        &self.table
    }
    /// The current row estimate.
    pub fn row(&self) -> Option<&RowEstimate> {
        self.row.as_ref()
    }
    /// The latest accepted robot pose.
    pub fn robot(&self) -> Pose2 {
        self.robot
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
