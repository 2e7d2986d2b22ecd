//! `vinepilot bag FILE.mcap`: the perception and the navigator run on a rosbag2 recording
//! (`vinepilot_rosbag::replay`), writing DIR/report.json, DIR/map.svg, DIR/vinepilot.mcap (for
//! Foxglove) and DIR/events.vplog (for `replay` and the firmware); `--list` prints the bag's
//! topics.

use super::error::{CliError, runtime, usage};
use super::paths::Paths;
use super::values::{Method, number_in, working_px};
use std::path::PathBuf;
use vinepilot_rosbag::read::{PoseInput, Topics};
use vinepilot_rosbag::replay::{Arrival, Options};
use vinepilot_rosbag::{BagError, topics};
use vinepilot_sim::robot::RobotModel;
use vinepilot_sim::scenario::RobotKind;

/// How arrival at a goal is judged (`--arrival`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ArrivalArg {
    /// The robot passes the goal (a recording walked without vinepilot, e.g. teleoperated).
    Pass,
    /// The robot stands within --reach-m of the goal (a recording of a robot that walked to
    /// vinepilot's goals, such as `sim --bag`'s).
    Rest,
}

/// The robot whose arm sets the waypoint offset `d` (`--robot`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum RobotArg {
    /// Unitree Aliengo (d = 0.6 m).
    Aliengo,
    /// IIT HyQReal (d = 0.9 m).
    Hyqreal,
}

/// The flags of `vinepilot bag`.
#[derive(clap::Args, Debug)]
pub struct BagArgs {
    /// The recording: a rosbag2 MCAP file (`ros2 bag record -s mcap`).
    bag: PathBuf,
    /// Print the bag's topics, their types and message counts, and stop.
    #[arg(long)]
    list: bool,
    /// Colour images (`sensor_msgs/Image` rgb8/bgr8/rgba8/bgra8, or `CompressedImage` JPEG/PNG).
    #[arg(long, default_value = topics::COLOUR)]
    rgb_topic: String,
    /// Depth registered to the colour (`Image` 16UC1 mm or 32FC1 m, or `compressedDepth`).
    #[arg(long, default_value = topics::DEPTH)]
    depth_topic: String,
    /// The colour camera's `sensor_msgs/CameraInfo` (K, width, height).
    #[arg(long, default_value = topics::CAMERA_INFO)]
    camera_info_topic: String,
    /// The robot's pose: `nav_msgs/Odometry` on this topic (unless --tf).
    #[arg(long, default_value = topics::ODOM)]
    odom_topic: String,
    /// Take the pose from TF (`tf2_msgs/TFMessage` on --tf-topic, --odom-frame → --base-frame)
    /// instead of --odom-topic.
    #[arg(long)]
    tf: bool,
    /// The TF topic, with --tf.
    #[arg(long, default_value = topics::TF)]
    tf_topic: String,
    /// The odometry frame, with --tf.
    #[arg(long, default_value = topics::ODOM_FRAME)]
    odom_frame: String,
    /// The body frame: the camera's mount is the static TF from it to the camera info's frame.
    #[arg(long, default_value = topics::BASE_FRAME)]
    base_frame: String,
    /// The static TF topic (where the camera sits on the body).
    #[arg(long, default_value = topics::TF_STATIC)]
    tf_static_topic: String,
    /// The operator's presses (`std_msgs/String`: start, estop); without any, Start is pressed
    /// at the first pose.
    #[arg(long, default_value = topics::OPERATOR)]
    operator_topic: String,
    /// A colour image and the depth image nearest to it in stamp are a pair if at most this far
    /// apart, milliseconds.
    #[arg(long, default_value_t = 20.0, value_parser = non_negative_ms)]
    pair_tolerance_ms: f64,
    /// How long the arm's task takes at each vine, seconds (the arm's stand-in).
    #[arg(long, default_value_t = 2.0, value_parser = seconds)]
    task_s: f64,
    /// How arrival at a goal is judged from the recording.
    #[arg(long, value_enum, default_value_t = ArrivalArg::Pass)]
    arrival: ArrivalArg,
    /// The robot arrives within this distance of a goal, metres (--arrival rest: of the goal;
    /// pass: of its line).
    #[arg(long, default_value_t = 1.0, value_parser = reach)]
    reach_m: f64,
    /// Trunks found farther than this are dropped, metres.
    #[arg(long, default_value_t = 4.5, value_parser = range)]
    trunk_range_m: f64,
    /// The trunk model's working resolution: pixels on the frame's longer side, a multiple of
    /// 16 from 64 to 1024 (default 192, the shipped model's).
    #[arg(long, value_parser = working_px)]
    working_px: Option<u32>,
    /// The navigator's method.
    #[arg(long, value_enum, default_value_t = Method::Robust)]
    method: Method,
    /// The robot (its arm sets the waypoint offset d).
    #[arg(long, value_enum, default_value_t = RobotArg::Aliengo)]
    robot: RobotArg,
    /// Output folder: DIR/report.json, DIR/map.svg, DIR/vinepilot.mcap and DIR/events.vplog.
    /// A folder from an earlier run is reused and its files replaced; see --force.
    #[arg(long, default_value = "vinepilot-out")]
    out: PathBuf,
    /// Overwrite the output files in a folder that holds other things too.
    #[arg(long)]
    force: bool,
}

fn non_negative_ms(s: &str) -> Result<f64, String> {
    number_in(s, 0.0, 10_000.0, "milliseconds")
}
fn seconds(s: &str) -> Result<f64, String> {
    number_in(s, 0.0, 3600.0, "seconds")
}
fn reach(s: &str) -> Result<f64, String> {
    number_in(s, 0.01, 10.0, "metres")
}
fn range(s: &str) -> Result<f64, String> {
    number_in(s, 0.5, 50.0, "metres")
}

/// The bag's failure as the command line's.
fn cli(e: BagError) -> CliError {
    match e {
        BagError::Input(m) => usage(m),
        BagError::Work(m) => runtime(m),
    }
}

/// Runs `vinepilot bag`.
pub fn run(a: &BagArgs) -> Result<(), CliError> {
    let mut paths = Paths::new("bag", a.force);
    paths.input("BAG", &a.bag)?;
    if a.list {
        paths.check()?;
        let topics =
            vinepilot_rosbag::read::stream(&a.bag, &mut |_, _, _, _| Ok(())).map_err(cli)?;
        let mut text = format!("{:<50} {:<36} {:>9}\n", "topic", "type", "messages");
        for t in topics {
            text.push_str(&format!(
                "{:<50} {:<36} {:>9}\n",
                t.topic, t.type_name, t.messages
            ));
        }
        return super::out::text(&text);
    }
    paths.out_dir(&a.out, &crate::bag::OUTPUTS.map(Into::into))?;
    paths.check()?;
    let kind = match a.robot {
        RobotArg::Aliengo => RobotKind::Aliengo,
        RobotArg::Hyqreal => RobotKind::Hyqreal,
    };
    let mut config = a.method.config();
    config.waypoint.offset_d_m = RobotModel::of(kind).offset_d_m;
    let pose = if a.tf {
        PoseInput::Tf {
            topic: a.tf_topic.clone(),
            parent: a.odom_frame.clone(),
            child: a.base_frame.clone(),
        }
    } else {
        PoseInput::Odom(a.odom_topic.clone())
    };
    let o = Options {
        topics: Topics {
            colour: a.rgb_topic.clone(),
            depth: a.depth_topic.clone(),
            info: a.camera_info_topic.clone(),
            pose,
            tf_static: a.tf_static_topic.clone(),
            base_frame: a.base_frame.clone(),
            operator: a.operator_topic.clone(),
        },
        pair_tolerance_ns: (a.pair_tolerance_ms * 1e6) as u64,
        task_s: a.task_s,
        arrival: match a.arrival {
            ArrivalArg::Pass => Arrival::Pass,
            ArrivalArg::Rest => Arrival::Rest,
        },
        reach_m: a.reach_m,
        trunk_range_m: a.trunk_range_m,
        config,
    };
    let msg = crate::bag::run_bag(&a.bag, &o, &a.out, a.working_px).map_err(cli)?;
    crate::say!("{msg}");
    Ok(())
}
