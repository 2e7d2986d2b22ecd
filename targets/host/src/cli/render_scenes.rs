//! `vinepilot render-scenes`: random vineyard scenes with ground-truth masks and depth, the
//! synthetic training data.

use super::error::{CliError, runtime};
use super::paths::Paths;
use super::values::share;
use std::path::PathBuf;

/// Most scenes one run renders.
pub const MAX_SCENES: u64 = 100_000;
/// The scenes' width range, pixels (the simulator's rendered width).
pub const WIDTH_PX: (u32, u32) = vinepilot_sim::scenario::limits::RENDER_WIDTH_PX;

/// The flags of `vinepilot render-scenes`.
#[derive(clap::Args, Debug)]
pub struct RenderScenesArgs {
    /// Output folder: DIR/scene-NNNNN.jpg, _mask.png (trunks), _post.png (posts) and _depth.png
    /// (mm). A folder from an earlier
    /// run is reused and its files replaced; see --force.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite scene files in a folder that holds other things too.
    #[arg(long)]
    force: bool,
    /// Number of scenes, 1–100000.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=MAX_SCENES))]
    count: u64,
    /// Seed of the set (scene i is a pure function of seed and i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Image width, pixels (the height keeps the camera's aspect).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(WIDTH_PX.0 as i64..=WIDTH_PX.1 as i64))]
    width: u32,
    /// Share of scenes with fog, 0–1.
    #[arg(long, default_value_t = 0.25, value_parser = share)]
    fog_share: f64,
    /// Share of scenes that are a summer row (dense canopy with gaps, cordons and canes, posts
    /// of wood, concrete and steel), 0–1.
    /// Default 0.5; only with --kind field.
    #[arg(long, value_parser = share)]
    summer_share: Option<f64>,
    /// Share of scenes whose row has lost most of its vines (60–100 % missing), 0–1: rows of
    /// posts with few or no trunks. Default 0 (the sets of earlier versions, unchanged).
    #[arg(long, default_value_t = 0.0, value_parser = share)]
    sparse_share: f64,
    /// Share of scenes whose posts look like the trunks (the vines' bark colours and texture,
    /// trunk widths, a post every second or third vine), 0–1: what tells them apart is that a
    /// post is straight, taller and carries no cordon. Default 0 (the sets of earlier
    /// versions, unchanged).
    #[arg(long, default_value_t = 0.0, value_parser = share)]
    lookalike_share: f64,
    /// `field`: summer rows, soils and grasses, hard light (the shipped model's training scenes);
    /// `lab`: the scenes of earlier versions, exactly (the one-class model's before issue 15).
    #[arg(long, value_enum, default_value_t = Kind::Field)]
    kind: Kind,
}

/// `--kind`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Kind {
    Field,
    Lab,
}

/// Runs `vinepilot render-scenes`.
pub fn run(a: &RenderScenesArgs) -> Result<(), CliError> {
    let names: Vec<std::ffi::OsString> = (0..a.count)
        .flat_map(|i| vinepilot_sim::scenes::file_names(i).map(Into::into))
        .collect();
    if matches!(a.kind, Kind::Lab) && a.summer_share.is_some() {
        return Err(super::error::usage(
            "--summer-share applies to field scenes: lab scenes have no summer rows (drop it, or use --kind field)",
        ));
    }
    let mut paths = Paths::new("render-scenes", a.force);
    paths.out_dir(&a.out, &names)?;
    paths.check()?;
    let opt = vinepilot_sim::scenes::SceneOptions {
        width_px: a.width,
        fog_share: a.fog_share,
        summer_share: a.summer_share.unwrap_or(0.5),
        sparse_share: a.sparse_share,
        lookalike_share: a.lookalike_share,
        kind: match a.kind {
            Kind::Field => vinepilot_sim::scenes::SceneKind::Field,
            Kind::Lab => vinepilot_sim::scenes::SceneKind::Lab,
        },
    };
    let step = (a.count / 20).max(1);
    let mut progress = |done: u64| {
        if done.is_multiple_of(step) || done == a.count {
            super::out::progress(&format!("rendered {done}/{} scenes", a.count));
        }
    };
    vinepilot_sim::scenes::write_set(&a.out, a.seed, a.count, &opt, &mut progress)
        .map_err(runtime)?;
    crate::say!("wrote {} scenes to {}", a.count, a.out.display());
    Ok(())
}
