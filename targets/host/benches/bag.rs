//! `vinepilot bag` on a 60 s recording at 15 fps, 640×480, on one thread: the whole run (the
//! index pass, then every frame read, decoded, through the shipped trunk model at its 192 px
//! working resolution, into the navigator). The recording is made once, in
//! `target/bench-bag/`, as the RealSense ROS 2 wrapper records by default: raw `rgb8` colour,
//! raw `16UC1` aligned depth, camera info with every frame, odometry at 30 Hz, the static
//! mount; zstd chunks as rosbag2 writes them. Its frames cycle through 30 rendered field
//! scenes seen by a D435-like camera. Recorded in `docs/performance.md`: frames per second = 900 / the median.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::{Path, PathBuf};
use vinepilot_core::Pose2;
use vinepilot_rosbag::msgs::{Image, Time};
use vinepilot_rosbag::read::{PoseInput, Topics};
use vinepilot_rosbag::replay::{Arrival, Options, run};
use vinepilot_rosbag::topics;
use vinepilot_rosbag::write::{BagWriter, camera_info, header, mount_message, odometry_message};
use vinepilot_sim::scenes::{SceneOptions, scene};

const SECONDS: u64 = 60;
const FPS: u64 = 15;

/// The 60 s recording, made on first use.
fn recording() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-bag");
    let path = dir.join(format!("{SECONDS}s-{FPS}fps-640x480.mcap"));
    if path.exists() {
        return path;
    }
    std::fs::create_dir_all(&dir).unwrap();
    let opt = SceneOptions {
        width_px: 640,
        ..SceneOptions::default()
    };
    // The D435's 4:3 scenes (the others are the ZED's 16:9).
    let scenes: Vec<_> = (0..)
        .map(|i| scene(77, i, &opt))
        .filter(|s| s.height == 480)
        .take(30)
        .collect();
    let tmp = dir.join("partial.mcap");
    let mut w = BagWriter::create(&tmp).unwrap();
    let t0 = 1_767_225_600_000_000_000u64;
    let mount = vinepilot_core::geometry::Transform::camera_mount([0.28, 0.0, 0.35], 0.15).unwrap();
    let tf = mount_message(t0, &mount);
    w.write(topics::TF_STATIC, "tf2_msgs/msg/TFMessage", t0, &tf)
        .unwrap();
    let cam = vinepilot_core::camera::Intrinsics::realsense_d435_640x480();
    for k in 0..SECONDS * 30 {
        let ns = t0 + k * 1_000_000_000 / 30;
        let odom = odometry_message(
            ns,
            Pose2::new(0.4 * k as f32 / 30.0, 0.0, 0.0),
            [0.4, 0.0, 0.0],
        );
        w.write(topics::ODOM, "nav_msgs/msg/Odometry", ns, &odom)
            .unwrap();
        if k % 2 == 0 {
            let s = &scenes[(k / 2) as usize % scenes.len()];
            let colour = Image {
                header: header(ns, topics::CAMERA_FRAME),
                height: s.height,
                width: s.width,
                encoding: "rgb8".into(),
                step: s.width * 3,
                data: s.rgb.clone(),
                ..Image::default()
            };
            w.write(topics::COLOUR, "sensor_msgs/msg/Image", ns, &colour)
                .unwrap();
            let depth = Image {
                header: header(ns, topics::CAMERA_FRAME),
                height: s.height,
                width: s.width,
                encoding: "16UC1".into(),
                step: s.width * 2,
                data: s
                    .depth
                    .iter()
                    .flat_map(|d| ((d * 1000.0).round().clamp(0.0, 65535.0) as u16).to_le_bytes())
                    .collect(),
                ..Image::default()
            };
            w.write(topics::DEPTH, "sensor_msgs/msg/Image", ns, &depth)
                .unwrap();
            let info = camera_info(Time::from_nanos(ns), topics::CAMERA_FRAME, &cam);
            w.write(topics::CAMERA_INFO, "sensor_msgs/msg/CameraInfo", ns, &info)
                .unwrap();
        }
    }
    w.finish().unwrap();
    std::fs::rename(&tmp, &path).unwrap();
    path
}

fn bag(c: &mut Criterion) {
    let path = recording();
    let o = Options {
        topics: Topics {
            colour: topics::COLOUR.into(),
            depth: topics::DEPTH.into(),
            info: topics::CAMERA_INFO.into(),
            pose: PoseInput::Odom(topics::ODOM.into()),
            tf_static: topics::TF_STATIC.into(),
            base_frame: topics::BASE_FRAME.into(),
            operator: topics::OPERATOR.into(),
        },
        pair_tolerance_ns: 20_000_000,
        task_s: 2.0,
        arrival: Arrival::Pass,
        reach_m: 1.0,
        trunk_range_m: 4.5,
        config: vinepilot_core::Config::robust(),
    };
    let mut detector = vinepilot::bag::shipped().unwrap();
    let mut g = c.benchmark_group("bag");
    g.sample_size(10);
    g.bench_function("60 s at 15 fps, 640x480 rgb8 + 16UC1 (900 frames)", |b| {
        b.iter(|| {
            let r = run(&path, &o, &mut detector, None, None, &mut |_, _| {}).unwrap();
            assert_eq!(r.frames.processed, SECONDS * FPS);
            r
        })
    });
    g.finish();
}

criterion_group!(benches, bag);
criterion_main!(benches);
