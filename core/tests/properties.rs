//! Property tests of the core's contracts: bounded memory, no panics on any input, confirmed
//! trunks never evicted, and the running mean of eq. (1) equal to the exact mean.
use proptest::prelude::*;
use std::collections::HashMap;
use vinepilot_core::cluster::{Association, TrunkTable};
use vinepilot_core::config::{Config, DepthConfig, DepthRange, Method};
use vinepilot_core::depth::{DepthImage, Mask, PixelRect, reliable_depth};
use vinepilot_core::{Instant, Observation, Pose2, row, waypoint};

const CAP: usize = 8;

fn cfg(paper: bool) -> Config {
    if paper {
        Config::paper()
    } else {
        Config::robust()
    }
}

/// Any f32 at all, or (more often) a coordinate in a small field so trunks collide.
fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![1 => any::<f32>(), 4 => -3.0f32..3.0]
}

fn obs_any() -> impl Strategy<Value = (f32, f32, u16, f32)> {
    (
        coord(),
        coord(),
        any::<u16>(),
        prop_oneof![any::<f32>(), 0.0f32..1.0],
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn table_is_bounded_never_panics_and_never_evicts_confirmed(
        paper in any::<bool>(),
        obs in prop::collection::vec(obs_any(), 1..400),
    ) {
        let c = cfg(paper);
        let mut t = TrunkTable::<CAP>::new(c.cluster);
        let mut confirmed: HashMap<u32, ()> = HashMap::new();
        for (x, y, ms, q) in obs {
            let r = t.observe(&Observation::new(x, y, Instant::from_millis(ms as u64), q));
            prop_assert!(t.len() <= CAP);
            let mut merged_away = None;
            match r {
                Ok(Association::Opened { evicted: Some(e), .. }) => {
                    prop_assert!(!confirmed.contains_key(&e.0), "confirmed trunk {e} evicted");
                }
                Ok(Association::Joined { merged_away: Some(m), id, .. }) => {
                    prop_assert!(!paper, "paper mode never merges");
                    merged_away = Some(m);
                    if confirmed.remove(&m.0).is_some() {
                        prop_assert!(t.get(id).unwrap().is_confirmed(), "a merged confirmed trunk stays confirmed");
                    }
                }
                _ => {}
            }
            for id in confirmed.keys() {
                prop_assert!(t.iter().any(|tr| tr.id().0 == *id), "confirmed T{id} vanished");
            }
            for tr in t.confirmed() {
                confirmed.insert(tr.id().0, ());
            }
            prop_assert!(merged_away.is_none_or(|m| t.get(m).is_none()));
            let s = t.stats();
            prop_assert_eq!(s.opened - s.evicted - s.merged, t.len() as u32);
        }
    }

    #[test]
    fn running_mean_equals_the_exact_mean_of_associated_observations(
        paper in any::<bool>(),
        weighted in any::<bool>(),
        obs in prop::collection::vec((-3.0f32..3.0, -3.0f32..3.0, 0.05f32..=1.0), 1..300),
    ) {
        // Each observation counts its weight (range weighting); unweighted, every one counts 1
        // and this is the paper's exact mean.
        // The exact mean of eq. (1): no forgetting (the paper's memory, u32::MAX).
        let mut c = cfg(paper);
        c.cluster.memory_hits = u32::MAX;
        let r = c.cluster.gate_radius_m;
        let mut t = TrunkTable::<CAP>::new(c.cluster);
        let mut lists: HashMap<u32, Vec<(f64, f64, f64)>> = HashMap::new();
        for (i, (x, y, w)) in obs.into_iter().enumerate() {
            let w = if weighted { w } else { 1.0 };
            let q = (x as f64, y as f64, w as f64);
            // Paper mode: which trunks hold the observation in their square gate, before it.
            let boxed: Vec<u32> = t
                .iter()
                .filter(|tr| (x - tr.position().x).abs() <= r && (y - tr.position().y).abs() <= r)
                .map(|tr| tr.id().0)
                .collect();
            let o = Observation::new(x, y, Instant::from_millis(i as u64), 1.0);
            match t.observe_weighted(&o, w) {
                Ok(Association::Opened { id, evicted }) => {
                    if let Some(e) = evicted {
                        lists.remove(&e.0);
                    }
                    lists.insert(id.0, vec![q]);
                }
                Ok(Association::Joined { id, updated, merged_away, .. }) => {
                    if paper {
                        prop_assert_eq!(updated as usize, boxed.len());
                        for b in &boxed {
                            lists.get_mut(b).unwrap().push(q);
                        }
                    } else {
                        lists.get_mut(&id.0).unwrap().push(q);
                        if let Some(m) = merged_away {
                            let gone = lists.remove(&m.0).unwrap();
                            lists.get_mut(&id.0).unwrap().extend(gone);
                        }
                    }
                }
                Ok(Association::Retired) => prop_assert!(false, "nothing retired, nothing absorbed"),
                Err(e) => prop_assert!(false, "finite observation rejected: {e:?}"),
            }
        }
        prop_assert_eq!(lists.len(), t.len());
        for tr in t.iter() {
            let l = &lists[&tr.id().0];
            prop_assert_eq!(l.len() as u32, tr.hits());
            let n: f64 = l.iter().map(|p| p.2).sum();
            prop_assert!((tr.evidence() as f64 - n).abs() < 1e-3 * n.max(1.0));
            let mx = l.iter().map(|p| p.0 * p.2).sum::<f64>() / n;
            let my = l.iter().map(|p| p.1 * p.2).sum::<f64>() / n;
            let p = tr.position();
            prop_assert!((p.x as f64 - mx).abs() < 1e-4 && (p.y as f64 - my).abs() < 1e-4,
                "trunk {} at ({}, {}) but the mean of its {} observations is ({mx}, {my})", tr.id(), p.x, p.y, l.len());
        }
    }

    #[test]
    fn depth_never_panics_on_any_image_pixel_or_mask(
        w in 1u32..12, h in 1u32..12,
        vals in prop::collection::vec(any::<f32>(), 144),
        raw in prop::collection::vec(any::<u16>(), 144),
        mask in prop::collection::vec(any::<u8>(), 144),
        x in any::<u32>(), y in any::<u32>(),
        roi in (any::<u32>(), any::<u32>(), any::<u32>(), any::<u32>()),
        scale in any::<f32>(),
        n_pixels in any::<u32>(), max_half in any::<u32>(), support in any::<u32>(),
        range in (any::<f32>(), any::<f32>()),
        paper in any::<bool>(),
    ) {
        let n = (w * h) as usize;
        let base = cfg(paper).depth;
        let dc = DepthConfig { n_pixels, max_half_window_px: max_half, min_support_px: support.min(200),
            range: DepthRange { min_m: range.0, max_m: range.1 }, ..base };
        let m = Mask::new(&mask[..n], w, h).unwrap();
        let r = PixelRect { x0: roi.0, y0: roi.1, x1: roi.2, y1: roi.3 };
        let metres = DepthImage::metres(&vals[..n], w, h).unwrap();
        let _ = reliable_depth(&metres, x % (w + 2), y % (h + 2), Some((&m, r)), &dc);
        let _ = reliable_depth(&metres, x, y, None, &dc);
        if let Ok(img) = DepthImage::raw(&raw[..n], w, h, scale) {
            let _ = reliable_depth(&img, x % (w + 2), y % (h + 2), Some((&m, r)), &dc);
        }
        // Wrong lengths are errors, not panics.
        prop_assert!(DepthImage::metres(&vals[..n], w + 1, h).is_err());
    }

    #[test]
    fn row_and_waypoints_never_panic_and_goals_are_finite(
        paper in any::<bool>(),
        pts in prop::collection::vec((coord(), coord()), 0..40),
        robot in (coord(), coord(), coord()),
    ) {
        let c = cfg(paper);
        let mut t = TrunkTable::<64>::new(c.cluster);
        for (i, (x, y)) in pts.iter().enumerate() {
            for k in 0..3u64 {
                let _ = t.observe(&Observation::new(*x, *y, Instant::from_millis(i as u64 * 3 + k), 1.0));
            }
        }
        let pose = Pose2::new(robot.0, robot.1, robot.2);
        if let Ok(est) = row::estimate(&t, pose, &c.row) {
            prop_assert!(est.primary.yaw().is_finite());
            let _ = row::refine(&est, &t, pose, &c.row);
            if let Some(id) = waypoint::next_target(&t, &est, pose, &c) {
                let g = waypoint::goal_for(&t, id, &est, &c).unwrap();
                prop_assert!(g.pose.is_finite());
                let q = g.orientation;
                let norm = q.iter().map(|v| v * v).sum::<f32>();
                prop_assert!((norm - 1.0).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn methods_are_selectable_per_stage() {
    let mut c = Config::robust();
    c.cluster.method = Method::Paper;
    assert_eq!(c.validate(), Ok(()));
    assert_eq!(c.depth.method, Method::Robust);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn instance_extraction_never_panics_and_labels_stay_in_range(
        w in 1u32..40, h in 1u32..40,
        mask in prop::collection::vec(prop_oneof![Just(0u8), Just(255u8), any::<u8>()], 1600),
        threshold in any::<u8>(), min_area in 0u32..20,
    ) {
        let n = (w * h) as usize;
        let (mut s, mut l) = (vec![0u16; n], vec![0u8; n]);
        match vinepilot_core::instance::extract(&mask[..n], w, h, threshold, min_area, &mut s, &mut l) {
            Ok(inst) => {
                let k = inst.items.len() as u8;
                prop_assert!(l.iter().all(|&v| v <= k));
                for i in &inst.items {
                    let (u, v) = i.reference;
                    prop_assert!(u >= i.bbox.x0 && u <= i.bbox.x1 && v >= i.bbox.y0 && v <= i.bbox.y1);
                    prop_assert_eq!(l.iter().filter(|&&v| v == i.label).count() as u32, i.area_px);
                }
            }
            Err(e) => prop_assert_eq!(e, vinepilot_core::instance::InstanceError::TooFragmented),
        }
    }
}
