//! The checks a scenario file is read through, which [`super::Scenario::parse`] places at the
//! file, line and column of what they refuse:
//!
//! - the value checks of single fields: each refuses an impossible value with a message
//!   naming what was expected;
//! - the camera keys that only one of the two detectors reads ([`unread_camera_key`]): a
//!   scenario that sets one for the detector that would ignore it is refused, so that a file
//!   never says more than what runs. The oracle turns the truth into detections with its own
//!   error knobs (`miss_prob`, `post_detect_prob`, `false_positives_per_frame`,
//!   `depth_bias_m`); the `render` detector draws the world (`render_width_px`,
//!   `render_style`), runs the real segmenter, which makes its own errors, and drops trunks
//!   past `trunk_range_m`. Every `[camera]` field has a default, so the parsed
//!   [`super::Camera`] cannot tell a key that was set from one that was not: this reads the
//!   keys from the TOML itself.
//!
//! No paper step: this is the simulator's set-up.

use super::DetectorKind;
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

/// `[camera]` keys read only by the `oracle` detector.
pub(super) const ORACLE_ONLY: &[&str] = &[
    "miss_prob",
    "post_detect_prob",
    "false_positives_per_frame",
    "depth_bias_m",
];

/// `[camera]` keys read only by the `render` detector.
pub(super) const RENDER_ONLY: &[&str] = &["render_width_px", "trunk_range_m", "render_style"];

/// The first `[camera]` key of `text` that `detector` does not read, with the one-line
/// message that refuses it; `None` if there is none (or the text is not TOML, which the
/// caller has already reported).
pub(super) fn unread_camera_key(
    text: &str,
    detector: DetectorKind,
) -> Option<(&'static str, String)> {
    let table = text.parse::<toml::Table>().ok()?;
    let camera = table.get("camera")?.as_table()?;
    let (unread, reads, other) = match detector {
        DetectorKind::Oracle => (RENDER_ONLY, "render", "oracle"),
        DetectorKind::Render => (ORACLE_ONLY, "oracle", "render"),
    };
    let key = unread.iter().find(|k| camera.contains_key(**k))?;
    Some((
        key,
        format!(
            "{key} is read only by the `{reads}` detector (this one is `{other}`): drop it or set detector = \"{reads}\""
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::DetectorKind;

    fn scenario(camera: &str) -> String {
        format!("schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[camera]\n{camera}")
    }

    #[test]
    fn each_detector_refuses_the_other_ones_keys_and_takes_its_own() {
        for key in ORACLE_ONLY {
            let oracle = scenario(&format!("{key} = 0.2\n"));
            assert_eq!(unread_camera_key(&oracle, DetectorKind::Oracle), None);
            let (k, m) = unread_camera_key(&oracle, DetectorKind::Render).expect(key);
            assert_eq!(k, *key);
            assert!(m.starts_with(&format!("{key} is read only by the `oracle` detector")));
            assert!(m.ends_with("set detector = \"oracle\""), "{m}");
        }
        for (key, value) in RENDER_ONLY.iter().zip(["192", "4", "\"lab\""]) {
            let render = scenario(&format!("{key} = {value}\n"));
            assert_eq!(unread_camera_key(&render, DetectorKind::Render), None);
            let (k, m) = unread_camera_key(&render, DetectorKind::Oracle).expect(key);
            assert_eq!(k, *key);
            assert!(m.contains("(this one is `oracle`)"), "{m}");
        }
        // Keys both read, and no camera table at all, are never refused.
        for both in [
            "range_m = 5",
            "frame_hz = 2",
            "depth_noise_m = 0.01",
            "hole_fraction = 0.2",
        ] {
            for d in [DetectorKind::Oracle, DetectorKind::Render] {
                assert_eq!(unread_camera_key(&scenario(both), d), None, "{both}");
            }
        }
        assert_eq!(
            unread_camera_key("schema = 1\n", DetectorKind::Render),
            None
        );
    }

    #[test]
    fn dotted_and_inline_camera_keys_are_read_too() {
        let dotted = "schema = 1\ncamera.miss_prob = 0.2\n";
        assert_eq!(
            unread_camera_key(dotted, DetectorKind::Render).map(|k| k.0),
            Some("miss_prob")
        );
        let inline = "schema = 1\ncamera = { render_width_px = 128 }\n";
        assert_eq!(
            unread_camera_key(inline, DetectorKind::Oracle).map(|k| k.0),
            Some("render_width_px")
        );
    }
}
