//! `cargo xtask qemu` and `cargo xtask size`: the co-processor image under QEMU, compared
//! with the host byte for byte, and its flash and RAM.
//!
//! `qemu`: builds the image (profile `firmware`), records one log per built-in scenario with
//! the host (`vinepilot sim --record`), replays each on the host (`vinepilot replay`) and
//! under `qemu-system-arm -machine mps2-an386` with a timeout, and compares the two command
//! streams; then runs the corrupted logs in `tests/fixtures/logs/` on both and checks that each
//! is refused with an `error:` line and no panic. Everything goes to `target/qemu/`.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Duration;

/// The firmware target.
pub const THUMB: &str = "thumbv7em-none-eabihf";
/// Cargo's target directory (`CARGO_TARGET_DIR`, or `target`).
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| PathBuf::from("target"), PathBuf::from)
}

/// Where the image is.
fn image() -> PathBuf {
    target_dir().join("thumbv7em-none-eabihf/firmware/vinepilot-firmware")
}

/// The host binary the test step builds (release, the README's main command's profile).
pub fn host_binary() -> PathBuf {
    target_dir().join("release/vinepilot")
}

/// The workspace's tests, built and run in the release profile: the profile of the README's
/// main command (`cargo run --release -- sim`), so the two share one build of tract-onnx and
/// the other heavy dependencies.
pub const TEST_ARGS: &[&str] = &["test", "--workspace", "--release", "--locked"];

/// Clippy as the compiler of the workspace's own crates in that build, `-D warnings`: the lints
/// run while the tests compile (what `cargo clippy` does, with `cargo check`, would check every
/// dependency a second time). Cargo applies `RUSTC_WORKSPACE_WRAPPER` to workspace members
/// only, so the dependencies' build is the main command's; `CLIPPY_ARGS` is how `cargo clippy`
/// hands its arguments to `clippy-driver`.
pub const CLIPPY_ENV: &[(&str, &str)] = &[
    ("RUSTC_WORKSPACE_WRAPPER", "clippy-driver"),
    (
        "CLIPPY_ARGS",
        "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__",
    ),
];
/// QEMU gets this long per log before it is killed.
const QEMU_TIMEOUT: Duration = Duration::from_secs(300);
/// Budgets of `cargo xtask size`, bytes.
const FLASH_BUDGET: u64 = 96 * 1024;
const RAM_BUDGET: u64 = 16 * 1024;

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn ok(cmd: &mut Command, what: &str) -> Result<std::process::Output, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start {:?}: {e}", cmd.get_program()))?;
    if !out.status.success() {
        return Err(format!(
            "{what} failed ({}):\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(out)
}

/// Builds the image (profile `firmware`, defmt at `info`), the one `qemu` and `size` use.
fn build_image() -> Result<(), String> {
    let mut c = cargo();
    c.args([
        "build",
        "--locked",
        "-p",
        "vinepilot-firmware",
        "--target",
        THUMB,
    ])
    .args(["--profile", "firmware"])
    .env("DEFMT_LOG", "info");
    ok(
        &mut c,
        "building the firmware (is the target installed? `rustup target add thumbv7em-none-eabihf`)",
    )?;
    Ok(())
}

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

/// The sysroot's `llvm-size` (component llvm-tools-preview).
fn llvm_size() -> Result<PathBuf, String> {
    let o = ok(
        Command::new("rustc").args(["--print", "sysroot"]),
        "rustc --print sysroot",
    )?;
    let v = ok(Command::new("rustc").arg("-vV"), "rustc -vV")?;
    let host = String::from_utf8_lossy(&v.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_string))
        .ok_or("rustc -vV names no host")?;
    let p = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim())
        .join("lib/rustlib")
        .join(host)
        .join("bin/llvm-size");
    if p.exists() {
        Ok(p)
    } else {
        Err(format!(
            "{} is missing: run `rustup component add llvm-tools-preview`",
            p.display()
        ))
    }
}

/// `cargo xtask size`.
pub fn size_command() -> ExitCode {
    let run = || -> Result<bool, String> {
        build_image()?;
        let o = ok(
            Command::new(llvm_size()?).arg("-A").arg(image()),
            "llvm-size",
        )?;
        let text = String::from_utf8_lossy(&o.stdout);
        let sec = |name: &str| -> u64 {
            text.lines()
                .find(|l| l.split_whitespace().next() == Some(name))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
                .unwrap_or(0)
        };
        let flash = sec(".vector_table") + sec(".text") + sec(".rodata") + sec(".data");
        let ram = sec(".data") + sec(".bss") + sec(".uninit");
        let t = ok(
            cargo().args([
                "test",
                "--locked",
                "-q",
                "-p",
                "vinepilot-core",
                "--lib",
                "print_sizes",
                "--",
                "--nocapture",
            ]),
            "size_of::<Navigator>()",
        )?;
        let sizes: Vec<String> = String::from_utf8_lossy(&t.stdout)
            .lines()
            .filter(|l| l.starts_with("size_of"))
            .map(str::to_string)
            .collect();
        println!(
            "image {} (profile firmware: opt-level s, fat LTO)",
            image().display()
        );
        println!(
            "  flash       {flash:>7} bytes ({:.1} KiB; budget {} KiB): .vector_table + .text + .rodata + .data",
            flash as f64 / 1024.0,
            FLASH_BUDGET / 1024
        );
        println!(
            "  static RAM  {ram:>7} bytes ({:.1} KiB; budget {} KiB): .data + .bss + .uninit, the stack not included",
            ram as f64 / 1024.0,
            RAM_BUDGET / 1024
        );
        for s in &sizes {
            println!("  {s}");
        }
        Ok(flash <= FLASH_BUDGET && ram <= RAM_BUDGET)
    };
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("xtask size: over budget");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("xtask size: {e}");
            ExitCode::FAILURE
        }
    }
}
