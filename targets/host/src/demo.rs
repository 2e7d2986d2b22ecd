//! `vinepilot demo`: a fixed vineyard row of observations fed through the real core.
//!
//! Until the simulator lands (issue 4) this is the README's main job: it builds two sides of a
//! row (vines `spacing_m` apart, the aisle `aisle_m` wide), adds a post as a distractor and
//! stray false detections, "sees" each object in several frames with a little deterministic
//! noise, then runs the core: the trunk table (Algorithm 1), the row (eq. (2)), and the
//! waypoints in visiting order (Section III-A), and prints them next to the truth.

use std::fmt::Write as _;
use vinepilot_core::cluster::TrunkTable;
use vinepilot_core::row::{self, Side};
use vinepilot_core::{Config, Instant, Observation, Point2, Pose2, waypoint};

/// Parameters of the demo row.
#[derive(Clone, Copy, Debug)]
pub struct DemoRow {
    /// Vines on each side of the aisle.
    pub vines: u32,
    /// Distance between vines along the row, metres.
    pub spacing_m: f32,
    /// Distance between the two sides of the aisle, metres.
    pub aisle_m: f32,
    /// Frames each vine is seen in.
    pub frames: u32,
    /// Observation noise, metres (uniform ±).
    pub noise_m: f32,
    /// Seed of the noise.
    pub seed: u64,
}

/// A deterministic noise source (SplitMix64 from the hal).
fn noise(rng: &mut vinepilot_hal::fault::SplitMix64, amp: f32) -> f32 {
    (rng.unit_f32() * 2.0 - 1.0) * amp
}

/// What the demo found, for printing and for tests.
#[derive(Debug)]
pub struct DemoResult {
    /// The printed report.
    pub text: String,
    /// Visited trunks' goal errors against the ideal goal from the true vine, metres.
    pub goal_errors_m: Vec<f32>,
    /// Vines on the primary side.
    pub vines: u32,
}

impl DemoResult {
    /// One closing line: how many vines were visited and how good the goals were.
    pub fn summary(&self) -> String {
        let e = &self.goal_errors_m;
        let mean = e.iter().sum::<f32>() / e.len().max(1) as f32;
        let max = e.iter().copied().fold(0.0f32, f32::max);
        format!(
            "visited {} of {} vines on the robot's side; goal error mean {:.4} m, max {:.4} m",
            e.len(),
            self.vines,
            mean,
            max
        )
    }
}

/// Runs the demo with `cfg` and returns the report.
pub fn run(row_spec: &DemoRow, cfg: &Config) -> Result<DemoResult, String> {
    cfg.validate().map_err(|e| e.to_string())?;
    let mut rng = vinepilot_hal::fault::SplitMix64::new(row_spec.seed);
    let left_y = row_spec.aisle_m / 2.0;
    let right_y = -row_spec.aisle_m / 2.0;
    let truth: Vec<Point2> = (0..row_spec.vines)
        .map(|i| Point2::new(row_spec.spacing_m * i as f32, left_y))
        .collect();
    let mut objects: Vec<Point2> = truth.clone();
    objects.extend(
        (0..row_spec.vines).map(|i| Point2::new(row_spec.spacing_m * (i as f32 + 0.5), right_y)),
    );
    // A post near the start of the row, between the robot and the first vine.
    objects.push(Point2::new(0.3, left_y - 0.45));

    let mut table = TrunkTable::<{ vinepilot_core::TRUNK_CAPACITY }>::new(cfg.cluster);
    let mut t_ms = 0u64;
    for _ in 0..row_spec.frames {
        for o in &objects {
            let obs = Observation::new(
                o.x + noise(&mut rng, row_spec.noise_m),
                o.y + noise(&mut rng, row_spec.noise_m),
                Instant::from_millis(t_ms),
                0.9,
            );
            let _ = table.observe(&obs);
            t_ms += 5;
        }
        // A stray false detection each frame, somewhere in the field: never confirmed.
        let stray = Observation::new(
            noise(&mut rng, 6.0) + 6.0,
            noise(&mut rng, 4.0),
            Instant::from_millis(t_ms),
            0.3,
        );
        let _ = table.observe(&stray);
    }

    let mut out = String::new();
    let _ = writeln!(
        out,
        "vinepilot demo: {} vines a side, {:.2} m apart, aisle {:.2} m, {} frames, noise ±{:.3} m, method {:?}",
        row_spec.vines,
        row_spec.spacing_m,
        row_spec.aisle_m,
        row_spec.frames,
        row_spec.noise_m,
        cfg.cluster.method
    );
    let s = table.stats();
    let _ = writeln!(
        out,
        "\ntrunk table: {} trunks ({} confirmed) from {} observations; opened {}, evicted {}, merged {}",
        table.len(),
        table.confirmed().count(),
        s.observations,
        s.opened,
        s.evicted,
        s.merged
    );
    let _ = writeln!(
        out,
        "  {:>4}  {:>8}  {:>8}  {:>5}  {:>9}  confirmed",
        "id", "x [m]", "y [m]", "hits", "spread[m]"
    );
    for t in table.iter().filter(|t| t.hits() > 1) {
        let p = t.position();
        let _ = writeln!(
            out,
            "  {:>4}  {:>8.3}  {:>8.3}  {:>5}  {:>9.3}  {}",
            t.id(),
            p.x,
            p.y,
            t.hits(),
            t.spread_m(),
            if t.is_confirmed() { "yes" } else { "no" }
        );
    }

    let mut robot = Pose2::new(-1.0, 0.0, 0.0);
    let mut est =
        row::estimate(&table, robot, &cfg.row).map_err(|e| format!("no row found: {e}"))?;
    let side = |s: Side| if s == Side::Left { "left" } else { "right" };
    let _ = writeln!(
        out,
        "\nrow: yaw {:.4} rad through ({:.3}, {:.3}), {} trunks; robot on its {} side; other side: {}",
        est.primary.yaw(),
        est.primary.origin.x,
        est.primary.origin.y,
        est.primary.inliers,
        side(est.robot_side),
        est.opposite.map_or("not seen".to_string(), |o| format!(
            "yaw {:.4} rad at offset {:.3} m, {} trunks",
            o.yaw(),
            est.primary.offset(o.origin),
            o.inliers
        ))
    );

    let _ = writeln!(
        out,
        "\nwaypoints in visiting order (goal = trunk + d = {:.2} m on the robot's side):",
        cfg.waypoint.offset_d_m
    );
    let _ = writeln!(
        out,
        "  {:>3}  {:>5}  {:>8}  {:>8}  {:>9}  {:>14}",
        "#", "trunk", "x [m]", "y [m]", "yaw [rad]", "goal error [m]"
    );
    let mut errors = Vec::new();
    let mut n = 0;
    while let Some(id) = waypoint::next_target(&table, &est, robot, cfg) {
        let g = waypoint::goal_for(&table, id, &est, cfg).map_err(|e| e.to_string())?;
        let p = table.get(id).map(|t| t.position()).unwrap_or_default();
        // The ideal goal: the nearest true vine, offset by d toward the aisle centre.
        let ideal = truth
            .iter()
            .min_by(|a, b| a.distance_sq(p).total_cmp(&b.distance_sq(p)))
            .map(|v| {
                Point2::new(
                    v.x + cfg.waypoint.along_offset_m,
                    v.y - cfg.waypoint.offset_d_m,
                )
            })
            .unwrap_or_default();
        let err = ideal.distance(g.pose.position());
        errors.push(err);
        n += 1;
        let _ = writeln!(
            out,
            "  {:>3}  {:>5}  {:>8.3}  {:>8.3}  {:>9.4}  {:>14.4}",
            n, id, g.pose.x, g.pose.y, g.pose.yaw, err
        );
        let _ = table.mark_visited(id);
        robot = g.pose;
        est = row::refine(&est, &table, robot, &cfg.row).unwrap_or(est);
        if n > 4 * row_spec.vines {
            break;
        }
    }
    Ok(DemoResult {
        text: out,
        goal_errors_m: errors,
        vines: row_spec.vines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> DemoRow {
        DemoRow {
            vines: 6,
            spacing_m: 0.8,
            aisle_m: 2.5,
            frames: 4,
            noise_m: 0.02,
            seed: 1,
        }
    }

    #[test]
    fn robust_demo_visits_every_vine_with_centimetre_goals() {
        let r = run(&spec(), &Config::robust()).unwrap();
        assert_eq!(r.goal_errors_m.len() as u32, r.vines, "{}", r.text);
        assert!(r.goal_errors_m.iter().all(|e| *e < 0.05), "{}", r.text);
    }

    #[test]
    fn paper_demo_runs_and_reports() {
        let r = run(&spec(), &Config::paper()).unwrap();
        assert!(r.text.contains("waypoints in visiting order"));
    }

    #[test]
    fn bad_config_is_an_error() {
        let mut c = Config::robust();
        c.cluster.gate_radius_m = -1.0;
        assert!(
            run(&spec(), &c)
                .unwrap_err()
                .contains("cluster.gate_radius_m")
        );
    }
}
