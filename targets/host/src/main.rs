//! `vinepilot`: the command line on the companion computer.
//!
//! Today: `demo` (a fixed row through the real core). The simulator (`sim`), perception
//! (`segment`, `detect`, `seg-eval`) and replay come with their issues.

mod demo;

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

#[derive(Subcommand, Debug)]
enum Command {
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

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    match cli.command {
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
