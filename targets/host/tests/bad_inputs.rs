//! The regression corpus of bad inputs (issue 14): every subcommand, every class of mistake
//! (data that would be lost, unbounded work, bad values, corrupt files, late checks, messages).
//! Each case must exit with code 2 and one `error: …` line of at most 240 characters (plus
//! the prefix), and leave every file of the fixture folder as it was: same names, same bytes.
//! A case that runs past a minute is a hang and fails. `VINEPILOT_SHOW_ERRORS=1` prints every
//! case's message.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

mod common;
#[path = "bad_inputs/fixtures.rs"]
mod fixtures;
use common::{bin, run_within as run};
use fixtures::{HEAD, fixtures, snapshot};

/// A table of `NAME | VALUE` lines (`#` starts a comment; `\\n` in a value is a new line).
fn table(file: &str) -> Vec<(String, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bad-inputs")
        .join(file);
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (n, v) = l
                .split_once('|')
                .unwrap_or_else(|| panic!("not `NAME | VALUE`: {l}"));
            (n.trim().to_string(), v.trim().replace("\\n", "\n"))
        })
        .collect()
}

#[test]
fn every_bad_input_is_refused_with_exit_2_in_one_line_and_no_file_changes() {
    let root = std::env::temp_dir().join(format!("vinepilot-bad-{}", std::process::id()));
    if root.exists() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    let f = root.join("fixtures");
    fixtures(&f);
    let scenarios = table("scenarios.txt");
    for (name, text) in &scenarios {
        std::fs::write(
            f.join(format!("sc-{}.toml", name.replace(' ', "-"))),
            format!("{HEAD}{text}"),
        )
        .unwrap();
    }
    let yolo = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/yolo/tiny-yoloseg.onnx");
    let mut cases: Vec<(String, Vec<String>)> = Vec::new();
    for (name, _) in &scenarios {
        let p = f.join(format!("sc-{}.toml", name.replace(' ', "-")));
        cases.push((
            format!("scenario: {name}"),
            vec!["sim".into(), "--scenario".into(), p.display().to_string()],
        ));
    }
    for (i, (name, args)) in table("commands.txt").iter().enumerate() {
        // An empty folder: each case's own, outside the fixtures.
        let o = root.join(format!("out-{i}"));
        std::fs::create_dir_all(&o).unwrap();
        let args = args
            .replace("{F}", &f.display().to_string())
            .replace("{O}", &o.display().to_string())
            .replace("{Y}", &yolo.display().to_string());
        cases.push((
            name.to_string(),
            args.split_whitespace().map(String::from).collect(),
        ));
    }
    assert!(cases.len() >= 100, "{} cases", cases.len());
    let mut failures = Vec::new();
    for (name, mut args) in cases {
        if args.first().is_some_and(|a| a == "sim") && !args.iter().any(|a| a == "--out") {
            args.push("--out".into());
            args.push(root.join("out-sim").display().to_string());
        }
        let before = snapshot(&f);
        let Some(out) = run(&args, Duration::from_secs(60)) else {
            failures.push(format!("{name}: still running after 60 s (a hang)"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let line = err.trim_end();
        if std::env::var_os("VINEPILOT_SHOW_ERRORS").is_some() {
            eprintln!("{name:40} {line}");
        }
        if out.status.code() != Some(2) {
            failures.push(format!(
                "{name}: exit {:?}, expected 2: {line}",
                out.status.code()
            ));
        }
        if line.lines().count() != 1 || !line.starts_with("error: ") || line.contains("panicked") {
            failures.push(format!("{name}: not one `error:` line: {line:?}"));
        }
        if line.chars().count() > 7 + 240 {
            failures.push(format!("{name}: {} characters", line.chars().count()));
        }
        let after = snapshot(&f);
        if after != before {
            let changed: Vec<_> = after
                .iter()
                .filter(|(p, s)| before.get(*p) != Some(s))
                .map(|(p, _)| p.display().to_string())
                .chain(
                    before
                        .keys()
                        .filter(|p| !after.contains_key(*p))
                        .map(|p| p.display().to_string()),
                )
                .collect();
            failures.push(format!("{name}: changed {changed:?}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn what_is_legal_runs_keeps_name_bytes_and_reuses_its_own_folder() {
    let root = std::env::temp_dir().join(format!("vinepilot-legal-{}", std::process::id()));
    if root.exists() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    std::fs::create_dir_all(&root).unwrap();
    let s = |v: &[&str]| v.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    let ok = |args: Vec<String>| {
        let o = run(&args, Duration::from_secs(120)).expect("no hang");
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    // The command's own folder is reused: the second run replaces its files.
    let out = root.join("out").display().to_string();
    for _ in 0..2 {
        ok(s(&[
            "sim",
            "--scenario",
            "hyqreal-lab",
            "--trials",
            "1",
            "--out",
            &out,
        ]));
    }
    // A user's folder only with --force, and only the command's files change.
    let mine = root.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("report.json"), b"old").unwrap();
    std::fs::write(mine.join("notes.txt"), b"keep me").unwrap();
    let m = mine.display().to_string();
    ok(s(&[
        "sim",
        "--scenario",
        "hyqreal-lab",
        "--trials",
        "1",
        "--out",
        &m,
        "--force",
    ]));
    assert_ne!(std::fs::read(mine.join("report.json")).unwrap(), b"old");
    assert_eq!(std::fs::read(mine.join("notes.txt")).unwrap(), b"keep me");
    #[cfg(unix)]
    {
        // Names that are not UTF-8 keep their bytes: two images, two masks.
        use std::os::unix::ffi::OsStrExt;
        let img = image::RgbImage::from_pixel(64, 48, image::Rgb([120, 90, 60]));
        let mut paths = Vec::new();
        for stem in [&b"\xffa"[..], &b"\xfeb"[..]] {
            let mut name = stem.to_vec();
            name.extend_from_slice(b".png");
            let p = root.join(std::ffi::OsStr::from_bytes(&name));
            img.save_with_format(&p, image::ImageFormat::Png).unwrap();
            paths.push(p);
        }
        let masks = root.join("masks");
        let mut cmd = Command::new(bin());
        cmd.arg("segment").args(&paths).arg("--out").arg(&masks);
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for stem in [&b"\xffa"[..], &b"\xfeb"[..]] {
            let mut name = stem.to_vec();
            name.extend_from_slice(b"_mask.png");
            assert!(masks.join(std::ffi::OsStr::from_bytes(&name)).exists());
        }
    }
    std::fs::remove_dir_all(&root).unwrap();
}
