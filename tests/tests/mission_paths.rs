//! Path tests: the exact order of exits and entries across superstates for the key
//! transitions, and the resume-where-it-was (history) behaviour.
use vinepilot_core::mission::{Command, Node, StateId, Trace};
use vinepilot_tests::{Stim, harness_in};

use Node::{Live, Operational, State};
use Trace::{Enter, Exit};

#[test]
fn estop_from_working_exits_every_level_and_stops_first() {
    let mut h = harness_in(StateId::Working);
    let cmds = h.fire(Stim::EStop);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::Working)),
            Exit(Operational),
            Exit(Live),
            Enter(State(StateId::EStopped))
        ]
    );
    assert_eq!(cmds.first(), Some(&Command::Stop), "{cmds:?}");
    assert!(
        cmds.contains(&Command::AbortTask),
        "the open task is aborted: {cmds:?}"
    );
    // Latched: nothing but Reset leaves it.
    for s in [
        Stim::Start,
        Stim::Resume,
        Stim::See,
        Stim::TickSensor,
        Stim::GoalReached,
    ] {
        h.fire(s);
        assert_eq!(h.state(), StateId::EStopped);
    }
    h.fire(Stim::Reset);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::EStopped)),
            Enter(Live),
            Enter(State(StateId::Idle))
        ]
    );
}

#[test]
fn pause_and_resume_return_to_the_same_trunk() {
    let mut h = harness_in(StateId::Working);
    let target = h
        .nav
        .table()
        .iter()
        .find(|t| t.position().x < 0.1)
        .unwrap()
        .id();
    h.fire(Stim::Pause);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::Working)),
            Exit(Operational),
            Enter(State(StateId::Paused))
        ]
    );
    let cmds = h.fire(Stim::Resume);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::Paused)),
            Enter(Operational),
            Enter(State(StateId::Working))
        ]
    );
    assert_eq!(h.state(), StateId::Working);
    assert!(
        cmds.contains(&Command::StartTask(target)),
        "the task restarts on the same trunk: {cmds:?}"
    );
}

#[test]
fn degrade_and_resume_reissue_the_goal() {
    let mut h = harness_in(StateId::Approaching);
    let goal_before = h.last_goal;
    h.fire(Stim::TickSensor);
    assert_eq!(h.state(), StateId::Degraded);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::Approaching)),
            Exit(Operational),
            Enter(State(StateId::Degraded))
        ]
    );
    h.fire(Stim::Blind);
    assert_eq!(h.state(), StateId::Degraded, "fog: still waiting");
    let cmds = h.fire(Stim::See);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::Degraded)),
            Enter(Operational),
            Enter(State(StateId::Approaching))
        ]
    );
    assert!(matches!(cmds.first(), Some(Command::GoTo(_))), "{cmds:?}");
    assert_eq!(h.last_goal, goal_before, "the same goal again");
}

#[test]
fn a_transition_inside_operational_does_not_leave_it() {
    let mut h = harness_in(StateId::Approaching);
    h.fire(Stim::GoalReached);
    assert_eq!(
        h.nav.trace(),
        &[
            Exit(State(StateId::Approaching)),
            Enter(State(StateId::Working))
        ]
    );
}
