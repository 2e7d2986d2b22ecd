//! Waypoints: the goal pose abreast of a trunk, and which trunk to visit next (paper,
//! Section III-A).
//!
//! **Goal** ([`goal_for_point`]): "a new transformation is created with the grapevine trunk at
//! the center … calculated using the angle of the row's vector to the world frame. The Euler
//! angles are converted into a quaternion … the destination pose is determined by adding an
//! offset of `d` in the lateral direction." Here: the trunk frame is the isometry with
//! translation (trunk x, y, 0) and rotation `UnitQuaternion::from_euler_angles(0, 0, yaw)`,
//! `yaw` the row line's angle to `odom`; the goal is that frame applied to
//! (`along_offset_m`, ±`offset_d_m`, 0), the sign putting it on the robot's side of the row, and
//! the goal's heading is the row's, so the robot stands parallel to the row with the arm
//! centred on the plant.
//!
//! **Next target** ([`next_target`]): "the control will choose the closest grapevine to the
//! robot as its next target", restricted to confirmed, still-pending trunks on the primary row
//! line that lie ahead of the robot along the walking direction (with `behind_tolerance_m` of
//! slack). Ties go to the lower trunk id, so the choice is deterministic.

use crate::cluster::{TrunkId, TrunkTable, Visit};
use crate::config::Config;
use crate::geometry::{Point2, Pose2};
use crate::row::{Line, RowEstimate, Side};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

/// A goal pose for the locomotion controller.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Goal {
    /// The trunk this goal serves (`None` for a walk ahead to look for more vines).
    pub trunk: Option<TrunkId>,
    /// Position (metres) and heading (radians) in `odom`.
    pub pose: Pose2,
    /// The same heading as a unit quaternion `[x, y, z, w]` (ROS `geometry_msgs/Quaternion`
    /// order).
    pub orientation: [f32; 4],
}

/// Why no goal could be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WaypointError {
    /// No trunk has that id.
    UnknownTrunk,
    /// A coordinate or the row direction was not finite.
    NonFinite,
}

impl core::fmt::Display for WaypointError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::UnknownTrunk => "no trunk with that id",
            Self::NonFinite => "non-finite trunk position or row direction",
        })
    }
}

/// The goal pose abreast of a trunk at `trunk` on `line`, on `side` of it: `offset_d_m`
/// along the row's normal, `along_offset_m` along the row, heading the row's yaw.
/// Returns the pose and its quaternion `[x, y, z, w]`.
pub fn goal_for_point(
    trunk: Point2,
    line: &Line,
    side: Side,
    cfg: &Config,
) -> Result<(Pose2, [f32; 4]), WaypointError> {
    let yaw = line.yaw();
    if !(trunk.is_finite() && yaw.is_finite()) {
        return Err(WaypointError::NonFinite);
    }
    let rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    let frame = Isometry3::from_parts(Translation3::new(trunk.x, trunk.y, 0.0), rotation);
    let w = &cfg.waypoint;
    let g = frame.transform_point(&Point3::new(
        w.along_offset_m,
        side.sign() * w.offset_d_m,
        0.0,
    ));
    let q = rotation.quaternion();
    Ok((Pose2::new(g.x, g.y, yaw), [q.i, q.j, q.k, q.w]))
}

/// The goal for trunk `id` of `table`. The trunk belongs to the primary or the opposite line of
/// `row`, whichever is nearer; the goal is on the robot's side of that line (for the opposite
/// line, the side facing the primary one).
pub fn goal_for<const N: usize>(
    table: &TrunkTable<N>,
    id: TrunkId,
    row: &RowEstimate,
    cfg: &Config,
) -> Result<Goal, WaypointError> {
    let p = table.get(id).ok_or(WaypointError::UnknownTrunk)?.position();
    let (line, side) = match &row.opposite {
        Some(o) if o.offset(p).abs() < row.primary.offset(p).abs() => {
            let facing = if o.offset(row.primary.origin) >= 0.0 {
                Side::Left
            } else {
                Side::Right
            };
            (o, facing)
        }
        _ => (&row.primary, row.robot_side),
    };
    let (pose, orientation) = goal_for_point(p, line, side, cfg)?;
    Ok(Goal {
        trunk: Some(id),
        pose,
        orientation,
    })
}

/// A goal `distance_m` ahead of the robot along the row (heading the row's yaw), to look for
/// more vines; without a row, straight ahead along the robot's heading. `trunk` is `None`.
pub fn walk_ahead(robot: Pose2, row: Option<&RowEstimate>, distance_m: f32) -> Goal {
    let (dir, yaw) = match row {
        Some(r) => (r.primary.dir, r.primary.yaw()),
        None => (robot.heading(), robot.yaw),
    };
    let pose = Pose2::new(
        robot.x + distance_m * dir.0,
        robot.y + distance_m * dir.1,
        yaw,
    );
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    let q = q.quaternion();
    Goal {
        trunk: None,
        pose,
        orientation: [q.i, q.j, q.k, q.w],
    }
}

/// The next trunk to visit: the closest confirmed, pending trunk on the primary row line
/// (within `row.inlier_m`) that is not more than `behind_tolerance_m` behind the robot along
/// the row. `None` when no such trunk is known.
pub fn next_target<const N: usize>(
    table: &TrunkTable<N>,
    row: &RowEstimate,
    robot: Pose2,
    cfg: &Config,
) -> Option<TrunkId> {
    let line = &row.primary;
    let r = robot.position();
    let at = line.along(r);
    table
        .confirmed()
        .filter(|t| t.visit() == Visit::Pending)
        .filter(|t| line.offset(t.position()).abs() <= cfg.row.inlier_m)
        .filter(|t| line.along(t.position()) - at >= -cfg.waypoint.behind_tolerance_m)
        .min_by(|a, b| {
            a.position()
                .distance_sq(r)
                .total_cmp(&b.position().distance_sq(r))
                .then(a.id().cmp(&b.id()))
        })
        .map(|t| t.id())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::SkipReason;
    use crate::observation::Observation;
    use crate::row::estimate;
    use crate::time::Instant;
    use core::f32::consts::FRAC_PI_2;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    fn line(yaw: f32) -> Line {
        Line {
            origin: Point2::new(0.0, 0.0),
            dir: (libm::cosf(yaw), libm::sinf(yaw)),
            inliers: 5,
            anchor: TrunkId(0),
        }
    }

    #[test]
    fn goal_is_offset_d_on_the_robots_side_parallel_to_the_row() {
        let cfg = Config::robust();
        // Row along +x, robot on its right: goal 0.9 m below the trunk, heading 0.
        let (g, q) = goal_for_point(Point2::new(1.6, 1.0), &line(0.0), Side::Right, &cfg).unwrap();
        assert!(
            close(g.x, 1.6) && close(g.y, 0.1) && close(g.yaw, 0.0),
            "{g:?}"
        );
        assert!(close(q[3], 1.0) && close(q[2], 0.0));
        // Row along +y, robot on its right (+x side): goal 0.9 m to +x, heading π/2,
        // quaternion (0, 0, sin π/4, cos π/4).
        let (g, q) =
            goal_for_point(Point2::new(2.0, 3.0), &line(FRAC_PI_2), Side::Right, &cfg).unwrap();
        assert!(
            close(g.x, 2.9) && close(g.y, 3.0) && close(g.yaw, FRAC_PI_2),
            "{g:?}"
        );
        let s = core::f32::consts::FRAC_1_SQRT_2;
        assert!(
            close(q[0], 0.0) && close(q[1], 0.0) && close(q[2], s) && close(q[3], s),
            "{q:?}"
        );
    }

    #[test]
    fn along_offset_shifts_the_goal_in_the_walking_direction() {
        let mut cfg = Config::paper();
        cfg.waypoint.along_offset_m = -0.3;
        cfg.waypoint.offset_d_m = 1.0;
        let (g, _) =
            goal_for_point(Point2::new(0.0, 0.0), &line(FRAC_PI_2), Side::Left, &cfg).unwrap();
        // Along +y by -0.3, left of +y is -x by 1.0.
        assert!(close(g.x, -1.0) && close(g.y, -0.3), "{g:?}");
    }

    #[test]
    fn walking_ahead_follows_the_row_or_the_heading() {
        let row = RowEstimate {
            primary: line(FRAC_PI_2),
            opposite: None,
            robot_side: Side::Right,
        };
        let g = walk_ahead(Pose2::new(1.0, 2.0, 0.3), Some(&row), 1.5);
        assert!(
            close(g.pose.x, 1.0) && close(g.pose.y, 3.5) && close(g.pose.yaw, FRAC_PI_2),
            "{g:?}"
        );
        assert_eq!(g.trunk, None);
        let g = walk_ahead(Pose2::new(1.0, 2.0, 0.0), None, 1.5);
        assert!(
            close(g.pose.x, 2.5) && close(g.pose.y, 2.0) && close(g.orientation[3], 1.0),
            "{g:?}"
        );
    }

    #[test]
    fn non_finite_inputs_are_errors() {
        let cfg = Config::robust();
        assert_eq!(
            goal_for_point(Point2::new(f32::NAN, 0.0), &line(0.0), Side::Left, &cfg),
            Err(WaypointError::NonFinite)
        );
        let mut bad = line(0.0);
        bad.dir = (f32::NAN, 0.0);
        assert_eq!(
            goal_for_point(Point2::new(0.0, 0.0), &bad, Side::Left, &cfg),
            Err(WaypointError::NonFinite)
        );
    }

    fn row_table(cfg: &Config, sides: &[f32]) -> TrunkTable {
        let mut t = TrunkTable::new(cfg.cluster);
        let mut ms = 0;
        for &y in sides {
            for i in 0..5 {
                for _ in 0..3 {
                    t.observe(&Observation::new(
                        0.8 * i as f32,
                        y,
                        Instant::from_millis(ms),
                        1.0,
                    ))
                    .unwrap();
                    ms += 1;
                }
            }
        }
        t
    }

    #[test]
    fn targets_are_visited_in_order_along_the_row() {
        let cfg = Config::robust();
        let mut t = row_table(&cfg, &[1.0, -1.5]);
        let mut robot = Pose2::new(-0.5, 0.0, 0.0);
        let row = estimate(&t, robot, &cfg.row).unwrap();
        let mut order = heapless::Vec::<u32, 8>::new();
        while let Some(id) = next_target(&t, &row, robot, &cfg) {
            let g = goal_for(&t, id, &row, &cfg).unwrap();
            assert!(
                close(g.pose.y, 0.1),
                "goal on the robot's side of y = 1: {g:?}"
            );
            robot = g.pose;
            order.push(id.0).unwrap();
            t.mark_visited(id).unwrap();
        }
        assert_eq!(
            order.as_slice(),
            &[0, 1, 2, 3, 4],
            "only the primary side, in order"
        );
    }

    #[test]
    fn trunks_behind_skipped_or_off_row_are_not_targets() {
        let cfg = Config::robust();
        let mut t = row_table(&cfg, &[1.0]);
        let row = estimate(&t, Pose2::new(-0.5, 0.0, 0.0), &cfg.row).unwrap();
        // Standing at x = 1.0: the trunk at 0.8 is 0.2 m behind (within the 0.3 m slack).
        assert_eq!(
            next_target(&t, &row, Pose2::new(1.0, 0.1, 0.0), &cfg),
            Some(TrunkId(1))
        );
        // At x = 1.3 it is 0.5 m behind: the next one ahead (1.6) is chosen.
        assert_eq!(
            next_target(&t, &row, Pose2::new(1.3, 0.1, 0.0), &cfg),
            Some(TrunkId(2))
        );
        t.mark_skipped(TrunkId(2), SkipReason::GoalTimeout).unwrap();
        assert_eq!(
            next_target(&t, &row, Pose2::new(1.3, 0.1, 0.0), &cfg),
            Some(TrunkId(3))
        );
        assert_eq!(
            next_target(&t, &row, Pose2::new(9.0, 0.1, 0.0), &cfg),
            None,
            "row complete"
        );
    }

    #[test]
    fn a_goal_for_the_opposite_side_faces_the_primary_side() {
        let cfg = Config::robust();
        let t = row_table(&cfg, &[1.0, -1.5]);
        let row = estimate(&t, Pose2::new(-0.5, 0.0, 0.0), &cfg.row).unwrap();
        let far = t.iter().find(|tr| tr.position().y < -1.0).unwrap().id();
        let g = goal_for(&t, far, &row, &cfg).unwrap();
        assert!(close(g.pose.y, -0.6), "0.9 m above y = -1.5: {g:?}");
        assert_eq!(
            goal_for(&t, TrunkId(999), &row, &cfg),
            Err(WaypointError::UnknownTrunk)
        );
    }
}
