//! `cargo xtask fuzz [--seconds N | --runs N] [TARGET...]`: the cargo-fuzz targets in
//! `tests/fuzz/` (`frame_decoder`, `navigator`), each for N seconds (default 60) or N
//! executions, on nightly, with
//! `tests/fuzz/regressions/<target>/` (inputs of past crashes, also replayed by
//! `tests/tests/fuzz_regressions.rs` in CI) in the corpus. Prints each target's executions from
//! libFuzzer's closing `Done N runs in S second(s)` line; exits 1 if a target crashed (its
//! input is in `tests/fuzz/artifacts/<target>/`: move it to `regressions/` with the fix).
//!
//! Needs `cargo install cargo-fuzz` and a nightly toolchain; not part of `cargo xtask ci`,
//! whose proptest equivalents (`tests/tests/wire_props.rs`) run on stable.

use std::io::{BufRead, BufReader};
use std::process::{Command, ExitCode, Stdio};

/// The targets.
const TARGETS: [&str; 2] = ["frame_decoder", "navigator"];

/// Longest input of each target, bytes: the navigator's 1,024 bytes make streams of up to
/// about 100 events (a longer stream is mostly more of the same, and slower per execution).
fn max_len(target: &str) -> u32 {
    if target == "navigator" { 1024 } else { 4096 }
}
/// The fuzz crate.
const DIR: &str = "tests/fuzz";

/// The run count in a libFuzzer `Done 123 runs in 60 second(s)` line.
fn runs(line: &str) -> Option<u64> {
    line.strip_prefix("Done ")?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// How long each target runs.
#[derive(Clone, Copy)]
enum Budget {
    Seconds(u64),
    Runs(u64),
}

/// Runs one target; returns its executions and seconds, or why it failed.
fn run_target(target: &str, budget: Budget) -> Result<(u64, f64), String> {
    let corpus = format!("{DIR}/corpus/{target}");
    let regressions = format!("{DIR}/regressions/{target}");
    for d in [&corpus, &regressions] {
        std::fs::create_dir_all(d).map_err(|e| format!("{d}: {e}"))?;
    }
    let limit = match budget {
        Budget::Seconds(s) => format!("-max_total_time={s}"),
        Budget::Runs(n) => format!("-runs={n}"),
    };
    let started = std::time::Instant::now();
    let mut child = Command::new("cargo")
        .args(["+nightly", "fuzz", "run", "--fuzz-dir", DIR, "-O", target])
        .args([&corpus, &regressions])
        .args([
            "--",
            &limit,
            &format!("-max_len={}", max_len(target)),
            "-print_final_stats=1",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            format!(
                "cannot start cargo +nightly fuzz ({e}); install it: `cargo install cargo-fuzz`"
            )
        })?;
    let mut total = None;
    if let Some(err) = child.stderr.take() {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if let Some(n) = runs(&line) {
                total = Some(n);
            }
            if line.starts_with("Done ") || line.contains("ERROR") || line.contains("panicked") {
                eprintln!("{target}: {line}");
            }
        }
    }
    let st = child.wait().map_err(|e| e.to_string())?;
    match (st.success(), total) {
        (true, Some(n)) => Ok((n, started.elapsed().as_secs_f64())),
        (true, None) => Err(format!("{target}: libFuzzer printed no `Done` line")),
        (false, _) => Err(format!(
            "{target}: crashed or failed ({st}); the input is in {DIR}/artifacts/{target}/"
        )),
    }
}

/// `cargo xtask fuzz`.
pub fn fuzz_command(args: &[String]) -> ExitCode {
    let mut budget = Budget::Seconds(60);
    let mut targets = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            flag @ ("--seconds" | "--runs") => match it.next().and_then(|s| s.parse().ok()) {
                Some(n) if n > 0 && flag == "--seconds" => budget = Budget::Seconds(n),
                Some(n) if n > 0 => budget = Budget::Runs(n),
                _ => {
                    eprintln!("xtask fuzz: {flag} needs a positive whole number");
                    return ExitCode::from(2);
                }
            },
            t if TARGETS.contains(&t) => targets.push(t),
            other => {
                eprintln!(
                    "xtask fuzz: unknown argument `{other}` (targets: {})",
                    TARGETS.join(", ")
                );
                return ExitCode::from(2);
            }
        }
    }
    if targets.is_empty() {
        targets.extend(TARGETS);
    }
    let mut failed = false;
    for t in targets {
        match run_target(t, budget) {
            Ok((n, s)) => println!("fuzz {t}: {n} executions in {s:.0} s, no crash"),
            Err(e) => {
                eprintln!("xtask fuzz: {e}");
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn libfuzzer_done_lines_give_the_run_count() {
        assert_eq!(
            super::runs("Done 12345678 runs in 61 second(s)"),
            Some(12_345_678)
        );
        assert_eq!(super::runs("#1024 pulse cov: 10"), None);
    }
}
