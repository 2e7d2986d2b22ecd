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
use std::collections::BTreeSet;
use vinepilot_core::mission::StateId;
use vinepilot_core::{Config, Point2, Pose2};
use vinepilot_tests::{Harness, Stim, table_config};

#[path = "mission_model/invariants.rs"]
mod invariants;
use invariants::{Books, Step};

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

/// Runs `seq` in world `kind` and checks every invariant after each step.
fn check(kind: u8, seq: &[Stim], explored: &RefCell<Explored>) -> Result<(), TestCaseError> {
    let (trunks, start) = world(kind);
    let mut h = Harness::with_trunks(model_config(), trunks, start);
    let mut books = Books::default();
    for (i, &stim) in seq.iter().enumerate() {
        let before = h.state();
        let gone_before = (
            h.nav.table().stats().merged,
            h.nav.table().retired().stats().retired,
        );
        let row_before = h.nav.row().copied();
        if stim == Stim::Start && before == StateId::RowComplete {
            // A new row: what was done is in the last one.
            books.forget_truth();
        }
        let jumps = h.nav.stats().odometry_jumps;
        let cmds = h.fire(stim);
        if stim == Stim::PoseJump && h.nav.stats().odometry_jumps == jumps {
            // A 5 m jump after a long quiet spell passes for walking, and it is five times
            // the correction's search: the navigator cannot know the trunks it sees are the old
            // ones (a documented limit), so the bookkeeping starts afresh.
            books.forget_truth();
        }
        let after = h.state();
        let at = || {
            format!(
                "step {i} ({before:?} --{}--> {after:?}), commands {cmds:?}, sequence {seq:?}",
                stim.name()
            )
        };
        {
            let mut e = explored.borrow_mut();
            e.steps += 1;
            e.states.insert(after);
            e.pairs.insert((before, stim.name()));
        }
        let step = Step {
            stim,
            cmds: &cmds,
            before,
            after,
            event_at: h.pre_step_commands,
            row_before,
            gone_before,
            at: &at,
        };
        invariants::stopped(&step)?;
        let reported = books.commands(&h, &step)?;
        books.table(&h, &step, &reported)?;
        // 7.
        prop_assert_eq!(h.nav.stats().queue_overflows, 0, "{}", at());
    }
    let mut e = explored.borrow_mut();
    e.sequences += 1;
    e.passed += books.passed;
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
