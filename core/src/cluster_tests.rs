//! Worked examples of Algorithm 1 and eq. (1).
use super::*;
use crate::config::Config;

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

#[test]
fn robust_merges_duplicates_that_drift_together() {
    // Two trunks 0.3 m apart (outside the 0.25 m gate); observations at 0.18 m join trunk 1
    // (nearer) and pull it within the 0.25 m merge radius of trunk 0: the two become one.
    let mut t = robust();
    for ms in 0..3 {
        t.observe(&obs(0.0, 0.0, ms)).unwrap();
    }
    t.observe(&obs(0.3, 0.0, 3)).unwrap();
    let mut merged = None;
    for ms in 4..10 {
        if let Association::Joined {
            merged_away: Some(gone),
            id,
            ..
        } = t.observe(&obs(0.18, 0.0, ms)).unwrap()
        {
            merged = Some((id, gone));
            break;
        }
    }
    let (survivor, gone) = merged.expect("the duplicates merge");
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
fn remap_moves_every_trunk_and_ignores_non_finite_results() {
    let mut t = robust();
    t.observe(&obs(1.0, 2.0, 0)).unwrap();
    t.observe(&obs(3.0, 2.0, 0)).unwrap();
    t.remap(|p| Point2::new(p.x + 0.5, p.y - 1.0));
    assert_eq!(t.get(TrunkId(0)).unwrap().position(), Point2::new(1.5, 1.0));
    assert_eq!(t.get(TrunkId(1)).unwrap().position(), Point2::new(3.5, 1.0));
    t.remap(|_| Point2::new(f32::NAN, 0.0));
    assert_eq!(t.get(TrunkId(0)).unwrap().position(), Point2::new(1.5, 1.0));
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
