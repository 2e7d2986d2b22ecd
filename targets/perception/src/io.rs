//! Reading frames and cameras, writing results: RGB (PNG or JPEG), depth (16-bit PNG with a
//! scale: REP 118 millimetres = 0.001, TUM RGB-D = 1/5000; or float32 metres in a NumPy `.npy`), and CameraInfo-style camera files
//! (JSON or YAML). Every failure is a message that names the file and what was expected.

use super::TrunkPoint;
use crate::limits::{self, FOCAL_PX, MAX_CAMERA_BYTES, MAX_IMAGE_SIDE, check_side, open_image};
use std::io::Read;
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
    let rgb = open_image(path, "RGB image")?.to_rgb8();
    Ok(RgbFile {
        width: rgb.width(),
        height: rgb.height(),
        data: rgb.into_raw(),
    })
}

/// The samples of a depth image.
pub enum DepthData {
    /// Raw 16-bit samples (0 = no return), to be scaled to metres.
    Raw16(Vec<u16>),
    /// 32-bit float samples (metres as stored, 0 or NaN = no return), to be scaled if asked.
    Float(Vec<f32>),
}

/// A depth image read from a file.
pub struct DepthFile {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The samples.
    pub data: DepthData,
}

impl DepthFile {
    /// The depth as the core reads it, in metres: 16-bit samples times `scale` metres per unit
    /// (default 0.001, millimetres as REP 118), or float samples times `scale` (default 1:
    /// already metres), converted into `buf`. An error names the problem in one line.
    pub fn image<'a>(
        &'a self,
        scale: Option<f32>,
        buf: &'a mut Vec<f32>,
    ) -> Result<vinepilot_core::depth::DepthImage<'a>, String> {
        let made = match &self.data {
            DepthData::Raw16(raw) => vinepilot_core::depth::DepthImage::raw(
                raw,
                self.width,
                self.height,
                scale.unwrap_or(0.001),
            ),
            DepthData::Float(f) => {
                let k = scale.unwrap_or(1.0);
                *buf = f.iter().map(|v| v * k).collect();
                vinepilot_core::depth::DepthImage::metres(buf, self.width, self.height)
            }
        };
        made.map_err(|e| e.to_string())
    }
}

/// Reads a depth image: a single-channel 16-bit PNG, or a 32-bit float NumPy `.npy` array of
/// shape (height, width) (`<f4`; what `np.save` writes for a ROS `32FC1` image).
pub fn read_depth(path: &Path) -> Result<DepthFile, String> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        return read_npy_file(path).map_err(|e| format!("{}: {e}", path.display()));
    }
    let img = open_image(path, "depth image")?;
    match img {
        image::DynamicImage::ImageLuma16(d) => Ok(DepthFile {
            width: d.width(),
            height: d.height(),
            data: DepthData::Raw16(d.into_raw()),
        }),
        other => Err(format!(
            "{}: depth must be a single-channel 16-bit PNG (millimetres, or --depth-scale metres per unit) or a float32 .npy (metres); this one is {:?}",
            path.display(),
            other.color()
        )),
    }
}

/// A depth image's width and height from its header alone (PNG or `.npy`).
pub fn depth_dimensions(path: &Path) -> Result<(u32, u32), String> {
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        return limits::image_dimensions(path, "depth image");
    }
    limits::regular(path, "depth image")?;
    let mut head = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(1 << 16).read_to_end(&mut head))
        .map_err(|e| format!("{}: cannot read the depth image ({e})", path.display()))?;
    let (w, h, _) = npy_header(&head).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((w as u32, h as u32))
}

/// Reads a `.npy` depth file: its header first (at most 64 KiB), then the data only if the
/// shape is within [`MAX_IMAGE_SIDE`] and the file holds exactly that many samples.
fn read_npy_file(path: &Path) -> Result<DepthFile, String> {
    limits::regular(path, "depth image")?;
    let mut f = std::fs::File::open(path).map_err(|e| format!("cannot read it ({e})"))?;
    let len = f
        .metadata()
        .map_err(|e| format!("cannot read it ({e})"))?
        .len();
    let mut head = Vec::new();
    (&mut f)
        .take(1 << 16)
        .read_to_end(&mut head)
        .map_err(|e| format!("cannot read it ({e})"))?;
    let (w, h, start) = npy_header(&head)?;
    let want = start as u64 + 4 * w * h;
    if len != want {
        return Err(format!(
            "{} data bytes for shape ({h}, {w}); expected {}",
            len.saturating_sub(start as u64),
            4 * w * h
        ));
    }
    let mut bytes = head;
    f.read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read it ({e})"))?;
    read_npy_f32(&bytes)
}

/// The width, height and data offset of a `.npy` header of a C-order float32 2-D array, with
/// the shape checked against [`MAX_IMAGE_SIDE`].
fn npy_header(bytes: &[u8]) -> Result<(u64, u64, usize), String> {
    let expected = "expected a NumPy .npy of float32 ('<f4'), C order, shape (height, width)";
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(format!("not a .npy file; {expected}"));
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!(".npy version {v} is not supported; {expected}")),
    };
    let header = bytes
        .get(start..start + hlen)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| format!("truncated .npy header; {expected}"))?;
    let field = |key: &str| {
        let i = header.find(key)? + key.len();
        let rest = header[i..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest)
    };
    let descr = field("'descr'").and_then(|r| r.get(1..4));
    if descr != Some("<f4") {
        return Err(format!("dtype {descr:?}; {expected}"));
    }
    if field("'fortran_order'").is_some_and(|r| r.starts_with("True")) {
        return Err(format!("Fortran order; {expected}"));
    }
    let shape = field("'shape'")
        .and_then(|r| r.strip_prefix('('))
        .and_then(|r| r.split(')').next())
        .ok_or_else(|| format!("no shape in the header; {expected}"))?;
    let dims: Vec<usize> = shape
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("bad shape ({shape}); {expected}"))?;
    let [h, w] = dims[..] else {
        return Err(format!("shape ({shape}) is not 2-D; {expected}"));
    };
    check_side(w as u64, h as u64).map_err(|e| format!("{e}; {expected}"))?;
    Ok((w as u64, h as u64, start + hlen))
}

/// Parses a NumPy `.npy` (version 1–3) holding a C-order little-endian float32 2-D array.
pub fn read_npy_f32(bytes: &[u8]) -> Result<DepthFile, String> {
    let expected = "expected a NumPy .npy of float32 ('<f4'), C order, shape (height, width)";
    let (w, h, start) = npy_header(bytes)?;
    let (w, h) = (w as usize, h as usize);
    let body = &bytes[start..];
    if body.len() != 4 * w * h {
        return Err(format!(
            "{} data bytes for shape ({h}, {w}); {expected}",
            body.len()
        ));
    }
    let data = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok(DepthFile {
        width: w as u32,
        height: h as u32,
        data: DepthData::Float(data),
    })
}

/// A JSON value as an error message quotes it: at most 40 characters.
fn short_json(v: &serde_json::Value) -> String {
    let s = v.to_string();
    if s.chars().count() <= 40 {
        s
    } else {
        format!("{}…", s.chars().take(40).collect::<String>())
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
    let bytes =
        limits::read_bounded(Path::new(spec), MAX_CAMERA_BYTES, "camera file").map_err(|e| {
            format!("{e}; expected a CameraInfo-style YAML/JSON file, or `d435` / `zed`")
        })?;
    let text = String::from_utf8(bytes)
        .map_err(|_| format!("{spec}: the camera file is not UTF-8 text; expected YAML or JSON"))?;
    let (depth, alias) = limits::yaml_shape(&text);
    if alias {
        return Err(format!(
            "{spec}: YAML anchors and aliases (`&name`, `*name`) are not read in a camera file; write the values out"
        ));
    }
    if depth > limits::MAX_CAMERA_NESTING {
        return Err(format!(
            "{spec}: lists and maps nest {depth} deep; a camera file nests at most {} (expected a CameraInfo-style YAML/JSON file)",
            limits::MAX_CAMERA_NESTING
        ));
    }
    let v: serde_json::Value = serde_json::from_str(&text)
        .or_else(|_| serde_yaml_ng::from_str::<serde_json::Value>(&text))
        .map_err(|e| format!("{spec}: not JSON or YAML ({e})"))?;
    let raw = ["K", "k"]
        .iter()
        .find_map(|key| v.get(key))
        .or_else(|| v.get("camera_matrix").and_then(|m| m.get("data")))
        .ok_or_else(|| format!("{spec}: no camera matrix; expected `K: [fx, 0, cx, 0, fy, cy, 0, 0, 1]` (sensor_msgs/CameraInfo) or `camera_matrix: {{data: [...]}}`"))?;
    let k = number_list(raw).ok_or_else(|| {
        format!(
            "{spec}: K must be a list of 9 finite numbers (row-major 3x3), got {}",
            short_json(raw)
        )
    })?;
    let k: [f64; 9] = k.try_into().map_err(|k: Vec<f64>| {
        format!(
            "{spec}: K has {} numbers, expected 9 (row-major 3x3)",
            k.len()
        )
    })?;
    if let Some(i) = k.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "{spec}: K must be 9 finite numbers; element {i} is {}",
            k[i]
        ));
    }
    let dim = |a: &str, b: &str| -> Result<u32, String> {
        let x = v.get(a).or_else(|| v.get(b)).ok_or_else(|| {
            format!("{spec}: expected the image size as `width` and `height` (or `image_width` and `image_height`)")
        })?;
        x.as_u64()
            .filter(|n| (1..=u64::from(MAX_IMAGE_SIDE)).contains(n))
            .map(|n| n as u32)
            .ok_or_else(|| {
                format!(
                    "{spec}: {a} must be a whole number of pixels from 1 to {MAX_IMAGE_SIDE}, got {}",
                    short_json(x)
                )
            })
    };
    let (w, h) = (dim("width", "image_width")?, dim("height", "image_height")?);
    for (name, f) in [("fx", k[0]), ("fy", k[4])] {
        if !(FOCAL_PX.0..=FOCAL_PX.1).contains(&f) {
            return Err(format!(
                "{spec}: {name} must be a focal length from {} to {} pixels, got {f:e}",
                FOCAL_PX.0, FOCAL_PX.1
            ));
        }
    }
    for (name, c, side) in [("cx", k[2], w), ("cy", k[5], h)] {
        if !(0.0..=f64::from(side)).contains(&c) {
            return Err(format!(
                "{spec}: {name} must be inside the image, 0 to {side} pixels, got {c}"
            ));
        }
    }
    Intrinsics::from_k(&k, w, h).map_err(|e| format!("{spec}: {e}"))
}

/// Writes `trunks.json`: the detector, the image size, the trunks and the posts.
///
/// Schema `vinepilot.trunks.v2`: the trunks, and the trellis posts apart (`docs/perception.md`).
pub fn write_trunks(
    path: &Path,
    detector: &str,
    width: u32,
    height: u32,
    trunks: &[TrunkPoint],
    posts: &[TrunkPoint],
) -> Result<(), String> {
    let doc = serde_json::json!({
        "schema": "vinepilot.trunks.v2",
        "detector": detector,
        "width": width,
        "height": height,
        "frame": "camera_optical",
        "trunks": trunks,
        "posts": posts,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())? + "\n";
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Writes an overlay PNG: the RGB image, trunk pixels tinted green and post pixels tinted
/// orange, each trunk's reference pixel marked with a white cross and each post's with an
/// orange one. `post_scores` and `posts` may be empty.
pub fn write_overlay(
    path: &Path,
    rgb: &RgbFile,
    scores: &[u8],
    trunks: &[TrunkPoint],
    post_scores: &[u8],
    posts: &[TrunkPoint],
) -> Result<(), String> {
    let mut img = image::RgbImage::from_raw(rgb.width, rgb.height, rgb.data.clone())
        .ok_or("RGB buffer size")?;
    for (k, (p, s)) in img.pixels_mut().zip(scores).enumerate() {
        if *s >= 128 {
            p.0 = [p.0[0] / 2, p.0[1] / 2 + 127, p.0[2] / 2];
        } else if post_scores.get(k).is_some_and(|&q| q >= 128) {
            p.0 = [p.0[0] / 2 + 127, p.0[1] / 2 + 60, p.0[2] / 4];
        }
    }
    let (w, h) = (rgb.width, rgb.height);
    for (points, colour) in [(trunks, [255, 255, 255]), (posts, [255, 140, 0])] {
        for t in points {
            for d in -6i64..=6 {
                for (x, y) in [(t.u as i64 + d, t.v as i64), (t.u as i64, t.v as i64 + d)] {
                    if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                        img.put_pixel(x as u32, y as u32, image::Rgb(colour));
                    }
                }
            }
        }
    }
    img.save(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
