//! Every input kept in `tests/fuzz/regressions/<target>/` (past fuzzer crashes, fixed) runs
//! through its target's body again on stable, in CI.

use std::path::Path;

fn run_all(target: &str, body: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/regressions")
        .join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        if e.path().is_file() {
            body(&std::fs::read(e.path()).unwrap());
            n += 1;
        }
    }
    n
}

#[test]
fn frame_decoder_regressions() {
    let n = run_all("frame_decoder", vinepilot_tests::fuzz::frame_decoder);
    println!("{n} frame_decoder regression inputs");
}

#[test]
fn navigator_regressions() {
    let n = run_all("navigator", vinepilot_tests::fuzz::navigator);
    println!("{n} navigator regression inputs");
}
