//! `vinepilot seg-eval`: the trunk model against a folder of images and their masks.

use super::error::{CliError, load_model, usage};
use super::values::working_px;
use std::path::PathBuf;
use vinepilot_perception::classes::Classes;

/// The flags of `vinepilot seg-eval`.
#[derive(clap::Args, Debug)]
pub struct SegEvalArgs {
    /// The folder of *.jpg images and their masks: NAME_mask.png (non-zero = trunk) and, where
    /// present, NAME_post.png (non-zero = post); or colour-coded masks read through --classes.
    #[arg(long)]
    dataset: PathBuf,
    /// A class map (TOML): the colours of colour-coded masks as trunk, post, background or
    /// ignore, and the masks' file-name ending (docs/perception.md gives the format).
    #[arg(long)]
    classes: Option<PathBuf>,
    /// A trunk segmentation model (ONNX) instead of the shipped one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// The ONNX trunk model's working resolution: pixels on the frame's longer side, a
    /// multiple of 16 from 64 to 1024 (default 192, the shipped model's; the frame is resized
    /// to it and the scores scaled back).
    #[arg(long, value_parser = working_px)]
    working_px: Option<u32>,
}

/// Runs `vinepilot seg-eval`.
pub fn run(a: &SegEvalArgs) -> Result<(), CliError> {
    let mut paths = super::paths::Paths::new("seg-eval", false);
    paths.input_dir("--dataset", &a.dataset)?;
    if let Some(m) = &a.model {
        paths.input("--model", m)?;
    }
    if let Some(c) = &a.classes {
        paths.input("--classes", c)?;
    }
    paths.check()?;
    let classes = match &a.classes {
        Some(c) => Classes::from_path(c).map_err(usage)?,
        None => Classes::Vinepilot,
    };
    // Every pair's files, sizes and colours before the model runs on any.
    vinepilot_perception::eval::check_dataset(&a.dataset, &classes).map_err(usage)?;
    let mut m = load_model(a.model.as_deref(), a.working_px)?;
    let s = vinepilot_perception::eval::evaluate(&mut m, &a.dataset, &classes)
        .map_err(super::error::runtime)?;
    crate::say!("images           {}", s.images);
    crate::say!("trunk IoU        {:.3}", s.iou);
    crate::say!("trunk precision  {:.3}", s.precision);
    crate::say!("trunk recall     {:.3}", s.recall);
    match s.post_as_trunk {
        Some(t) => crate::say!("posts as trunk   {t:.3} ({} post pixels)", s.post_px),
        None => crate::say!("posts as trunk   - (no post pixels in the masks)"),
    }
    match s.post_iou {
        Some(p) => crate::say!("post IoU         {p:.3}"),
        None if s.post_px > 0 => crate::say!("post IoU         - (the model has no post class)"),
        None => {}
    }
    crate::say!(
        "instance recall  {:.3} ({} trunks)",
        s.instance_recall,
        s.instances
    );
    if s.unpaired > 0 {
        crate::say!(
            "skipped          {} *.jpg without a {}",
            s.unpaired,
            classes.mask_name("*")
        );
    }
    Ok(())
}
