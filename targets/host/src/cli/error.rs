//! What a subcommand's failure is ([`CliError`]: bad input, or work that failed), the exit
//! code each kind gets, and what the subcommands share to make one (`load_model`).

/// The exit-code rule, as `--help` shows it.
pub const EXIT_CODES: &str = "Exit codes: 0 success; 2 bad input (an argument, a file that cannot be read or does not parse, a name that does not exist, an output path that cannot be used), nothing done; 1 the work failed on valid input.";

/// Why a subcommand failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CliError {
    /// What was given is wrong; nothing was done (exit code 2).
    Usage(String),
    /// The work failed on valid input (exit code 1).
    Runtime(String),
}

impl CliError {
    /// The process exit code: 2 for a usage error, 1 for a runtime failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Runtime(_) => 1,
        }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (CliError::Usage(m) | CliError::Runtime(m)) = self;
        // One line, whatever the cause printed.
        let line: Vec<&str> = m.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
        f.write_str(&line.join("; "))
    }
}

impl std::error::Error for CliError {}

/// A usage error (exit code 2).
pub fn usage(m: impl Into<String>) -> CliError {
    CliError::Usage(m.into())
}

/// A runtime failure (exit code 1).
pub fn runtime(m: impl Into<String>) -> CliError {
    CliError::Runtime(m.into())
}

/// The shipped trunk model, or the one at `path` (a path that does not load is bad input).
pub fn load_model(
    path: Option<&std::path::Path>,
) -> Result<vinepilot_perception::onnx::OnnxSegmenter, CliError> {
    use vinepilot_perception::onnx::OnnxSegmenter;
    match path {
        Some(p) => OnnxSegmenter::from_path(p).map_err(usage),
        // The shipped model is part of the binary: failing to load it is not the user's input.
        None => OnnxSegmenter::shipped().map_err(runtime),
    }
}
