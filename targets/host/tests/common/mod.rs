//! What the command-line tests share: the binary, run to its end or under a watchdog, and
//! the folders a test writes in.
//!
//! Each test binary that declares `mod common;` uses a part of this module, so the unused
//! rest is allowed rather than warned about in each.
#![allow(dead_code, reason = "each test binary uses a part of the shared tools")]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The `vinepilot` binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_vinepilot")
}

/// Runs the binary with `args` to its end and returns its status and output.
pub fn vinepilot(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Waits for `child` (its stdout and stderr piped) for at most `limit`: `Ok` with its output
/// if it ended, `Err` with what it wrote if it ran past `limit` and was killed.
pub fn wait_within(mut child: Child, limit: Duration) -> Result<Output, Output> {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Ok(child.wait_with_output().expect("output"));
        }
        if start.elapsed() > limit {
            child.kill().expect("kill");
            return Err(child.wait_with_output().expect("reap"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Runs the binary with `args`; `None` if it ran past `limit` (it is then killed).
pub fn run_within<S: AsRef<OsStr>>(args: &[S], limit: Duration) -> Option<Output> {
    let child = Command::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    wait_within(child, limit).ok()
}

/// A scratch folder `vinepilot-{name}-…` in the system's temporary folder, removed when it is
/// dropped (the test passed or failed).
pub fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("vinepilot-{name}-"))
        .tempdir()
        .expect("a scratch folder")
}

/// The folder `name` under cargo's target/tmp, emptied: it stays after the test, for what
/// reads it afterwards (`cargo xtask ci`'s Python readers and its QEMU replay).
pub fn target_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    if d.exists() {
        std::fs::remove_dir_all(&d).expect("empty the test's folder");
    }
    std::fs::create_dir_all(&d).expect("make the test's folder");
    d
}
