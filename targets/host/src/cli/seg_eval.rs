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
    let mut paths = super::paths::Paths::new("seg-eval", false);
    paths.input_dir("--dataset", &a.dataset)?;
    if let Some(m) = &a.model {
        paths.input("--model", m)?;
    }
    paths.check()?;
    // Every pair's files and sizes before the model runs on any.
    vinepilot_perception::eval::check_dataset(&a.dataset).map_err(usage)?;
    let mut m = load_model(a.model.as_deref())?;
    let s =
        vinepilot_perception::eval::evaluate(&mut m, &a.dataset).map_err(super::error::runtime)?;
    crate::say!("images           {}", s.images);
    crate::say!("IoU              {:.3}", s.iou);
    crate::say!("precision        {:.3}", s.precision);
    crate::say!("recall           {:.3}", s.recall);
    crate::say!(
        "instance recall  {:.3} ({} trunks)",
        s.instance_recall,
        s.instances
    );
    if s.unpaired > 0 {
        crate::say!("skipped          {} *.jpg without a *_mask.png", s.unpaired);
    }
    Ok(())
}
