//! Recorded event logs on the host: `vinepilot sim --record FILE` writes one, `vinepilot replay
//! FILE --out CMDS` replays it with the same core loop the firmware runs
//! ([`vinepilot_core::wire::Replay`]), and [`compare`] says where two command streams part.
//!
//! Format (`docs/firmware.md`): `VPLOG`, then COBS frames: a header (format version, the core
//! configuration, its CRC-32), then one frame per event fed to the navigator, with its time.

use std::path::Path;
use vinepilot_core::mission::{Command, Event};
use vinepilot_core::wire::{
    Decoder, Downlink, LogWriter, MAX_FRAME, Replay, ReplayError, Summary, Uplink, WireError,
    WireEvent, encode, log::COMMANDS_MAGIC,
};
use vinepilot_core::{Config, Instant};

/// Records the events a navigator is fed, as a `.vplog` in memory.
pub struct Recorder {
    bytes: Vec<u8>,
    writer: LogWriter,
    error: Option<WireError>,
    events: u32,
    live: Vec<u8>,
    live_seq: u32,
}

impl Recorder {
    /// A log of a navigator made with `config`.
    pub fn new(config: Config) -> Self {
        let mut buf = vec![0u8; MAX_FRAME + 8];
        // A configuration always fits a frame (tests/vplog.rs records every built-in scenario).
        let (writer, n, error) = match LogWriter::start(config, &mut buf) {
            Ok((w, n)) => (w, n, None),
            Err(e) => (LogWriter::default(), 0, Some(e)),
        };
        buf.truncate(n);
        Self {
            bytes: buf,
            writer,
            error,
            events: 0,
            live: COMMANDS_MAGIC.to_vec(),
            live_seq: 0,
        }
    }

    /// The command stream of the live run, framed as a replay frames it (without the final
    /// `Done`): a replay of the log must begin with exactly these bytes.
    pub fn live_commands(&self) -> &[u8] {
        &self.live
    }

    /// The log's bytes so far.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Nothing recorded yet (not even the header).
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Events recorded.
    pub fn events(&self) -> u32 {
        self.events
    }

    /// The log's bytes, with the end record, or the error that stopped the recording.
    pub fn finish(mut self) -> Result<Vec<u8>, String> {
        let mut frame = [0u8; MAX_FRAME];
        if self.error.is_none() {
            match self.writer.end(&mut frame) {
                Ok(n) => self.bytes.extend_from_slice(&frame[..n]),
                Err(e) => self.error = Some(e),
            }
        }
        match self.error {
            None => Ok(self.bytes),
            Some(e) => Err(format!(
                "event {} could not be recorded: {e}",
                self.events + 1
            )),
        }
    }
}

/// Replays a log on the host: the command stream and the summary.
pub fn replay(log: &[u8]) -> Result<(Vec<u8>, Summary), ReplayError> {
    let mut out = Vec::new();
    let mut sink = |b: &[u8]| {
        out.extend_from_slice(b);
        Ok(())
    };
    let mut r = Box::new(Replay::new());
    r.push(log, &mut sink)?;
    let summary = r.finish(&mut sink)?;
    Ok((out, summary))
}

/// Decodes a command stream into its frames.
pub fn decode_commands(stream: &[u8]) -> Result<Vec<Downlink>, String> {
    let body = stream
        .strip_prefix(&COMMANDS_MAGIC[..])
        .ok_or("not a command stream (it must start with \"VPCMD\")")?;
    let mut d = Decoder::new();
    let mut frames = Vec::new();
    for &b in body {
        if let Some(r) = d.feed::<Downlink>(b) {
            let (_, msg) = r
                .and_then(|r| r.strict())
                .map_err(|e| format!("command frame {}: {e}", frames.len()))?;
            frames.push(msg);
        }
    }
    if d.in_frame() {
        return Err("the command stream ends inside a frame".into());
    }
    Ok(frames)
}

/// `None` if the streams are byte-identical; otherwise a description of the first frame that
/// differs (its index and both versions, decoded where possible).
pub fn compare(expected: &[u8], got: &[u8]) -> Option<String> {
    if expected == got {
        return None;
    }
    let (a, b) = (decode_commands(expected), decode_commands(got));
    Some(match (a, b) {
        (Ok(a), Ok(b)) => {
            let i = a
                .iter()
                .zip(&b)
                .position(|(x, y)| x != y)
                .unwrap_or(a.len().min(b.len()));
            format!(
                "first differing frame {i} (of {} and {}): expected {:?}, got {:?}",
                a.len(),
                b.len(),
                a.get(i),
                b.get(i)
            )
        }
        (Err(e), _) => format!("the expected stream is unreadable: {e}"),
        (_, Err(e)) => format!("the stream is unreadable: {e}"),
    })
}

/// The recorder is where the simulator's trial hands every event and every answer.
impl vinepilot_sim::EventSink for Recorder {
    /// Records `event` at `now`. The first event that cannot be encoded (a batch larger than
    /// the wire's capacity) is kept as the recording's error.
    fn event(&mut self, now: Instant, event: &Event<'_>) {
        if self.error.is_some() {
            return;
        }
        let up = match WireEvent::from_event(event) {
            Ok(event) => Uplink { time: now, event },
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        let mut frame = [0u8; MAX_FRAME];
        match self.writer.event(&up, &mut frame) {
            Ok(n) => {
                self.bytes.extend_from_slice(&frame[..n]);
                self.events += 1;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Records the commands the live navigator answered the last event with, as the replay
    /// writes them (see [`Recorder::live_commands`]).
    fn commands(&mut self, cmds: &[Command]) {
        if cmds.is_empty() || self.error.is_some() {
            return;
        }
        let mut frame = [0u8; MAX_FRAME];
        match encode(
            self.live_seq,
            &Downlink::commands(self.events, cmds),
            &mut frame,
        ) {
            Ok(n) => {
                self.live.extend_from_slice(&frame[..n]);
                self.live_seq += 1;
            }
            Err(e) => self.error = Some(e),
        }
    }
}

/// Where `sim` writes the recordings of its first trial: `--record`'s event log, `--bag`'s
/// rosbag2 MCAP, and the Foxglove MCAP.
#[derive(Clone, Copy, Debug, Default)]
pub struct Recordings<'p> {
    /// The `.vplog`.
    pub vplog: Option<&'p Path>,
    /// The rosbag2 MCAP.
    pub bag: Option<&'p Path>,
    /// The Foxglove MCAP.
    pub foxglove: Option<&'p Path>,
}

/// `sim --record / --bag / --foxglove`: runs the first trial of `spec` again with the
/// recorders asked for and writes them (the trial is a pure function of scenario,
/// configuration and seed, so it is the same trial the report counted). Returns a line for
/// the user.
pub fn record_first_trial(
    spec: &crate::run::RunSpec<'_>,
    to: Recordings<'_>,
) -> Result<String, String> {
    use vinepilot_rosbag::{
        decisions::Decisions,
        record::Recording,
        write::{BagWriter, SimBag},
    };
    let cfg = crate::run::config_for(spec.scenario, spec.config);
    let mut rec = Recorder::new(cfg);
    let seed = crate::run::trial_seed(spec.seed, 0);
    let bag = to
        .bag
        .map(|p| BagWriter::create(p).map(SimBag::new))
        .transpose()?;
    let view = to.foxglove.map(Decisions::create).transpose()?;
    let mut tap = Recording::new(bag, view);
    vinepilot_sim::run_trial_tapped(
        spec.scenario,
        &cfg,
        seed,
        Some(crate::run::SHIPPED),
        to.vplog
            .is_some()
            .then_some(&mut rec as &mut dyn vinepilot_sim::EventSink),
        Some(&mut tap),
    )?;
    let (messages, frames) = tap.bag.as_ref().map_or((0, 0), |b| (b.messages, b.frames));
    tap.finish()?;
    let mut said = Vec::new();
    if let Some(path) = to.vplog {
        let events = rec.events();
        let bytes = rec.finish()?;
        std::fs::write(path, &bytes)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        said.push(format!(
            "{events} events, {} bytes, in {}",
            bytes.len(),
            path.display()
        ));
    }
    if let Some(p) = to.bag {
        said.push(format!(
            "a rosbag2 MCAP of {messages} messages ({frames} camera frames) in {}",
            p.display()
        ));
    }
    if let Some(p) = to.foxglove {
        said.push(format!(
            "what the navigator saw and decided in {}",
            p.display()
        ));
    }
    Ok(format!(
        "recorded trial 0 (seed {seed}): {}",
        said.join("; ")
    ))
}

/// Largest event log read, bytes (a 900 s trial of the 200-vine long row is about 1 MB; the
/// largest world for 7200 s is a few tens of MB).
pub const MAX_LOG_BYTES: u64 = 64 << 20;

/// Why a replay failed.
#[derive(Debug)]
pub enum ReplayFailure {
    /// A log or the stream to compare with is unreadable or corrupt: bad input.
    Input(String),
    /// The work failed: the stream could not be written, or it differs from `--compare`.
    Work(String),
}

/// Reads a log of at most [`MAX_LOG_BYTES`].
fn read_log(log: &Path) -> Result<Vec<u8>, String> {
    vinepilot_perception::limits::read_bounded(log, MAX_LOG_BYTES, "event log")
}

/// `vinepilot replay LOG --out CMDS [--compare OTHER]`. Returns a line for the user.
pub fn replay_file(
    log: &Path,
    out: &Path,
    compare_with: Option<&Path>,
) -> Result<String, ReplayFailure> {
    let bytes = read_log(log).map_err(ReplayFailure::Input)?;
    let theirs = compare_with
        .map(read_log)
        .transpose()
        .map_err(ReplayFailure::Input)?;
    let (cmds, s) =
        replay(&bytes).map_err(|e| ReplayFailure::Input(format!("{}: {e}", log.display())))?;
    std::fs::write(out, &cmds)
        .map_err(|e| ReplayFailure::Work(format!("cannot write {}: {e}", out.display())))?;
    if let (Some(other), Some(theirs)) = (compare_with, theirs)
        && let Some(d) = compare(&cmds, &theirs)
    {
        return Err(ReplayFailure::Work(format!(
            "{} differs from the host's stream: {d}",
            other.display()
        )));
    }
    Ok(format!(
        "replayed {} events: {} command frames, final state {}; wrote {}",
        s.events,
        s.command_frames,
        s.final_state.name(),
        out.display()
    ))
}
