//! `vinepilot sim`: runs a scenario's trials (or both methods' with `--compare`), writes
//! DIR/report.json and DIR/map.svg, prints the summary, and records the first trial's events
//! with `--record`.

use super::error::{CliError, runtime, usage};
use super::paths::Paths;
use super::values::Method;
use crate::{report, run};
use std::path::PathBuf;
use vinepilot_sim::scenario;

/// Most worker threads of a run.
pub const MAX_THREADS: u16 = 256;

/// The flags of `vinepilot sim`.
#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// A built-in scenario name (see `vinepilot scenarios`) or a scenario TOML file.
    #[arg(long, default_value = scenario::DEFAULT)]
    scenario: std::ffi::OsString,
    /// Trials to run (default: the scenario's own count), 1–10000.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=vinepilot_sim::scenario::limits::MAX_TRIALS as i64))]
    trials: Option<u32>,
    /// Seed of the run (default: the scenario's own); trial i runs with a seed derived from it.
    #[arg(long)]
    seed: Option<u64>,
    /// Algorithm variants of the core: the paper's method as written, or vinepilot's robust
    /// one (`--profile` is an older name of this option).
    #[arg(long, value_enum, default_value_t = Method::Robust, alias = "profile")]
    method: Method,
    /// Run the same scenario and seeds with both methods and print them side by side
    /// (writes DIR/paper/ and DIR/robust/).
    #[arg(long)]
    compare: bool,
    /// Output folder: DIR/report.json and DIR/map.svg (with --compare, DIR/paper/ and
    /// DIR/robust/). A folder from an earlier run is reused and its files replaced; see --force.
    #[arg(long, default_value = "vinepilot-out")]
    out: PathBuf,
    /// Overwrite existing files that are not in vinepilot's own output folder (--record's file,
    /// or --out's files in a folder of other things).
    #[arg(long)]
    force: bool,
    /// Worker threads, 0–256 (0 = one per core). The report is identical for any count.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=MAX_THREADS as i64))]
    threads: u16,
    /// Leave wall-clock timing out of report.json (then the file is a pure function of
    /// scenario, method and seed).
    #[arg(long)]
    no_timing: bool,
    /// Also record what the navigator was fed in the run's first trial as an event log
    /// (`.vplog`), for `vinepilot replay` and the firmware.
    #[arg(long, value_name = "FILE", conflicts_with = "compare")]
    record: Option<PathBuf>,
    /// Also record the run's first trial as a rosbag2 MCAP (`render` scenarios): colour, aligned
    /// depth and camera info on the RealSense wrapper's topics, odometry, TF, the operator's
    /// presses and the ground truth; `vinepilot bag` reads it back. Also writes
    /// DIR/vinepilot.mcap.
    #[arg(long, value_name = "FILE", conflicts_with = "compare")]
    bag: Option<PathBuf>,
    /// Also write DIR/vinepilot.mcap: what the navigator saw and decided in the first trial,
    /// for Foxglove (`docs/foxglove.md`).
    #[arg(long, conflicts_with = "compare")]
    foxglove: bool,
}

/// Runs `vinepilot sim`.
pub fn run(a: &SimArgs) -> Result<(), CliError> {
    let sc = scenario::Scenario::load_os(&a.scenario).map_err(|e| usage(e.to_string()))?;
    let shown = std::path::Path::new(&a.scenario).display();
    let methods: Vec<Method> = if a.compare {
        vec![Method::Paper, Method::Robust]
    } else {
        vec![a.method]
    };
    // Both methods with --compare, and the recorded trial once more with --record.
    let trials = a.trials.unwrap_or(sc.trials);
    let again = a.record.is_some() || a.bag.is_some() || a.foxglove;
    let planned = trials * if a.compare { 2 } else { 1 } + u32::from(again);
    sc.check_work(planned)
        .map_err(|e| usage(format!("--scenario {shown}: {e}")))?;
    let dir_of = |p: Method| {
        if a.compare {
            a.out.join(p.name())
        } else {
            a.out.clone()
        }
    };
    let mut paths = Paths::new("sim", a.force);
    if a.scenario.to_str().and_then(scenario::built_in).is_none() {
        paths.input("--scenario", std::path::Path::new(&a.scenario))?;
    }
    if a.compare {
        // The parent of paper/ and robust/ is made and marked as well.
        paths.out_dir(&a.out, &[])?;
    }
    if a.bag.is_some() && sc.camera.detector != scenario::DetectorKind::Render {
        return Err(usage(format!(
            "--bag records the camera's images, which only a `render` scenario makes; {} uses the oracle (try --scenario field-row-rendered)",
            sc.name
        )));
    }
    let foxglove = a.bag.is_some() || a.foxglove;
    for &p in &methods {
        let mut names = vec!["report.json".into(), "map.svg".into()];
        if foxglove {
            names.push("vinepilot.mcap".into());
        }
        paths.out_dir(&dir_of(p), &names)?;
    }
    if let Some(r) = &a.record {
        paths.out_file("--record", r)?;
    }
    if let Some(b) = &a.bag {
        paths.out_file("--bag", b)?;
    }
    paths.check()?;
    let mut reports = Vec::new();
    for p in methods {
        let spec = run::RunSpec {
            scenario: &sc,
            method: p.name(),
            config: p.config(),
            trials,
            seed: a.seed.unwrap_or(sc.seed),
            threads: usize::from(a.threads),
            timing: !a.no_timing,
            progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        };
        let (report, trials) = run::run(&spec).map_err(runtime)?;
        let dir = dir_of(p);
        run::write_outputs(&dir, &report, &trials).map_err(runtime)?;
        reports.push((report, dir));
        if again {
            let fox = foxglove.then(|| dir_of(p).join("vinepilot.mcap"));
            let to = crate::vplog::Recordings {
                vplog: a.record.as_deref(),
                bag: a.bag.as_deref(),
                foxglove: fox.as_deref(),
            };
            let msg = crate::vplog::record_first_trial(&spec, to).map_err(runtime)?;
            crate::say!("{msg}");
        }
    }
    let refs: Vec<&report::Report> = reports.iter().map(|(r, _)| r).collect();
    super::out::text(&run::summary(&refs))?;
    for (_, dir) in &reports {
        crate::say!(
            "wrote {} and {}",
            dir.join("report.json").display(),
            dir.join("map.svg").display()
        );
    }
    Ok(())
}
