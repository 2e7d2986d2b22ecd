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
use crate::msgs::{
    DiagnosticArray, NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult, PoseStamped,
    TriggerRequest, TriggerResponse,
};
use crate::status::value;
use ros2_client::action::{ActionServerQosPolicies, GoalStatusEnum};
use ros2_client::{Node, ServiceMapping};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant as Wall};
use vinepilot_core::Pose2;
use vinepilot_hal::{MotionStatus, TaskStatus};
use vinepilot_rosbag::msgs::{CameraInfo, Image, Odometry, TfMessage, yaw_of};
use vinepilot_rosbag::topics;
use vinepilot_rosbag::write::{camera_info, header, mount_message, odometry_message, stamp_ns};
use vinepilot_sim::remote::{Sensed, SimRobot, Visits};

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
#[derive(Clone, Debug)]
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
}

struct Ends {
    colour: ros2_client::Publisher<Image>,
    depth: ros2_client::Publisher<Image>,
    info: ros2_client::Publisher<CameraInfo>,
    odom: ros2_client::Publisher<Odometry>,
    status: ros2_client::Subscription<DiagnosticArray>,
    goal: ros2_client::Subscription<PoseStamped>,
    action: ros2_client::action::ActionServer<
        NavigateToPoseGoal,
        NavigateToPoseResult,
        NavigateToPoseFeedback,
    >,
    task: ros2_client::Server<TriggerRequest, TriggerResponse>,
    start: ros2_client::Client<TriggerRequest, TriggerResponse>,
}

/// What the node said last, and what came from it.
#[derive(Default)]
struct Seen {
    status: Option<DiagnosticArray>,
    /// Goals received (topic messages, action goals and cancels), in order.
    goals: Vec<(Pose2, char)>,
    received: u64,
    tasks: u64,
    task_pending: Option<ros2_client::service::RmwRequestId>,
    /// The pending call's task was started.
    task_started: bool,
    /// Goals acted on.
    acted: usize,
    /// The action goal walked to, and its result request if one came.
    active: Option<(
        ros2_client::action::GoalId,
        Option<ros2_client::service::RmwRequestId>,
    )>,
    /// Results owed: goal, status.
    owed: Vec<(ros2_client::action::GoalId, GoalStatusEnum)>,
}

fn num(s: &DiagnosticArray, key: &str) -> u64 {
    value(s, key).and_then(|v| v.parse().ok()).unwrap_or(0)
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
    let wait = async {
        e.colour.wait_for_subscription(&node).await;
        e.odom.wait_for_subscription(&node).await;
        e.status.wait_for_publisher(&node).await;
        e.start.wait_for_service(&node).await;
    };
    let found = smol::block_on(smol::future::or(
        async {
            wait.await;
            true
        },
        async {
            smol::Timer::after(Duration::from_secs_f64(LOCKSTEP_TIMEOUT_S)).await;
            false
        },
    ));
    if !found {
        return Err(format!(
            "no vinepilot node found on DDS domain {domain} within {LOCKSTEP_TIMEOUT_S} s (is `vinepilot node` running with the same --domain-id?)"
        ));
    }
    // The node's own goal, task and action endpoints need the same discovery of this side.
    std::thread::sleep(Duration::from_secs(2));
    let mut seen = Seen::default();
    let mut run = RobotRun {
        visits: Visits::default(),
        goals: Vec::new(),
        final_state: String::new(),
        sim_s: 0.0,
        republished: 0,
    };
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
        answer(&e, &mut seen, m, t, &mut sent)?;
        settle(&e, &mut seen, &sent, pace, stop, &mut run, None)?;
        k += 1;
        if pace == Pace::Realtime {
            let left = Duration::from_millis(100).saturating_sub(step_began.elapsed());
            std::thread::sleep(left);
        }
    }
    run.visits = robot.visits();
    run.goals = seen.goals.clone();
    run.final_state = seen
        .status
        .as_ref()
        .and_then(|s| value(s, "state"))
        .unwrap_or("?")
        .to_string();
    run.sim_s = robot.now().as_micros() as f64 / 1e6;
    Ok(run)
}

/// What this side sent.
#[derive(Default)]
struct Sent {
    odom: u64,
    colour: u64,
    depth: u64,
    outcomes: u64,
}

fn ends(node: &mut Node) -> Result<Ends, String> {
    let out = dds::reliable_qos(5);
    let rel = dds::reliable_qos(50);
    let pubr = |node: &mut Node, t: &str, ty: &str, q: &ros2_client::QosProfile| {
        dds::topic(node, t, ty, q)
    };
    let t = pubr(node, topics::COLOUR, "sensor_msgs/Image", &out)?;
    let colour = node.create_publisher(&t, None).map_err(err("colour"))?;
    let t = pubr(node, topics::DEPTH, "sensor_msgs/Image", &out)?;
    let depth = node.create_publisher(&t, None).map_err(err("depth"))?;
    let t = pubr(node, topics::CAMERA_INFO, "sensor_msgs/CameraInfo", &out)?;
    let info = node
        .create_publisher(&t, None)
        .map_err(err("camera info"))?;
    let t = pubr(node, topics::ODOM, "nav_msgs/Odometry", &rel)?;
    let odom = node.create_publisher(&t, None).map_err(err("odometry"))?;
    let t = pubr(
        node,
        "/vinepilot/status",
        "diagnostic_msgs/DiagnosticArray",
        &dds::reliable_qos(10),
    )?;
    let status = node.create_subscription(&t, None).map_err(err("status"))?;
    let t = pubr(
        node,
        "/goal_pose",
        "geometry_msgs/PoseStamped",
        &dds::reliable_qos(10),
    )?;
    let goal = node.create_subscription(&t, None).map_err(err("goal"))?;
    let svc = dds::reliable_qos(10);
    let action = node
        .create_action_server::<NavigateToPoseGoal, NavigateToPoseResult, NavigateToPoseFeedback>(
            ServiceMapping::Enhanced,
            &dds::name("/navigate_to_pose")?,
            &dds::action_type("nav2_msgs/NavigateToPose"),
            ActionServerQosPolicies {
                goal_service: svc.clone(),
                result_service: svc.clone(),
                cancel_service: svc.clone(),
                feedback_publisher: dds::reliable_qos(1),
                status_publisher: dds::latched_qos(),
            },
        )
        .map_err(err("NavigateToPose server"))?;
    let task = node
        .create_server(
            ServiceMapping::Enhanced,
            &dds::name("/vinepilot/task")?,
            &dds::service_type("std_srvs/Trigger"),
            svc.clone(),
            svc.clone(),
        )
        .map_err(err("task service"))?;
    let start = node
        .create_client(
            ServiceMapping::Enhanced,
            &dds::name("/vinepilot/start")?,
            &dds::service_type("std_srvs/Trigger"),
            svc.clone(),
            svc,
        )
        .map_err(err("start service"))?;
    Ok(Ends {
        colour,
        depth,
        info,
        odom,
        status,
        goal,
        action,
        task,
        start,
    })
}

fn publish_pose(e: &Ends, s: &Sensed, sent: &mut Sent) -> Result<(), String> {
    e.odom
        .publish(odometry_message(stamp_ns(s.t), s.odom, s.twist))
        .map_err(err("odometry"))?;
    sent.odom += 1;
    Ok(())
}

/// The frame's three messages (info, depth, colour); returned to publish again if lost.
fn publish_frame(
    e: &Ends,
    s: &Sensed,
    img: &vinepilot_sim::render::Image,
    cam: &vinepilot_core::camera::Intrinsics,
) -> Result<(Image, Image, CameraInfo), String> {
    let ns = stamp_ns(s.t);
    let info = camera_info(
        vinepilot_rosbag::msgs::Time::from_nanos(ns),
        topics::CAMERA_FRAME,
        cam,
    );
    let depth = Image {
        header: header(ns, topics::CAMERA_FRAME),
        height: img.height,
        width: img.width,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: img.width * 4,
        data: img.depth.iter().flat_map(|d| d.to_le_bytes()).collect(),
    };
    let colour = Image {
        header: header(ns, topics::CAMERA_FRAME),
        height: img.height,
        width: img.width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: img.width * 3,
        data: img.rgb.clone(),
    };
    let frame = (colour, depth, info);
    send_frame(e, &frame)?;
    Ok(frame)
}

fn send_frame(e: &Ends, f: &(Image, Image, CameraInfo)) -> Result<(), String> {
    e.info.publish(f.2.clone()).map_err(err("camera info"))?;
    e.depth.publish(f.1.clone()).map_err(err("depth"))?;
    e.colour.publish(f.0.clone()).map_err(err("colour"))?;
    Ok(())
}

/// Takes in what the node sent: status, goals, cancels, task calls, result requests.
fn take(e: &Ends, seen: &mut Seen) -> Result<(), String> {
    while let Some((s, _)) = e.status.take().map_err(err("status"))? {
        seen.status = Some(s);
    }
    while let Some((g, _)) = e.goal.take().map_err(err("goal"))? {
        seen.received += 1;
        let p = &g.pose;
        seen.goals.push((
            Pose2::new(
                p.position.x as f32,
                p.position.y as f32,
                yaw_of(&p.orientation),
            ),
            '?',
        ));
    }
    while let Some((id, req)) = e.action.receive_goal().map_err(err("action goal"))? {
        e.action
            .send_goal_response(
                id,
                ros2_client::action::SendGoalResponse {
                    accepted: true,
                    stamp: ros2_client::builtin_interfaces::Time::ZERO,
                },
            )
            .map_err(err("action goal reply"))?;
        if let Some((old, _)) = seen.active.take() {
            seen.owed.push((old, GoalStatusEnum::Aborted));
        }
        seen.active = Some((req.goal_id, None));
        seen.received += 1;
        let p = &req.goal.pose.pose;
        seen.goals.push((
            Pose2::new(
                p.position.x as f32,
                p.position.y as f32,
                yaw_of(&p.orientation),
            ),
            '?',
        ));
    }
    // The node cancels only the goal it walks to, which is the active one here (the request's
    // goal is not readable through ros2-client's synchronous server).
    while let Some((id, _)) = e
        .action
        .receive_cancel_request()
        .map_err(err("action cancel"))?
    {
        if let Some((g, _)) = seen.active.take() {
            seen.owed.push((g, GoalStatusEnum::Canceled));
        }
        seen.received += 1;
        seen.goals
            .push((Pose2::new(f32::NAN, f32::NAN, f32::NAN), 's'));
        e.action
            .send_cancel_response(
                id,
                ros2_client::action_msgs::CancelGoalResponse {
                    return_code: ros2_client::action_msgs::CancelGoalResponseEnum::None,
                    goals_canceling: Vec::new(),
                },
            )
            .map_err(err("action cancel reply"))?;
    }
    while let Some((id, req)) = e
        .action
        .receive_result_request()
        .map_err(err("result request"))?
    {
        if let Some(a) = seen.active.as_mut().filter(|a| a.0 == req.goal_id) {
            a.1 = Some(id);
        } else {
            pending_results(e, seen, Some((req.goal_id, id)))?;
        }
    }
    while let Some((id, _)) = e.task.receive_request().map_err(err("task call"))? {
        seen.tasks += 1;
        seen.task_pending = Some(id);
        seen.task_started = false;
    }
    Ok(())
}

/// Answers the result requests of goals that ended (one just asked, or owed before).
fn pending_results(
    e: &Ends,
    seen: &mut Seen,
    asked: Option<(
        ros2_client::action::GoalId,
        ros2_client::service::RmwRequestId,
    )>,
) -> Result<(), String> {
    if let Some((goal, id)) = asked {
        let st = seen
            .owed
            .iter()
            .position(|o| o.0 == goal)
            .map(|i| seen.owed.remove(i).1)
            .unwrap_or(GoalStatusEnum::Aborted);
        e.action
            .send_result(
                id,
                ros2_client::action::GetResultResponse {
                    status: st,
                    result: NavigateToPoseResult::default(),
                },
            )
            .map_err(err("action result"))?;
    }
    Ok(())
}

/// Acts on the goals and calls taken in, as the simulator acts on the navigator's commands;
/// each goal's kind comes from the status's `goal_log`.
fn act(robot: &mut SimRobot, seen: &mut Seen) {
    let Some(s) = &seen.status else { return };
    let out = num(s, "goals_out");
    let log: Vec<char> = value(s, "goal_log").unwrap_or("").chars().collect();
    for i in seen.acted..seen.goals.len() {
        // Goal i (0-based) is number i + 1 of the node's `goals_out`.
        let back = (out as usize).saturating_sub(i + 1);
        let kind = log
            .len()
            .checked_sub(back + 1)
            .and_then(|j| log.get(j))
            .copied()
            .unwrap_or('w');
        let (pose, k) = seen.goals[i];
        let kind = if k == 's' { 's' } else { kind };
        seen.goals[i].1 = kind;
        match kind {
            's' => robot.stop(),
            k => {
                if robot.go_to(pose, k == 't').is_err() {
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
        robot.start_task(trunk);
        seen.task_started = true;
    }
}

/// The walking controller's and the arm's outcomes, answered to the node.
fn answer(
    e: &Ends,
    seen: &mut Seen,
    m: MotionStatus,
    t: TaskStatus,
    sent: &mut Sent,
) -> Result<(), String> {
    let ended = match m {
        MotionStatus::Reached => Some(GoalStatusEnum::Succeeded),
        MotionStatus::Failed => Some(GoalStatusEnum::Aborted),
        _ => None,
    };
    if let Some(st) = ended
        && let Some((goal, req)) = seen.active.take()
    {
        match req {
            Some(id) => e
                .action
                .send_result(
                    id,
                    ros2_client::action::GetResultResponse {
                        status: st,
                        result: NavigateToPoseResult::default(),
                    },
                )
                .map_err(err("action result"))?,
            None => seen.owed.push((goal, st)),
        }
        sent.outcomes += 1;
    }
    let done = match t {
        TaskStatus::Done => Some(true),
        TaskStatus::Failed => Some(false),
        _ => None,
    };
    if let Some(ok) = done
        && let Some(id) = seen.task_pending.take()
    {
        e.task
            .send_response(
                id,
                TriggerResponse {
                    success: ok,
                    message: if ok { "done" } else { "failed" }.into(),
                },
            )
            .map_err(err("task reply"))?;
        sent.outcomes += 1;
    }
    Ok(())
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
            let caught_up = num(s, "odom_in") >= sent.odom
                && num(s, "colour_in") >= sent.colour
                && num(s, "depth_in") >= sent.depth
                && num(s, "outcomes_in") >= sent.outcomes
                && seen.received == num(s, "goals_out")
                && seen.tasks == num(s, "tasks_out");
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
                    format!(
                        "odom_in {} of {}, colour_in {} of {}, depth_in {} of {}, outcomes_in {} of {}, goals {} of {}, tasks {} of {}",
                        num(s, "odom_in"),
                        sent.odom,
                        num(s, "colour_in"),
                        sent.colour,
                        num(s, "depth_in"),
                        sent.depth,
                        num(s, "outcomes_in"),
                        sent.outcomes,
                        seen.received,
                        num(s, "goals_out"),
                        seen.tasks,
                        num(s, "tasks_out")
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
