//! `report.json` (schema `vinepilot.report.v1`, documented in `docs/report.md`): what a run of
//! the simulator measured, aggregated over its trials.
//!
//! This module holds the report's types, field by field as `docs/report.md` documents them;
//! `build` fills them in from the trials and writes them out.

mod build;

use serde::Serialize;
use std::collections::BTreeMap;

/// The schema identifier written into every report.
pub const SCHEMA: &str = "vinepilot.report.v1";

/// Summary statistics of a set of errors (all `None` when there are no samples).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Number of samples.
    pub n: usize,
    /// Mean.
    pub mean: Option<f64>,
    /// Population standard deviation.
    pub std: Option<f64>,
    /// 95th percentile (nearest rank).
    pub p95: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
}

/// Rounds to 0.1 mm (or 0.1 mrad): enough for every figure here, and stable across platforms.
fn r4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

impl Stats {
    /// The statistics of `xs`.
    pub fn of(xs: &[f64]) -> Stats {
        if xs.is_empty() {
            return Stats {
                n: 0,
                mean: None,
                std: None,
                p95: None,
                max: None,
            };
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        let mut s = xs.to_vec();
        s.sort_by(f64::total_cmp);
        let rank = ((0.95 * n).ceil() as usize).clamp(1, s.len()) - 1;
        Stats {
            n: xs.len(),
            mean: Some(r4(mean)),
            std: Some(r4(std)),
            p95: Some(r4(s[rank])),
            max: Some(r4(s[s.len() - 1])),
        }
    }
}

/// A fault that fired.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaultReport {
    /// Trial index.
    pub trial: u32,
    /// What fired (`camera-loss`, ...).
    pub kind: String,
    /// When, seconds.
    pub at_s: f64,
}

/// One trial's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialReport {
    /// Trial index.
    pub trial: u32,
    /// The trial's own seed.
    pub seed: u64,
    /// The state the mission ended in.
    pub final_state: String,
    /// Simulated time, seconds.
    pub sim_s: f64,
    /// What the navigator reported (skips, faults, how the row ended), in order.
    pub reasons: Vec<String>,
    /// The navigator's counters over the trial.
    pub counters: TrialCounters,
}

/// One trial's navigator counters: what was refused and what the correction did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialCounters {
    /// Observations the trunk table refused (non-finite, scored low, or the table full).
    pub observations_rejected: u32,
    /// Of those, refused because the table was full of confirmed trunks.
    pub table_full: u32,
    /// Odometry jumps the mission detected.
    pub odometry_jumps: u32,
    /// Frames whose landmark-correction fit was applied, in whole or in part.
    pub correction_tracked: u32,
    /// Frames where the correction searched for a slip beyond its gate.
    pub correction_searched: u32,
    /// Searches that found and corrected a slip.
    pub correction_recovered: u32,
    /// Searches that found no offset enough observations agree on (nothing applied).
    pub correction_refused: u32,
    /// What the scenario's `[sensor_faults]` injected, and what the navigator refused (left
    /// out when the scenario injects none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub injected: Option<InjectedReport>,
}

/// What hal's sensor injectors did in one trial, per item.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InjectedReport {
    /// Camera observations passed through untouched.
    pub camera_passed: u32,
    /// Camera observations lost.
    pub camera_dropped: u32,
    /// Camera observations held back (they arrive in a later frame).
    pub camera_delayed: u32,
    /// Camera observations back-dated.
    pub camera_stale: u32,
    /// Camera observations made NaN.
    pub camera_nan: u32,
    /// Poses passed through untouched.
    pub odometry_passed: u32,
    /// Poses that did not come (the navigator was fed a `Tick`).
    pub odometry_dropped: u32,
    /// Poses replaced by the previous one.
    pub odometry_stale: u32,
    /// Poses made NaN.
    pub odometry_nan: u32,
    /// Poses the navigator refused (non-finite).
    pub poses_rejected: u32,
}

/// One target vine in one trial.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VineReport {
    /// Trial index.
    pub trial: u32,
    /// Vine index in the world.
    pub vine: usize,
    /// True position, metres.
    pub x_m: f64,
    /// True position, metres.
    pub y_m: f64,
    /// Visited (task done at it).
    pub visited: bool,
    /// Why it was skipped, if it was.
    pub skip_reason: Option<String>,
    /// Generated goal vs ideal goal, metres.
    pub waypoint_error_m: Option<f64>,
    /// True robot position at the task vs ideal goal, metres.
    pub arrival_error_m: Option<f64>,
    /// Goal heading vs true row heading, radians.
    pub yaw_error_rad: Option<f64>,
}

/// Wall-clock figures (the only part of a report that is not a function of the inputs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Timing {
    /// Wall-clock time of the run, seconds.
    pub wall_s: f64,
    /// Target vines simulated per wall-clock second.
    pub vines_per_s: f64,
}

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// `vinepilot.report.v1`.
    pub schema: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// The method: `robust` or `paper`.
    pub method: String,
    /// The simulated robot (`aliengo`, `hyqreal`).
    pub robot: String,
    /// Its body length, metres.
    pub robot_length_m: f64,
    /// The run's seed.
    pub seed: u64,
    /// Number of trials.
    pub trials: u32,
    /// Target vines over all trials.
    pub vines_total: usize,
    /// Target vines visited.
    pub vines_visited: usize,
    /// Target vines skipped (with a reason).
    pub vines_skipped: usize,
    /// Target vines neither visited nor skipped with a reason in a row the mission said was
    /// done (`RowDone`): vines the navigator lost silently. Must be 0.
    pub vines_left_without_reason: usize,
    /// Goals for trunks that match no real vine within the gate.
    pub false_waypoints: u32,
    /// Generated goal vs ideal goal, metres.
    pub waypoint_error_m: Stats,
    /// True robot position at the task vs ideal goal, metres (what the paper measured).
    pub arrival_error_m: Stats,
    /// Goal heading vs true row heading, radians.
    pub yaw_error_rad: Stats,
    /// Faults that fired.
    pub faults: Vec<FaultReport>,
    /// How many trials ended in each state.
    pub final_state: BTreeMap<String, u32>,
    /// Each trial.
    pub per_trial: Vec<TrialReport>,
    /// Each target vine of each trial.
    pub per_vine: Vec<VineReport>,
    /// What the segmenter found in the rendered images (`render` detector only, else `null`).
    pub perception: Option<PerceptionReport>,
    /// Wall-clock timing (`null` with `--no-timing`).
    pub timing: Option<Timing>,
}

/// The `render` detector's figures, summed over trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PerceptionReport {
    /// Frames rendered and segmented.
    pub frames: u64,
    /// Detections attributed to a vine (within 0.3 m of it).
    pub detections_on_vines: u64,
    /// Detections attributed to a trellis post: false positives on posts.
    pub detections_on_posts: u64,
    /// Detections near no object: other false positives.
    pub detections_on_nothing: u64,
    /// Detections dropped as farther than `trunk_range_m`.
    pub detections_beyond_range: u64,
    /// Detections whose point would not carry into `odom` (non-finite): dropped.
    pub detections_unmappable: u64,
    /// Trunk instances the detector found that gave no detection: no reliable depth inside
    /// their mask (or a point that would not deproject).
    pub instances_without_depth: u64,
    /// Trunk instances past the detector's capacity of one frame, never measured.
    pub instances_over_capacity: u64,
    /// Share of the true trunk instances in view that a detection found, 0–1.
    pub instance_recall: f64,
}

#[cfg(test)]
mod tests;
