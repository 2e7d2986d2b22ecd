//! `vinepilot demo`: a fixed row of noisy observations through the core, and what it finds.

use super::error::{CliError, runtime};
use super::values::{Method, metres_in};

/// Most vines a side of the demo's row.
pub const MAX_VINES: u32 = 30;
/// Most frames each vine is seen in.
pub const MAX_FRAMES: u32 = 100;

/// The flags of `vinepilot demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Algorithm variants: the paper's method or the robust one (`--profile` is an older name
    /// of this option).
    #[arg(long, value_enum, default_value_t = Method::Robust, alias = "profile")]
    method: Method,
    /// Vines on each side of the aisle (1–30).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=MAX_VINES as i64))]
    vines: u32,
    /// Distance between vines along the row, 0.1–10 metres.
    #[arg(long, default_value_t = 0.8, value_parser = |s: &str| metres_in(s, 0.1, 10.0))]
    spacing_m: f32,
    /// Width of the aisle between the two sides of the row, 0.5–20 metres.
    #[arg(long, default_value_t = 2.5, value_parser = |s: &str| metres_in(s, 0.5, 20.0))]
    aisle_m: f32,
    /// Frames each vine is seen in, 1–100 (the core confirms a trunk after more than 2).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=MAX_FRAMES as i64))]
    frames: u32,
    /// Observation noise, 0–1 metres (uniform ±).
    #[arg(long, default_value_t = 0.02, value_parser = |s: &str| metres_in(s, 0.0, 1.0))]
    noise_m: f32,
    /// Seed of the observation noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Runs `vinepilot demo`.
pub fn run(a: &DemoArgs) -> Result<(), CliError> {
    let spec = crate::demo::DemoRow {
        vines: a.vines,
        spacing_m: a.spacing_m,
        aisle_m: a.aisle_m,
        frames: a.frames,
        noise_m: a.noise_m,
        seed: a.seed,
    };
    let r = crate::demo::run(&spec, &a.method.config()).map_err(runtime)?;
    super::out::text(&r.text)?;
    crate::say!("\n{}", r.summary());
    Ok(())
}
