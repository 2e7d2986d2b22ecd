//! What one camera frame does to the navigator's landmarks (DESIGN.md steps 5, 5b and 6), in
//! order:
//!
//! 1. the landmark correction ([`crate::correction`]) updates `odom → row` from the frame's
//!    observations against the confirmed trunks;
//! 2. vines left behind are settled, so none is lost silently: a confirmed, still-pending
//!    trunk on the visited row line that lies more than `waypoint.behind_tolerance_m` behind
//!    the robot will never be a target (the row is walked one way), so it is skipped as
//!    [`SkipReason::Passed`]; one on the visited side of the aisle but off the row line, about
//!    to retire, is skipped as [`SkipReason::OffRow`]. Each is reported; at most
//!    [`PASS_PER_STEP`] a step, the rest in the next frames;
//! 3. retirement (both methods): every trunk more than `cluster.retire_behind_m` behind the
//!    robot along the row leaves the table ([`crate::cluster`]), except pending trunks of the
//!    visited side still waiting for step 2 and the mission's current target;
//! 4. the observations, carried into the row frame, go into the trunk table (Algorithm 1),
//!    which holds the target ([`TrunkTable::hold`]; paused or degraded, the one the mission
//!    resumes to: a merge of duplicates never removes it, so its visit or skip lands on its
//!    id); a table full of confirmed trunks is reported once
//!    per episode as [`Reason::TableFull`];
//! 5. the row is re-estimated (eq. (2) / the local refit).
//!
//! Retirement and the passing of vines use the row estimated by the frame before; without a
//! row (searching) nothing retires.

use super::context::REASON_CAPACITY;
use super::types::Reason;
use crate::cluster::{ClusterError, Frontier, SkipReason, Trunk, TrunkId, TrunkTable, Visit};
use crate::config::Config;
use crate::correction::{Correction, Outcome};
use crate::geometry::{Point2, Pose2};
use crate::observation::Observation;
use crate::row::{self, RowEstimate};

/// Most vines one step skips as passed (each is reported with its own `Status`).
pub const PASS_PER_STEP: usize = 1;

/// What a frame did, for the navigator's counters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameResult {
    /// Observations the table refused (non-finite, low score, or a full table).
    pub rejected: u32,
    /// Of those, refused because the table was full of confirmed trunks.
    pub table_full: u32,
    /// What the landmark correction did.
    pub correction: Outcome,
}

/// The navigator's landmark state, borrowed for one frame.
pub struct Landmarks<'a> {
    pub cfg: &'a Config,
    pub table: &'a mut TrunkTable,
    pub correction: &'a mut Correction,
    pub row: &'a mut Option<RowEstimate>,
    pub reasons: &'a mut heapless::Vec<Reason, REASON_CAPACITY>,
}

impl Landmarks<'_> {
    /// Runs steps 1–5 for `batch` (in `odom`), the robot at `robot` (in `odom`), the mission
    /// serving `target`; vines are settled (step 2) only while the mission `runs` (a paused,
    /// degraded, e-stopped or finished mission decides nothing).
    pub fn frame(
        &mut self,
        batch: &[Observation],
        robot: Pose2,
        target: Option<TrunkId>,
        runs: bool,
    ) -> FrameResult {
        let cfg = self.cfg;
        let correction =
            self.correction
                .update(batch, self.table, robot, &cfg.cluster, &cfg.correction);
        let odom_robot = robot.position();
        let robot = self.correction.pose_to_row(robot);
        if let Some(r) = *self.row {
            self.settle_behind(&r, robot, target, runs);
        }
        // A merge of duplicates never removes the target: its visit must land on its id.
        self.table.hold(target);
        let (mut rejected, mut table_full) = (0u32, 0u32);
        for o in batch {
            let mut q = *o;
            q.position = self.correction.to_row(o.position);
            match self.table.observe_from(&q, o.position.distance(odom_robot)) {
                Ok(_) => {}
                Err(e) => {
                    rejected = rejected.saturating_add(1);
                    if e == ClusterError::TableFull {
                        table_full = table_full.saturating_add(1);
                    }
                }
            }
        }
        if let Some(prev) = *self.row {
            *self.row = row::refine(&prev, self.table, robot, &cfg.row)
                .ok()
                .or(Some(prev));
        }
        FrameResult {
            rejected,
            table_full,
            correction,
        }
    }

    /// Steps 2 and 3: skips the vines passed, then retires what lies behind.
    fn settle_behind(
        &mut self,
        r: &RowEstimate,
        robot: Pose2,
        target: Option<TrunkId>,
        runs: bool,
    ) {
        let cfg = self.cfg;
        let line = r.primary;
        let at = line.along(robot.position());
        let back = at - cfg.cluster.retire_behind_m;
        let on_line = |t: &Trunk| line.offset(t.position()).abs() <= cfg.row.inlier_m;
        // Nearer the visited line than the other side (or than half the narrowest aisle).
        let this_side = |t: &Trunk| {
            let own = line.offset(t.position()).abs();
            match &r.opposite {
                Some(o) => own < o.offset(t.position()).abs(),
                None => own < 0.5 * cfg.row.min_row_spacing_m,
            }
        };
        let open =
            |t: &Trunk| t.is_confirmed() && t.visit() == Visit::Pending && Some(t.id()) != target;
        let mut settle: heapless::Vec<(TrunkId, SkipReason), PASS_PER_STEP> = heapless::Vec::new();
        for t in self.table.iter().filter(|t| runs && open(t)) {
            let along = line.along(t.position());
            let why = if on_line(t) && along < at - cfg.waypoint.behind_tolerance_m {
                SkipReason::Passed
            } else if !on_line(t) && this_side(t) && along < back {
                SkipReason::OffRow
            } else {
                continue;
            };
            if settle.push((t.id(), why)).is_err() {
                break;
            }
        }
        for (id, why) in settle {
            // Only skip what can be reported in this step's statuses.
            if self.reasons.is_full() {
                break;
            }
            if self.table.mark_skipped(id, why).is_ok() {
                let _ = self.reasons.push(Reason::Skipped { trunk: id, why });
            }
        }
        let frontier = Frontier {
            point: Point2::new(
                line.origin.x + back * line.dir.0,
                line.origin.y + back * line.dir.1,
            ),
            dir: line.dir,
        };
        // What still waits to be settled stays, and so does the mission's target.
        self.table.retire_behind(frontier, |t| {
            Some(t.id()) == target || (open(t) && (on_line(t) || this_side(t)))
        });
    }
}
