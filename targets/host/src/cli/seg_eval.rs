//! `vinepilot seg-eval`: the trunk model against a folder of images and their masks.

use super::error::{CliError, load_model, usage};
use std::path::PathBuf;

/// The flags of `vinepilot seg-eval`.
#[derive(clap::Args, Debug)]
pub struct SegEvalArgs {
    /// The folder of *.jpg + *_mask.png pairs.
    #[arg(long)]
    dataset: PathBuf,
    /// A trunk segmentation model (ONNX) instead of the shipped one.
    #[arg(long)]
    model: Option<PathBuf>,
}

/// Runs `vinepilot seg-eval`.
pub fn run(a: &SegEvalArgs) -> Result<(), CliError> {
    let mut m = load_model(a.model.as_deref())?;
    let s = vinepilot_perception::eval::evaluate(&mut m, &a.dataset).map_err(usage)?;
    println!("images           {}", s.images);
    println!("IoU              {:.3}", s.iou);
    println!("precision        {:.3}", s.precision);
    println!("recall           {:.3}", s.recall);
    println!(
        "instance recall  {:.3} ({} trunks)",
        s.instance_recall, s.instances
    );
    Ok(())
}
