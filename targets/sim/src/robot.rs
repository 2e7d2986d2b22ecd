//! Robot models: camera, its mount, walking and odometry models, and the arm offset `d`.
//!
//! The numbers are nominal (`docs/scenarios.md`, "Robots"): the paper gives the robots' sizes
//! and cameras and the measured arrival errors (Aliengo 3.4 ± 2.2 cm, HyQReal 21.5 ± 17.6 cm),
//! which the arrival-error models here are set to reproduce.

use crate::scenario::RobotKind;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::geometry::Transform;

/// Everything the simulator needs to know about a robot.
#[derive(Clone, Copy, Debug)]
pub struct RobotModel {
    /// Name in reports.
    pub name: &'static str,
    /// Body length, metres.
    pub length_m: f64,
    /// Camera intrinsics.
    pub camera: Intrinsics,
    /// Camera mount in `base_link`: position (metres) and downward pitch (radians).
    pub mount_xyz: [f32; 3],
    /// Camera pitch down, radians.
    pub mount_pitch: f32,
    /// Walking speed, metres per second.
    pub speed_mps: f64,
    /// Turning speed, radians per second.
    pub yaw_rate_rps: f64,
    /// Arrival error of the walking controller, standard deviation per axis, metres.
    pub arrival_sigma_m: f64,
    /// Odometry heading drift, radians per metre walked (standard deviation of the per-trial bias).
    pub drift_yaw_per_m: f64,
    /// Odometry scale error (standard deviation of the per-trial factor − 1).
    pub drift_scale: f64,
    /// The waypoint offset `d` for this robot and its arm, metres.
    pub offset_d_m: f32,
}

impl RobotModel {
    /// The model of `kind`.
    pub fn of(kind: RobotKind) -> RobotModel {
        match kind {
            RobotKind::Aliengo => RobotModel {
                name: "aliengo",
                length_m: 0.61,
                camera: Intrinsics::realsense_d435_640x480(),
                mount_xyz: [0.28, 0.0, 0.35],
                mount_pitch: 0.15,
                speed_mps: 0.4,
                yaw_rate_rps: 1.0,
                arrival_sigma_m: 0.025,
                drift_yaw_per_m: 0.002,
                drift_scale: 0.005,
                offset_d_m: 0.6,
            },
            RobotKind::Hyqreal => RobotModel {
                name: "hyqreal",
                length_m: 1.3,
                camera: Intrinsics::zed_hd720(),
                mount_xyz: [0.6, 0.0, 0.75],
                mount_pitch: 0.2,
                speed_mps: 0.5,
                yaw_rate_rps: 0.8,
                arrival_sigma_m: 0.15,
                drift_yaw_per_m: 0.003,
                drift_scale: 0.01,
                offset_d_m: 0.9,
            },
        }
    }

    /// The `camera_optical → base_link` transform.
    pub fn mount(&self) -> Transform {
        Transform::camera_mount(self.mount_xyz, self.mount_pitch)
            .expect("the models' mounts are finite constants")
    }
}
