//! The core never allocates: a counting global allocator watches this thread while thousands
//! of observations go through every stage of the core (depth, deprojection and transforms,
//! clustering with evictions and merges, row estimation and refinement, waypoints).
#![allow(unsafe_code)] // A GlobalAlloc impl is unsafe by definition; it only forwards to System.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::cluster::TrunkTable;
use vinepilot_core::config::Config;
use vinepilot_core::depth::{DepthImage, Mask, PixelRect};
use vinepilot_core::geometry::Transform;
use vinepilot_core::mission::{Command, Event, StateId};
use vinepilot_core::observation::{TrunkPixel, observe};
use vinepilot_core::{Instant, Navigator, Observation, Pose2, row, waypoint};

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: every call forwards unchanged to the system allocator; the thread-local counters use
// const initialisers, so touching them never allocates or recurses.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs `f` and returns how many allocations this thread made meanwhile.
fn allocations_in(f: impl FnOnce()) -> u64 {
    ALLOCATIONS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_counter_sees_allocations() {
    // The instrument works: a Vec allocates, and is counted.
    let n = allocations_in(|| {
        let v: Vec<u64> = (0..100).collect();
        std::hint::black_box(v);
    });
    assert!(n >= 1);
}

fn drive(cfg: &Config) -> (usize, u32) {
    // A 64x48 depth image: background at 6 m, a trunk at 2 m in columns 30..=33, a hole.
    let (w, h) = (64u32, 48u32);
    let mut depth = [6.0f32; 64 * 48];
    let mut mask = [0u8; 64 * 48];
    for y in 0..h as usize {
        for x in 30..=33 {
            depth[y * 64 + x] = 2.0;
            mask[y * 64 + x] = 255;
        }
        for x in 10..20 {
            depth[y * 64 + x] = f32::NAN;
        }
    }
    let camera = Intrinsics::new(60.0, 60.0, 32.0, 24.0, w, h).unwrap();
    let image = DepthImage::metres(&depth, w, h).unwrap();
    let m = Mask::new(&mask, w, h).unwrap();
    let mount = Transform::camera_mount([0.3, 0.0, 0.6], 0.1).unwrap();
    let roi = PixelRect {
        x0: 30,
        y0: 0,
        x1: 33,
        y1: 47,
    };
    let mut table = TrunkTable::<64>::new(cfg.cluster);
    let mut goals = 0usize;
    let mut row_est = None;
    let mut lcg = 12345u32;
    for i in 0..5_000u32 {
        let t = Instant::from_millis(i as u64 * 10);
        lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let jitter = (lcg >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
        // Walk along +x; two sides of the row at y = +1.0 and y = -1.4, vines 0.8 m apart, plus
        // a few stray detections (posts) that will be evicted.
        let robot = Pose2::new(i as f32 * 0.004, 0.0, 0.0);
        let k = (i % 40) as f32;
        let side = if i % 2 == 0 { 1.0 } else { -1.4 };
        let o = if i % 17 == 0 {
            Observation::new(robot.x + 3.0 * jitter + 1.0, 5.0 * jitter, t, 0.5)
        } else {
            Observation::new(0.8 * k + 0.02 * jitter, side + 0.02 * jitter, t, 0.9)
        };
        let _ = table.observe(&o);
        // The pixel path too: reliable depth, deprojection, transforms.
        let px = TrunkPixel {
            u: 30 + (i % 12),
            v: 24,
            score: 0.9,
            instance: Some((m, roi)),
        };
        let _ = observe(&image, &camera, &mount, robot, t, &px, &cfg.depth);
        let hole = TrunkPixel {
            u: 15,
            v: 24,
            score: 0.9,
            instance: None,
        };
        let _ = observe(&image, &camera, &mount, robot, t, &hole, &cfg.depth);
        if i % 25 == 0 {
            row_est = match row_est {
                None => row::estimate(&table, robot, &cfg.row).ok(),
                Some(prev) => row::refine(&prev, &table, robot, &cfg.row).ok(),
            };
            if let Some(r) = &row_est
                && let Some(id) = waypoint::next_target(&table, r, robot, cfg)
                && let Ok(g) = waypoint::goal_for(&table, id, r, cfg)
            {
                std::hint::black_box(g);
                goals += 1;
                if i % 100 == 0 {
                    let _ = table.mark_visited(id);
                }
            }
        }
    }
    (goals, table.stats().observations)
}

#[test]
fn thousands_of_observations_through_the_core_allocate_nothing() {
    for cfg in [Config::paper(), Config::robust()] {
        let mut result = (0, 0);
        let n = allocations_in(|| result = drive(&cfg));
        let (goals, observed) = result;
        assert_eq!(observed, 5_000);
        assert!(
            goals > 50,
            "the drive must exercise the waypoint path: {goals} goals"
        );
        assert_eq!(
            n, 0,
            "{:?} core made {n} heap allocations",
            cfg.cluster.method
        );
    }
}

/// A navigator walked down a 120-vine two-sided row: landmark correction every frame (with a
/// slip the jump detector does not see, which the offset search recovers), trunks retiring
/// behind the robot, vines visited. Frames live in a fixed array: the test itself allocates
/// nothing either.
fn walk_a_long_row(cfg: Config) -> Navigator {
    let mut nav = Navigator::new(cfg).expect("valid");
    let mut t = Instant::from_secs(1);
    let (mut x, mut odom_dy) = (-1.0f32, 0.0f32);
    nav.step(t, &Event::Pose(Pose2::new(x, 0.35, 0.0)));
    nav.step(t, &Event::Start);
    let (mut goal_x, mut working) = (None::<f32>, false);
    for k in 0..2_000u32 {
        t = t + vinepilot_core::Duration::from_millis(200);
        if !working {
            x += 0.1;
        }
        // At frame 300 the odometry slips 0.4 m sideways, under the jump detector's bound
        // (0.6 m in 200 ms) and beyond the correction's gate: the search recovers it.
        if k == 300 {
            odom_dy += 0.4;
        }
        let mut next_goal = None;
        let mut feed = |nav: &mut Navigator, e: &Event<'_>| {
            for c in nav.step(t, e) {
                if let Command::GoTo(g) = c {
                    next_goal = Some(g.pose.x);
                }
            }
        };
        feed(&mut nav, &Event::Pose(Pose2::new(x, 0.35 + odom_dy, 0.0)));
        let mut frame = [Observation::new(0.0, 0.0, t, 0.9); 16];
        let mut n = 0;
        for side in [1.25f32, -1.25] {
            for i in 0..120 {
                let tx = 0.8 * i as f32;
                if (1.0..4.2).contains(&(tx - x)) && n < frame.len() {
                    frame[n] = Observation::new(tx, side + odom_dy, t, 0.9);
                    n += 1;
                }
            }
        }
        feed(
            &mut nav,
            &Event::Observations {
                batch: &frame[..n],
                depth_ok: true,
            },
        );
        if working {
            working = false;
            feed(&mut nav, &Event::TaskDone);
        } else if goal_x.is_some_and(|g| x >= g) {
            goal_x = None;
            working = true;
            feed(&mut nav, &Event::GoalReached);
        }
        if next_goal.is_some() {
            goal_x = next_goal;
        }
        if nav.state() == StateId::RowComplete {
            break;
        }
    }
    nav
}

#[test]
fn a_navigator_walking_a_long_row_with_a_slip_allocates_nothing() {
    let mut nav = None;
    let n = allocations_in(|| nav = Some(walk_a_long_row(Config::robust())));
    let nav = nav.expect("ran");
    let c = nav.correction().stats();
    let r = nav.table().retired().stats();
    assert!(c.tracked > 100 && c.recovered >= 1, "{c:?}");
    assert!(r.retired > 100 && r.visited > 80, "{r:?}");
    assert_eq!(n, 0, "the navigator made {n} heap allocations");
}
