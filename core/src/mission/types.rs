//! What goes into the mission and what comes out: [`Event`]s, [`Command`]s with their bounded
//! queue, and [`Status`] reports.

use crate::cluster::{SkipReason, TrunkId};
use crate::config::COMMAND_CAPACITY;
use crate::geometry::Pose2;
use crate::observation::Observation;
use crate::waypoint::Goal;

/// An input to [`super::Navigator::step`]. Every event comes with the time it happened at
/// (the `now` argument); nothing in the mission reads a clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event<'a> {
    /// Time passed (drives timeouts); send at the control rate, e.g. 10–50 Hz.
    Tick,
    /// One camera frame's trunk observations in `odom`. `depth_ok` says whether the frame had
    /// usable depth at all: a frame in fog has none, a frame at the row's end may have depth
    /// but no trunk. An empty batch with `depth_ok` is a healthy frame that saw nothing.
    Observations {
        /// The frame's observations (may be empty).
        batch: &'a [Observation],
        /// The frame had valid depth.
        depth_ok: bool,
    },
    /// The robot's pose in `odom` (from odometry / the state estimator).
    Pose(Pose2),
    /// Locomotion reached the current goal.
    GoalReached,
    /// Locomotion gave up on the current goal.
    GoalFailed,
    /// The tool finished its task.
    TaskDone,
    /// The tool failed its task.
    TaskFailed,
    /// Operator: start (or restart after `RowComplete`) the mission.
    Start,
    /// Operator: pause; the robot stops and the mission waits.
    Pause,
    /// Operator: resume where the mission paused.
    Resume,
    /// Operator: back to `Idle` (also the only way out of `EStopped`).
    Reset,
    /// Emergency stop: always wins; latched until `Reset`.
    EStop,
}

/// Which state the mission is in (a flat name for reports, tables and tests).
#[derive(
    serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StateId {
    /// Waiting for `Start`.
    Idle,
    /// The initial search: collecting observations until the row is determined.
    Searching,
    /// No target known: walking ahead along the row to look for more vines.
    Selecting,
    /// Walking to the goal abreast of a trunk.
    Approaching,
    /// At the trunk, the task running.
    Working,
    /// Done with the row (or no row found).
    RowComplete,
    /// Operator pause; resumes where it was.
    Paused,
    /// Sensors lost; resumes where it was when they return.
    Degraded,
    /// Emergency stop, latched until `Reset`.
    EStopped,
}

impl StateId {
    /// Every state, in declaration order.
    pub const ALL: [StateId; 9] = [
        StateId::Idle,
        StateId::Searching,
        StateId::Selecting,
        StateId::Approaching,
        StateId::Working,
        StateId::RowComplete,
        StateId::Paused,
        StateId::Degraded,
        StateId::EStopped,
    ];

    /// The state's name as written in `docs/mission.md`.
    pub const fn name(self) -> &'static str {
        match self {
            StateId::Idle => "Idle",
            StateId::Searching => "Searching",
            StateId::Selecting => "Selecting",
            StateId::Approaching => "Approaching",
            StateId::Working => "Working",
            StateId::RowComplete => "RowComplete",
            StateId::Paused => "Paused",
            StateId::Degraded => "Degraded",
            StateId::EStopped => "EStopped",
        }
    }
}

/// Why the mission did what it did (carried by [`Status`]).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Reason {
    /// A trunk was skipped.
    Skipped {
        /// The trunk.
        trunk: TrunkId,
        /// Why.
        why: SkipReason,
    },
    /// No frame with valid depth for `sensor_timeout`.
    SensorLost,
    /// The pose jumped more than the odometry-jump bound; the row is searched again.
    OdometryJump,
    /// The initial search timed out without a row.
    NoRowFound,
    /// No vine left in the row after the walks ahead.
    RowDone,
    /// The trunk table is full of confirmed trunks and refused observations: new trunks go
    /// unseen until trunks retire (reported when an episode starts; counted in the
    /// navigator's stats).
    TableFull {
        /// Observations of the frame that were refused.
        refused: u16,
    },
    /// Emergency stop.
    EStop,
    /// Operator pause.
    OperatorPause,
}

/// A mission report: the state, the visit counters, and the latest reason.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Status {
    /// The state entered.
    pub state: StateId,
    /// Confirmed trunks visited.
    pub visited: u16,
    /// Confirmed trunks skipped (with a reason each).
    pub skipped: u16,
    /// Confirmed trunks still pending.
    pub pending: u16,
    /// The latest reason, if this state change had one.
    pub reason: Option<Reason>,
}

/// An output of the mission, for the robot's drivers.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Command {
    /// Walk to this goal (replaces any previous goal).
    GoTo(Goal),
    /// Stop walking and stand.
    Stop,
    /// Start the task on this trunk.
    StartTask(TrunkId),
    /// Abort the running task.
    AbortTask,
    /// Look around for trunks (turn the body or the camera), at the start of a search.
    Scan,
    /// A report of the mission's state; emitted on every state change.
    Status(Status),
}

impl Command {
    /// The command's name as written in `docs/mission.md`.
    pub const fn name(&self) -> &'static str {
        match self {
            Command::GoTo(_) => "GoTo",
            Command::Stop => "Stop",
            Command::StartTask(_) => "StartTask",
            Command::AbortTask => "AbortTask",
            Command::Scan => "Scan",
            Command::Status(_) => "Status",
        }
    }
}

/// The command queue was full; the command was dropped and counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct QueueFull;

/// The bounded queue one step's commands are written into ([`COMMAND_CAPACITY`]).
#[derive(Clone, Debug, Default)]
pub struct Commands {
    items: heapless::Vec<Command, COMMAND_CAPACITY>,
    overflows: u32,
}

impl Commands {
    /// An empty queue.
    pub const fn new() -> Self {
        Self {
            items: heapless::Vec::new(),
            overflows: 0,
        }
    }
    /// Appends `c`; when full, drops it, counts it, and says so.
    pub fn push(&mut self, c: Command) -> Result<(), QueueFull> {
        self.items.push(c).map_err(|_| {
            self.overflows = self.overflows.saturating_add(1);
            QueueFull
        })
    }
    /// The queued commands, oldest first.
    pub fn as_slice(&self) -> &[Command] {
        &self.items
    }
    /// Keeps only the commands for which `keep` is true, in order.
    pub fn retain(&mut self, keep: impl FnMut(&Command) -> bool) {
        self.items.retain(keep);
    }
    /// Empties the queue (the overflow count stays).
    pub fn clear(&mut self) {
        self.items.clear();
    }
    /// Commands dropped because the queue was full, over the queue's life.
    pub const fn overflows(&self) -> u32 {
        self.overflows
    }
}
