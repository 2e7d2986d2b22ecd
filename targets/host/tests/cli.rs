//! The command line: bad scenario input is a one-line error with file, line and column and exit
//! code 2; a good run writes both files.

mod common;
use common::{scratch, vinepilot};

#[test]
fn bad_scenarios_are_one_line_errors_with_exit_code_2() {
    let tmp = scratch("cli-bad");
    let d = tmp.path();
    let cases = [
        (
            "syntax.toml",
            "schema = 1\nname = \"x\nrobot = \"hyqreal\"\n",
            ":2:",
        ),
        (
            "unknown.toml",
            "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[world]\nvines = 3\n",
            ":5:1: unknown field `vines`",
        ),
        (
            "impossible.toml",
            "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[world]\nspacing_m = 0\n",
            ":5:13: spacing_m must be a finite number from 0.2 to 10 metres",
        ),
        (
            "robot.toml",
            "schema = 1\nname = \"x\"\nrobot = \"spot\"\n",
            ":3:9:",
        ),
    ];
    for (file, text, want) in cases {
        let p = d.join(file);
        std::fs::write(&p, text).unwrap();
        let out = vinepilot(&[
            "sim",
            "--scenario",
            p.to_str().unwrap(),
            "--out",
            d.join("out").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{file}: one line: {err}");
        assert!(
            err.contains(&format!("{}{want}", p.display())),
            "{file}: {err}"
        );
        assert!(!err.contains("panicked"), "{file}: {err}");
    }
    let missing = vinepilot(&["sim", "--scenario", "no-such-scenario"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("`vinepilot scenarios` lists them"));
    let show = vinepilot(&["scenarios", "show", "nope"]);
    assert_eq!(show.status.code(), Some(2));
}

#[test]
fn a_run_writes_the_report_and_the_map() {
    let tmp = scratch("cli-good");
    let d = tmp.path();
    let out = vinepilot(&[
        "sim",
        "--scenario",
        "hyqreal-lab",
        "--trials",
        "2",
        "--no-timing",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["schema"], "vinepilot.report.v1");
    assert_eq!(report["trials"], 2);
    assert!(report["timing"].is_null());
    let svg = std::fs::read_to_string(d.join("map.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("true vines") && svg.contains("waypoint error"),
        "map.svg with legend and histogram"
    );
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("vines visited"), "{summary}");
    let shown = vinepilot(&["scenarios", "show", "fog"]);
    assert!(String::from_utf8_lossy(&shown.stdout).contains("fog_visibility_m"));
}

/// Every subcommand, given one bad input, fails with exit code 2 and one `error:` line that
/// names what was wrong; nothing panics.
#[test]
fn every_subcommand_refuses_a_bad_input_with_one_line_and_exit_code_2() {
    let tmp = scratch("cli-every");
    let d = tmp.path();
    let missing = d.join("missing.png");
    let m = missing.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let cases: Vec<(&str, Vec<&str>, &str)> = vec![
        (
            "sim",
            vec!["sim", "--scenario", "no-such-scenario", "--out", o],
            "no-such-scenario",
        ),
        (
            "sim (value)",
            vec!["sim", "--trials", "0", "--out", o],
            "--trials",
        ),
        ("replay", vec!["replay", m, "--out", o], "missing.png"),
        ("bag", vec!["bag", m, "--out", o], "missing.png"),
        ("node (params)", vec!["node", "--params", m], "missing.png"),
        (
            "node (domain)",
            vec!["node", "--domain-id", "233"],
            "--domain-id",
        ),
        (
            "node (record-commands without record)",
            vec!["node", "--record-commands", m],
            "--record",
        ),
        (
            "sim-robot (oracle)",
            vec!["sim-robot", "--scenario", "field-row"],
            "render",
        ),
        (
            "sim-robot (scenario)",
            vec!["sim-robot", "--scenario", "no-such-scenario"],
            "no-such-scenario",
        ),
        ("bag (value)", vec!["bag", m, "--task-s=-1"], "--task-s"),
        (
            "sim --bag (oracle)",
            vec!["sim", "--bag", m, "--out", o],
            "render",
        ),
        (
            "detect",
            vec![
                "detect", "--rgb", m, "--depth", m, "--camera", "d435", "--out", o,
            ],
            "missing.png",
        ),
        ("segment", vec!["segment", m, "--out", o], "missing.png"),
        (
            "segment (working px)",
            vec!["segment", m, "--working-px", "100", "--out", o],
            "multiple of 16",
        ),
        (
            "detect (working px with --colour)",
            vec![
                "detect",
                "--rgb",
                m,
                "--depth",
                m,
                "--camera",
                "d435",
                "--colour",
                "--working-px",
                "128",
            ],
            "--working-px",
        ),
        ("seg-eval", vec!["seg-eval", "--dataset", m], "missing.png"),
        (
            "render-scenes",
            vec!["render-scenes", "--out", o, "--count", "0"],
            "--count",
        ),
        (
            "scenarios",
            vec!["scenarios", "show", "no-such-scenario"],
            "no-such-scenario",
        ),
        ("demo", vec!["demo", "--spacing-m=-1"], "metres"),
        ("unknown", vec!["no-such-command"], "no-such-command"),
    ];
    for (what, args, names) in cases {
        let r = vinepilot(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{what}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
        assert!(err.starts_with("error: "), "{what}: {err}");
        assert!(err.contains(names), "{what}: names `{names}`: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    // The rule is in the help text.
    let help = vinepilot(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&help.stdout).contains("Exit codes: 0 success; 2 bad input"));
}
