//! `vinepilot segment`: each image through the trunk model, written as DIR/<stem>_mask.png
//! (0 / 255) at the image's own size.

use super::error::{CliError, load_model, runtime, usage};
use super::paths::{Paths, with_suffix};
use super::values::working_px;
use std::collections::HashMap;
use std::ffi::OsString;
use std::path::PathBuf;
use vinepilot_perception::{Rgb, Segmenter, io};

/// The flags of `vinepilot segment`.
#[derive(clap::Args, Debug)]
pub struct SegmentArgs {
    /// Images to segment (JPEG or PNG, any size).
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// A trunk segmentation model (ONNX) instead of the shipped one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// The ONNX trunk model's working resolution: pixels on the frame's longer side, a
    /// multiple of 16 from 64 to 1024 (default 192, the shipped model's; the frame is resized
    /// to it and the scores scaled back).
    #[arg(long, value_parser = working_px)]
    working_px: Option<u32>,
    /// Output folder: DIR/<stem>_mask.png (0 / 255) for each image. Existing masks are only
    /// replaced in vinepilot's own output folder, or with --force.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite existing masks in a folder that holds other things too (a dataset's own
    /// `*_mask.png` are ground truth: think twice).
    #[arg(long)]
    force: bool,
}

/// Each image's mask name, `<stem>_mask.png` (the stem's bytes kept); two images of one stem
/// are refused.
fn mask_names(images: &[PathBuf]) -> Result<Vec<OsString>, CliError> {
    let mut by_name: HashMap<OsString, &PathBuf> = HashMap::new();
    let mut names = Vec::new();
    for p in images {
        let stem = p
            .file_stem()
            .ok_or_else(|| usage(format!("{}: expected an image file", p.display())))?;
        let n = with_suffix(stem, "_mask.png");
        if let Some(other) = by_name.insert(n.clone(), p) {
            return Err(usage(format!(
                "{} and {} would both write {}; segment them into different --out folders",
                other.display(),
                p.display(),
                std::path::Path::new(&n).display()
            )));
        }
        names.push(n);
    }
    Ok(names)
}

/// Runs `vinepilot segment`.
pub fn run(a: &SegmentArgs) -> Result<(), CliError> {
    let names = mask_names(&a.images)?;
    // Every image's header (and a JPEG's end) before the model loads or a mask is written.
    for p in &a.images {
        vinepilot_perception::limits::check_image(p, "image").map_err(usage)?;
    }
    let mut paths = Paths::new("segment", a.force);
    for p in &a.images {
        paths.input("IMAGE", p)?;
    }
    if let Some(m) = &a.model {
        paths.input("--model", m)?;
    }
    paths.out_dir(&a.out, &names)?;
    paths.check()?;
    let mut m = load_model(a.model.as_deref(), a.working_px)?;
    for (p, name) in a.images.iter().zip(&names) {
        let rgb = io::read_rgb(p).map_err(usage)?;
        let mut scores = vec![0u8; (rgb.width * rgb.height) as usize];
        m.segment(
            &Rgb {
                width: rgb.width,
                height: rgb.height,
                data: &rgb.data,
            },
            &mut scores,
        )
        .map_err(|e| runtime(format!("{}: {e}", p.display())))?;
        let bin: Vec<u8> = scores
            .iter()
            .map(|&s| if s >= 128 { 255 } else { 0 })
            .collect();
        let out = a.out.join(name);
        let img = image::GrayImage::from_raw(rgb.width, rgb.height, bin).ok_or_else(|| {
            runtime(format!(
                "{}: the mask does not match the image's size",
                p.display()
            ))
        })?;
        img.save(&out)
            .map_err(|e| runtime(format!("cannot write {}: {e}", out.display())))?;
        crate::say!("{}", out.display());
    }
    Ok(())
}
