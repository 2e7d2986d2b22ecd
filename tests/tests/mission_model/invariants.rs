//! The model check's invariants ([`super`], whose module doc numbers them) and the
//! bookkeeping they are checked against: what one random sequence has seen so far (the
//! outstanding goal and task, each confirmed trunk's visit and place, and the true trunks
//! done with, retired after that, and given goals). One method a group of invariants.

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use std::collections::{BTreeMap, BTreeSet};
use vinepilot_core::Point2;
use vinepilot_core::cluster::{SkipReason, Visit};
use vinepilot_core::mission::{Command, Reason, StateId};
use vinepilot_core::row::RowEstimate;
use vinepilot_tests::{Harness, Stim};

/// One step, as the checks see it.
pub struct Step<'a> {
    pub stim: Stim,
    pub cmds: &'a [Command],
    /// The states before and after the step.
    pub before: StateId,
    pub after: StateId,
    /// Where in `cmds` the event itself took effect: after the commands of the step before it
    /// (the pose at the goal that precedes `GoalReached`).
    pub event_at: usize,
    /// The row estimate before the step.
    pub row_before: Option<RowEstimate>,
    /// Trunks merged and retired before the step (the table's running counts).
    pub gone_before: (u32, u32),
    /// The step, its commands and the sequence, for a failure's message.
    pub at: &'a dyn Fn() -> String,
}

/// What one sequence has seen so far.
#[derive(Default)]
pub struct Books {
    goal_out: bool,
    task_out: bool,
    /// Per confirmed table trunk: its visit and its place in `odom` at the last step.
    visits: BTreeMap<u32, Visit>,
    where_is: BTreeMap<u32, Point2>,
    /// Per true trunk: done with (a table trunk of it visited or skipped), retired after that,
    /// and which table trunk got its goals.
    done: BTreeSet<usize>,
    retired_done: BTreeSet<usize>,
    goal_trunk: BTreeMap<usize, u32>,
    /// Skips for a vine passed, reported so far.
    pub passed: u64,
}

impl Books {
    /// Forgets which true trunks were done with, retired and given goals: a new row began, or
    /// an undetected odometry jump left the navigator unable to know the trunks it sees.
    pub fn forget_truth(&mut self) {
        self.done.clear();
        self.retired_done.clear();
        self.goal_trunk.clear();
    }

    /// Invariants 2, 5 (which trunks the step's `Status`es report skipped: returned), 6, 8
    /// (the goals) and 9, over the step's commands in order.
    pub fn commands(&mut self, h: &Harness, s: &Step) -> Result<BTreeSet<u32>, TestCaseError> {
        let at = s.at;
        let mut reported = BTreeSet::new();
        for k in 0..=s.cmds.len() {
            if k == s.event_at {
                match s.stim {
                    Stim::GoalReached | Stim::GoalFailed => self.goal_out = false,
                    Stim::TaskDone | Stim::TaskFailed => self.task_out = false,
                    _ => {}
                }
            }
            let Some(c) = s.cmds.get(k) else { break };
            match c {
                Command::GoTo(g) => {
                    prop_assert!(!self.task_out, "GoTo while a task is running: {}", at());
                    self.goal_out = true;
                    if let Some(id) = g.trunk
                        && let Some(w) = h.nav.trunk_in_odom(id).and_then(|p| truth_of(h, p))
                    {
                        self.one_goal_trunk(w, id.0, at)?;
                    }
                }
                Command::StartTask(_) => {
                    prop_assert!(
                        !self.goal_out,
                        "StartTask while a goal is outstanding: {}",
                        at()
                    );
                    prop_assert!(!self.task_out, "a second task: {}", at());
                    self.task_out = true;
                }
                Command::Stop => self.goal_out = false,
                Command::AbortTask => self.task_out = false,
                Command::Status(st) => {
                    let step_end = if k < s.event_at {
                        h.pre_step_state
                    } else {
                        s.after
                    };
                    prop_assert_eq!(st.state, step_end, "{}", at());
                    if let Some(Reason::Skipped { trunk, why }) = st.reason {
                        reported.insert(trunk.0);
                        if why == SkipReason::Passed {
                            self.passed += 1;
                        }
                    }
                    if st.reason == Some(Reason::RowDone) {
                        row_done_with_none_ahead(h, s)?;
                    }
                }
                Command::Scan => {}
            }
        }
        Ok(reported)
    }

    /// Invariant 8 for a goal of table trunk `id` at true trunk `w`: one table trunk per true
    /// trunk, and no goal for one done with.
    fn one_goal_trunk(
        &mut self,
        w: usize,
        id: u32,
        at: &dyn Fn() -> String,
    ) -> Result<(), TestCaseError> {
        prop_assert!(
            !self.done.contains(&w),
            "a goal for true trunk {w}, done with: {}",
            at()
        );
        let first = *self.goal_trunk.entry(w).or_insert(id);
        prop_assert_eq!(
            first,
            id,
            "true trunk {} is the goal of two trunks: {}",
            w,
            at()
        );
        Ok(())
    }

    /// Invariants 4, 5 (every skip among `reported`) and 8 (retired done, never pending
    /// again) over the table after the step; then books its trunks for the next step.
    pub fn table(
        &mut self,
        h: &Harness,
        s: &Step,
        reported: &BTreeSet<u32>,
    ) -> Result<(), TestCaseError> {
        let at = s.at;
        let table = h.nav.table();
        let mut vanished = Vec::new();
        for (id, old) in &self.visits {
            let Some(t) = table.iter().find(|t| t.id().0 == *id) else {
                vanished.push((*id, *old));
                continue;
            };
            let new = t.visit();
            if *old != Visit::Pending {
                prop_assert_eq!(new, *old, "T{} went from {:?} back: {}", id, old, at());
            }
            if *old == Visit::Pending && matches!(new, Visit::Skipped(_)) {
                prop_assert!(
                    reported.contains(id),
                    "T{id} skipped without a Status: {}",
                    at()
                );
            }
        }
        for t in table.confirmed() {
            if let Visit::Skipped(_) = t.visit()
                && !self.visits.contains_key(&t.id().0)
            {
                prop_assert!(
                    reported.contains(&t.id().0),
                    "T{} skipped without a Status: {}",
                    t.id(),
                    at()
                );
            }
            self.visits.insert(t.id().0, t.visit());
            self.where_is
                .insert(t.id().0, h.nav.correction().to_odom(t.position()));
        }
        for (id, old) in vanished {
            // Skipped (and reported) in this step, then retired in it.
            let old = if reported.contains(&id) {
                Visit::Skipped(SkipReason::Passed)
            } else {
                old
            };
            self.vanished(h, s, id, old)?;
        }
        for t in table.confirmed() {
            let Some(w) = truth_of(h, h.nav.correction().to_odom(t.position())) else {
                continue;
            };
            if t.visit() == Visit::Pending {
                prop_assert!(
                    !self.retired_done.contains(&w),
                    "true trunk {w} retired done and came back as pending {}: {}",
                    t.id(),
                    at()
                );
            } else {
                self.done.insert(w);
            }
        }
        Ok(())
    }

    /// Invariant 4 for confirmed trunk `id` (last seen as `old`), gone from the table in this
    /// step: merged or retired, and a pending one only off the visited row line; one done with
    /// is booked as retired done (invariant 8).
    fn vanished(
        &mut self,
        h: &Harness,
        s: &Step,
        id: u32,
        old: Visit,
    ) -> Result<(), TestCaseError> {
        let at = s.at;
        self.visits.remove(&id);
        let table = h.nav.table();
        let merged = table.stats().merged > s.gone_before.0;
        prop_assert!(
            merged || table.retired().stats().retired > s.gone_before.1,
            "confirmed trunk T{id} vanished, neither merged nor retired: {}",
            at()
        );
        let Some(p) = self.where_is.remove(&id) else {
            return Ok(());
        };
        if merged {
            return Ok(());
        }
        if old == Visit::Pending
            && let Some(r) = s.row_before
        {
            let q = h.nav.correction().to_row(p);
            prop_assert!(
                r.primary.offset(q).abs() > h.nav.config().row.inlier_m,
                "T{id} retired pending on the row line: {}",
                at()
            );
        }
        if old != Visit::Pending
            && let Some(w) = truth_of(h, p)
        {
            self.retired_done.insert(w);
        }
        Ok(())
    }
}

/// Invariants 1 and 3: no goal or task in a step that ends stopped, nothing but `Stop` while
/// e-stopped, and `Stop` first after `EStop`.
pub fn stopped(s: &Step) -> Result<(), TestCaseError> {
    let at = s.at;
    if matches!(
        s.after,
        StateId::EStopped | StateId::Paused | StateId::Degraded
    ) {
        prop_assert!(
            !s.cmds
                .iter()
                .any(|c| matches!(c, Command::GoTo(_) | Command::StartTask(_))),
            "a goal or task while stopped: {}",
            at()
        );
    }
    if s.before == StateId::EStopped && s.after == StateId::EStopped {
        prop_assert!(
            s.cmds.iter().all(|c| *c == Command::Stop),
            "e-stop is latched: {}",
            at()
        );
    }
    if s.stim == Stim::EStop {
        prop_assert_eq!(s.cmds.first(), Some(&Command::Stop), "{}", at());
    }
    Ok(())
}

/// Invariant 9, at a `RowDone`: no confirmed trunk on the row line ahead of the robot is
/// pending.
fn row_done_with_none_ahead(h: &Harness, s: &Step) -> Result<(), TestCaseError> {
    let Some(r) = h.nav.row().copied().or(s.row_before) else {
        return Ok(());
    };
    let cfg = h.nav.config();
    let at_robot = r.primary.along(h.nav.robot_in_row().position());
    let left = h.nav.table().confirmed().find(|t| {
        t.visit() == Visit::Pending
            && r.primary.offset(t.position()).abs() <= cfg.row.inlier_m
            && r.primary.along(t.position()) >= at_robot - cfg.waypoint.behind_tolerance_m
    });
    prop_assert!(
        left.is_none(),
        "RowDone with {:?} pending ahead: {}",
        left,
        (s.at)()
    );
    Ok(())
}

/// The true trunk (of the harness's world) of a point `p` of `odom`, if one lies within
/// the table's gate radius of it.
fn truth_of(h: &Harness, p: Point2) -> Option<usize> {
    let world = Point2::new(p.x - h.odom_offset.x, p.y - h.odom_offset.y);
    let gate_m = h.nav.config().cluster.gate_radius_m;
    h.trunks
        .iter()
        .enumerate()
        .map(|(i, q)| (i, q.distance(world)))
        .filter(|(_, d)| *d <= gate_m)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}
