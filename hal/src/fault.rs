//! Seeded fault injection around observation and pose sources (pattern from smoltcp's
//! `phy::FaultInjector`): drop, delay, stale timestamps and NaN coordinates, each with its own
//! probability, drawn from a SplitMix64 generator seeded by the test, so a failing run
//! replays exactly.
//!
//! Probabilities are per item, 0–1 (values outside are clamped; NaN counts as 0). The delay
//! buffer holds [`DELAY_CAPACITY`] observations; when it is full, a delayed observation is
//! dropped instead, and counted as dropped.

use crate::{ErrorKind, ObservationSource, PoseSource, StampedPose};
use heapless::Deque;
use vinepilot_core::{Duration, Instant, Observation};

/// Observations the delay line of [`FaultyObservations`] can hold.
pub const DELAY_CAPACITY: usize = 32;

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, seedable, portable generator. Not for
/// cryptography; for reproducible faults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator seeded with `seed`.
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A uniform draw in [0, 1) (24 random bits).
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    /// True with probability `p` (clamped to 0–1; NaN is 0).
    pub fn chance(&mut self, p: f32) -> bool {
        let p = if p.is_nan() { 0.0 } else { p.clamp(0.0, 1.0) };
        self.unit_f32() < p
    }
}

/// What to inject, and how often.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaultPlan {
    /// Probability an item is dropped.
    pub drop: f32,
    /// Probability an observation is held back by `delay_by`.
    pub delay: f32,
    /// How long a delayed observation is held.
    pub delay_by: Duration,
    /// Probability an item's timestamp is moved back by `stale_by` (a pose: the previous pose
    /// is returned again).
    pub stale: f32,
    /// How far back a stale timestamp is moved.
    pub stale_by: Duration,
    /// Probability an item's coordinates are replaced by NaN.
    pub nan: f32,
}

/// How many faults were injected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Items passed through untouched.
    pub passed: u32,
    /// Items dropped.
    pub dropped: u32,
    /// Items delayed.
    pub delayed: u32,
    /// Items made stale.
    pub stale: u32,
    /// Items turned to NaN.
    pub nan: u32,
}

fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}

/// An [`ObservationSource`] wrapper that injects faults into what `S` yields.
#[derive(Clone, Debug)]
pub struct FaultyObservations<S> {
    inner: S,
    plan: FaultPlan,
    rng: SplitMix64,
    held: Deque<(Instant, Observation), DELAY_CAPACITY>,
    counts: FaultCounts,
}

impl<S> FaultyObservations<S> {
    /// Wraps `inner`, injecting `plan` with a generator seeded by `seed`.
    pub fn new(inner: S, plan: FaultPlan, seed: u64) -> Self {
        Self {
            inner,
            plan,
            rng: SplitMix64::new(seed),
            held: Deque::new(),
            counts: FaultCounts::default(),
        }
    }
    /// What was injected so far.
    pub const fn counts(&self) -> &FaultCounts {
        &self.counts
    }
    /// The wrapped source, to feed or steer it.
    pub fn inner_mut(&mut self) -> &mut S {
        &mut self.inner
    }
}

impl<S: ObservationSource> ObservationSource for FaultyObservations<S> {
    type Error = S::Error;
    fn poll(&mut self, now: Instant) -> Result<Option<Observation>, S::Error> {
        if let Some(&(due, obs)) = self.held.front()
            && due <= now
        {
            self.held.pop_front();
            return Ok(Some(obs));
        }
        loop {
            let Some(mut obs) = self.inner.poll(now)? else {
                return Ok(None);
            };
            let p = self.plan;
            if self.rng.chance(p.drop) {
                bump(&mut self.counts.dropped);
                continue;
            }
            if self.rng.chance(p.delay) {
                if self.held.push_back((now + p.delay_by, obs)).is_ok() {
                    bump(&mut self.counts.delayed);
                } else {
                    bump(&mut self.counts.dropped);
                }
                continue;
            }
            let mut touched = false;
            if self.rng.chance(p.stale) {
                obs.time = obs.time - p.stale_by;
                bump(&mut self.counts.stale);
                touched = true;
            }
            if self.rng.chance(p.nan) {
                obs.position.x = f32::NAN;
                obs.position.y = f32::NAN;
                bump(&mut self.counts.nan);
                touched = true;
            }
            if !touched {
                bump(&mut self.counts.passed);
            }
            return Ok(Some(obs));
        }
    }
}

/// A [`PoseSource`] wrapper: a dropped pose is a `Timeout` error, a stale one repeats the
/// previous pose with its old stamp, a NaN one has NaN coordinates.
#[derive(Clone, Debug)]
pub struct FaultyPoses<P> {
    inner: P,
    plan: FaultPlan,
    rng: SplitMix64,
    last: Option<StampedPose>,
    counts: FaultCounts,
}

impl<P> FaultyPoses<P> {
    /// Wraps `inner`, injecting `plan` (its `delay` is not used) seeded by `seed`.
    pub fn new(inner: P, plan: FaultPlan, seed: u64) -> Self {
        Self {
            inner,
            plan,
            rng: SplitMix64::new(seed),
            last: None,
            counts: FaultCounts::default(),
        }
    }
    /// What was injected so far.
    pub const fn counts(&self) -> &FaultCounts {
        &self.counts
    }
    /// The wrapped source.
    pub const fn inner(&self) -> &P {
        &self.inner
    }
    /// The wrapped source, to steer it (the simulator's walking robot is its own odometry).
    pub fn inner_mut(&mut self) -> &mut P {
        &mut self.inner
    }
}

/// Errors of [`FaultyPoses`]: the inner source's, or an injected timeout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultyPoseError<E> {
    /// The wrapped source failed.
    Inner(E),
    /// The pose was dropped by the injector.
    Injected,
}

impl<E: crate::Error> crate::Error for FaultyPoseError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Inner(e) => e.kind(),
            Self::Injected => ErrorKind::Timeout,
        }
    }
}

impl<P: PoseSource> PoseSource for FaultyPoses<P> {
    type Error = FaultyPoseError<P::Error>;
    fn pose_at(&mut self, t: Instant) -> Result<StampedPose, Self::Error> {
        let mut sp = self.inner.pose_at(t).map_err(FaultyPoseError::Inner)?;
        let p = self.plan;
        if self.rng.chance(p.drop) {
            bump(&mut self.counts.dropped);
            return Err(FaultyPoseError::Injected);
        }
        if self.rng.chance(p.stale)
            && let Some(prev) = self.last
        {
            bump(&mut self.counts.stale);
            return Ok(prev);
        }
        if self.rng.chance(p.nan) {
            sp.pose.x = f32::NAN;
            sp.pose.y = f32::NAN;
            bump(&mut self.counts.nan);
            return Ok(sp);
        }
        bump(&mut self.counts.passed);
        self.last = Some(sp);
        Ok(sp)
    }
}

#[cfg(test)]
#[path = "fault_tests.rs"]
mod tests;
