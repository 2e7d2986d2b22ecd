//! Camera images out of ROS 2 messages (paper step 1's input): `sensor_msgs/Image` colour
//! (`rgb8`, `bgr8`, `rgba8`, `bgra8`) and depth (`16UC1` millimetres, `32FC1` metres), and
//! `sensor_msgs/CompressedImage` colour (JPEG, PNG) and depth (image_transport's
//! `compressedDepth`: a 12-byte header and a 16-bit PNG). Every malformed image is an error
//! of one line that names what was wrong; nothing is guessed.

use crate::msgs::{CompressedImage, Image};

/// A decoded colour image: RGB, 3 bytes a pixel, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Colour {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width·height·3` bytes.
    pub rgb: Vec<u8>,
}

/// A decoded depth image, metres (0 = no return).
#[derive(Clone, Debug, PartialEq)]
pub struct Depth {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width·height` depths, metres.
    pub metres: Vec<f32>,
}

/// The colour encodings of `sensor_msgs/Image` read.
pub const COLOUR_ENCODINGS: &str = "rgb8, bgr8, rgba8, bgra8";
/// The depth encodings of `sensor_msgs/Image` read.
pub const DEPTH_ENCODINGS: &str = "16UC1 (mm), 32FC1 (m)";

/// The rows of `msg`, each `row_bytes` long, after checking the step and the data's length.
fn rows(msg: &Image, row_bytes: usize) -> Result<impl Iterator<Item = &[u8]>, String> {
    let (w, h, step) = (msg.width as usize, msg.height as usize, msg.step as usize);
    if w == 0 || h == 0 {
        return Err(format!("a {w}×{h} image"));
    }
    if step < row_bytes {
        return Err(format!(
            "step {step} is less than a row of {w} {} pixels ({row_bytes} bytes)",
            msg.encoding
        ));
    }
    let need = step.saturating_mul(h - 1).saturating_add(row_bytes);
    if msg.data.len() < need {
        return Err(format!(
            "{} bytes of data, less than {h} rows of step {step} ({need} bytes)",
            msg.data.len()
        ));
    }
    Ok(msg.data.chunks(step).take(h).map(move |r| &r[..row_bytes]))
}

/// A colour `sensor_msgs/Image` as RGB.
pub fn colour(msg: &Image) -> Result<Colour, String> {
    let (n, order): (usize, [usize; 3]) = match msg.encoding.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        e => {
            return Err(format!(
                "colour encoding {e:?} is not one of {COLOUR_ENCODINGS}"
            ));
        }
    };
    let w = msg.width as usize;
    // The rows are checked against the data first, so the capacity is bounded by it.
    let rows = rows(msg, w.saturating_mul(n))?;
    let mut rgb = Vec::with_capacity(msg.data.len() / n * 3);
    for row in rows {
        for px in row.chunks_exact(n) {
            rgb.extend(order.iter().map(|&i| px[i]));
        }
    }
    Ok(Colour {
        width: msg.width,
        height: msg.height,
        rgb,
    })
}

/// A depth `sensor_msgs/Image` in metres.
pub fn depth(msg: &Image) -> Result<Depth, String> {
    let w = msg.width as usize;
    let big = msg.is_bigendian != 0;
    let mut metres = Vec::with_capacity(msg.data.len() / 2);
    match msg.encoding.as_str() {
        "16UC1" | "mono16" => {
            for row in rows(msg, w.saturating_mul(2))? {
                metres.extend(row.chunks_exact(2).map(|b| {
                    let v = if big {
                        u16::from_be_bytes([b[0], b[1]])
                    } else {
                        u16::from_le_bytes([b[0], b[1]])
                    };
                    f32::from(v) / 1000.0
                }));
            }
        }
        "32FC1" => {
            for row in rows(msg, w.saturating_mul(4))? {
                metres.extend(row.chunks_exact(4).map(|b| {
                    let a = [b[0], b[1], b[2], b[3]];
                    if big {
                        f32::from_be_bytes(a)
                    } else {
                        f32::from_le_bytes(a)
                    }
                }));
            }
        }
        e => {
            return Err(format!(
                "depth encoding {e:?} is not one of {DEPTH_ENCODINGS}"
            ));
        }
    }
    Ok(Depth {
        width: msg.width,
        height: msg.height,
        metres,
    })
}

/// A compressed colour image (JPEG or PNG) as RGB.
pub fn compressed_colour(msg: &CompressedImage) -> Result<Colour, String> {
    let format = match msg.data.get(..4) {
        Some([0xFF, 0xD8, ..]) => image::ImageFormat::Jpeg,
        Some([0x89, b'P', b'N', b'G']) => image::ImageFormat::Png,
        _ => {
            return Err(format!(
                "compressed format {:?}: the data is neither JPEG nor PNG",
                msg.format
            ));
        }
    };
    let img = image::load_from_memory_with_format(&msg.data, format)
        .map_err(|e| format!("compressed image ({:?}) does not decode: {e}", msg.format))?
        .into_rgb8();
    Ok(Colour {
        width: img.width(),
        height: img.height(),
        rgb: img.into_raw(),
    })
}

/// image_transport's `compressedDepth`: a 12-byte header (format, then two float32
/// quantisation parameters a, b) and a 16-bit PNG: millimetres for `16UC1`, or quantised
/// inverse depth for `32FC1` (depth = a / (v − b), v = 0 no return).
pub fn compressed_depth(msg: &CompressedImage) -> Result<Depth, String> {
    if !msg.format.contains("compressedDepth") {
        return Err(format!(
            "compressed depth format {:?} is not compressedDepth (16UC1 or 32FC1)",
            msg.format
        ));
    }
    let (head, png) = msg
        .data
        .split_at_checked(12)
        .ok_or("compressedDepth data shorter than its 12-byte header")?;
    let a = f32::from_le_bytes([head[4], head[5], head[6], head[7]]);
    let b = f32::from_le_bytes([head[8], head[9], head[10], head[11]]);
    let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .map_err(|e| format!("compressedDepth PNG does not decode: {e}"))?;
    let image::DynamicImage::ImageLuma16(g) = img else {
        return Err("compressedDepth PNG is not 16-bit grey".into());
    };
    let inverse = msg.format.starts_with("32FC1");
    let metres = g
        .as_raw()
        .iter()
        .map(|&v| match (v, inverse) {
            (0, _) => 0.0,
            (v, false) => f32::from(v) / 1000.0,
            (v, true) => a / (f32::from(v) - b),
        })
        .collect();
    Ok(Depth {
        width: g.width(),
        height: g.height(),
        metres,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(enc: &str, w: u32, h: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            encoding: enc.into(),
            width: w,
            height: h,
            step,
            data,
            ..Image::default()
        }
    }

    #[test]
    fn every_colour_encoding_gives_the_same_rgb_and_padding_is_skipped() {
        let want = vec![10, 20, 30, 40, 50, 60];
        let rgb = img("rgb8", 2, 1, 6, want.clone());
        let bgr = img("bgr8", 2, 1, 8, vec![30, 20, 10, 60, 50, 40, 0, 0]);
        let rgba = img("rgba8", 2, 1, 8, vec![10, 20, 30, 255, 40, 50, 60, 255]);
        let bgra = img("bgra8", 2, 1, 8, vec![30, 20, 10, 255, 60, 50, 40, 255]);
        for m in [rgb, bgr, rgba, bgra] {
            assert_eq!(colour(&m).unwrap().rgb, want, "{}", m.encoding);
        }
    }

    #[test]
    fn depth_in_millimetres_and_metres_and_either_byte_order() {
        let mm = img(
            "16UC1",
            2,
            1,
            4,
            [1500u16, 0].iter().flat_map(|v| v.to_le_bytes()).collect(),
        );
        assert_eq!(depth(&mm).unwrap().metres, vec![1.5, 0.0]);
        let mut be = img("32FC1", 1, 1, 4, 2.25f32.to_be_bytes().to_vec());
        be.is_bigendian = 1;
        assert_eq!(depth(&be).unwrap().metres, vec![2.25]);
    }

    #[test]
    fn wrong_encodings_steps_and_lengths_are_errors() {
        assert!(
            colour(&img("yuv422", 2, 1, 4, vec![0; 4]))
                .unwrap_err()
                .contains("yuv422")
        );
        assert!(
            colour(&img("rgb8", 2, 1, 5, vec![0; 6]))
                .unwrap_err()
                .contains("step 5")
        );
        assert!(
            colour(&img("rgb8", 2, 2, 6, vec![0; 7]))
                .unwrap_err()
                .contains("7 bytes")
        );
        assert!(
            depth(&img("rgb8", 1, 1, 3, vec![0; 3]))
                .unwrap_err()
                .contains("rgb8")
        );
        assert!(colour(&img("rgb8", 0, 0, 0, vec![])).is_err());
        let junk = CompressedImage {
            format: "jpeg".into(),
            data: vec![1, 2, 3, 4, 5],
            ..CompressedImage::default()
        };
        assert!(compressed_colour(&junk).unwrap_err().contains("neither"));
        assert!(
            compressed_depth(&junk)
                .unwrap_err()
                .contains("compressedDepth")
        );
    }

    #[test]
    fn compressed_images_decode() {
        let mut png = Vec::new();
        let g =
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 1, vec![1200u16, 0]).unwrap();
        image::DynamicImage::ImageLuma16(g)
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let mut data = vec![0u8; 12];
        data.extend_from_slice(&png);
        let d = CompressedImage {
            format: "16UC1; compressedDepth png".into(),
            data,
            ..CompressedImage::default()
        };
        assert_eq!(compressed_depth(&d).unwrap().metres, vec![1.2, 0.0]);
        let mut jpg = Vec::new();
        image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
            8,
            8,
            image::Rgb([200, 100, 50]),
        ))
        .write_to(
            &mut std::io::Cursor::new(&mut jpg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
        let c = CompressedImage {
            format: "jpeg".into(),
            data: jpg,
            ..CompressedImage::default()
        };
        let out = compressed_colour(&c).unwrap();
        assert_eq!((out.width, out.height), (8, 8));
        assert!((i32::from(out.rgb[0]) - 200).abs() < 6);
    }
}
