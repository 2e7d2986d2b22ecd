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
        f.write_str(&one_line(m))
    }
}

impl std::error::Error for CliError {}

/// Most characters of an error line (a longer one is cut in the middle).
pub const MAX_MESSAGE_CHARS: usize = 240;

/// `m` as one line: its lines joined with "; ", every word over 120 characters (not a path,
/// but a quoted key or value) cut to its first 40 and last 10 (a quoted key or value may be megabytes long), and the whole at most
/// [`MAX_MESSAGE_CHARS`].
pub fn one_line(m: &str) -> String {
    // Every other line or page break (\r, \u{85}, \u{2028}) and every control character
    // (an escape sequence would act on the terminal) is written escaped.
    let joined = m
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
        .chars()
        .flat_map(|c| {
            let odd = c.is_control() || matches!(c, '\u{2028}' | '\u{2029}');
            let s: String = if odd {
                c.escape_default().collect()
            } else {
                c.to_string()
            };
            s.chars().collect::<Vec<_>>()
        })
        .collect::<String>();
    let words: Vec<String> = joined
        .split(' ')
        .map(|w| {
            let n = w.chars().count();
            if n <= 120 {
                w.to_string()
            } else {
                let head: String = w.chars().take(40).collect();
                let tail: String = w.chars().skip(n - 10).collect();
                format!("{head}…({n} characters)…{tail}")
            }
        })
        .collect();
    let line = words.join(" ");
    let n = line.chars().count();
    if n <= MAX_MESSAGE_CHARS {
        return line;
    }
    let head: String = line.chars().take(MAX_MESSAGE_CHARS - 50).collect();
    let tail: String = line.chars().skip(n - 47).collect();
    format!("{head} … {tail}")
}

/// A usage error (exit code 2).
pub fn usage(m: impl Into<String>) -> CliError {
    CliError::Usage(m.into())
}

/// A runtime failure (exit code 1).
pub fn runtime(m: impl Into<String>) -> CliError {
    CliError::Runtime(m.into())
}

/// The shipped trunk model, or the one at `path` (a path that does not load is bad input), run
/// at `working_px` pixels on the frame's longer side (default: the shipped model's 192).
pub fn load_model(
    path: Option<&std::path::Path>,
    working_px: Option<u32>,
) -> Result<vinepilot_perception::onnx::OnnxSegmenter, CliError> {
    use vinepilot_perception::onnx::OnnxSegmenter;
    let mut m = match path {
        Some(p) => OnnxSegmenter::from_path(p).map_err(usage)?,
        // The shipped model is part of the binary: failing to load it is not the user's input.
        None => OnnxSegmenter::shipped().map_err(runtime)?,
    };
    if let Some(px) = working_px {
        m.max_side = px;
    }
    Ok(m)
}
