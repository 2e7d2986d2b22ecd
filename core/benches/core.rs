//! Criterion benchmarks of the core's hot paths (issue 2): one observation into a table of 64
//! trunks, Algorithm 2 on a 640x480 depth image with a 30 % hole, row estimation over 64
//! trunks, and (issue 3) one mission step with a frame of 8 observations. Results are recorded
//! in `docs/performance.md`.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vinepilot_core::cluster::TrunkTable;
use vinepilot_core::config::Config;
use vinepilot_core::depth::{DepthImage, Mask, PixelRect, mask_median, window_mean};
use vinepilot_core::mission::{Event, StateId};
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

/// One `Navigator::step` with a frame of 8 observations, mid-row while approaching a trunk:
/// 8 associations into a table of 32 confirmed trunks, the local row refit, the machine's
/// retarget check and the failsafe arbiter.
fn mission(c: &mut Criterion) {
    let mut nav = Navigator::new(Config::robust()).unwrap();
    let start = Instant::from_secs(1);
    nav.step(start, &Event::Pose(Pose2::new(-0.6, 0.1, 0.0)));
    nav.step(start, &Event::Start);
    // The search looks for `search_dwell` before it decides; the deciding frame comes after.
    let t = start + Config::robust().mission.search_dwell;
    let row: Vec<Observation> = (0..3)
        .flat_map(|_| {
            (0..32).map(|i| Observation::new(0.8 * i as f32, 1.0, Instant::from_secs(1), 0.9))
        })
        .collect();
    nav.step(
        t,
        &Event::Observations {
            batch: &row,
            depth_ok: true,
        },
    );
    assert_eq!(nav.state(), StateId::Approaching);
    let batch: Vec<Observation> = (0..8)
        .map(|i| Observation::new(0.8 * i as f32 + 0.01, 1.01, t, 0.9))
        .collect();
    c.bench_function("navigator_step_batch_of_8", |b| {
        // The clock stands still: millions of 33 ms frames would be hours of mission and fire
        // the goal timeout; the step's cost does not depend on the time value.
        let frame = Event::Observations {
            batch: &batch,
            depth_ok: true,
        };
        b.iter(|| black_box(nav.step(t, black_box(&frame)).len()))
    });
    assert_eq!(nav.state(), StateId::Approaching);
}

criterion_group!(benches, observation, depth, rows, mission);
criterion_main!(benches);
