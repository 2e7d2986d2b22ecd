//! Scenario tables `[(time, event, expected state, expected commands)]`.
//!
//! The paper's experiment in the abstract (Section IV: Aliengo, five red balls about 0.8 m
//! apart): the robot starts before the row, finds it, visits all five trunks in order, pauses
//! at each for the task, walks ahead to look for more, finds none, and ends in `RowComplete`.
use vinepilot_core::cluster::TrunkId;
use vinepilot_core::config::Config;
use vinepilot_core::mission::{Command, Event, Reason, StateId};
use vinepilot_core::{Instant, Navigator, Observation, Pose2};
use vinepilot_tests::names;

#[derive(Clone, Copy, Debug)]
enum Ev {
    Pose(f32, f32),
    See,
    Start,
    Reached,
    Done,
}

/// Five trunks at (0.8 i, 1.0): the goals are 0.9 m to the robot's side, at (0.8 i, 0.1).
fn see(t: Instant) -> Vec<Observation> {
    (0..3)
        .flat_map(|_| (0..5).map(move |i| Observation::new(0.8 * i as f32, 1.0, t, 0.9)))
        .collect()
}

use Ev::*;
use StateId::*;

#[rustfmt::skip]
const PAPER_EXPERIMENT: &[(u64, Ev, StateId, &str)] = &[
    // time ms, event,          state after,   commands
    (0,     Pose(-0.6, 0.1), Idle,        "-"),
    (100,   Start,           Searching,   "Scan, Status"),
    (600,   See,             Searching,   "-"),
    (1200,  See,             Approaching, "GoTo(T0), Status"),
    (1700,  Pose(-0.3, 0.1), Approaching, "-"),
    (1800,  See,             Approaching, "-"),
    (2400,  Pose(0.0, 0.1),  Approaching, "-"),
    (2450,  Reached,         Working,     "StartTask(T0), Status"),
    (3000,  See,             Working,     "-"),
    (6000,  Done,            Approaching, "GoTo(T1), Status"),
    (7600,  Pose(0.8, 0.1),  Approaching, "-"),
    (7650,  Reached,         Working,     "StartTask(T1), Status"),
    (12000, Done,            Approaching, "GoTo(T2), Status"),
    (13600, Pose(1.6, 0.1),  Approaching, "-"),
    (13650, Reached,         Working,     "StartTask(T2), Status"),
    (14000, See,             Working,     "-"),
    (18000, Done,            Approaching, "GoTo(T3), Status"),
    (19600, Pose(2.4, 0.1),  Approaching, "-"),
    (19650, Reached,         Working,     "StartTask(T3), Status"),
    (24000, Done,            Approaching, "GoTo(T4), Status"),
    (25600, Pose(3.2, 0.1),  Approaching, "-"),
    (25650, Reached,         Working,     "StartTask(T4), Status"),
    (30000, Done,            Selecting,   "GoTo(ahead), Status"),
    (33000, Pose(4.7, 0.1),  Selecting,   "-"),
    (33100, See,             Selecting,   "-"),
    (33200, Reached,         Selecting,   "GoTo(ahead)"),
    (36200, Pose(6.2, 0.1),  Selecting,   "-"),
    (36300, Reached,         RowComplete, "Stop, Status"),
];

/// The commands as the table writes them: `GoTo(Tn)` / `GoTo(ahead)`, `StartTask(Tn)`.
fn describe(cmds: &[Command]) -> String {
    if cmds.is_empty() {
        return "-".into();
    }
    cmds.iter()
        .map(|c| match c {
            Command::GoTo(g) => match g.trunk {
                Some(t) => format!("GoTo({t})"),
                None => "GoTo(ahead)".into(),
            },
            Command::StartTask(t) => format!("StartTask({t})"),
            other => other.name().into(),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[test]
fn visits_five_trunks_in_order_pausing_at_each_and_completes_the_row() {
    let mut nav = Navigator::new(Config::robust()).unwrap();
    let mut last_status = None;
    let mut frame_ms = 0;
    for (i, &(ms, ev, want_state, want)) in PAPER_EXPERIMENT.iter().enumerate() {
        // The camera runs in the background at 1 Hz once the mission has started; those frames
        // must change nothing, so the table does not list them.
        while nav.state() != Idle && frame_ms + 1000 < ms {
            frame_ms += 1000;
            let tf = Instant::from_millis(frame_ms);
            let batch = see(tf);
            let before = nav.state();
            let cmds = nav
                .step(
                    tf,
                    &Event::Observations {
                        batch: &batch,
                        depth_ok: true,
                    },
                )
                .to_vec();
            assert!(
                cmds.is_empty() && nav.state() == before,
                "background frame at {frame_ms} ms: {cmds:?}"
            );
        }
        frame_ms = frame_ms.max(ms);
        let t = Instant::from_millis(ms);
        let batch = see(t);
        let event = match ev {
            Pose(x, y) => Event::Pose(Pose2::new(x, y, 0.0)),
            See => Event::Observations {
                batch: &batch,
                depth_ok: true,
            },
            Start => Event::Start,
            Reached => Event::GoalReached,
            Done => Event::TaskDone,
        };
        let cmds = nav.step(t, &event).to_vec();
        assert_eq!(
            (nav.state(), describe(&cmds).as_str()),
            (want_state, want),
            "row {i} ({ms} ms, {ev:?}): commands [{}]",
            names(&cmds)
        );
        for c in &cmds {
            match c {
                // Every goal abreast of a trunk is 0.9 m to the robot's side, heading along +x.
                Command::GoTo(g) if g.trunk.is_some() => {
                    let k = g.trunk.unwrap().0 as f32;
                    assert!(
                        (g.pose.x - 0.8 * k).abs() < 1e-3 && (g.pose.y - 0.1).abs() < 1e-3,
                        "{g:?}"
                    );
                    assert!(g.pose.yaw.abs() < 1e-3);
                }
                Command::Status(s) => last_status = Some(*s),
                _ => {}
            }
        }
    }
    let s = last_status.unwrap();
    assert_eq!(
        (s.state, s.visited, s.skipped, s.pending),
        (RowComplete, 5, 0, 0)
    );
    assert_eq!(s.reason, Some(Reason::RowDone));
    for i in 0..5 {
        assert_eq!(
            nav.table().get(TrunkId(i)).unwrap().visit(),
            vinepilot_core::cluster::Visit::Visited
        );
    }
}

#[test]
fn a_goal_that_keeps_failing_is_skipped_with_a_reason_and_the_next_trunk_is_taken() {
    let mut nav = Navigator::new(Config::robust()).unwrap();
    let t = |ms| Instant::from_millis(ms);
    nav.step(t(0), &Event::Pose(Pose2::new(-0.6, 0.1, 0.0)));
    nav.step(t(100), &Event::Start);
    let batch = see(t(1200));
    nav.step(
        t(1200),
        &Event::Observations {
            batch: &batch,
            depth_ok: true,
        },
    );
    // goal_retries = 2: two re-issues, then the third failure skips T0.
    for ms in [1300, 1400] {
        assert_eq!(describe(nav.step(t(ms), &Event::GoalFailed)), "GoTo(T0)");
    }
    let cmds = nav.step(t(1500), &Event::GoalFailed).to_vec();
    assert_eq!(describe(&cmds), "Stop, GoTo(T1), Status");
    let Some(Command::Status(s)) = cmds.last() else {
        panic!()
    };
    assert_eq!(
        s.reason,
        Some(Reason::Skipped {
            trunk: TrunkId(0),
            why: vinepilot_core::cluster::SkipReason::GoalFailed
        })
    );
    // T1 to T3 pending; T4, 3.8 m from the robot, has three sightings that count 0.55 each
    // (range weighting), not yet the evidence of more than two.
    assert_eq!((s.state, s.skipped, s.pending), (Approaching, 1, 3));
    assert!(!nav.table().get(TrunkId(4)).unwrap().is_confirmed());
}

#[test]
fn the_search_looks_for_search_dwell_before_it_decides_on_the_row() {
    let cfg = Config::robust();
    let mut nav = Navigator::new(cfg).unwrap();
    nav.step(Instant::ZERO, &Event::Pose(Pose2::new(-0.6, 0.1, 0.0)));
    nav.step(Instant::ZERO, &Event::Start);
    let dwell = cfg.mission.search_dwell.as_micros() / 1000;
    let batch = see(Instant::ZERO);
    for ms in (100..dwell).step_by(200) {
        nav.step(
            Instant::from_millis(ms),
            &Event::Observations {
                batch: &batch,
                depth_ok: true,
            },
        );
        assert_eq!(
            nav.state(),
            Searching,
            "at {ms} ms, before the dwell of {dwell} ms"
        );
    }
    nav.step(
        Instant::from_millis(dwell),
        &Event::Observations {
            batch: &batch,
            depth_ok: true,
        },
    );
    assert_eq!(nav.state(), Approaching);
}

/// A pathological scene: 81 trunk-like things 0.3 m apart in front of the robot, more than
/// the 64-trunk table holds; 64 of them seen and confirmed first. The navigator says so, once per episode, in a
/// `Status` with `Reason::TableFull`, and counts every refused observation.
#[test]
fn a_table_full_of_confirmed_trunks_says_so_in_a_status() {
    let mut nav = Navigator::new(Config::robust()).unwrap();
    nav.step(Instant::ZERO, &Event::Pose(Pose2::new(-0.6, 0.1, 0.0)));
    nav.step(Instant::ZERO, &Event::Start);
    let grid: Vec<Observation> = (0..9)
        .flat_map(|i| (0..9).map(move |j| (i, j)))
        .map(|(i, j)| Observation::new(0.3 * i as f32, 0.4 + 0.3 * j as f32, Instant::ZERO, 0.9))
        .collect();
    let mut reports = Vec::new();
    for k in 1..=10u64 {
        let t = Instant::from_millis(200 * k);
        // The first 64 for six frames (all confirmed), then the other 17 come into view.
        let seen = if k <= 6 { 64 } else { grid.len() };
        let batch: Vec<Observation> = grid[..seen]
            .iter()
            .map(|o| Observation { time: t, ..*o })
            .collect();
        let cmds = nav.step(
            t,
            &Event::Observations {
                batch: &batch,
                depth_ok: true,
            },
        );
        for c in cmds {
            if let Command::Status(s) = c
                && let Some(Reason::TableFull { refused }) = s.reason
            {
                reports.push((k, refused));
            }
        }
    }
    assert_eq!(nav.table().len(), 64);
    assert_eq!(nav.table().confirmed().count(), 64);
    let refused = nav.stats().table_full;
    assert_eq!(
        refused,
        4 * 17,
        "the 17 newcomers, refused in each of four frames"
    );
    assert_eq!(reports.len(), 1, "one report per episode: {reports:?}");
    assert!(reports[0].1 > 0);
}

/// Start, find the five trunks, walk to T0 and start its task (at 2450 ms).
fn working_at_t0() -> Navigator {
    let mut nav = Navigator::new(Config::robust()).unwrap();
    nav.step(t(0), &Event::Pose(Pose2::new(-0.6, 0.1, 0.0)));
    nav.step(t(100), &Event::Start);
    assert_eq!(frame_with(&mut nav, 1200, 0.0, 0), "GoTo(T0), Status");
    nav.step(t(2400), &Event::Pose(Pose2::new(0.0, 0.1, 0.0)));
    let cmds = nav.step(t(2450), &Event::GoalReached);
    assert_eq!(describe(cmds), "StartTask(T0), Status");
    nav
}

fn t(ms: u64) -> Instant {
    Instant::from_millis(ms)
}

/// A frame at `ms`: the five trunks' sightings and `n` more at (`x`, 1.0); its commands.
fn frame_with(nav: &mut Navigator, ms: u64, x: f32, n: usize) -> String {
    let mut batch = see(t(ms));
    batch.extend((0..n).map(|_| Observation::new(x, 1.0, t(ms), 0.9)));
    let e = Event::Observations {
        batch: &batch,
        depth_ok: true,
    };
    describe(nav.step(t(ms), &e))
}

/// Frames every 200 ms after `ms` with two sightings at `x` (0.12 m: between T0 and a
/// duplicate at 0.3 m, so they pull T0 within the 0.25 m merge radius) until two trunks
/// merge; the last frame's time and commands.
fn until_merged(nav: &mut Navigator, mut ms: u64, x: f32) -> (u64, String) {
    let before = nav.table().stats().merged;
    while ms < 9000 {
        ms += 200;
        let cmds = frame_with(nav, ms, x, 2);
        if nav.table().stats().merged > before {
            return (ms, cmds);
        }
    }
    panic!("no merge by {ms} ms");
}

#[test]
fn a_duplicate_merged_with_the_target_while_it_works_does_not_send_the_robot_back() {
    for pause in [false, true] {
        let mut nav = working_at_t0();
        // While the arm works, a duplicate of T0 opens 0.3 m along (outside T0's 0.25 m gate),
        // seen five times as often as T0: with more hits, it would survive a merge unheld.
        for ms in (3000..4600).step_by(200) {
            frame_with(&mut nav, ms, 0.3, 15);
        }
        if pause {
            nav.step(t(4500), &Event::Pause);
        }
        let (ms, _) = until_merged(&mut nav, 4400, 0.12);
        if pause {
            let cmds = nav.step(t(ms + 50), &Event::Resume);
            assert_eq!(describe(cmds), "StartTask(T0), Status");
        }
        // The target is held (paused too): it survives, its visit lands, the robot goes on.
        let done = nav.step(t(ms + 100), &Event::TaskDone);
        assert_eq!(describe(done), "GoTo(T1), Status", "pause {pause}");
        let visit = nav.table().get(TrunkId(0)).map(|t| t.visit());
        assert_eq!(visit, Some(vinepilot_core::cluster::Visit::Visited));
    }
}

#[test]
fn a_target_merged_with_a_visited_duplicate_is_not_worked_again() {
    let mut nav = working_at_t0();
    // A duplicate of T0 0.3 m along, confirmed while T0 is worked, is the next target.
    for ms in [3000, 3200] {
        frame_with(&mut nav, ms, 0.3, 15);
    }
    assert_eq!(
        describe(nav.step(t(3300), &Event::TaskDone)),
        "GoTo(T5), Status"
    );
    // Sightings between pull the visited T0 into it: the held target survives with T0's
    // visit mark, so the mission moves on rather than pruning the vine twice.
    let (_, cmds) = until_merged(&mut nav, 3300, 0.12);
    assert_eq!(cmds, "GoTo(T1)");
    let visit = nav.table().get(TrunkId(5)).map(|t| t.visit());
    assert_eq!(visit, Some(vinepilot_core::cluster::Visit::Visited));
}
