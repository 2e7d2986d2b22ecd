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

use super::error::{CliError, usage};
use std::collections::HashMap;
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

    /// Checks everything; then (only if all is well) creates the output folders, marks them
    /// as the command's own, and probes them. Nothing else is written.
    pub fn check(self) -> Result<(), CliError> {
        let mut by_path: HashMap<PathBuf, (String, &Path)> = HashMap::new();
        let mut by_id: HashMap<(u64, u64), (String, &Path)> = HashMap::new();
        for (w, p) in &self.inputs {
            by_path.insert(resolve(p), (format!("the input {w}"), p));
            if let Some((dev, ino, _)) = std::fs::metadata(p).ok().as_ref().and_then(file_id) {
                by_id.insert((dev, ino), (format!("the input {w}"), p));
            }
        }
        // An output folder and its mark are taken too.
        let rdirs: Vec<PathBuf> = self.dirs.iter().map(|d| resolve(&d.dir)).collect();
        for (d, r) in self.dirs.iter().zip(&rdirs) {
            by_path.insert(r.clone(), ("an output folder".into(), &d.dir));
            by_path.insert(r.join(MARKER), ("the output folder's mark".into(), &d.dir));
        }
        let mut seen: HashMap<PathBuf, String> = HashMap::new();
        for (what, p) in &self.files {
            let r = resolve(p);
            if let Some(d) = self
                .dirs
                .iter()
                .zip(&rdirs)
                .find(|(_, rd)| rd.starts_with(&r))
            {
                return Err(usage(format!(
                    "{what}: {} is or holds the output folder {}; choose another path",
                    p.display(),
                    d.0.dir.display()
                )));
            }
            self.one(what, p, r, None, &by_path, &by_id, &mut seen)?;
        }
        for (d, rdir) in self.dirs.iter().zip(&rdirs) {
            let what = format!("--out {}", d.dir.display());
            let shared_free = d.state == DirState::Shared
                && !d
                    .names
                    .iter()
                    .any(|n| std::fs::symlink_metadata(d.dir.join(n)).is_ok());
            let own = matches!(d.state, DirState::New | DirState::Own) || shared_free;
            let why = match d.state {
                DirState::Shared => " (the folder is another vinepilot command's)",
                DirState::Foreign => {
                    " (the folder is not a vinepilot output folder: it has no .vinepilot-out mark)"
                }
                _ => "",
            };
            for n in &d.names {
                let p = d.dir.join(n);
                self.one(
                    &what,
                    &p,
                    rdir.join(n),
                    Some((own, why)),
                    &by_path,
                    &by_id,
                    &mut seen,
                )?;
            }
        }
        // Output files' folders first: nothing is made if one of them cannot be written.
        for (what, p) in &self.files {
            if std::fs::symlink_metadata(p).is_err() {
                let parent = match p.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                probe(what, &parent)?;
            }
        }
        for d in &self.dirs {
            let fail = |e: std::io::Error| {
                usage(format!("--out {}: cannot create it ({e})", d.dir.display()))
            };
            std::fs::create_dir_all(&d.dir).map_err(fail)?;
            self.mark(d)?;
            probe("--out", &d.dir)?;
        }
        Ok(())
    }

    /// One output `p` (resolved `r`); `in_dir` is `Some((own, why))` for a name in an output
    /// folder: whether the folder is the command's own, and why not.
    #[allow(clippy::too_many_arguments)]
    fn one(
        &self,
        what: &str,
        p: &Path,
        r: PathBuf,
        in_dir: Option<(bool, &str)>,
        by_path: &HashMap<PathBuf, (String, &Path)>,
        by_id: &HashMap<(u64, u64), (String, &Path)>,
        seen: &mut HashMap<PathBuf, String>,
    ) -> Result<(), CliError> {
        let refuse = |why: &str| Err(usage(format!("{what}: {} {why}", p.display())));
        let meta = std::fs::symlink_metadata(p).ok();
        if meta.as_ref().is_some_and(|m| m.file_type().is_symlink()) {
            return refuse(
                "is a symbolic link, which is never written through; remove it or choose another path",
            );
        }
        let id = meta.as_ref().and_then(file_id);
        let taken = by_path
            .get(&r)
            .or_else(|| id.and_then(|(dev, ino, _)| by_id.get(&(dev, ino))));
        if let Some((whose, ip)) = taken {
            return Err(usage(format!(
                "{what}: {} is {whose} {}; refusing to overwrite it",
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
        if !m.is_file() {
            return refuse("exists and is not a regular file; choose another path");
        }
        let (own, why) = in_dir.unwrap_or((false, ""));
        if !self.force && !own {
            return refuse(&format!(
                "exists{why}; pass --force to overwrite it, or choose another path"
            ));
        }
        if !self.force && id.is_some_and(|(_, _, links)| links > 1) {
            return refuse(
                "has other hard links, which writing would change too; pass --force, or remove it",
            );
        }
        // Opened for writing, neither truncated nor created: nothing changes.
        std::fs::OpenOptions::new()
            .write(true)
            .open(p)
            .map(drop)
            .or_else(|e| refuse(&format!("cannot be written ({e})")))
    }

    /// Marks output folder `d` as the command's (created with its first command, or the
    /// command added to another vinepilot command's mark).
    fn mark(&self, d: &OutDir) -> Result<(), CliError> {
        let path = d.dir.join(MARKER);
        let fail =
            |e: std::io::Error| usage(format!("--out {}: cannot mark it ({e})", d.dir.display()));
        use std::io::Write;
        match mark_of(&d.dir) {
            Some(cmds) if cmds.iter().any(|c| c == self.command) => Ok(()),
            Some(_) if d.state == DirState::Shared => std::fs::OpenOptions::new()
                .append(true)
                .open(&path)
                .and_then(|mut f| writeln!(f, "{}", self.command))
                .map_err(fail),
            None if d.state == DirState::New && std::fs::symlink_metadata(&path).is_err() => {
                std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(&path)
                    .and_then(|mut f| writeln!(f, "{MARK_HEAD}\n{}", self.command))
                    .map_err(fail)
            }
            // A folder of someone else's (written into with --force) is not marked.
            _ => Ok(()),
        }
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
        std::fs::write(d.join(MARKER), format!("{MARK_HEAD}\nother\n")).unwrap();
        let mut p = Paths::new("test", false);
        p.out_dir(&d, &names).unwrap();
        assert!(
            p.check().is_err(),
            "another command's folder is not this one's"
        );
        std::fs::write(d.join(MARKER), format!("{MARK_HEAD}\ntest\n")).unwrap();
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

    #[test]
    fn links_are_never_written_through_and_folders_are_shared_between_commands() {
        let d = tmp("links");
        std::fs::write(d.join("input.png"), b"input").unwrap();
        #[cfg(unix)]
        {
            let out = d.join("out");
            std::fs::create_dir_all(&out).unwrap();
            std::fs::write(out.join(MARKER), format!("{MARK_HEAD}\ntest\n")).unwrap();
            std::os::unix::fs::symlink(d.join("input.png"), out.join("overlay.png")).unwrap();
            let mut p = Paths::new("test", true);
            p.out_dir(&out, &["overlay.png".into()]).unwrap();
            assert!(p.check().unwrap_err().to_string().contains("symbolic link"));
            assert_eq!(std::fs::read(d.join("input.png")).unwrap(), b"input");
            // `..` after a link goes where the kernel goes.
            std::fs::create_dir_all(d.join("a/b")).unwrap();
            std::os::unix::fs::symlink(d.join("a/b"), d.join("l")).unwrap();
            assert_eq!(resolve(&d.join("l/../x")), resolve(&d.join("a/x")));
        }
        // sim's folder: detect may add its files, and then owns them too.
        let shared = d.join("shared");
        let mut p = Paths::new("sim", false);
        p.out_dir(&shared, &["report.json".into()]).unwrap();
        p.check().unwrap();
        std::fs::write(shared.join("report.json"), b"r").unwrap();
        for _ in 0..2 {
            let mut p = Paths::new("detect", false);
            p.out_dir(&shared, &["trunks.json".into()]).unwrap();
            p.check().unwrap();
            std::fs::write(shared.join("trunks.json"), b"t").unwrap();
        }
        assert_eq!(mark_of(&shared).unwrap(), ["sim", "detect"]);
        // An output file that is the folder, or ends in a slash, is refused up front.
        let mut p = Paths::new("sim", false);
        p.out_dir(&shared, &["report.json".into()]).unwrap();
        p.out_file("--record", &shared).unwrap_err();
        p.out_file("--record", &d.join("x.vplog/")).unwrap_err();
        p.out_file("--record", &d.join("sub/../shared")).unwrap();
        assert!(p.check().unwrap_err().to_string().contains("output folder"));
    }
}
