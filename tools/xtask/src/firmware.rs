//! `cargo xtask size`: the co-processor image's flash and static RAM against their budgets, and
//! `size_of::<Navigator>()`; and what the commands share: the firmware target, where the image
//! and the host binary are, the image's build, and the arguments and environment of the release
//! test build (the build of the host binary). `cargo xtask qemu` is [`crate::qemu`].

use std::path::PathBuf;
use std::process::{Command, ExitCode};

/// The firmware target.
pub const THUMB: &str = "thumbv7em-none-eabihf";
/// Cargo's target directory (`CARGO_TARGET_DIR`, or `target`).
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| PathBuf::from("target"), PathBuf::from)
}

/// Where the image is.
pub fn image() -> PathBuf {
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
/// Budgets of `cargo xtask size`, bytes.
const FLASH_BUDGET: u64 = 96 * 1024;
const RAM_BUDGET: u64 = 16 * 1024;

/// Cargo: the one that runs xtask (`CARGO`), or `cargo`.
pub fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// Runs `cmd`: its output if it exited 0, else an error naming `what`, with the output.
pub fn ok(cmd: &mut Command, what: &str) -> Result<std::process::Output, String> {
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
pub fn build_image() -> Result<(), String> {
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
