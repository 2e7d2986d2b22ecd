//! `cargo xtask`: the project's automation, one command per job (pattern: RTIC's xtask,
//! smoltcp's `ci.sh`).
//!
//! - `cargo xtask ci`: everything CI checks, in order: format, the import check, clippy
//!   `-D warnings` on all targets (as the compiler of the release test build, so the README's
//!   two commands share one build of tract), rustdoc `-D warnings` of the no_std crates, the
//!   workspace tests (release; every proptest from one fixed seed, [`ci::PROPTEST_SEED`]), the
//!   `thumbv7em-none-eabihf` builds of core and hal with and without defmt (plus clippy of the
//!   defmt build and of the firmware image), `cargo xtask qemu`, `cargo xtask size`, the Python
//!   readers (a virtual environment in `target/py-readers` with the `mcap` package and its ROS 2
//!   and protobuf decoders, from PyPI, decoding every MCAP the test step's bag tests wrote), and
//!   runs of `vinepilot demo` and `vinepilot sim` (2 trials of the default scenario, into
//!   `target/xtask-sim/`) with the binary the test step built. Every step runs even if an
//!   earlier one failed; the summary lists each with its time, and the exit code is 1 if any
//!   failed ([`ci`]).
//! - `cargo xtask qemu`: the firmware image under QEMU against the host, byte for byte
//!   ([`qemu`]).
//! - `cargo xtask size`: the image's flash and static RAM, and `size_of::<Navigator>()`
//!   ([`firmware`]).
//! - `cargo xtask fuzz --seconds N`: the cargo-fuzz targets (nightly), N seconds each
//!   ([`fuzz`]).
//! - `cargo xtask bench`: the criterion benchmarks (numbers go to `docs/performance.md`).

mod ci;
mod firmware;
mod fuzz;
mod imports;
mod qemu;
mod step;

use std::process::ExitCode;
use step::{run, step};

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
        Some("ci") => ci::ci(),
        Some("qemu") => qemu::qemu_command(),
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
