//! What `vinepilot node` leaves when it stops (`docs/ros2.md`, "Shutdown" and "Parameters"): the
//! recording of its live inputs as a `replay` event log (cut, and said, before the log limit),
//! the one-line summary, and the `--report` JSON of its counters and latencies. Not a paper
//! step: the record that lets a field run be replayed and judged afterwards.

use crate::vplog::Recorder;
use std::path::Path;
use std::sync::{Arc, Mutex};
use vinepilot_core::Instant;
use vinepilot_core::mission::{Command, Event};
use vinepilot_ros2::brain::Brain;
use vinepilot_ros2::node::Measured;
use vinepilot_ros2::status::Bad;

/// The recording, and whether it stopped at the log limit.
pub(super) struct Log {
    pub(super) rec: Recorder,
    pub(super) full: bool,
}

/// An event sink the CLI keeps a handle on, so the recording can be finished after the run.
/// It stops recording (and says so at the end) before the log would pass what `replay`
/// reads, [`crate::vplog::MAX_LOG_BYTES`].
pub(super) struct Shared(pub(super) Arc<Mutex<Log>>);

impl vinepilot_sim::EventSink for Shared {
    fn event(&mut self, now: Instant, event: &Event<'_>) {
        if let Ok(mut l) = self.0.lock() {
            let room = crate::vplog::MAX_LOG_BYTES as usize - 2 * vinepilot_core::wire::MAX_FRAME;
            l.full |= l.rec.len() >= room;
            if !l.full {
                l.rec.event(now, event);
            }
        }
    }
    fn commands(&mut self, cmds: &[Command]) {
        if let Ok(mut l) = self.0.lock()
            && !l.full
        {
            l.rec.commands(cmds);
        }
    }
}

/// Finishes the recording and writes it (and, when asked, the command stream) out: the number
/// of events, and why the recording stopped early when it did (the log limit).
pub(super) fn write_recording(
    path: &Path,
    commands: Option<&Path>,
    r: Arc<Mutex<Log>>,
) -> Result<(u32, Option<String>), String> {
    let Log { rec: r, full: cut } = Arc::try_unwrap(r)
        .map_err(|_| "the recording is still in use".to_string())?
        .into_inner()
        .map_err(|_| "the recording was poisoned by a panic".to_string())?;
    let (events, live) = (r.events(), r.live_commands().to_vec());
    let cut = cut.then(|| {
        format!(
            "the recording stopped after {events} events: a log holds at most {} MiB (what replay reads)",
            crate::vplog::MAX_LOG_BYTES >> 20
        )
    });
    let bytes = r.finish()?;
    std::fs::write(path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    if let Some(c) = commands {
        std::fs::write(c, &live).map_err(|e| format!("cannot write {}: {e}", c.display()))?;
    }
    Ok((events, cut))
}

/// The median and 99th percentile of `v`, milliseconds.
pub fn median_p99(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

pub(super) fn summary_line(brain: &Brain, m: &Measured) -> String {
    let c = &brain.counts;
    let (med, p99) = median_p99(&m.added_ms);
    let (pm, _) = median_p99(&m.perception_ms);
    format!(
        "node: {:?}; {} frames fed, {} skipped, {} bad inputs; {} goals, {} task calls; added latency median {med:.2} ms, p99 {p99:.2} ms (perception median {pm:.1} ms)",
        brain.nav().state(),
        c.frames_fed,
        c.frames_skipped,
        c.bad_total(),
        c.goals_out,
        c.tasks_out
    )
}

pub(super) fn node_report(brain: &Brain, m: &Measured) -> String {
    let c = &brain.counts;
    let (med, p99) = median_p99(&m.added_ms);
    let (pm, pp99) = median_p99(&m.perception_ms);
    let (im, ip99) = median_p99(&m.since_image_ms);
    let num = |v: f64| {
        if v.is_finite() {
            serde_json::json!(v)
        } else {
            serde_json::Value::Null
        }
    };
    let j = serde_json::json!({
        "schema": "vinepilot.node.v1",
        "state": format!("{:?}", brain.nav().state()),
        "frames_fed": c.frames_fed,
        "frames_skipped": c.frames_skipped,
        "first_skip": c.first_skip,
        "last_skip": c.last_skip,
        "frames_dropped": c.frames_dropped,
        "depth_dropped": c.depth_dropped,
        "frames_unplaced": c.frames_unplaced,
        "statics_over": c.statics_over,
        "duplicates": c.duplicates,
        "detector_failed": c.detector_failed,
        "last_detector_error": c.last_detector_error,
        "observations_over": c.observations_over,
        "beyond_range": c.beyond_range,
        "unmappable": c.unmappable,
        "unmeasured": c.unmeasured,
        "bad_input": {
            "encoding": c.bad[Bad::Encoding as usize],
            "size": c.bad[Bad::Size as usize],
            "step": c.bad[Bad::Step as usize],
            "camera_info": c.bad[Bad::CameraInfo as usize],
            "odometry": c.bad[Bad::Odometry as usize],
            "last": c.last_bad,
        },
        "goals_out": c.goals_out,
        "tasks_out": c.tasks_out,
        "task_timeouts": c.task_timeouts,
        "stale_outcomes": c.stale_outcomes,
        "calls_abandoned": c.calls_abandoned,
        "latency_ms": {
            "frames": m.added_ms.len(),
            "frames_beyond_the_sample_limit": m.beyond,
            "added_median": num(med), "added_p99": num(p99),
            "perception_median": num(pm), "perception_p99": num(pp99),
            "since_image_median": num(im), "since_image_p99": num(ip99),
        },
    });
    format!("{j:#}\n")
}
