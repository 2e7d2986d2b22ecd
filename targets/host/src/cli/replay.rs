//! `vinepilot replay`: an event log through the navigator, as the firmware runs it, and the
//! command stream it produces (optionally compared with another).

use super::error::{CliError, usage};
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
}

/// Runs `vinepilot replay`.
pub fn run(a: &ReplayArgs) -> Result<(), CliError> {
    let msg = crate::vplog::replay_file(&a.log, &a.out, a.compare.as_deref()).map_err(usage)?;
    println!("{msg}");
    Ok(())
}
