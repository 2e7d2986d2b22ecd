//! Corrupted event logs: the fixtures in `tests/fixtures/logs/` are the corruptions of
//! `vinepilot_tests::logs::small_log()`, each refused by the core's replay with its reason.
//! (`cargo xtask qemu` runs the same files on the firmware; `targets/host/tests/vplog.rs` runs
//! them through `vinepilot replay`.) Regenerate with `VINEPILOT_UPDATE_FIXTURES=1`.

use std::path::PathBuf;
use vinepilot_core::wire::{Replay, ReplayError, WireError};
use vinepilot_tests::logs::{corruptions, small_log};

fn replay(log: &[u8]) -> Result<u32, ReplayError> {
    let mut frames = 0;
    let mut sink = |_: &[u8]| {
        frames += 1;
        Ok(())
    };
    let mut r = Box::new(Replay::new());
    r.push(log, &mut sink)?;
    r.finish(&mut sink)?;
    Ok(frames)
}

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/logs")
}

#[test]
fn the_small_log_replays() {
    let frames = replay(&small_log()).expect("a valid log");
    assert!(frames > 2, "magic, some commands, done: {frames}");
}

#[test]
fn the_committed_corruptions_are_current_and_each_is_refused() {
    let log = small_log();
    let update = std::env::var_os("VINEPILOT_UPDATE_FIXTURES").is_some();
    if update {
        std::fs::create_dir_all(dir()).unwrap();
        std::fs::write(dir().join("small.vplog"), &log).unwrap();
    }
    assert_eq!(std::fs::read(dir().join("small.vplog")).unwrap(), log);
    for (name, bytes) in corruptions(&log) {
        let path = dir().join(name);
        if update {
            std::fs::write(&path, &bytes).unwrap();
        }
        let committed = std::fs::read(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e} (VINEPILOT_UPDATE_FIXTURES=1 writes it)",
                path.display()
            )
        });
        assert_eq!(
            committed, bytes,
            "{name} is stale: VINEPILOT_UPDATE_FIXTURES=1"
        );
        let err = replay(&bytes).expect_err(name);
        let ok = match name {
            "corrupt-flipped-bit.vplog" => matches!(
                err,
                ReplayError::Frame {
                    frame: 3,
                    error: WireError::Crc
                }
            ),
            "corrupt-truncated.vplog" => err == ReplayError::Truncated,
            "corrupt-wrong-version.vplog" => {
                err == ReplayError::Frame {
                    frame: 2,
                    error: WireError::Version(2),
                }
            }
            _ => false,
        };
        assert!(ok, "{name}: {err:?}");
    }
}
