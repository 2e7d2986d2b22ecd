//! `vinepilot render-scenes`: random vineyard scenes with ground-truth masks and depth, the
//! synthetic training data.

use super::error::{CliError, runtime};
use super::values::share;
use std::path::PathBuf;

/// The flags of `vinepilot render-scenes`.
#[derive(clap::Args, Debug)]
pub struct RenderScenesArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Number of scenes.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    count: u64,
    /// Seed of the set (scene i is a pure function of seed and i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Image width, pixels (the height keeps the camera's aspect).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(64..=1280))]
    width: u32,
    /// Share of scenes with fog, 0–1.
    #[arg(long, default_value_t = 0.25, value_parser = share)]
    fog_share: f64,
}

/// Runs `vinepilot render-scenes`.
pub fn run(a: &RenderScenesArgs) -> Result<(), CliError> {
    let opt = vinepilot_sim::scenes::SceneOptions {
        width_px: a.width,
        fog_share: a.fog_share,
    };
    vinepilot_sim::scenes::write_set(&a.out, a.seed, a.count, &opt).map_err(runtime)?;
    println!("wrote {} scenes to {}", a.count, a.out.display());
    Ok(())
}
