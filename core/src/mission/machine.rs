//! The mission as a hierarchical state machine (statig 0.4): the paper's "higher level
//! control" (Section III-A, Fig. 3), with the failsafes of DESIGN.md.
//!
//! ```text
//! Top
//! ├── live                      EStop → EStopped (Stop first); Reset → Idle
//! │   ├── Idle                  Start → Searching
//! │   ├── operational           Pause → Paused; SensorLost → Degraded; OdometryJump → Searching
//! │   │   ├── Searching         a row is found → the next target (Approaching / Selecting)
//! │   │   ├── Selecting         walk ahead to look; a target → Approaching; none → RowComplete
//! │   │   ├── Approaching{t,r}  reached → Working; failed / timeout → retry, then skip t
//! │   │   └── Working{t}        done → visited; failed / timeout → skipped; then the next target
//! │   ├── RowComplete           Start → Searching (the next row)
//! │   ├── Paused                Resume → where it was (history)
//! │   └── Degraded              a frame with depth → where it was (history)
//! └── EStopped                  latched; only Reset leaves it
//! ```
//!
//! Handlers are pure functions of the shared storage ([`Mission`]: timers, resume history),
//! the state-local data (target trunk, retry count) and the context ([`Ctx`]: the time, the
//! robot pose, the configuration, the trunk table and row, and the output queue). Effects are
//! commands written into the queue; entry and exit actions also append to a trace, which the
//! path tests read. Resuming after a pause or sensor loss uses the history pattern: the
//! `after_transition` hook remembers the last operational leaf state, and re-entering it
//! re-issues its goal or task.
//!
//! The inputs and the context are defined in [`super::context`]. This module is longer than
//! the project's 400 lines: statig builds the `State` enum from one `impl` block, so every
//! state's handlers, entries and exits sit in that one block (about 400 lines), and the shared
//! storage and the helpers the handlers call (selecting, skipping, retrying, issuing a goal)
//! are kept beside it.
#![allow(missing_docs)] // Private module; the macro-generated State/Superstate are not exported.

use super::context::{Ctx, Input, Node};
use super::failsafe::{Action, Timers};
use super::types::{Command, Reason, StateId};
use crate::cluster::{SkipReason, TrunkId, Visit};
use crate::geometry::Point2;
use crate::row;
use crate::time::Instant;
use crate::waypoint;
use statig::prelude::*;

/// Shared storage: the timers the failsafe arbiter watches, and the resume history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mission {
    history: Option<State>,
    search_since: Option<Instant>,
    goal_since: Option<Instant>,
    task_since: Option<Instant>,
    /// Where the current goal's trunk was, in `odom`, when the goal was sent.
    goal_trunk_at: Point2,
    task_open: bool,
}

impl Mission {
    pub const fn new() -> Self {
        Self {
            history: None,
            search_since: None,
            goal_since: None,
            task_since: None,
            goal_trunk_at: Point2::new(0.0, 0.0),
            task_open: false,
        }
    }

    /// The timers for the arbiter; `active` says whether sensor loss matters in `state`: while
    /// the robot searches or walks. In `Working` it stands still and the tool has its own
    /// sensing, so fog waits until the task is over.
    pub fn timers(&self, state: StateId) -> Timers {
        Timers {
            active: matches!(
                state,
                StateId::Searching | StateId::Selecting | StateId::Approaching
            ),
            search_since: self.search_since,
            goal_since: self.goal_since,
            task_since: self.task_since,
        }
    }
}

impl State {
    /// The trunk the mission is approaching or working at.
    pub fn target(&self) -> Option<TrunkId> {
        match self {
            State::Approaching { target, .. } | State::Working { target } => Some(*target),
            _ => None,
        }
    }

    pub fn id(&self) -> StateId {
        match self {
            State::Idle {} => StateId::Idle,
            State::Searching {} => StateId::Searching,
            State::Selecting { .. } => StateId::Selecting,
            State::Approaching { .. } => StateId::Approaching,
            State::Working { .. } => StateId::Working,
            State::RowComplete {} => StateId::RowComplete,
            State::Paused {} => StateId::Paused,
            State::Degraded {} => StateId::Degraded,
            State::EStopped {} => StateId::EStopped,
        }
    }
}

#[state_machine(
    initial = "State::idle()",
    state(derive(Debug, Clone, Copy, PartialEq)),
    superstate(derive(Debug)),
    after_transition = "Self::after_transition"
)]
impl Mission {
    // ---- live: everything but EStopped -------------------------------------------------
    #[superstate(entry_action = "enter_live", exit_action = "exit_live")]
    fn live(context: &mut Ctx<'_>, event: &Input) -> Outcome<State> {
        match event {
            Input::EStop => {
                // Stop before anything an exit action may add (e.g. AbortTask).
                context.emit(Command::Stop);
                context.note(Reason::EStop);
                Transition(State::e_stopped())
            }
            Input::Reset => Transition(State::idle()),
            _ => Handled,
        }
    }

    #[action]
    fn enter_live(context: &mut Ctx<'_>) {
        context.enter(Node::Live);
    }

    #[action]
    fn exit_live(context: &mut Ctx<'_>) {
        context.exit(Node::Live);
    }

    #[state(
        superstate = "live",
        entry_action = "enter_idle",
        exit_action = "exit_idle"
    )]
    fn idle(event: &Input) -> Outcome<State> {
        match event {
            Input::Start => Transition(State::searching()),
            _ => Super,
        }
    }

    #[action]
    fn enter_idle(context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Idle));
        // Reset from a running mission must not leave the robot walking.
        context.emit(Command::Stop);
    }

    #[action]
    fn exit_idle(context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Idle));
    }

    // ---- operational: the running mission ----------------------------------------------
    #[superstate(
        superstate = "live",
        entry_action = "enter_operational",
        exit_action = "exit_operational"
    )]
    fn operational(context: &mut Ctx<'_>, event: &Input) -> Outcome<State> {
        match event {
            Input::Pause => {
                context.note(Reason::OperatorPause);
                Transition(State::paused())
            }
            Input::Failsafe(Action::SensorLost) => {
                context.note(Reason::SensorLost);
                Transition(State::degraded())
            }
            Input::Failsafe(Action::OdometryJump) => {
                context.emit(Command::Stop);
                context.note(Reason::OdometryJump);
                Transition(State::searching())
            }
            Input::Start | Input::Resume => Handled,
            _ => Super,
        }
    }

    #[action]
    fn enter_operational(context: &mut Ctx<'_>) {
        context.enter(Node::Operational);
    }

    #[action]
    fn exit_operational(context: &mut Ctx<'_>) {
        context.exit(Node::Operational);
    }

    #[state(
        superstate = "operational",
        entry_action = "enter_searching",
        exit_action = "exit_searching"
    )]
    fn searching(&mut self, context: &mut Ctx<'_>, event: &Input) -> Outcome<State> {
        match event {
            // Look for at least `search_dwell` before deciding, so both sides are seen.
            Input::Observed { .. }
                if self.search_since.is_some_and(|t| {
                    context.now.saturating_since(t) < context.cfg.mission.search_dwell
                }) =>
            {
                Handled
            }
            Input::Observed { .. } => {
                match row::estimate(context.table, context.robot, &context.cfg.row) {
                    Ok(r) => {
                        *context.row = Some(r);
                        Self::select(context)
                    }
                    Err(_) => Handled,
                }
            }
            Input::Failsafe(Action::SearchTimeout) => {
                context.note(Reason::NoRowFound);
                Transition(State::row_complete())
            }
            _ => Super,
        }
    }

    #[action]
    fn enter_searching(&mut self, context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Searching));
        self.search_since = Some(context.now);
        *context.row = None;
        if context.cfg.mission.scan_on_search {
            context.emit(Command::Scan);
        }
    }

    #[action]
    fn exit_searching(&mut self, context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Searching));
        self.search_since = None;
    }

    #[state(
        superstate = "operational",
        entry_action = "enter_selecting",
        exit_action = "exit_selecting"
    )]
    fn selecting(&mut self, attempts: &u8, context: &mut Ctx<'_>, event: &Input) -> Outcome<State> {
        match event {
            Input::Observed { .. } | Input::Tick if context.row.is_none() => Self::select(context),
            Input::Observed { .. } => match Self::target(context) {
                Some(t) => Transition(State::approaching(t, 0)),
                None => Handled,
            },
            Input::GoalReached | Input::GoalFailed | Input::Failsafe(Action::GoalTimeout) => {
                match Self::target(context) {
                    Some(t) => Transition(State::approaching(t, 0)),
                    None if attempts.saturating_add(1)
                        < context.cfg.mission.walk_ahead_attempts =>
                    {
                        Transition(State::selecting(attempts.saturating_add(1)))
                    }
                    None => {
                        context.note(Reason::RowDone);
                        Transition(State::row_complete())
                    }
                }
            }
            _ => Super,
        }
    }

    #[action]
    fn enter_selecting(&mut self, context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Selecting));
        self.goal_since = Some(context.now);
        let goal = waypoint::walk_ahead(
            context.robot,
            context.row.as_ref(),
            context.cfg.mission.walk_ahead_m,
        );
        context.go_to(&goal);
    }

    #[action]
    fn exit_selecting(&mut self, context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Selecting));
        self.goal_since = None;
    }

    #[state(
        superstate = "operational",
        entry_action = "enter_approaching",
        exit_action = "exit_approaching"
    )]
    fn approaching(
        &mut self,
        target: &TrunkId,
        retries: &u8,
        context: &mut Ctx<'_>,
        event: &Input,
    ) -> Outcome<State> {
        let trunk = context.table.get(*target);
        let at = trunk.map(|t| t.position());
        // Merged with a duplicate already visited or skipped, the target carries that mark
        // (the held target survives the merge, `TrunkTable::hold`): the vine is done.
        let settled = trunk.is_some_and(|t| t.visit() != Visit::Pending);
        match (event, at) {
            // Resumed after the row was dropped (odometry jump): search again.
            (Input::Observed { .. } | Input::Tick, _) if context.row.is_none() => {
                Self::select(context)
            }
            (
                Input::Observed { .. }
                | Input::GoalReached
                | Input::GoalFailed
                | Input::Failsafe(Action::GoalTimeout),
                _,
            ) if settled => Self::select(context),
            (Input::GoalReached, Some(_)) => Transition(State::working(*target)),
            (Input::GoalReached | Input::Observed { .. }, None) => Self::select(context),
            (Input::GoalFailed, _) => {
                self.retry_or_skip(*target, *retries, SkipReason::GoalFailed, context)
            }
            (Input::Failsafe(Action::GoalTimeout), _) => {
                self.retry_or_skip(*target, *retries, SkipReason::GoalTimeout, context)
            }
            (Input::Observed { .. }, Some(p)) => {
                // Re-issue the goal when the trunk's estimate has moved, in `odom`: a new
                // estimate or a new correction.
                let p = context.correction.to_odom(p);
                if p.distance(self.goal_trunk_at) > context.cfg.mission.retarget_m {
                    self.issue_goal(*target, context);
                }
                Handled
            }
            _ => Super,
        }
    }

    #[action]
    fn enter_approaching(&mut self, target: &TrunkId, context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Approaching));
        self.goal_since = Some(context.now);
        self.issue_goal(*target, context);
    }

    #[action]
    fn exit_approaching(&mut self, context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Approaching));
        self.goal_since = None;
    }

    #[state(
        superstate = "operational",
        entry_action = "enter_working",
        exit_action = "exit_working"
    )]
    fn working(
        &mut self,
        target: &TrunkId,
        context: &mut Ctx<'_>,
        event: &Input,
    ) -> Outcome<State> {
        match event {
            Input::TaskDone => {
                self.task_open = false;
                // The table holds the target (`TrunkTable::hold`, also while paused or
                // degraded): no merge removes it, a confirmed trunk is never evicted and
                // retirement keeps it, so this lands.
                if context.table.mark_visited(*target).is_err() {
                    error!("visited trunk {} is not in the table", target.0);
                }
                Self::select(context)
            }
            Input::TaskFailed => {
                self.task_open = false;
                Self::skip(*target, SkipReason::TaskFailed, context);
                Self::select(context)
            }
            Input::Failsafe(Action::TaskTimeout) => {
                // The exit action aborts the still-open task.
                Self::skip(*target, SkipReason::TaskTimeout, context);
                Self::select(context)
            }
            Input::Observed { .. } => Handled,
            _ => Super,
        }
    }

    #[action]
    fn enter_working(&mut self, target: &TrunkId, context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Working));
        self.task_since = Some(context.now);
        self.task_open = true;
        context.emit(Command::StartTask(*target));
    }

    #[action]
    fn exit_working(&mut self, context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Working));
        self.task_since = None;
        if core::mem::take(&mut self.task_open) {
            context.emit(Command::AbortTask);
        }
    }

    // ---- the rest of live ----------------------------------------------------------------
    #[state(
        superstate = "live",
        entry_action = "enter_row_complete",
        exit_action = "exit_row_complete"
    )]
    fn row_complete(event: &Input) -> Outcome<State> {
        match event {
            Input::Start => Transition(State::searching()),
            _ => Super,
        }
    }

    #[action]
    fn enter_row_complete(context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::RowComplete));
        context.emit(Command::Stop);
    }

    #[action]
    fn exit_row_complete(context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::RowComplete));
    }

    #[state(
        superstate = "live",
        entry_action = "enter_paused",
        exit_action = "exit_paused"
    )]
    fn paused(&mut self, event: &Input) -> Outcome<State> {
        match event {
            Input::Resume => Transition(self.history.unwrap_or(State::searching())),
            Input::Pause | Input::Start | Input::Failsafe(_) => Handled,
            _ => Super,
        }
    }

    #[action]
    fn enter_paused(context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Paused));
        context.emit(Command::Stop);
    }

    #[action]
    fn exit_paused(context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Paused));
    }

    #[state(
        superstate = "live",
        entry_action = "enter_degraded",
        exit_action = "exit_degraded"
    )]
    fn degraded(&mut self, context: &mut Ctx<'_>, event: &Input) -> Outcome<State> {
        match event {
            Input::Observed { depth_ok: true } => {
                Transition(self.history.unwrap_or(State::searching()))
            }
            Input::Pause => {
                context.note(Reason::OperatorPause);
                Transition(State::paused())
            }
            Input::Start | Input::Resume | Input::Failsafe(_) => Handled,
            _ => Super,
        }
    }

    #[action]
    fn enter_degraded(context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::Degraded));
        context.emit(Command::Stop);
    }

    #[action]
    fn exit_degraded(context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::Degraded));
    }

    // ---- EStopped: outside live, latched -------------------------------------------------
    #[state(entry_action = "enter_e_stopped", exit_action = "exit_e_stopped")]
    fn e_stopped(context: &mut Ctx<'_>, event: &Input) -> Outcome<State> {
        match event {
            Input::EStop => {
                context.emit(Command::Stop);
                Handled
            }
            Input::Reset => Transition(State::idle()),
            _ => Handled,
        }
    }

    #[action]
    fn enter_e_stopped(context: &mut Ctx<'_>) {
        context.enter(Node::State(StateId::EStopped));
    }

    #[action]
    fn exit_e_stopped(context: &mut Ctx<'_>) {
        context.exit(Node::State(StateId::EStopped));
    }
}

impl Mission {
    /// The target of the state `Paused` / `Degraded` resume to (and of the state the machine
    /// is in while approaching or working), if that state has one.
    pub(super) fn resume_target(&self) -> Option<TrunkId> {
        self.history.as_ref().and_then(State::target)
    }

    /// Remembers the last operational leaf state for `Paused` / `Degraded` to resume.
    fn after_transition(&mut self, _source: &State, target: &State, _context: &mut Ctx<'_>) {
        if matches!(
            target.id(),
            StateId::Searching | StateId::Selecting | StateId::Approaching | StateId::Working
        ) {
            self.history = Some(*target);
        } else if matches!(
            target.id(),
            StateId::Idle | StateId::RowComplete | StateId::EStopped
        ) {
            self.history = None;
        }
    }

    /// The next target on the current row, if any.
    fn target(context: &Ctx<'_>) -> Option<TrunkId> {
        let row = context.row.as_ref()?;
        waypoint::next_target(context.table, row, context.robot, context.cfg)
    }

    /// The paper's "the control will choose the closest grapevine as its next target": approach
    /// it, or walk ahead to look for one; without a row, search again.
    fn select(context: &mut Ctx<'_>) -> Outcome<State> {
        if context.row.is_none() {
            return Transition(State::searching());
        }
        match Self::target(context) {
            Some(t) => Transition(State::approaching(t, 0)),
            None => Transition(State::selecting(0)),
        }
    }

    fn skip(target: TrunkId, why: SkipReason, context: &mut Ctx<'_>) {
        // Lands as `mark_visited` does (the target is held); the skip is reported either way.
        if context.table.mark_skipped(target, why).is_err() {
            error!("skipped trunk {} is not in the table", target.0);
        }
        context.note(Reason::Skipped { trunk: target, why });
    }

    /// A failed or late goal: re-issue it (re-entering `Approaching`), or skip the trunk.
    fn retry_or_skip(
        &mut self,
        target: TrunkId,
        retries: u8,
        why: SkipReason,
        context: &mut Ctx<'_>,
    ) -> Outcome<State> {
        if retries < context.cfg.mission.goal_retries {
            Transition(State::approaching(target, retries.saturating_add(1)))
        } else {
            Self::skip(target, why, context);
            context.emit(Command::Stop);
            Self::select(context)
        }
    }

    /// Emits the goal abreast of `target`; with no row or no such trunk, emits nothing (the
    /// next event re-selects).
    fn issue_goal(&mut self, target: TrunkId, context: &mut Ctx<'_>) {
        let Some(row) = context.row.as_ref() else {
            return;
        };
        if let (Ok(goal), Some(t)) = (
            waypoint::goal_for(context.table, target, row, context.cfg),
            context.table.get(target),
        ) {
            self.goal_trunk_at = context.correction.to_odom(t.position());
            context.go_to(&goal);
        }
    }
}
