//! Goals, walk-ahead goals and target ordering on hand-made rows.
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
    let (g, _) = goal_for_point(Point2::new(0.0, 0.0), &line(FRAC_PI_2), Side::Left, &cfg).unwrap();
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
