//! The fault injectors on scripted sources: their generator, the planned rates of each fault,
//! replay from the seed, the delay line's capacity, and faulty poses.
use super::*;
use crate::Error;
use crate::fake::Scripted;
use vinepilot_core::Pose2;

/// A pose source that returns `pose` stamped with the query time, or fails with `fail`.
#[derive(Clone, Copy)]
struct SetPose {
    pose: Pose2,
    fail: Option<ErrorKind>,
}

impl PoseSource for SetPose {
    type Error = ErrorKind;
    fn pose_at(&mut self, t: Instant) -> Result<StampedPose, ErrorKind> {
        match self.fail {
            Some(k) => Err(k),
            None => Ok(StampedPose {
                pose: self.pose,
                stamp: t,
            }),
        }
    }
}

fn script(n: u64) -> Scripted<1024> {
    let mut s = Scripted::new();
    for i in 0..n {
        s.push(Observation::new(
            i as f32,
            1.0,
            Instant::from_millis(i),
            1.0,
        ))
        .unwrap();
    }
    s
}

fn drain<S: ObservationSource>(s: &mut S, until: Instant) -> heapless::Vec<Observation, 1024> {
    let mut out = heapless::Vec::new();
    while let Ok(Some(o)) = s.poll(until) {
        out.push(o).unwrap();
    }
    out
}

#[test]
fn generator_is_reproducible_and_roughly_uniform() {
    let (mut a, mut b) = (SplitMix64::new(42), SplitMix64::new(42));
    for _ in 0..100 {
        assert_eq!(a.next_u64(), b.next_u64());
    }
    let mut r = SplitMix64::new(7);
    let hits = (0..10_000).filter(|_| r.chance(0.3)).count();
    assert!((2_800..3_200).contains(&hits), "{hits}");
    assert!(!r.chance(f32::NAN) && !r.chance(-1.0) && r.chance(2.0));
}

#[test]
fn no_faults_passes_everything_through() {
    let mut f = FaultyObservations::new(script(100), FaultPlan::default(), 1);
    let out = drain(&mut f, Instant::from_secs(1));
    assert_eq!(out.len(), 100);
    assert_eq!(f.counts().passed, 100);
}

#[test]
fn drops_and_nans_come_at_the_planned_rates_and_replay_with_the_seed() {
    let plan = FaultPlan {
        drop: 0.2,
        nan: 0.1,
        ..FaultPlan::default()
    };
    let mut f = FaultyObservations::new(script(1000), plan, 9);
    let out = drain(&mut f, Instant::from_secs(10));
    let c = *f.counts();
    assert_eq!(out.len() as u32 + c.dropped, 1000);
    assert!((150..250).contains(&c.dropped), "{c:?}");
    assert_eq!(
        out.iter().filter(|o| o.position.x.is_nan()).count() as u32,
        c.nan
    );
    assert!((50..130).contains(&c.nan), "{c:?}");
    let mut g = FaultyObservations::new(script(1000), plan, 9);
    let again = drain(&mut g, Instant::from_secs(10));
    assert_eq!(out.len(), again.len());
    assert_eq!(*g.counts(), c);
}

#[test]
fn delayed_observations_arrive_later_and_stale_ones_are_back_dated() {
    let plan = FaultPlan {
        delay: 1.0,
        delay_by: Duration::from_millis(100),
        ..FaultPlan::default()
    };
    let mut f = FaultyObservations::new(script(3), plan, 3);
    assert_eq!(drain(&mut f, Instant::from_millis(50)).len(), 0);
    assert_eq!(f.counts().delayed, 3);
    assert_eq!(drain(&mut f, Instant::from_millis(150)).len(), 3);

    let plan = FaultPlan {
        stale: 1.0,
        stale_by: Duration::from_millis(5),
        ..FaultPlan::default()
    };
    let mut s = Scripted::<1>::new();
    s.push(Observation::new(0.0, 0.0, Instant::from_millis(20), 1.0))
        .unwrap();
    let mut f = FaultyObservations::new(s, plan, 3);
    assert_eq!(
        f.poll(Instant::from_millis(30)).unwrap().unwrap().time,
        Instant::from_millis(15)
    );
}

#[test]
fn a_full_delay_line_drops_instead_of_growing() {
    let plan = FaultPlan {
        delay: 1.0,
        delay_by: Duration::from_secs(100),
        ..FaultPlan::default()
    };
    let mut f = FaultyObservations::new(script(40), plan, 3);
    assert_eq!(drain(&mut f, Instant::from_secs(1)).len(), 0);
    assert_eq!(f.counts().delayed as usize, DELAY_CAPACITY);
    assert_eq!(f.counts().dropped as usize, 40 - DELAY_CAPACITY);
}

#[test]
fn faulty_poses_time_out_repeat_and_go_nan() {
    let inner = SetPose {
        pose: Pose2::new(1.0, 2.0, 0.0),
        fail: None,
    };
    let mut p = FaultyPoses::new(
        inner,
        FaultPlan {
            drop: 1.0,
            ..FaultPlan::default()
        },
        5,
    );
    assert_eq!(
        p.pose_at(Instant::ZERO).unwrap_err().kind(),
        ErrorKind::Timeout
    );
    let mut p = FaultyPoses::new(
        inner,
        FaultPlan {
            stale: 1.0,
            ..FaultPlan::default()
        },
        5,
    );
    let first = p.pose_at(Instant::from_millis(1)).unwrap();
    assert_eq!(
        p.pose_at(Instant::from_millis(2)).unwrap(),
        first,
        "stale repeats the last pose"
    );
    let mut p = FaultyPoses::new(
        inner,
        FaultPlan {
            nan: 1.0,
            ..FaultPlan::default()
        },
        5,
    );
    assert!(p.pose_at(Instant::ZERO).unwrap().pose.x.is_nan());
    let failing = SetPose {
        pose: Pose2::default(),
        fail: Some(ErrorKind::Disconnected),
    };
    let mut p = FaultyPoses::new(failing, FaultPlan::default(), 5);
    assert_eq!(
        p.pose_at(Instant::ZERO).unwrap_err().kind(),
        ErrorKind::Disconnected
    );
}
