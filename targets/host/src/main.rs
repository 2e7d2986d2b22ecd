//! `vinepilot`: the command line on the companion computer (the subcommands are in
//! `vinepilot::cli`, one module each).
//!
//! `sim` walks a simulated vineyard with the real navigation core and measures it;
//! `scenarios` lists and prints the built-in scenarios; `replay` runs an event log as the
//! firmware does; `demo` feeds a fixed row through the core; `detect`, `segment` and
//! `seg-eval` find trunks in real frames; `render-scenes` makes synthetic training data.
//!
//! Every failure is one line on stderr, `error: …`, and the exit code follows one rule
//! ([`vinepilot::cli::EXIT_CODES`]): 2 for bad input, 1 for work that failed, 0 for success.

use clap::Parser;
use std::process::ExitCode;
use vinepilot::cli::{self, Cli, CliError};

fn main() -> ExitCode {
    // Off unless RUST_LOG asks: a library's log line would break the one-line error rule, and
    // everything a run must say is in its outputs and its error.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("off")).init();
    let result = match Cli::try_parse() {
        Ok(c) => cli::run(c),
        // Help and version are not errors; clap prints them (a closed stdout is a failure).
        Err(e) if !e.use_stderr() => {
            return if e.print().is_ok() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            };
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            Err(CliError::Usage(
                "a subcommand is required (sim, detect, segment, seg-eval, render-scenes, replay, scenarios, demo); `vinepilot --help` says what each does".into(),
            ))
        }
        // A bad argument: clap's message, first line, as every other usage error.
        // (A missing argument's name is on the indented lines that follow the first.)
        Err(e) => Err(CliError::Usage({
            let text = e.render().to_string();
            let mut lines = text.lines();
            let first = lines.next().unwrap_or("bad arguments").trim_start_matches("error: ");
            let more: Vec<&str> = lines
                .take_while(|l| l.starts_with("  "))
                .map(str::trim)
                .collect();
            if more.is_empty() {
                first.to_string()
            } else {
                format!("{first} {}", more.join(", "))
            }
        })),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
