//! Every built-in scenario, run with its own fixed seed over 20 trials, against a snapshot of
//! its key figures, losing no vine silently; the field scenarios (`long-row`, `slip`, `drift`)
//! meet the bars of issue 12; the fault scenarios end stopped, report the fault, and lose no
//! trunk silently; a report is byte-identical on one and on two threads; the rendered
//! scenarios run the whole chain from pixels to waypoints, and field-row-rendered and
//! field-style-rendered reach every vine.
use std::collections::BTreeMap;
use std::sync::OnceLock;
use vinepilot::report::Report;
use vinepilot::run::{RunSpec, run};
use vinepilot::scenario::{BUILT_IN, Scenario};
use vinepilot_core::Config;
use vinepilot_core::cluster::Visit;
use vinepilot_core::mission::StateId;

fn spec(s: &Scenario, threads: usize) -> RunSpec<'_> {
    RunSpec {
        scenario: s,
        method: "robust",
        config: Config::robust(),
        trials: s.trials,
        seed: s.seed,
        threads,
        timing: false,
        progress: false,
    }
}

/// Trials per scenario for the snapshots: one trial's figures are mostly that trial's noise
/// (its odometry drift, its detections); twenty make a change of method show.
const SNAPSHOT_TRIALS: u32 = 20;

/// The report of every oracle scenario over [`SNAPSHOT_TRIALS`], computed once for the tests
/// that read them. (The rendered scenarios have their own test, below, run once.)
fn reports() -> &'static BTreeMap<&'static str, Report> {
    static REPORTS: OnceLock<BTreeMap<&'static str, Report>> = OnceLock::new();
    REPORTS.get_or_init(|| {
        BUILT_IN
            .iter()
            .filter(|(n, _)| !n.ends_with("-rendered"))
            .map(|(name, _)| {
                let s = Scenario::load(name).unwrap();
                let spec = RunSpec {
                    trials: SNAPSHOT_TRIALS,
                    ..spec(&s, 2)
                };
                (*name, run(&spec).unwrap().0)
            })
            .collect()
    })
}

#[test]
fn every_built_in_scenario_matches_its_snapshot_and_loses_no_vine_silently() {
    for (name, report) in reports() {
        insta::assert_json_snapshot!(format!("scenario_{name}"), report.key_figures());
        assert_eq!(report.vines_left_without_reason, 0, "{name}");
        // Every vine is visited, or skipped with a reason, unless the operator stopped the
        // mission (estop).
        if *name != "estop" {
            assert_eq!(
                report.vines_visited + report.vines_skipped,
                report.vines_total,
                "{name}"
            );
        }
    }
}

/// Issue 12's bars: rows of real length in bounded memory, odometry slips and drift that the
/// trunks correct.
#[test]
fn the_field_scenarios_meet_their_bars() {
    let r = reports();
    let long = &r["long-row"];
    assert_eq!(long.trials, 20);
    assert_eq!(long.vines_visited, long.vines_total, "long-row");
    assert_eq!(long.false_waypoints, 0, "long-row");
    assert_eq!(long.vines_left_without_reason, 0, "long-row");
    let slip = &r["slip"];
    assert!(
        slip.vines_visited as f64 >= 0.98 * slip.vines_total as f64,
        "slip: {} of {}",
        slip.vines_visited,
        slip.vines_total
    );
    assert_eq!(slip.false_waypoints, 0, "slip");
    assert!(
        slip.waypoint_error_m.mean.unwrap() <= 0.03,
        "slip: {:?}",
        slip.waypoint_error_m
    );
    let drift = &r["drift"];
    assert_eq!(drift.vines_visited, drift.vines_total, "drift");
    assert!(
        drift.waypoint_error_m.mean.unwrap() <= 0.03,
        "drift: {:?}",
        drift.waypoint_error_m
    );
}

#[test]
fn fault_scenarios_end_stopped_report_the_fault_and_lose_no_trunk() {
    let expect = [
        ("camera-loss", "SensorLost", StateId::RowComplete),
        ("goal-failure", "GoalFailed", StateId::RowComplete),
        ("task-failure", "TaskFailed", StateId::RowComplete),
        ("odometry-jump", "OdometryJump", StateId::RowComplete),
        ("estop", "EStop", StateId::EStopped),
    ];
    for (name, reason, end) in expect {
        let s = Scenario::load(name).unwrap();
        let (report, trials) = run(&spec(&s, 1)).unwrap();
        for (_, t) in &trials {
            assert_eq!(t.final_state, end, "{name}: {:?}", t.reasons);
            assert!(
                t.stopped,
                "{name}: the robot is still moving or working at the end"
            );
            assert!(
                t.reasons.iter().any(|r| r.contains(reason)),
                "{name}: {reason} not reported in {:?}",
                t.reasons
            );
            assert!(!t.faults.is_empty(), "{name}: the fault never fired");
            // No trunk silently lost: the last status counts the visits and skips the simulator
            // saw (tasks done, skips reported), retired trunks included.
            let st = t.last_status.expect("a status was reported");
            let count = |f: fn(&Visit) -> bool| t.trunks.iter().filter(|tr| f(&tr.3)).count();
            assert_eq!(
                (st.visited as usize, st.skipped as usize),
                (
                    count(|v| *v == Visit::Visited),
                    count(|v| matches!(v, Visit::Skipped(_)))
                ),
                "{name}: {st:?}"
            );
            // Every target vine that was not visited either got a skip reason or is still pending
            // in a stopped mission.
            for v in &t.vines {
                assert!(
                    v.visited || v.skip.is_some() || end == StateId::EStopped,
                    "{name}: vine {} neither visited nor skipped",
                    v.vine
                );
            }
        }
        assert_eq!(report.faults.len(), trials.len() * s.faults.len(), "{name}");
    }
}

#[test]
fn the_report_is_byte_identical_on_one_and_two_threads() {
    let s = Scenario::load("aliengo-lab").unwrap();
    let (one, _) = run(&spec(&s, 1)).unwrap();
    let (two, _) = run(&spec(&s, 2)).unwrap();
    assert_eq!(one.to_json(), two.to_json());
    assert!(one.trials > 1);
}

#[test]
fn the_paper_targets_hold() {
    let r = reports();
    for name in ["hyqreal-lab", "field-row"] {
        assert!(
            r[name].waypoint_error_m.mean.unwrap() <= 0.03,
            "{name}: {:?}",
            r[name].waypoint_error_m
        );
    }
    let fog = &r["fog"];
    assert!(
        fog.vines_visited as f64 >= 0.95 * fog.vines_total as f64,
        "fog: {} of {}",
        fog.vines_visited,
        fog.vines_total
    );
    assert_eq!(r["false-positives"].false_waypoints, 0);
}

/// field-row-rendered reaches every vine (issue 5), and so does the same row in the field
/// style (field-style-rendered: gnarled trunks, posts of wood, concrete and steel);
/// fog-rendered at least nine in ten. The false waypoints are held at the level reached (at
/// most 3: trellis posts and shadows that the segmenter takes for trunks).
#[test]
fn the_rendered_scenarios_run_pixels_to_waypoints_and_the_clear_rows_reach_every_vine() {
    for name in ["field-row-rendered", "field-style-rendered", "fog-rendered"] {
        let s = Scenario::load(name).unwrap();
        let (report, _) = run(&spec(&s, 2)).unwrap();
        insta::assert_json_snapshot!(format!("scenario_{name}"), report.key_figures());
        let p = report
            .perception
            .as_ref()
            .expect("the render detector reports perception");
        assert!(p.frames > 100 && p.detections_on_vines > 0, "{name}: {p:?}");
        let least = if name != "fog-rendered" {
            report.vines_total
        } else {
            report.vines_total * 9 / 10
        };
        assert!(
            report.vines_visited >= least,
            "{name}: {} of {} vines",
            report.vines_visited,
            report.vines_total
        );
        let most_false = 3;
        assert!(
            report.false_waypoints <= most_false,
            "{name}: {}",
            report.false_waypoints
        );
    }
}
