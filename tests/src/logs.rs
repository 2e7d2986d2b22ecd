//! Event logs for the tests: a small valid one, and its corruptions (the fixtures in
//! `tests/fixtures/logs/`, which `cargo xtask qemu` also runs on the firmware).

use vinepilot_core::wire::frame::crc32;
use vinepilot_core::wire::{LogWriter, MAX_FRAME, Uplink, WireEvent};
use vinepilot_core::{Config, Instant, Observation, Pose2};

/// A short log of the robust configuration: a pose, `Start`, then 30 frames of a two-sided
/// row seen from a robot walking along it.
pub fn small_log() -> Vec<u8> {
    let mut buf = vec![0u8; MAX_FRAME + 8];
    let (mut w, n) = LogWriter::start(Config::robust(), &mut buf).expect("a header fits");
    let mut log = buf[..n].to_vec();
    let mut push = |t: Instant, event: WireEvent| {
        let mut f = [0u8; MAX_FRAME];
        let n = w
            .event(&Uplink { time: t, event }, &mut f)
            .expect("the event fits");
        log.extend_from_slice(&f[..n]);
    };
    push(Instant::ZERO, WireEvent::Pose(Pose2::new(0.0, 0.0, 0.0)));
    push(Instant::ZERO, WireEvent::Start);
    for k in 1..=30u64 {
        let t = Instant::from_millis(100 * k);
        let x = 0.02 * k as f32;
        let mut batch = heapless::Vec::new();
        for i in 0..5 {
            for side in [-1.25f32, 1.25] {
                let o = Observation::new(0.8 * i as f32 + 0.6, side, t, 0.9);
                batch.push(o).expect("10 fit");
            }
        }
        push(t, WireEvent::Pose(Pose2::new(x, 0.0, 0.0)));
        push(
            t,
            WireEvent::Observations {
                depth_ok: true,
                batch,
            },
        );
    }
    let mut f = [0u8; MAX_FRAME];
    let n = w.end(&mut f).expect("the end record fits");
    log.extend_from_slice(&f[..n]);
    log
}

/// Byte ranges of the frames of a log (after the 5-byte magic), delimiters included.
fn frames(log: &[u8]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 5;
    for (i, &b) in log.iter().enumerate().skip(5) {
        if b == 0 {
            out.push(start..i + 1);
            start = i + 1;
        }
    }
    out
}

/// The corruptions of `log` the firmware and host must refuse, with their file names:
/// a flipped bit in frame 3, the log cut inside frame 5, and frame 2 re-encoded (valid CRC)
/// with protocol version 2.
pub fn corruptions(log: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let f = frames(log);
    let mut flipped = log.to_vec();
    let at = f[3].start + 4;
    flipped[at] ^= if flipped[at] == 0x04 { 0x08 } else { 0x04 };
    let truncated = log[..f[5].start + 7].to_vec();
    // Frame 2 with another version byte and a CRC that matches it.
    let mut raw = log[f[2].start..f[2].end - 1].to_vec();
    let n = cobs::decode_in_place(&mut raw).expect("our own frame decodes");
    raw.truncate(n);
    raw[0] = 2;
    let body = raw.len() - 4;
    let crc = crc32(&raw[..body]).to_le_bytes();
    raw[body..].copy_from_slice(&crc);
    let mut enc = vec![0u8; raw.len() + raw.len() / 254 + 2];
    let m = cobs::encode(&raw, &mut enc);
    let mut wrong_version = log[..f[2].start].to_vec();
    wrong_version.extend_from_slice(&enc[..m]);
    wrong_version.push(0);
    wrong_version.extend_from_slice(&log[f[2].end..]);
    vec![
        ("corrupt-flipped-bit.vplog", flipped),
        ("corrupt-truncated.vplog", truncated),
        ("corrupt-wrong-version.vplog", wrong_version),
    ]
}
