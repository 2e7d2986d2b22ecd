//! A step of `cargo xtask ci` or `bench`: a program (cargo, unless set) with its arguments and
//! environment, run with its output echoed line by line, and the libtest counts it printed.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

/// One command to run.
pub struct Step {
    /// Its name in messages and in the summary.
    pub name: &'static str,
    /// The program to run: cargo, unless set.
    pub program: Option<std::path::PathBuf>,
    /// Its arguments.
    pub args: Vec<String>,
    /// The environment variables set for it.
    pub env: Vec<(&'static str, String)>,
    /// Printed when it fails or cannot start (`""`: nothing).
    pub hint: &'static str,
}

impl Step {
    /// The step with `args` then `more` as its arguments.
    pub fn with_args(mut self, args: &[&str], more: &[&str]) -> Self {
        self.args = args.iter().chain(more).map(|a| a.to_string()).collect();
        self
    }
}

/// The step `name`: cargo with `args`, no environment, no hint.
pub fn step(name: &'static str, args: &[&'static str]) -> Step {
    Step {
        name,
        program: None,
        args: args.iter().map(|a| a.to_string()).collect(),
        env: Vec::new(),
        hint: "",
    }
}

/// Test counts read from libtest's `test result:` lines.
#[derive(Default, Clone, Copy)]
pub struct Counts {
    /// Tests passed.
    pub passed: u64,
    /// Tests failed.
    pub failed: u64,
}

impl Counts {
    /// Adds the counts of one `test result: ok. 12 passed; 0 failed; ...` line.
    fn add_line(&mut self, line: &str) {
        let Some(rest) = line.trim().strip_prefix("test result: ") else {
            return;
        };
        for part in rest.split(';') {
            let mut words = part.split_whitespace().rev();
            let (Some(kind), Some(n)) = (words.next(), words.next()) else {
                continue;
            };
            let Ok(n) = n.parse::<u64>() else { continue };
            match kind {
                "passed" => self.passed += n,
                "failed" => self.failed += n,
                _ => {}
            }
        }
    }
}

/// Runs one step, echoing its output; returns success and the test counts it printed.
pub fn run(s: &Step) -> (bool, Counts) {
    let program: std::ffi::OsString = match &s.program {
        Some(p) => p.clone().into(),
        None => std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()),
    };
    let shown = s
        .program
        .as_ref()
        .map_or("cargo".into(), |p| p.display().to_string());
    println!("\n==> {shown} {}", s.args.join(" "));
    let mut cmd = Command::new(program);
    cmd.args(&s.args).stdout(Stdio::piped());
    for (k, v) in &s.env {
        cmd.env(k, v);
    }
    let mut counts = Counts::default();
    let status = cmd.spawn().and_then(|mut child| {
        if let Some(out) = child.stdout.take() {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                println!("{line}");
                counts.add_line(&line);
            }
        }
        child.wait()
    });
    let ok = match status {
        Ok(st) if st.success() => true,
        Ok(st) => {
            eprintln!("xtask: step `{}` failed ({st})", s.name);
            if !s.hint.is_empty() {
                eprintln!("xtask: hint: {}", s.hint);
            }
            false
        }
        Err(e) => {
            eprintln!("xtask: could not start `{}`: {e}", s.name);
            if !s.hint.is_empty() {
                eprintln!("xtask: hint: {}", s.hint);
            }
            false
        }
    };
    (ok, counts)
}

#[cfg(test)]
mod tests {
    use super::Counts;

    #[test]
    fn libtest_result_lines_are_added_up() {
        let mut c = Counts::default();
        c.add_line("test result: ok. 60 passed; 0 failed; 0 ignored; 0 measured; 0 filtered out; finished in 0.00s");
        c.add_line(
            "test result: FAILED. 4 passed; 1 failed; 0 ignored; 0 measured; 0 filtered out",
        );
        c.add_line("running 3 tests");
        c.add_line("test foo ... ok");
        assert_eq!((c.passed, c.failed), (64, 1));
    }
}
