//! One trial of the simulator (DESIGN.md, "Simulator"): a seeded, deterministic, faster-than-real-time vineyard that drives the real
//! [`Navigator`] through the hal traits in lockstep.
//!
//! One trial: build the world (`world`), put the robot (`robot`) at the start of the first
//! aisle and press `Start`; then every 100 ms of simulated time: move the robot toward its goal
//! (walking model with arrival error; odometry with drift, `Locomotion`), feed the pose, feed a
//! camera frame when one is due (`detector`), report goal and task progress, and fire the faults
//! that are due (the pose event drives the navigator's timeouts, as a `Tick` would). The commands the navigator returns drive the walking model and the
//! tool. When a row is complete and aisles remain, the operator walks the robot round the
//! headland into the next aisle and presses `Start` again. The trial ends in `RowComplete` after
//! the last aisle, in `EStopped`, or at `max_time_s`. Everything random comes from the trial's
//! seed, so a trial is a pure function of (scenario, configuration, seed).

use crate::detector::{Detector, Oracle};
use crate::pose::{SimPose, odom_to_world};
use crate::rendered::MakeDetector;
use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::scenario::{DetectorKind, FaultKind, Scenario};
use crate::score::{self, GoalRecord, Trial, nearest_target, note_trunks};
use crate::walker::{Tool, Walker};
use crate::world::Truth;
use vinepilot_core::cluster::{SkipReason, Visit};
use vinepilot_core::mission::{Command, Event, Reason, StateId};
use vinepilot_core::{Config, Duration, Instant, Navigator};
use vinepilot_hal::{Locomotion, MotionStatus, TaskStatus, TaskTool};

/// The simulator's control period, milliseconds (10 Hz: the navigator's control rate).
pub const STEP_MS: u64 = 100;

/// Where a trial's events and the navigator's answers can be recorded (the host's `.vplog`
/// recorder).
pub trait EventSink {
    /// The navigator is fed `event` at `now`.
    fn event(&mut self, now: Instant, event: &Event<'_>);
    /// It answered the last event with `cmds`.
    fn commands(&mut self, cmds: &[Command]);
}

/// The navigator as the trial drives it: every event is also handed to the recorder, if any.
struct Fed<'r> {
    nav: Navigator,
    rec: Option<&'r mut dyn EventSink>,
}

impl Fed<'_> {
    fn step(&mut self, now: Instant, event: &Event<'_>) -> &[Command] {
        let Self { nav, rec } = self;
        let rec = rec.as_deref_mut();
        match rec {
            None => nav.step(now, event),
            Some(r) => {
                r.event(now, event);
                let cmds = nav.step(now, event);
                r.commands(cmds);
                cmds
            }
        }
    }
}

impl std::ops::Deref for Fed<'_> {
    type Target = Navigator;
    fn deref(&self) -> &Navigator {
        &self.nav
    }
}

/// Runs one trial of `scenario` with `cfg` (the model's offset `d` already applied) and
/// `seed`; `make` builds the `render` detector's trunk detector (`None`: the scenario must use
/// the oracle).
pub fn run_trial(
    scenario: &Scenario,
    cfg: &Config,
    seed: u64,
    make: Option<MakeDetector<'_>>,
) -> Result<Trial, String> {
    run_trial_recorded(scenario, cfg, seed, make, None)
}

/// [`run_trial`], also recording every event the navigator is fed into `rec` (a `.vplog`).
pub fn run_trial_recorded(
    scenario: &Scenario,
    cfg: &Config,
    seed: u64,
    make: Option<MakeDetector<'_>>,
    rec: Option<&mut dyn EventSink>,
) -> Result<Trial, String> {
    let mut rng = Rng::new(seed);
    let truth = Truth::build(&scenario.world, &mut rng.fork());
    let mut model = RobotModel::of(scenario.robot);
    if let Some(h) = scenario.odometry.heading_drift_rad_per_m {
        model.drift_yaw_per_m = h;
    }
    if let Some(k) = scenario.odometry.scale_drift {
        model.drift_scale = k;
    }
    let mut nav = Fed {
        nav: Navigator::new(*cfg)
            .expect("the simulator's configuration is validated before trials run"),
        rec,
    };
    let mut walker = Walker::new(truth.aisles[0].start, model, &mut rng);
    let mut tool = Tool {
        running: None,
        duration: Duration::from_micros((scenario.task.duration_s * 1e6) as u64),
        failing: 0,
        now: Instant::ZERO,
    };
    let (mut oracle, mut rendered) = (None, None);
    let detector: &mut dyn Detector = match scenario.camera.detector {
        DetectorKind::Oracle => {
            oracle.insert(Oracle::new(&truth, &scenario.camera, &model, &cfg.depth))
        }
        DetectorKind::Render => {
            let make = make.ok_or_else(|| {
                format!(
                    "scenario {} uses the render detector, which needs a trunk detector (the vinepilot binary gives it the shipped model)",
                    scenario.name
                )
            })?;
            rendered.insert(crate::rendered::Rendered::new(
                &truth,
                &scenario.camera,
                &model,
                &cfg.depth,
                seed,
                make,
            )?)
        }
    };
    let gate = cfg.cluster.gate_radius_m as f64;
    let offset_d = cfg.waypoint.offset_d_m as f64;
    let frame_every = ((1000.0 / scenario.camera.frame_hz) as u64 / STEP_MS).max(1);
    let max_steps = (scenario.max_time_s * 1000.0) as u64 / STEP_MS;

    let mut out = Trial {
        truth: truth.clone(),
        goals: Vec::new(),
        vines: Vec::new(),
        false_waypoints: 0,
        final_state: StateId::Idle,
        faults: Vec::new(),
        reasons: Vec::new(),
        path_true: Vec::new(),
        path_odom: Vec::new(),
        observations: Vec::new(),
        trunks: Vec::new(),
        row: None,
        sim_s: 0.0,
        last_status: None,
        stopped: false,
        render: None,
        navigator: Default::default(),
        correction: Default::default(),
    };
    let mut goal_of: std::collections::BTreeMap<u32, GoalRecord> = Default::default();
    let mut arrival: std::collections::BTreeMap<u32, f64> = Default::default();
    // What became of the trunks: the tasks the navigator marked done, the skips it reported,
    // and every confirmed trunk as last seen (world position, spread), since trunks retire
    // from the table as the robot walks on.
    let mut visited: std::collections::BTreeSet<u32> = Default::default();
    let mut skipped: std::collections::BTreeMap<u32, SkipReason> = Default::default();
    let mut seen: std::collections::BTreeMap<u32, (f64, f64, f64)> = Default::default();
    // How each aisle's row ended, in order (RowDone or NoRowFound).
    let mut row_ends: Vec<Reason> = Vec::new();
    let mut pending_faults: Vec<_> = scenario.faults.clone();
    pending_faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let mut blind_until = 0.0f64;
    let mut aisle = 0usize;
    let mut cmds: Vec<Command> = Vec::new();

    let mut t = Instant::ZERO;
    cmds.extend_from_slice(nav.step(t, &Event::Pose(walker.odom_pose())));
    cmds.extend_from_slice(nav.step(t, &Event::Start));
    // What the robot's hal answered with an error, as the navigator's events (fed after the
    // commands of the step are acted on): a goal the locomotion refused fails, a task the tool
    // refused fails. None is dropped.
    let mut refused: Vec<Event<'static>> = Vec::new();
    for k in 0..max_steps {
        // Act on what the navigator said.
        for c in cmds.drain(..) {
            match c {
                Command::GoTo(g) => {
                    if let Some(id) = g.trunk {
                        let w = odom_to_world(
                            (g.pose.x as f64, g.pose.y as f64),
                            walker.truth,
                            walker.odom,
                        );
                        let yaw = g.pose.yaw as f64 + (walker.truth.yaw_rad - walker.odom.yaw_rad);
                        // Which real vine does the goal's trunk stand for?
                        let trunk = nav
                            .table()
                            .get(id)
                            .map(|t| nav.correction().to_odom(t.position()))
                            .unwrap_or_default();
                        let tw = odom_to_world(
                            (trunk.x as f64, trunk.y as f64),
                            walker.truth,
                            walker.odom,
                        );
                        let vine = nearest_target(&truth, tw, gate);
                        goal_of.entry(id.0).or_insert(GoalRecord {
                            trunk: id.0,
                            goal: SimPose::new(w.0, w.1, yaw),
                            vine,
                        });
                    }
                    if let Err(e) = walker.go_to(&g) {
                        out.reasons.push(format!("locomotion refused a goal: {e}"));
                        refused.push(Event::GoalFailed);
                    }
                }
                Command::Stop => {
                    if let Err(e) = walker.stop() {
                        out.reasons.push(format!("locomotion refused to stop: {e}"));
                    }
                }
                Command::StartTask(id) => {
                    if let Some(r) = goal_of.get(&id.0)
                        && let Some(v) = r.vine
                    {
                        let ideal = truth.ideal_goal(&truth.things[v], offset_d);
                        arrival.entry(id.0).or_insert(
                            (walker.truth.x_m - ideal.x_m).hypot(walker.truth.y_m - ideal.y_m),
                        );
                    }
                    if let Err(e) = tool.start(id) {
                        out.reasons.push(format!("the tool refused a task: {e}"));
                        refused.push(Event::TaskFailed);
                    }
                }
                Command::AbortTask => {
                    if let Err(e) = tool.abort() {
                        out.reasons.push(format!("the tool refused to abort: {e}"));
                    }
                }
                Command::Scan => {}
                Command::Status(s) => {
                    out.last_status = Some(s);
                    if let Some(r) = s.reason {
                        out.reasons.push(describe(r));
                        if let Reason::Skipped { trunk, why } = r {
                            skipped.insert(trunk.0, why);
                        }
                        if matches!(r, Reason::RowDone | Reason::NoRowFound) {
                            row_ends.push(r);
                        }
                    }
                }
            }
        }
        for e in refused.drain(..) {
            cmds.extend_from_slice(nav.step(t, &e));
        }
        let state = nav.state();
        if state == StateId::EStopped && walker.status == MotionStatus::Idle {
            break;
        }
        if state == StateId::RowComplete {
            aisle += 1;
            if aisle >= truth.aisles.len() {
                break;
            }
            // The operator walks the robot round the headland into the next aisle.
            let a = truth.aisles[aisle];
            let (dx, dy, dyaw) = (
                a.start.x_m - walker.truth.x_m,
                a.start.y_m - walker.truth.y_m,
                a.start.yaw_rad - walker.truth.yaw_rad,
            );
            let d = walker.odom.yaw_rad - walker.truth.yaw_rad;
            let (c, s) = (d.cos(), d.sin());
            walker.truth = a.start;
            walker.odom = SimPose::new(
                walker.odom.x_m + c * dx - s * dy,
                walker.odom.y_m + s * dx + c * dy,
                walker.odom.yaw_rad + dyaw,
            );
            t = t + Duration::from_secs(20);
            cmds.extend_from_slice(nav.step(t, &Event::Pose(walker.odom_pose())));
            cmds.extend_from_slice(nav.step(t, &Event::Start));
            continue;
        }

        t = t + Duration::from_millis(STEP_MS);
        tool.now = t;
        let secs = t.as_micros() as f64 / 1e6;
        walker.update(STEP_MS as f64 / 1000.0);

        // Faults that are due.
        while pending_faults.first().is_some_and(|f| f.at_s <= secs) {
            let f = pending_faults.remove(0);
            out.faults.push((f.kind, secs));
            match f.kind {
                FaultKind::CameraLoss => blind_until = secs + f.duration(),
                FaultKind::GoalFailure => walker.failing += f.count,
                FaultKind::TaskFailure => tool.failing += f.count,
                FaultKind::OdometryJump => walker.jump(0.0, f.jump_m),
                FaultKind::Slip => walker.start_slip(
                    (f.dx_m, f.dy_m, f.dyaw_rad),
                    (f.duration() * 1000.0 / STEP_MS as f64).round() as u32,
                ),
                FaultKind::Estop => cmds.extend_from_slice(nav.step(t, &Event::EStop)),
            }
        }
        walker.slip_step();
        detector.set_blind(secs < blind_until);

        cmds.extend_from_slice(nav.step(t, &Event::Pose(walker.odom_pose())));
        if k % frame_every == 0 {
            let frame = detector.frame(t, walker.truth, walker.odom_pose(), &mut rng);
            if k % (frame_every * 5) == 0 {
                out.observations.extend(
                    frame
                        .observations
                        .iter()
                        .map(|o| (o.position.x as f64, o.position.y as f64)),
                );
            }
            cmds.extend_from_slice(nav.step(
                t,
                &Event::Observations {
                    batch: &frame.observations,
                    depth_ok: frame.depth_ok,
                },
            ));
        }
        // The hal's progress reports become the navigator's events; a report that fails is the
        // goal's (or the task's) failure, with a reason, never dropped.
        match walker.status() {
            Ok(MotionStatus::Reached) => cmds.extend_from_slice(nav.step(t, &Event::GoalReached)),
            Ok(MotionStatus::Failed) => cmds.extend_from_slice(nav.step(t, &Event::GoalFailed)),
            Ok(MotionStatus::Idle | MotionStatus::Moving) => {}
            Err(e) => {
                out.reasons.push(format!("locomotion status failed: {e}"));
                cmds.extend_from_slice(nav.step(t, &Event::GoalFailed));
            }
        }
        let task = tool.running.map(|(id, _)| id);
        match tool.status() {
            Ok(TaskStatus::Done) => {
                cmds.extend_from_slice(nav.step(t, &Event::TaskDone));
                // The trunk is at the robot, so still in the table: did the navigator take it?
                if let Some(id) = task
                    && nav.table().get(id).map(|t| t.visit()) == Some(Visit::Visited)
                {
                    visited.insert(id.0);
                }
            }
            Ok(TaskStatus::Failed) => cmds.extend_from_slice(nav.step(t, &Event::TaskFailed)),
            Ok(TaskStatus::Idle | TaskStatus::Running) => {}
            Err(e) => {
                out.reasons.push(format!("tool status failed: {e}"));
                cmds.extend_from_slice(nav.step(t, &Event::TaskFailed));
            }
        }
        // Every control step already fed a pose, which runs the failsafe arbiter as a tick does;
        // a separate Tick would add nothing.
        if k % (500 / STEP_MS) == 0 {
            out.path_true.push(walker.truth.xy());
            out.path_odom.push(walker.odom.xy());
            note_trunks(&nav, &walker, &mut seen);
        }
    }
    note_trunks(&nav, &walker, &mut seen);
    out.sim_s = t.as_micros() as f64 / 1e6;
    out.stopped = walker.target.is_none() && tool.running.is_none();
    out.final_state = nav.state();
    out.render = rendered.as_ref().map(|r| r.stats);
    out.navigator = nav.stats();
    out.correction = *nav.correction().stats();

    score::score(
        &score::Records {
            goal_of: &goal_of,
            arrival: &arrival,
            visited: &visited,
            skipped: &skipped,
            seen: &seen,
            row_ends: &row_ends,
        },
        &truth,
        &nav,
        &walker,
        (gate, offset_d),
        &mut out,
    );
    Ok(out)
}

/// A reason as a short string for reports.
pub fn describe(r: Reason) -> String {
    match r {
        Reason::Skipped { trunk, why } => format!("skipped {trunk}: {why:?}"),
        other => format!("{other:?}"),
    }
}
