//! `vinepilot node` (the navigator as a ROS 2 node) and `vinepilot sim-robot` (the simulator as
//! a ROS 2 robot), over `vinepilot_ros2`; `docs/ros2.md` has the graph and the parameters.
//! Both run until they are done or interrupted (Ctrl-C, SIGTERM): the node then stops the
//! robot and writes its recording and report.

use super::error::{CliError, runtime, usage};
use super::node_out::{Log, Shared, node_report, summary_line, write_recording};
use super::paths::Paths;
use super::values::{Method, number_in, working_px};
use crate::vplog::Recorder;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use vinepilot_core::Config;
use vinepilot_ros2::brain::Brain;
use vinepilot_ros2::node::Timed;
use vinepilot_ros2::params::{GoalMode, Params};
use vinepilot_ros2::robot::Pace;
use vinepilot_sim::robot::RobotModel;
use vinepilot_sim::scenario::{self, RobotKind};

/// The goal mode (`--goal-mode`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ModeArg {
    /// `geometry_msgs/PoseStamped` on the goal topic; arrival judged from the odometry.
    Topic,
    /// A `nav2_msgs/action/NavigateToPose` client.
    Nav2,
}

/// The robot whose arm sets the waypoint offset `d` (`--robot`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum RobotArg {
    /// Unitree Aliengo (d = 0.6 m).
    Aliengo,
    /// IIT HyQReal (d = 0.9 m).
    Hyqreal,
}

/// Largest DDS domain id ROS 2 allows.
pub const MAX_DOMAIN_ID: u16 = 232;

fn domain(s: &str) -> Result<u16, String> {
    number_in(s, 0.0, f64::from(MAX_DOMAIN_ID), "(a DDS domain id)").and_then(|v| {
        if v.fract() == 0.0 {
            Ok(v as u16)
        } else {
            Err(format!("`{s}` must be a whole domain id"))
        }
    })
}

fn wall_s(s: &str) -> Result<f64, String> {
    number_in(s, 0.1, 86_400.0, "seconds")
}

/// The domain: `--domain-id`, else `ROS_DOMAIN_ID`, else 0.
fn domain_of(arg: Option<u16>) -> Result<u16, CliError> {
    match (arg, std::env::var("ROS_DOMAIN_ID")) {
        (Some(d), _) => Ok(d),
        (None, Ok(v)) if !v.is_empty() => {
            domain(&v).map_err(|e| usage(format!("ROS_DOMAIN_ID: {e}")))
        }
        _ => Ok(0),
    }
}

/// The flags of `vinepilot node`.
#[derive(clap::Args, Debug)]
pub struct NodeArgs {
    /// Parameters (TOML, any subset of the fields in docs/ros2.md); the options below win.
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// How goals go out (default: the file's `goal_mode`, else topic).
    #[arg(long, value_enum)]
    goal_mode: Option<ModeArg>,
    /// The DDS domain, 0–232 (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_parser = domain)]
    domain_id: Option<u16>,
    /// The robot (its arm sets the waypoint offset d).
    #[arg(long, value_enum, default_value_t = RobotArg::Aliengo)]
    robot: RobotArg,
    /// The navigator's method.
    #[arg(long, value_enum, default_value_t = Method::Robust)]
    method: Method,
    /// The trunk model's working resolution: pixels on the frame's longer side, a multiple of
    /// 16 from 64 to 1024 (default 192, the shipped model's).
    #[arg(long, value_parser = working_px)]
    working_px: Option<u32>,
    /// Record every event the navigator is fed (`.vplog`, for `vinepilot replay` and the
    /// firmware), written when the node stops.
    #[arg(long, value_name = "FILE.vplog")]
    record: Option<PathBuf>,
    /// With --record: also write the command stream the node produced, framed as `replay`
    /// frames it (a replay of the log begins with exactly these bytes).
    #[arg(long, value_name = "FILE", requires = "record")]
    record_commands: Option<PathBuf>,
    /// Write a JSON summary when the node stops: the counts, the goals, and the latency.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Stop after this many seconds of wall time (default: run until interrupted).
    #[arg(long, value_parser = wall_s)]
    max_s: Option<f64>,
    /// Overwrite output files.
    #[arg(long)]
    force: bool,
}

/// Sets `stop` on Ctrl-C or SIGTERM.
fn on_signal(stop: &Arc<AtomicBool>) -> Result<(), CliError> {
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::Relaxed))
        .map_err(|e| runtime(format!("cannot handle Ctrl-C: {e}")))
}

fn config(robot: RobotArg, method: Method) -> Config {
    let kind = match robot {
        RobotArg::Aliengo => RobotKind::Aliengo,
        RobotArg::Hyqreal => RobotKind::Hyqreal,
    };
    let mut c = method.config();
    c.waypoint.offset_d_m = RobotModel::of(kind).offset_d_m;
    c
}

/// Runs `vinepilot node`.
pub fn node(a: &NodeArgs) -> Result<(), CliError> {
    let mut paths = Paths::new("node", a.force);
    if let Some(p) = &a.params {
        paths.input("--params", p)?;
    }
    for (what, p) in [
        ("--record", &a.record),
        ("--record-commands", &a.record_commands),
        ("--report", &a.report),
    ] {
        if let Some(p) = p {
            paths.out_file(what, p)?;
        }
    }
    paths.check()?;
    let mut p = match &a.params {
        Some(f) => {
            let text = vinepilot_perception::limits::read_bounded(
                f,
                vinepilot_ros2::params::MAX_PARAMS_BYTES as u64,
                "parameter file",
            )
            .map_err(usage)?;
            let text = String::from_utf8(text)
                .map_err(|_| usage(format!("{}: not UTF-8 text", f.display())))?;
            Params::from_toml(&text, &f.display().to_string()).map_err(usage)?
        }
        None => Params::default(),
    };
    if let Some(m) = a.goal_mode {
        p.goal_mode = match m {
            ModeArg::Topic => GoalMode::Topic,
            ModeArg::Nav2 => GoalMode::Nav2,
        };
    }
    let dom = domain_of(a.domain_id)?;
    let cfg = config(a.robot, a.method);
    let mut seg = vinepilot_perception::onnx::OnnxSegmenter::shipped().map_err(runtime)?;
    if let Some(px) = a.working_px {
        seg.max_side = px;
    }
    let spent = Arc::new(AtomicU64::new(0));
    let detector = Timed {
        inner: Box::new(vinepilot_perception::Pipeline(seg)),
        spent_ns: spent.clone(),
    };
    let rec = a.record.as_ref().map(|_| {
        Arc::new(Mutex::new(Log {
            rec: Recorder::new(cfg),
            full: false,
        }))
    });
    let sink = rec
        .as_ref()
        .map(|r| Box::new(Shared(r.clone())) as Box<dyn vinepilot_sim::EventSink>);
    let mut brain = Brain::new(cfg, p.clone(), Box::new(detector), sink).map_err(usage)?;
    let stop = Arc::new(AtomicBool::new(false));
    on_signal(&stop)?;
    if let Some(s) = a.max_s {
        let st = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_secs_f64(s));
            st.store(true, Ordering::Relaxed);
        });
    }
    crate::cli::out::progress(&format!(
        "node: on DDS domain {dom}, goals by {:?}, waiting for {} and {} (Ctrl-C stops)",
        p.goal_mode, p.colour_topic, p.odom_topic
    ));
    // Whatever stopped the node, what it recorded and measured is written first.
    let (m, served) = vinepilot_ros2::node::run(&p, &mut brain, dom, &stop, &spent);
    drop(brain.take_recorder());
    let mut said = vec![summary_line(&brain, &m)];
    let mut full = None;
    // Every output is attempted even when one fails, so a failed recording still leaves the
    // report (and the other way round); every failure is told, the node's own first.
    let mut failed = Vec::new();
    if let Err(e) = &served {
        failed.push(format!("the node stopped: {e}"));
    }
    if let (Some(path), Some(r)) = (&a.record, rec) {
        match write_recording(path, a.record_commands.as_deref(), r) {
            Ok((events, cut)) => {
                full = cut;
                said.push(format!("{events} events in {}", path.display()));
            }
            Err(e) => failed.push(e),
        }
    }
    if let Some(path) = &a.report
        && let Err(e) = std::fs::write(path, node_report(&brain, &m))
    {
        failed.push(format!("cannot write {}: {e}", path.display()));
    }
    let mut failed = failed.into_iter();
    if let Some(first) = failed.next() {
        for e in failed {
            eprintln!("error: {e}");
        }
        return Err(runtime(first));
    }
    crate::say!("{}", said.join("; "));
    match full {
        Some(why) => Err(runtime(why)),
        None => Ok(()),
    }
}

/// The flags of `vinepilot sim-robot`.
#[derive(clap::Args, Debug)]
pub struct SimRobotArgs {
    /// A built-in `render` scenario's name (`vinepilot scenarios`) or a scenario file.
    #[arg(long, default_value = "field-row-rendered")]
    scenario: std::ffi::OsString,
    /// The scenario's seed (default: the scenario's); trial 0's world is simulated.
    #[arg(long)]
    seed: Option<u64>,
    /// The DDS domain, 0–232 (default: ROS_DOMAIN_ID, else 0).
    #[arg(long, value_parser = domain)]
    domain_id: Option<u16>,
    /// Step every 100 ms of wall time instead of in lockstep with the node's status.
    #[arg(long)]
    realtime: bool,
    /// Write a JSON summary: the vines visited against the truth, the goals received.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Overwrite --report.
    #[arg(long)]
    force: bool,
}

/// Runs `vinepilot sim-robot`.
pub fn sim_robot(a: &SimRobotArgs) -> Result<(), CliError> {
    let sc = scenario::Scenario::load_os(&a.scenario).map_err(|e| usage(e.to_string()))?;
    let mut paths = Paths::new("sim-robot", a.force);
    if a.scenario.to_str().and_then(scenario::built_in).is_none() {
        paths.input("--scenario", std::path::Path::new(&a.scenario))?;
    }
    if let Some(p) = &a.report {
        paths.out_file("--report", p)?;
    }
    paths.check()?;
    let seed = vinepilot_sim::run::trial_seed(a.seed.unwrap_or(sc.seed), 0);
    let d = RobotModel::of(sc.robot).offset_d_m;
    let mut robot = vinepilot_sim::remote::SimRobot::new(&sc, seed, d.into()).map_err(usage)?;
    let dom = domain_of(a.domain_id)?;
    let stop = Arc::new(AtomicBool::new(false));
    on_signal(&stop)?;
    let pace = if a.realtime {
        Pace::Realtime
    } else {
        Pace::Lockstep
    };
    crate::cli::out::progress(&format!(
        "sim-robot: {} (seed {seed}) on DDS domain {dom}, {pace:?}; waiting for vinepilot node",
        sc.name
    ));
    let r = vinepilot_ros2::robot::run(&mut robot, dom, pace, &stop).map_err(runtime)?;
    let targets = r.visits.vines.len();
    let mut line = format!(
        "sim-robot: {} of {targets} vines visited ({} tasks at posts, {} at nothing), {} goals, node {} after {:.1} s simulated",
        r.visits.visited(),
        r.visits.at_posts,
        r.visits.at_nothing,
        r.goals.len(),
        r.final_state,
        r.sim_s
    );
    if r.troubles.goals_refused > 0 {
        let why = r.troubles.last_refusal.as_deref().unwrap_or("?");
        line.push_str(&format!(
            "; {} goals refused (last: {why})",
            r.troubles.goals_refused
        ));
    }
    if r.troubles.task_trunks_unread > 0 {
        line.push_str(&format!(
            "; {} tasks without a readable task_trunk",
            r.troubles.task_trunks_unread
        ));
    }
    if let Some(path) = &a.report {
        let goals: Vec<_> = r
            .goals
            .iter()
            .map(|(g, k)| serde_json::json!({"kind": k.to_string(), "x_m": g.x, "y_m": g.y, "yaw_rad": g.yaw}))
            .collect();
        let j = serde_json::json!({
            "schema": "vinepilot.sim_robot.v1",
            "scenario": sc.name,
            "seed": seed,
            "vines_total": targets,
            "vines_visited": r.visits.visited(),
            "tasks_at_posts": r.visits.at_posts,
            "tasks_at_nothing": r.visits.at_nothing,
            "final_state": r.final_state,
            "sim_s": r.sim_s,
            "republished_frames": r.republished,
            "goals_of_unknown_kind": r.troubles.unknown_kinds,
            "goals_refused": r.troubles.goals_refused,
            "last_goal_refusal": r.troubles.last_refusal,
            "tasks_without_trunk": r.troubles.task_trunks_unread,
            "goals": goals,
        });
        std::fs::write(path, format!("{j:#}\n"))
            .map_err(|e| runtime(format!("cannot write {}: {e}", path.display())))?;
    }
    crate::say!("{line}");
    Ok(())
}
