//! Property tests of the wire link on stable (the fuzz targets' equivalents, in CI): random
//! bytes into the decoder and the replay, random event streams into the navigator, and the
//! replay of a recorded random stream equal to stepping the navigator directly.

use proptest::prelude::*;
use vinepilot_core::Config;
use vinepilot_core::Instant;
use vinepilot_core::mission::Navigator;
use vinepilot_core::wire::log::COMMANDS_MAGIC;
use vinepilot_core::wire::{Downlink, LogWriter, MAX_FRAME, Replay, Summary, Uplink, encode};
use vinepilot_tests::fuzz::{Bytes, event, frame_decoder, navigator};
use vinepilot_tests::logs::small_log;

/// Bytes with many zeros (delimiters) and small values, as frames are made of.
fn noisy_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(
        prop_oneof![3 => any::<u8>(), 1 => Just(0u8), 1 => 0u8..8],
        0..3000,
    )
}

fn frame(seq: u32, msg: &Downlink) -> Vec<u8> {
    let mut b = [0u8; MAX_FRAME];
    let n = encode(seq, msg, &mut b).unwrap();
    b[..n].to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_break_the_decoder_or_the_replay(data in noisy_bytes()) {
        frame_decoder(&data);
    }

    #[test]
    fn random_event_streams_never_break_the_navigator(data in prop::collection::vec(any::<u8>(), 0..4000)) {
        navigator(&data);
    }

    /// Host = replay: record a random stream, replay it, and compare with stepping the
    /// navigator on the same events directly.
    #[test]
    fn the_replay_of_a_random_stream_is_the_direct_run(data in prop::collection::vec(any::<u8>(), 0..3000)) {
        let cfg = Config::robust();
        let mut buf = vec![0u8; MAX_FRAME + 8];
        let (mut w, n) = LogWriter::start(cfg, &mut buf).unwrap();
        let mut log = buf[..n].to_vec();
        let mut nav = Navigator::new(cfg).unwrap();
        let mut expected = COMMANDS_MAGIC.to_vec();
        let (mut b, mut t, mut seq, mut events) = (Bytes(&data), 0u64, 0u32, 0u32);
        while let Some(dt) = b.u8() {
            t += u64::from(dt) * 10_000;
            let now = Instant::from_micros(t);
            let Some(ev) = event(&mut b, now) else { break };
            let up = Uplink { time: now, event: ev };
            let mut f = [0u8; MAX_FRAME];
            let m = w.event(&up, &mut f).unwrap();
            log.extend_from_slice(&f[..m]);
            events += 1;
            let cmds = nav.step(now, &up.event.as_event());
            if !cmds.is_empty() {
                expected.extend(frame(seq, &Downlink::commands(events, cmds)));
                seq += 1;
            }
        }
        let mut f = [0u8; MAX_FRAME];
        let m = w.end(&mut f).unwrap();
        log.extend_from_slice(&f[..m]);
        let summary = Summary { events, command_frames: seq, final_state: nav.state(), stats: nav.stats() };
        expected.extend(frame(seq, &Downlink::Done(summary)));
        let mut got = Vec::new();
        let mut r = Box::new(Replay::new());
        let mut sink = |x: &[u8]| { got.extend_from_slice(x); Ok(()) };
        r.push(&log, &mut sink).unwrap();
        r.finish(&mut sink).unwrap();
        prop_assert_eq!(got, expected);
    }

    /// Any single flipped bit or any cut of a valid log is refused, never replayed as if good.
    #[test]
    fn any_flipped_bit_or_cut_is_refused(bit in 0usize..usize::MAX, cut in 0usize..usize::MAX) {
        let log = small_log();
        let mut sink = |_: &[u8]| Ok(());
        let mut flipped = log.clone();
        let i = bit % (log.len() * 8);
        flipped[i / 8] ^= 1 << (i % 8);
        let mut r = Box::new(Replay::new());
        let res = r.push(&flipped, &mut sink).and_then(|()| r.finish(&mut sink).map(|_| ()));
        prop_assert!(res.is_err(), "bit {} flipped was accepted", i);
        let cut = cut % log.len();
        let mut r = Box::new(Replay::new());
        let res = r.push(&log[..cut], &mut sink).and_then(|()| r.finish(&mut sink).map(|_| ()));
        prop_assert!(res.is_err(), "cut at {} was accepted", cut);
    }
}
