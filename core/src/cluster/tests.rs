//! Worked examples of Algorithm 1 and eq. (1).
use super::*;
use crate::config::{ClusterConfig, Config};
use crate::geometry::Point2;
use crate::time::Instant;

fn obs(x: f32, y: f32, ms: u64) -> Observation {
    Observation::new(x, y, Instant::from_millis(ms), 1.0)
}

fn paper() -> TrunkTable<8> {
    TrunkTable::new(Config::paper().cluster)
}

fn robust() -> TrunkTable<8> {
    TrunkTable::new(Config::robust().cluster)
}

#[test]
fn eq1_running_mean_worked_numbers() {
    // p1 = (1.0, 2.0), a = 1; p2 = (1.2, 2.1): p1 = ((1.0·1 + 1.2)/2, (2.0·1 + 2.1)/2) = (1.1, 2.05)
    // then p2 = (0.9, 1.95), a = 2: p1 = ((1.1·2 + 0.9)/3, (2.05·2 + 1.95)/3) = (1.0333.., 2.0166..)
    for mut t in [paper(), robust()] {
        assert!(matches!(
            t.observe(&obs(1.0, 2.0, 0)).unwrap(),
            Association::Opened {
                id: TrunkId(0),
                evicted: None
            }
        ));
        t.observe(&obs(1.2, 2.1, 1)).unwrap();
        let p = t.get(TrunkId(0)).unwrap().position();
        assert!(
            (p.x - 1.1).abs() < 1e-6 && (p.y - 2.05).abs() < 1e-6,
            "{p:?}"
        );
        t.observe(&obs(0.9, 1.95, 2)).unwrap();
        let tr = t.get(TrunkId(0)).unwrap();
        assert!(
            (tr.position().x - 3.1 / 3.0).abs() < 1e-6
                && (tr.position().y - 6.05 / 3.0).abs() < 1e-6
        );
        assert_eq!(tr.hits(), 3);
        assert_eq!(tr.first_seen(), Instant::ZERO);
        assert_eq!(tr.last_seen(), Instant::from_millis(2));
    }
}

#[test]
fn confirmed_after_more_than_two_hits() {
    let mut t = robust();
    t.observe(&obs(0.0, 0.0, 0)).unwrap();
    t.observe(&obs(0.0, 0.0, 1)).unwrap();
    assert_eq!(t.confirmed().count(), 0, "2 hits is not > 2");
    match t.observe(&obs(0.0, 0.0, 2)).unwrap() {
        Association::Joined { confirmed_now, .. } => assert!(confirmed_now),
        other => panic!("{other:?}"),
    }
    assert_eq!(t.confirmed().count(), 1);
    match t.observe(&obs(0.0, 0.0, 3)).unwrap() {
        Association::Joined { confirmed_now, .. } => assert!(!confirmed_now, "only once"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn paper_updates_every_trunk_in_the_box_robust_only_the_nearest() {
    // Trunks at x = 0 and x = 0.4 (gate 0.25): an observation at 0.2 is in both boxes.
    let mut p = paper();
    p.observe(&obs(0.0, 0.0, 0)).unwrap();
    p.observe(&obs(0.4, 0.0, 0)).unwrap();
    match p.observe(&obs(0.2, 0.0, 1)).unwrap() {
        Association::Joined { id, updated, .. } => assert_eq!((id, updated), (TrunkId(0), 2)),
        other => panic!("{other:?}"),
    }
    assert!((p.get(TrunkId(0)).unwrap().position().x - 0.1).abs() < 1e-6);
    assert!((p.get(TrunkId(1)).unwrap().position().x - 0.3).abs() < 1e-6);

    let mut r = TrunkTable::<8>::new(ClusterConfig {
        merge_radius_m: 0.0,
        ..Config::robust().cluster
    });
    r.observe(&obs(0.0, 0.0, 0)).unwrap();
    r.observe(&obs(0.4, 0.0, 0)).unwrap();
    match r.observe(&obs(0.21, 0.0, 1)).unwrap() {
        Association::Joined { id, updated, .. } => assert_eq!((id, updated), (TrunkId(1), 1)),
        other => panic!("{other:?}"),
    }
    assert_eq!(r.get(TrunkId(0)).unwrap().position().x, 0.0);
}

#[test]
fn paper_gate_is_a_square_robust_gate_a_circle() {
    // (0.24, 0.24) is inside the 0.25 m square but 0.34 m away: outside the circle.
    let mut p = paper();
    p.observe(&obs(0.0, 0.0, 0)).unwrap();
    assert!(matches!(
        p.observe(&obs(0.24, 0.24, 1)).unwrap(),
        Association::Joined { .. }
    ));
    let mut r = robust();
    r.observe(&obs(0.0, 0.0, 0)).unwrap();
    assert!(matches!(
        r.observe(&obs(0.24, 0.24, 1)).unwrap(),
        Association::Opened { .. }
    ));
}

/// Two trunks 0.3 m apart (outside the 0.25 m gate): three sightings at 0, one at 0.3 m;
/// then sightings at `between` join the nearer and pull it within the 0.25 m merge radius of
/// the other: the two become one. The table, holding `hold`, and (survivor, removed).
fn drift_together(hold: Option<TrunkId>, between: f32) -> (TrunkTable<8>, (TrunkId, TrunkId)) {
    let mut t = robust();
    t.hold(hold);
    for (x, ms) in [(0.0, 0), (0.0, 1), (0.0, 2), (0.3, 3)] {
        t.observe(&obs(x, 0.0, ms)).unwrap();
    }
    let merged = (4..10).find_map(|ms| match t.observe(&obs(between, 0.0, ms)).unwrap() {
        Association::Joined {
            id,
            merged_away: Some(gone),
            ..
        } => Some((id, gone)),
        _ => None,
    });
    (t, merged.expect("the duplicates merge"))
}

#[test]
fn robust_merges_duplicates_that_drift_together() {
    // At 0.18 m the sightings join trunk 1 (nearer).
    let (t, (survivor, gone)) = drift_together(None, 0.18);
    assert_eq!(t.len(), 1);
    assert_eq!(t.stats().merged, 1);
    let tr = t.get(survivor).unwrap();
    assert!(t.get(gone).is_none());
    // Exact mean of everything absorbed: 3 x 0.0, 0.3, and k x 0.18.
    let k = tr.hits() - 4;
    let exact = (0.3 + 0.18 * k as f32) / tr.hits() as f32;
    assert!(
        (tr.position().x - exact).abs() < 1e-6,
        "{} vs {exact}",
        tr.position().x
    );
    assert!(tr.spread_m() > 0.0);
}

#[test]
fn a_merge_keeps_the_held_trunk_whichever_is_better_supported() {
    // At 0.18 m the sightings join trunk 1, which the merge removes unheld; at 0.12 m they
    // join trunk 0, and the merge removes its neighbour, trunk 1. Held, each survives.
    for between in [0.18, 0.12] {
        let (_, (kept, gone)) = drift_together(None, between);
        assert_eq!(gone, TrunkId(1));
        let (t, merged) = drift_together(Some(gone), between);
        assert_eq!(merged, (gone, kept), "at {between} m");
        assert_eq!((t.len(), t.held()), (1, Some(gone)));
    }
}

#[test]
fn full_table_evicts_the_stalest_tentative_trunk_never_a_confirmed_one() {
    let mut t = TrunkTable::<3>::new(Config::robust().cluster);
    for ms in 0..3 {
        t.observe(&obs(0.0, 0.0, ms)).unwrap(); // T0 confirmed
    }
    t.observe(&obs(1.0, 0.0, 10)).unwrap(); // T1 tentative, seen at 10
    t.observe(&obs(2.0, 0.0, 20)).unwrap(); // T2 tentative, seen at 20
    assert_eq!(
        t.observe(&obs(3.0, 0.0, 30)).unwrap(),
        Association::Opened {
            id: TrunkId(3),
            evicted: Some(TrunkId(1))
        }
    );
    assert!(t.get(TrunkId(0)).is_some() && t.get(TrunkId(2)).is_some());
    assert_eq!(t.len(), 3);
    // Confirm T2 and T3: now every trunk is confirmed, so a new one is rejected.
    for ms in 31..33 {
        t.observe(&obs(2.0, 0.0, ms)).unwrap();
        t.observe(&obs(3.0, 0.0, ms)).unwrap();
    }
    assert_eq!(t.confirmed().count(), 3);
    assert_eq!(t.observe(&obs(5.0, 0.0, 40)), Err(ClusterError::TableFull));
    assert_eq!(t.stats().rejected_full, 1);
    assert_eq!(t.stats().evicted, 1);
    assert_eq!(t.len(), 3);
}

#[test]
fn non_finite_observations_are_rejected_and_counted() {
    let mut t = robust();
    assert_eq!(
        t.observe(&obs(f32::NAN, 0.0, 0)),
        Err(ClusterError::NonFinite)
    );
    assert_eq!(
        t.observe(&obs(0.0, f32::INFINITY, 0)),
        Err(ClusterError::NonFinite)
    );
    assert_eq!(
        t.observe(&Observation::new(0.0, 0.0, Instant::ZERO, f32::NAN)),
        Err(ClusterError::NonFinite)
    );
    assert_eq!(t.stats().rejected_non_finite, 3);
    assert!(t.is_empty());
}

#[test]
fn visits_are_marked_and_survive_further_observations() {
    let mut t = robust();
    t.observe(&obs(0.0, 0.0, 0)).unwrap();
    t.observe(&obs(1.0, 0.0, 0)).unwrap();
    t.mark_visited(TrunkId(0)).unwrap();
    t.mark_skipped(TrunkId(1), SkipReason::GoalTimeout).unwrap();
    assert_eq!(t.mark_visited(TrunkId(9)), Err(ClusterError::UnknownTrunk));
    t.observe(&obs(0.01, 0.0, 1)).unwrap();
    assert_eq!(t.get(TrunkId(0)).unwrap().visit(), Visit::Visited);
    assert_eq!(
        t.get(TrunkId(1)).unwrap().visit(),
        Visit::Skipped(SkipReason::GoalTimeout)
    );
    assert_eq!(t.len(), 2, "a visited trunk absorbs, it is not re-opened");
}

#[test]
fn spread_is_the_rms_distance_from_the_mean() {
    let mut t = robust();
    for (i, x) in [-0.1f32, 0.1, -0.1, 0.1].into_iter().enumerate() {
        t.observe(&obs(x, 0.0, i as u64)).unwrap();
    }
    let tr = t.get(TrunkId(0)).unwrap();
    assert!((tr.spread_m() - 0.1).abs() < 1e-6, "{}", tr.spread_m());
    let (sx, sy) = tr.std_xy_m();
    assert!((sx - 0.1).abs() < 1e-6 && sy == 0.0);
}

#[test]
fn trunk_ids_display_with_padding() {
    use core::fmt::Write;
    let mut s = heapless::String::<32>::new();
    write!(s, "[{}|{:>5}|{:<4}]", TrunkId(7), TrunkId(12), TrunkId(3)).unwrap();
    assert_eq!(s.as_str(), "[T7|  T12|T3  ]");
}

#[test]
fn weak_detections_are_ignored_by_the_robust_table_only() {
    let mut r = robust();
    assert_eq!(
        r.observe(&Observation::new(0.0, 0.0, Instant::ZERO, 0.3)),
        Err(ClusterError::LowQuality)
    );
    assert_eq!(r.stats().rejected_low_quality, 1);
    assert!(r.is_empty());
    let mut p = paper();
    assert!(
        p.observe(&Observation::new(0.0, 0.0, Instant::ZERO, 0.3))
            .is_ok()
    );
}

#[test]
fn a_capped_memory_follows_a_moving_trunk() {
    // memory 8: nine observations at 0 give the exact mean 0; then every new observation at 1
    // moves the mean by 1/9 of the remaining gap, where the exact mean would move by 1/(n+1).
    let cfg = ClusterConfig {
        memory_hits: 8,
        ..Config::robust().cluster
    };
    let mut t = TrunkTable::<4>::new(cfg);
    for i in 0..9 {
        t.observe(&obs(0.0, 0.0, i)).unwrap();
    }
    assert_eq!(t.get(TrunkId(0)).unwrap().position().x, 0.0);
    t.observe(&obs(0.1, 0.0, 9)).unwrap();
    let x = t.get(TrunkId(0)).unwrap().position().x;
    assert!((x - 0.1 / 9.0).abs() < 1e-6, "{x}");
    let mut p = TrunkTable::<4>::new(Config::paper().cluster);
    for i in 0..9 {
        p.observe(&obs(0.0, 0.0, i)).unwrap();
    }
    p.observe(&obs(0.1, 0.0, 9)).unwrap();
    assert!(
        (p.get(TrunkId(0)).unwrap().position().x - 0.01).abs() < 1e-6,
        "the paper's exact mean"
    );
}

/// Three observations of each point: every one a confirmed trunk.
fn confirmed_row(t: &mut TrunkTable<8>, xs: &[f32], y: f32) {
    for (k, x) in xs.iter().enumerate() {
        for i in 0..3 {
            t.observe(&obs(*x, y, 10 * k as u64 + i)).unwrap();
        }
    }
}

fn frontier_at(x: f32) -> Frontier {
    Frontier {
        point: Point2::new(x, 0.0),
        dir: (1.0, 0.0),
    }
}

#[test]
fn retired_trunks_leave_and_their_resightings_are_absorbed_not_reopened() {
    for mut t in [paper(), robust()] {
        confirmed_row(&mut t, &[0.0, 0.8, 1.6, 2.4], 1.0);
        t.mark_visited(TrunkId(0)).unwrap();
        t.mark_skipped(TrunkId(1), SkipReason::GoalFailed).unwrap();
        // Behind x = 2.0: trunks 0, 1 (done) and 2 (pending, kept by the caller's rule).
        let keep = |tr: &Trunk| tr.visit() == Visit::Pending;
        assert_eq!(t.retire_behind(frontier_at(2.0), keep), 2);
        assert_eq!(t.len(), 2);
        assert!(t.get(TrunkId(0)).is_none() && t.get(TrunkId(2)).is_some());
        let s = *t.retired().stats();
        assert_eq!((s.retired, s.visited, s.skipped, s.pending), (2, 1, 1, 0));
        // A re-sighting of trunk 0, and one of trunk 1 that noise puts ahead of a frontier
        // drawn behind it (the ring catches it): absorbed, never a new trunk.
        assert_eq!(t.observe(&obs(0.02, 1.01, 100)), Ok(Association::Retired));
        let opened = t.stats().opened;
        assert_eq!(t.observe(&obs(0.85, 0.95, 101)), Ok(Association::Retired));
        assert_eq!(t.stats().opened, opened);
        assert_eq!(t.retired().stats().absorbed, 2);
        // Something new ahead of the frontier opens as usual.
        assert!(matches!(
            t.observe(&obs(3.2, 1.0, 102)),
            Ok(Association::Opened { .. })
        ));
    }
}

#[test]
fn the_frontier_only_moves_forward_and_a_new_row_forgets_it() {
    let mut t = robust();
    confirmed_row(&mut t, &[0.0], 1.0);
    t.mark_visited(TrunkId(0)).unwrap();
    t.retire_behind(frontier_at(3.0), |_| false);
    t.retire_behind(frontier_at(1.0), |_| false);
    assert_eq!(t.retired().frontier().unwrap().point.x, 3.0, "never back");
    assert_eq!(t.observe(&obs(2.5, -5.0, 50)), Ok(Association::Retired));
    t.forget_retired();
    assert!(t.retired().frontier().is_none() && t.retired().recent().next().is_none());
    assert!(matches!(
        t.observe(&obs(2.5, -5.0, 51)),
        Ok(Association::Opened { .. })
    ));
    assert_eq!(t.retired().stats().retired, 1, "counters survive a new row");
}

#[test]
fn an_invalid_frontier_retires_nothing() {
    let mut t = robust();
    confirmed_row(&mut t, &[0.0, 0.8], 1.0);
    for bad in [
        Frontier {
            point: Point2::new(f32::NAN, 0.0),
            dir: (1.0, 0.0),
        },
        Frontier {
            point: Point2::new(5.0, 0.0),
            dir: (0.0, 0.0),
        },
        Frontier {
            point: Point2::new(5.0, 0.0),
            dir: (3.0, 4.0),
        },
    ] {
        assert_eq!(t.retire_behind(bad, |_| false), 0, "{bad:?}");
    }
    assert_eq!(t.len(), 2);
    assert!(t.retired().frontier().is_none());
}

#[test]
fn a_long_row_runs_in_a_small_table_when_trunks_retire() {
    // 200 vines 0.8 m apart, seen three times each, in a table of 8: retiring what lies 2 m
    // behind the newest vine keeps the table from filling, and nothing is refused.
    let cfg = ClusterConfig {
        ..Config::robust().cluster
    };
    let mut t = TrunkTable::<8>::new(cfg);
    for k in 0..200u64 {
        let x = 0.8 * k as f32;
        for i in 0..3 {
            t.observe(&obs(x, 1.0, 10 * k + i)).unwrap();
        }
        let done: heapless::Vec<TrunkId, 8> = t.iter().map(|tr| tr.id()).collect();
        for id in done {
            t.mark_visited(id).unwrap();
        }
        t.retire_behind(frontier_at(x - 2.0), |_| false);
        assert!(t.len() <= 4, "{} trunks at vine {k}", t.len());
    }
    assert_eq!(t.stats().rejected_full, 0);
    assert_eq!(t.stats().opened, 200);
    assert_eq!(t.retired().stats().visited, 197);
}
