//! Recorded event logs on the host: the replay of a recorded trial gives exactly the commands
//! the live run gave, `sim --record` + `replay` work from the command line, and each corrupted
//! log in `tests/fixtures/logs/` is a one-line error with exit code 2.

mod common;
use common::vinepilot;

use std::path::Path;
use vinepilot::run::{config_for, trial_seed};
use vinepilot::scenario::Scenario;
use vinepilot::sim::{run_trial, run_trial_recorded};
use vinepilot::vplog::{Recorder, compare, decode_commands, replay};
use vinepilot_core::wire::Downlink;

#[test]
fn the_replay_of_a_recorded_trial_is_the_live_run() {
    for name in ["field-row", "odometry-jump", "two-rows"] {
        let sc = Scenario::load(name).unwrap();
        let cfg = config_for(&sc, vinepilot_core::Config::robust());
        let seed = trial_seed(sc.seed, 0);
        let mut rec = Recorder::new(cfg);
        let recorded = run_trial_recorded(&sc, &cfg, seed, None, Some(&mut rec)).unwrap();
        // Recording does not change the trial.
        let plain = run_trial(&sc, &cfg, seed, None).unwrap();
        assert_eq!(recorded.final_state, plain.final_state);
        assert_eq!(recorded.vines.len(), plain.vines.len());
        let live = rec.live_commands().to_vec();
        let log = rec.finish().unwrap();
        let (stream, summary) = replay(&log).unwrap();
        assert!(
            stream.starts_with(&live),
            "{name}: the replay departs from the live run"
        );
        let frames = decode_commands(&stream).unwrap();
        assert_eq!(frames.last(), Some(&Downlink::Done(summary)));
        assert_eq!(decode_commands(&live).unwrap().len() + 1, frames.len());
        assert_eq!(summary.final_state, recorded.final_state, "{name}");
        assert!(summary.command_frames > 5, "{name}: {summary:?}");
        assert_eq!(compare(&stream, &stream), None);
        let mut other = stream.clone();
        other.truncate(live.len());
        assert!(
            compare(&stream, &other)
                .unwrap()
                .contains("first differing frame")
        );
    }
}

#[test]
fn sim_record_then_replay_from_the_command_line() {
    let tmp = tempfile::Builder::new()
        .prefix("vinepilot-vplog-")
        .tempdir()
        .expect("a scratch folder");
    let d = tmp.path();
    let (log, cmds) = (d.join("run.vplog"), d.join("run.cmds"));
    let (ls, cs) = (log.to_str().unwrap(), cmds.to_str().unwrap());
    let out = d.join("out");
    let o = vinepilot(&[
        "sim",
        "--scenario",
        "hyqreal-lab",
        "--trials",
        "1",
        "--record",
        ls,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("recorded trial 0"));
    let o = vinepilot(&["replay", ls, "--out", cs]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("final state RowComplete"), "{text}");
    // A second replay compared with the first passes; one that would overwrite the stream it
    // compares with is refused, and the stream is unchanged.
    let first = std::fs::read(&cmds).unwrap();
    let again = d.join("again.cmds");
    let o = vinepilot(&[
        "replay",
        ls,
        "--out",
        again.to_str().unwrap(),
        "--compare",
        cs,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = vinepilot(&["replay", ls, "--out", cs, "--compare", cs]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is the input --compare"));
    assert_eq!(std::fs::read(&cmds).unwrap(), first);
    let mut cut = std::fs::read(&cmds).unwrap();
    cut.truncate(cut.len() / 2);
    let other = d.join("other.cmds");
    std::fs::write(&other, &cut).unwrap();
    let o = vinepilot(&[
        "replay",
        ls,
        "--out",
        cs,
        "--force",
        "--compare",
        other.to_str().unwrap(),
    ]);
    // Streams that differ are the work's result on valid input: exit code 1.
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("differs from the host's stream"));
    // --record cannot be combined with --compare (two methods, one log).
    let o = vinepilot(&["sim", "--compare", "--record", ls]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn corrupted_logs_are_one_line_errors_with_exit_code_2() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/logs");
    let cases = [
        ("corrupt-flipped-bit.vplog", "frame 3: CRC mismatch"),
        ("corrupt-truncated.vplog", "the log is truncated"),
        (
            "corrupt-wrong-version.vplog",
            "frame 2: protocol version 2, expected 1",
        ),
        ("small.vplog", ""),
    ];
    let tmp = tempfile::Builder::new()
        .prefix("vinepilot-vplog-bad-")
        .tempdir()
        .expect("a scratch folder");
    let out = tmp.path().join("replayed.cmds");
    for (name, msg) in cases {
        let p = dir.join(name);
        let o = vinepilot(&[
            "replay",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        if msg.is_empty() {
            assert!(o.status.success(), "{name}: {err}");
            continue;
        }
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(msg),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"));
    }
    let o = vinepilot(&[
        "replay",
        "/nonexistent.vplog",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = vinepilot(&[
        "replay",
        env!("CARGO_MANIFEST_DIR"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}
