//! The path policy every subcommand follows before it does any work (`docs/limits.md`,
//! "Paths"):
//!
//! - Every input and output path is resolved (absolute, symbolic links followed as far as the
//!   path exists) and compared; an existing file is also compared by device and inode, so a
//!   hard link is the same file. An output that is an input is refused.
//! - Two outputs of one run that would land on the same path are refused.
//! - An existing file is not overwritten unless `--force` is given. The exception is the
//!   command's own output folder: one that does not exist yet or is empty (vinepilot creates
//!   it and writes the marker file [`MARKER`] into it), or that holds the marker from an
//!   earlier run. Its files of the names the command writes are replaced; nothing else in it
//!   is touched. A symbolic link there is not written through without `--force`.
//! - Every output is checked writable up front: output folders are created (and marked), and
//!   a probe file is created and removed where a file will be written.
//! - Names keep their bytes (`OsStr`); a non-UTF-8 name is never replaced by a shared one.
//!
//! Every refusal is a usage error (exit code 2), one line, naming the path.

use super::error::{CliError, usage};
use std::collections::HashMap;
use std::ffi::OsString;
use std::path::{Component, Path, PathBuf};

/// The marker file a vinepilot output folder holds.
pub const MARKER: &str = ".vinepilot-out";

/// What a subcommand reads and writes, checked as a whole by [`Paths::check`].
pub struct Paths {
    force: bool,
    inputs: Vec<(String, PathBuf)>,
    outputs: Vec<(String, PathBuf)>,
    dirs: Vec<(PathBuf, bool)>,
}

/// Where `p` points: absolute, with `.` and `..` folded and symbolic links followed as far as
/// the path exists.
pub fn resolve(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map_or_else(|_| p.to_path_buf(), |d| d.join(p))
    };
    // `.` and `..` folded by name first: a path through a folder that does not exist yet
    // still compares equal to the same path written plainly.
    let mut plain = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                plain.pop();
            }
            other => plain.push(other),
        }
    }
    let mut existing = plain.clone();
    let mut rest: Vec<OsString> = Vec::new();
    loop {
        if let Ok(mut out) = existing.canonicalize() {
            out.extend(rest.iter().rev());
            return out;
        }
        match (existing.file_name(), existing.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name.to_os_string());
                existing = parent.to_path_buf();
            }
            _ => return plain,
        }
    }
}

#[cfg(unix)]
fn file_id(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(_: &Path) -> Option<(u64, u64)> {
    None
}

impl Paths {
    /// A policy; `force` allows existing files outside the command's own folder to be
    /// overwritten.
    pub fn new(force: bool) -> Self {
        Self {
            force,
            inputs: Vec::new(),
            outputs: Vec::new(),
            dirs: Vec::new(),
        }
    }

    /// An input the command reads (`what` names the option); it must exist.
    pub fn input(&mut self, what: &str, p: &Path) -> Result<(), CliError> {
        std::fs::metadata(p)
            .map_err(|e| usage(format!("{what} {}: cannot read it ({e})", p.display())))?;
        self.inputs.push((what.to_string(), p.to_path_buf()));
        Ok(())
    }

    /// The command's output folder `dir`, in which it writes files named `names`. The folder
    /// is the command's own when it does not exist yet, is empty, or holds [`MARKER`].
    pub fn out_dir(&mut self, dir: &Path, names: &[OsString]) -> Result<(), CliError> {
        let own = match std::fs::metadata(dir) {
            Err(_) => true,
            Ok(m) if !m.is_dir() => {
                return Err(usage(format!(
                    "--out {}: is a file; expected a folder (it is created if missing)",
                    dir.display()
                )));
            }
            Ok(_) => {
                dir.join(MARKER).exists()
                    || std::fs::read_dir(dir)
                        .map_err(|e| {
                            usage(format!("--out {}: cannot read it ({e})", dir.display()))
                        })?
                        .next()
                        .is_none()
            }
        };
        for n in names {
            self.outputs
                .push((format!("--out {}", dir.display()), dir.join(n)));
        }
        self.dirs.push((dir.to_path_buf(), own));
        Ok(())
    }

    /// One output file (`what` names the option).
    pub fn out_file(&mut self, what: &str, p: &Path) -> Result<(), CliError> {
        if p.file_name().is_none() || p.is_dir() {
            return Err(usage(format!(
                "{what} {}: expected a file name, got a folder",
                p.display()
            )));
        }
        self.outputs.push((what.to_string(), p.to_path_buf()));
        Ok(())
    }

    /// Checks everything, then creates the output folders (marked as the command's own) and
    /// probes that every output can be written. Nothing else is written.
    pub fn check(self) -> Result<(), CliError> {
        let inputs: Vec<_> = self
            .inputs
            .iter()
            .map(|(w, p)| (w, p, resolve(p), file_id(p)))
            .collect();
        let mut seen: HashMap<PathBuf, &str> = HashMap::new();
        for (what, p) in &self.outputs {
            let r = resolve(p);
            let id = file_id(p);
            if let Some((iw, ip, _, _)) = inputs
                .iter()
                .find(|(_, _, ir, iid)| *ir == r || (id.is_some() && *iid == id))
            {
                return Err(usage(format!(
                    "{what}: {} is the input {iw} {}; refusing to overwrite an input",
                    p.display(),
                    ip.display()
                )));
            }
            if let Some(other) = seen.insert(r, what) {
                return Err(usage(format!(
                    "{what} and {other} would both write {}; give them different paths",
                    p.display()
                )));
            }
            let in_own = self
                .dirs
                .iter()
                .any(|(d, own)| *own && p.parent() == Some(d.as_path()));
            if !self.force && !in_own && p.exists() {
                return Err(usage(format!(
                    "{what}: {} exists; pass --force to overwrite it, or choose another path",
                    p.display()
                )));
            }
            let link = std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_symlink());
            if !self.force && link {
                return Err(usage(format!(
                    "{what}: {} is a symbolic link; pass --force to write through it, or remove it",
                    p.display()
                )));
            }
        }
        for (d, own) in &self.dirs {
            std::fs::create_dir_all(d)
                .map_err(|e| usage(format!("--out {}: cannot create it ({e})", d.display())))?;
            if *own {
                std::fs::write(d.join(MARKER), "written by vinepilot; its files are replaced by the next run that writes here\n")
                    .map_err(|e| usage(format!("--out {}: cannot write in it ({e})", d.display())))?;
            }
        }
        for (what, p) in &self.outputs {
            probe(what, p)?;
        }
        Ok(())
    }
}

/// Checks that `p` can be written, without changing an existing file.
fn probe(what: &str, p: &Path) -> Result<(), CliError> {
    let fail = |e: std::io::Error| usage(format!("{what}: cannot write {} ({e})", p.display()));
    if p.exists() {
        std::fs::OpenOptions::new()
            .append(true)
            .open(p)
            .map(drop)
            .map_err(fail)
    } else {
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(p)
            .map_err(fail)?;
        std::fs::remove_file(p).map_err(fail)
    }
}

/// `stem` + `suffix`, keeping the stem's bytes.
pub fn with_suffix(stem: &std::ffi::OsStr, suffix: &str) -> OsString {
    let mut n = stem.to_os_string();
    n.push(suffix);
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vp-paths-{name}-{}", std::process::id()));
        if d.exists() {
            std::fs::remove_dir_all(&d).unwrap();
        }
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_output_that_is_an_input_or_another_output_is_refused() {
        let d = tmp("same");
        let log = d.join("x.vplog");
        std::fs::write(&log, b"log").unwrap();
        let mut p = Paths::new(true);
        p.input("LOG", &log).unwrap();
        p.out_file("--out", &d.join("sub/../x.vplog")).unwrap();
        let e = p.check().unwrap_err();
        assert!(e.to_string().contains("is the input LOG"), "{e}");
        let hard = d.join("hard.vplog");
        std::fs::hard_link(&log, &hard).unwrap();
        let mut p = Paths::new(true);
        p.input("LOG", &log).unwrap();
        p.out_file("--out", &hard).unwrap();
        assert!(p.check().is_err(), "a hard link is the same file");
        let mut p = Paths::new(false);
        p.out_file("--a", &d.join("o")).unwrap();
        p.out_file("--b", &d.join("./o")).unwrap();
        assert!(
            p.check()
                .unwrap_err()
                .to_string()
                .contains("would both write")
        );
        assert_eq!(std::fs::read(&log).unwrap(), b"log");
    }

    #[test]
    fn existing_files_need_force_except_in_the_commands_own_folder() {
        let d = tmp("own");
        let names = [OsString::from("report.json")];
        std::fs::write(d.join("report.json"), b"old").unwrap();
        std::fs::write(d.join("notes.txt"), b"mine").unwrap();
        let mut p = Paths::new(false);
        p.out_dir(&d, &names).unwrap();
        assert!(p.check().unwrap_err().to_string().contains("--force"));
        std::fs::remove_file(d.join("notes.txt")).unwrap();
        let mut p = Paths::new(false);
        p.out_dir(&d, &names).unwrap();
        assert!(
            p.check().is_err(),
            "a folder of the same names is no proof: no marker"
        );
        std::fs::write(d.join(MARKER), b"").unwrap();
        let mut p = Paths::new(false);
        p.out_dir(&d, &names).unwrap();
        p.check().unwrap();
        assert_eq!(std::fs::read(d.join("report.json")).unwrap(), b"old");
        let fresh = tmp("fresh");
        let mut p = Paths::new(false);
        p.out_dir(&fresh, &names).unwrap();
        p.check().unwrap();
        assert!(
            fresh.join(MARKER).exists(),
            "an empty folder becomes the command's own"
        );
        let file = d.join("report.json");
        let mut p = Paths::new(false);
        assert!(p.out_dir(&file, &names).is_err(), "a file is not a folder");
    }
}
