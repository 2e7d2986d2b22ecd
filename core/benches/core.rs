//! Criterion benchmarks of the core's hot paths (issue 2): one observation into a table of 64
//! trunks, Algorithm 2 on a 640x480 depth image with a 30 % hole, row estimation over 64
//! trunks, and (issue 3, with issue 12's retirement and landmark correction) one mission step
//! with a frame of 8 observations mid-row, and the landmark correction's offset search after a
//! slip. Results are recorded in `docs/performance.md`.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vinepilot_core::cluster::TrunkTable;
use vinepilot_core::config::Config;
use vinepilot_core::correction::Outcome;
use vinepilot_core::depth::{DepthImage, Mask, PixelRect, mask_median, window_mean};
use vinepilot_core::mission::{Command, Event, StateId};
use vinepilot_core::{Instant, Navigator, Observation, Pose2, TRUNK_CAPACITY, row};

/// Two sides of a row (y = +1.0 and y = -1.5), 32 vines each, 0.8 m apart: 64 trunks.
fn full_table(cfg: &Config) -> TrunkTable<TRUNK_CAPACITY> {
    let mut t = TrunkTable::new(cfg.cluster);
    let mut ms = 0;
    for side in [1.0f32, -1.5] {
        for i in 0..32 {
            for _ in 0..3 {
                t.observe(&Observation::new(
                    0.8 * i as f32,
                    side,
                    Instant::from_millis(ms),
                    1.0,
                ))
                .unwrap();
                ms += 1;
            }
        }
    }
    assert_eq!(t.len(), 64);
    t
}

fn observation(c: &mut Criterion) {
    let mut g = c.benchmark_group("observe_into_64_trunks");
    for (name, cfg) in [("paper", Config::paper()), ("robust", Config::robust())] {
        let mut t = full_table(&cfg);
        let obs = Observation::new(12.01, 1.02, Instant::from_secs(100), 0.9);
        g.bench_function(name, |b| b.iter(|| black_box(t.observe(black_box(&obs)))));
    }
    g.finish();
}

fn depth(c: &mut Criterion) {
    // 640x480 at 4 m with a central NaN hole of 350x263 px (30.0 % of the image).
    let (w, h) = (640usize, 480usize);
    let (hw, hh) = (350usize, 263usize);
    let (x0, y0) = ((w - hw) / 2, (h - hh) / 2);
    let mut d = vec![4.0f32; w * h];
    for y in y0..y0 + hh {
        for x in x0..x0 + hw {
            d[y * w + x] = f32::NAN;
        }
    }
    let hole = (hw * hh) as f64 / (w * h) as f64;
    assert!((hole - 0.30).abs() < 0.005, "{hole}");
    let img = DepthImage::metres(&d, w as u32, h as u32).unwrap();
    let paper = Config::paper().depth;
    let mut g = c.benchmark_group("depth_640x480_30pct_hole");
    g.bench_function("algorithm2_centre_of_hole", |b| {
        b.iter(|| black_box(window_mean(&img, black_box(320), black_box(240), &paper)))
    });
    g.bench_function("algorithm2_valid_pixel", |b| {
        b.iter(|| black_box(window_mean(&img, black_box(40), black_box(40), &paper)))
    });
    // Robust: median inside a 24x200 px trunk mask at the hole's edge.
    let mut m = vec![0u8; w * h];
    let (mx0, my0) = (x0 - 12, 140usize);
    for y in my0..my0 + 200 {
        for x in mx0..mx0 + 24 {
            m[y * w + x] = 255;
        }
    }
    let mask = Mask::new(&m, w as u32, h as u32).unwrap();
    let roi = PixelRect {
        x0: mx0 as u32,
        y0: my0 as u32,
        x1: (mx0 + 23) as u32,
        y1: (my0 + 199) as u32,
    };
    let robust = Config::robust().depth;
    g.bench_function("robust_mask_median_24x200", |b| {
        b.iter(|| black_box(mask_median(&img, &mask, black_box(roi), &robust)))
    });
    g.finish();
}

fn rows(c: &mut Criterion) {
    let mut g = c.benchmark_group("row_over_64_trunks");
    let robot = Pose2::new(-0.5, 0.0, 0.0);
    for (name, cfg) in [("paper", Config::paper()), ("robust", Config::robust())] {
        let t = full_table(&cfg);
        g.bench_function(format!("estimate_{name}"), |b| {
            b.iter(|| black_box(row::estimate(&t, black_box(robot), &cfg.row)))
        });
    }
    let cfg = Config::robust();
    let t = full_table(&cfg);
    let est = row::estimate(&t, robot, &cfg.row).unwrap();
    g.bench_function("refine_robust", |b| {
        b.iter(|| {
            black_box(row::refine(
                &est,
                &t,
                black_box(Pose2::new(10.0, 0.0, 0.0)),
                &cfg.row,
            ))
        })
    });
    g.finish();
}

/// What a camera sees from `x` along a two-sided row (y = +1.25 m and −1.25 m, 0.8 m apart):
/// the trunks 1.0–4.2 m ahead, four a side, with a millimetre of alternating noise.
fn frame_at(x: f32, t: Instant) -> Vec<Observation> {
    let mut v = Vec::new();
    for side in [1.25f32, -1.25] {
        for i in 0..200 {
            let tx = 0.8 * i as f32;
            if (1.0..4.2).contains(&(tx - x)) {
                let e = if i % 2 == 0 { 0.001 } else { -0.001 };
                v.push(Observation::new(tx + e, side - e, t, 0.9));
            }
        }
    }
    v
}

/// A navigator walked 40 m down a long two-sided row at 0.5 m/s with a 5 Hz camera: it
/// visits each vine (goal reached and task done as the robot passes it), the trunks behind
/// it retire, and the landmark correction tracks every frame. Returns it mid-row, approaching,
/// with the robot's `x` and the time.
fn walked_navigator() -> (Navigator, f32, Instant) {
    let mut nav = Navigator::new(Config::robust()).unwrap();
    let mut t = Instant::from_secs(1);
    let mut x = -1.0f32;
    nav.step(t, &Event::Pose(Pose2::new(x, 0.35, 0.0)));
    nav.step(t, &Event::Start);
    let mut goal_x: Option<f32> = None;
    let mut working = false;
    for _ in 0..400 {
        t = t + vinepilot_core::Duration::from_millis(200);
        if !working {
            x += 0.1;
        }
        let mut cmds: Vec<Command> = nav.step(t, &Event::Pose(Pose2::new(x, 0.35, 0.0))).to_vec();
        let batch = frame_at(x, t);
        cmds.extend_from_slice(nav.step(
            t,
            &Event::Observations {
                batch: &batch,
                depth_ok: true,
            },
        ));
        if working {
            working = false;
            cmds.extend_from_slice(nav.step(t, &Event::TaskDone));
        } else if goal_x.is_some_and(|g| x >= g) {
            goal_x = None;
            working = true;
            cmds.extend_from_slice(nav.step(t, &Event::GoalReached));
        }
        for c in cmds {
            if let Command::GoTo(g) = c {
                goal_x = Some(g.pose.x);
            }
        }
        if x > 40.0 && nav.state() == StateId::Approaching {
            break;
        }
    }
    assert_eq!(nav.state(), StateId::Approaching);
    assert!(nav.table().retired().stats().retired > 40, "trunks retired");
    assert!(
        nav.correction().stats().tracked > 100,
        "the correction tracked"
    );
    (nav, x, t)
}

/// One `Navigator::step` with a frame of 8 observations, mid-row in a long row while
/// approaching a trunk: the landmark correction (8 associations, the trimmed fit), the settling
/// and retirement pass over the table (about 30 trunks: 6 m behind the robot to the camera's
/// range ahead, both sides), 8 associations into the table, the local row refit, the machine's
/// retarget check and the failsafe arbiter.
fn mission(c: &mut Criterion) {
    let (mut nav, x, t) = walked_navigator();
    let batch = frame_at(x, t);
    assert_eq!(batch.len(), 8);
    let frame = Event::Observations {
        batch: &batch,
        depth_ok: true,
    };
    nav.step(t, &frame);
    assert!(
        matches!(nav.last_correction(), Outcome::Tracked { .. }),
        "{:?}",
        nav.last_correction()
    );
    c.bench_function("navigator_step_batch_of_8", |b| {
        // The clock stands still: millions of 33 ms frames would be hours of mission and fire
        // the goal timeout; the step's cost does not depend on the time value.
        b.iter(|| black_box(nav.step(t, black_box(&frame)).len()))
    });
    assert_eq!(nav.state(), StateId::Approaching);
    assert!(matches!(nav.last_correction(), Outcome::Tracked { .. }));

    // The frame after an unseen slip of 0.4 m sideways: the offset search (the rare path).
    let slipped: Vec<Observation> = batch
        .iter()
        .map(|o| Observation::new(o.position.x, o.position.y - 0.4, t, 0.9))
        .collect();
    let cfg = Config::robust();
    let robot = Pose2::new(x, 0.35 - 0.4, 0.0);
    let start = *nav.correction();
    let mut probe = start;
    let out = probe.update(&slipped, nav.table(), robot, &cfg.cluster, &cfg.correction);
    assert!(matches!(out, Outcome::Recovered { .. }), "{out:?}");
    c.bench_function("correction_recovers_a_0_4_m_slip", |b| {
        b.iter(|| {
            let mut c = start;
            black_box(c.update(
                black_box(&slipped),
                nav.table(),
                robot,
                &cfg.cluster,
                &cfg.correction,
            ))
        })
    });
}

/// Instances of a 640x480 score map as the perception path gives it: four upright trunks
/// 24 px wide over the lower two thirds, background elsewhere.
fn instances(c: &mut Criterion) {
    let (w, h) = (640u32, 480u32);
    let n = (w * h) as usize;
    let mask: Vec<u8> = (0..n)
        .map(|i| {
            let (x, y) = (i as u32 % w, i as u32 / w);
            let trunk = [100u32, 250, 400, 550].iter().any(|c| x.abs_diff(*c) < 12) && y > 150;
            if trunk { 230 } else { 10 }
        })
        .collect();
    let (mut scratch, mut labels) = (vec![0u16; n], vec![0u8; n]);
    c.bench_function("instances_640x480_four_trunks", |b| {
        b.iter(|| {
            let i = vinepilot_core::instance::extract(
                black_box(&mask),
                w,
                h,
                128,
                20,
                &mut scratch,
                &mut labels,
            )
            .unwrap();
            black_box(i.items.len())
        })
    });
}

criterion_group!(benches, observation, depth, rows, mission, instances);
criterion_main!(benches);
