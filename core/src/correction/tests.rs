//! The correction on a two-sided row: tracking a small error, recovering a slip beyond the
//! gate, the along-row ambiguity of a periodic row, and the cases that must change nothing.
use super::*;
use crate::cluster::TrunkTable;
use crate::config::{ClusterConfig, Config};
use crate::time::Instant;

const SPACING: f32 = 0.8;

/// Both sides of an aisle (y = ±1.25 m), 14 vines each, all confirmed and seen often enough
/// to anchor the correction, in the row frame.
fn table() -> TrunkTable<64> {
    let mut t = TrunkTable::new(Config::robust().cluster);
    for side in [1.25f32, -1.25] {
        for i in 0..14 {
            for k in 0..8 {
                let o = Observation::new(SPACING * i as f32, side, Instant::from_millis(k), 0.9);
                t.observe(&o).unwrap();
            }
        }
    }
    t
}

/// What a robot at `robot` (true pose, row frame) sees of the row, 1–6 m ahead, in an `odom`
/// that is the row frame moved by `odom_error` (`odom = E · row`).
fn frame(robot: Pose2, odom_error: &Rigid2) -> (heapless::Vec<Observation, 32>, Pose2) {
    let mut v = heapless::Vec::new();
    for side in [1.25f32, -1.25] {
        for i in 0..14 {
            let p = Point2::new(SPACING * i as f32, side);
            let ahead = p.x - robot.x;
            if (1.0..=6.0).contains(&ahead) {
                let q = odom_error.apply(p);
                v.push(Observation::new(q.x, q.y, Instant::ZERO, 0.9))
                    .unwrap();
            }
        }
    }
    (v, odom_error.apply_pose(robot))
}

/// How far the correction is from undoing `odom_error` at the trunks ahead, metres.
fn residual(c: &Correction, odom_error: &Rigid2, robot: Pose2) -> f32 {
    [2.0f32, 5.0]
        .iter()
        .map(|d| {
            let p = Point2::new(robot.x + d, 1.25);
            c.to_row(odom_error.apply(p)).distance(p)
        })
        .fold(0.0, f32::max)
}

fn cfg() -> CorrectionConfig {
    Config::robust().correction
}

fn cl() -> ClusterConfig {
    Config::robust().cluster
}

#[test]
fn a_small_error_is_tracked_to_the_millimetre_by_the_rigid_fit() {
    let t = table();
    let robot = Pose2::new(1.0, 0.0, 0.0);
    let e = Rigid2::new(0.12, -0.08, 0.02);
    let rigid = CorrectionConfig {
        radial_bias: false,
        ..cfg()
    };
    // The first frame applies the fit whole (well beyond the noise); what is left, under
    // `track_min_m`, converges by `gain` a frame.
    let mut c = Correction::new();
    for _ in 0..150 {
        let (batch, odom) = frame(robot, &e);
        let out = c.update(&batch, &t, odom, &cl(), &rigid);
        assert!(matches!(out, Outcome::Tracked { .. }), "{out:?}");
    }
    let r = residual(&c, &e, robot);
    assert!(r < 1e-3, "residual {r} m");
    assert_eq!(c.stats().tracked, 150);
}

#[test]
fn with_the_radial_offset_a_depth_bias_is_not_taken_for_odometry_error() {
    let t = table();
    let robot = Pose2::new(1.0, 0.0, 0.0);
    // Every observation 5 cm short, toward the robot: what a depth bias does.
    let biased = |batch: &[Observation], odom: Pose2| -> heapless::Vec<Observation, 32> {
        batch
            .iter()
            .map(|o| {
                let (dx, dy) = (o.position.x - odom.x, o.position.y - odom.y);
                let d = libm::hypotf(dx, dy);
                let k = (d - 0.05) / d;
                Observation::new(odom.x + dx * k, odom.y + dy * k, o.time, o.quality)
            })
            .collect()
    };
    let moved = |radial_bias: bool| {
        let cfg = CorrectionConfig {
            radial_bias,
            ..cfg()
        };
        let mut c = Correction::new();
        for _ in 0..150 {
            let (batch, odom) = frame(robot, &Rigid2::IDENTITY);
            c.update(&biased(&batch, odom), &t, odom, &cl(), &cfg);
        }
        residual(&c, &Rigid2::IDENTITY, robot)
    };
    // The trunks here are exact and every observation is 5 cm short, frame after frame: the
    // rigid fit takes all of it for motion. The offset's prior (a few centimetres, so that it
    // cannot take up a shift along the row) leaves part of it to the fit. (On a robot the
    // trunks are measured with the same bias, and only its change between viewpoints shows.)
    let (with, without) = (moved(true), moved(false));
    assert!(
        without > 0.04,
        "the rigid fit takes the bias for motion: {without} m"
    );
    assert!(
        with < 0.6 * without,
        "with the radial offset the correction moved {with} m, without {without} m"
    );
    // A real error is still corrected: across the row fully, along it for the most part (the
    // part of an along-row shift that a radial offset also explains is left to the trunk
    // table's running means).
    let e = Rigid2::new(0.12, -0.08, 0.02);
    let mut c = Correction::new();
    for _ in 0..150 {
        let (batch, odom) = frame(robot, &e);
        c.update(&batch, &t, odom, &cl(), &cfg());
    }
    let p = Point2::new(robot.x + 2.0, 1.25);
    let off = c.to_row(e.apply(p));
    assert!(
        (off.y - p.y).abs() < 0.005,
        "across the row: {} m",
        off.y - p.y
    );
    assert!(
        (off.x - p.x).abs() < 0.03,
        "along the row: {} m",
        off.x - p.x
    );
}

#[test]
fn a_sideways_slip_beyond_the_gate_is_recovered_in_one_frame() {
    let t = table();
    let robot = Pose2::new(1.0, 0.0, 0.0);
    for dy in [-0.6f32, -0.4, 0.3, 0.45, 0.6] {
        let e = Rigid2::new(0.05, dy, 0.01);
        let mut c = Correction::new();
        let (batch, odom) = frame(robot, &e);
        let out = c.update(&batch, &t, odom, &cl(), &cfg());
        assert!(matches!(out, Outcome::Recovered { .. }), "{dy}: {out:?}");
        let r = residual(&c, &e, robot);
        assert!(r < 0.01, "{dy}: residual {r} m");
    }
}

#[test]
fn a_slip_of_about_the_gate_that_tentative_trunks_half_explain_is_searched() {
    // 0.3 m sideways: every observation misses its anchor. The frame before, half slipped,
    // left tentative trunks where the far half of this frame falls, so half of it is
    // explained where it stands, by trunks that anchor nothing: there is no fit to track on,
    // and six misses say the odometry slipped. Search, and recover.
    let e = Rigid2::new(0.0, 0.3, 0.0);
    let robot = Pose2::new(1.0, 0.0, 0.0);
    let (batch, odom) = frame(robot, &e);
    let mut t = table();
    for o in batch.iter().filter(|o| o.position.x >= 4.5) {
        t.observe(o).unwrap();
    }
    // Six copies of their own, beside the 28 trunks (0.3 m is beyond the cluster's gate).
    assert_eq!(t.len(), 34);
    let mut c = Correction::new();
    let out = c.update(&batch, &t, odom, &cl(), &cfg());
    assert!(matches!(out, Outcome::Recovered { .. }), "{out:?}");
    let r = residual(&c, &e, robot);
    assert!(r < 0.01, "residual {r} m");
    // Six misses: searched at `min_inliers` 6; under it (7), the same frame is one of trunks
    // still tentative, and no search runs.
    for (least, searched) in [(6, true), (7, false)] {
        let k = CorrectionConfig {
            min_inliers: least,
            ..cfg()
        };
        let mut c = Correction::new();
        let out = c.update(&batch, &t, odom, &cl(), &k);
        assert_eq!(c.stats().searched > 0, searched, "{least}: {out:?}");
        if !searched {
            assert_eq!(out, Outcome::TooFew);
        }
    }
}

#[test]
fn along_the_row_a_slip_is_known_modulo_the_spacing_and_the_prior_decides() {
    let t = table();
    let robot = Pose2::new(1.0, 0.0, 0.0);
    // 0.3 m is under half the spacing: recovered. 0.5 m aligns as well with the next vine,
    // 0.3 m the other way, which is shorter: the correction lands a vine off.
    for (dx, expect) in [(0.3f32, 0.0f32), (-0.3, 0.0), (0.5, SPACING)] {
        let e = Rigid2::new(dx, 0.0, 0.0);
        let mut c = Correction::new();
        let (batch, odom) = frame(robot, &e);
        c.update(&batch, &t, odom, &cl(), &cfg());
        let p = Point2::new(3.2, 1.25);
        let off = c.to_row(e.apply(p)).x - p.x;
        assert!((off - expect).abs() < 0.01, "{dx}: off by {off} m");
    }
}

#[test]
fn no_correction_without_enough_evidence_or_with_the_papers_method() {
    let t = table();
    let robot = Pose2::new(1.0, 0.0, 0.0);
    let e = Rigid2::new(0.1, 0.1, 0.0);
    let (batch, odom) = frame(robot, &e);
    let mut c = Correction::new();
    let paper = Config::paper().correction;
    assert_eq!(c.update(&batch, &t, odom, &cl(), &paper), Outcome::Off);
    assert_eq!(
        c.update(&batch[..2], &t, odom, &cl(), &cfg()),
        Outcome::TooFew
    );
    // Weak detections are not used.
    let picky = ClusterConfig {
        min_quality: 0.95,
        ..cl()
    };
    assert_eq!(c.update(&batch, &t, odom, &picky, &cfg()), Outcome::TooFew);
    // Clutter that agrees on no offset is refused.
    let clutter: heapless::Vec<Observation, 8> = [(2.3, 0.4), (3.1, -0.3), (4.55, 0.7), (5.0, 0.0)]
        .iter()
        .map(|(x, y)| Observation::new(*x, *y, Instant::ZERO, 0.9))
        .collect();
    let wide = CorrectionConfig {
        search_m: 1.0,
        ..cfg()
    };
    let out = c.update(&clutter, &t, odom, &cl(), &wide);
    assert!(matches!(out, Outcome::Refused | Outcome::TooFew), "{out:?}");
    assert_eq!(*c.odom_to_row(), Rigid2::IDENTITY);
    let empty = TrunkTable::<64>::new(Config::robust().cluster);
    assert_eq!(
        c.update(&batch, &empty, odom, &cl(), &cfg()),
        Outcome::TooFew
    );
    // Trunks seen only a few times are confirmed, but not yet landmarks.
    let mut young = TrunkTable::<64>::new(Config::robust().cluster);
    for i in 0..14 {
        for k in 0..3 {
            let o = Observation::new(SPACING * i as f32, 1.25, Instant::from_millis(k), 0.9);
            young.observe(&o).unwrap();
        }
    }
    assert_eq!(young.confirmed().count(), 14);
    assert_eq!(
        c.update(&batch, &young, odom, &cl(), &cfg()),
        Outcome::TooFew
    );
}

#[test]
fn a_detected_jump_keeps_the_robot_where_it_was_in_the_row_frame() {
    let mut c = Correction::new();
    c.absorb_jump(Pose2::new(1.0, 2.0, 0.1), Pose2::new(1.5, 1.0, 0.4));
    let p = c.pose_to_row(Pose2::new(1.5, 1.0, 0.4));
    assert!(p.position().distance(Point2::new(1.0, 2.0)) < 1e-5 && (p.yaw - 0.1).abs() < 1e-5);
    // A point seen from the new odometry lands where the old one saw it.
    let before = Rigid2::of_pose(Pose2::new(1.0, 2.0, 0.1)).apply(Point2::new(2.0, 0.5));
    let after = Rigid2::of_pose(Pose2::new(1.5, 1.0, 0.4)).apply(Point2::new(2.0, 0.5));
    assert!(c.to_row(after).distance(before) < 1e-5);
    assert!(c.to_odom(c.to_row(after)).distance(after) < 1e-5);
    assert_eq!(c.stats().jumps, 1);
    c.absorb_jump(Pose2::new(f32::NAN, 0.0, 0.0), Pose2::new(0.0, 0.0, 0.0));
    assert_eq!(c.stats().jumps, 1, "a non-finite jump is ignored");
}
