//! `vinepilot detect`: the trunks and trellis posts of one RGB-D frame (perception's
//! `find_objects` with the chosen segmenter), written as DIR/trunks.json and DIR/overlay.png.

use super::error::{CliError, load_model, runtime, usage};
use super::paths::Paths;
use super::values::{positive_scale, share_f32, working_px};
use std::path::PathBuf;
use vinepilot_core::Config;
use vinepilot_perception::{self as perception, Rgb, colour::ColourSegmenter, io};

/// The flags of `vinepilot detect`.
#[derive(clap::Args, Debug)]
pub struct DetectArgs {
    /// The RGB image (PNG or JPEG).
    #[arg(long)]
    rgb: PathBuf,
    /// The depth image aligned to it: a 16-bit PNG, or float32 metres as a NumPy `.npy`.
    #[arg(long)]
    depth: PathBuf,
    /// The camera: a CameraInfo-style YAML/JSON file with K, width and height, or `d435` / `zed`.
    #[arg(long)]
    camera: String,
    /// Metres per depth unit (default: 0.001 for a 16-bit PNG, millimetres as REP 118; 0.0002
    /// for TUM RGB-D; 1 for float depth, already metres).
    #[arg(long, value_parser = positive_scale)]
    depth_scale: Option<f32>,
    /// Use the colour segmenter (the lab's red balls) instead of the trunk model.
    #[arg(long, conflicts_with_all = ["model", "yolo"])]
    colour: bool,
    /// A trunk segmentation model (ONNX) instead of the shipped one.
    #[arg(long, conflicts_with = "yolo")]
    model: Option<PathBuf>,
    /// The ONNX trunk model's working resolution: pixels on the frame's longer side, a
    /// multiple of 16 from 64 to 1024 (default 192, the shipped model's; the frame is resized
    /// to it and the scores scaled back).
    #[arg(long, value_parser = working_px, conflicts_with_all = ["colour", "yolo"])]
    working_px: Option<u32>,
    /// An Ultralytics YOLOv8-seg ONNX export (e.g. trained on Roboflow) instead of the shipped
    /// model.
    #[arg(long)]
    yolo: Option<PathBuf>,
    /// YOLO: minimum class score, 0–1 (default 0.25); only with --yolo.
    #[arg(long, value_parser = share_f32)]
    yolo_conf: Option<f32>,
    /// YOLO: the class indices that are trunks (default: all); only with --yolo.
    #[arg(long, value_delimiter = ',')]
    yolo_classes: Vec<usize>,
    /// Output folder: DIR/trunks.json and DIR/overlay.png. A folder from an earlier run is
    /// reused and its files replaced; see --force.
    #[arg(long, default_value = "vinepilot-out")]
    out: PathBuf,
    /// Overwrite trunks.json and overlay.png in a folder that holds other things too.
    #[arg(long)]
    force: bool,
}

/// Runs `vinepilot detect`.
pub fn run(a: &DetectArgs) -> Result<(), CliError> {
    if a.yolo.is_none() && (a.yolo_conf.is_some() || !a.yolo_classes.is_empty()) {
        return Err(usage(
            "--yolo-conf and --yolo-classes apply to a YOLO model: give it with --yolo FILE",
        ));
    }
    let mut paths = Paths::new("detect", a.force);
    paths.input("--rgb", &a.rgb)?;
    paths.input("--depth", &a.depth)?;
    if !matches!(a.camera.as_str(), "d435" | "zed") {
        paths.input("--camera", std::path::Path::new(&a.camera))?;
    }
    for (what, m) in [("--model", &a.model), ("--yolo", &a.yolo)] {
        if let Some(m) = m {
            paths.input(what, m)?;
        }
    }
    paths.out_dir(&a.out, &["trunks.json".into(), "overlay.png".into()])?;
    // The camera and the sizes from the headers first, before any folder is made: a mismatch
    // is refused before any pixel is read.
    let camera = io::read_camera(&a.camera).map_err(usage)?;
    let (rw, rh) = perception::limits::check_image(&a.rgb, "RGB image").map_err(usage)?;
    let (dw, dh) = io::depth_dimensions(&a.depth).map_err(usage)?;
    if (rw, rh) != (dw, dh) || (rw, rh) != (camera.width(), camera.height()) {
        return Err(usage(format!(
            "sizes differ: RGB is {rw}x{rh}, depth is {dw}x{dh}, camera is {}x{}; expected all the same",
            camera.width(),
            camera.height()
        )));
    }
    paths.check()?;
    let rgb = io::read_rgb(&a.rgb).map_err(usage)?;
    let depth = io::read_depth(&a.depth).map_err(usage)?;
    let mut buf = Vec::new();
    let dimg = depth
        .image(a.depth_scale, &mut buf)
        .map_err(|e| usage(format!("{}: {e}", a.depth.display())))?;
    let mut det: Box<dyn perception::Segmenter> = if a.colour {
        Box::new(ColourSegmenter::default())
    } else if let Some(y) = &a.yolo {
        let mut m = perception::yolo::YoloSeg::from_path(y, None).map_err(usage)?;
        m.params.conf = a.yolo_conf.unwrap_or(0.25);
        m.set_classes(&a.yolo_classes)
            .map_err(|e| usage(format!("--yolo-classes: {e}")))?;
        Box::new(m)
    } else {
        Box::new(load_model(a.model.as_deref(), a.working_px)?)
    };
    let frame = Rgb {
        width: rgb.width,
        height: rgb.height,
        data: &rgb.data,
    };
    let cfg = Config::robust().depth;
    let found =
        perception::find_objects(det.as_mut(), &frame, &dimg, &camera, &cfg).map_err(runtime)?;
    let (trunks, posts) = (&found.trunks, &found.posts);
    let (tj, ov) = (a.out.join("trunks.json"), a.out.join("overlay.png"));
    io::write_trunks(&tj, det.name(), rgb.width, rgb.height, trunks, posts)
        .and_then(|_| {
            io::write_overlay(
                &ov,
                &rgb,
                &found.trunk_scores,
                trunks,
                &found.post_scores,
                posts,
            )
        })
        .map_err(runtime)?;
    for t in posts {
        crate::say!(
            "post at pixel ({}, {}): depth {:.3} m (not a trunk: no waypoint)",
            t.u,
            t.v,
            t.depth_m
        );
    }
    for t in trunks {
        crate::say!(
            "trunk at pixel ({}, {}): depth {:.3} m, point [{:.3}, {:.3}, {:.3}] m, quality {:.2}",
            t.u,
            t.v,
            t.depth_m,
            t.xyz_m[0],
            t.xyz_m[1],
            t.xyz_m[2],
            t.quality
        );
    }
    let u = found.unmeasured;
    if u.total() > 0 {
        crate::say!(
            "{} trunk instances gave no point: {} without enough valid depth in and around their mask, {} past the frame's {} instances",
            u.total(),
            u.no_depth,
            u.over_capacity,
            vinepilot_core::config::MAX_INSTANCES
        );
    }
    crate::say!(
        "{} trunks, {} posts; wrote {} and {}",
        trunks.len(),
        posts.len(),
        tj.display(),
        ov.display()
    );
    Ok(())
}
