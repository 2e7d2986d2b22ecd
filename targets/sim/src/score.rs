//! Scoring a trial against the ground truth: every target vine visited, skipped with a
//! reason, or left; each goal's waypoint, arrival and yaw error; goals that match no vine
//! (false waypoints). The navigator's trunks are carried into the world frame with its
//! `odom → row` correction and the robot's true-versus-odometry pose.

use crate::pose::{SimPose, odom_to_world};
use crate::scenario::FaultKind;
use crate::walker::Walker;
use crate::world::Truth;
use std::collections::{BTreeMap, BTreeSet};
use vinepilot_core::cluster::{SkipReason, Visit};
use vinepilot_core::mission::{Reason, StateId};
use vinepilot_core::waypoint::Goal;
use vinepilot_core::{Navigator, Point2};
use vinepilot_hal::fault::FaultCounts;

/// One generated goal and how good it was.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalRecord {
    /// The trunk it serves.
    pub trunk: u32,
    /// The goal, in the world frame.
    pub goal: SimPose,
    /// The true vine it was matched to (index into the truth), if any within the gate.
    pub vine: Option<usize>,
}

/// What a trial produced.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The world.
    pub truth: Truth,
    /// Every goal issued for a trunk (the first per trunk).
    pub goals: Vec<GoalRecord>,
    /// Per target vine: visited?, skip reason, waypoint error (m), arrival error (m), yaw error (rad).
    pub vines: Vec<VineResult>,
    /// Waypoints (trunk goals) that matched no real vine.
    pub false_waypoints: u32,
    /// The state the trial ended in.
    pub final_state: StateId,
    /// The faults that fired, with the time (s).
    pub faults: Vec<(FaultKind, f64)>,
    /// The reasons the navigator reported, in order.
    pub reasons: Vec<String>,
    /// The robot's true and estimated paths (x, y), sampled every 0.5 s.
    pub path_true: Vec<(f64, f64)>,
    /// The estimated path, in the world frame at the start (odometry).
    pub path_odom: Vec<(f64, f64)>,
    /// Observations (x, y) in `odom`, sampled.
    pub observations: Vec<(f64, f64)>,
    /// Confirmed trunks at the end: (x, y, spread m, visit).
    pub trunks: Vec<(f64, f64, f64, Visit)>,
    /// The final row line: origin and direction.
    pub row: Option<((f64, f64), (f64, f64))>,
    /// Simulated seconds.
    pub sim_s: f64,
    /// The last status the navigator reported.
    pub last_status: Option<vinepilot_core::mission::Status>,
    /// The robot stood still at the end (no goal, no task).
    pub stopped: bool,
    /// What the segmenter found (the `render` detector only).
    pub render: Option<crate::rendered::RenderStats>,
    /// The navigator's counters at the end (refused observations, a full table, jumps).
    pub navigator: vinepilot_core::mission::NavigatorStats,
    /// The landmark correction's counters at the end (tracked, searched, recovered, refused).
    pub correction: vinepilot_core::correction::CorrectionStats,
    /// What hal's sensor injectors did (`None` when the scenario has no `[sensor_faults]`).
    pub injected: Option<Injected>,
}

/// What hal's sensor injectors did over a trial.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Injected {
    /// Per trunk observation of the camera.
    pub camera: FaultCounts,
    /// Per odometry pose.
    pub odometry: FaultCounts,
}

impl Trial {
    /// A trial in `truth` that has not run yet: nothing recorded, in `Idle`.
    pub fn empty(truth: Truth) -> Self {
        Self {
            truth,
            goals: Vec::new(),
            vines: Vec::new(),
            false_waypoints: 0,
            final_state: StateId::Idle,
            faults: Vec::new(),
            reasons: Vec::new(),
            path_true: Vec::new(),
            path_odom: Vec::new(),
            observations: Vec::new(),
            trunks: Vec::new(),
            row: None,
            sim_s: 0.0,
            last_status: None,
            stopped: false,
            render: None,
            navigator: Default::default(),
            correction: Default::default(),
            injected: None,
        }
    }
}

/// The result for one target vine.
#[derive(Clone, Debug, PartialEq)]
pub struct VineResult {
    /// Index into the truth.
    pub vine: usize,
    /// A trunk matched to it was visited.
    pub visited: bool,
    /// Why it was skipped, if it was.
    pub skip: Option<SkipReason>,
    /// Generated goal vs the ideal goal from the true vine, metres.
    pub waypoint_error_m: Option<f64>,
    /// True robot position at the task vs the ideal goal, metres.
    pub arrival_error_m: Option<f64>,
    /// Goal heading vs the true row heading, radians.
    pub yaw_error_rad: Option<f64>,
    /// The mission declared this vine's row done (`RowDone`; not `NoRowFound`, not stopped
    /// before the end): an unvisited vine without a skip reason was then lost silently.
    pub row_done: bool,
}

/// What the trial recorded for scoring, by trunk id.
#[derive(Default)]
pub(crate) struct Ledger {
    /// The first goal made for each trunk.
    pub goal_of: BTreeMap<u32, GoalRecord>,
    /// The true arrival error when each trunk's task started, metres.
    pub arrival: BTreeMap<u32, f64>,
    /// Trunks whose task finished.
    pub visited: BTreeSet<u32>,
    /// Trunks skipped, with the reason.
    pub skipped: BTreeMap<u32, SkipReason>,
    /// Every confirmed trunk as last seen: world position and spread, metres (trunks retire
    /// from the table as the robot walks on).
    pub seen: BTreeMap<u32, (f64, f64, f64)>,
    /// How each aisle's row ended, in order (`RowDone` or `NoRowFound`).
    pub row_ends: Vec<Reason>,
}

impl Ledger {
    /// Records the first goal made for a trunk, in the world frame, with the real vine its
    /// trunk stands for (the one nearest the trunk's place, within `gate_m`).
    pub(crate) fn note_goal(
        &mut self,
        g: &Goal,
        nav: &Navigator,
        walker: &Walker,
        truth: &Truth,
        gate_m: f64,
    ) {
        let Some(id) = g.trunk else { return };
        let (truth_pose, odom) = (walker.truth, walker.odom);
        let at = odom_to_world((g.pose.x as f64, g.pose.y as f64), truth_pose, odom);
        let yaw = g.pose.yaw as f64 + (truth_pose.yaw_rad - odom.yaw_rad);
        // A goal's trunk is in the table when the goal is made; were it not, the goal would
        // be matched to no vine rather than to the one nearest a made-up point.
        let vine = nav.trunk_in_odom(id).and_then(|trunk| {
            let tw = odom_to_world((trunk.x as f64, trunk.y as f64), truth_pose, odom);
            nearest_target(truth, tw, gate_m)
        });
        self.goal_of.entry(id.0).or_insert(GoalRecord {
            trunk: id.0,
            goal: SimPose::new(at.0, at.1, yaw),
            vine,
        });
    }

    /// Records the true arrival error when `trunk`'s task starts with the robot truly at `at`
    /// (against the ideal goal at the arm's offset `offset_d_m` from its vine).
    pub(crate) fn note_arrival(&mut self, trunk: u32, at: SimPose, truth: &Truth, offset_d_m: f64) {
        if let Some(r) = self.goal_of.get(&trunk)
            && let Some(v) = r.vine
            && let Some(vine) = truth.things.get(v)
        {
            let ideal = truth.ideal_goal(vine, offset_d_m);
            self.arrival
                .entry(trunk)
                .or_insert((at.x_m - ideal.x_m).hypot(at.y_m - ideal.y_m));
        }
    }

    /// Records what a reported reason says for scoring: a skip, or how a row ended.
    pub(crate) fn note_reason(&mut self, r: Reason) {
        if let Reason::Skipped { trunk, why } = r {
            self.skipped.insert(trunk.0, why);
        }
        if matches!(r, Reason::RowDone | Reason::NoRowFound) {
            self.row_ends.push(r);
        }
    }
}

/// Scores the finished trial into `out`: the trunks, the row line, the goals and every target
/// vine. `gate_and_d` are the association gate and the arm's offset `d`, metres.
pub(crate) fn score(
    rec: &Ledger,
    truth: &Truth,
    nav: &Navigator,
    walker: &Walker,
    gate_and_d: (f64, f64),
    out: &mut Trial,
) {
    let (gate, offset_d) = gate_and_d;
    let Ledger {
        goal_of,
        arrival,
        visited,
        skipped,
        seen,
        row_ends,
    } = rec;
    // Score: every target vine, by the trunks matched to it.
    let visit_of = |id: u32| {
        if visited.contains(&id) {
            Visit::Visited
        } else if let Some(why) = skipped.get(&id) {
            Visit::Skipped(*why)
        } else {
            Visit::Pending
        }
    };
    for (id, &(x, y, spread)) in seen {
        out.trunks.push((x, y, spread, visit_of(*id)));
    }
    if let Some(r) = nav.row() {
        let c = nav.correction();
        let o = c.to_odom(r.primary.origin);
        let o = odom_to_world((o.x as f64, o.y as f64), walker.truth, walker.odom);
        let (dx, dy) = (
            r.primary.dir.0 as f64 + r.primary.origin.x as f64,
            r.primary.dir.1 as f64 + r.primary.origin.y as f64,
        );
        let tip = c.to_odom(Point2::new(dx as f32, dy as f32));
        let tip = odom_to_world((tip.x as f64, tip.y as f64), walker.truth, walker.odom);
        out.row = Some((o, (tip.0 - o.0, tip.1 - o.1)));
    }
    out.false_waypoints = goal_of.values().filter(|g| g.vine.is_none()).count() as u32;
    out.goals = goal_of.values().cloned().collect();
    // The vine each trunk skipped without ever being a goal stands for (the first such trunk,
    // by id, names the vine's reason): once per trunk, not once per vine and trunk.
    let mut passed: BTreeMap<usize, SkipReason> = BTreeMap::new();
    for (id, why) in skipped.iter().filter(|(id, _)| !goal_of.contains_key(id)) {
        if let Some(&(x, y, _)) = seen.get(id)
            && let Some(v) = nearest_target(truth, (x, y), gate)
        {
            passed.entry(v).or_insert(*why);
        }
    }
    for (vi, vine) in truth.targets() {
        let ideal = truth.ideal_goal(vine, offset_d);
        let mut res = VineResult {
            vine: vi,
            visited: false,
            skip: None,
            waypoint_error_m: None,
            arrival_error_m: None,
            yaw_error_rad: None,
            row_done: truth
                .aisles
                .iter()
                .position(|a| Some(a.row) == vine.row)
                .and_then(|i| row_ends.get(i))
                == Some(&Reason::RowDone),
        };
        for g in goal_of.values().filter(|g| g.vine == Some(vi)) {
            res.waypoint_error_m
                .get_or_insert((g.goal.x_m - ideal.x_m).hypot(g.goal.y_m - ideal.y_m));
            res.yaw_error_rad.get_or_insert(
                (vinepilot_core::geometry::wrap_angle((g.goal.yaw_rad - ideal.yaw_rad) as f32)
                    as f64)
                    .abs(),
            );
            match visit_of(g.trunk) {
                Visit::Visited => {
                    res.visited = true;
                    res.arrival_error_m = arrival.get(&g.trunk).copied();
                }
                Visit::Skipped(why) => res.skip = Some(why),
                Visit::Pending => {}
            }
        }
        // A trunk skipped without ever being a goal (a vine passed) still names its vine.
        if res.skip.is_none() {
            res.skip = passed.get(&vi).copied();
        }
        if res.visited {
            res.skip = None;
        }
        out.vines.push(res);
    }
}

/// Records every confirmed trunk of the navigator's table in the world frame (its latest
/// position and spread), so trunks that retire later are still drawn and scored.
pub(crate) fn note_trunks(
    nav: &Navigator,
    walker: &Walker,
    seen: &mut BTreeMap<u32, (f64, f64, f64)>,
) {
    let c = nav.correction();
    for tr in nav.table().confirmed() {
        let p = c.to_odom(tr.position());
        let w = odom_to_world((p.x as f64, p.y as f64), walker.truth, walker.odom);
        seen.insert(tr.id().0, (w.0, w.1, tr.spread_m() as f64));
    }
}

/// The target vine nearest to world point `p` within `gate` metres.
pub(crate) fn nearest_target(truth: &Truth, p: (f64, f64), gate: f64) -> Option<usize> {
    truth
        .targets()
        .map(|(i, v)| (i, (v.x - p.0).hypot(v.y - p.1)))
        .filter(|(_, d)| *d <= gate)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// A reason as a short string for reports.
pub fn describe(r: Reason) -> String {
    match r {
        Reason::Skipped { trunk, why } => format!("skipped {trunk}: {why:?}"),
        other => format!("{other:?}"),
    }
}
