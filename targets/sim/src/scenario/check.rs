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
