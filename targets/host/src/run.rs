//! `vinepilot sim`: runs a scenario's trials with the simulator's runner
//! ([`vinepilot_sim::run`]: in parallel, each with its own seed, so the result is the same for
//! any number of threads) and perception's shipped trunk model for the `render` detector,
//! writes `report.json` and `map.svg`, and prints a summary.

use crate::report::{Report, Timing};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use vinepilot_core::Config;
use vinepilot_perception::{Pipeline, TrunkDetector, onnx::OnnxSegmenter};
pub use vinepilot_sim::run::{config_for, trial_seed};
use vinepilot_sim::scenario::Scenario;
use vinepilot_sim::{MakeDetector, Trial};

/// What to run.
pub struct RunSpec<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The method: `paper` or `robust`.
    pub method: &'a str,
    /// The core configuration of that method.
    pub config: Config,
    /// Trials.
    pub trials: u32,
    /// The run's seed.
    pub seed: u64,
    /// Worker threads (0 = one per core).
    pub threads: usize,
    /// Include wall-clock timing in the report.
    pub timing: bool,
    /// Show a progress bar.
    pub progress: bool,
}

/// The `render` detector's trunk detector: the shipped ONNX segmenter at its working
/// resolution (the rendered image scaled down to at most
/// [`vinepilot_perception::onnx::WORKING_MAX_SIDE_PX`] on the long side, as `detect`, `bag` and
/// `node` run it), through perception's pipeline (instances, split by depth, depth,
/// deprojection).
pub fn shipped_detector() -> Result<Box<dyn TrunkDetector>, String> {
    Ok(Box::new(Pipeline(OnnxSegmenter::shipped()?)))
}

/// [`shipped_detector`] as the simulator takes it.
pub const SHIPPED: MakeDetector<'static> = &shipped_detector;

/// Runs every trial; returns the report, the trials (with their seeds) and every waypoint error.
pub fn run(spec: &RunSpec<'_>) -> Result<(Report, Vec<(u64, Trial)>), String> {
    let cfg = config_for(spec.scenario, spec.config);
    let bar = if spec.progress && spec.trials > 1 {
        let b = ProgressBar::new(u64::from(spec.trials));
        b.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} trials ({eta})")
                .unwrap_or(ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_message(format!("{} ({})", spec.scenario.name, spec.method));
        b
    } else {
        ProgressBar::hidden()
    };
    let started = std::time::Instant::now();
    let trials = vinepilot_sim::run::run_trials(
        spec.scenario,
        &cfg,
        spec.trials,
        spec.seed,
        spec.threads,
        Some(SHIPPED),
        &|| bar.inc(1),
    );
    bar.finish_and_clear();
    let trials = trials?;
    let wall = started.elapsed().as_secs_f64();
    let vines: usize = trials.iter().map(|(_, t)| t.vines.len()).sum();
    let timing = spec.timing.then(|| Timing {
        wall_s: (wall * 1e4).round() / 1e4,
        vines_per_s: (vines as f64 / wall.max(1e-9)).round(),
    });
    let report = Report::build(spec.scenario, spec.method, spec.seed, &trials, timing);
    Ok((report, trials))
}

/// Writes `report.json` and `map.svg` into `out`.
pub fn write_outputs(out: &Path, report: &Report, trials: &[(u64, Trial)]) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let json = out.join("report.json");
    std::fs::write(&json, report.to_json())
        .map_err(|e| format!("cannot write {}: {e}", json.display()))?;
    let errors: Vec<f64> = trials
        .iter()
        .flat_map(|(_, t)| t.vines.iter().filter_map(|v| v.waypoint_error_m))
        .collect();
    if let Some((_, first)) = trials.first() {
        let svg = out.join("map.svg");
        crate::map::draw(&svg, first, report, &errors)
            .map_err(|e| format!("cannot draw {}: {e}", svg.display()))?;
    }
    Ok(())
}

/// The summary table of one or more reports (side by side).
pub fn summary(reports: &[&Report]) -> String {
    let mut s = String::new();
    let head: Vec<String> = reports
        .iter()
        .map(|r| format!("{} / {}", r.scenario, r.method))
        .collect();
    let w = head.iter().map(String::len).max().unwrap_or(10).max(28);
    s.push_str(&format!("{:<22}", ""));
    for h in &head {
        s.push_str(&format!(" {h:>w$}"));
    }
    s.push('\n');
    let cm = |v: Option<f64>| v.map_or("-".into(), |v| format!("{:.1}", v * 100.0));
    type Row<'r> = (&'r str, Box<dyn Fn(&Report) -> String>);
    let rows: Vec<Row<'_>> = vec![
        ("trials", Box::new(|r: &Report| r.trials.to_string())),
        (
            "vines visited",
            Box::new(|r: &Report| {
                format!(
                    "{} / {} ({:.1} %)",
                    r.vines_visited,
                    r.vines_total,
                    100.0 * r.vines_visited as f64 / r.vines_total.max(1) as f64
                )
            }),
        ),
        (
            "vines skipped",
            Box::new(|r: &Report| r.vines_skipped.to_string()),
        ),
        (
            "vines left, no reason",
            Box::new(|r: &Report| r.vines_left_without_reason.to_string()),
        ),
        (
            "false waypoints",
            Box::new(|r: &Report| r.false_waypoints.to_string()),
        ),
        (
            "trunk instance recall",
            Box::new(|r: &Report| {
                r.perception.as_ref().map_or("-".into(), |p| {
                    format!("{:.1} %", 100.0 * p.instance_recall)
                })
            }),
        ),
        (
            "trunks without depth",
            Box::new(|r: &Report| {
                r.perception.as_ref().map_or("-".into(), |p| {
                    let over = match p.instances_over_capacity {
                        0 => String::new(),
                        n => format!(" (+{n} past the frame's capacity)"),
                    };
                    format!("{}{over}", p.instances_without_depth)
                })
            }),
        ),
        (
            "detections on posts",
            Box::new(|r: &Report| {
                r.perception.as_ref().map_or("-".into(), |p| {
                    format!(
                        "{} of {}",
                        p.detections_on_posts,
                        p.detections_on_vines + p.detections_on_posts + p.detections_on_nothing
                    )
                })
            }),
        ),
        (
            "waypoint error [cm]",
            Box::new(move |r: &Report| {
                format!(
                    "{} ± {} (p95 {})",
                    cm(r.waypoint_error_m.mean),
                    cm(r.waypoint_error_m.std),
                    cm(r.waypoint_error_m.p95)
                )
            }),
        ),
        (
            "arrival error [cm]",
            Box::new(move |r: &Report| {
                format!(
                    "{} ± {} (p95 {})",
                    cm(r.arrival_error_m.mean),
                    cm(r.arrival_error_m.std),
                    cm(r.arrival_error_m.p95)
                )
            }),
        ),
        (
            "yaw error [mrad]",
            Box::new(|r: &Report| {
                r.yaw_error_rad
                    .mean
                    .map_or("-".into(), |v| format!("{:.1}", v * 1000.0))
            }),
        ),
        (
            "final state",
            Box::new(|r: &Report| {
                r.final_state
                    .iter()
                    .map(|(k, v)| format!("{k} x{v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }),
        ),
        (
            "wall time [s]",
            Box::new(|r: &Report| {
                r.timing
                    .as_ref()
                    .map_or("-".into(), |t| format!("{:.2}", t.wall_s))
            }),
        ),
        (
            "vines / s",
            Box::new(|r: &Report| {
                r.timing
                    .as_ref()
                    .map_or("-".into(), |t| format!("{:.0}", t.vines_per_s))
            }),
        ),
    ];
    for (name, f) in rows {
        s.push_str(&format!("{name:<22}"));
        for r in reports {
            s.push_str(&format!(" {:>w$}", f(r)));
        }
        s.push('\n');
    }
    s
}
