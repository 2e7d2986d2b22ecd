//! One trial of the simulator (DESIGN.md, "Simulator"): a seeded, deterministic, faster-than-real-time vineyard that drives the real
//! [`Navigator`] through the hal traits in lockstep.
//!
//! The simulated robot is a set of hal devices: the walking robot is the `Locomotion` and,
//! through hal's `FaultyPoses` injector, the `PoseSource` ([`crate::walker`]); the arm is the
//! `TaskTool`; the camera is an `ObservationSource` through hal's `FaultyObservations`
//! ([`crate::camera`]); the time is hal's `ManualClock`. Every hal answer becomes the
//! navigator's event through [`crate::driver`].
//!
//! One trial: build the world, put the robot at the start of the first aisle and press
//! `Start` ([`run_trial_recorded`]); then every [`STEP_MS`] of simulated time, these named
//! steps: [`act`](Run::act) on the navigator's commands; at the end of a row
//! [`turn`](Run::row_end) round the headland into the next aisle (the operator's walk) or
//! finish; [`advance`](Run::advance) the clock and the walking model; [`fire`](Run::fire)
//! the scheduled faults that are due; [`sense`](Run::sense): the pose, and a camera frame when
//! one is due (the pose event drives the navigator's timeouts, as a `Tick` would);
//! [`progress`](Run::progress): the goal's and the task's status; and
//! [`sample`](Run::sample) the paths and trunks for the map. The trial ends in `RowComplete`
//! after the last aisle, in `EStopped`, or at `max_time_s`. Everything random comes from the
//! trial's seed, so a trial is a pure function of (scenario, configuration, seed).

mod fed;
mod steps;

pub use fed::{EventSink, Press, Tap, step_recorded};
pub use steps::STEP_MS;

use crate::detector::{Detector, Oracle};
use crate::rendered::{MakeDetector, Rendered};
use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::scenario::{DetectorKind, Scenario};
use crate::score::Trial;
use crate::walker::Walker;
use crate::world::Truth;
use fed::Fed;
use steps::{Flow, Run};
use vinepilot_core::{Config, Navigator};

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
    run_trial_tapped(scenario, cfg, seed, make, rec, None)
}

/// [`run_trial_recorded`], also showing `tap` the robot's odometry, the operator's presses and
/// the camera's frames (a rosbag2 recording of the trial). The trial is the same with or
/// without either.
pub fn run_trial_tapped<'r>(
    scenario: &Scenario,
    cfg: &Config,
    seed: u64,
    make: Option<MakeDetector<'_>>,
    rec: Option<&'r mut dyn EventSink>,
    mut tap: Option<&'r mut dyn Tap>,
) -> Result<Trial, String> {
    let mut rng = Rng::new(seed);
    let truth = Truth::build(&scenario.world, &mut rng.fork());
    let model = robot_model(scenario);
    let nav = Navigator::new(*cfg).map_err(|e| format!("invalid configuration: {e}"))?;
    let walker = Walker::new(truth.aisles[0].start, model, &mut rng);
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
            rendered.insert(Rendered::new(
                &truth,
                &scenario.camera,
                &model,
                &cfg.depth,
                seed,
                make,
            )?)
        }
    };
    if let Some(tap) = tap.as_deref_mut() {
        let cam = (scenario.camera.detector == DetectorKind::Render)
            .then(|| crate::rendered::rendered_camera(&model, &scenario.camera));
        tap.begin(&model.mount(), cam.as_ref(), &truth);
    }
    let mut run = Run::new(
        scenario,
        cfg,
        seed,
        &truth,
        (walker, detector, rng),
        Fed { nav, rec, tap },
    );
    run.start();
    for k in 0..run.max_steps {
        run.act();
        match run.row_end() {
            Flow::Walk => {}
            Flow::Turned => continue,
            Flow::Over => break,
        }
        run.advance();
        run.fire();
        run.sense(k);
        run.progress();
        run.sample(k);
    }
    let mut out = run.finish();
    out.render = rendered.as_ref().map(|r| r.stats);
    if let Some(r) = rendered.as_ref()
        && r.stats.failed > 0
    {
        out.reasons.push(format!(
            "{} rendered frames gave no observations because they could not be used (first: {})",
            r.stats.failed,
            r.first_failure.as_deref().unwrap_or("?")
        ));
    }
    Ok(out)
}

/// The scenario's robot, with its odometry overrides.
pub(crate) fn robot_model(scenario: &Scenario) -> RobotModel {
    let mut model = RobotModel::of(scenario.robot);
    if let Some(h) = scenario.odometry.heading_drift_rad_per_m {
        model.drift_yaw_per_m = h;
    }
    if let Some(k) = scenario.odometry.scale_drift {
        model.drift_scale = k;
    }
    model
}
