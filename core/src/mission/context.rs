//! What the mission's state machine ([`super::machine`], the paper's higher-level control,
//! Section III-A, Fig. 3) takes and works on: its inputs (the operator's and the robot's
//! events and the failsafe arbiter's decisions), the context each handler gets (the time, the
//! robot's pose in the row frame, the `odom → row` correction, the configuration, the trunk
//! table and row, and the step's command queue, reasons and trace), and the trace's nodes. A full queue, reason list or
//! trace drops the newest entry, never panics: the queue counts its overflows, and the
//! capacities are checked at compile time against the most one step can record
//! (`mission/mod.rs`).

#![allow(missing_docs)] // Private module, as `machine`.

use super::failsafe::Action;
use super::types::{Command, Commands, Reason, StateId};
use crate::cluster::TrunkTable;
use crate::config::Config;
use crate::correction::Correction;
use crate::geometry::Pose2;
use crate::row::RowEstimate;
use crate::time::Instant;
use crate::waypoint;

/// A node of the state tree, for traces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Node {
    /// A leaf state.
    State(StateId),
    /// The superstate of everything but `EStopped`.
    Live,
    /// The superstate of the running mission.
    Operational,
}

/// An entry or exit, in the order they happened during one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Trace {
    /// Entered a node.
    Enter(Node),
    /// Left a node.
    Exit(Node),
}

pub use crate::config::{REASON_CAPACITY, TRACE_CAPACITY};

/// The machine's inputs: the operator and robot events, plus the arbiter's decisions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    Tick,
    Observed { depth_ok: bool },
    Pose,
    GoalReached,
    GoalFailed,
    TaskDone,
    TaskFailed,
    Start,
    Pause,
    Resume,
    Reset,
    EStop,
    Failsafe(Action),
}

/// What the handlers work on besides the shared storage.
pub struct Ctx<'a> {
    pub now: Instant,
    /// The robot's pose in the row frame.
    pub robot: Pose2,
    /// `odom → row`: goals go out in `odom`.
    pub correction: &'a Correction,
    pub cfg: &'a Config,
    pub table: &'a mut TrunkTable,
    pub row: &'a mut Option<RowEstimate>,
    pub out: &'a mut Commands,
    pub reasons: &'a mut heapless::Vec<Reason, REASON_CAPACITY>,
    pub trace: &'a mut heapless::Vec<Trace, TRACE_CAPACITY>,
}

impl Ctx<'_> {
    pub(super) fn note(&mut self, r: Reason) {
        // More than REASON_CAPACITY reasons in one step cannot happen (the frame's, the
        // event's, one per failsafe round); a full list keeps the earliest.
        let _ = self.reasons.push(r);
    }
    /// Sends `goal` (made in the row frame) in `odom`.
    pub(super) fn go_to(&mut self, goal: &waypoint::Goal) {
        let g = goal.with_pose(self.correction.pose_to_odom(goal.pose));
        self.emit(Command::GoTo(g));
    }
    pub(super) fn emit(&mut self, c: Command) {
        // A full queue counts the overflow itself; the command is dropped, never a panic.
        let _ = self.out.push(c);
    }
    pub(super) fn enter(&mut self, n: Node) {
        let _ = self.trace.push(Trace::Enter(n));
    }
    pub(super) fn exit(&mut self, n: Node) {
        let _ = self.trace.push(Trace::Exit(n));
    }
}
