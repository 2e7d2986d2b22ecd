//! `vinepilot sim --bag` and `vinepilot bag`: a simulated trial recorded as a rosbag2 MCAP and
//! the navigator run on that recording give the trial's own command stream, byte for byte,
//! and reach every vine; and every bad recording is a one-line error with exit code 2.

mod common;
use common::{target_dir, vinepilot};

use std::path::Path;
use std::process::Output;
use vinepilot::vplog::{compare, replay};
use vinepilot_core::Pose2;
use vinepilot_rosbag::msgs::{CameraInfo, Image, Time};
use vinepilot_rosbag::topics;
use vinepilot_rosbag::write::{BagWriter, camera_info, header, mount_message, odometry_message};

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn a_trial_run_again_from_its_own_bag_gives_the_same_commands_and_visits_every_vine() {
    let d = target_dir("bag-round-trip");
    let s = |p: &str| d.join(p).to_str().unwrap().to_string();
    let sim = vinepilot(&[
        "sim",
        "--scenario",
        "field-row-rendered",
        "--no-timing",
        "--record",
        &s("sim.vplog"),
        "--bag",
        &s("run.mcap"),
        "--out",
        &s("sim"),
    ]);
    ok(&sim, "sim --bag");
    let bag = vinepilot(&[
        "bag",
        &s("run.mcap"),
        "--out",
        &s("bag"),
        "--arrival",
        "rest",
        "--robot",
        "hyqreal",
        "--task-s",
        "2",
    ]);
    ok(&bag, "bag");
    let (a, _) = replay(&std::fs::read(d.join("sim.vplog")).unwrap()).unwrap();
    let (b, summary) = replay(&std::fs::read(d.join("bag/events.vplog")).unwrap()).unwrap();
    assert_eq!(
        compare(&a, &b),
        None,
        "the bag's command stream departs from the simulator's"
    );
    assert!(summary.command_frames > 20, "{summary:?}");
    let sr = json(&d.join("sim/report.json"));
    let br = json(&d.join("bag/report.json"));
    let total = sr["vines_total"].as_u64().unwrap();
    assert!(total >= 20);
    assert_eq!(
        sr["vines_visited"].as_u64(),
        Some(total),
        "the simulator's run left vines"
    );
    // The same command stream is the same visits: every vine (and the tasks the navigator
    // also did on trunks it confirmed elsewhere, as in the simulator's run).
    assert!(
        br["tasks_done"].as_u64().unwrap() >= total,
        "{}",
        br["states"]
    );
    assert_eq!(br["frames"]["skipped"], serde_json::json!({}));
    assert_eq!(br["final_state"], "RowComplete");
    for f in ["bag/map.svg", "bag/vinepilot.mcap", "sim/vinepilot.mcap"] {
        assert!(std::fs::metadata(d.join(f)).unwrap().len() > 1000, "{f}");
    }
    // The same recording with the pose from TF and the default arrival (the robot passes the
    // goal): every frame is used, and the navigator works the row.
    let tf = vinepilot(&[
        "bag",
        &s("run.mcap"),
        "--out",
        &s("tf"),
        "--tf",
        "--robot",
        "hyqreal",
    ]);
    ok(&tf, "bag --tf");
    let tr = json(&d.join("tf/report.json"));
    assert_eq!(tr["frames"]["processed"], br["frames"]["processed"]);
    assert_eq!(tr["read"]["pose"], "/tf odom→base_link");
    assert!(tr["tasks_done"].as_u64().unwrap() >= 10, "{}", tr["states"]);
    let list = vinepilot(&["bag", &s("run.mcap"), "--list"]);
    ok(&list, "bag --list");
    let text = String::from_utf8_lossy(&list.stdout);
    for t in [
        topics::COLOUR,
        topics::DEPTH,
        topics::CAMERA_INFO,
        topics::ODOM,
        topics::TF_STATIC,
        topics::TRUTH_VINES,
    ] {
        assert!(text.contains(t), "{t} not in\n{text}");
    }
}

#[test]
fn a_bag_written_by_rosbags_is_read_and_processed() {
    // Made by tools/bag/make_fixture.py with the `rosbags` package: four real photographs at
    // 640×480 as JPEG CompressedImage, compressedDepth PNG depth, CameraInfo, Odometry and the
    // static mount.
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/bags/rosbags-fixture/rosbags-fixture.mcap");
    let d = target_dir("bag-rosbags");
    let o = vinepilot(&[
        "bag",
        fixture.to_str().unwrap(),
        "--out",
        d.join("out").to_str().unwrap(),
    ]);
    ok(&o, "bag on the rosbags fixture");
    let r = json(&d.join("out/report.json"));
    assert_eq!(r["frames"]["colour"], 4, "{r}");
    assert_eq!(r["frames"]["processed"], 4, "{}", r["frames"]);
    assert_eq!(r["camera"]["width_px"], 640);
    assert_eq!(r["camera"]["fx_px"], 615.0);
    let m: Vec<f64> = r["mount"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        (m[0] - 0.28).abs() < 1e-6 && m[1].abs() < 1e-6 && (m[2] - 0.35).abs() < 1e-6,
        "{m:?}"
    );
    // The mount's rotation maps the optical axis (z) onto the body's forward axis, pitched
    // down 0.15 rad: the quaternion is REP 103's (−0.5, 0.5, −0.5, 0.5) after the pitch.
    let (qx, qy, qz, qw) = (m[3], m[4], m[5], m[6]);
    let fwd = (
        2.0 * (qx * qz + qw * qy),
        2.0 * (qy * qz - qw * qx),
        1.0 - 2.0 * (qx * qx + qy * qy),
    );
    assert!(
        (fwd.0 - 0.15f64.cos()).abs() < 1e-6
            && fwd.1.abs() < 1e-6
            && (fwd.2 + 0.15f64.sin()).abs() < 1e-6,
        "{fwd:?}"
    );
    assert!(
        r["detections"].as_u64().unwrap() >= 1,
        "no trunk found in four trunk photographs: {r}"
    );
    assert!(r["duration_s"].as_f64().unwrap() > 0.7);
    assert_eq!(
        r["ground_truth"],
        serde_json::Value::Null,
        "a real recording has no ground truth"
    );
}

/// What a small recording holds; each bad-input case breaks one thing.
struct Parts {
    colour_encoding: &'static str,
    depth_size: (u32, u32),
    camera_info: bool,
    backwards_odometry: bool,
    /// The odometry's fifth pose has a NaN x.
    nan_odometry: bool,
}

impl Default for Parts {
    fn default() -> Self {
        Self {
            colour_encoding: "rgb8",
            depth_size: (64, 48),
            camera_info: true,
            backwards_odometry: false,
            nan_odometry: false,
        }
    }
}

/// A 1 s recording: odometry at 10 Hz walking along x, five 64×48 frames, the camera info
/// and the mount.
fn small_bag(path: &Path, p: &Parts) {
    let mut w = BagWriter::create(path).unwrap();
    let t0 = 1_700_000_000_000_000_000u64;
    let mount = vinepilot_core::geometry::Transform::camera_mount([0.28, 0.0, 0.35], 0.15).unwrap();
    let tf = mount_message(t0, &mount);
    w.write(topics::TF_STATIC, "tf2_msgs/msg/TFMessage", t0, &tf)
        .unwrap();
    let cam = vinepilot_core::camera::Intrinsics::new(50.0, 50.0, 32.0, 24.0, 64, 48).unwrap();
    for k in 0..10u64 {
        let ns = t0 + k * 100_000_000;
        let stamp = if p.backwards_odometry && k == 6 {
            ns - 300_000_000
        } else {
            ns
        };
        let x = if p.nan_odometry && k == 4 {
            f32::NAN
        } else {
            k as f32 * 0.03
        };
        let mut odom = odometry_message(ns, Pose2::new(x, 0.0, 0.0), [0.3, 0.0, 0.0]);
        odom.header.stamp = Time::from_nanos(stamp);
        w.write(topics::ODOM, "nav_msgs/msg/Odometry", ns, &odom)
            .unwrap();
        if k % 2 == 1 {
            let rgb = Image {
                header: header(ns, topics::CAMERA_FRAME),
                height: 48,
                width: 64,
                encoding: p.colour_encoding.into(),
                step: 64 * 3,
                data: (0..64 * 48 * 3).map(|i| (i % 251) as u8).collect(),
                ..Image::default()
            };
            w.write(topics::COLOUR, "sensor_msgs/msg/Image", ns, &rgb)
                .unwrap();
            let (dw, dh) = p.depth_size;
            let depth = Image {
                header: header(ns, topics::CAMERA_FRAME),
                height: dh,
                width: dw,
                encoding: "16UC1".into(),
                step: dw * 2,
                data: (0..dw * dh).flat_map(|_| 2000u16.to_le_bytes()).collect(),
                ..Image::default()
            };
            w.write(topics::DEPTH, "sensor_msgs/msg/Image", ns, &depth)
                .unwrap();
            if p.camera_info {
                let info: CameraInfo =
                    camera_info(Time::from_nanos(ns), topics::CAMERA_FRAME, &cam);
                w.write(topics::CAMERA_INFO, "sensor_msgs/msg/CameraInfo", ns, &info)
                    .unwrap();
            }
        }
    }
    w.finish().unwrap();
}

/// Runs `bag` on `path` expecting a one-line error with exit code 2 that contains `want`.
fn refused(path: &Path, extra: &[&str], want: &str, out: &Path) {
    let mut args = vec![
        "bag",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = vinepilot(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}: {err}", path.display());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains(want),
        "{}: wanted {want:?} in {err}",
        path.display()
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// `vinepilot bag` on `path` into `out`, which must succeed; its `report.json`.
fn bag_report(path: &Path, out: &Path, what: &str) -> serde_json::Value {
    let o = vinepilot(&[
        "bag",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o, &format!("bag on {what}"));
    json(&out.join("report.json"))
}

#[test]
fn a_small_recording_runs_and_every_bad_one_is_a_one_line_error() {
    let d = target_dir("bag-bad");
    let good = d.join("good.mcap");
    small_bag(&good, &Parts::default());
    let r = bag_report(&good, &d.join("ok"), "a small recording");
    assert_eq!(r["frames"]["processed"], 5, "{r}");
    assert_eq!(r["frames"]["colour"], 5);

    assert!(
        !r["notes"].to_string().contains("not finite"),
        "a good recording has no such note: {r}"
    );

    // A pose that is not finite is skipped and said, not fed to the navigator.
    let nan = d.join("nan.mcap");
    small_bag(
        &nan,
        &Parts {
            nan_odometry: true,
            ..Parts::default()
        },
    );
    let r = bag_report(&nan, &d.join("nan"), "a recording with a NaN pose");
    assert_eq!(r["frames"]["processed"], 5, "{r}");
    assert!(
        r["notes"]
            .as_array()
            .is_some_and(|n| n.iter().any(|s| s.as_str()
                == Some("1 poses had a coordinate, heading or twist that is not finite, skipped"))),
        "{r}"
    );

    let bytes = std::fs::read(&good).unwrap();
    let truncated = d.join("truncated.mcap");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    refused(&truncated, &[], "not a readable MCAP", &d.join("o1"));
    let corrupt = d.join("corrupt.mcap");
    let mut c = bytes.clone();
    for b in &mut c[bytes.len() / 3..bytes.len() / 3 + 64] {
        *b ^= 0x5A;
    }
    std::fs::write(&corrupt, &c).unwrap();
    refused(&corrupt, &[], "MCAP", &d.join("o2"));
    refused(
        &good,
        &["--rgb-topic", "/nope"],
        "it holds: /camera/camera/aligned_depth_to_color/image_raw",
        &d.join("o3"),
    );

    let cases: [(&str, Parts, &str); 4] = [
        (
            "encoding",
            Parts {
                colour_encoding: "yuv422",
                ..Parts::default()
            },
            "\"yuv422\" is not one of",
        ),
        (
            "no-info",
            Parts {
                camera_info: false,
                ..Parts::default()
            },
            "no sensor_msgs/CameraInfo",
        ),
        (
            "backwards",
            Parts {
                backwards_odometry: true,
                ..Parts::default()
            },
            "timestamps go backwards",
        ),
        (
            "sizes",
            Parts {
                depth_size: (32, 24),
                ..Parts::default()
            },
            "not registered",
        ),
    ];
    for (name, parts, want) in cases {
        let p = d.join(format!("{name}.mcap"));
        small_bag(&p, &parts);
        refused(&p, &[], want, &d.join(format!("o-{name}")));
    }
}
