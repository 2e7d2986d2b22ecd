//! The limits of what perception reads (`docs/limits.md`), and bounded, strict readers: a
//! file's size is checked before it is read, an image's dimensions from its header before its
//! pixels are decoded, and a truncated or corrupt image is an error, never a partial picture.

use std::io::Read;
use std::path::Path;

/// Largest image (RGB, depth or mask) file read, bytes.
pub const MAX_IMAGE_BYTES: u64 = 64 << 20;
/// Widest and tallest image read, pixels (4K cameras are 3840 wide; a bigger limit would let
/// a corrupt image allocate past 200 MB before it is refused).
pub const MAX_IMAGE_SIDE: u32 = 4096;
/// Largest model file read, bytes (YOLOv8l-seg exports are about 180 MB; a bigger file would
/// take more than 200 MB before a refusal).
pub const MAX_MODEL_BYTES: u64 = 160 << 20;
/// Largest camera file read, bytes (a CameraInfo file is a few hundred bytes).
pub const MAX_CAMERA_BYTES: u64 = 64 << 10;
/// Largest class map (`seg-eval --classes`), bytes.
pub const MAX_CLASS_MAP_BYTES: u64 = 64 << 10;
/// Deepest nesting of lists and maps in a camera file (its own is two deep).
pub const MAX_CAMERA_NESTING: usize = 16;

/// How deeply `[`/`{` nest in `text`, outside quoted strings (a YAML parser takes quadratic
/// time on deep flow nesting, so it is refused before parsing).
pub fn nesting_depth(text: &str) -> usize {
    yaml_shape(text).0
}

/// True if `text` has a YAML anchor or alias (`&name`, `*name`) outside quoted strings: a
/// camera file needs none, and aliases expand into gigabytes (a "billion laughs").
pub fn has_yaml_alias(text: &str) -> bool {
    yaml_shape(text).1
}

/// Both at once, in one pass: the deepest nesting, and whether there is an anchor or alias,
/// outside quoted strings.
pub fn yaml_shape(text: &str) -> (usize, bool) {
    let (mut depth, mut max, mut quote) = (0usize, 0usize, None::<char>);
    let (mut escaped, mut alias, mut sigil, mut before) = (false, false, false, ' ');
    for c in text.chars() {
        // `&` or `*` that starts a token (after a space, a bracket, a comma or a colon) and is
        // followed by a name.
        if quote.is_none() && sigil && (c.is_alphanumeric() || c == '_') {
            alias = true;
        }
        sigil = quote.is_none()
            && matches!(c, '&' | '*')
            && (before.is_whitespace() || matches!(before, '[' | ',' | '{' | ':' | '-'));
        before = c;
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' && q == '"' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None => match c {
                '"' | '\'' => quote = Some(c),
                '[' | '{' => {
                    depth += 1;
                    max = max.max(depth);
                }
                ']' | '}' => depth = depth.saturating_sub(1),
                _ => {}
            },
        }
    }
    (max, alias)
}

/// Refuses what is not a regular file (a pipe or a device would block or never end); gives
/// its length, bytes.
pub fn regular(path: &Path, what: &str) -> Result<u64, String> {
    let m = std::fs::metadata(path)
        .map_err(|e| format!("{}: cannot read the {what} ({e})", path.display()))?;
    if !m.is_file() {
        return Err(format!(
            "{}: the {what} must be a regular file, not {}",
            path.display(),
            if m.is_dir() {
                "a folder"
            } else {
                "a pipe, socket or device"
            }
        ));
    }
    Ok(m.len())
}

/// Checks an image file without decoding it: a regular file within the limits, its size
/// from the header, and a JPEG's end-of-image marker. Returns (width, height).
pub fn check_image(path: &Path, what: &str) -> Result<(u32, u32), String> {
    let wh = image_dimensions(path, what)?;
    let jpeg = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .is_ok_and(|r| r.format() == Some(image::ImageFormat::Jpeg));
    if jpeg && !ends_with_eoi(path) {
        return Err(format!(
            "{}: cannot read the {what} (the JPEG is truncated: it has no end-of-image marker)",
            path.display()
        ));
    }
    Ok(wh)
}
/// The range of a camera's focal lengths, pixels.
pub const FOCAL_PX: (f64, f64) = (1.0, 100_000.0);

/// Reads `path` whole if it is at most `max` bytes; `what` names it in errors.
pub fn read_bounded(path: &Path, max: u64, what: &str) -> Result<Vec<u8>, String> {
    regular(path, what)?;
    let f = std::fs::File::open(path)
        .map_err(|e| format!("{}: cannot read the {what} ({e})", path.display()))?;
    let len = f
        .metadata()
        .map_err(|e| format!("{}: cannot read the {what} ({e})", path.display()))?
        .len();
    if len > max {
        return Err(format!(
            "{}: the {what} is {len} bytes; at most {max} are read",
            path.display()
        ));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    f.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("{}: cannot read the {what} ({e})", path.display()))?;
    if bytes.len() as u64 > max {
        return Err(format!(
            "{}: the {what} is over {max} bytes, the most read",
            path.display()
        ));
    }
    Ok(bytes)
}

/// Checks image dimensions against [`MAX_IMAGE_SIDE`].
pub fn check_side(w: u64, h: u64) -> Result<(), String> {
    let max = u64::from(MAX_IMAGE_SIDE);
    if w == 0 || h == 0 || w > max || h > max {
        return Err(format!(
            "the image is {w}x{h} pixels; expected 1 to {max} pixels a side"
        ));
    }
    Ok(())
}

/// An image's width and height from its header alone (the pixels are not read).
pub fn image_dimensions(path: &Path, what: &str) -> Result<(u32, u32), String> {
    let fail = |e: String| format!("{}: cannot read the {what} ({e})", path.display());
    let len = regular(path, what)?;
    if len > MAX_IMAGE_BYTES {
        return Err(fail(format!(
            "it is {len} bytes; at most {MAX_IMAGE_BYTES} are read"
        )));
    }
    let (w, h) = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| fail(e.to_string()))?
        .into_dimensions()
        .map_err(|e| fail(format!("{e}; expected a PNG or JPEG")))?;
    check_side(w.into(), h.into()).map_err(fail)?;
    Ok((w, h))
}

/// Decodes a PNG or JPEG strictly: size-bounded file, dimensions from the header first, and
/// a JPEG must end with its end-of-image marker (a cut JPEG would otherwise decode with its
/// missing part grey). The file is streamed, not held: the decode buffer (at most 4096² × 8
/// bytes, 134 MB) is the peak. `what` names the image in errors.
pub fn open_image(path: &Path, what: &str) -> Result<image::DynamicImage, String> {
    // One line, whatever the decoder said.
    let fail = |e: String| {
        format!(
            "{}: cannot read the {what} ({})",
            path.display(),
            e.split_whitespace().collect::<Vec<_>>().join(" ")
        )
    };
    let (w, h) = check_image(path, what)?;
    let mut reader = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| fail(e.to_string()))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(160 << 20);
    reader.limits(limits);
    let img = reader
        .decode()
        .map_err(|e| fail(format!("{e}; expected a complete PNG or JPEG")))?;
    debug_assert_eq!((img.width(), img.height()), (w, h));
    Ok(img)
}

/// True if the file's last non-zero bytes are a JPEG end-of-image marker (`FF D9`).
fn ends_with_eoi(path: &Path) -> bool {
    use std::io::{Seek, SeekFrom};
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let len = f.metadata().map_or(0, |m| m.len());
    let mut tail = Vec::new();
    if f.seek(SeekFrom::Start(len.saturating_sub(4096))).is_err()
        || f.read_to_end(&mut tail).is_err()
    {
        return false;
    }
    let end = tail.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
    tail[..end].ends_with(&[0xFF, 0xD9])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cut_jpeg_and_an_oversized_header_are_refused() {
        let dir = std::env::temp_dir().join(format!("vp-limits-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = image::RgbImage::from_pixel(64, 48, image::Rgb([120, 80, 40]));
        let full = dir.join("full.jpg");
        img.save(&full).unwrap();
        assert!(open_image(&full, "RGB image").is_ok());
        let bytes = std::fs::read(&full).unwrap();
        let cut = dir.join("cut.jpg");
        std::fs::write(&cut, &bytes[..bytes.len() - 10]).unwrap();
        let e = open_image(&cut, "RGB image").unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        let png = dir.join("p.png");
        img.save(&png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        std::fs::write(&png, &bytes[..bytes.len() - 30]).unwrap();
        assert!(open_image(&png, "RGB image").is_err(), "a cut PNG");
        assert!(check_side(20_000, 20_000).unwrap_err().contains("4096"));
        assert_eq!(nesting_depth("K: [1, 2, {a: \"[[[\"}]"), 2);
        assert_eq!(nesting_depth(&"[".repeat(1000)), 1000);
        assert!(has_yaml_alias("a: &x [1]\nb: *x\n"));
        assert!(!has_yaml_alias("K: [1, 2*3, \"&a\"]\nname: a&b\n"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
