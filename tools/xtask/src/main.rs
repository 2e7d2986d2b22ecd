//! `cargo xtask`: the project's automation, one command per job (pattern: RTIC's xtask,
//! smoltcp's `ci.sh`).
//!
//! - `cargo xtask ci`: everything CI checks, in order: format, the import check, clippy
//!   `-D warnings` on all targets (as the compiler of the release test build, so the README's
//!   two commands share one build of tract), rustdoc `-D warnings` of the no_std crates, the
//!   workspace tests (release; every proptest from one fixed seed, [`PROPTEST_SEED`]), the
//!   `thumbv7em-none-eabihf` builds of core and hal with and without defmt (plus clippy of the
//!   defmt build and of the firmware image), `cargo xtask qemu`, `cargo xtask size`, the Python
//!   readers (a virtual environment in `target/py-readers` with the `mcap` package and its ROS 2
//!   and protobuf decoders, from PyPI, decoding every MCAP the test step's bag tests wrote), and
//!   runs of `vinepilot demo` and `vinepilot sim` (2 trials of the default scenario, into
//!   `target/xtask-sim/`) with the binary the test step built. Every step runs even if an
//!   earlier one failed; the summary lists each with its time, and the exit code is 1 if any
//!   failed.
//! - `cargo xtask qemu`: the firmware image under QEMU against the host, byte for byte
//!   ([`firmware`]).
//! - `cargo xtask size`: the image's flash and static RAM, and `size_of::<Navigator>()`.
//! - `cargo xtask fuzz --seconds N`: the cargo-fuzz targets (nightly), N seconds each
//!   ([`fuzz`]).
//! - `cargo xtask bench`: the criterion benchmarks (numbers go to `docs/performance.md`).

mod firmware;
mod fuzz;
mod imports;

use firmware::THUMB;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

struct Step {
    name: &'static str,
    /// The program to run: cargo, unless set.
    program: Option<std::path::PathBuf>,
    args: Vec<String>,
    env: Vec<(&'static str, String)>,
    hint: &'static str,
}

impl Step {
    /// The step with `args` then `more` as its arguments.
    fn with_args(mut self, args: &[&str], more: &[&str]) -> Self {
        self.args = args.iter().chain(more).map(|a| a.to_string()).collect();
        self
    }
}

fn step(name: &'static str, args: &[&'static str]) -> Step {
    Step {
        name,
        program: None,
        args: args.iter().map(|a| a.to_string()).collect(),
        env: Vec::new(),
        hint: "",
    }
}

/// A run of the host binary the test step built (release).
fn host_step(name: &'static str, args: &[&'static str]) -> Step {
    Step {
        program: Some(firmware::host_binary()),
        hint: "the test step builds target/release/vinepilot",
        ..step(name, args)
    }
}

/// A cargo command on the no_std crates for the thumb target; `defmt` adds the defmt feature,
/// `tail` goes after the package arguments.
fn thumb_step(name: &'static str, cmd: &'static str, defmt: bool, tail: &[&'static str]) -> Step {
    let mut args = vec![
        cmd,
        "--locked",
        "-p",
        "vinepilot-core",
        "-p",
        "vinepilot-hal",
        "--target",
        THUMB,
    ];
    if defmt {
        args.extend(["--features", "vinepilot-core/defmt,vinepilot-hal/defmt"]);
    }
    args.extend(tail);
    Step {
        hint: "is the target installed? run `rustup target add thumbv7em-none-eabihf`",
        ..step(name, &args)
    }
}

/// The virtual environment of the Python readers (`cargo xtask ci` makes it).
fn py_venv() -> String {
    firmware::target_dir()
        .join("py-readers")
        .display()
        .to_string()
}
/// The venv's python, as the DDS tests read it (`VINEPILOT_PY`): an absolute path, because
/// the tests run it from folders of their own (the target dir may be relative).
fn py_python() -> String {
    let p = Path::new(&py_venv()).join("bin/python");
    std::env::current_dir()
        .map(|d| d.join(&p))
        .unwrap_or(p)
        .display()
        .to_string()
}

/// A step's environment from constant pairs.
fn owned(env: &[(&'static str, &str)]) -> Vec<(&'static str, String)> {
    env.iter().map(|&(k, v)| (k, v.to_string())).collect()
}

/// The seed of every proptest in CI's test step, unless `PROPTEST_RNG_SEED` is set: CI draws
/// the same cases on every run, so a random case cannot fail a run that changed nothing it
/// tests. A failing case is written to its `*.proptest-regressions` file, which is committed
/// with the fix. A fresh seed explores, for example
/// `PROPTEST_RNG_SEED=$RANDOM cargo xtask ci`, or `SLIP_CASES=20000 cargo test --release -p
/// vinepilot-core --test slips` (the random seed of a plain `cargo test`).
const PROPTEST_SEED: &str = "20261218";

/// The test step's environment: clippy as the compiler (one build, see `firmware::CLIPPY_ENV`)
/// and the proptest seed ([`PROPTEST_SEED`]).
fn test_env() -> Vec<(&'static str, String)> {
    let mut env = owned(firmware::CLIPPY_ENV);
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        env.push(("PROPTEST_RNG_SEED", PROPTEST_SEED.to_string()));
    }
    env
}

/// The MCAPs the test step's bag tests write under target/tmp, read back in Python.
const READER_FILES: &[&str] = &[
    "bag-round-trip/run.mcap",
    "bag-round-trip/sim/vinepilot.mcap",
    "bag-round-trip/bag/vinepilot.mcap",
    "bag-round-trip/tf/vinepilot.mcap",
    "bag-rosbags/out/vinepilot.mcap",
    "bag-bad/good.mcap",
];
/// The readers, pinned (FACTS.md: checked on these machines).
const PY_PACKAGES: &[&str] = &[
    "mcap==1.6.0",
    "mcap-ros2-support==0.6.0",
    "mcap-protobuf-support==0.6.0",
    // Cyclone DDS with its C library bundled: the DDS we did not write
    // (`tests/readers/cyclone_interop.py`).
    "cyclonedds==11.0.1",
];
/// The DDS tests (`targets/host/tests/ros2.rs`, ignored in a plain `cargo test`), run inside a
/// network namespace holding only loopback (`tests/netns/run`). With the test step's
/// arguments and environment the build is the test step's: nothing is compiled again.
const ROS2_TESTS: &[&str] = &["--test", "ros2", "--", "--ignored", "--test-threads", "1"];

fn ci_steps() -> Vec<Step> {
    let tmp = firmware::target_dir().join("tmp");
    vec![
        step("fmt", &["fmt", "--all", "--", "--check"]),
        step("imports", &["xtask", "imports"]),
        // Clippy -D warnings on every target of every crate, as the compiler of the release
        // test build (see `firmware::CLIPPY_ENV`): one build of the dependencies for the README's
        // two commands.
        Step {
            env: owned(firmware::CLIPPY_ENV),
            hint: "is clippy installed? run `rustup component add clippy`",
            ..step("clippy", &[])
        }
        .with_args(firmware::TEST_ARGS, &["--all-targets", "--no-run"]),
        Step {
            env: owned(&[("RUSTDOCFLAGS", "-D warnings")]),
            ..step(
                "rustdoc",
                &[
                    "doc",
                    "--no-deps",
                    "--locked",
                    "-p",
                    "vinepilot-core",
                    "-p",
                    "vinepilot-hal",
                ],
            )
        },
        Step {
            env: test_env(),
            ..step("test", &[])
        }
        .with_args(firmware::TEST_ARGS, &[]),
        thumb_step("thumb", "build", false, &[]),
        thumb_step("thumb+defmt", "build", true, &[]),
        thumb_step(
            "clippy thumb+defmt",
            "clippy",
            true,
            &["--", "-D", "warnings"],
        ),
        Step {
            hint: "is the target installed? run `rustup target add thumbv7em-none-eabihf`",
            ..step(
                "clippy firmware",
                &[
                    "clippy",
                    "--locked",
                    "-p",
                    "vinepilot-firmware",
                    "--target",
                    THUMB,
                    "--",
                    "-D",
                    "warnings",
                ],
            )
        },
        // Readers vinepilot did not write, from PyPI: the Python `mcap` package (with its
        // ROS 2 and protobuf decoders) and Cyclone DDS.
        Step {
            program: Some("python3".into()),
            hint: "python3 with venv is needed (Debian: apt-get install python3-venv)",
            ..step("py venv", &[])
        }
        .with_args(&["-m", "venv", &py_venv()], &[]),
        Step {
            program: Some(Path::new(&py_venv()).join("bin/pip")),
            hint: "pip installs the readers from PyPI",
            ..step("py readers install", &[])
        }
        .with_args(
            &["install", "-q", "--disable-pip-version-check"],
            PY_PACKAGES,
        ),
        // DDS discovers by multicast: these run in a namespace of their own, after the venv
        // (the Cyclone DDS interop test uses its python).
        Step {
            program: Some("tests/netns/run".into()),
            env: test_env()
                .into_iter()
                .chain([("VINEPILOT_PY", py_python())])
                .collect(),
            hint: "the DDS tests need a network namespace (root, or unprivileged user namespaces) and iproute2; .ci/run installs it",
            ..step("ros2 (netns)", &[])
        }
        .with_args(
            &std::iter::once("cargo")
                .chain(firmware::TEST_ARGS.iter().copied())
                .collect::<Vec<_>>(),
            ROS2_TESTS,
        ),
        step("qemu", &["xtask", "qemu"]),
        step("size", &["xtask", "size"]),
        host_step("demo", &["demo"]),
        // The MCAPs the bag round trip of the test step wrote (`targets/host/tests/bag.rs`,
        // under target/tmp), every channel decoded.
        Step {
            program: Some(Path::new(&py_venv()).join("bin/python")),
            hint: "the test step's bag round trip writes these files",
            args: std::iter::once("tests/readers/check_mcap.py".to_string())
                .chain(
                    READER_FILES
                        .iter()
                        .map(|f| tmp.join(f).display().to_string()),
                )
                .collect(),
            ..step("mcap readers", &[])
        },
        host_step(
            "sim",
            // The xtask's own work folder (its files are replaced on every run).
            &[
                "sim",
                "--trials",
                "2",
                "--force",
                "--out",
                "target/xtask-sim",
            ],
        ),
    ]
}

/// Test counts read from libtest's `test result:` lines.
#[derive(Default, Clone, Copy)]
struct Counts {
    passed: u64,
    failed: u64,
}

impl Counts {
    /// Adds the counts of one `test result: ok. 12 passed; 0 failed; ...` line.
    fn add_line(&mut self, line: &str) {
        let Some(rest) = line.trim().strip_prefix("test result: ") else {
            return;
        };
        for part in rest.split(';') {
            let mut words = part.split_whitespace().rev();
            let (Some(kind), Some(n)) = (words.next(), words.next()) else {
                continue;
            };
            let Ok(n) = n.parse::<u64>() else { continue };
            match kind {
                "passed" => self.passed += n,
                "failed" => self.failed += n,
                _ => {}
            }
        }
    }
}

/// Runs one step, echoing its output; returns success and the test counts it printed.
fn run(s: &Step) -> (bool, Counts) {
    let program: std::ffi::OsString = match &s.program {
        Some(p) => p.clone().into(),
        None => std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()),
    };
    let shown = s
        .program
        .as_ref()
        .map_or("cargo".into(), |p| p.display().to_string());
    println!("\n==> {shown} {}", s.args.join(" "));
    let mut cmd = Command::new(program);
    cmd.args(&s.args).stdout(Stdio::piped());
    for (k, v) in &s.env {
        cmd.env(k, v);
    }
    let mut counts = Counts::default();
    let status = cmd.spawn().and_then(|mut child| {
        if let Some(out) = child.stdout.take() {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                println!("{line}");
                counts.add_line(&line);
            }
        }
        child.wait()
    });
    let ok = match status {
        Ok(st) if st.success() => true,
        Ok(st) => {
            eprintln!("xtask: step `{}` failed ({st})", s.name);
            if !s.hint.is_empty() {
                eprintln!("xtask: hint: {}", s.hint);
            }
            false
        }
        Err(e) => {
            eprintln!("xtask: could not start `{}`: {e}", s.name);
            if !s.hint.is_empty() {
                eprintln!("xtask: hint: {}", s.hint);
            }
            false
        }
    };
    (ok, counts)
}

fn ci() -> ExitCode {
    let mut results = Vec::new();
    let mut tests = Counts::default();
    for s in ci_steps() {
        let t = Instant::now();
        let (ok, c) = run(&s);
        tests.passed += c.passed;
        tests.failed += c.failed;
        results.push((s.name, ok, t.elapsed().as_secs_f32()));
    }
    println!("\nxtask ci summary:");
    for (name, ok, secs) in &results {
        println!(
            "  {:<20} {:<6} {secs:7.1} s",
            name,
            if *ok { "ok" } else { "FAILED" }
        );
    }
    let failed = results.iter().filter(|r| !r.1).count();
    if failed == 0 {
        println!("xtask ci: all {} steps passed", results.len());
    } else {
        println!("xtask ci: {failed} of {} steps FAILED", results.len());
    }
    // The closing line: every libtest result line of the run, added up.
    println!("tests: {} passed, {} failed", tests.passed, tests.failed);
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// Prints the median of every criterion benchmark under `target/criterion` (from its
/// `new/estimates.json`), with the 95 % confidence interval of the median.
fn print_medians() {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.ends_with("new/estimates.json") {
                out.push(p);
            }
        }
    }
    fn human(ns: f64) -> String {
        if ns >= 1e6 {
            format!("{:.2} ms", ns / 1e6)
        } else if ns >= 1e3 {
            format!("{:.1} µs", ns / 1e3)
        } else {
            format!("{ns:.1} ns")
        }
    }
    let root = std::path::Path::new("target/criterion");
    let mut files = Vec::new();
    walk(root, &mut files);
    files.sort();
    println!("\n| benchmark | median | 95 % CI of the median |\n|---|---|---|");
    for f in files {
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        let m = &v["median"];
        let (Some(p), Some(lo), Some(hi)) = (
            m["point_estimate"].as_f64(),
            m["confidence_interval"]["lower_bound"].as_f64(),
            m["confidence_interval"]["upper_bound"].as_f64(),
        ) else {
            continue;
        };
        let name = f
            .strip_prefix(root)
            .ok()
            .and_then(|r| r.parent()?.parent())
            .map(|r| r.display().to_string())
            .unwrap_or_default();
        println!("| {name} | {} | {} – {} |", human(p), human(lo), human(hi));
    }
}

fn usage() -> ExitCode {
    eprintln!(
        "usage: cargo xtask <command>\n\n\
         commands:\n  \
         ci      format, clippy, rustdoc, tests, thumbv7em builds (with and without defmt), qemu, size, demo, sim\n  \
         qemu    the firmware image under QEMU on every scenario's log, compared byte for byte with the host\n  \
         size    flash and static RAM of the firmware image (budgets 96 KiB / 16 KiB), size_of::<Navigator>()\n  \
         fuzz    cargo-fuzz targets on nightly: `cargo xtask fuzz [--seconds N] [TARGET...]` (default 60 s each)\n  \
         bench   criterion benchmarks of the core (extra arguments go to criterion)\n  \
         imports every crate's module imports, and any cycle among them (fails on one)\n  \
         help    this text"
    );
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("qemu") => firmware::qemu_command(),
        Some("size") => firmware::size_command(),
        Some("fuzz") => fuzz::fuzz_command(&args[1..]),
        Some("imports") => imports::imports_command(),
        Some("bench") => {
            let mut s = step(
                "bench",
                &[
                    "bench",
                    "--locked",
                    "-p",
                    "vinepilot-core",
                    "--bench",
                    "core",
                ],
            );
            if args.len() > 1 {
                s.args.push("--".into());
                s.args
                    .extend(args.iter().skip(1).filter(|a| a.as_str() != "--").cloned());
            }
            if run(&s).0 {
                print_medians();
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Some("help" | "--help" | "-h") => {
            usage();
            ExitCode::SUCCESS
        }
        _ => usage(),
    }
}

#[cfg(test)]
mod tests {
    use super::Counts;

    #[test]
    fn libtest_result_lines_are_added_up() {
        let mut c = Counts::default();
        c.add_line("test result: ok. 60 passed; 0 failed; 0 ignored; 0 measured; 0 filtered out; finished in 0.00s");
        c.add_line(
            "test result: FAILED. 4 passed; 1 failed; 0 ignored; 0 measured; 0 filtered out",
        );
        c.add_line("running 3 tests");
        c.add_line("test foo ... ok");
        assert_eq!((c.passed, c.failed), (64, 1));
    }
}
