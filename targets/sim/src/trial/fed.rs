//! The navigator as a trial feeds it: every event it is fed, and every answer, also go to the
//! recorder when there is one (the host's `.vplog` [`EventSink`]), so a recorded trial replays
//! exactly; and what the robot's sensors gave go to a [`Tap`] when there is one (a rosbag2
//! recording of the trial).

use crate::pose::SimPose;
use crate::render::Image;
use crate::world::Truth;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::geometry::Transform;
use vinepilot_core::mission::{Command, Event};
use vinepilot_core::{Instant, Navigator, Pose2};
use vinepilot_vision::TrunkPoint;

/// Where a trial's events and the navigator's answers can be recorded (the host's `.vplog`
/// recorder).
pub trait EventSink {
    /// The navigator is fed `event` at `now`.
    fn event(&mut self, now: Instant, event: &Event<'_>);
    /// It answered the last event with `cmds`.
    fn commands(&mut self, cmds: &[Command]);
}

/// An operator's press on the robot, as a trial makes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Press {
    /// `Start` (at the start of each row).
    Start,
    /// The emergency stop (a scenario's `estop` fault).
    EStop,
}

/// What a trial shows a recorder beyond the navigator's events: what a ROS 2 robot would
/// record in a bag (`vinepilot sim --bag`). Each call comes right after (or, for an e-stop,
/// right before) the event it stands for is fed, so a recording in call order is in the
/// order the navigator was fed.
pub trait Tap {
    /// Before the first event: the camera's mount (`camera_optical → base_link`), the
    /// rendered camera's intrinsics (`None`: the oracle renders no image) and the world.
    fn begin(&mut self, mount: &Transform, camera: Option<&Intrinsics>, truth: &Truth);
    /// The navigator was fed the odometry pose `odom` at `t`; `twist` is its velocity in the
    /// body frame (forward, left m/s; yaw rad/s; zero when standing) and `truth` the true
    /// pose; `nav` the navigator after it.
    fn odometry(
        &mut self,
        t: Instant,
        odom: Pose2,
        twist: [f64; 3],
        truth: SimPose,
        nav: &Navigator,
    );
    /// The operator's `press` at `t` (`Start` right after it is fed, `EStop` right before).
    fn press(&mut self, t: Instant, press: Press);
    /// The navigator answered an event fed at `t` with `cmds` (not called for an empty
    /// answer).
    fn commands(&mut self, _t: Instant, _cmds: &[Command]) {}
    /// A camera frame at `t`, after the navigator was fed its observations: the rendered
    /// image (`None` for the oracle), the detector's trunk points in it, and the navigator.
    fn frame(&mut self, t: Instant, image: Option<&Image>, trunks: &[TrunkPoint], nav: &Navigator);
}

/// Steps `nav` with `event` at `now`, handing the event to the recorder `rec` (if any) before
/// and the navigator's answer after: how the trial, `vinepilot bag` and the ROS 2 node feed
/// a navigator that is recorded.
pub fn step_recorded<'n>(
    nav: &'n mut Navigator,
    mut rec: Option<&mut (dyn EventSink + '_)>,
    now: Instant,
    event: &Event<'_>,
) -> &'n [Command] {
    if let Some(r) = rec.as_deref_mut() {
        r.event(now, event);
    }
    let cmds = nav.step(now, event);
    if let Some(r) = rec {
        r.commands(cmds);
    }
    cmds
}

/// The navigator as the trial drives it: every event is also handed to the recorder, if any.
pub(super) struct Fed<'r> {
    pub(super) nav: Navigator,
    pub(super) rec: Option<&'r mut dyn EventSink>,
    pub(super) tap: Option<&'r mut dyn Tap>,
}

impl Fed<'_> {
    pub(super) fn step(&mut self, now: Instant, event: &Event<'_>) -> &[Command] {
        let Self { nav, rec, tap } = self;
        let cmds = step_recorded(nav, rec.as_deref_mut(), now, event);
        if let Some(t) = tap.as_deref_mut()
            && !cmds.is_empty()
        {
            t.commands(now, cmds);
        }
        cmds
    }
}

impl std::ops::Deref for Fed<'_> {
    type Target = Navigator;
    fn deref(&self) -> &Navigator {
        &self.nav
    }
}
