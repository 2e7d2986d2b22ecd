//! What the subcommands print on standard output, through [`say!`] and [`text`]: a write that
//! fails is an error value, never a panic. A reader that closed the pipe (`vinepilot scenarios
//! | head`) ends the command quietly ([`CliError::Closed`], exit code 0); the files it writes
//! are complete either way, since stdout only says what was done.

use super::error::{CliError, runtime};
use std::io::Write;

/// Prints one line on standard output, or returns from the subcommand with the error.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {
        $crate::cli::out::text(&format!("{}\n", format_args!($($t)*)))?
    };
}

/// Writes `s` to standard output.
pub fn text(s: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    out.write_all(s.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::BrokenPipe => CliError::Closed,
            _ => runtime(format!("cannot write to standard output ({e})")),
        })
}
