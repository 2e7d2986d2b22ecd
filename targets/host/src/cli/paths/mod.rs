//! The path policy every subcommand follows before it does any work (`docs/limits.md`,
//! "Paths"):
//!
//! - Every input and output path is resolved (absolute, symbolic links followed from the left
//!   as far as the path exists, then `.` and `..` folded by name) and compared; an existing
//!   file is also compared by device and inode, so a hard link is the same file. An output
//!   that is an input, or that is (or holds) an output folder or its mark, is refused.
//! - Two outputs of one run that would land on the same path are refused.
//! - An existing file is not overwritten unless `--force` is given. The exception is the
//!   files of the names the command writes in its own output folder: one that is new or
//!   empty (vinepilot marks it with [`MARKER`], which lists the commands that write there), or
//!   whose mark lists the command, or that another vinepilot command marked and holds none
//!   of this command's names yet (the command then adds itself to the mark). Nothing else in
//!   it is touched.
//! - An output that is a symbolic link or not a regular file is never written through; one
//!   with other hard links only with `--force`.
//! - Every output is checked writable first (an existing file is opened for writing without
//!   truncating it, a folder gets a probe file), and output files' folders before any output
//!   folder is made.
//! - Names keep their bytes (`OsStr`); a non-UTF-8 name is never replaced by a shared one.
//!
//! Every refusal is a usage error (exit code 2), one line, naming the path.
//!
//! This module holds what a command declares ([`Paths`]: its inputs, output folders and
//! output files, each looked at as it is declared) and the helpers on the file system; `check`
//! checks the declared paths as a whole and makes the output folders.

mod check;

use super::error::{CliError, usage};
use std::ffi::OsString;
use std::path::{Component, Path, PathBuf};

/// The marker file a vinepilot output folder holds.
pub const MARKER: &str = ".vinepilot-out";

/// The marker's first line; each further line names a command that writes in the folder.
const MARK_HEAD: &str = "vinepilot output folder";

/// What a subcommand reads and writes, checked as a whole by [`Paths::check`].
pub struct Paths {
    command: &'static str,
    force: bool,
    inputs: Vec<(String, PathBuf)>,
    files: Vec<(String, PathBuf)>,
    dirs: Vec<OutDir>,
}

/// An output folder and the names the command writes in it.
struct OutDir {
    dir: PathBuf,
    names: Vec<OsString>,
    state: DirState,
}

/// What an output folder is to the command, before the run.
#[derive(Clone, Copy, PartialEq, Eq)]
enum DirState {
    /// It does not exist yet, or is empty.
    New,
    /// Its mark lists the command.
    Own,
    /// Another vinepilot command marked it.
    Shared,
    /// It is not a vinepilot output folder.
    Foreign,
}

/// Where `p` points: absolute; from the left, each part that exists is resolved with its
/// symbolic links (so a `..` after a link goes where the kernel goes), and the parts that do
/// not exist yet are added by name, `.` and `..` folded.
pub fn resolve(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map_or_else(|_| p.to_path_buf(), |d| d.join(p))
    };
    let mut cur = PathBuf::new();
    let mut real = true;
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                cur.pop();
            }
            other => {
                cur.push(other);
                if real {
                    match cur.canonicalize() {
                        Ok(c) => cur = c,
                        Err(_) => real = false,
                    }
                }
            }
        }
    }
    cur
}

#[cfg(unix)]
fn file_id(m: &std::fs::Metadata) -> Option<(u64, u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((m.dev(), m.ino(), m.nlink()))
}

#[cfg(not(unix))]
fn file_id(_: &std::fs::Metadata) -> Option<(u64, u64, u64)> {
    None
}

/// The commands `dir`'s mark lists, if it holds a vinepilot mark: a regular file of one link,
/// not a symbolic link, at most 4 KiB, starting with [`MARK_HEAD`].
fn mark_of(dir: &Path) -> Option<Vec<String>> {
    let m = dir.join(MARKER);
    let meta = std::fs::symlink_metadata(&m).ok()?;
    if !meta.is_file() || meta.len() > 4096 || file_id(&meta).is_some_and(|(_, _, n)| n != 1) {
        return None;
    }
    let text = std::fs::read_to_string(&m).ok()?;
    let mut lines = text.lines();
    (lines.next() == Some(MARK_HEAD)).then(|| lines.map(str::to_string).collect())
}

impl Paths {
    /// A policy for `command` (its name marks its output folders); `force` allows existing
    /// files outside the command's own folder to be overwritten.
    pub fn new(command: &'static str, force: bool) -> Self {
        Self {
            command,
            force,
            inputs: Vec::new(),
            files: Vec::new(),
            dirs: Vec::new(),
        }
    }

    fn read_error(what: &str, p: &Path, e: impl std::fmt::Display) -> CliError {
        usage(format!("{what} {}: cannot read it ({e})", p.display()))
    }

    /// An input file the command reads (`what` names the option): it must be a regular file
    /// (a pipe or a device would block or never end).
    pub fn input(&mut self, what: &str, p: &Path) -> Result<(), CliError> {
        let m = std::fs::metadata(p).map_err(|e| Self::read_error(what, p, e))?;
        if !m.is_file() {
            return Err(usage(format!(
                "{what} {}: expected a regular file, got {}",
                p.display(),
                if m.is_dir() {
                    "a folder"
                } else {
                    "a pipe, socket or device"
                }
            )));
        }
        self.inputs.push((what.to_string(), p.to_path_buf()));
        Ok(())
    }

    /// An input folder (`what` names the option).
    pub fn input_dir(&mut self, what: &str, p: &Path) -> Result<(), CliError> {
        let m = std::fs::metadata(p).map_err(|e| Self::read_error(what, p, e))?;
        if !m.is_dir() {
            return Err(usage(format!("{what} {}: expected a folder", p.display())));
        }
        Ok(())
    }

    /// The command's output folder `dir`, in which it writes files named `names` (none: the
    /// folder is only made and marked, as `sim --compare`'s parent folder).
    pub fn out_dir(&mut self, dir: &Path, names: &[OsString]) -> Result<(), CliError> {
        let state = match std::fs::metadata(dir) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => DirState::New,
            Err(e) => return Err(Self::read_error("--out", dir, e)),
            Ok(m) if !m.is_dir() => {
                return Err(usage(format!(
                    "--out {}: is not a folder (a folder is created if missing)",
                    dir.display()
                )));
            }
            Ok(_) => {
                let empty = std::fs::read_dir(dir)
                    .map_err(|e| Self::read_error("--out", dir, e))?
                    .next()
                    .is_none();
                match mark_of(dir) {
                    _ if empty => DirState::New,
                    Some(cmds) if cmds.iter().any(|c| c == self.command) => DirState::Own,
                    Some(_) => DirState::Shared,
                    None => DirState::Foreign,
                }
            }
        };
        self.dirs.push(OutDir {
            dir: dir.to_path_buf(),
            names: names.to_vec(),
            state,
        });
        Ok(())
    }

    /// One output file (`what` names the option).
    pub fn out_file(&mut self, what: &str, p: &Path) -> Result<(), CliError> {
        let raw = p.as_os_str().as_encoded_bytes();
        if p.file_name().is_none() || p.is_dir() || raw.ends_with(b"/") || raw.ends_with(b"/.") {
            return Err(usage(format!(
                "{what} {}: expected a file name, got a folder",
                p.display()
            )));
        }
        self.files.push((what.to_string(), p.to_path_buf()));
        Ok(())
    }
}

/// Checks that a new file can be made in folder `dir` (a probe file, created and removed).
fn probe(what: &str, dir: &Path) -> Result<(), CliError> {
    let fail =
        |e: std::io::Error| usage(format!("{what}: cannot write in {} ({e})", dir.display()));
    for n in 0..16 {
        let p = dir.join(format!(".vinepilot-probe-{}-{n}", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&p)
        {
            Ok(_) => return std::fs::remove_file(&p).map_err(fail),
            // A probe left by a killed run: try another name.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(fail(e)),
        }
    }
    Err(usage(format!(
        "{what}: cannot write in {} (16 probe files of earlier runs are in the way)",
        dir.display()
    )))
}

/// `stem` + `suffix`, keeping the stem's bytes.
pub fn with_suffix(stem: &std::ffi::OsStr, suffix: &str) -> OsString {
    let mut n = stem.to_os_string();
    n.push(suffix);
    n
}

#[cfg(test)]
mod tests;
