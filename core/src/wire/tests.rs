//! Tests of the wire link: round trips, each error value, resynchronisation, and replay.

use super::*;
use crate::config::Config;
use crate::mission::{Event, Navigator};
use crate::observation::Observation;
use crate::time::Instant;
use crate::wire::log::COMMANDS_MAGIC;
use crate::{Pose2, StateId};

extern crate std;
use std::vec::Vec;

fn frame_of<T: serde::Serialize>(seq: u32, msg: &T) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(seq, msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn decode_all<T: serde::de::DeserializeOwned>(
    d: &mut Decoder,
    bytes: &[u8],
) -> Vec<Result<Received<T>, WireError>> {
    bytes.iter().filter_map(|&b| d.feed::<T>(b)).collect()
}

fn obs_event(n: usize) -> Uplink {
    let mut batch = heapless::Vec::new();
    for i in 0..n {
        let o = Observation::new(i as f32 * 0.8, 1.25, Instant::from_millis(100), 0.9);
        batch.push(o).unwrap();
    }
    Uplink {
        time: Instant::from_millis(100),
        event: WireEvent::Observations {
            depth_ok: true,
            batch,
        },
    }
}

#[test]
fn a_full_batch_round_trips_and_has_no_zero_inside() {
    let up = obs_event(BATCH_CAPACITY);
    let f = frame_of(7, &up);
    assert!(f.len() <= MAX_FRAME);
    assert_eq!(
        f.iter().filter(|&&b| b == 0).count(),
        1,
        "only the delimiter"
    );
    let mut d = Decoder::new();
    let got = decode_all::<Uplink>(&mut d, &f);
    assert_eq!(
        got,
        [Ok(Received {
            seq: 7,
            msg: up,
            gap: None
        })]
    );
    assert_eq!(d.stats().frames, 1);
}

#[test]
fn events_convert_both_ways() {
    let batch = [Observation::new(1.0, 2.0, Instant::from_secs(1), 0.5)];
    let events = [
        Event::Tick,
        Event::Observations {
            batch: &batch,
            depth_ok: false,
        },
        Event::Pose(Pose2::new(1.0, -2.0, 0.5)),
        Event::GoalReached,
        Event::GoalFailed,
        Event::TaskDone,
        Event::TaskFailed,
        Event::Start,
        Event::Pause,
        Event::Resume,
        Event::Reset,
        Event::EStop,
    ];
    for e in events {
        assert_eq!(WireEvent::from_event(&e).unwrap().as_event(), e);
    }
    let big = [Observation::new(0.0, 0.0, Instant::ZERO, 1.0); BATCH_CAPACITY + 1];
    let e = Event::Observations {
        batch: &big,
        depth_ok: true,
    };
    assert_eq!(WireEvent::from_event(&e), Err(WireError::BatchTooLarge));
}

#[test]
fn each_corruption_is_its_own_error_and_is_counted() {
    let up = Uplink {
        time: Instant::from_secs(3),
        event: WireEvent::Start,
    };
    let good = frame_of(0, &up);
    let mut d = Decoder::new();

    // A flipped bit in the body: the CRC catches it.
    let mut flipped = good.clone();
    flipped[3] ^= 0x10;
    assert!(flipped[3] != 0);
    assert_eq!(
        decode_all::<Uplink>(&mut d, &flipped),
        [Err(WireError::Crc)]
    );

    // Too short to hold a header and a CRC.
    assert_eq!(
        decode_all::<Uplink>(&mut d, &[0x02, 0x05, 0x00]),
        [Err(WireError::Length)]
    );

    // Another protocol version, with a correct CRC.
    let mut raw = [2u8, 0, 7, 0, 0, 0, 0];
    let crc = frame::crc32(&raw[..3]).to_le_bytes();
    raw[3..].copy_from_slice(&crc);
    let mut enc = [0u8; 16];
    let n = cobs::encode(&raw, &mut enc);
    let mut v = enc[..n].to_vec();
    v.push(0);
    assert_eq!(
        decode_all::<Uplink>(&mut d, &v),
        [Err(WireError::Version(2))]
    );

    // A valid frame of another message type.
    let other = frame_of(0, &LogHeader::new(Config::robust()));
    assert_eq!(
        decode_all::<Uplink>(&mut d, &other),
        [Err(WireError::Malformed)]
    );

    // Longer than MAX_FRAME: discarded up to the delimiter, then the next frame is good.
    let mut long = std::vec![1u8; MAX_FRAME + 10];
    long.push(0);
    long.extend_from_slice(&good);
    let got = decode_all::<Uplink>(&mut d, &long);
    assert_eq!(got.len(), 2);
    assert_eq!(got[0], Err(WireError::Length));
    assert_eq!(got[1].as_ref().map(|r| r.seq), Ok(0));

    let s = d.stats();
    assert_eq!(
        (
            s.crc_errors,
            s.length_errors,
            s.version_errors,
            s.malformed,
            s.frames
        ),
        (1, 2, 1, 1, 1)
    );
}

#[test]
fn a_gap_in_sequence_numbers_is_reported_and_counted() {
    let up = Uplink {
        time: Instant::ZERO,
        event: WireEvent::Tick,
    };
    let mut bytes = frame_of(1, &up);
    bytes.extend(frame_of(2, &up));
    bytes.extend(frame_of(5, &up));
    let mut d = Decoder::new();
    let got = decode_all::<Uplink>(&mut d, &bytes);
    assert_eq!(got[1].as_ref().unwrap().gap, None);
    let third = got[2].clone().unwrap();
    assert_eq!(
        third.gap,
        Some(Gap {
            expected: 3,
            got: 5
        })
    );
    assert_eq!(
        third.strict(),
        Err(WireError::Gap(Gap {
            expected: 3,
            got: 5
        }))
    );
    assert_eq!(d.stats().gaps, 1);
}

/// A short log: pose, start, a few frames of observations of a two-sided row.
fn small_log() -> (Vec<u8>, Vec<(Instant, Uplink)>) {
    let cfg = Config::robust();
    let mut out = std::vec![0u8; MAX_FRAME + 8];
    let (mut w, n) = LogWriter::start(cfg, &mut out).unwrap();
    let mut log = out[..n].to_vec();
    let mut events = Vec::new();
    let mut push = |t: Instant, e: WireEvent, log: &mut Vec<u8>| {
        let up = Uplink { time: t, event: e };
        let mut f = [0u8; MAX_FRAME];
        let n = w.event(&up, &mut f).unwrap();
        log.extend_from_slice(&f[..n]);
        events.push((t, up));
    };
    push(
        Instant::ZERO,
        WireEvent::Pose(Pose2::new(0.0, 0.0, 0.0)),
        &mut log,
    );
    push(Instant::ZERO, WireEvent::Start, &mut log);
    for k in 1..12u64 {
        let t = Instant::from_millis(100 * k);
        let mut batch = heapless::Vec::new();
        for i in 0..4 {
            for side in [-1.25f32, 1.25] {
                let o = Observation::new(0.8 * i as f32 + 0.5, side, t, 0.9);
                batch.push(o).unwrap();
            }
        }
        push(t, WireEvent::Pose(Pose2::new(0.0, 0.0, 0.0)), &mut log);
        push(
            t,
            WireEvent::Observations {
                depth_ok: true,
                batch,
            },
            &mut log,
        );
    }
    let mut f = [0u8; MAX_FRAME];
    let n = w.end(&mut f).unwrap();
    log.extend_from_slice(&f[..n]);
    (log, events)
}

fn replay(log: &[u8]) -> Result<(Vec<u8>, Summary), ReplayError> {
    let mut out = Vec::new();
    let mut sink = |b: &[u8]| {
        out.extend_from_slice(b);
        Ok(())
    };
    let mut r = std::boxed::Box::new(Replay::new());
    r.push(log, &mut sink)?;
    let s = r.finish(&mut sink)?;
    Ok((out, s))
}

#[test]
fn replay_gives_what_stepping_the_navigator_directly_gives() {
    let (log, events) = small_log();
    let (stream, summary) = replay(&log).unwrap();
    let mut nav = Navigator::new(Config::robust()).unwrap();
    let mut expected = COMMANDS_MAGIC.to_vec();
    let mut seq = 0;
    for (i, (t, up)) in events.iter().enumerate() {
        let cmds = nav.step(*t, &up.event.as_event());
        if !cmds.is_empty() {
            expected.extend(frame_of(seq, &Downlink::commands(i as u32 + 1, cmds)));
            seq += 1;
        }
    }
    assert!(seq > 0, "the log makes the navigator act");
    assert_eq!(summary.events, events.len() as u32);
    assert_eq!(summary.final_state, nav.state());
    assert_ne!(nav.state(), StateId::Idle);
    expected.extend(frame_of(seq, &Downlink::Done(summary)));
    assert_eq!(stream, expected);
}

#[test]
fn corrupted_logs_are_refused_with_the_reason() {
    let (log, _) = small_log();
    // Flip one bit inside frame 3 (a zero would be a delimiter; avoid making one).
    let starts: Vec<usize> = log
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == 0)
        .map(|(i, _)| i + 1)
        .collect();
    let mut flipped = log.clone();
    let at = starts[2] + 3;
    flipped[at] ^= if flipped[at] == 0x01 { 0x02 } else { 0x01 };
    assert!(matches!(
        replay(&flipped),
        Err(ReplayError::Frame {
            frame: 3,
            error: WireError::Crc | WireError::Cobs
        })
    ));
    assert_eq!(
        replay(&log[..log.len() - 5]).map(|_| ()),
        Err(ReplayError::Truncated)
    );
    assert_eq!(replay(&log[..4]).map(|_| ()), Err(ReplayError::Truncated));
    // Cut between two frames (before the end record): still known to be truncated.
    let last_start = starts[starts.len() - 2];
    assert_eq!(
        replay(&log[..last_start]).map(|_| ()),
        Err(ReplayError::Truncated)
    );
    let mut extra = log.clone();
    extra.extend_from_slice(&log[starts[1]..starts[2]]);
    assert_eq!(replay(&extra).map(|_| ()), Err(ReplayError::AfterEnd));
    let mut padded = log.clone();
    padded.extend_from_slice(&[0, 0]);
    assert!(
        replay(&padded).is_ok(),
        "zero padding after the end is allowed"
    );
    assert_eq!(replay(b"VPLOX").map(|_| ()), Err(ReplayError::NotALog));
    let mut header = LogHeader::new(Config::robust());
    header.format = 9;
    let mut bad = LOG_MAGIC.to_vec();
    bad.extend(frame_of(0, &header));
    assert_eq!(replay(&bad).map(|_| ()), Err(ReplayError::Format(9)));
    header = LogHeader::new(Config::robust());
    header.config.cluster.gate_radius_m += 0.01;
    let mut bad = LOG_MAGIC.to_vec();
    bad.extend(frame_of(0, &header));
    assert_eq!(replay(&bad).map(|_| ()), Err(ReplayError::ConfigHash));
}

#[test]
fn a_live_session_skips_bad_frames_and_gaps() {
    let (_, events) = small_log();
    // Noise, the hello (a header frame), then the events as plain uplink frames with a gap.
    let mut noisy = std::vec![0x55, 0x13, 0x00];
    noisy.extend(frame_of(0, &LogHeader::new(Config::robust())));
    for (i, (_, up)) in events.iter().enumerate() {
        if i != 3 {
            noisy.extend(frame_of(i as u32 + 1, up));
        }
    }
    let mut r = std::boxed::Box::new(Replay::live());
    let mut n = 0;
    r.push(&noisy, &mut |_| {
        n += 1;
        Ok(())
    })
    .unwrap();
    assert!(n > 0);
    let s = r.wire_stats();
    assert_eq!(s.crc_errors + s.cobs_errors + s.length_errors, 1);
    assert_eq!((s.gaps, s.frames), (1, events.len() as u32));
    assert_eq!(
        r.navigator().map(|n| n.stats().steps),
        Some(events.len() as u32 - 1)
    );
}

#[test]
fn print_sizes() {
    // `cargo xtask size` prints these lines. The replay (navigator, trunk table, decoder) must
    // fit the firmware's 16 KiB static RAM budget.
    let (nav, replay, dec) = (
        core::mem::size_of::<Navigator>(),
        core::mem::size_of::<Replay>(),
        core::mem::size_of::<Decoder>(),
    );
    std::println!(
        "size_of::<Navigator>() = {nav} bytes (TRUNK_CAPACITY = {})",
        crate::TRUNK_CAPACITY
    );
    std::println!("size_of::<Replay>() = {replay} bytes (navigator + frame decoder)");
    std::println!("size_of::<Decoder>() = {dec} bytes (MAX_FRAME = {MAX_FRAME})");
    assert!(replay <= 16 * 1024 && nav < replay && dec < replay);
}
