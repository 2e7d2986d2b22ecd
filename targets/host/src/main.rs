//! `vinepilot`: the command line on the companion computer.
//!
//! `sim` walks a simulated vineyard with the real navigation core and measures it;
//! `scenarios` lists and prints the built-in scenarios; `demo` feeds a fixed row through the
//! core; `detect`, `segment` and `seg-eval` find trunks in real frames; `render-scenes` makes
//! synthetic training data. Replay comes with its issue.

use vinepilot::{demo, report, run, scenario};

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;
use vinepilot_core::Config;

/// Vineyard navigation for legged robots: RGB-D trunk detections to waypoints that stop the
/// robot abreast of every vine.
#[derive(Parser, Debug)]
#[command(name = "vinepilot", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Which algorithm variants to run.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Profile {
    /// The paper's algorithms as written (Algorithm 1, Algorithm 2, eq. (2)).
    Paper,
    /// vinepilot's improved variants (nearest-trunk clustering, mask-median depth, TLS row).
    Robust,
}

impl Profile {
    fn config(self) -> Config {
        match self {
            Profile::Paper => Config::paper(),
            Profile::Robust => Config::robust(),
        }
    }
}

impl Profile {
    fn name(self) -> &'static str {
        match self {
            Profile::Paper => "paper",
            Profile::Robust => "robust",
        }
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Walk a simulated vineyard with the real navigation core, measure it, and write
    /// DIR/report.json and DIR/map.svg. With no flags: a 20-vine field row with a HyQReal-like
    /// robot.
    Sim(SimArgs),
    /// Find the trunks in one RGB-D frame: write DIR/trunks.json (pixel, depth, 3-D point in the
    /// camera optical frame, quality) and DIR/overlay.png.
    Detect(DetectArgs),
    /// Segment images with the trunk model: DIR/<stem>_mask.png (0 / 255) at each image's size.
    Segment(SegmentArgs),
    /// Evaluate the trunk model on a folder of *.jpg + *_mask.png pairs: pixel IoU, precision,
    /// recall, and instance recall.
    SegEval {
        /// The folder.
        #[arg(long)]
        dataset: PathBuf,
        /// A trunk segmentation model (ONNX) instead of the shipped one.
        #[arg(long)]
        model: Option<PathBuf>,
    },
    /// Render random vineyard scenes with ground-truth masks (synthetic training data):
    /// DIR/scene-NNNNN.jpg, _mask.png (0 / 255) and _depth.png (16-bit mm).
    RenderScenes {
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
    },
    /// Replay an event log (`.vplog`, from `sim --record`) through the navigator, as the
    /// firmware does, and write the command stream it produces.
    Replay {
        /// The event log.
        log: PathBuf,
        /// Where to write the command stream (framed `Downlink` messages).
        #[arg(long, value_name = "CMDS")]
        out: PathBuf,
        /// Also compare the stream with this one (e.g. the firmware's) and fail, naming the
        /// first differing frame, unless they are byte-identical.
        #[arg(long, value_name = "CMDS")]
        compare: Option<PathBuf>,
    },
    /// List the built-in scenarios, or print one (`vinepilot scenarios show NAME`) to copy and
    /// change.
    Scenarios {
        #[command(subcommand)]
        action: Option<ScenariosAction>,
    },
    /// Feed a fixed vineyard row of noisy observations through the core and print the trunks,
    /// the row and the waypoints it finds.
    Demo {
        /// Algorithm variants.
        #[arg(long, value_enum, default_value_t = Profile::Robust)]
        profile: Profile,
        /// Vines on each side of the aisle (1–30).
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=30))]
        vines: u32,
        /// Distance between vines along the row, metres.
        #[arg(long, default_value_t = 0.8, value_parser = positive_metres)]
        spacing_m: f32,
        /// Width of the aisle between the two sides of the row, metres.
        #[arg(long, default_value_t = 2.5, value_parser = positive_metres)]
        aisle_m: f32,
        /// Frames each vine is seen in (the core confirms a trunk after more than 2).
        #[arg(long, default_value_t = 5)]
        frames: u32,
        /// Observation noise, metres (uniform ±).
        #[arg(long, default_value_t = 0.02, value_parser = non_negative_metres)]
        noise_m: f32,
        /// Seed of the observation noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

/// Parses a finite, positive length in metres.
fn positive_metres(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a finite length greater than 0 (metres)"
        )),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a finite, positive scale (metres per depth unit).
fn positive_scale(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a finite scale greater than 0 (metres per unit)"
        )),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a share in 0–1 as f32.
fn share_f32(s: &str) -> Result<f32, String> {
    share(s).map(|v| v as f32)
}

/// Parses a share in 0–1.
fn share(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Ok(_) => Err(format!("`{s}` must be a share from 0 to 1")),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// Parses a finite, non-negative length in metres.
fn non_negative_metres(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "`{s}` must be a finite length of at least 0 (metres)"
        )),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// The flags of `vinepilot sim`.
#[derive(clap::Args, Debug)]
struct SimArgs {
    /// A built-in scenario name (see `vinepilot scenarios`) or a scenario TOML file.
    #[arg(long, default_value = scenario::DEFAULT)]
    scenario: String,
    /// Trials to run (default: the scenario's own count).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    trials: Option<u32>,
    /// Seed of the run (default: the scenario's own); trial i runs with a seed derived from it.
    #[arg(long)]
    seed: Option<u64>,
    /// Algorithm variants of the core.
    #[arg(long, value_enum, default_value_t = Profile::Robust)]
    profile: Profile,
    /// Run the same scenario and seeds with both profiles and print them side by side
    /// (writes DIR/paper/ and DIR/robust/).
    #[arg(long)]
    compare: bool,
    /// Output directory.
    #[arg(long, default_value = "vinepilot-out")]
    out: PathBuf,
    /// Worker threads (0 = one per core). The report is identical for any count.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Leave wall-clock timing out of report.json (then the file is a pure function of
    /// scenario, profile and seed).
    #[arg(long)]
    no_timing: bool,
    /// Also record what the navigator was fed in the run's first trial as an event log
    /// (`.vplog`), for `vinepilot replay` and the firmware.
    #[arg(long, value_name = "FILE", conflicts_with = "compare")]
    record: Option<PathBuf>,
}

/// The flags of `vinepilot detect`.
#[derive(clap::Args, Debug)]
struct DetectArgs {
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
    /// An Ultralytics YOLOv8-seg ONNX export (e.g. trained on Roboflow) instead of the shipped
    /// model.
    #[arg(long)]
    yolo: Option<PathBuf>,
    /// YOLO: minimum class score, 0–1.
    #[arg(long, default_value_t = 0.25, value_parser = share_f32)]
    yolo_conf: f32,
    /// YOLO: the class indices that are trunks (default: all).
    #[arg(long, value_delimiter = ',')]
    yolo_classes: Vec<usize>,
    /// Output directory.
    #[arg(long, default_value = "vinepilot-out")]
    out: PathBuf,
}

fn detect_command(a: &DetectArgs) -> ExitCode {
    use vinepilot::perception::{self, Rgb, colour::ColourSegmenter, io};
    let fail = |e: String| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    };
    let rgb = match io::read_rgb(&a.rgb) {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    let depth = match io::read_depth(&a.depth) {
        Ok(d) => d,
        Err(e) => return fail(e),
    };
    let camera = match io::read_camera(&a.camera) {
        Ok(c) => c,
        Err(e) => return fail(e),
    };
    let metres: Vec<f32>;
    let made = match &depth.data {
        io::DepthData::Raw16(raw) => vinepilot_core::depth::DepthImage::raw(
            raw,
            depth.width,
            depth.height,
            a.depth_scale.unwrap_or(0.001),
        ),
        io::DepthData::Float(f) => {
            let k = a.depth_scale.unwrap_or(1.0);
            metres = f.iter().map(|v| v * k).collect();
            vinepilot_core::depth::DepthImage::metres(&metres, depth.width, depth.height)
        }
    };
    let dimg = match made {
        Ok(d) => d,
        Err(e) => return fail(format!("{}: {e}", a.depth.display())),
    };
    let mut det: Box<dyn perception::Segmenter> = if a.colour {
        Box::new(ColourSegmenter::default())
    } else if let Some(y) = &a.yolo {
        match vinepilot::perception::yolo::YoloSeg::from_path(y, None) {
            Ok(mut m) => {
                m.params.conf = a.yolo_conf;
                m.params.classes = a.yolo_classes.clone();
                Box::new(m)
            }
            Err(e) => return fail(e),
        }
    } else {
        match load_model(a.model.as_deref()) {
            Ok(m) => Box::new(m),
            Err(e) => return fail(e),
        }
    };
    let frame = Rgb {
        width: rgb.width,
        height: rgb.height,
        data: &rgb.data,
    };
    let cfg = Config::robust().depth;
    let (trunks, scores) = match perception::find_trunks(det.as_mut(), &frame, &dimg, &camera, &cfg)
    {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        return fail(format!("cannot create {}: {e}", a.out.display()));
    }
    let (tj, ov) = (a.out.join("trunks.json"), a.out.join("overlay.png"));
    if let Err(e) = io::write_trunks(&tj, det.name(), rgb.width, rgb.height, &trunks)
        .and_then(|_| io::write_overlay(&ov, &rgb, &scores, &trunks))
    {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    for t in &trunks {
        println!(
            "trunk at pixel ({}, {}): depth {:.3} m, point [{:.3}, {:.3}, {:.3}] m, quality {:.2}",
            t.u, t.v, t.depth_m, t.xyz_m[0], t.xyz_m[1], t.xyz_m[2], t.quality
        );
    }
    println!(
        "{} trunks; wrote {} and {}",
        trunks.len(),
        tj.display(),
        ov.display()
    );
    ExitCode::SUCCESS
}

/// The shipped trunk model, or the one at `path`.
fn load_model(
    path: Option<&std::path::Path>,
) -> Result<vinepilot::perception::onnx::OnnxSegmenter, String> {
    use vinepilot::perception::onnx::OnnxSegmenter;
    match path {
        Some(p) => OnnxSegmenter::from_path(p),
        None => OnnxSegmenter::shipped(),
    }
}

/// The flags of `vinepilot segment`.
#[derive(clap::Args, Debug)]
struct SegmentArgs {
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

fn segment_command(a: &SegmentArgs) -> ExitCode {
    use vinepilot::perception::{Rgb, Segmenter, io};
    let mut m = match load_model(a.model.as_deref()) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        eprintln!("error: cannot create {}: {e}", a.out.display());
        return ExitCode::from(2);
    }
    for p in &a.images {
        let rgb = match io::read_rgb(p) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        let mut scores = vec![0u8; (rgb.width * rgb.height) as usize];
        if let Err(e) = m.segment(
            &Rgb {
                width: rgb.width,
                height: rgb.height,
                data: &rgb.data,
            },
            &mut scores,
        ) {
            eprintln!("error: {}: {e}", p.display());
            return ExitCode::FAILURE;
        }
        let bin: Vec<u8> = scores
            .iter()
            .map(|&s| if s >= 128 { 255 } else { 0 })
            .collect();
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("image");
        let out = a.out.join(format!("{stem}_mask.png"));
        let img = image::GrayImage::from_raw(rgb.width, rgb.height, bin).expect("size matches");
        if let Err(e) = img.save(&out) {
            eprintln!("error: cannot write {}: {e}", out.display());
            return ExitCode::FAILURE;
        }
        println!("{}", out.display());
    }
    ExitCode::SUCCESS
}

/// `vinepilot scenarios ...`
#[derive(Subcommand, Debug)]
enum ScenariosAction {
    /// Print a built-in scenario's TOML.
    Show {
        /// The scenario's name.
        name: String,
    },
}

fn sim_command(args: &SimArgs) -> ExitCode {
    let SimArgs {
        scenario,
        trials,
        seed,
        profile,
        compare,
        out,
        threads,
        no_timing,
        record,
    } = args;
    let (trials, seed, profile, compare, threads, no_timing) =
        (*trials, *seed, *profile, *compare, *threads, *no_timing);
    let sc = match scenario::Scenario::load(scenario) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let profiles: Vec<Profile> = if compare {
        vec![Profile::Paper, Profile::Robust]
    } else {
        vec![profile]
    };
    let mut reports = Vec::new();
    for p in profiles {
        let spec = run::RunSpec {
            scenario: &sc,
            profile: p.name(),
            config: p.config(),
            trials: trials.unwrap_or(sc.trials),
            seed: seed.unwrap_or(sc.seed),
            threads,
            timing: !no_timing,
            progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        };
        let (report, trials) = match run::run(&spec) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        let dir = if compare {
            out.join(p.name())
        } else {
            out.to_path_buf()
        };
        if let Err(e) = run::write_outputs(&dir, &report, &trials) {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
        reports.push((report, dir));
        if let Some(path) = record {
            match vinepilot::vplog::record_first_trial(&spec, path) {
                Ok(msg) => println!("{msg}"),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    }
    let refs: Vec<&report::Report> = reports.iter().map(|(r, _)| r).collect();
    print!("{}", run::summary(&refs));
    for (_, dir) in &reports {
        println!(
            "wrote {} and {}",
            dir.join("report.json").display(),
            dir.join("map.svg").display()
        );
    }
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    match cli.command {
        Command::Sim(args) => sim_command(&args),
        Command::Replay { log, out, compare } => {
            match vinepilot::vplog::replay_file(&log, &out, compare.as_deref()) {
                Ok(msg) => {
                    println!("{msg}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Detect(args) => detect_command(&args),
        Command::Segment(args) => segment_command(&args),
        Command::SegEval { dataset, model } => {
            let mut m = match load_model(model.as_deref()) {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            match vinepilot::perception::eval::evaluate(&mut m, &dataset) {
                Ok(s) => {
                    println!("images           {}", s.images);
                    println!("IoU              {:.3}", s.iou);
                    println!("precision        {:.3}", s.precision);
                    println!("recall           {:.3}", s.recall);
                    println!(
                        "instance recall  {:.3} ({} trunks)",
                        s.instance_recall, s.instances
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::RenderScenes {
            out,
            count,
            seed,
            width,
            fog_share,
        } => {
            let opt = vinepilot::sim::scenes::SceneOptions {
                width_px: width,
                fog_share,
            };
            match vinepilot::sim::scenes::write_set(&out, seed, count, &opt) {
                Ok(()) => {
                    println!("wrote {count} scenes to {}", out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Scenarios { action: None } => {
            for (name, text) in scenario::BUILT_IN {
                let d = scenario::Scenario::parse(text, name)
                    .map(|s| s.description)
                    .unwrap_or_default();
                println!("{name:<16} {d}");
            }
            ExitCode::SUCCESS
        }
        Command::Scenarios {
            action: Some(ScenariosAction::Show { name }),
        } => match scenario::BUILT_IN.iter().find(|(n, _)| *n == name) {
            Some((_, text)) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            None => {
                eprintln!("error: no built-in scenario `{name}`; `vinepilot scenarios` lists them");
                ExitCode::from(2)
            }
        },
        Command::Demo {
            profile,
            vines,
            spacing_m,
            aisle_m,
            frames,
            noise_m,
            seed,
        } => {
            let spec = demo::DemoRow {
                vines,
                spacing_m,
                aisle_m,
                frames,
                noise_m,
                seed,
            };
            match demo::run(&spec, &profile.config()) {
                Ok(r) => {
                    print!("{}", r.text);
                    println!("\n{}", r.summary());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn lengths_are_validated_with_units_in_the_message() {
        assert_eq!(positive_metres("0.8"), Ok(0.8));
        assert!(positive_metres("0").unwrap_err().contains("metres"));
        assert!(positive_metres("nan").is_err());
        assert!(positive_metres("abc").unwrap_err().contains("not a number"));
        assert_eq!(non_negative_metres("0"), Ok(0.0));
        assert!(non_negative_metres("-0.1").is_err());
        let e = Cli::try_parse_from(["vinepilot", "demo", "--spacing-m=-1"]).unwrap_err();
        assert_eq!(e.exit_code(), 2);
    }
}
