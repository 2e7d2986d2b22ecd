//! `vinepilot replay`: an event log through the navigator, as the firmware runs it, and the
//! command stream it produces (optionally compared with another).

use super::error::{CliError, usage};
use super::paths::Paths;
use std::path::PathBuf;

/// The flags of `vinepilot replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The event log.
    log: PathBuf,
    /// Where to write the command stream (framed `Downlink` messages).
    #[arg(long, value_name = "CMDS")]
    out: PathBuf,
    /// Also compare the stream with this one (e.g. the firmware's) and fail, naming the
    /// first differing frame, unless they are byte-identical.
    #[arg(long, value_name = "CMDS")]
    compare: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    force: bool,
}

/// Runs `vinepilot replay`.
pub fn run(a: &ReplayArgs) -> Result<(), CliError> {
    let mut paths = Paths::new("replay", a.force);
    paths.input("LOG", &a.log)?;
    if let Some(c) = &a.compare {
        paths.input("--compare", c)?;
    }
    paths.out_file("--out", &a.out)?;
    paths.check()?;
    use crate::vplog::ReplayFailure;
    let msg =
        crate::vplog::replay_file(&a.log, &a.out, a.compare.as_deref()).map_err(|e| match e {
            ReplayFailure::Input(m) => usage(m),
            ReplayFailure::Work(m) => super::error::runtime(m),
        })?;
    crate::say!("{msg}");
    Ok(())
}
