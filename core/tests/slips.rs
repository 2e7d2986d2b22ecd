//! Property test of the landmark correction through the whole navigator: a robot walks a
//! two-sided row of 30 vines while its odometry slips, one to three times, by up to 0.6 m
//! sideways (with up to 0.25 m along the row and 0.03 rad of heading), each slip spread over
//! five control steps so that the jump detector does not see it, and each while at least 6 m of
//! row lie ahead. Once the correction has settled, no goal is more than 5 cm from the ideal goal
//! of a true vine, and every vine of the visited side is visited.
//!
//! "Settled": two frames fitted since the slip ended, and `settle_frames` frames of time. A
//! slip, or the part of one that a frame sees, that moves the trunks by `track_min_m` or more
//! is corrected at once; a smaller one (a slip of a few centimetres, or a heading slip whose
//! turn moves no trunk by `track_min_m`) is within the correction's noise gate and is taken up
//! by the share `gain` per frame: the correction's time constant is `1 / gain` frames (4 s at
//! 5 Hz). Goals made within it can be up to about `track_min_m` off.
//!
//! `SLIP_CASES=N` runs N random cases instead of 48 (a session ran 6,000 and 3,000).
//!
//! The world is exact but for a deterministic ±5 mm of noise on each observation: the bound is
//! on the correction, not on the camera.
use proptest::prelude::*;
use vinepilot_core::correction::{Outcome, Rigid2};
use vinepilot_core::mission::{Command, Event, StateId};
use vinepilot_core::{Config, Duration, Instant, Navigator, Observation, Point2, Pose2};

const SPACING: f32 = 0.8;
const VINES: usize = 30;
/// The visited row (robot's left) and the far side of the aisle, world y, metres.
const ROW_Y: f32 = 1.25;
const FAR_Y: f32 = -1.25;
const STEP_MS: u64 = 100;

#[derive(Clone, Copy, Debug)]
struct Slip {
    at_step: u64,
    dx: f32,
    dy: f32,
    dyaw: f32,
}

fn slip() -> impl Strategy<Value = Slip> {
    // Slips while at least 6 m of row lie ahead (the robot reaches x = 17 m at about step 550):
    // at the row's end, too few trunks are in view to correct anything (`Outcome::TooFew`).
    (60u64..500, -0.25f32..0.25, -0.6f32..0.6, -0.03f32..0.03).prop_map(
        |(at_step, dx, dy, dyaw)| Slip {
            at_step,
            dx,
            dy,
            dyaw,
        },
    )
}

/// A small deterministic noise source (xorshift), ±`amp` metres.
struct Noise(u64);

impl Noise {
    fn next(&mut self, amp: f32) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * amp
    }
}

/// The vines of both sides, world frame.
fn vines() -> Vec<Point2> {
    (0..VINES)
        .flat_map(|i| {
            let x = SPACING * i as f32;
            [Point2::new(x, ROW_Y), Point2::new(x, FAR_Y)]
        })
        .collect()
}

struct Run {
    /// Goals issued after the correction settled: each one's error to the nearest ideal goal,
    /// metres.
    errors: Vec<f32>,
    visited: usize,
    end: StateId,
}

impl Run {
    /// The largest settled goal error, metres (0 with none).
    fn worst_m(&self) -> f32 {
        self.errors.iter().copied().fold(0.0, f32::max)
    }
}

/// The correction's time constant in frames, `1 / gain` (the frames come every second control
/// step).
fn settle_frames(cfg: &Config) -> u64 {
    (1.0 / cfg.correction.gain) as u64
}

fn run(slips: &[Slip], seed: u64) -> Run {
    let cfg = Config::robust();
    let d = cfg.waypoint.offset_d_m;
    let mut nav = Navigator::new(cfg).unwrap();
    let world = vines();
    let mut noise = Noise(seed | 1);
    // odom = error · world; the robot's true pose, world frame.
    let mut error = Rigid2::IDENTITY;
    let mut truth = Pose2::new(-1.5, 0.4, 0.0);
    let mut goal: Option<Pose2> = None;
    let mut task_until: Option<Instant> = None;
    let mut settled_from = 0u64;
    let mut fits_since_slip = 2u32;
    let mut slipping: Option<(u32, Rigid2)> = None;
    let mut out = Run {
        errors: Vec::new(),
        visited: 0,
        end: StateId::Idle,
    };
    let mut t = Instant::ZERO;
    nav.step(t, &Event::Pose(error.apply_pose(truth)));
    nav.step(t, &Event::Start);
    for k in 0..6_000u64 {
        t = t + Duration::from_millis(STEP_MS);
        // A slip: five steps of a fifth each, the odometry frame moving under the robot.
        if let Some(s) = slips.iter().find(|s| s.at_step == k) {
            slipping = Some((5, Rigid2::new(s.dx / 5.0, s.dy / 5.0, s.dyaw / 5.0)));
        }
        if let Some((left, step)) = slipping {
            // The odometry pose jumps by `step` (in odom axes) with the robot standing still:
            // odom' = (pose + step) = shift_about_pose · odom.
            let odom = error.apply_pose(truth);
            let moved = Pose2::new(
                odom.x + step.translation().0,
                odom.y + step.translation().1,
                odom.yaw + step.yaw(),
            );
            let delta = Rigid2::of_pose(odom)
                .inverse()
                .then(&Rigid2::of_pose(moved));
            error = error.then(&delta);
            slipping = (left > 1).then_some((left - 1, step));
            settled_from = k + 2 * settle_frames(&cfg);
            fits_since_slip = 0;
        }
        // Walk toward the goal at 0.5 m/s in odom; the true robot follows through the error.
        let mut events: Vec<Event<'static>> = Vec::new();
        if let Some(g) = goal {
            let odom = error.apply_pose(truth);
            let (dx, dy) = (g.x - odom.x, g.y - odom.y);
            let dist = libm::hypotf(dx, dy);
            let stepm = 0.05f32.min(dist);
            let next = if dist > 1e-6 {
                Pose2::new(
                    odom.x + dx / dist * stepm,
                    odom.y + dy / dist * stepm,
                    g.yaw,
                )
            } else {
                Pose2::new(g.x, g.y, g.yaw)
            };
            truth = error.apply_inverse_pose(next);
            if dist - stepm < 1e-4 {
                goal = None;
                events.push(Event::GoalReached);
            }
        }
        let mut cmds: Vec<Command> = nav.step(t, &Event::Pose(error.apply_pose(truth))).to_vec();
        if k % 2 == 0 {
            let batch: Vec<Observation> = world
                .iter()
                .filter(|p| {
                    let ahead = p.x - truth.x;
                    (1.0..=6.0).contains(&ahead) && (p.y - truth.y).abs() < 3.0
                })
                .map(|p| {
                    let q = error.apply(*p);
                    Observation::new(q.x + noise.next(0.005), q.y + noise.next(0.005), t, 0.9)
                })
                .collect();
            cmds.extend_from_slice(nav.step(
                t,
                &Event::Observations {
                    batch: &batch,
                    depth_ok: true,
                },
            ));
            if slipping.is_none()
                && matches!(
                    nav.last_correction(),
                    Outcome::Tracked { .. } | Outcome::Recovered { .. }
                )
            {
                fits_since_slip += 1;
            }
        }
        if task_until.is_some_and(|u| t >= u) {
            task_until = None;
            events.push(Event::TaskDone);
            out.visited += 1;
        }
        for e in events {
            cmds.extend_from_slice(nav.step(t, &e));
        }
        for c in cmds {
            match c {
                Command::GoTo(g) => {
                    goal = Some(g.pose);
                    let settled = k >= settled_from && slipping.is_none() && fits_since_slip >= 2;
                    if g.trunk.is_some() && settled {
                        let w = error.apply_inverse_pose(g.pose).position();
                        let e = world
                            .iter()
                            .filter(|v| v.y == ROW_Y)
                            .map(|v| Point2::new(v.x, v.y - d).distance(w))
                            .fold(f32::INFINITY, f32::min);
                        out.errors.push(e);
                    }
                }
                Command::Stop => goal = None,
                Command::StartTask(_) => task_until = Some(t + Duration::from_secs(1)),
                Command::AbortTask => task_until = None,
                _ => {}
            }
        }
        if nav.state() == StateId::RowComplete {
            break;
        }
    }
    out.end = nav.state();
    out
}

#[test]
fn without_slips_every_vine_is_visited_on_its_goal() {
    let r = run(&[], 7);
    assert_eq!(r.end, StateId::RowComplete);
    assert_eq!(r.visited, VINES);
    let worst = r.worst_m();
    assert!(worst < 0.02, "worst goal {worst} m");
}

/// proptest's counter-example, shrunk (`slips.proptest-regressions` keeps the seed of the case
/// it shrank from, which failed too): a 0.64 m slip whose second frame lands about `gate_m`
/// from the trunks, half of it inside the gate. Before the fix the track branch took that
/// frame, found too few anchor pairs to fit and gave up; the misses became a copy of the row
/// 0.35 m beside it, the correction locked onto the copy, and the row line fitted across both
/// skipped two vines as passed: `RowComplete` with 28 of 30.
#[test]
fn a_slip_that_ends_near_the_gate_is_recovered_not_copied() {
    let s = Slip {
        at_step: 393,
        dx: 0.235_170_45,
        dy: 0.594_584_05,
        dyaw: -0.006_540_805,
    };
    let r = run(&[s], 18_025_624_150_877_105_128);
    assert_eq!(r.end, StateId::RowComplete);
    assert_eq!(r.visited, VINES);
    let worst = r.worst_m();
    assert!(worst <= 0.05, "a settled goal {worst} m off its vine");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("SLIP_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48), ..ProptestConfig::default() })]

    #[test]
    fn slips_up_to_0_6_m_sideways_never_put_a_settled_goal_more_than_5_cm_off_its_vine(
        slips in prop::collection::vec(slip(), 1..=3),
        seed in any::<u64>(),
    ) {
        // Slips at least 5 s apart, so each settles before the next.
        let mut slips = slips;
        slips.sort_by_key(|s| s.at_step);
        slips.dedup_by(|b, a| b.at_step < a.at_step + 50);
        let r = run(&slips, seed);
        prop_assert_eq!(r.end, StateId::RowComplete, "{:?}", slips);
        prop_assert_eq!(r.visited, VINES, "{:?}", slips);
        for e in &r.errors {
            prop_assert!(*e <= 0.05, "a settled goal {} m off its vine: {:?}", e, slips);
        }
    }
}
