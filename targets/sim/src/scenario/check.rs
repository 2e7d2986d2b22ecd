//! The value checks scenario fields are read through: each refuses an impossible value with a
//! message naming what was expected, which [`super::Scenario::parse`] places at the value's
//! file, line and column.

use serde::Deserialize;
use serde::de::{Deserializer, Error as _};

pub(super) fn one_u32() -> u32 {
    1
}
pub(super) fn one_f64() -> f64 {
    1.0
}

pub(super) fn schema_1<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if v == 1 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "schema must be 1 (this vinepilot reads schema 1), got {v}"
        )))
    }
}

pub(super) fn render_width<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if (64..=1280).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be 64 to 1280 pixels, got {v}"
        )))
    }
}

pub(super) fn probability<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be a probability in 0..1, got {v}"
        )))
    }
}

pub(super) fn bend<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v.abs() < 1.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be in (-1, 1) radians, got {v}"
        )))
    }
}

pub(super) fn short_duration<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..=60.0).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "must be 0 to 60 seconds, got {v}"
        )))
    }
}
