//! Model check of the mission: random event sequences (proptest, 100,000 by default; set
//! `VINEPILOT_MODEL_CASES` to change) against the real `Navigator`, with invariants checked
//! after every step:
//!
//! 1. never a `GoTo` or `StartTask` in a step that ends `EStopped`, `Paused` or `Degraded`, and
//!    nothing but `Stop` while e-stopped;
//! 2. at most one outstanding goal and one outstanding task: no `StartTask` while a goal is
//!    outstanding or a task is running, no `GoTo` while a task is running;
//! 3. after `EStop`, the step's first command is `Stop`;
//! 4. a visited or skipped trunk never becomes pending again; a confirmed trunk leaves the
//!    table only by a merge or by retirement, and a pending one retires only off the visited
//!    row line (what the robot was meant to visit is visited or skipped with a reason first);
//! 5. every skip is reported in the same step by a `Status` naming the trunk and the reason;
//! 6. every `Status` names the state the step ended in;
//! 7. the command queue never overflows; and no sequence panics;
//! 8. retirement: a true trunk whose table trunk was done with and retired never comes back
//!    as a pending trunk (until `Start` begins a new row), and no true trunk is the goal of two
//!    table trunks, nor a goal after it was done with;
//! 9. no `RowDone` while a confirmed trunk on the row line ahead of the robot is pending.
//!
//! The configuration retires trunks 1 m behind the robot (instead of 6 m), so the worlds of a
//! few metres exercise retirement. Invariant 8 holds for odometry jumps the navigator detects;
//! an undetected 5 m jump (after a long quiet spell, it passes for walking) is beyond what the
//! landmark correction searches, and the bookkeeping of 8 starts afresh after one.
use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, TestCaseError, TestRunner};
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use vinepilot_core::cluster::{SkipReason, Visit};
use vinepilot_core::mission::{Command, Reason, StateId};
use vinepilot_core::{Config, Point2, Pose2};
use vinepilot_tests::{Harness, Stim, table_config};

/// Stimuli, weighted so that missions make progress as well as get interrupted.
fn stim() -> impl Strategy<Value = Stim> {
    prop_oneof![
        6 => Just(Stim::See),
        4 => Just(Stim::Tick),
        5 => Just(Stim::GoalReached),
        4 => Just(Stim::TaskDone),
        2 => Just(Stim::Start),
        1 => Just(Stim::TickSearch),
        1 => Just(Stim::TickGoal),
        1 => Just(Stim::TickTask),
        1 => Just(Stim::TickSensor),
        1 => Just(Stim::Blind),
        1 => Just(Stim::Pose),
        1 => Just(Stim::PoseJump),
        2 => Just(Stim::GoalFailed),
        1 => Just(Stim::TaskFailed),
        1 => Just(Stim::Pause),
        1 => Just(Stim::Resume),
        1 => Just(Stim::Reset),
        1 => Just(Stim::EStop),
    ]
}

/// Five worlds: the paper's row, both sides of an aisle, a row with a post near the start, the
/// paper's row with the robot already past its end (no target ahead: `Selecting`), and a
/// longer two-sided row that trunks retire from.
fn world(kind: u8) -> (Vec<Point2>, Pose2) {
    let row = |y: f32, n: usize| (0..n).map(move |i| Point2::new(0.8 * i as f32, y));
    let start = Pose2::new(-0.6, 0.1, 0.0);
    match kind % 5 {
        0 => (row(1.0, 5).collect(), start),
        1 => (row(1.0, 6).chain(row(-1.5, 6)).collect(), start),
        2 => (row(1.0, 5).chain([Point2::new(0.3, 0.55)]).collect(), start),
        3 => (row(1.0, 5).collect(), Pose2::new(5.0, 0.1, 0.0)),
        _ => (row(1.0, 12).chain(row(-1.5, 12)).collect(), start),
    }
}

/// The table's configuration for the model: retirement 1 m behind the robot.
fn model_config() -> Config {
    let mut c = table_config();
    c.cluster.retire_behind_m = 1.0;
    c
}

/// A point of the harness's `odom` on the true ground (before the odometry jumps).
fn world_of(h: &Harness, p: Point2) -> Point2 {
    Point2::new(p.x - h.odom_offset.x, p.y - h.odom_offset.y)
}

/// The true trunk nearest to `p` within the gate, if any.
fn truth_of(trunks: &[Point2], p: Point2, gate: f32) -> Option<usize> {
    trunks
        .iter()
        .enumerate()
        .map(|(i, q)| (i, q.distance(p)))
        .filter(|(_, d)| *d <= gate)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[derive(Default)]
struct Explored {
    sequences: u64,
    steps: u64,
    states: BTreeSet<StateId>,
    pairs: BTreeSet<(StateId, &'static str)>,
    /// Trunks retired, re-sightings absorbed, vines passed, over all sequences.
    retired: u64,
    absorbed: u64,
    passed: u64,
}

fn check(kind: u8, seq: &[Stim], explored: &RefCell<Explored>) -> Result<(), TestCaseError> {
    let (trunks, start) = world(kind);
    let mut h = Harness::with_trunks(model_config(), trunks.clone(), start);
    let gate = h.nav.config().cluster.gate_radius_m;
    let (mut goal_out, mut task_out) = (false, false);
    let mut visits: BTreeMap<u32, Visit> = BTreeMap::new();
    // Per true trunk: done with (a table trunk of it visited or skipped), retired after that,
    // and which table trunk got its goals.
    let mut done: BTreeSet<usize> = BTreeSet::new();
    let mut retired_done: BTreeSet<usize> = BTreeSet::new();
    let mut goal_trunk: BTreeMap<usize, u32> = BTreeMap::new();
    let mut where_is: BTreeMap<u32, Point2> = BTreeMap::new();
    for (i, &s) in seq.iter().enumerate() {
        let before = h.state();
        let gone_before = (
            h.nav.table().stats().merged,
            h.nav.table().retired().stats().retired,
        );
        let row_before = h.nav.row().copied();
        if s == Stim::Start && before == StateId::RowComplete {
            // A new row: what was done is in the last one.
            done.clear();
            retired_done.clear();
            goal_trunk.clear();
        }
        let jumps = h.nav.stats().odometry_jumps;
        let cmds = h.fire(s);
        if s == Stim::PoseJump && h.nav.stats().odometry_jumps == jumps {
            // A 5 m jump after a long quiet spell passes for walking, and it is five times
            // the correction's search: the navigator cannot know the trunks it sees are the old
            // ones (a documented limit), so the bookkeeping starts afresh.
            done.clear();
            retired_done.clear();
            goal_trunk.clear();
        }
        // The event itself takes effect after the commands of the step before it (the pose
        // at the goal that precedes GoalReached).
        let event_at = h.pre_step_commands;
        let after = h.state();
        let at = || {
            format!(
                "step {i} ({before:?} --{}--> {after:?}), commands {cmds:?}, sequence {seq:?}",
                s.name()
            )
        };
        {
            let mut e = explored.borrow_mut();
            e.steps += 1;
            e.states.insert(after);
            e.pairs.insert((before, s.name()));
        }
        // 1.
        if matches!(
            after,
            StateId::EStopped | StateId::Paused | StateId::Degraded
        ) {
            prop_assert!(
                !cmds
                    .iter()
                    .any(|c| matches!(c, Command::GoTo(_) | Command::StartTask(_))),
                "a goal or task while stopped: {}",
                at()
            );
        }
        if before == StateId::EStopped && after == StateId::EStopped {
            prop_assert!(
                cmds.iter().all(|c| *c == Command::Stop),
                "e-stop is latched: {}",
                at()
            );
        }
        // 3.
        if s == Stim::EStop {
            prop_assert_eq!(cmds.first(), Some(&Command::Stop), "{}", at());
        }
        // 2., 5., 6.
        let mut reported = BTreeSet::new();
        for (k, c) in cmds
            .iter()
            .enumerate()
            .map(|(k, c)| (Some(k), c))
            .chain([(None, &Command::Scan)])
        {
            if k == Some(event_at) || (k.is_none() && event_at == cmds.len()) {
                match s {
                    Stim::GoalReached | Stim::GoalFailed => goal_out = false,
                    Stim::TaskDone | Stim::TaskFailed => task_out = false,
                    _ => {}
                }
            }
            if k.is_none() {
                break;
            }
            match c {
                Command::GoTo(g) => {
                    prop_assert!(!task_out, "GoTo while a task is running: {}", at());
                    goal_out = true;
                    // 8. One table trunk per true trunk, and no goal for one done with.
                    if let Some(id) = g.trunk
                        && let Some(p) = h.nav.table().get(id).map(|t| t.position())
                        && let Some(w) =
                            truth_of(&trunks, world_of(&h, h.nav.correction().to_odom(p)), gate)
                    {
                        prop_assert!(
                            !done.contains(&w),
                            "a goal for true trunk {w}, done with: {}",
                            at()
                        );
                        let first = *goal_trunk.entry(w).or_insert(id.0);
                        prop_assert_eq!(
                            first,
                            id.0,
                            "true trunk {} is the goal of two trunks: {}",
                            w,
                            at()
                        );
                    }
                }
                Command::StartTask(_) => {
                    prop_assert!(!goal_out, "StartTask while a goal is outstanding: {}", at());
                    prop_assert!(!task_out, "a second task: {}", at());
                    task_out = true;
                }
                Command::Stop => goal_out = false,
                Command::AbortTask => task_out = false,
                Command::Status(st) => {
                    let step_end = if k < Some(event_at) {
                        h.pre_step_state
                    } else {
                        after
                    };
                    prop_assert_eq!(st.state, step_end, "{}", at());
                    if let Some(Reason::Skipped { trunk, why }) = st.reason {
                        reported.insert(trunk.0);
                        if why == SkipReason::Passed {
                            explored.borrow_mut().passed += 1;
                        }
                    }
                    // 9.
                    if st.reason == Some(Reason::RowDone) {
                        let row = h.nav.row().copied().or(row_before);
                        let robot = h.nav.robot_in_row();
                        let cfg = h.nav.config();
                        if let Some(r) = row {
                            let at_robot = r.primary.along(robot.position());
                            let left = h.nav.table().confirmed().find(|t| {
                                t.visit() == Visit::Pending
                                    && r.primary.offset(t.position()).abs() <= cfg.row.inlier_m
                                    && r.primary.along(t.position())
                                        >= at_robot - cfg.waypoint.behind_tolerance_m
                            });
                            prop_assert!(
                                left.is_none(),
                                "RowDone with {:?} pending ahead: {}",
                                left,
                                at()
                            );
                        }
                    }
                }
                Command::Scan => {}
            }
        }
        // 4., 5.
        let table = h.nav.table();
        let gone_after = (table.stats().merged, table.retired().stats().retired);
        let mut vanished = Vec::new();
        for (id, old) in &visits {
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
                && !visits.contains_key(&t.id().0)
            {
                prop_assert!(
                    reported.contains(&t.id().0),
                    "T{} skipped without a Status: {}",
                    t.id(),
                    at()
                );
            }
            visits.insert(t.id().0, t.visit());
            where_is.insert(t.id().0, h.nav.correction().to_odom(t.position()));
        }
        for (id, old) in vanished {
            visits.remove(&id);
            // Skipped (and reported) in this step, then retired in it.
            let old = if reported.contains(&id) {
                Visit::Skipped(SkipReason::Passed)
            } else {
                old
            };
            let merged = gone_after.0 > gone_before.0;
            prop_assert!(
                merged || gone_after.1 > gone_before.1,
                "confirmed trunk T{id} vanished, neither merged nor retired: {}",
                at()
            );
            let Some(p) = where_is.remove(&id) else {
                continue;
            };
            let w_p = world_of(&h, p);
            if merged {
                continue;
            }
            // 4. A pending trunk retires only off the visited row line.
            if old == Visit::Pending
                && let Some(r) = row_before
            {
                let q = h.nav.correction().to_row(p);
                prop_assert!(
                    r.primary.offset(q).abs() > h.nav.config().row.inlier_m,
                    "T{id} retired pending on the row line: {}",
                    at()
                );
            }
            if old != Visit::Pending
                && let Some(w) = truth_of(&trunks, w_p, gate)
            {
                retired_done.insert(w);
            }
        }
        // 8. What was done and retired never comes back pending.
        for t in table.confirmed().filter(|t| t.visit() == Visit::Pending) {
            let p = world_of(&h, h.nav.correction().to_odom(t.position()));
            if let Some(w) = truth_of(&trunks, p, gate) {
                prop_assert!(
                    !retired_done.contains(&w),
                    "true trunk {w} retired done and came back as pending {}: {}",
                    t.id(),
                    at()
                );
            }
        }
        for t in table.confirmed() {
            if t.visit() != Visit::Pending
                && let Some(w) = truth_of(
                    &trunks,
                    world_of(&h, h.nav.correction().to_odom(t.position())),
                    gate,
                )
            {
                done.insert(w);
            }
        }
        // 7.
        prop_assert_eq!(h.nav.stats().queue_overflows, 0, "{}", at());
    }
    let mut e = explored.borrow_mut();
    e.sequences += 1;
    let r = h.nav.table().retired().stats();
    e.retired += u64::from(r.retired);
    e.absorbed += u64::from(r.absorbed);
    Ok(())
}

#[test]
fn random_event_sequences_never_break_the_invariants() {
    let cases: u32 = std::env::var("VINEPILOT_MODEL_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let mut runner = TestRunner::new(RunnerConfig {
        cases,
        failure_persistence: None,
        ..RunnerConfig::default()
    });
    let explored = RefCell::new(Explored::default());
    let strategy = (any::<u8>(), prop::collection::vec(stim(), 1..=30));
    let result = runner.run(&strategy, |(kind, seq)| check(kind, &seq, &explored));
    let e = explored.into_inner();
    println!(
        "model check: {} sequences, {} steps, {} of {} states reached, {} of {} (state, event) pairs exercised; {} trunks retired, {} re-sightings absorbed, {} vines passed",
        e.sequences,
        e.steps,
        e.states.len(),
        StateId::ALL.len(),
        e.pairs.len(),
        StateId::ALL.len() * Stim::ALL.len(),
        e.retired,
        e.absorbed,
        e.passed
    );
    if let Err(err) = result {
        panic!("{err}");
    }
    assert!(e.sequences >= u64::from(cases), "every case ran");
    assert_eq!(
        e.states.len(),
        StateId::ALL.len(),
        "random sequences reach every state: {:?}",
        e.states
    );
    // The retirement invariants are exercised, not vacuous.
    if cases >= 1_000 {
        assert!(
            e.retired > 0 && e.absorbed > 0 && e.passed > 0,
            "retirement exercised"
        );
    }
}
