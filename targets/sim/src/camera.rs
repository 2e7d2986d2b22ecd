//! The simulated camera as hal's [`ObservationSource`]: each frame, the detector's
//! observations (paper step 1: trunks from the RGB-D image, in `odom`) are queued in hal's
//! [`Scripted`] source, pass through hal's seeded [`FaultyObservations`] injector (a scenario's
//! `[sensor_faults.camera]`: dropped, delayed, stale and NaN observations), and what comes out
//! at the frame's time is the batch the navigator is fed.
//!
//! A frame carries at most [`FRAME_CAPACITY`] observations, what one wire event (and so a
//! recorded `.vplog`, and the firmware) carries: a denser frame keeps the first ones, and the
//! rest are counted in [`Camera::overflowed`] (and the frames in [`Camera::frames_over`]) and
//! reported by the trial, never lost silently.

use crate::detector::Detector;
use crate::pose::SimPose;
use crate::rng::Rng;
use crate::scenario::ObservationFaults;
use vinepilot_core::{Instant, Observation, Pose2};
use vinepilot_hal::ObservationSource;
use vinepilot_hal::fake::Scripted;
use vinepilot_hal::fault::{FaultCounts, FaultyObservations};

/// Observations one simulated frame carries: the wire's batch, `config::BATCH_CAPACITY`.
pub const FRAME_CAPACITY: usize = vinepilot_core::config::BATCH_CAPACITY;

/// The camera: a detector, and the hal source its frames go through.
pub struct Camera<'d> {
    detector: &'d mut dyn Detector,
    /// True while a camera-loss fault blinds it: frames without depth, the detector not run.
    blind: bool,
    feed: FaultyObservations<Scripted<FRAME_CAPACITY>>,
    batch: Vec<Observation>,
    /// Observations lost because a frame held more than [`FRAME_CAPACITY`].
    pub overflowed: u32,
    /// Frames that held more than [`FRAME_CAPACITY`].
    pub frames_over: u32,
    /// The last frame's rendered image and trunk points (the `render` detector), for a
    /// recording.
    image: Option<crate::render::Image>,
    trunks: Vec<vinepilot_vision::TrunkPoint>,
}

/// One frame as the navigator gets it.
pub struct Shot<'b> {
    /// The observations that came through the hal source at the frame's time.
    pub batch: &'b [Observation],
    /// The frame had valid depth.
    pub depth_ok: bool,
    /// The rendered image the detector ran on (`render` detector only).
    pub image: Option<&'b crate::render::Image>,
    /// The trunk points the detector found in it (`render` detector only).
    pub trunks: &'b [vinepilot_vision::TrunkPoint],
}

impl<'d> Camera<'d> {
    /// A camera on `detector`, with the injector seeded by `seed`.
    pub fn new(detector: &'d mut dyn Detector, faults: &ObservationFaults, seed: u64) -> Self {
        Self {
            detector,
            blind: false,
            feed: FaultyObservations::new(Scripted::new(), faults.plan(), seed),
            batch: Vec::new(),
            overflowed: 0,
            frames_over: 0,
            image: None,
            trunks: Vec::new(),
        }
    }

    /// Blinds the camera (a camera-loss fault) or gives it back.
    pub fn set_blind(&mut self, blind: bool) {
        self.blind = blind;
    }

    /// Takes the frame at `t` of a robot truly at `truth` that believes it is at `odom`.
    pub fn capture(&mut self, t: Instant, truth: SimPose, odom: Pose2, rng: &mut Rng) -> Shot<'_> {
        let frame = if self.blind {
            crate::detector::Frame::empty(false)
        } else {
            self.detector.frame(t, truth, odom, rng)
        };
        let mut lost = 0u32;
        for o in frame.observations.iter().copied() {
            if self.feed.inner_mut().push(o).is_err() {
                lost = lost.saturating_add(1);
            }
        }
        self.batch.clear();
        // The queue's error type is `Infallible`; the loop ends when nothing more is due.
        while let Ok(Some(o)) = self.feed.poll(t) {
            self.batch.push(o);
        }
        // The cap is on what leaves the camera: delayed observations that come due join the
        // frame's own, and the batch must still fit one wire event.
        if self.batch.len() > FRAME_CAPACITY {
            lost = lost.saturating_add((self.batch.len() - FRAME_CAPACITY) as u32);
            self.batch.truncate(FRAME_CAPACITY);
        }
        self.overflowed = self.overflowed.saturating_add(lost);
        if lost > 0 {
            self.frames_over = self.frames_over.saturating_add(1);
        }
        self.image = frame.image;
        self.trunks = frame.trunks;
        Shot {
            batch: &self.batch,
            depth_ok: frame.depth_ok,
            image: self.image.as_ref(),
            trunks: &self.trunks,
        }
    }

    /// What the injector did so far.
    pub fn faults(&self) -> FaultCounts {
        *self.feed.counts()
    }
}
