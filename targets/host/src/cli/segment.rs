//! `vinepilot segment`: each image through the trunk model, written as DIR/<stem>_mask.png
//! (0 / 255) at the image's own size.

use super::error::{CliError, load_model, runtime, usage};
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
    /// Output directory: DIR/<stem>_mask.png (0 / 255) for each image.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `vinepilot segment`.
pub fn run(a: &SegmentArgs) -> Result<(), CliError> {
    let mut m = load_model(a.model.as_deref())?;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| usage(format!("cannot create {}: {e}", a.out.display())))?;
    for p in &a.images {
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
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
        let out = a.out.join(format!("{stem}_mask.png"));
        let img = image::GrayImage::from_raw(rgb.width, rgb.height, bin).ok_or_else(|| {
            runtime(format!(
                "{}: the mask does not match the image's size",
                p.display()
            ))
        })?;
        img.save(&out)
            .map_err(|e| runtime(format!("cannot write {}: {e}", out.display())))?;
        println!("{}", out.display());
    }
    Ok(())
}
