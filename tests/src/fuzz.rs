//! The bodies of the fuzz targets (`tests/fuzz/`, run with `cargo xtask fuzz`), shared with
//! the stable tests that replay past crash inputs (`tests/tests/fuzz_regressions.rs`) and the
//! proptest equivalents (`tests/tests/wire_props.rs`). Each panics on a broken contract, which
//! is what the fuzzer looks for.

use vinepilot_core::config::COMMAND_CAPACITY;
use vinepilot_core::wire::{
    BATCH_CAPACITY, Decoder, Downlink, LogHeader, MAX_FRAME, Replay, Uplink, WireEvent, encode,
};
use vinepilot_core::{Config, Instant, Navigator, Observation, Pose2};

/// Arbitrary bytes into the frame decoder (as each message type) and into a log replay and a
/// live session: nothing may panic, and the decoder's counters must add up.
pub fn frame_decoder(data: &[u8]) {
    let (mut a, mut b, mut c) = (Decoder::new(), Decoder::new(), Decoder::new());
    let mut results = 0u32;
    for &byte in data {
        results += u32::from(a.feed::<Uplink>(byte).is_some());
        let _ = b.feed::<LogHeader>(byte);
        let _ = c.feed::<Downlink>(byte);
    }
    let s = a.stats();
    let counted =
        s.frames + s.cobs_errors + s.length_errors + s.crc_errors + s.version_errors + s.malformed;
    assert_eq!(counted, results, "every frame result is counted once");

    let mut sink = |_: &[u8]| Ok(());
    let mut log = Box::new(Replay::new());
    if log.push(data, &mut sink).is_ok() {
        let _ = log.finish(&mut sink);
    }
    // The same bytes behind a valid magic, so the decoder sees them as a log body.
    let mut log = Box::new(Replay::new());
    if log.push(b"VPLOG", &mut sink).is_ok() && log.push(data, &mut sink).is_ok() {
        let _ = log.finish(&mut sink);
    }
    let mut live = Box::new(Replay::live());
    assert!(
        live.push(data, &mut sink).is_ok(),
        "a live session only fails on its sink"
    );
}

/// Arbitrary event streams into the navigator, through the wire: `data` is read as a
/// configuration choice and a sequence of events (any floats, NaN and infinities included,
/// any times, forwards or backwards), each encoded as an uplink frame, decoded again, and
/// stepped. Nothing may panic; every step returns at most `COMMAND_CAPACITY` commands.
pub fn navigator(data: &[u8]) {
    let mut b = Bytes(data);
    let cfg = match b.u8() {
        Some(k) if k % 2 == 0 => Config::paper(),
        _ => Config::robust(),
    };
    let Ok(mut nav) = Navigator::new(cfg) else {
        return;
    };
    let mut dec = Decoder::new();
    let mut t = 0u64;
    let mut seq = 0u32;
    while let Some(dt) = b.u8() {
        // Mostly forwards by up to 2.5 s; sometimes backwards, sometimes a long pause.
        t = match dt {
            0 => t.saturating_sub(1_000_000),
            255 => t.saturating_add(600_000_000),
            d => t.saturating_add(u64::from(d) * 10_000),
        };
        let now = Instant::from_micros(t);
        let Some(ev) = event(&mut b, now) else {
            break;
        };
        let mut frame = [0u8; MAX_FRAME];
        let n = encode(
            seq,
            &Uplink {
                time: now,
                event: ev,
            },
            &mut frame,
        )
        .expect("every event fits a frame");
        seq += 1;
        let mut got = None;
        for &byte in &frame[..n] {
            if let Some(r) = dec.feed::<Uplink>(byte) {
                got = Some(r.expect("a frame we encoded decodes"));
            }
        }
        let up = got.expect("one frame per event").msg;
        // Bit for bit (NaN != NaN, so compare the encodings).
        let mut again = [0u8; MAX_FRAME];
        let m = encode(seq - 1, &up, &mut again).expect("it fitted before");
        assert_eq!(&again[..m], &frame[..n]);
        let cmds = nav.step(up.time, &up.event.as_event());
        assert!(cmds.len() <= COMMAND_CAPACITY);
    }
}

/// Reads fuzz input as numbers.
pub struct Bytes<'a>(pub &'a [u8]);

impl Bytes<'_> {
    /// The next byte.
    pub fn u8(&mut self) -> Option<u8> {
        let (&b, rest) = self.0.split_first()?;
        self.0 = rest;
        Some(b)
    }
    /// The next four bytes, little endian.
    pub fn u32(&mut self) -> Option<u32> {
        let mut v = [0u8; 4];
        for b in &mut v {
            *b = self.u8()?;
        }
        Some(u32::from_le_bytes(v))
    }
    /// A float: mostly small metres, sometimes any bit pattern.
    pub fn f32(&mut self) -> Option<f32> {
        let k = self.u8()?;
        if k < 16 {
            Some(f32::from_bits(self.u32()?))
        } else {
            Some((f32::from(self.u8()?) - 128.0) / 16.0)
        }
    }
}

/// The next event of a fuzz input, at time `t`.
pub fn event(b: &mut Bytes<'_>, t: Instant) -> Option<WireEvent> {
    Some(match b.u8()? % 12 {
        0 => WireEvent::Tick,
        1..=3 => {
            let n = usize::from(b.u8()?) % (BATCH_CAPACITY + 1);
            let mut batch = heapless::Vec::new();
            for _ in 0..n {
                let mut o = Observation::new(b.f32()?, b.f32()?, t, b.f32()?);
                o.support_px = u32::from(b.u8()?);
                let _ = batch.push(o);
            }
            WireEvent::Observations {
                depth_ok: b.u8()? % 4 != 0,
                batch,
            }
        }
        4 | 5 => WireEvent::Pose(Pose2::new(b.f32()?, b.f32()?, b.f32()?)),
        6 => WireEvent::GoalReached,
        7 => WireEvent::GoalFailed,
        8 => [WireEvent::TaskDone, WireEvent::TaskFailed][usize::from(b.u8()? % 2)].clone(),
        9 => WireEvent::Start,
        10 => [WireEvent::Pause, WireEvent::Resume][usize::from(b.u8()? % 2)].clone(),
        _ => [WireEvent::Reset, WireEvent::EStop][usize::from(b.u8()? % 2)].clone(),
    })
}
