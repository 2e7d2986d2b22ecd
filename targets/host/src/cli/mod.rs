//! The command line, one module per subcommand. Each subcommand is a function that returns
//! `Result<(), CliError>`; [`CliError`] says whether the input was wrong (a usage error, exit
//! code 2) or the work failed on valid input (a runtime failure, exit code 1), and
//! [`CliError::exit_code`] is the one place that turns it into an exit code. The binary
//! (`src/main.rs`) prints the error as one line, `error: …`, and exits with that code.
//!
//! The rule, also in `vinepilot --help` and the README: **2** when what you gave is wrong (an
//! argument, a file that cannot be read or does not parse, a name that does not exist, an
//! output path that cannot be used) and nothing was done; **1** when the work itself failed
//! on valid input (a write failing part-way, a model failing on an image); **0** on success.

mod bag;
mod demo;
mod detect;
pub mod error;
mod help;
mod node_out;
pub mod out;
pub mod paths;
mod render_scenes;
mod replay;
mod ros2;
mod scenarios;
mod seg_eval;
mod segment;
mod sim;
pub mod values;

pub use error::{CliError, EXIT_CODES};

use clap::{Parser, Subcommand};

/// Vineyard navigation for legged robots: RGB-D trunk detections to waypoints that stop the
/// robot abreast of every vine.
#[derive(Parser, Debug)]
#[command(name = "vinepilot", version, about, long_about = None, propagate_version = true, after_help = help::plain())]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Walk a simulated vineyard with the real navigation core, measure it, and write
    /// DIR/report.json and DIR/map.svg. With no flags: a 20-vine field row with a HyQReal-like
    /// robot.
    #[command(after_help = help::sim())]
    Sim(sim::SimArgs),
    /// Run the perception and the navigator on a rosbag2 MCAP recording: write DIR/report.json,
    /// DIR/map.svg, DIR/vinepilot.mcap (open it in Foxglove) and DIR/events.vplog.
    #[command(after_help = help::bag())]
    Bag(bag::BagArgs),
    /// Find the trunks in one RGB-D frame: write DIR/trunks.json (pixel, depth, 3-D point in the
    /// camera optical frame, quality; trellis posts apart, with a three-class model) and
    /// DIR/overlay.png (trunks green, posts orange).
    #[command(after_help = help::perception())]
    Detect(detect::DetectArgs),
    /// Segment images with the trunk model: DIR/<stem>_mask.png (0 / 255) at each image's size.
    #[command(after_help = help::perception())]
    Segment(segment::SegmentArgs),
    /// Evaluate the trunk model on a folder of *.jpg images and their masks: trunk IoU,
    /// precision and recall, posts called trunk, post IoU, and instance recall.
    #[command(after_help = help::perception())]
    SegEval(seg_eval::SegEvalArgs),
    /// Render random vineyard scenes with ground-truth masks (synthetic training data):
    /// DIR/scene-NNNNN.jpg, _mask.png (trunks, 0 / 255), _post.png (posts) and _depth.png
    /// (16-bit mm).
    #[command(after_help = help::render_scenes())]
    RenderScenes(render_scenes::RenderScenesArgs),
    /// Replay an event log (`.vplog`, from `sim --record`) through the navigator, as the
    /// firmware does, and write the command stream it produces.
    #[command(after_help = help::replay())]
    Replay(replay::ReplayArgs),
    /// Run the navigator as a live ROS 2 node: camera, depth, camera info, static TF and
    /// odometry in; goals (a /goal_pose topic or Nav2's NavigateToPose), the arm's task
    /// service calls, /vinepilot/status and RViz markers out (docs/ros2.md).
    #[command(after_help = help::ros2())]
    Node(ros2::NodeArgs),
    /// Run a simulated trial as a ROS 2 robot for `vinepilot node`: publish the rendered
    /// camera and the odometry, walk to the goals (both modes), serve the task service.
    #[command(after_help = help::ros2())]
    SimRobot(ros2::SimRobotArgs),
    /// List the built-in scenarios, or print one (`vinepilot scenarios show NAME`) to copy and
    /// change.
    #[command(after_help = help::plain())]
    Scenarios(scenarios::ScenariosArgs),
    /// Feed a fixed vineyard row of noisy observations through the core and print the trunks,
    /// the row and the waypoints it finds.
    #[command(after_help = help::demo())]
    Demo(demo::DemoArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Sim(a) => sim::run(&a),
        Command::Bag(a) => bag::run(&a),
        Command::Detect(a) => detect::run(&a),
        Command::Segment(a) => segment::run(&a),
        Command::SegEval(a) => seg_eval::run(&a),
        Command::RenderScenes(a) => render_scenes::run(&a),
        Command::Replay(a) => replay::run(&a),
        Command::Node(a) => ros2::node(&a),
        Command::SimRobot(a) => ros2::sim_robot(&a),
        Command::Scenarios(a) => scenarios::run(&a),
        Command::Demo(a) => demo::run(&a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::error::{runtime, usage};
    use clap::CommandFactory;

    #[test]
    fn the_working_resolution_option_reaches_the_model() {
        let m = error::load_model(None, Some(256)).unwrap();
        assert_eq!(m.working_size(640, 480), (256, 192));
        let d = error::load_model(None, None).unwrap();
        assert_eq!(d.working_size(640, 480), (192, 144));
        // 16:9 (a RealSense at 1280×720, the simulator's 256×144): 108 rows round to 112, not
        // down to 96, which would squash the frame by 11 %.
        assert_eq!(d.working_size(1280, 720), (192, 112));
        assert_eq!(d.working_size(256, 144), (192, 112));
        // Never scaled up: a 128×128 thumbnail runs at its own size.
        assert_eq!(d.working_size(128, 128), (128, 128));
    }

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn the_exit_code_is_chosen_by_the_kind_and_the_message_is_one_line() {
        assert_eq!(usage("x").exit_code(), 2);
        assert_eq!(runtime("x").exit_code(), 1);
        assert_eq!(usage("a\n\n  b\n").to_string(), "a; b");
        let e = Cli::try_parse_from(["vinepilot", "demo", "--spacing-m=-1"]).unwrap_err();
        assert_eq!(e.exit_code(), 2);
    }
}
