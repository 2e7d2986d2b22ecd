//! Time as a value: [`Instant`] and [`Duration`] over integer microseconds.
//!
//! Pattern from smoltcp's `src/time.rs`: the core never reads a clock. Every entry point that
//! needs the time takes `now: Instant` as an argument, so a run is a pure function of its
//! inputs and a recorded log replays exactly.
//!
//! **Epoch:** an [`Instant`] counts microseconds since an epoch chosen by whoever drives the
//! core (the robot's boot, the start of a recording, or the simulator's t = 0). Only
//! differences between instants mean anything to the core. Arithmetic saturates: it never
//! wraps and never panics.

use core::fmt;
use core::ops::{Add, Sub};

/// A point in time, in microseconds since the driver's epoch (see the module doc).
#[derive(
    serde::Serialize,
    serde::Deserialize,
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Instant {
    micros: u64,
}

/// A span of time in microseconds; never negative.
#[derive(
    serde::Serialize,
    serde::Deserialize,
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Duration {
    micros: u64,
}

impl Instant {
    /// The epoch itself (t = 0 µs).
    pub const ZERO: Instant = Instant { micros: 0 };

    /// An instant `micros` µs after the epoch.
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// An instant `millis` ms after the epoch (saturating).
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// An instant `secs` s after the epoch (saturating).
    pub const fn from_secs(secs: u64) -> Self {
        Self {
            micros: secs.saturating_mul(1_000_000),
        }
    }

    /// Microseconds since the epoch.
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// Time elapsed from `earlier` to `self`; zero if `earlier` is later than `self`.
    pub const fn saturating_since(self, earlier: Instant) -> Duration {
        Duration {
            micros: self.micros.saturating_sub(earlier.micros),
        }
    }
}

impl Duration {
    /// No time at all.
    pub const ZERO: Duration = Duration { micros: 0 };
    /// The longest representable span (used as "never").
    pub const MAX: Duration = Duration { micros: u64::MAX };

    /// A span of `micros` µs.
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// A span of `millis` ms (saturating).
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// A span of `secs` s (saturating).
    pub const fn from_secs(secs: u64) -> Self {
        Self {
            micros: secs.saturating_mul(1_000_000),
        }
    }

    /// The span in microseconds.
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// The span in whole milliseconds (rounded down).
    pub const fn as_millis(self) -> u64 {
        self.micros / 1_000
    }

    /// The span in seconds as `f32` (for rates; not used for ordering).
    pub fn as_secs_f32(self) -> f32 {
        // Two steps keep precision for long spans: whole seconds, then the remainder.
        (self.micros / 1_000_000) as f32 + (self.micros % 1_000_000) as f32 * 1e-6
    }
}

impl Add<Duration> for Instant {
    type Output = Instant;
    fn add(self, rhs: Duration) -> Instant {
        Instant {
            micros: self.micros.saturating_add(rhs.micros),
        }
    }
}

impl Sub<Duration> for Instant {
    type Output = Instant;
    fn sub(self, rhs: Duration) -> Instant {
        Instant {
            micros: self.micros.saturating_sub(rhs.micros),
        }
    }
}

impl Sub<Instant> for Instant {
    type Output = Duration;
    /// Saturating difference: zero when `rhs` is later than `self`.
    fn sub(self, rhs: Instant) -> Duration {
        self.saturating_since(rhs)
    }
}

impl Add for Duration {
    type Output = Duration;
    fn add(self, rhs: Duration) -> Duration {
        Duration {
            micros: self.micros.saturating_add(rhs.micros),
        }
    }
}

impl Sub for Duration {
    type Output = Duration;
    fn sub(self, rhs: Duration) -> Duration {
        Duration {
            micros: self.micros.saturating_sub(rhs.micros),
        }
    }
}

impl fmt::Display for Instant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{:06}s",
            self.micros / 1_000_000,
            self.micros % 1_000_000
        )
    }
}

impl fmt::Display for Duration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{:06}s",
            self.micros / 1_000_000,
            self.micros % 1_000_000
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_agree() {
        assert_eq!(Instant::from_secs(2), Instant::from_millis(2_000));
        assert_eq!(Instant::from_millis(3), Instant::from_micros(3_000));
        assert_eq!(Duration::from_secs(1).as_micros(), 1_000_000);
        assert_eq!(Duration::from_micros(2_500).as_millis(), 2);
    }

    #[test]
    fn arithmetic_saturates_instead_of_wrapping() {
        let t = Instant::from_micros(10);
        assert_eq!(t - Duration::from_micros(20), Instant::ZERO);
        assert_eq!(Instant::ZERO - t, Duration::ZERO);
        assert_eq!(
            Instant::from_micros(u64::MAX) + Duration::from_secs(1),
            Instant::from_micros(u64::MAX)
        );
        assert_eq!(Duration::MAX + Duration::from_micros(1), Duration::MAX);
    }

    #[test]
    fn differences_and_ordering() {
        let a = Instant::from_millis(1_500);
        let b = a + Duration::from_millis(250);
        assert!(b > a);
        assert_eq!(b - a, Duration::from_millis(250));
        assert_eq!(a.saturating_since(b), Duration::ZERO);
        assert!((Duration::from_millis(1_250).as_secs_f32() - 1.25).abs() < 1e-6);
    }

    #[test]
    fn display_is_seconds_with_micro_digits() {
        use core::fmt::Write;
        let mut s = heapless::String::<32>::new();
        write!(
            s,
            "{} {}",
            Instant::from_micros(1_000_042),
            Duration::from_millis(5)
        )
        .unwrap();
        assert_eq!(s.as_str(), "1.000042s 0.005000s");
    }
}
