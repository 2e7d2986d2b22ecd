//! `vinepilot sim-robot`: the simulator as a ROS 2 robot ([`vinepilot_sim::remote::SimRobot`]).
//! It publishes the rendered colour (`rgb8`), depth (`32FC1`, metres), camera info, odometry
//! with its twist, and the camera's mount on `/tf_static`, on the RealSense wrapper's topics;
//! it walks to the goals of both modes (`/goal_pose`, and a `NavigateToPose` action server);
//! it serves the arm's task service, answering when the task is done; and it presses the
//! operator's `start` at the start of each row, as the simulator's operator does.
//!
//! **Lockstep** (the default): each control step waits until the node's status says it has
//! taken in everything published, and this side has every goal and task call the node says
//! it sent; the next step then acts on them, as the simulator acts on the navigator's
//! commands at its next step. The closed loop is then the simulator's own trial over DDS.
//! `--realtime` instead steps every 100 ms of wall time and waits for nothing.

use crate::dds::{self, err};
pub use crate::ends::Troubles;
use crate::ends::{
    Ends, Seen, Sent, answer, ends, num, publish_frame, publish_pose, send_frame, take,
};
use crate::msgs::{CameraInfo, Image, TriggerRequest};
use crate::status::value;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant as Wall};
use vinepilot_core::Pose2;
use vinepilot_rosbag::msgs::TfMessage;
use vinepilot_rosbag::topics;
use vinepilot_rosbag::write::{mount_message, stamp_ns};
use vinepilot_sim::remote::{SimRobot, Visits};

/// How long a lockstep wait lasts before the run gives up, seconds of wall time.
pub const LOCKSTEP_TIMEOUT_S: f64 = 30.0;
/// A frame not acknowledged within this is published again (a best-effort reader may drop
/// it), seconds of wall time.
pub const REPUBLISH_S: f64 = 2.0;

/// How the robot steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// Wait for the node every step.
    Lockstep,
    /// One step every 100 ms of wall time.
    Realtime,
}

/// What a run of the robot did.
#[derive(Clone, Debug, Default)]
pub struct RobotRun {
    /// The tasks against the truth.
    pub visits: Visits,
    /// The goals it was given, in `odom`, with their kind (`t`, `w`, `s`).
    pub goals: Vec<(Pose2, char)>,
    /// The node's last state.
    pub final_state: String,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Frames published again after a lockstep timeout.
    pub republished: u64,
    /// Goals and task calls it could not act on as the node meant them.
    pub troubles: Troubles,
}

/// Runs `robot` against a node on DDS domain `domain` until the row is done (or the
/// scenario's time is up, or `stop`).
pub fn run(
    robot: &mut SimRobot,
    domain: u16,
    pace: Pace,
    stop: &AtomicBool,
) -> Result<RobotRun, String> {
    let mut node = dds::node(domain, "vinepilot_sim_robot")?;
    let e = ends(&mut node)?;
    let mount = mount_message(stamp_ns(robot.now()), robot.mount());
    let latched = dds::latched_qos();
    let t = dds::topic(&node, topics::TF_STATIC, "tf2_msgs/TFMessage", &latched)?;
    let tf_pub = node
        .create_publisher::<TfMessage>(&t, None)
        .map_err(err("tf_static"))?;
    tf_pub.publish(mount).map_err(err("tf_static"))?;
    // Discovery: the node's readers and writers found (wall time, before the first step).
    let (ends, me) = (&e, &node);
    let found = dds::discovered(
        Duration::from_secs_f64(LOCKSTEP_TIMEOUT_S),
        move || async move {
            ends.colour.wait_for_subscription(me).await;
            ends.odom.wait_for_subscription(me).await;
            ends.status.wait_for_publisher(me).await;
            ends.start.wait_for_service(me).await;
        },
    );
    if !found {
        // What was found, to tell a node that is not there from one half discovered.
        let p = crate::params::Params::default();
        let service = if dds::matched(e.start.wait_for_service(&node)) {
            "found"
        } else {
            "not found"
        };
        return Err(format!(
            "no vinepilot node found on DDS domain {domain} within {LOCKSTEP_TIMEOUT_S} s (is `vinepilot node` running with the same --domain-id?): readers of {} {}, of {} {}; writers of {} {}; the service {}/start {service}",
            p.colour_topic,
            e.colour.get_subscription_count(&node),
            p.odom_topic,
            e.odom.get_subscription_count(&node),
            p.status_topic,
            e.status.get_publisher_count(&node),
            p.operator_namespace,
        ));
    }
    // The node's own goal, task and action endpoints need the same discovery of this side.
    std::thread::sleep(Duration::from_secs(2));
    let mut seen = Seen::default();
    let mut run = RobotRun::default();
    let mut sent = Sent::default();
    publish_pose(&e, &robot.pose(), &mut sent)?;
    settle(&e, &mut seen, &sent, pace, stop, &mut run, None)?;
    press_start(&e, &mut seen, &sent, pace, stop, &mut run)?;
    let (_, max_steps) = robot.steps();
    let mut k = 0;
    while k < max_steps && !stop.load(Ordering::Relaxed) {
        let step_began = Wall::now();
        act(robot, &mut seen);
        let state = seen
            .status
            .as_ref()
            .and_then(|s| value(s, "state"))
            .unwrap_or("");
        if state == "EStopped" && robot.standing() {
            break;
        }
        if state == "RowComplete" {
            if !robot.next_aisle() {
                break;
            }
            k += 1;
            publish_pose(&e, &robot.pose(), &mut sent)?;
            settle(&e, &mut seen, &sent, pace, stop, &mut run, None)?;
            press_start(&e, &mut seen, &sent, pace, stop, &mut run)?;
            continue;
        }
        robot.advance();
        let s = robot.sense();
        if let Some(img) = &s.image {
            let cam = *robot.camera();
            let frame = publish_frame(&e, &s, img, &cam)?;
            sent.colour += 1;
            sent.depth += 1;
            settle(&e, &mut seen, &sent, pace, stop, &mut run, Some(&frame))?;
        }
        publish_pose(&e, &s, &mut sent)?;
        settle(&e, &mut seen, &sent, pace, stop, &mut run, None)?;
        let (m, t) = robot.progress();
        answer(&e, &mut seen, m, t)?;
        settle(&e, &mut seen, &sent, pace, stop, &mut run, None)?;
        k += 1;
        if pace == Pace::Realtime {
            let left = Duration::from_millis(100).saturating_sub(step_began.elapsed());
            std::thread::sleep(left);
        }
    }
    run.visits = robot.visits();
    run.goals = std::mem::take(&mut seen.goals);
    run.final_state = seen
        .status
        .as_ref()
        .and_then(|s| value(s, "state"))
        .unwrap_or("?")
        .to_string();
    run.sim_s = robot.now().as_micros() as f64 / 1e6;
    run.troubles = std::mem::take(&mut seen.troubles);
    Ok(run)
}

/// Acts on the goals and calls taken in, as the simulator acts on the navigator's commands;
/// each goal's kind comes from the status's `goal_log`.
fn act(robot: &mut SimRobot, seen: &mut Seen) {
    let Some(s) = &seen.status else { return };
    let Some(out) = num(s, "goals_out") else {
        return;
    };
    let log: Vec<char> = value(s, "goal_log").unwrap_or("").chars().collect();
    for i in seen.acted..seen.goals.len() {
        // Goal i (0-based) is number i + 1 of the node's `goals_out`.
        let back = (out as usize).saturating_sub(i + 1);
        let kind = log
            .len()
            .checked_sub(back + 1)
            .and_then(|j| log.get(j))
            .copied()
            .unwrap_or_else(|| {
                // More goals in one step than the log holds: walked to, without the
                // controller's trunk offset, and counted.
                seen.troubles.unknown_kinds += 1;
                'w'
            });
        let (pose, k) = seen.goals[i];
        let kind = if k == 's' { 's' } else { kind };
        seen.goals[i].1 = kind;
        match kind {
            's' => robot.stop(),
            k => {
                if let Err(why) = robot.go_to(pose, k == 't') {
                    seen.troubles.goals_refused += 1;
                    seen.troubles.last_refusal = Some(why);
                    robot.stop();
                }
            }
        }
    }
    seen.acted = seen.goals.len();
    if seen.task_pending.is_some() && !seen.task_started {
        let trunk = value(s, "task_trunk").and_then(|v| {
            let (x, y) = v.split_once(',')?;
            Some((x.parse().ok()?, y.parse().ok()?))
        });
        if trunk.is_none() {
            seen.troubles.task_trunks_unread += 1;
        }
        robot.start_task(trunk);
        seen.task_started = true;
    }
}

/// Presses `start` and waits for the node's answer.
fn press_start(
    e: &Ends,
    seen: &mut Seen,
    sent: &Sent,
    pace: Pace,
    stop: &AtomicBool,
    run: &mut RobotRun,
) -> Result<(), String> {
    let req = e
        .start
        .send_request(TriggerRequest::default())
        .map_err(err("start"))?;
    let began = Wall::now();
    loop {
        if let Some((id, r)) = e.start.receive_response().map_err(err("start reply"))?
            && id == req
        {
            if !r.success {
                return Err(format!("the node refused start: {}", r.message));
            }
            break;
        }
        if began.elapsed().as_secs_f64() > LOCKSTEP_TIMEOUT_S || stop.load(Ordering::Relaxed) {
            return Err(format!(
                "the node did not answer start within {LOCKSTEP_TIMEOUT_S} s"
            ));
        }
        take(e, seen)?;
        std::thread::sleep(Duration::from_micros(200));
    }
    settle(e, seen, sent, pace, stop, run, None)
}

/// Lockstep: waits until the node's status has taken in all `sent` and this side has every
/// goal and task call the node sent. A frame not taken in within [`REPUBLISH_S`] is sent
/// again.
fn settle(
    e: &Ends,
    seen: &mut Seen,
    sent: &Sent,
    pace: Pace,
    stop: &AtomicBool,
    run: &mut RobotRun,
    frame: Option<&(Image, Image, CameraInfo)>,
) -> Result<(), String> {
    let began = Wall::now();
    let mut last_send = Wall::now();
    loop {
        take(e, seen)?;
        if pace == Pace::Realtime {
            return Ok(());
        }
        if let Some(s) = &seen.status {
            // Equal, not at least: each side counts the same things (new stamps, every
            // answer), so a count ahead is a protocol fault that waits and is reported.
            let caught_up = num(s, "odom_in") == Some(sent.odom)
                && num(s, "colour_in") == Some(sent.colour)
                && num(s, "depth_in") == Some(sent.depth)
                && num(s, "outcomes_in") == Some(seen.answered)
                && num(s, "goals_out") == Some(seen.received)
                && num(s, "tasks_out") == Some(seen.tasks);
            if caught_up {
                return Ok(());
            }
        }
        if stop.load(Ordering::Relaxed) {
            return Err("stopped".into());
        }
        if let Some(f) = frame
            && last_send.elapsed().as_secs_f64() > REPUBLISH_S
        {
            send_frame(e, f)?;
            run.republished += 1;
            last_send = Wall::now();
        }
        if began.elapsed().as_secs_f64() > LOCKSTEP_TIMEOUT_S {
            let said = seen
                .status
                .as_ref()
                .map(|s| {
                    let n = |k| num(s, k).map_or("?".to_string(), |v| v.to_string());
                    format!(
                        "odom_in {} of {}, colour_in {} of {}, depth_in {} of {}, outcomes_in {} of {}, goals received {} of {}, task calls received {} of {}",
                        n("odom_in"),
                        sent.odom,
                        n("colour_in"),
                        sent.colour,
                        n("depth_in"),
                        sent.depth,
                        n("outcomes_in"),
                        seen.answered,
                        seen.received,
                        n("goals_out"),
                        seen.tasks,
                        n("tasks_out")
                    )
                })
                .unwrap_or_else(|| "no status at all".into());
            return Err(format!(
                "lockstep: the node did not catch up within {LOCKSTEP_TIMEOUT_S} s ({said})"
            ));
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}
