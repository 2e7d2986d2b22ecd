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
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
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

impl Goal {
    /// The same goal at `pose` (its quaternion recomputed from the new heading): a goal made in
    /// the row frame, carried into `odom`.
    pub fn with_pose(&self, pose: Pose2) -> Goal {
        Goal {
            trunk: self.trunk,
            pose,
            orientation: quaternion(pose.yaw),
        }
    }
}

/// The unit quaternion `[x, y, z, w]` of a heading `yaw` radians about +z.
fn quaternion(yaw: f32) -> [f32; 4] {
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    let q = q.quaternion();
    [q.i, q.j, q.k, q.w]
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

impl core::error::Error for WaypointError {}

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
    Goal {
        trunk: None,
        pose,
        orientation: quaternion(yaw),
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
#[path = "waypoint_tests.rs"]
mod tests;
