//! The node's outgoing side ([`crate::node`]): the brain's decisions sent (goals on the goal
//! topic or as `NavigateToPose` goals, stops, the arm's task calls), and what comes back
//! from them (task replies, Nav2's acceptances and results) handed to the brain with the
//! number of the goal or call they answer, so a late answer is told from a current one.

use crate::brain::{Brain, Out};
use crate::dds::err;
use crate::msgs::{
    NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult, PoseStamped, TriggerRequest,
    TriggerResponse,
};
use crate::params::Params;
use crate::status;
use ros2_client::action::GoalStatusEnum;
use std::collections::BTreeMap;
use std::time::Duration;
use vinepilot_core::Pose2;
use vinepilot_rosbag::write::header;

/// Calls in flight kept at most of each kind (task calls, Nav2 goals waiting for acceptance,
/// Nav2 results asked for); beyond, the oldest is abandoned and counted.
pub const MAX_CALLS: usize = 64;

/// The node's outgoing side and the calls in flight.
pub(crate) struct Io<'p> {
    pub(crate) p: &'p Params,
    pub(crate) goal_pub: ros2_client::Publisher<PoseStamped>,
    pub(crate) task: ros2_client::Client<TriggerRequest, TriggerResponse>,
    pub(crate) nav2: Option<
        ros2_client::action::ActionClient<
            NavigateToPoseGoal,
            NavigateToPoseResult,
            NavigateToPoseFeedback,
        >,
    >,
    /// Task calls in flight: request → call number.
    pub(crate) tasks: BTreeMap<ros2_client::service::RmwRequestId, u64>,
    /// Nav2 goals waiting for acceptance: request, goal id, goal number.
    pub(crate) goal_reqs: Vec<(
        ros2_client::service::RmwRequestId,
        ros2_client::action::GoalId,
        u64,
    )>,
    /// Nav2 results asked for: request, goal number.
    pub(crate) results: Vec<(
        ros2_client::service::RmwRequestId,
        u64,
        ros2_client::action::GoalId,
    )>,
    /// The Nav2 goal walked to.
    pub(crate) active: Option<ros2_client::action::GoalId>,
    /// The goals sent, for the markers (the last 64).
    pub(crate) goals: Vec<Pose2>,
}

impl Io<'_> {
    fn stamped(&self, brain: &Brain, pose: Pose2) -> PoseStamped {
        PoseStamped {
            header: header(brain.stamp_ns(), &self.p.odom_frame),
            pose: status::pose_msg(pose, 0.0),
        }
    }

    /// Sends what the brain decided.
    pub(crate) fn send(&mut self, brain: &mut Brain) -> Result<(), String> {
        let outs: Vec<Out> = brain.drain().collect();
        for o in outs {
            match o {
                Out::Goal(g, n) => {
                    self.goals.push(g.pose);
                    if self.goals.len() > 64 {
                        self.goals.remove(0);
                    }
                    let msg = self.stamped(brain, g.pose);
                    match &self.nav2 {
                        None => self.goal_pub.publish(msg).map_err(err("goal"))?,
                        Some(a) => {
                            let (req, id) = a
                                .send_goal(NavigateToPoseGoal {
                                    pose: msg,
                                    behavior_tree: String::new(),
                                })
                                .map_err(err("NavigateToPose goal"))?;
                            self.goal_reqs.push((req, id, n));
                            self.active = Some(id);
                            if self.goal_reqs.len() > MAX_CALLS {
                                self.goal_reqs.remove(0);
                                brain.counts.calls_abandoned += 1;
                            }
                        }
                    }
                }
                Out::Stop { at } => match &self.nav2 {
                    None => self
                        .goal_pub
                        .publish(self.stamped(brain, at))
                        .map_err(err("stop goal"))?,
                    Some(a) => {
                        if let Some(id) = self.active.take() {
                            a.cancel_goal(id).map_err(err("NavigateToPose cancel"))?;
                        }
                    }
                },
                Out::CallTask(n) => {
                    let req = self
                        .task
                        .send_request(TriggerRequest::default())
                        .map_err(err("task call"))?;
                    self.tasks.insert(req, n);
                    while self.tasks.len() > MAX_CALLS {
                        self.tasks.pop_first();
                        brain.counts.calls_abandoned += 1;
                    }
                }
                Out::AbortTask => self.tasks.clear(),
            }
        }
        Ok(())
    }

    /// Task replies and Nav2 answers; `true` if any came.
    pub(crate) fn replies(&mut self, brain: &mut Brain) -> Result<bool, String> {
        let mut any = false;
        while let Some((id, r)) = self.task.receive_response().map_err(err("task reply"))? {
            any = true;
            brain.counts.outcomes_in += 1;
            match self.tasks.remove(&id) {
                Some(seq) => brain.task_reply(seq, r.success),
                None => brain.counts.stale_outcomes += 1,
            }
        }
        let Some(a) = &self.nav2 else { return Ok(any) };
        let mut k = 0;
        while k < self.goal_reqs.len() {
            let (req, id, seq) = self.goal_reqs[k];
            match a
                .receive_goal_response(req)
                .map_err(err("NavigateToPose goal reply"))?
            {
                None => k += 1,
                Some(r) => {
                    any = true;
                    self.goal_reqs.remove(k);
                    if r.accepted {
                        let rr = a
                            .request_result(id)
                            .map_err(err("NavigateToPose result request"))?;
                        self.results.push((rr, seq, id));
                        if self.results.len() > MAX_CALLS {
                            self.results.remove(0);
                            brain.counts.calls_abandoned += 1;
                        }
                    } else {
                        if self.active == Some(id) {
                            self.active = None;
                        }
                        brain.goal_outcome(seq, false);
                    }
                }
            }
        }
        let mut k = 0;
        while k < self.results.len() {
            let (rr, seq, id) = self.results[k];
            match a.receive_result(rr).map_err(err("NavigateToPose result"))? {
                None => k += 1,
                Some((st, _)) => {
                    any = true;
                    brain.counts.outcomes_in += 1;
                    self.results.remove(k);
                    if self.active == Some(id) {
                        self.active = None;
                    }
                    // A goal cancelled by someone else (RViz, Nav2) failed; one the node
                    // cancelled or replaced is no longer current, and the brain says so.
                    brain.goal_outcome(seq, st == GoalStatusEnum::Succeeded);
                }
            }
        }
        Ok(any)
    }

    /// At shutdown: the robot is told to stand (a goal where it stands, or the Nav2 goal
    /// cancelled).
    pub(crate) fn shutdown(&mut self, brain: &mut Brain) -> Result<(), String> {
        match (&self.nav2, brain.pose()) {
            (None, Some(at)) => self
                .goal_pub
                .publish(self.stamped(brain, at))
                .map_err(err("stop goal at shutdown"))?,
            (Some(a), _) => {
                if let Some(id) = self.active.take() {
                    a.cancel_goal(id)
                        .map_err(err("NavigateToPose cancel at shutdown"))?;
                }
            }
            (None, None) => {}
        }
        // Give the last messages time to leave before the participant goes.
        std::thread::sleep(Duration::from_millis(500));
        Ok(())
    }
}
