//! Filling in `report.json` from a run's trials ([`Report::build`]: each trial's outcome,
//! counters, faults and vines, the error statistics over all of them, and the `render`
//! detector's figures summed) and writing it out: as pretty JSON ([`Report::to_json`]) and as
//! the key figures, one line each, for snapshots ([`Report::key_figures`]). Serves
//! `vinepilot sim`'s outputs ([`crate::run`]).

use super::{
    FaultReport, InjectedReport, PerceptionReport, Report, SCHEMA, Stats, Timing, TrialCounters,
    TrialReport, VineReport, r4,
};
use crate::scenario::Scenario;
use crate::sim::Trial;
use std::collections::BTreeMap;

impl Report {
    /// Aggregates `trials` (with their seeds) of `scenario` with `method`.
    pub fn build(
        scenario: &Scenario,
        method: &str,
        seed: u64,
        trials: &[(u64, Trial)],
        timing: Option<Timing>,
    ) -> Report {
        let (mut wp, mut arr, mut yaw) = (Vec::new(), Vec::new(), Vec::new());
        let mut per_vine = Vec::new();
        let mut per_trial = Vec::new();
        let mut faults = Vec::new();
        let mut final_state = BTreeMap::new();
        let mut false_waypoints = 0;
        let mut left_without_reason = 0;
        for (i, (s, t)) in trials.iter().enumerate() {
            let i = i as u32;
            false_waypoints += t.false_waypoints;
            left_without_reason += t
                .vines
                .iter()
                .filter(|v| v.row_done && !v.visited && v.skip.is_none())
                .count();
            *final_state
                .entry(t.final_state.name().to_string())
                .or_insert(0) += 1;
            faults.extend(t.faults.iter().map(|(k, at)| {
                FaultReport {
                    trial: i,
                    kind: serde_json::to_value(k)
                        .ok()
                        .and_then(|v| v.as_str().map(String::from))
                        .unwrap_or_default(),
                    at_s: r4(*at),
                }
            }));
            per_trial.push(TrialReport {
                trial: i,
                seed: *s,
                final_state: t.final_state.name().to_string(),
                sim_s: r4(t.sim_s),
                reasons: t.reasons.clone(),
                counters: TrialCounters {
                    observations_rejected: t.navigator.observations_rejected,
                    table_full: t.navigator.table_full,
                    odometry_jumps: t.navigator.odometry_jumps,
                    correction_tracked: t.correction.tracked,
                    correction_searched: t.correction.searched,
                    correction_recovered: t.correction.recovered,
                    correction_refused: t.correction.refused,
                    injected: t.injected.map(|f| InjectedReport {
                        camera_passed: f.camera.passed,
                        camera_dropped: f.camera.dropped,
                        camera_delayed: f.camera.delayed,
                        camera_stale: f.camera.stale,
                        camera_nan: f.camera.nan,
                        odometry_passed: f.odometry.passed,
                        odometry_dropped: f.odometry.dropped,
                        odometry_stale: f.odometry.stale,
                        odometry_nan: f.odometry.nan,
                        poses_rejected: t.navigator.poses_rejected,
                    }),
                },
            });
            for v in &t.vines {
                wp.extend(v.waypoint_error_m);
                arr.extend(v.arrival_error_m);
                yaw.extend(v.yaw_error_rad);
                let th = &t.truth.things[v.vine];
                per_vine.push(VineReport {
                    trial: i,
                    vine: v.vine,
                    x_m: r4(th.x),
                    y_m: r4(th.y),
                    visited: v.visited,
                    skip_reason: v.skip.map(|r| format!("{r:?}")),
                    waypoint_error_m: v.waypoint_error_m.map(r4),
                    arrival_error_m: v.arrival_error_m.map(r4),
                    yaw_error_rad: v.yaw_error_rad.map(r4),
                });
            }
        }
        let stats: Vec<_> = trials.iter().filter_map(|(_, t)| t.render).collect();
        let perception = (!stats.is_empty()).then(|| {
            let sum = |f: fn(&crate::sim::rendered::RenderStats) -> u64| stats.iter().map(f).sum();
            let (inst, found): (u64, u64) = (sum(|s| s.truth_instances), sum(|s| s.truth_found));
            PerceptionReport {
                frames: sum(|s| s.frames),
                detections_on_vines: sum(|s| s.on_vines),
                detections_on_posts: sum(|s| s.on_posts),
                detections_on_nothing: sum(|s| s.on_nothing),
                detections_beyond_range: sum(|s| s.beyond_range),
                detections_unmappable: sum(|s| s.unmappable),
                instances_without_depth: sum(|s| s.unmeasured.no_depth),
                instances_over_capacity: sum(|s| s.unmeasured.over_capacity),
                instance_recall: r4(found as f64 / inst.max(1) as f64),
            }
        });
        Report {
            schema: SCHEMA,
            scenario: scenario.name.clone(),
            method: method.to_string(),
            robot: vinepilot_sim::robot::RobotModel::of(scenario.robot)
                .name
                .to_string(),
            robot_length_m: vinepilot_sim::robot::RobotModel::of(scenario.robot).length_m,
            seed,
            trials: trials.len() as u32,
            vines_total: per_vine.len(),
            vines_visited: per_vine.iter().filter(|v| v.visited).count(),
            vines_skipped: per_vine.iter().filter(|v| v.skip_reason.is_some()).count(),
            vines_left_without_reason: left_without_reason,
            false_waypoints,
            waypoint_error_m: Stats::of(&wp),
            arrival_error_m: Stats::of(&arr),
            yaw_error_rad: Stats::of(&yaw),
            faults,
            final_state,
            per_trial,
            per_vine,
            perception,
            timing,
        }
    }

    /// The report as pretty JSON with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    }

    /// The key figures, one line each, for snapshots.
    pub fn key_figures(&self) -> BTreeMap<&'static str, String> {
        let f = |o: Option<f64>| o.map_or("-".to_string(), |v| format!("{v:.4}"));
        let mut m = BTreeMap::new();
        m.insert(
            "vines",
            format!(
                "{} of {} visited, {} skipped, {} left without a reason",
                self.vines_visited,
                self.vines_total,
                self.vines_skipped,
                self.vines_left_without_reason
            ),
        );
        m.insert("false_waypoints", self.false_waypoints.to_string());
        if let Some(p) = &self.perception {
            m.insert(
                "perception",
                format!(
                    "{} frames; detections on vines {}, on posts {}, on nothing {}; instance recall {:.4}; instances without depth {}{}",
                    p.frames,
                    p.detections_on_vines,
                    p.detections_on_posts,
                    p.detections_on_nothing,
                    p.instance_recall,
                    p.instances_without_depth,
                    match (p.instances_over_capacity, p.detections_unmappable) {
                        (0, 0) => String::new(),
                        (o, u) => format!(", over capacity {o}; detections unmappable {u}"),
                    }
                ),
            );
        }
        m.insert(
            "waypoint_error_m",
            format!(
                "mean {} std {} p95 {} max {}",
                f(self.waypoint_error_m.mean),
                f(self.waypoint_error_m.std),
                f(self.waypoint_error_m.p95),
                f(self.waypoint_error_m.max)
            ),
        );
        m.insert(
            "arrival_error_m",
            format!(
                "mean {} std {} p95 {} max {}",
                f(self.arrival_error_m.mean),
                f(self.arrival_error_m.std),
                f(self.arrival_error_m.p95),
                f(self.arrival_error_m.max)
            ),
        );
        m.insert(
            "yaw_error_rad",
            format!(
                "mean {} max {}",
                f(self.yaw_error_rad.mean),
                f(self.yaw_error_rad.max)
            ),
        );
        m.insert("final_state", format!("{:?}", self.final_state));
        // The faults that fired, each with how many trials it fired in (when more than one).
        let mut fired: Vec<(String, usize)> = Vec::new();
        for f in &self.faults {
            let key = format!("{}@{:.2}s", f.kind, f.at_s);
            match fired.iter_mut().find(|(k, _)| *k == key) {
                Some((_, n)) => *n += 1,
                None => fired.push((key, 1)),
            }
        }
        m.insert(
            "faults",
            fired
                .iter()
                .map(|(k, n)| {
                    if *n > 1 {
                        format!("{k} x{n}")
                    } else {
                        k.clone()
                    }
                })
                .collect::<Vec<_>>()
                .join(", "),
        );
        m
    }
}
