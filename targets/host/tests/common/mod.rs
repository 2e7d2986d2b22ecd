//! What the command-line tests share: running the binary under a watchdog.

use std::ffi::OsStr;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The `vinepilot` binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_vinepilot")
}

/// Runs the binary with `args`; `None` if it ran past `limit` (it is then killed).
pub fn run_within<S: AsRef<OsStr>>(args: &[S], limit: Duration) -> Option<Output> {
    let mut child = Command::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        if start.elapsed() > limit {
            child.kill().expect("kill");
            child.wait().expect("reap");
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
