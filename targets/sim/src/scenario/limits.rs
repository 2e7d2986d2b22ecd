//! The limits of a scenario file, each a named constant, and the checks fields are read
//! through: a value outside its range is refused where it is written, with the range, its unit
//! and the value seen (`docs/limits.md` has the whole table). The limits keep every run
//! bounded: a world of at most [`MAX_AISLES`] aisles of [`MAX_VINES_PER_ROW`] vines, at most
//! [`MAX_TIME_S`] of simulated time per trial and [`MAX_TRIALS`] trials.

use serde::Deserialize;
use serde::de::{Deserializer, Error as _};

/// Largest scenario file read, bytes.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;
/// Most trials of a run.
pub const MAX_TRIALS: u32 = 10_000;
/// Most aisles of a world.
pub const MAX_AISLES: u32 = 10;
/// Most vines in a row.
pub const MAX_VINES_PER_ROW: u32 = 1_000;
/// Most explicitly placed objects.
pub const MAX_OBJECTS: usize = 20_000;
/// Most scheduled faults.
pub const MAX_FAULTS: usize = 1_000;
/// Farthest an object may stand from the world's origin along either axis, metres.
pub const MAX_COORDINATE_M: f64 = 10_000.0;
/// Narrowest and widest rendered image (`render_width_px`, `render-scenes --width`), pixels.
pub const RENDER_WIDTH_PX: (u32, u32) = (64, 1280);
/// Longest simulated time of a trial, seconds (two hours).
pub const MAX_TIME_S: f64 = 7_200.0;

/// The most work one `sim` run may plan with the oracle detector: trials × frames a trial
/// (`max_time_s` × `frame_hz`) × objects in the world, object-frames (about 20 ns each, all
/// of a trial's work included).
pub const MAX_OBJECT_FRAMES: f64 = 2e10;
/// The most work one `sim` run may plan with the `render` detector: trials × frames a trial
/// × pixels a frame, pixel-frames (about 0.7 µs each, rendering and segmenting).
pub const MAX_PIXEL_FRAMES: f64 = 1e10;

/// A number as an error message shows it: short, whatever its size.
pub(super) fn show(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

macro_rules! real {
    ($(#[$m:meta])* $name:ident, $lo:expr, $hi:expr, $unit:literal) => {
        $(#[$m])*
        pub(super) fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
            let v = f64::deserialize(d)?;
            if v.is_finite() && ($lo..=$hi).contains(&v) {
                Ok(v)
            } else {
                Err(D::Error::custom(format!(
                    "must be a finite number from {} to {} {}, got {}",
                    show($lo),
                    show($hi),
                    $unit,
                    show(v)
                )))
            }
        }
    };
}

macro_rules! count {
    ($(#[$m:meta])* $name:ident, $lo:expr, $hi:expr, $unit:literal) => {
        $(#[$m])*
        pub(super) fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
            // Read at full width, so a value past u32 is reported, never cut.
            let v = i64::deserialize(d)?;
            match u32::try_from(v) {
                Ok(n) if ($lo..=$hi).contains(&n) => Ok(n),
                _ => Err(D::Error::custom(format!(
                    "must be a whole number from {} to {} {}, got {v}",
                    $lo, $hi, $unit
                ))),
            }
        }
    };
}

real!(probability, 0.0, 1.0, "(a probability)");
real!(short_duration, 0.0, 60.0, "seconds");
real!(spacing, 0.2, 10.0, "metres");
real!(row_spacing, 1.0, 20.0, "metres");
real!(jitter, 0.0, 0.5, "metres");
real!(coordinate, -MAX_COORDINATE_M, MAX_COORDINATE_M, "metres");
real!(trunk_range, 0.3, 50.0, "metres");
real!(frame_hz, 0.1, 30.0, "frames per second");
real!(depth_error, 0.0, 1.0, "metres at 1 m");
real!(per_frame, 0.0, 100.0, "detections per frame");
real!(fog, 0.0, 1_000.0, "metres (0 = clear)");
real!(task_s, 0.01, 3_600.0, "seconds");
real!(max_time, 1.0, MAX_TIME_S, "seconds");
real!(at_s, 0.0, MAX_TIME_S, "seconds");
real!(jump, 0.0, 100.0, "metres");
real!(slip, -100.0, 100.0, "metres");
real!(turn, -std::f64::consts::PI, std::f64::consts::PI, "radians");
real!(heading_drift_value, 0.0, 0.1, "radians per metre");
real!(scale_drift_value, 0.0, 0.5, "(a fraction)");
real!(fault_s_value, 0.0, 3_600.0, "seconds");
count!(render_width, RENDER_WIDTH_PX.0, RENDER_WIDTH_PX.1, "pixels");
count!(aisles, 1, MAX_AISLES, "aisles");
count!(vines, 1, MAX_VINES_PER_ROW, "vines");
count!(posts_every, 0, MAX_VINES_PER_ROW, "vines (0 = no posts)");
count!(trials, 1, MAX_TRIALS, "trials");
count!(fault_count, 1, 1_000, "goals or tasks");

pub(super) fn heading_drift<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    heading_drift_value(d).map(Some)
}
pub(super) fn scale_drift<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    scale_drift_value(d).map(Some)
}
pub(super) fn fault_s<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    fault_s_value(d).map(Some)
}

/// A list of at most `max` items (`what` names them in the error).
pub(super) fn bounded<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
    max: usize,
    what: &str,
) -> Result<Vec<T>, D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    if v.len() <= max {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "at most {max} {what}, got {}",
            v.len()
        )))
    }
}

/// A short text (a name or a description): at most 200 characters, one line.
pub(super) fn short_text<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let v = String::deserialize(d)?;
    if v.chars().count() <= 200 && !v.contains(['\n', '\r']) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be one line of at most 200 characters, got {} characters",
            v.chars().count()
        )))
    }
}
