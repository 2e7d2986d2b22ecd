//! The node's decisions without DDS: bad messages are counted by kind and never fed, a frame
//! waits for the odometry of its stamp, arrival is judged from the odometry, and a task call
//! without a reply fails at its timeout.

use std::sync::{Arc, Mutex};
use vinepilot_core::mission::{Command, Event, StateId};
use vinepilot_core::{Config, Instant, Pose2};
use vinepilot_ros2::brain::{Brain, Out, Press};
use vinepilot_ros2::params::Params;
use vinepilot_rosbag::msgs::{CameraInfo, Image, Odometry, Time};
use vinepilot_rosbag::write::{camera_info, header, mount_message, odometry_message};
use vinepilot_sim::EventSink;
use vinepilot_vision::{Detections, Rgb, TrunkDetector};

const T0: u64 = 1_000_000_000_000;
const FRAME: &str = "camera_color_optical_frame";

/// Finds nothing, and counts its calls.
struct Blind(Arc<Mutex<u32>>);
impl TrunkDetector for Blind {
    fn name(&self) -> &'static str {
        "blind"
    }
    fn detect(
        &mut self,
        rgb: &Rgb<'_>,
        _: &vinepilot_core::depth::DepthImage<'_>,
        _: &vinepilot_core::camera::Intrinsics,
        _: &vinepilot_core::config::DepthConfig,
    ) -> Result<Detections, String> {
        *self.0.lock().unwrap() += 1;
        Ok(Detections {
            trunks: Vec::new(),
            scores: vec![0; (rgb.width * rgb.height) as usize],
            unmeasured: Default::default(),
        })
    }
}

/// The events fed, as text.
struct Events(Arc<Mutex<Vec<String>>>);
impl EventSink for Events {
    fn event(&mut self, now: Instant, e: &Event<'_>) {
        let name = match e {
            Event::Pose(_) => "Pose".to_string(),
            Event::Observations { depth_ok, .. } => format!("Frame({depth_ok})"),
            other => format!("{other:?}"),
        };
        self.0
            .lock()
            .unwrap()
            .push(format!("{} {name}", now.as_micros()));
    }
    fn commands(&mut self, _: &[Command]) {}
}

struct Rig {
    brain: Brain,
    calls: Arc<Mutex<u32>>,
    events: Arc<Mutex<Vec<String>>>,
}

fn rig(p: Params) -> Rig {
    let calls = Arc::new(Mutex::new(0));
    let events = Arc::new(Mutex::new(Vec::new()));
    let brain = Brain::new(
        Config::robust(),
        p,
        Box::new(Blind(calls.clone())),
        Some(Box::new(Events(events.clone()))),
    )
    .unwrap();
    Rig {
        brain,
        calls,
        events,
    }
}

fn cam() -> vinepilot_core::camera::Intrinsics {
    vinepilot_core::camera::Intrinsics::new(50.0, 50.0, 16.0, 12.0, 32, 24).unwrap()
}

fn info() -> CameraInfo {
    camera_info(Time::from_nanos(T0), FRAME, &cam())
}

fn colour(ns: u64, enc: &str, w: u32, step: u32) -> Image {
    Image {
        header: header(ns, FRAME),
        height: 24,
        width: w,
        encoding: enc.into(),
        is_bigendian: 0,
        step,
        data: vec![90; (step * 24) as usize],
    }
}

fn depth(ns: u64) -> Image {
    Image {
        header: header(ns, FRAME),
        height: 24,
        width: 32,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: 128,
        data: (0..32 * 24).flat_map(|_| 2.0f32.to_le_bytes()).collect(),
    }
}

fn odom(ns: u64, x: f32, twist: [f64; 3]) -> Odometry {
    odometry_message(ns, Pose2::new(x, 0.0, 0.0), twist)
}

fn ready(r: &mut Rig) {
    let mount = mount_message(
        T0,
        &vinepilot_sim::robot::RobotModel::of(vinepilot_sim::scenario::RobotKind::Hyqreal).mount(),
    );
    r.brain.tf_static(mount.transforms);
    r.brain.camera_info(&info());
}

#[test]
fn bad_messages_are_counted_by_kind_and_never_fed() {
    let mut r = rig(Params::default());
    ready(&mut r);
    r.brain.odometry(&odom(T0, 0.0, [0.0; 3]));
    r.brain.colour_image(&colour(T0 + 1, "yuv422", 32, 64));
    r.brain.colour_image(&colour(T0 + 2, "rgb8", 40, 120));
    r.brain.colour_image(&colour(T0 + 3, "rgb8", 32, 50));
    let mut no_k = info();
    no_k.k = [0.0; 9];
    r.brain.camera_info(&no_k);
    r.brain.odometry(&odom(T0, 1.0, [0.0; 3]));
    r.brain.odometry(&odometry_message(
        T0 + 5,
        Pose2::new(f32::NAN, 0.0, 0.0),
        [0.0; 3],
    ));
    let c = &r.brain.counts;
    assert_eq!(
        c.bad,
        [1, 1, 1, 1, 2],
        "encoding, size, step, camera info, odometry"
    );
    assert_eq!(c.bad_total(), 6);
    assert!(
        c.last_bad.as_deref().unwrap().contains("not finite"),
        "{:?}",
        c.last_bad
    );
    assert_eq!(c.frames_fed, 0);
    assert_eq!(
        *r.calls.lock().unwrap(),
        0,
        "no bad image reached the detector"
    );
    // Only the one good odometry was fed.
    assert_eq!(*r.events.lock().unwrap(), ["0 Pose"]);
    // The camera info without K did not replace the good one: a good frame still runs.
    r.brain.depth_image(&depth(T0 + 100_000_000));
    r.brain
        .colour_image(&colour(T0 + 100_000_000, "bgr8", 32, 96));
    r.brain.odometry(&odom(T0 + 100_000_000, 0.0, [0.0; 3]));
    assert_eq!(r.brain.counts.frames_fed, 1);
}

#[test]
fn a_frame_waits_for_the_odometry_of_its_stamp_and_goes_after_the_pose() {
    let mut r = rig(Params::default());
    ready(&mut r);
    r.brain.odometry(&odom(T0, 0.0, [0.0; 3]));
    let t1 = T0 + 100_000_000;
    r.brain.colour_image(&colour(t1, "rgb8", 32, 96));
    r.brain.depth_image(&depth(t1 + 5_000_000));
    assert_eq!(
        r.brain.counts.frames_fed, 0,
        "held: no odometry at its stamp yet"
    );
    r.brain.odometry(&odom(t1, 0.1, [0.0; 3]));
    assert_eq!(r.brain.counts.frames_fed, 1);
    assert_eq!(
        *r.events.lock().unwrap(),
        ["0 Pose", "100000 Pose", "100000 Frame(true)"]
    );
    // A depth image beyond the pairing tolerance makes no pair.
    let t2 = T0 + 200_000_000;
    r.brain.colour_image(&colour(t2, "rgb8", 32, 96));
    r.brain.depth_image(&depth(t2 + 30_000_000));
    r.brain.odometry(&odom(t2 + 30_000_000, 0.2, [0.0; 3]));
    assert_eq!(r.brain.counts.frames_fed, 1);
}

/// Sees three trunks of a row on the left (world x 1.0, 1.8, 2.6 m; y 0.9 m) from wherever
/// the robot is (`at`: x, y metres, heading 0).
struct Row(Arc<Mutex<(f32, f32)>>);
impl TrunkDetector for Row {
    fn name(&self) -> &'static str {
        "row"
    }
    fn detect(
        &mut self,
        rgb: &Rgb<'_>,
        _: &vinepilot_core::depth::DepthImage<'_>,
        _: &vinepilot_core::camera::Intrinsics,
        _: &vinepilot_core::config::DepthConfig,
    ) -> Result<Detections, String> {
        use vinepilot_core::geometry::Point3;
        let (x, y) = *self.0.lock().unwrap();
        let m = vinepilot_sim::robot::RobotModel::of(vinepilot_sim::scenario::RobotKind::Hyqreal)
            .mount()
            .inverse();
        let trunks = [1.0f32, 1.8, 2.6]
            .iter()
            .map(|tx| {
                let c = m.apply(Point3::new(tx - x, 0.9 - y, 0.4));
                vinepilot_vision::TrunkPoint {
                    u: 16,
                    v: 12,
                    depth_m: c.z,
                    xyz_m: [c.x, c.y, c.z],
                    radius_m: 0.05,
                    quality: 1.0,
                    depth_support_px: 200,
                    area_px: 300,
                    bbox: [10, 2, 20, 22],
                }
            })
            .collect();
        Ok(Detections {
            trunks,
            scores: vec![0; (rgb.width * rgb.height) as usize],
            unmeasured: Default::default(),
        })
    }
}

#[test]
fn arrival_is_judged_from_the_odometry_and_an_unanswered_task_times_out() {
    let p = Params {
        task_timeout_s: 1.0,
        ..Params::default()
    };
    let at = Arc::new(Mutex::new((0.0f32, 0.0f32)));
    let events = Arc::new(Mutex::new(Vec::new()));
    let mut brain = Brain::new(
        vinepilot_sim::run::config_for(
            &vinepilot_sim::scenario::Scenario::load("field-row").unwrap(),
            Config::robust(),
        ),
        p,
        Box::new(Row(at.clone())),
        Some(Box::new(Events(events.clone()))),
    )
    .unwrap();
    let mount = mount_message(
        T0,
        &vinepilot_sim::robot::RobotModel::of(vinepilot_sim::scenario::RobotKind::Hyqreal).mount(),
    );
    brain.tf_static(mount.transforms);
    brain.camera_info(&info());
    assert!(
        brain
            .press(Press::Start)
            .unwrap_err()
            .contains("no odometry")
    );
    brain.odometry(&odom(T0, 0.0, [0.0; 3]));
    brain.press(Press::Start).unwrap();
    // Frames at 10 Hz while standing, until a goal goes out.
    let mut ns = T0;
    let goal = loop {
        ns += 100_000_000;
        brain.colour_image(&colour(ns, "rgb8", 32, 96));
        brain.depth_image(&depth(ns));
        brain.odometry(&odom(ns, 0.0, [0.0; 3]));
        let outs: Vec<Out> = brain.drain().collect();
        if let Some(Out::Goal(g, _)) = outs
            .iter()
            .find(|o| matches!(o, Out::Goal(g, _) if g.trunk.is_some()))
        {
            break *g;
        }
        assert!(
            ns < T0 + 20_000_000_000,
            "no goal in 20 s: {:?}",
            brain.nav().state()
        );
    };
    // Walk there at 0.4 m/s (odometry only); moving at the goal is not arriving.
    let steps = (f32::hypot(goal.pose.x, goal.pose.y) / 0.04).ceil() as u32;
    for k in 1..=steps {
        let f = k as f32 / steps as f32;
        let p = Pose2::new(goal.pose.x * f, goal.pose.y * f, goal.pose.yaw * f);
        ns += 100_000_000;
        *at.lock().unwrap() = (p.x, p.y);
        brain.colour_image(&colour(ns, "rgb8", 32, 96));
        brain.depth_image(&depth(ns));
        brain.odometry(&odometry_message(ns, p, [0.4, 0.0, 0.0]));
        assert_eq!(brain.nav().state(), StateId::Approaching, "step {k}");
    }
    assert_eq!(brain.counts.arrivals, 0);
    ns += 100_000_000;
    brain.odometry(&odometry_message(ns, goal.pose, [0.0; 3]));
    assert_eq!(brain.nav().state(), StateId::Working);
    assert!(brain.drain().any(|o| o == Out::CallTask(1)));
    assert_eq!(brain.counts.arrivals, 1);
    // No reply: the task fails 1 s of message time later, and the call is abandoned.
    for _ in 0..10 {
        assert_eq!(brain.counts.task_timeouts, 0);
        ns += 100_000_000;
        brain.colour_image(&colour(ns, "rgb8", 32, 96));
        brain.depth_image(&depth(ns));
        brain.odometry(&odometry_message(ns, goal.pose, [0.0; 3]));
    }
    assert_eq!(brain.counts.task_timeouts, 1);
    assert!(brain.drain().any(|o| o == Out::AbortTask));
    assert!(
        events
            .lock()
            .unwrap()
            .iter()
            .any(|e| e.ends_with("TaskFailed"))
    );
    // A late reply to the abandoned call is ignored and counted.
    brain.task_reply(1, true);
    assert_eq!(brain.counts.stale_outcomes, 1);
}

#[test]
fn silent_sensors_become_the_sensor_loss_the_mission_reacts_to() {
    let mut r = rig(Params::default());
    ready(&mut r);
    r.brain.odometry(&odom(T0, 0.0, [0.0; 3]));
    r.brain.press(Press::Start).unwrap();
    // A frame comes but its odometry does not: after the odometry's timeout it is fed
    // without depth (it cannot be placed).
    let t1 = T0 + 100_000_000;
    r.brain.colour_image(&colour(t1, "rgb8", 32, 96));
    r.brain.depth_image(&depth(t1));
    r.brain.silence(0.1, 0.0);
    assert_eq!(r.brain.counts.frames_unplaced, 0, "within the timeout");
    r.brain.silence(0.6, 0.0);
    assert_eq!(r.brain.counts.frames_unplaced, 1);
    assert_eq!(*r.calls.lock().unwrap(), 0, "never detected");
    // Everything silent: ticks at the last event plus the silence drive the mission's
    // watchdog into Degraded.
    // The watchdog is called far more often than it ticks: one tick per 100 ms of silence,
    // each at the last message's time plus the silence (never running ahead of the wall).
    let mut s = 0.6;
    while r.brain.nav().state() != StateId::Degraded && s < 10.0 {
        s += 0.001;
        r.brain.silence(s, s);
    }
    assert_eq!(r.brain.nav().state(), StateId::Degraded, "after {s} s");
    let ticks = r.brain.counts.ticks;
    assert!(
        ticks > 0 && ticks as f64 <= (s - 0.6) * 10.0 + 2.0,
        "{ticks} ticks in {s} s"
    );
    let last = r.brain.now_us();
    assert!(
        last as f64 <= 100_000.0 + s * 1e6 + 1.0,
        "time ran ahead: {last} µs"
    );
    assert!(
        r.events
            .lock()
            .unwrap()
            .iter()
            .any(|e| e.ends_with("Frame(false)"))
    );
}

#[test]
fn a_missing_mount_is_reported_with_the_missing_link_as_the_latest_skip() {
    let mut r = rig(Params::default());
    // Camera info and odometry, but no static transform from the body to the camera.
    r.brain.camera_info(&info());
    r.brain.odometry(&odom(T0, 0.0, [0.0; 3]));
    let t1 = T0 + 100_000_000;
    r.brain.colour_image(&colour(t1, "rgb8", 32, 96));
    r.brain.depth_image(&depth(t1));
    r.brain.odometry(&odom(t1, 0.1, [0.0; 3]));
    let c = &r.brain.counts;
    assert_eq!((c.frames_fed, c.frames_skipped), (0, 1));
    let why = c.last_skip.as_deref().unwrap_or("");
    assert!(
        why.starts_with("no static transform to the camera: ") && why.contains(FRAME),
        "{why}"
    );
}
