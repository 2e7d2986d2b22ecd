//! The simulator's pose in the plane: the robot's true pose in the world frame, its odometry
//! pose in `odom`, a goal, an aisle's start. `f64` throughout (the world is simulated in
//! double precision; the navigator gets `f32` [`vinepilot_core::Pose2`]s).

/// A pose in the plane: position (metres) and heading (radians, counter-clockwise from +x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimPose {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading, radians.
    pub yaw_rad: f64,
}

impl SimPose {
    /// The pose at (`x_m`, `y_m`) heading `yaw_rad`.
    pub const fn new(x_m: f64, y_m: f64, yaw_rad: f64) -> Self {
        Self { x_m, y_m, yaw_rad }
    }

    /// The position, metres.
    pub const fn xy(self) -> (f64, f64) {
        (self.x_m, self.y_m)
    }

    /// As the core's single-precision pose.
    pub fn to_core(self) -> vinepilot_core::Pose2 {
        vinepilot_core::Pose2::new(self.x_m as f32, self.y_m as f32, self.yaw_rad as f32)
    }
}

/// The world-frame position of odometry point `p`, given the current true and odometry poses.
pub fn odom_to_world(p: (f64, f64), truth: SimPose, odom: SimPose) -> (f64, f64) {
    let d = truth.yaw_rad - odom.yaw_rad;
    let (c, s) = (d.cos(), d.sin());
    let (dx, dy) = (p.0 - odom.x_m, p.1 - odom.y_m);
    (truth.x_m + c * dx - s * dy, truth.y_m + s * dx + c * dy)
}
