//! `vinepilot bag`'s work on the host: the shipped trunk model as the detector, the `.vplog`
//! recorder and the Foxglove view wired to [`vinepilot_rosbag::replay::run`], progress on
//! standard error, and the outputs written: `report.json`, `map.svg`, `vinepilot.mcap`,
//! `events.vplog`.

use crate::vplog::Recorder;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use vinepilot_perception::{Pipeline, onnx::OnnxSegmenter};
use vinepilot_rosbag::BagError;
use vinepilot_rosbag::decisions::Decisions;
use vinepilot_rosbag::replay::{Options, run};
use vinepilot_rosbag::summary::BagReport;

/// The files `bag` writes into its output folder.
pub const OUTPUTS: [&str; 4] = ["report.json", "map.svg", "vinepilot.mcap", "events.vplog"];

/// The shipped trunk model at its default working resolution (192 px on the longer side).
pub fn shipped() -> Result<Pipeline<OnnxSegmenter>, BagError> {
    OnnxSegmenter::shipped()
        .map(Pipeline)
        .map_err(BagError::Work)
}

fn work(e: impl std::fmt::Display) -> BagError {
    BagError::Work(e.to_string())
}

/// Runs the navigator on `bag` with `o` and writes the outputs into `out` (which exists),
/// the trunk model at `working_px` on the longer side (default: its 192). Returns a line for
/// the user.
pub fn run_bag(
    bag: &Path,
    o: &Options,
    out: &Path,
    working_px: Option<u32>,
) -> Result<String, BagError> {
    // An earlier run's results go first, and the Foxglove file is written under a temporary
    // name and named last, when everything else is written: a failed run leaves nothing that
    // looks like a result.
    for name in OUTPUTS {
        let p = out.join(name);
        if p.exists() {
            std::fs::remove_file(&p)
                .map_err(|e| work(format!("cannot replace {}: {e}", p.display())))?;
        }
    }
    let partial = out.join("vinepilot.mcap.partial");
    let r = run_into(bag, o, out, &partial, working_px);
    if r.is_err() && partial.exists() {
        // The run's own error is the one reported; a leftover partial file is harmless.
        std::fs::remove_file(&partial).ok();
    }
    r
}

fn run_into(
    bag: &Path,
    o: &Options,
    out: &Path,
    partial: &Path,
    working_px: Option<u32>,
) -> Result<String, BagError> {
    let mut detector = shipped()?;
    if let Some(px) = working_px {
        detector.0.max_side = px;
    }
    let mut rec = Recorder::new(o.config);
    let mut view = Decisions::create(partial).map_err(work)?;
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template("bag [{bar:40}] {pos}/{len} frames ({eta})")
                .unwrap_or(ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        Some(b)
    } else {
        None
    };
    let mut last_tenth = 0;
    let mut progress = |done: u64, total: u64| match &bar {
        Some(b) => {
            b.set_length(total);
            b.set_position(done);
        }
        None => {
            let tenth = done * 10 / total.max(1);
            if tenth > last_tenth {
                last_tenth = tenth;
                crate::cli::out::progress(&format!("bag: {done}/{total} frames"));
            }
        }
    };
    let report = run(
        bag,
        o,
        &mut detector,
        Some(&mut rec),
        Some(&mut view),
        &mut progress,
    )?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    view.finish().map_err(work)?;
    std::fs::rename(partial, out.join("vinepilot.mcap"))
        .map_err(|e| work(format!("cannot name vinepilot.mcap: {e}")))?;
    let log = rec.finish().map_err(work)?;
    std::fs::write(out.join("events.vplog"), &log)
        .map_err(|e| work(format!("cannot write events.vplog: {e}")))?;
    write_report(&report, out)?;
    // What was lost on the way, only when something was.
    let lost = [
        (
            "the detector failed on",
            report.frames.detector_failed,
            "frames",
        ),
        (
            "without depth:",
            report.unmeasured.no_depth,
            "trunk instances",
        ),
        (
            "past a frame's capacity:",
            report.unmeasured.over_capacity,
            "trunk instances",
        ),
        ("unmappable:", report.unmappable, "detections"),
        (
            "lost past a frame's batch:",
            report.overflowed,
            "observations",
        ),
    ]
    .iter()
    .filter(|(_, n, _)| *n > 0)
    .map(|(what, n, unit)| format!("; {what} {n} {unit}"))
    .collect::<String>();
    Ok(format!(
        "{} frames processed ({} skipped), {} detections, {} goals, {} tasks done, final state {}{lost}; wrote {}",
        report.frames.processed,
        report.frames.skipped.values().sum::<u64>(),
        report.detections,
        report.goals.len(),
        report.tasks_done,
        report.final_state,
        out.display()
    ))
}

/// Writes `report.json` and `map.svg` of `report` into `out`.
pub fn write_report(report: &BagReport, out: &Path) -> Result<(), BagError> {
    let json = serde_json::to_string_pretty(report).map_err(work)?;
    std::fs::write(out.join("report.json"), json + "\n")
        .map_err(|e| work(format!("cannot write report.json: {e}")))?;
    crate::map::draw_bag(&out.join("map.svg"), report)
        .map_err(|e| work(format!("cannot draw map.svg: {e}")))
}
