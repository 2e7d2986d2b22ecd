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
use std::collections::{HashMap, HashSet};
use std::ffi::OsString;
use std::path::{Component, Path, PathBuf};

/// The marker file a vinepilot output folder holds.
pub const MARKER: &str = ".vinepilot-out";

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
    /// The command's own: new, empty, or marked by an earlier run of the same command.
    own: bool,
    /// Of `names`, those already in the folder.
    existing: HashSet<OsString>,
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
fn file_id(m: &std::fs::Metadata) -> (u64, u64, u64) {
    use std::os::unix::fs::MetadataExt;
    (m.dev(), m.ino(), m.nlink())
}

#[cfg(not(unix))]
fn file_id(_: &std::fs::Metadata) -> (u64, u64, u64) {
    (0, 0, 1)
}

/// The marker's text for `command`.
fn marker_text(command: &str) -> String {
    format!(
        "vinepilot {command}\nThis folder holds the outputs of `vinepilot {command}`; its next run here replaces them.\n"
    )
}

/// True if `dir` holds a marker written by `command`: a regular file, not a link, one name.
fn marked_by(dir: &Path, command: &str) -> bool {
    let m = dir.join(MARKER);
    let Ok(meta) = std::fs::symlink_metadata(&m) else {
        return false;
    };
    if !meta.is_file() || meta.len() > 1024 || file_id(&meta).2 != 1 {
        return false;
    }
    std::fs::read_to_string(&m)
        .is_ok_and(|t| t.lines().next() == Some(&format!("vinepilot {command}")))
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

    /// The command's output folder `dir`, in which it writes files named `names`. The folder
    /// is the command's own when it does not exist yet, is empty, or holds the [`MARKER`] an
    /// earlier run of the same command wrote.
    pub fn out_dir(&mut self, dir: &Path, names: &[OsString]) -> Result<(), CliError> {
        let (own, existing) = match std::fs::metadata(dir) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => (true, HashSet::new()),
            Err(e) => return Err(Self::read_error("--out", dir, e)),
            Ok(m) if !m.is_dir() => {
                return Err(usage(format!(
                    "--out {}: is a file; expected a folder (it is created if missing)",
                    dir.display()
                )));
            }
            Ok(_) => {
                let mut all = HashSet::new();
                for e in std::fs::read_dir(dir).map_err(|e| Self::read_error("--out", dir, e))? {
                    all.insert(
                        e.map_err(|e| Self::read_error("--out", dir, e))?
                            .file_name(),
                    );
                }
                let own = all.is_empty() || marked_by(dir, self.command);
                let wanted: HashSet<&OsString> = names.iter().collect();
                all.retain(|n| wanted.contains(n));
                (own, all)
            }
        };
        self.dirs.push(OutDir {
            dir: dir.to_path_buf(),
            names: names.to_vec(),
            own,
            existing,
        });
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
        self.files.push((what.to_string(), p.to_path_buf()));
        Ok(())
    }

    /// Checks everything, then creates the output folders (marked as the command's own) and
    /// probes that every output can be written. Nothing else is written.
    pub fn check(self) -> Result<(), CliError> {
        let mut by_path: HashMap<PathBuf, (&str, &Path)> = HashMap::new();
        let mut by_id: HashMap<(u64, u64), (&str, &Path)> = HashMap::new();
        for (w, p) in &self.inputs {
            by_path.insert(resolve(p), (w, p));
            if let Ok(m) = std::fs::metadata(p) {
                let (dev, ino, _) = file_id(&m);
                by_id.insert((dev, ino), (w, p));
            }
        }
        let mut seen: HashMap<PathBuf, String> = HashMap::new();
        let mut one = |what: &str, p: &Path, r: PathBuf, exists: bool, own: bool| {
            let meta = if exists {
                std::fs::symlink_metadata(p).ok()
            } else {
                None
            };
            let id = meta.as_ref().map(file_id);
            let input = by_path
                .get(&r)
                .or_else(|| id.and_then(|(dev, ino, _)| by_id.get(&(dev, ino))));
            if let Some((iw, ip)) = input {
                return Err(usage(format!(
                    "{what}: {} is the input {iw} {}; refusing to overwrite an input",
                    p.display(),
                    ip.display()
                )));
            }
            if let Some(other) = seen.insert(r, what.to_string()) {
                return Err(usage(format!(
                    "{what} and {other} would both write {}; give them different paths",
                    p.display()
                )));
            }
            let Some(m) = meta else { return Ok(()) };
            let refuse = |why: &str| Err(usage(format!("{what}: {} {why}", p.display())));
            if m.file_type().is_symlink() {
                if !self.force {
                    return refuse(
                        "is a symbolic link; pass --force to write through it, or remove it",
                    );
                }
            } else if !m.is_file() {
                return refuse("exists and is not a regular file; choose another path");
            }
            if !self.force && !own {
                return refuse("exists; pass --force to overwrite it, or choose another path");
            }
            if !self.force && id.is_some_and(|(_, _, links)| links > 1) {
                return refuse(
                    "has other hard links, which writing would change too; pass --force, or remove it",
                );
            }
            if m.permissions().readonly() {
                return refuse("is read-only; cannot write it");
            }
            Ok(())
        };
        for (what, p) in &self.files {
            let exists = std::fs::symlink_metadata(p).is_ok();
            one(what, p, resolve(p), exists, false)?;
        }
        for d in &self.dirs {
            let rdir = resolve(&d.dir);
            let what = format!("--out {}", d.dir.display());
            for n in &d.names {
                one(
                    &what,
                    &d.dir.join(n),
                    rdir.join(n),
                    d.existing.contains(n),
                    d.own,
                )?;
            }
        }
        for d in &self.dirs {
            let fail = |e: std::io::Error| {
                usage(format!("--out {}: cannot create it ({e})", d.dir.display()))
            };
            std::fs::create_dir_all(&d.dir).map_err(fail)?;
            if d.own && !marked_by(&d.dir, self.command) {
                // A marker of another command or a foreign file of that name is left alone:
                // the folder is then only the command's own for this run (it was empty).
                if std::fs::symlink_metadata(d.dir.join(MARKER)).is_err() {
                    std::fs::OpenOptions::new()
                        .write(true)
                        .create_new(true)
                        .open(d.dir.join(MARKER))
                        .and_then(|mut f| {
                            std::io::Write::write_all(&mut f, marker_text(self.command).as_bytes())
                        })
                        .map_err(|e| {
                            usage(format!(
                                "--out {}: cannot write in it ({e})",
                                d.dir.display()
                            ))
                        })?;
                }
            }
            probe("--out", &d.dir)?;
        }
        for (what, p) in &self.files {
            let parent = match p.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if std::fs::symlink_metadata(p).is_err() {
                probe(what, &parent)?;
            }
        }
        Ok(())
    }
}

/// Checks that a new file can be made in folder `dir` (a probe file, created and removed).
fn probe(what: &str, dir: &Path) -> Result<(), CliError> {
    let p = dir.join(format!(".vinepilot-probe-{}", std::process::id()));
    let fail =
        |e: std::io::Error| usage(format!("{what}: cannot write in {} ({e})", dir.display()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&p)
        .map_err(fail)?;
    std::fs::remove_file(&p).map_err(fail)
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
        let mut p = Paths::new("test", true);
        p.input("LOG", &log).unwrap();
        p.out_file("--out", &d.join("sub/../x.vplog")).unwrap();
        let e = p.check().unwrap_err();
        assert!(e.to_string().contains("is the input LOG"), "{e}");
        let hard = d.join("hard.vplog");
        std::fs::hard_link(&log, &hard).unwrap();
        let mut p = Paths::new("test", true);
        p.input("LOG", &log).unwrap();
        p.out_file("--out", &hard).unwrap();
        assert!(p.check().is_err(), "a hard link is the same file");
        let mut p = Paths::new("test", false);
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
        let mut p = Paths::new("test", false);
        p.out_dir(&d, &names).unwrap();
        assert!(p.check().unwrap_err().to_string().contains("--force"));
        std::fs::remove_file(d.join("notes.txt")).unwrap();
        let mut p = Paths::new("test", false);
        p.out_dir(&d, &names).unwrap();
        assert!(
            p.check().is_err(),
            "a folder of the same names is no proof: no marker"
        );
        std::fs::write(d.join(MARKER), b"").unwrap();
        let mut p = Paths::new("test", false);
        p.out_dir(&d, &names).unwrap();
        assert!(p.check().is_err(), "an empty marker is not the command's");
        std::fs::write(d.join(MARKER), marker_text("other")).unwrap();
        let mut p = Paths::new("test", false);
        p.out_dir(&d, &names).unwrap();
        assert!(
            p.check().is_err(),
            "another command's folder is not this one's"
        );
        std::fs::write(d.join(MARKER), marker_text("test")).unwrap();
        let mut p = Paths::new("test", false);
        p.out_dir(&d, &names).unwrap();
        p.check().unwrap();
        assert_eq!(std::fs::read(d.join("report.json")).unwrap(), b"old");
        let fresh = tmp("fresh");
        let mut p = Paths::new("test", false);
        p.out_dir(&fresh, &names).unwrap();
        p.check().unwrap();
        assert!(
            fresh.join(MARKER).exists(),
            "an empty folder becomes the command's own"
        );
        let file = d.join("report.json");
        let mut p = Paths::new("test", false);
        assert!(p.out_dir(&file, &names).is_err(), "a file is not a folder");
    }
}
