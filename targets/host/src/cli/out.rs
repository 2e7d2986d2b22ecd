//! What the subcommands print on standard output, through [`say!`] and [`text`]: a write that
//! fails is an error value, never a panic. A reader that closed the pipe (`vinepilot segment
//! … | head -1`) only stops the printing: the command does all its work and writes all its
//! files, since standard output only says what was done.

use super::error::{CliError, runtime};
use std::io::Write;

/// Prints one line on standard output, or returns from the subcommand with the error.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {
        $crate::cli::out::text(&format!("{}\n", format_args!($($t)*)))?
    };
}

/// Prints one progress line on standard error. Progress only informs: if standard error is
/// closed or fails, the line is dropped and the work goes on (nothing is lost but the line).
pub fn progress(line: &str) {
    let mut err = std::io::stderr().lock();
    if writeln!(err, "{line}").is_err() {
        // Deliberately ignored: see above.
    }
}

/// Writes `s` to standard output.
pub fn text(s: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    match out.write_all(s.as_bytes()).and_then(|()| out.flush()) {
        // The reader left: nothing more is printed, and the work goes on.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(runtime(format!("cannot write to standard output ({e})"))),
        Ok(()) => Ok(()),
    }
}
