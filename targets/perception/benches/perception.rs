//! One 640x480 RGB + depth frame to trunk points on one thread: the shipped trunk model (tract,
//! working resolution 192x144), instances, per-instance robust depth, deprojection. Recorded in
//! `docs/performance.md`. Then the frame's parts outside the network, each alone: the resize to
//! the working resolution, the softmax of the network's scores, and the trunk scores scaled back
//! to the frame.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vinepilot_core::Config;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::depth::DepthImage;
use vinepilot_perception::{Rgb, find_trunks, onnx::OnnxSegmenter};

fn frame(c: &mut Criterion) {
    let (w, h) = (640u32, 480u32);
    // A brown-grey field with four dark vertical "trunks" and depth 2-4 m.
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    let mut depth = vec![4000u16; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let trunk = [100u32, 250, 400, 550].iter().any(|c| x.abs_diff(*c) < 12) && y > 150;
            let px = if trunk {
                [70u8, 50, 35]
            } else {
                [150, 160, 120]
            };
            rgb[i * 3..i * 3 + 3].copy_from_slice(&px);
            if trunk {
                depth[i] = 2000 + (x as u16);
            }
        }
    }
    let cam = Intrinsics::realsense_d435_640x480();
    let d = DepthImage::raw(&depth, w, h, 0.001).unwrap();
    // VINEPILOT_BENCH_MODEL=path benchmarks another trunk model (ONNX) instead of the shipped one.
    let mut m = match std::env::var_os("VINEPILOT_BENCH_MODEL") {
        Some(p) => OnnxSegmenter::from_path(std::path::Path::new(&p)).unwrap(),
        None => OnnxSegmenter::shipped().unwrap(),
    };
    // VINEPILOT_BENCH_SIDE=px sets the working resolution's long side instead of the default.
    if let Some(side) = std::env::var("VINEPILOT_BENCH_SIDE")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        m.max_side = side;
    }
    let cfg = Config::robust().depth;
    let img = Rgb {
        width: w,
        height: h,
        data: &rgb,
    };
    c.bench_function("frame_640x480_to_trunk_points", |b| {
        b.iter(|| {
            black_box(
                find_trunks(&mut m, &img, &d, &cam, &cfg)
                    .unwrap()
                    .trunks
                    .len(),
            )
        })
    });
    // The parts: the network alone at the working resolution, and the whole segmentation
    // (resize, network, scores back at 640x480).
    let (ww, wh) = m.working_size(w, h);
    let chw = vinepilot_perception::resample::to_chw(&img, ww, wh);
    c.bench_function(&format!("trunk_model_{ww}x{wh}"), |b| {
        b.iter(|| black_box(m.infer(&chw, ww, wh).unwrap().1))
    });
    let mut scores = vec![0u8; (w * h) as usize];
    c.bench_function("segment_640x480", |b| {
        b.iter(|| {
            vinepilot_perception::Segmenter::segment(&mut m, &img, &mut scores).unwrap();
            black_box(scores[0])
        })
    });
    // The glue around the network, on its own: the frame to CHW floats at the working
    // resolution, the softmax of a [3, wh, ww] output (scores spread as a trained model's:
    // -30..30), and one class's probabilities back to 640x480 scores.
    c.bench_function(&format!("resize_640x480_to_{ww}x{wh}"), |b| {
        b.iter(|| black_box(vinepilot_perception::resample::to_chw(&img, ww, wh)[0]))
    });
    let plane = (ww * wh) as usize;
    let logits: Vec<f32> = (0..3 * plane)
        .map(|i| ((i as u64).wrapping_mul(2_654_435_761) % 6001) as f32 / 100.0 - 30.0)
        .collect();
    // Each iteration copies the 0.33 MB of scores first (the softmax works in place), so the
    // figure includes that copy, tens of microseconds, before and after alike.
    c.bench_function(&format!("softmax_3x{ww}x{wh}"), |b| {
        b.iter(|| {
            let mut v = logits.clone();
            vinepilot_perception::onnx::softmax_planes(&mut v, 3);
            black_box(v[0])
        })
    });
    let prob: Vec<f32> = logits[..plane].iter().map(|x| 0.5 + x / 60.0).collect();
    c.bench_function(&format!("scores_{ww}x{wh}_to_640x480"), |b| {
        b.iter(|| {
            vinepilot_perception::resample::upsample_scores(
                &prob,
                ww as usize,
                wh as usize,
                w as usize,
                h as usize,
                &mut scores,
            );
            black_box(scores[0])
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = frame
}
criterion_main!(benches);
