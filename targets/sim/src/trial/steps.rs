//! The named steps of one control step of a trial (the loop is in [`super::run_trial_recorded`]):
//! act on the commands, the row's end, advance time, fire the faults, sense, progress, sample.

use super::fed::{Fed, Press};
use crate::camera::Camera;
use crate::detector::Detector;
use crate::driver::{self, Heard};
use crate::rng::Rng;
use crate::scenario::{Fault, FaultKind, Scenario};
use crate::score::{self, Injected, Ledger, Trial, describe, note_trunks};
use crate::walker::{Tool, Walker};
use crate::world::Truth;
use vinepilot_core::cluster::Visit;
use vinepilot_core::mission::{Command, Event, StateId};
use vinepilot_core::{Config, Duration, Instant};
use vinepilot_hal::fake::ManualClock;
use vinepilot_hal::fault::FaultyPoses;
use vinepilot_hal::{Clock, Locomotion, MotionStatus, PoseSource, TaskTool};

/// The simulator's control period, milliseconds (10 Hz: the navigator's control rate).
pub const STEP_MS: u64 = 100;

/// Seeds of hal's sensor injectors, mixed into the trial's seed (independent of the world's
/// draws, so a scenario without `[sensor_faults]` draws exactly as before they existed).
const CAMERA_FAULT_SEED: u64 = 0xCA3E_7A00_F417_5EED;
const ODOMETRY_FAULT_SEED: u64 = 0x0D0E_7000_F417_5EED;

/// `t` in seconds.
fn seconds(t: Instant) -> f64 {
    t.as_micros() as f64 / 1e6
}

/// What the loop does after acting on the commands.
pub(super) enum Flow {
    /// Walk on: the next control step.
    Walk,
    /// The robot was walked into the next aisle and restarted.
    Turned,
    /// The trial is over (last row done, or e-stopped and standing).
    Over,
}

/// One trial in progress: the navigator, the robot's hal devices, and what is recorded.
pub(super) struct Run<'a, 'r> {
    pub(super) scenario: &'a Scenario,
    pub(super) truth: &'a Truth,
    pub(super) nav: Fed<'r>,
    /// The walking robot, its odometry behind hal's pose injector.
    pub(super) body: FaultyPoses<Walker>,
    pub(super) tool: Tool,
    pub(super) camera: Camera<'a>,
    pub(super) clock: ManualClock,
    pub(super) rng: Rng,
    /// The association gate and the arm's offset `d`, metres.
    pub(super) gate_m: f64,
    pub(super) offset_d_m: f64,
    /// Control steps per camera frame, and in all.
    pub(super) frame_every: u64,
    pub(super) max_steps: u64,
    pub(super) out: Trial,
    pub(super) ledger: Ledger,
    /// Scheduled faults not yet fired, in time order.
    pub(super) pending: Vec<Fault>,
    pub(super) blind_until_s: f64,
    pub(super) aisle: usize,
    /// The navigator's commands not yet acted on.
    pub(super) cmds: Vec<Command>,
}

impl<'a, 'r> Run<'a, 'r> {
    pub(super) fn new(
        scenario: &'a Scenario,
        cfg: &Config,
        seed: u64,
        truth: &'a Truth,
        (walker, detector, rng): (Walker, &'a mut dyn Detector, Rng),
        nav: Fed<'r>,
    ) -> Self {
        let faults = &scenario.sensor_faults;
        let mut pending = scenario.faults.clone();
        pending.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        Self {
            scenario,
            truth,
            nav,
            body: FaultyPoses::new(walker, faults.odometry.plan(), seed ^ ODOMETRY_FAULT_SEED),
            tool: Tool {
                running: None,
                duration: Duration::from_micros((scenario.task.duration_s * 1e6) as u64),
                failing: 0,
                now: Instant::ZERO,
            },
            camera: Camera::new(detector, &faults.camera, seed ^ CAMERA_FAULT_SEED),
            clock: ManualClock::new(Instant::ZERO),
            rng,
            gate_m: cfg.cluster.gate_radius_m as f64,
            offset_d_m: cfg.waypoint.offset_d_m as f64,
            frame_every: ((1000.0 / scenario.camera.frame_hz) as u64 / STEP_MS).max(1),
            max_steps: (scenario.max_time_s * 1000.0) as u64 / STEP_MS,
            out: Trial::empty(truth.clone()),
            ledger: Ledger::default(),
            pending,
            blind_until_s: 0.0,
            aisle: 0,
            cmds: Vec::new(),
        }
    }

    pub(super) fn now(&mut self) -> Instant {
        self.clock.now()
    }

    pub(super) fn walker(&self) -> &Walker {
        self.body.inner()
    }

    /// Feeds `event` now; its commands wait for the next [`Run::act`].
    pub(super) fn feed(&mut self, event: &Event<'_>) {
        let t = self.clock.now();
        self.cmds.extend_from_slice(self.nav.step(t, event));
    }

    /// A hal answer: its reason is reported, its event fed.
    pub(super) fn hear(&mut self, heard: Heard) {
        self.out.reasons.extend(heard.reason);
        if let Some(e) = heard.event {
            self.feed(&e);
        }
    }

    /// The pose, from the odometry through hal's injector.
    pub(super) fn feed_pose(&mut self) {
        let t = self.now();
        let heard = driver::pose(self.body.pose_at(t));
        let fed = match heard.event {
            Some(Event::Pose(p)) => Some(p),
            _ => None,
        };
        self.hear(heard);
        let Fed { nav, tap, .. } = &mut self.nav;
        if let (Some(p), Some(tap)) = (fed, tap.as_deref_mut()) {
            let w = self.body.inner();
            tap.odometry(t, p, w.twist, w.truth, nav);
        }
    }

    /// The operator presses `Start` where the robot stands.
    pub(super) fn start(&mut self) {
        self.feed_pose();
        self.feed(&Event::Start);
        let t = self.now();
        if let Some(tap) = self.nav.tap.as_deref_mut() {
            tap.press(t, Press::Start);
        }
    }

    /// Acts on the navigator's commands through the hal devices; what they refuse is fed back
    /// (after all the commands of the step) as the goal's or the task's failure.
    pub(super) fn act(&mut self) {
        let mut refused = Vec::new();
        // Drained, not dropped: the buffer keeps its capacity from step to step.
        let mut cmds = std::mem::take(&mut self.cmds);
        for c in cmds.drain(..) {
            let heard = match c {
                Command::GoTo(g) => {
                    let w = self.body.inner();
                    self.ledger
                        .note_goal(&g, &self.nav, w, self.truth, self.gate_m);
                    driver::goal_sent(self.body.inner_mut().go_to(&g))
                }
                Command::Stop => driver::stop_sent(self.body.inner_mut().stop()),
                Command::StartTask(id) => {
                    let at = self.walker().truth;
                    self.ledger
                        .note_arrival(id.0, at, self.truth, self.offset_d_m);
                    driver::task_started(self.tool.start(id))
                }
                Command::AbortTask => driver::abort_sent(self.tool.abort()),
                Command::Scan => Heard::default(),
                Command::Status(s) => {
                    self.out.last_status = Some(s);
                    if let Some(r) = s.reason {
                        self.out.reasons.push(describe(r));
                        self.ledger.note_reason(r);
                    }
                    Heard::default()
                }
            };
            self.out.reasons.extend(heard.reason);
            refused.extend(heard.event);
        }
        self.cmds = cmds;
        for e in refused {
            self.feed(&e);
        }
    }

    /// At the end of a row: the operator walks the robot round the headland into the next
    /// aisle and presses `Start` again, or the trial is over.
    pub(super) fn row_end(&mut self) -> Flow {
        let state = self.nav.state();
        if state == StateId::EStopped && self.walker().status == MotionStatus::Idle {
            return Flow::Over;
        }
        if state != StateId::RowComplete {
            return Flow::Walk;
        }
        self.aisle += 1;
        let Some(a) = self.truth.aisles.get(self.aisle).copied() else {
            return Flow::Over;
        };
        self.body.inner_mut().carry_to(a.start);
        self.clock.advance(Duration::from_secs(20));
        self.start();
        Flow::Turned
    }

    /// One control step of time: the clock, the tool's and the walking model's.
    pub(super) fn advance(&mut self) {
        self.clock.advance(Duration::from_millis(STEP_MS));
        self.tool.now = self.clock.now();
        self.body.inner_mut().update(STEP_MS as f64 / 1000.0);
    }

    /// Fires the scheduled faults that are due.
    pub(super) fn fire(&mut self) {
        let secs = seconds(self.now());
        while self.pending.first().is_some_and(|f| f.at_s <= secs) {
            let f = self.pending.remove(0);
            self.out.faults.push((f.kind, secs));
            let w = self.body.inner_mut();
            match f.kind {
                FaultKind::CameraLoss => self.blind_until_s = secs + f.duration(),
                FaultKind::GoalFailure => w.failing += f.count,
                FaultKind::TaskFailure => self.tool.failing += f.count,
                FaultKind::OdometryJump => w.jump(0.0, f.jump_m),
                FaultKind::Slip => w.start_slip(
                    (f.dx_m, f.dy_m, f.dyaw_rad),
                    (f.duration() * 1000.0 / STEP_MS as f64).round() as u32,
                ),
                FaultKind::Estop => {
                    if let Some(tap) = self.nav.tap.as_deref_mut() {
                        tap.press(self.clock.now(), Press::EStop);
                    }
                    self.feed(&Event::EStop);
                }
            }
        }
        self.body.inner_mut().slip_step();
        let blind = secs < self.blind_until_s;
        self.camera.set_blind(blind);
    }

    /// The pose, and the camera's frame when one is due (step `k`).
    pub(super) fn sense(&mut self, k: u64) {
        self.feed_pose();
        if !k.is_multiple_of(self.frame_every) {
            return;
        }
        let t = self.now();
        let (truth_pose, odom) = (self.walker().truth, self.walker().odom_pose());
        let shot = self.camera.capture(t, truth_pose, odom, &mut self.rng);
        if k.is_multiple_of(self.frame_every * 5) {
            self.out.observations.extend(
                shot.batch
                    .iter()
                    .map(|o| (o.position.x as f64, o.position.y as f64)),
            );
        }
        let event = Event::Observations {
            batch: shot.batch,
            depth_ok: shot.depth_ok,
        };
        self.cmds.extend_from_slice(self.nav.step(t, &event));
        let Fed { nav, tap, .. } = &mut self.nav;
        if let Some(tap) = tap.as_deref_mut() {
            tap.frame(t, shot.image, shot.trunks, nav);
        }
    }

    /// The walking controller's and the tool's progress reports.
    pub(super) fn progress(&mut self) {
        let motion = driver::motion(self.body.inner_mut().status());
        self.hear(motion);
        let task = self.tool.running.map(|(id, _)| id);
        let heard = driver::task(self.tool.status());
        let done = heard.event == Some(Event::TaskDone);
        self.hear(heard);
        // The trunk is at the robot, so still in the table: did the navigator take it?
        if done
            && let Some(id) = task
            && self.nav.table().get(id).map(|t| t.visit()) == Some(Visit::Visited)
        {
            self.ledger.visited.insert(id.0);
        }
    }

    /// Every 0.5 s: the true and estimated paths, and the confirmed trunks (step `k`).
    pub(super) fn sample(&mut self, k: u64) {
        // Every control step already fed a pose, which runs the failsafe arbiter as a tick
        // does; a separate Tick would add nothing.
        if k.is_multiple_of(500 / STEP_MS) {
            let w = self.body.inner();
            self.out.path_true.push(w.truth.xy());
            self.out.path_odom.push(w.odom.xy());
            note_trunks(&self.nav, w, &mut self.ledger.seen);
        }
    }

    /// The trial's result, scored against the truth.
    pub(super) fn finish(mut self) -> Trial {
        note_trunks(&self.nav, self.body.inner(), &mut self.ledger.seen);
        let mut out = self.out;
        if self.camera.overflowed > 0 {
            out.reasons.push(format!(
                "{} camera frames held more than the {} observations a frame carries (the wire's batch); {} observations beyond were lost",
                self.camera.frames_over,
                crate::camera::FRAME_CAPACITY,
                self.camera.overflowed
            ));
        }
        out.sim_s = seconds(self.clock.now());
        out.stopped = self.body.inner().target.is_none() && self.tool.running.is_none();
        out.final_state = self.nav.state();
        out.navigator = self.nav.stats();
        out.correction = *self.nav.correction().stats();
        if !self.scenario.sensor_faults.is_none() {
            out.injected = Some(Injected {
                camera: self.camera.faults(),
                odometry: *self.body.counts(),
            });
        }
        score::score(
            &self.ledger,
            self.truth,
            &self.nav,
            self.body.inner(),
            (self.gate_m, self.offset_d_m),
            &mut out,
        );
        out
    }
}
