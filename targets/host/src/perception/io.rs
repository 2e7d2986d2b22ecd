//! Reading frames and cameras, writing results: RGB (PNG or JPEG), depth (16-bit PNG with a
//! scale: REP 118 millimetres = 0.001, TUM RGB-D = 1/5000), and CameraInfo-style camera files
//! (JSON or YAML). Every failure is a message that names the file and what was expected.

use super::TrunkPoint;
use std::path::Path;
use vinepilot_core::camera::Intrinsics;

/// An RGB image read from a file.
pub struct RgbFile {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// R G B bytes.
    pub data: Vec<u8>,
}

/// Reads a PNG or JPEG as 8-bit RGB.
pub fn read_rgb(path: &Path) -> Result<RgbFile, String> {
    let img = image::open(path).map_err(|e| {
        format!(
            "{}: cannot read the RGB image ({e}); expected a PNG or JPEG",
            path.display()
        )
    })?;
    let rgb = img.to_rgb8();
    Ok(RgbFile {
        width: rgb.width(),
        height: rgb.height(),
        data: rgb.into_raw(),
    })
}

/// A depth image read from a file: raw 16-bit samples.
pub struct DepthFile {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Raw samples (0 = no return).
    pub data: Vec<u16>,
}

/// Reads a 16-bit single-channel PNG depth image.
pub fn read_depth(path: &Path) -> Result<DepthFile, String> {
    let img = image::open(path).map_err(|e| {
        format!(
            "{}: cannot read the depth image ({e}); expected a 16-bit PNG",
            path.display()
        )
    })?;
    match img {
        image::DynamicImage::ImageLuma16(d) => Ok(DepthFile {
            width: d.width(),
            height: d.height(),
            data: d.into_raw(),
        }),
        other => Err(format!(
            "{}: depth must be a single-channel 16-bit PNG (millimetres, or --depth-scale metres per unit); this one is {:?}",
            path.display(),
            other.color()
        )),
    }
}

fn number_list(v: &serde_json::Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(|x| x.as_f64()).collect()
}

/// A camera by name (`d435`: RealSense D435 640×480; `zed`: ZED HD720) or from a
/// CameraInfo-style file: JSON or YAML with `K` (or `k`, or `camera_matrix: {data}`), row-major
/// `[fx 0 cx; 0 fy cy; 0 0 1]`, and `width`/`height` (or `image_width`/`image_height`).
pub fn read_camera(spec: &str) -> Result<Intrinsics, String> {
    match spec {
        "d435" => return Ok(Intrinsics::realsense_d435_640x480()),
        "zed" => return Ok(Intrinsics::zed_hd720()),
        _ => {}
    }
    let text = std::fs::read_to_string(spec).map_err(|e| format!("{spec}: cannot read the camera file ({e}); expected a CameraInfo-style YAML/JSON file, or `d435` / `zed`"))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .or_else(|_| serde_yaml_ng::from_str::<serde_json::Value>(&text))
        .map_err(|e| format!("{spec}: not JSON or YAML ({e})"))?;
    let k = ["K", "k"]
        .iter()
        .find_map(|key| v.get(key).and_then(number_list))
        .or_else(|| v.get("camera_matrix").and_then(|m| m.get("data")).and_then(number_list))
        .ok_or_else(|| format!("{spec}: no camera matrix; expected `K: [fx, 0, cx, 0, fy, cy, 0, 0, 1]` (sensor_msgs/CameraInfo) or `camera_matrix: {{data: [...]}}`"))?;
    let k: [f64; 9] = k.try_into().map_err(|k: Vec<f64>| {
        format!(
            "{spec}: K has {} numbers, expected 9 (row-major 3x3)",
            k.len()
        )
    })?;
    let dim = |a: &str, b: &str| {
        v.get(a)
            .or_else(|| v.get(b))
            .and_then(|x| x.as_u64())
            .map(|x| x as u32)
    };
    let (w, h) = (dim("width", "image_width"), dim("height", "image_height"));
    let (Some(w), Some(h)) = (w, h) else {
        return Err(format!(
            "{spec}: expected the image size as `width` and `height` (or `image_width` and `image_height`)"
        ));
    };
    Intrinsics::from_k(&k, w, h).map_err(|e| format!("{spec}: {e}"))
}

/// Writes `trunks.json`: the detector, the image size, and the trunks.
pub fn write_trunks(
    path: &Path,
    detector: &str,
    width: u32,
    height: u32,
    trunks: &[TrunkPoint],
) -> Result<(), String> {
    let doc = serde_json::json!({
        "schema": "vinepilot.trunks.v1",
        "detector": detector,
        "width": width,
        "height": height,
        "frame": "camera_optical",
        "trunks": trunks,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())? + "\n";
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Writes an overlay PNG: the RGB image, trunk pixels tinted green, each trunk's reference
/// pixel marked with a white cross.
pub fn write_overlay(
    path: &Path,
    rgb: &RgbFile,
    scores: &[u8],
    trunks: &[TrunkPoint],
) -> Result<(), String> {
    let mut img = image::RgbImage::from_raw(rgb.width, rgb.height, rgb.data.clone())
        .ok_or("RGB buffer size")?;
    for (p, s) in img.pixels_mut().zip(scores) {
        if *s >= 128 {
            p.0 = [p.0[0] / 2, p.0[1] / 2 + 127, p.0[2] / 2];
        }
    }
    for t in trunks {
        for d in -6i64..=6 {
            for (x, y) in [(t.u as i64 + d, t.v as i64), (t.u as i64, t.v as i64 + d)] {
                if x >= 0 && y >= 0 && (x as u32) < rgb.width && (y as u32) < rgb.height {
                    img.put_pixel(x as u32, y as u32, image::Rgb([255, 255, 255]));
                }
            }
        }
    }
    img.save(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
