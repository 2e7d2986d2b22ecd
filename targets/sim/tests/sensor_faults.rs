//! A scenario's `[sensor_faults]` go through hal's seeded injectors (`FaultyObservations`,
//! `FaultyPoses`): what they inject is counted, every NaN they make is refused by the
//! navigator, the robust method still visits the row, and a trial stays a pure function of its
//! seed.

use vinepilot_core::Config;
use vinepilot_sim::run::{config_for, trial_seed};
use vinepilot_sim::scenario::Scenario;
use vinepilot_sim::{Trial, run_trial};

const FAULTY: &str = r#"
[sensor_faults.camera]
drop = 0.3
delay = 0.1
delay_s = 0.3
stale = 0.05
stale_s = 0.2
nan = 0.05
[sensor_faults.odometry]
drop = 0.1
stale = 0.05
nan = 0.02
"#;

fn faulty_field_row() -> Scenario {
    let text = vinepilot_sim::scenario::BUILT_IN
        .iter()
        .find(|(n, _)| *n == "field-row")
        .map(|(_, t)| *t)
        .expect("field-row is built in");
    Scenario::parse(&format!("{text}\n{FAULTY}"), "faulty.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn trial(s: &Scenario, i: u32) -> Trial {
    let cfg = config_for(s, Config::robust());
    run_trial(s, &cfg, trial_seed(s.seed, i), None).unwrap()
}

#[test]
fn injected_faults_are_counted_refused_and_survived() {
    let s = faulty_field_row();
    for i in 0..3 {
        let t = trial(&s, i);
        let f = t
            .injected
            .expect("a scenario with sensor faults reports them");
        let cam = f.camera;
        let seen = cam.passed + cam.dropped + cam.delayed + cam.stale + cam.nan;
        let rate = |n: u32| f64::from(n) / f64::from(seen);
        assert!(seen > 500, "{cam:?}");
        assert!((0.25..0.35).contains(&rate(cam.dropped)), "{cam:?}");
        assert!((0.05..0.11).contains(&rate(cam.delayed)), "{cam:?}");
        assert!(cam.nan > 0 && cam.stale > 0, "{cam:?}");
        let odo = f.odometry;
        let poses = odo.passed + odo.dropped + odo.stale + odo.nan;
        assert!(
            (0.07..0.13).contains(&(f64::from(odo.dropped) / f64::from(poses))),
            "{odo:?}"
        );
        // Every NaN pose reached the navigator and was refused; every NaN observation too.
        assert_eq!(t.navigator.poses_rejected, odo.nan, "{odo:?}");
        assert!(t.navigator.observations_rejected >= cam.nan);
        // The row is still served, and nothing is lost silently.
        let visited = t.vines.iter().filter(|v| v.visited).count();
        assert!(
            visited * 10 >= t.vines.len() * 9,
            "trial {i}: {visited} of {} visited; {:?}",
            t.vines.len(),
            t.reasons
        );
        assert!(
            !t.vines
                .iter()
                .any(|v| v.row_done && !v.visited && v.skip.is_none()),
            "a vine left without a reason in a row called done"
        );
    }
}

#[test]
fn a_trial_with_sensor_faults_replays_from_its_seed() {
    let s = faulty_field_row();
    let (a, b) = (trial(&s, 7), trial(&s, 7));
    assert_eq!(a.injected, b.injected);
    assert_eq!(a.goals, b.goals);
    assert_eq!(a.vines, b.vines);
    assert_eq!(a.reasons, b.reasons);
    assert_ne!(
        trial(&s, 8).injected,
        a.injected,
        "another seed, other faults"
    );
}

#[test]
fn without_the_section_nothing_is_injected() {
    let s = Scenario::load("field-row").unwrap();
    assert!(s.sensor_faults.is_none());
    assert_eq!(trial(&s, 0).injected, None);
}

#[test]
fn impossible_sensor_faults_are_refused_where_they_are_written() {
    let base = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n";
    let e = Scenario::parse(
        &format!("{base}[sensor_faults.camera]\ndrop = 1.5\n"),
        "p.toml",
    )
    .unwrap_err();
    assert_eq!((e.line, e.column), (5, 8), "{e}");
    assert!(e.message.contains("probability"), "{e}");
    let e = Scenario::parse(
        &format!("{base}[sensor_faults.camera]\ndelay_s = 1e9\n"),
        "d.toml",
    )
    .unwrap_err();
    assert!(e.message.contains("0 to 60 seconds"), "{e}");
    let e = Scenario::parse(
        &format!("{base}[sensor_faults.odometry]\ndelay = 0.1\n"),
        "o.toml",
    )
    .unwrap_err();
    assert!(e.message.contains("unknown field `delay`"), "{e}");
}

/// Records the largest observation batch the navigator is fed.
struct Largest(usize);

impl vinepilot_sim::EventSink for Largest {
    fn event(&mut self, _: vinepilot_core::Instant, e: &vinepilot_core::mission::Event<'_>) {
        if let vinepilot_core::mission::Event::Observations { batch, .. } = e {
            self.0 = self.0.max(batch.len());
        }
    }
    fn commands(&mut self, _: &[vinepilot_core::mission::Command]) {}
}

#[test]
fn a_dense_frame_with_delayed_observations_still_fits_one_wire_batch() {
    let text = "schema = 1\nname = \"dense\"\nrobot = \"hyqreal\"\nmax_time_s = 60\n\
        [world]\nvines_per_row = 100\nspacing_m = 0.2\njitter_m = 0.01\n\
        [camera]\nrange_m = 10\nfalse_positives_per_frame = 20\nmiss_prob = 0\n\
        [sensor_faults.camera]\ndelay = 0.5\ndelay_s = 0.4\n";
    let s = Scenario::parse(text, "dense.toml").unwrap_or_else(|e| panic!("{e}"));
    let cfg = config_for(&s, Config::robust());
    let mut largest = Largest(0);
    let t = vinepilot_sim::run_trial_recorded(&s, &cfg, 3, None, Some(&mut largest)).unwrap();
    let cap = vinepilot_core::config::BATCH_CAPACITY;
    assert_eq!(
        largest.0, cap,
        "the densest frames are cut to the wire's batch"
    );
    assert!(
        t.reasons
            .iter()
            .any(|r| r.contains("observations beyond were lost")),
        "the cut is reported: {:?}",
        t.reasons.last()
    );
}
