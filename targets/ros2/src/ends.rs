//! sim-robot's DDS side ([`crate::robot`]): its endpoints on the node's default names (the
//! RealSense wrapper's camera topics, `/odom`, `/goal_pose`, the `NavigateToPose` server, the
//! arm's task service and the operator's `start`), what it publishes each step, and what it
//! takes in from the node ([`Seen`]): the status, goals, cancels, result requests and task
//! calls, and the answers it owes (goal results and task replies).

use crate::dds::{self, err};
use crate::msgs::{
    DiagnosticArray, NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult, PoseStamped,
    TriggerRequest, TriggerResponse,
};
use crate::params::Params;
use crate::status::value;
use ros2_client::Node;
use ros2_client::action::{ActionServerQosPolicies, GoalStatusEnum};
use vinepilot_core::Pose2;
use vinepilot_hal::{MotionStatus, TaskStatus};
use vinepilot_rosbag::msgs::{CameraInfo, Image, Odometry, yaw_of};
use vinepilot_rosbag::write::{frame_messages, odometry_message, stamp_ns};
use vinepilot_sim::remote::Sensed;

/// The endpoints.
pub(crate) struct Ends {
    pub(crate) colour: ros2_client::Publisher<Image>,
    pub(crate) depth: ros2_client::Publisher<Image>,
    pub(crate) info: ros2_client::Publisher<CameraInfo>,
    pub(crate) odom: ros2_client::Publisher<Odometry>,
    pub(crate) status: ros2_client::Subscription<DiagnosticArray>,
    pub(crate) goal: ros2_client::Subscription<PoseStamped>,
    pub(crate) action: ros2_client::action::ActionServer<
        NavigateToPoseGoal,
        NavigateToPoseResult,
        NavigateToPoseFeedback,
    >,
    pub(crate) task: ros2_client::Server<TriggerRequest, TriggerResponse>,
    pub(crate) start: ros2_client::Client<TriggerRequest, TriggerResponse>,
}

/// What the node said last, and what came from it.
#[derive(Default)]
pub(crate) struct Seen {
    pub(crate) status: Option<DiagnosticArray>,
    /// Goals received (topic messages, action goals and cancels), in order.
    pub(crate) goals: Vec<(Pose2, char)>,
    pub(crate) received: u64,
    pub(crate) tasks: u64,
    pub(crate) task_pending: Option<ros2_client::service::RmwRequestId>,
    /// The pending call's task was started.
    pub(crate) task_started: bool,
    /// Goals acted on.
    pub(crate) acted: usize,
    /// The action goal walked to, and its result request if one came.
    pub(crate) active: Option<(
        ros2_client::action::GoalId,
        Option<ros2_client::service::RmwRequestId>,
    )>,
    /// Results owed: goal, status.
    pub(crate) owed: Vec<(ros2_client::action::GoalId, GoalStatusEnum)>,
    /// Task replies and action results sent (the node's `outcomes_in` counts them in).
    pub(crate) answered: u64,
    /// What could not be acted on as the node meant it.
    pub(crate) troubles: Troubles,
}

/// What sim-robot could not act on as the node meant it, counted (in [`Seen`] while it runs,
/// then in its [`crate::robot::RobotRun`]).
#[derive(Clone, Debug, Default)]
pub struct Troubles {
    /// Goals whose kind the status's goal log no longer held (walked to as walks ahead).
    pub unknown_kinds: u64,
    /// Goals the walking model refused (the robot stood instead).
    pub goals_refused: u64,
    /// The last refusal's reason.
    pub last_refusal: Option<String>,
    /// Task calls whose `task_trunk` the status lacked or did not hold as `x,y` metres (the
    /// task was scored without a trunk position).
    pub task_trunks_unread: u64,
}

/// The status's number `key` (`None`: missing or not a number, which lockstep never takes
/// for caught up).
pub(crate) fn num(s: &DiagnosticArray, key: &str) -> Option<u64> {
    value(s, key).and_then(|v| v.parse().ok())
}

/// What this side sent.
#[derive(Default)]
pub(crate) struct Sent {
    pub(crate) odom: u64,
    pub(crate) colour: u64,
    pub(crate) depth: u64,
}

/// The endpoints, on the node's default names ([`Params::default`]), with the node's QoS.
pub(crate) fn ends(node: &mut Node) -> Result<Ends, String> {
    let p = Params::default();
    let out = dds::reliable_qos(5);
    let rel = dds::reliable_qos(50);
    let t = dds::topic(node, &p.colour_topic, "sensor_msgs/Image", &out)?;
    let colour = node.create_publisher(&t, None).map_err(err("colour"))?;
    let t = dds::topic(node, &p.depth_topic, "sensor_msgs/Image", &out)?;
    let depth = node.create_publisher(&t, None).map_err(err("depth"))?;
    let t = dds::topic(node, &p.camera_info_topic, "sensor_msgs/CameraInfo", &out)?;
    let info = node
        .create_publisher(&t, None)
        .map_err(err("camera info"))?;
    let t = dds::topic(node, &p.odom_topic, "nav_msgs/Odometry", &rel)?;
    let odom = node.create_publisher(&t, None).map_err(err("odometry"))?;
    let q = dds::reliable_qos(10);
    let t = dds::topic(node, &p.status_topic, "diagnostic_msgs/DiagnosticArray", &q)?;
    let status = node.create_subscription(&t, None).map_err(err("status"))?;
    let t = dds::topic(node, &p.goal_topic, "geometry_msgs/PoseStamped", &q)?;
    let goal = node.create_subscription(&t, None).map_err(err("goal"))?;
    let svc = dds::reliable_qos(10);
    let action = node
        .create_action_server::<NavigateToPoseGoal, NavigateToPoseResult, NavigateToPoseFeedback>(
            p.service_mapping.dds(),
            &dds::name(&p.nav2_action)?,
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
            p.service_mapping.dds(),
            &dds::name(&p.task_service)?,
            &dds::service_type("std_srvs/Trigger"),
            svc.clone(),
            svc.clone(),
        )
        .map_err(err("task service"))?;
    let start = node
        .create_client(
            p.service_mapping.dds(),
            &dds::name(&format!("{}/start", p.operator_namespace))?,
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

pub(crate) fn publish_pose(e: &Ends, s: &Sensed, sent: &mut Sent) -> Result<(), String> {
    e.odom
        .publish(odometry_message(stamp_ns(s.t), s.odom, s.twist))
        .map_err(err("odometry"))?;
    sent.odom += 1;
    Ok(())
}

/// The frame's three messages (info, depth, colour); returned to publish again if lost.
pub(crate) fn publish_frame(
    e: &Ends,
    s: &Sensed,
    img: &vinepilot_sim::render::Image,
    cam: &vinepilot_core::camera::Intrinsics,
) -> Result<(Image, Image, CameraInfo), String> {
    let frame = frame_messages(stamp_ns(s.t), img, cam);
    send_frame(e, &frame)?;
    Ok(frame)
}

pub(crate) fn send_frame(e: &Ends, f: &(Image, Image, CameraInfo)) -> Result<(), String> {
    e.info.publish(f.2.clone()).map_err(err("camera info"))?;
    e.depth.publish(f.1.clone()).map_err(err("depth"))?;
    e.colour.publish(f.0.clone()).map_err(err("colour"))?;
    Ok(())
}

/// Takes in what the node sent: status, goals, cancels, task calls, result requests.
pub(crate) fn take(e: &Ends, seen: &mut Seen) -> Result<(), String> {
    while let Some((s, _)) = e.status.take().map_err(err("status"))? {
        seen.status = Some(s);
    }
    while let Some((g, _)) = e.goal.take().map_err(err("goal"))? {
        seen.received += 1;
        seen.goals.push((pose_of(&g), '?'));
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
        // A new goal replaces the one walked to, as Nav2 preempts: that one is aborted.
        if let Some(old) = seen.active.take() {
            end_goal(e, seen, old, GoalStatusEnum::Aborted)?;
        }
        seen.active = Some((req.goal_id, None));
        seen.received += 1;
        seen.goals.push((pose_of(&req.goal.pose), '?'));
    }
    // The node cancels only the goal it walks to, which is the active one here (the request's
    // goal is not readable through ros2-client's synchronous server).
    while let Some((id, _)) = e
        .action
        .receive_cancel_request()
        .map_err(err("action cancel"))?
    {
        if let Some(old) = seen.active.take() {
            end_goal(e, seen, old, GoalStatusEnum::Canceled)?;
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
            pending_results(e, seen, (req.goal_id, id))?;
        }
    }
    while let Some((id, _)) = e.task.receive_request().map_err(err("task call"))? {
        seen.tasks += 1;
        seen.task_pending = Some(id);
        seen.task_started = false;
    }
    Ok(())
}

/// The goal's pose in `odom`.
fn pose_of(g: &PoseStamped) -> Pose2 {
    let p = &g.pose;
    Pose2::new(
        p.position.x as f32,
        p.position.y as f32,
        yaw_of(&p.orientation),
    )
}

/// Sends the result `st` of the action goal `id`, answering its result request `req`.
fn send_result(
    e: &Ends,
    seen: &mut Seen,
    req: ros2_client::service::RmwRequestId,
    st: GoalStatusEnum,
) -> Result<(), String> {
    e.action
        .send_result(
            req,
            ros2_client::action::GetResultResponse {
                status: st,
                result: NavigateToPoseResult::default(),
            },
        )
        .map_err(err("action result"))?;
    seen.answered += 1;
    Ok(())
}

/// An action goal ended with `st`: its result goes now if it was asked for, else it is owed
/// until the request comes.
fn end_goal(
    e: &Ends,
    seen: &mut Seen,
    (goal, req): (
        ros2_client::action::GoalId,
        Option<ros2_client::service::RmwRequestId>,
    ),
    st: GoalStatusEnum,
) -> Result<(), String> {
    match req {
        Some(id) => send_result(e, seen, id, st),
        None => {
            seen.owed.push((goal, st));
            Ok(())
        }
    }
}

/// Answers a result request for a goal that is not the one walked to: its owed result, or
/// aborted if it is unknown.
fn pending_results(
    e: &Ends,
    seen: &mut Seen,
    (goal, id): (
        ros2_client::action::GoalId,
        ros2_client::service::RmwRequestId,
    ),
) -> Result<(), String> {
    let st = seen
        .owed
        .iter()
        .position(|o| o.0 == goal)
        .map(|i| seen.owed.remove(i).1)
        .unwrap_or(GoalStatusEnum::Aborted);
    send_result(e, seen, id, st)
}

/// The walking controller's and the arm's outcomes, answered to the node.
pub(crate) fn answer(
    e: &Ends,
    seen: &mut Seen,
    m: MotionStatus,
    t: TaskStatus,
) -> Result<(), String> {
    let ended = match m {
        MotionStatus::Reached => Some(GoalStatusEnum::Succeeded),
        MotionStatus::Failed => Some(GoalStatusEnum::Aborted),
        _ => None,
    };
    if let Some(st) = ended
        && let Some(active) = seen.active.take()
    {
        end_goal(e, seen, active, st)?;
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
        seen.answered += 1;
    }
    Ok(())
}
