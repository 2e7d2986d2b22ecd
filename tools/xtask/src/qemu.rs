//! `cargo xtask qemu`: the co-processor image under QEMU, compared with the host byte for byte.
//!
//! Builds the image (profile `firmware`), records one log per built-in scenario with the host
//! (`vinepilot sim --record`), replays each on the host (`vinepilot replay`) and under
//! `qemu-system-arm -machine mps2-an386` with a timeout, and compares the two command streams;
//! then runs the corrupted logs in `tests/fixtures/logs/` on both and checks that each is refused
//! with an `error:` line and no panic. Everything goes to `target/qemu/`.

use crate::firmware::{
    CLIPPY_ENV, TEST_ARGS, THUMB, build_image, cargo, host_binary, image, ok, target_dir,
};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Duration;

/// QEMU gets this long per log before it is killed.
const QEMU_TIMEOUT: Duration = Duration::from_secs(300);

/// Builds the image and the host binary.
fn build() -> Result<(), String> {
    println!("building the image ({THUMB}, profile firmware) and the host binary");
    build_image()?;
    // The same build as the test step's, so CI builds it once.
    let mut c = cargo();
    c.args(TEST_ARGS).args(["--all-targets", "--no-run"]);
    for (k, v) in CLIPPY_ENV {
        c.env(k, v);
    }
    ok(&mut c, "building the host binary")?;
    Ok(())
}

/// Runs the image on `log` under QEMU, writing the command stream to `out`; returns whether
/// it exited 0 and its text output.
fn qemu(log: &Path, out: &Path) -> Result<(bool, String), String> {
    let _ = std::fs::remove_file(out);
    let cfg = format!(
        "enable=on,target=native,arg=vinepilot-firmware,arg={},arg={}",
        log.display(),
        out.display()
    );
    let mut child = Command::new("qemu-system-arm")
        .args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic"])
        .args(["-monitor", "none", "-serial", "none"])
        .args(["-semihosting-config", &cfg, "-kernel"])
        .arg(image())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| {
            format!("cannot start qemu-system-arm ({e}); install it: `apt-get install -y qemu-system-arm`")
        })?;
    let started = std::time::Instant::now();
    loop {
        match child.try_wait().map_err(|e| e.to_string())? {
            Some(_) => break,
            None if started.elapsed() > QEMU_TIMEOUT => {
                let _ = child.kill();
                return Err(format!(
                    "{}: QEMU did not exit within {} s",
                    log.display(),
                    QEMU_TIMEOUT.as_secs()
                ));
            }
            None => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    let o = child.wait_with_output().map_err(|e| e.to_string())?;
    // defmt frames are binary; the image's own `error:` / `panic:` lines are text.
    let text =
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    Ok((o.status.success(), text))
}

/// The firmware's `error: …` or `panic: …` line in its output.
fn message_line(text: &str) -> Option<&str> {
    ["panic: ", "error: "]
        .iter()
        .find_map(|k| text.find(k).map(|i| &text[i..]))
        .map(|s| s.lines().next().unwrap_or(s).trim_end())
}

fn scenarios() -> Result<Vec<String>, String> {
    let o = ok(
        Command::new(host_binary()).arg("scenarios"),
        "listing the scenarios",
    )?;
    Ok(String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| {
            n.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
        })
        .map(str::to_string)
        .collect())
}

/// One scenario: record, replay on host and on QEMU, compare. Returns the difference, if any.
fn check_scenario(dir: &Path, name: &str) -> Result<Option<String>, String> {
    let log = dir.join(format!("{name}.vplog"));
    let mut c = Command::new(host_binary());
    c.args([
        "sim",
        "--scenario",
        name,
        "--trials",
        "1",
        "--no-timing",
        // The xtask's own work folder: last run's files are replaced.
        "--force",
        "--record",
    ])
    .arg(&log)
    .arg("--out")
    .arg(dir.join(name));
    ok(&mut c, &format!("recording {name}"))?;
    compare_log(dir, name, &log)
}

/// Replays `log` on the host and under QEMU; `Some` says how the streams differ.
fn compare_log(dir: &Path, name: &str, log: &Path) -> Result<Option<String>, String> {
    let (host, fw) = (
        dir.join(format!("{name}.host.cmds")),
        dir.join(format!("{name}.fw.cmds")),
    );
    ok(
        Command::new(host_binary())
            .arg("replay")
            .arg(log)
            .arg("--force")
            .arg("--out")
            .arg(&host),
        "host replay",
    )?;
    let (success, text) = qemu(log, &fw)?;
    if !success {
        return Ok(Some(format!(
            "the firmware failed: {}",
            message_line(&text).unwrap_or("(no message)")
        )));
    }
    let (a, b) = (
        std::fs::read(&host).map_err(|e| e.to_string())?,
        std::fs::read(&fw).unwrap_or_default(),
    );
    if a == b {
        println!(
            "  {name:<24} identical ({} bytes, log {} bytes)",
            a.len(),
            std::fs::metadata(log).map_or(0, |m| m.len())
        );
        return Ok(None);
    }
    // The host binary decodes both streams and names the first differing frame.
    let o = Command::new(host_binary())
        .arg("replay")
        .arg(log)
        .arg("--force")
        .arg("--out")
        .arg(dir.join(format!("{name}.host-again.cmds")))
        .arg("--compare")
        .arg(&fw)
        .output();
    let detail = o
        .map(|o| String::from_utf8_lossy(&o.stderr).trim().to_string())
        .unwrap_or_default();
    Ok(Some(format!(
        "command streams differ ({} vs {} bytes) {detail}",
        a.len(),
        b.len()
    )))
}

/// The corrupted logs: each must be refused by host and firmware, with a message.
fn check_corrupt(dir: &Path) -> Result<u32, String> {
    let fixtures = PathBuf::from("tests/fixtures/logs");
    let mut bad = 0;
    let mut files: Vec<_> = std::fs::read_dir(&fixtures)
        .map_err(|e| format!("{}: {e}", fixtures.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("corrupt-"))
        })
        .collect();
    files.sort();
    for log in &files {
        let host = Command::new(host_binary())
            .arg("replay")
            .arg(log)
            .arg("--force")
            .arg("--out")
            .arg(dir.join("corrupt.host.cmds"))
            .output()
            .map_err(|e| e.to_string())?;
        let host_msg = String::from_utf8_lossy(&host.stderr).trim().to_string();
        let (success, text) = qemu(log, &dir.join("corrupt.fw.cmds"))?;
        let fw_msg = message_line(&text).unwrap_or("").to_string();
        let name = log
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let good = host.status.code() == Some(2)
            && host_msg.starts_with("error: ")
            && !success
            && fw_msg.starts_with("error: ");
        println!(
            "  {name:<24} host: {host_msg}\n  {:<24} firmware: {fw_msg}",
            ""
        );
        if !good {
            bad += 1;
            println!(
                "  {name:<24} NOT refused cleanly by both (host exit {:?}, firmware success {success})",
                host.status.code()
            );
        }
    }
    if files.is_empty() {
        return Err(format!("no corrupt-*.vplog in {}", fixtures.display()));
    }
    Ok(bad)
}

/// `cargo xtask qemu`.
pub fn qemu_command() -> ExitCode {
    let run = || -> Result<bool, String> {
        build()?;
        let dir = target_dir().join("qemu");
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let names = scenarios()?;
        println!(
            "replaying {} scenario logs on the host and under QEMU",
            names.len()
        );
        let mut differ = 0;
        for n in &names {
            if let Some(d) = check_scenario(&dir, n)? {
                differ += 1;
                println!("  {n:<24} DIFFERENT: {d}");
            }
        }
        // The live ROS 2 node's recordings of the closed loop (the ros2 step, before this
        // one, writes them): a live run replays on the firmware as a simulated one does.
        let mut total = names.len();
        for mode in ["topic", "nav2"] {
            let log = target_dir().join(format!("tmp/ros2-loop-{mode}/node.vplog"));
            if !log.exists() {
                println!("  node-{mode:<19} no recording (run the ros2 step first)");
                continue;
            }
            total += 1;
            let name = format!("node-{mode}");
            if let Some(d) = compare_log(&dir, &name, &log)? {
                differ += 1;
                println!("  {name:<24} DIFFERENT: {d}");
            }
        }
        println!("corrupted logs (tests/fixtures/logs):");
        let bad = check_corrupt(&dir)?;
        println!(
            "qemu: {} of {} logs byte-identical between QEMU and host; corrupted logs refused cleanly: {}",
            total - differ,
            total,
            if bad == 0 { "all" } else { "NOT all" }
        );
        Ok(differ == 0 && bad == 0)
    };
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("xtask qemu: {e}");
            ExitCode::FAILURE
        }
    }
}
