//! `vinepilot node`: the navigator as a ROS 2 node (`docs/ros2.md` has the graph). It takes in
//! the camera, static TF and odometry, hands every message to the [`Brain`] with its stamp,
//! and sends what the brain decides: goals (`topic` or `nav2` mode), the arm's task calls,
//! the status after every input and the markers. The operator's `std_srvs/Trigger` services
//! (`start`, `pause`, `resume`, `estop`, `reset`) are presses. One thread polls every reader
//! in turn; wall time is read only for the watchdog and for the latency figures.

use crate::brain::{Brain, Press};
use crate::calls::Io;
use crate::dds::{self, err};
use crate::msgs::{
    DiagnosticArray, MarkerArray, NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult,
    PoseStamped, TriggerRequest, TriggerResponse,
};
use crate::params::{GoalMode, Params};
use crate::status;
use ros2_client::action::ActionClientQosPolicies;
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant as Wall};
use vinepilot_rosbag::msgs::{CameraInfo, Image, Odometry, TfMessage};
use vinepilot_vision::{Detections, Rgb, TrunkDetector};

/// A detector that adds up the wall time it spends, for the latency figures.
pub struct Timed {
    /// The detector.
    pub inner: Box<dyn TrunkDetector>,
    /// Nanoseconds spent so far.
    pub spent_ns: Arc<AtomicU64>,
}

impl TrunkDetector for Timed {
    fn detect(
        &mut self,
        rgb: &Rgb<'_>,
        depth: &vinepilot_core::depth::DepthImage<'_>,
        cam: &vinepilot_core::camera::Intrinsics,
        cfg: &vinepilot_core::config::DepthConfig,
    ) -> Result<Detections, String> {
        let t = Wall::now();
        let r = self.inner.detect(rgb, depth, cam, cfg);
        self.spent_ns
            .fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
        r
    }
    fn name(&self) -> &'static str {
        self.inner.name()
    }
}

/// Latency samples kept at most (about 1.8 hours of frames at 30 a second); beyond, frames
/// are counted in [`Measured::beyond`].
pub const MAX_LATENCY_SAMPLES: usize = 200_000;
/// Colour images whose arrival is remembered for the latency at most.
pub const MAX_TIMED_IMAGES: usize = 64;

/// What a node run measured.
#[derive(Clone, Debug, Default)]
pub struct Measured {
    /// Frames not sampled past [`MAX_LATENCY_SAMPLES`].
    pub beyond: u64,
    /// For each frame fed: wall milliseconds from the arrival (DDS's reception time) of the
    /// later of its colour image and the odometry that let it go, to the status published
    /// after it, less the perception's own time: what the node adds.
    pub added_ms: Vec<f64>,
    /// The same from the colour image's arrival, so including the wait for the odometry of its
    /// stamp.
    pub since_image_ms: Vec<f64>,
    /// The perception's time of each frame, milliseconds.
    pub perception_ms: Vec<f64>,
}

impl Measured {
    /// A frame whose status went out at `now`, its image and the odometry that let it go
    /// arrived at `image` and `odom` (ns since the epoch), perception took `perception_ms`.
    fn note(&mut self, now: i64, image: i64, odom: i64, perception_ms: f64) {
        if self.added_ms.len() >= MAX_LATENCY_SAMPLES {
            self.beyond += 1;
            return;
        }
        self.since_image_ms
            .push((now - image) as f64 / 1e6 - perception_ms);
        self.added_ms
            .push((now - image.max(odom)) as f64 / 1e6 - perception_ms);
        self.perception_ms.push(perception_ms);
    }
}

type Trigger = ros2_client::Server<TriggerRequest, TriggerResponse>;

/// Runs the node on DDS domain `domain` until `stop` is set; `perception_ns` is the counter a
/// [`Timed`] detector inside `brain` adds to. At the end, or on an error once the node runs,
/// a stop goes out. Returns what was measured, and the error that stopped the node if one did.
pub fn run(
    p: &Params,
    brain: &mut Brain,
    domain: u16,
    stop: &AtomicBool,
    perception_ns: &AtomicU64,
) -> (Measured, Result<(), String>) {
    let mut m = Measured::default();
    let r = serve(p, brain, domain, stop, perception_ns, &mut m);
    (m, r)
}

fn serve(
    p: &Params,
    brain: &mut Brain,
    domain: u16,
    stop: &AtomicBool,
    perception_ns: &AtomicU64,
    m: &mut Measured,
) -> Result<(), String> {
    let mut node = dds::node(domain, "vinepilot")?;
    let sensor = dds::sensor_qos();
    let reliable = dds::reliable_qos(10);
    let t = dds::topic(&node, &p.colour_topic, "sensor_msgs/Image", &sensor)?;
    let colour = node
        .create_subscription::<Image>(&t, None)
        .map_err(err(&p.colour_topic))?;
    let t = dds::topic(&node, &p.depth_topic, "sensor_msgs/Image", &sensor)?;
    let depth = node
        .create_subscription::<Image>(&t, None)
        .map_err(err(&p.depth_topic))?;
    let t = dds::topic(
        &node,
        &p.camera_info_topic,
        "sensor_msgs/CameraInfo",
        &sensor,
    )?;
    let info = node
        .create_subscription::<CameraInfo>(&t, None)
        .map_err(err(&p.camera_info_topic))?;
    let odom_q = if p.odom_reliable {
        dds::reliable_qos(50)
    } else {
        dds::sensor_qos().history(ros2_client::qos::History::KeepLast { depth: 50 })
    };
    let t = dds::topic(&node, &p.odom_topic, "nav_msgs/Odometry", &odom_q)?;
    let odom = node
        .create_subscription::<Odometry>(&t, None)
        .map_err(err(&p.odom_topic))?;
    let latched = dds::latched_qos();
    let t = dds::topic(&node, &p.tf_static_topic, "tf2_msgs/TFMessage", &latched)?;
    let statics = node
        .create_subscription::<TfMessage>(&t, None)
        .map_err(err(&p.tf_static_topic))?;
    let t = dds::topic(
        &node,
        &p.status_topic,
        "diagnostic_msgs/DiagnosticArray",
        &reliable,
    )?;
    let status_pub = node
        .create_publisher::<DiagnosticArray>(&t, None)
        .map_err(err(&p.status_topic))?;
    let t = dds::topic(
        &node,
        &p.markers_topic,
        "visualization_msgs/MarkerArray",
        &reliable,
    )?;
    let markers_pub = node
        .create_publisher::<MarkerArray>(&t, None)
        .map_err(err(&p.markers_topic))?;
    let t = dds::topic(&node, &p.goal_topic, "geometry_msgs/PoseStamped", &reliable)?;
    let goal_pub = node
        .create_publisher::<PoseStamped>(&t, None)
        .map_err(err(&p.goal_topic))?;
    let svc_q = dds::reliable_qos(10);
    let task = node
        .create_client::<TriggerRequest, TriggerResponse>(
            p.service_mapping.dds(),
            &dds::name(&p.task_service)?,
            &dds::service_type("std_srvs/Trigger"),
            svc_q.clone(),
            svc_q.clone(),
        )
        .map_err(err(&p.task_service))?;
    let nav2 = match p.goal_mode {
        GoalMode::Topic => None,
        GoalMode::Nav2 => Some(
            node.create_action_client::<NavigateToPoseGoal, NavigateToPoseResult, NavigateToPoseFeedback>(
                p.service_mapping.dds(),
                &dds::name(&p.nav2_action)?,
                &dds::action_type("nav2_msgs/NavigateToPose"),
                ActionClientQosPolicies {
                    goal_service: svc_q.clone(),
                    result_service: svc_q.clone(),
                    cancel_service: svc_q.clone(),
                    feedback_subscription: dds::reliable_qos(1),
                    status_subscription: dds::latched_qos(),
                },
            )
            .map_err(err(&p.nav2_action))?,
        ),
    };
    let mut operator: Vec<(Press, Trigger)> = Vec::new();
    for (press, n) in [
        (Press::Start, "start"),
        (Press::Pause, "pause"),
        (Press::Resume, "resume"),
        (Press::EStop, "estop"),
        (Press::Reset, "reset"),
    ] {
        let full = format!("{}/{n}", p.operator_namespace.trim_end_matches('/'));
        let s = node
            .create_server::<TriggerRequest, TriggerResponse>(
                p.service_mapping.dds(),
                &dds::name(&full)?,
                &dds::service_type("std_srvs/Trigger"),
                svc_q.clone(),
                svc_q.clone(),
            )
            .map_err(err(&full))?;
        operator.push((press, s));
    }
    let mut io = Io {
        p,
        goal_pub,
        task,
        nav2,
        tasks: BTreeMap::new(),
        goal_reqs: Vec::new(),
        results: Vec::new(),
        active: None,
        goals: Vec::new(),
    };
    // Each colour image's arrival (DDS's reception time, else the take), ns since the epoch.
    let mut taken: HashMap<u64, i64> = HashMap::new();
    let (mut last_odom, mut last_colour, mut last_any) = (Wall::now(), Wall::now(), Wall::now());
    let r = (|| -> Result<(), String> {
        let mut last_bad_report = (Wall::now(), 0u64);
        let mut markers_due_ns = 0u64;
        // The latest odometry's arrival, ns since the epoch: a held frame goes once it is in.
        let mut odom_at = 0i64;
        while !stop.load(Ordering::Relaxed) {
            let mut any = false;
            let (in0, bad0) = (brain.counts.inputs(), brain.counts.bad_total());
            let fed_before = brain.counts.frames_fed;
            let spent_before = perception_ns.load(Ordering::Relaxed);
            while let Some((msg, _)) = statics.take().map_err(err("tf_static"))? {
                brain.tf_static(msg.transforms);
                any = true;
            }
            while let Some((msg, _)) = info.take().map_err(err("camera info"))? {
                brain.camera_info(&msg);
            }
            while let Some((msg, mi)) = colour.take().map_err(err("colour"))? {
                if let Some(ns) = msg.header.stamp.nanos() {
                    let at = mi
                        .received_timestamp()
                        .map_or_else(epoch_ns, |t| t.to_nanos());
                    taken.insert(ns, at);
                    if taken.len() > MAX_TIMED_IMAGES
                        && let Some(&oldest) = taken.keys().min()
                    {
                        taken.remove(&oldest);
                    }
                }
                brain.colour_image(&msg);
                last_colour = Wall::now();
            }
            while let Some((msg, _)) = depth.take().map_err(err("depth"))? {
                brain.depth_image(&msg);
            }
            while let Some((msg, mi)) = odom.take().map_err(err("odometry"))? {
                odom_at = mi
                    .received_timestamp()
                    .map_or_else(epoch_ns, |t| t.to_nanos());
                brain.odometry(&msg);
                last_odom = Wall::now();
            }
            any |= io.replies(brain)?;
            for (press, server) in &operator {
                while let Some((id, _)) =
                    server.receive_request().map_err(err("operator service"))?
                {
                    let r = brain.press(*press);
                    let resp = TriggerResponse {
                        success: r.is_ok(),
                        message: r
                            .err()
                            .unwrap_or_else(|| format!("{:?}", brain.nav().state())),
                    };
                    server
                        .send_response(id, resp)
                        .map_err(err("operator service reply"))?;
                    any = true;
                }
            }
            brain.silence(
                last_odom.elapsed().as_secs_f64(),
                last_colour.elapsed().as_secs_f64(),
            );
            io.send(brain)?;
            // A good input publishes the status; bad ones are reported at most once a second.
            let bad = brain.counts.bad_total();
            any |= brain.counts.inputs() - in0 > bad - bad0;
            let bad_due =
                bad > last_bad_report.1 && last_bad_report.0.elapsed() >= Duration::from_secs(1);
            let heartbeat = last_any.elapsed() >= Duration::from_secs(1);
            if any || bad_due || heartbeat {
                last_any = Wall::now();
                let stamp = brain.stamp_ns();
                let s = status::status(stamp, brain.nav(), brain.last_reason, &brain.counts);
                status_pub.publish(s).map_err(err("status"))?;
                if bad_due {
                    eprintln!(
                        "node: {bad} bad inputs so far (last: {})",
                        brain.counts.last_bad.as_deref().unwrap_or("?")
                    );
                    last_bad_report = (Wall::now(), bad);
                }
                // The batch's last frame is timed, with the batch's perception time shared out
                // (one frame a batch in lockstep).
                let fed = brain.counts.frames_fed - fed_before;
                if fed > 0 {
                    let spent = perception_ns.load(Ordering::Relaxed) - spent_before;
                    if let Some(at) = taken.remove(&brain.counts.last_frame_ns) {
                        m.note(epoch_ns(), at, odom_at, spent as f64 / 1e6 / fed as f64);
                    }
                }
                taken.retain(|&ns, _| ns > brain.counts.last_frame_ns);
                if p.markers_hz > 0.0 && stamp >= markers_due_ns {
                    markers_due_ns = stamp + (1e9 / p.markers_hz) as u64;
                    let mk = status::markers(stamp, &p.odom_frame, brain.nav(), &io.goals);
                    markers_pub.publish(mk).map_err(err("markers"))?;
                }
            } else {
                std::thread::sleep(Duration::from_micros(500));
            }
        }
        Ok(())
    })();
    // The robot is told to stand even when the loop failed. When both fail, the loop's error is
    // returned and the failed stop (or Nav2 cancel) is still told, on stderr: a robot that may
    // still be walking must not go unreported.
    match (r, io.shutdown(brain)) {
        (Err(e), Err(down)) => {
            eprintln!("node: {down} (after the loop failed)");
            Err(e)
        }
        (r, down) => r.and(down),
    }
}

/// The system clock, nanoseconds since the epoch (the clock of DDS's reception times).
fn epoch_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}
