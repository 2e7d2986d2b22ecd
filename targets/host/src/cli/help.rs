//! The texts after each subcommand's `--help`: its limits (from the named constants, so the
//! help cannot drift from what is enforced; `docs/limits.md` has the whole table), the path
//! policy, and the exit codes.

use super::error::EXIT_CODES;
use vinepilot_perception::limits as image;
use vinepilot_sim::scenario::limits as world;

/// The path policy, as `--help` says it.
pub const PATHS: &str = "Paths: an output is never an input; existing files are replaced only in vinepilot's own output folder (one it made or found empty, marked by .vinepilot-out) or with --force; links and pipes are never written through; every output is checked writable before any work.";

fn with(limits: String) -> String {
    format!("{limits}\n\n{PATHS}\n\n{EXIT_CODES}")
}

fn images() -> String {
    format!(
        "images up to {side}x{side} pixels and {mib} MiB (a cut or corrupt image is refused), models up to {model} MiB, camera files up to {cam} KiB, class maps up to {map} KiB and {colours} colours",
        side = image::MAX_IMAGE_SIDE,
        mib = image::MAX_IMAGE_BYTES >> 20,
        model = image::MAX_MODEL_BYTES >> 20,
        cam = image::MAX_CAMERA_BYTES >> 10,
        map = image::MAX_CLASS_MAP_BYTES >> 10,
        colours = vinepilot_perception::classes::MAX_COLOURS,
    )
}

/// `vinepilot sim --help`.
pub fn sim() -> String {
    with(format!(
        "Limits (docs/limits.md): scenario files up to {kib} KiB; up to {aisles} aisles of {vines} vines, {objects} placed objects within ±{coord} m, {faults} faults; {time} s of simulated time a trial; {trials} trials; a run's planned work at most {of:e} object-frames (oracle) or {pf:e} pixel-frames (render); {threads} threads.",
        kib = world::MAX_SCENARIO_BYTES >> 10,
        aisles = world::MAX_AISLES,
        vines = world::MAX_VINES_PER_ROW,
        objects = world::MAX_OBJECTS,
        coord = world::MAX_COORDINATE_M,
        faults = world::MAX_FAULTS,
        time = world::MAX_TIME_S,
        trials = world::MAX_TRIALS,
        of = world::MAX_OBJECT_FRAMES,
        pf = world::MAX_PIXEL_FRAMES,
        threads = super::sim::MAX_THREADS,
    ))
}

/// `vinepilot detect`, `segment` and `seg-eval --help`.
pub fn perception() -> String {
    with(format!("Limits (docs/limits.md): {}.", images()))
}

/// `vinepilot replay --help`.
pub fn replay() -> String {
    with(format!(
        "Limits (docs/limits.md): event logs up to {} MiB.",
        crate::vplog::MAX_LOG_BYTES >> 20
    ))
}

/// `vinepilot bag --help`.
pub fn bag() -> String {
    with(format!(
        "Defaults: the RealSense ROS 2 wrapper's topics, nav_msgs odometry on /odom, the mount from /tf_static (base_link to the camera info's frame), Start at the first pose unless the bag has {op}. Arrival (--arrival): pass for a recording walked without vinepilot, rest for one of a robot that walked to vinepilot's goals (sim --bag's).\n\nLimits (docs/limits.md): MCAP records (a chunk or a message) up to {rec} MiB; up to {ahead} colour and depth images ({gib} GiB) read ahead of the one due (images out of stamp order in the file); poses interpolated across gaps of up to {gap} s.",
        op = vinepilot_rosbag::topics::OPERATOR,
        rec = vinepilot_rosbag::read::MAX_RECORD_BYTES >> 20,
        ahead = vinepilot_rosbag::replay::MAX_PENDING_IMAGES,
        gib = vinepilot_rosbag::replay::MAX_PENDING_BYTES >> 30,
        gap = vinepilot_rosbag::tf::MAX_POSE_GAP_S,
    ))
}

/// `vinepilot node --help` and `vinepilot sim-robot --help`.
pub fn ros2() -> String {
    with(format!(
        "The ROS 2 distribution is chosen when vinepilot is built (feature `jazzy`, the default, or `humble` with --no-default-features); a wrong one breaks discovery. Defaults: the RealSense ROS 2 wrapper's topics, /odom, /tf_static, goals on /goal_pose (or Nav2's /navigate_to_pose), the arm's std_srvs/Trigger /vinepilot/task, status on /vinepilot/status, markers on /vinepilot/markers, operator services /vinepilot/{{start,pause,resume,estop,reset}}. sim-robot steps in lockstep with the node's status unless --realtime.\n\nLimits (docs/limits.md): parameter file up to {kib} KiB; up to {held} frames held for their pose or depth; status goal log of {log}. See docs/ros2.md.",
        kib = vinepilot_ros2::params::MAX_PARAMS_BYTES >> 10,
        held = vinepilot_ros2::frames::MAX_HELD_FRAMES,
        log = vinepilot_ros2::status::GOAL_LOG,
    ))
}

/// `vinepilot render-scenes --help`.
pub fn render_scenes() -> String {
    let (lo, hi) = super::render_scenes::WIDTH_PX;
    with(format!(
        "Limits (docs/limits.md): up to {} scenes of {lo} to {hi} pixels wide.",
        super::render_scenes::MAX_SCENES
    ))
}

/// `vinepilot demo --help`.
pub fn demo() -> String {
    with(format!(
        "Limits (docs/limits.md): 1 to {} vines a side, 1 to {} frames a vine.",
        super::demo::MAX_VINES,
        super::demo::MAX_FRAMES
    ))
}

/// The other subcommands.
pub fn plain() -> String {
    with(String::new()).trim_start().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_states_the_enforced_limits() {
        let s = sim();
        for n in [
            world::MAX_TRIALS.to_string(),
            world::MAX_VINES_PER_ROW.to_string(),
            world::MAX_AISLES.to_string(),
        ] {
            assert!(s.contains(&n), "{s}");
        }
        assert!(perception().contains(&image::MAX_IMAGE_SIDE.to_string()));
        assert!(replay().contains(&format!("{} MiB", crate::vplog::MAX_LOG_BYTES >> 20)));
        assert!(sim().contains("--force"));
        assert!(bag().contains(&format!(
            "{} MiB",
            vinepilot_rosbag::read::MAX_RECORD_BYTES >> 20
        )));
    }
}
