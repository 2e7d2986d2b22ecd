//! Model check of the mission: random event sequences (proptest, 100,000 by default; set
//! `VINEPILOT_MODEL_CASES` to change) against the real `Navigator`, with invariants checked
//! after every step:
//!
//! 1. never a `GoTo` or `StartTask` in a step that ends `EStopped`, `Paused` or `Degraded`, and
//!    nothing but `Stop` while e-stopped;
//! 2. at most one outstanding goal and one outstanding task: no `StartTask` while a goal is
//!    outstanding or a task is running, no `GoTo` while a task is running;
//! 3. after `EStop`, the step's first command is `Stop`;
//! 4. a confirmed trunk never leaves the table, and a visited or skipped one never becomes
//!    pending again (every confirmed trunk ends visited, skipped with a reason, or pending);
//! 5. every skip is reported in the same step by a `Status` naming the trunk and the reason;
//! 6. every `Status` names the state the step ended in;
//! 7. the command queue never overflows; and no sequence panics.
use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, TestCaseError, TestRunner};
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use vinepilot_core::cluster::Visit;
use vinepilot_core::mission::{Command, Reason, StateId};
use vinepilot_core::{Point2, Pose2};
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

/// Four worlds: the paper's row, both sides of an aisle, a row with a post near the start, and
/// the paper's row with the robot already past its end (no target ahead: `Selecting`).
fn world(kind: u8) -> (Vec<Point2>, Pose2) {
    let row = |y: f32, n: usize| (0..n).map(move |i| Point2::new(0.8 * i as f32, y));
    let start = Pose2::new(-0.6, 0.1, 0.0);
    match kind % 4 {
        0 => (row(1.0, 5).collect(), start),
        1 => (row(1.0, 6).chain(row(-1.5, 6)).collect(), start),
        2 => (row(1.0, 5).chain([Point2::new(0.3, 0.55)]).collect(), start),
        _ => (row(1.0, 5).collect(), Pose2::new(5.0, 0.1, 0.0)),
    }
}

#[derive(Default)]
struct Explored {
    sequences: u64,
    steps: u64,
    states: BTreeSet<StateId>,
    pairs: BTreeSet<(StateId, &'static str)>,
}

fn check(kind: u8, seq: &[Stim], explored: &RefCell<Explored>) -> Result<(), TestCaseError> {
    let (trunks, start) = world(kind);
    let mut h = Harness::with_trunks(table_config(), trunks, start);
    let (mut goal_out, mut task_out) = (false, false);
    let mut visits: BTreeMap<u32, Visit> = BTreeMap::new();
    for (i, &s) in seq.iter().enumerate() {
        let before = h.state();
        let cmds = h.fire(s);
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
                Command::GoTo(_) => {
                    prop_assert!(!task_out, "GoTo while a task is running: {}", at());
                    goal_out = true;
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
                    if let Some(Reason::Skipped { trunk, .. }) = st.reason {
                        reported.insert(trunk.0);
                    }
                }
                Command::Scan => {}
            }
        }
        // 4., 5.
        let table = h.nav.table();
        for (id, old) in &visits {
            let t = table.iter().find(|t| t.id().0 == *id);
            prop_assert!(t.is_some(), "confirmed trunk T{id} vanished: {}", at());
            let new = t.unwrap().visit();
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
        }
        // 7.
        prop_assert_eq!(h.nav.stats().queue_overflows, 0, "{}", at());
    }
    explored.borrow_mut().sequences += 1;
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
        "model check: {} sequences, {} steps, {} of {} states reached, {} of {} (state, event) pairs exercised",
        e.sequences,
        e.steps,
        e.states.len(),
        StateId::ALL.len(),
        e.pairs.len(),
        StateId::ALL.len() * Stim::ALL.len()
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
}
