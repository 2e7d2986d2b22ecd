//! Row estimation on hand-made trunk layouts.
use super::*;
use crate::config::{Config, TRUNK_CAPACITY};
use crate::observation::Observation;
use crate::time::Instant;

type Pts = heapless::Vec<(f32, f32), 64>;

fn table(points: &[(f32, f32)], method: Method) -> TrunkTable {
    let cfg = match method {
        Method::Paper => Config::paper().cluster,
        Method::Robust => Config::robust().cluster,
    };
    let mut t = TrunkTable::<TRUNK_CAPACITY>::new(cfg);
    for (i, &(x, y)) in points.iter().enumerate() {
        for k in 0..3 {
            t.observe(&Observation::new(
                x,
                y,
                Instant::from_millis((i * 3 + k) as u64),
                1.0,
            ))
            .unwrap();
        }
    }
    assert_eq!(t.confirmed().count(), points.len());
    t
}

fn cfg(method: Method) -> RowConfig {
    match method {
        Method::Paper => Config::paper().row,
        Method::Robust => Config::robust().row,
    }
}

fn row_at(y: f32, n: usize) -> impl Iterator<Item = (f32, f32)> {
    (0..n).map(move |i| (0.8 * i as f32, y))
}

#[test]
fn straight_row_both_methods() {
    let pts: Pts = row_at(1.0, 5).collect();
    for m in [Method::Paper, Method::Robust] {
        let t = table(&pts, m);
        let r = estimate(&t, Pose2::new(-0.5, 0.0, 0.0), &cfg(m)).unwrap();
        assert!(r.primary.yaw().abs() < 1e-5, "{m:?}: {}", r.primary.yaw());
        assert_eq!(r.primary.anchor, TrunkId(0));
        assert_eq!(r.primary.inliers, 5);
        assert!(
            (r.primary.origin.y - 1.0).abs() < 1e-5 && r.primary.origin.x.abs() < 1e-5,
            "{:?}",
            r.primary.origin
        );
        assert_eq!(
            r.robot_side,
            Side::Right,
            "the robot is below a row at y = 1 walking +x"
        );
        assert!(r.opposite.is_none());
    }
}

#[test]
fn both_sides_of_the_row_and_the_robot_between_them() {
    // Left side at y = +1.0, right side at y = -1.5, robot at y = 0 walking +x.
    let pts: Pts = row_at(1.0, 5).chain(row_at(-1.5, 5)).collect();
    for m in [Method::Paper, Method::Robust] {
        let t = table(&pts, m);
        let r = estimate(&t, Pose2::new(-0.5, 0.0, 0.0), &cfg(m)).unwrap();
        assert!(
            (r.primary.origin.y - 1.0).abs() < 1e-5,
            "{m:?} primary {:?}",
            r.primary
        );
        assert_eq!(r.robot_side, Side::Right);
        let o = r.opposite.expect("other side seen");
        assert!(
            (o.origin.y + 1.5).abs() < 1e-5 && o.yaw().abs() < 1e-5,
            "{m:?} opposite {o:?}"
        );
        assert_eq!(o.inliers, 5);
    }
}

#[test]
fn a_distractor_near_the_first_trunk_hijacks_the_paper_line_not_the_robust_one() {
    // A post 0.5 m from the first vine, closer than the next vine (0.8 m): the paper's
    // "shortest line" runs from the first vine to the post; the robust line has 5 inliers.
    let mut pts: Pts = row_at(1.0, 5).collect();
    pts.push((0.3, 0.6)).unwrap();
    let robot = Pose2::new(-0.5, 0.0, 0.0);
    let p = estimate(&table(&pts, Method::Paper), robot, &cfg(Method::Paper)).unwrap();
    assert!(
        p.primary.yaw().abs() > 0.5,
        "paper follows the post: {}",
        p.primary.yaw()
    );
    let r = estimate(&table(&pts, Method::Robust), robot, &cfg(Method::Robust)).unwrap();
    assert!(r.primary.yaw().abs() < 1e-5, "{r:?}");
    assert_eq!(r.primary.inliers, 5);
}

#[test]
fn paper_prefers_a_row_over_a_line_across_rows() {
    // Only two trunks per side: the along-row line (0.8 m) is shorter than across (2.5 m).
    let pts = [(0.0, 1.0), (0.8, 1.0), (0.0, -1.5), (0.8, -1.5)];
    let r = estimate(
        &table(&pts, Method::Paper),
        Pose2::new(-0.5, 0.0, 0.0),
        &cfg(Method::Paper),
    )
    .unwrap();
    assert!(r.primary.yaw().abs() < 1e-5, "{}", r.primary.yaw());
}

#[test]
fn tls_fits_a_noisy_row_better_than_the_paper_line() {
    // ±3 cm of lateral noise on a row at 0.3 rad; the paper's line goes from gp to the farthest
    // member, the robust one fits all of them.
    let yaw = 0.3f32;
    let noise = [0.03f32, -0.02, 0.025, -0.03, 0.01, -0.015, 0.02, -0.025];
    let pts: Pts = noise
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let s = 0.8 * i as f32;
            (
                s * libm::cosf(yaw) - n * libm::sinf(yaw),
                s * libm::sinf(yaw) + n * libm::cosf(yaw) + 1.0,
            )
        })
        .collect();
    let robot = Pose2::new(0.0, 0.0, yaw);
    let mut c = cfg(Method::Paper);
    c.epsilon_m2 = 0.5;
    let p = estimate(&table(&pts, Method::Paper), robot, &c).unwrap();
    let r = estimate(&table(&pts, Method::Robust), robot, &cfg(Method::Robust)).unwrap();
    let (ep, er) = ((p.primary.yaw() - yaw).abs(), (r.primary.yaw() - yaw).abs());
    assert!(er < 0.01, "robust yaw error {er}");
    assert!(er < ep, "robust {er} vs paper {ep}");
}

#[test]
fn direction_follows_the_robot_heading() {
    let pts: Pts = row_at(1.0, 4).collect();
    let r = estimate(
        &table(&pts, Method::Robust),
        Pose2::new(3.0, 0.0, 3.0),
        &cfg(Method::Robust),
    )
    .unwrap();
    assert!(
        (r.primary.yaw().abs() - core::f32::consts::PI).abs() < 1e-5,
        "{}",
        r.primary.yaw()
    );
    assert_eq!(
        r.robot_side,
        Side::Left,
        "walking -x, a row at y = 1 is on the right; the robot on its left"
    );
}

#[test]
fn paper_falls_back_to_lines_through_gp_when_it_stands_mid_row() {
    // The closest trunk is in the middle of the row: no line has it first.
    let pts: Pts = row_at(1.0, 5).collect();
    let r = estimate(
        &table(&pts, Method::Paper),
        Pose2::new(1.6, 0.0, 0.0),
        &cfg(Method::Paper),
    )
    .unwrap();
    assert!(r.primary.yaw().abs() < 1e-5);
    assert_eq!(r.primary.anchor, TrunkId(2));
}

#[test]
fn refine_follows_a_bent_row() {
    // The row turns by 0.25 rad after the fifth vine; walking to x = 3.2 and refining tilts
    // the line toward the new heading, where the initial estimate was straight.
    let mut pts: Pts = row_at(1.0, 5).collect();
    let (b0, bend) = ((3.2f32, 1.0f32), 0.25f32);
    for i in 1..=6 {
        let s = 0.8 * i as f32;
        pts.push((b0.0 + s * libm::cosf(bend), b0.1 + s * libm::sinf(bend)))
            .unwrap();
    }
    let t = table(&pts[..5], Method::Robust);
    let c = cfg(Method::Robust);
    let first = estimate(&t, Pose2::new(-0.5, 0.0, 0.0), &c).unwrap();
    assert!(first.primary.yaw().abs() < 1e-5);
    let t = table(&pts, Method::Robust);
    let mut r = first;
    let mut c2 = c;
    c2.local_window_m = 2.5;
    for x in [2.4f32, 3.2, 4.0, 4.8, 5.6] {
        r = refine(
            &r,
            &t,
            Pose2::new(x, 0.0 + (x - 3.2).max(0.0) * 0.25, 0.0),
            &c2,
        )
        .unwrap();
    }
    assert!(
        (r.primary.yaw() - bend).abs() < 0.08,
        "refined yaw {}",
        r.primary.yaw()
    );
}

#[test]
fn refine_keeps_the_row_when_nothing_better_is_found() {
    let pts: Pts = row_at(1.0, 5).collect();
    let t = table(&pts, Method::Robust);
    let c = cfg(Method::Robust);
    let r = estimate(&t, Pose2::new(-0.5, 0.0, 0.0), &c).unwrap();
    let empty = TrunkTable::<TRUNK_CAPACITY>::new(Config::robust().cluster);
    let kept = refine(&r, &empty, Pose2::new(0.0, 0.0, 0.0), &c).unwrap();
    assert_eq!(kept.primary, r.primary);
    let p = refine(&r, &t, Pose2::new(0.0, 0.0, 0.0), &cfg(Method::Paper)).unwrap();
    assert!(p.primary.yaw().abs() < 1e-5);
}

#[test]
fn errors() {
    let t = table(&[(0.0, 1.0), (0.8, 1.0)], Method::Robust);
    assert_eq!(
        estimate(&t, Pose2::default(), &cfg(Method::Robust)),
        Err(RowError::TooFewTrunks)
    );
    assert_eq!(
        estimate(&t, Pose2::new(f32::NAN, 0.0, 0.0), &cfg(Method::Robust)),
        Err(RowError::NonFinitePose)
    );
    // Three trunks in a triangle: no line holds three.
    let tri = table(&[(0.0, 1.0), (0.8, 1.0), (0.4, 2.0)], Method::Robust);
    assert_eq!(
        estimate(&tri, Pose2::default(), &cfg(Method::Robust)),
        Err(RowError::NoLine)
    );
    let mut pc = cfg(Method::Paper);
    pc.min_trunks = 3;
    assert_eq!(estimate(&tri, Pose2::default(), &pc), Err(RowError::NoLine));
}

#[test]
fn robust_visits_the_nearer_side_even_when_the_far_side_shows_more_trunks() {
    let pts: Pts = row_at(1.0, 4).chain(row_at(-1.5, 8)).collect();
    let r = estimate(
        &table(&pts, Method::Robust),
        Pose2::new(-0.5, 0.0, 0.0),
        &cfg(Method::Robust),
    )
    .unwrap();
    assert!((r.primary.origin.y - 1.0).abs() < 1e-5, "{:?}", r.primary);
    assert_eq!(r.primary.inliers, 4);
    assert_eq!(r.opposite.map(|o| o.inliers), Some(8));
}

#[test]
fn robust_waits_while_a_nearer_row_is_not_established() {
    // The far side (y = -1.5) has 5 confirmed trunks, the near side (y = 1.0) only 2: the
    // robust estimate waits; once the near side has 3, it is the row.
    let mut pts: Pts = row_at(-1.5, 5).collect();
    pts.extend(row_at(1.0, 2));
    let robot = Pose2::new(-0.5, 0.3, 0.0);
    assert_eq!(
        estimate(&table(&pts, Method::Robust), robot, &cfg(Method::Robust)),
        Err(RowError::NoLine)
    );
    pts.push((1.6, 1.0)).unwrap();
    let r = estimate(&table(&pts, Method::Robust), robot, &cfg(Method::Robust)).unwrap();
    assert!((r.primary.origin.y - 1.0).abs() < 1e-5, "{:?}", r.primary);
}
