//! The check of a command's paths as a whole ([`Paths::check`]), once the command has
//! declared them, the last step of the path policy before the command does any work
//! (`docs/limits.md`, "Paths"): every output against the inputs, the output folders and their
//! marks (by path, and an existing file by device and inode too) and the other outputs; an
//! existing output against `--force`, the command's own folder, links and writability; then,
//! only if all is well, the output folders made, marked and probed.

use super::{DirState, MARK_HEAD, MARKER, OutDir, Paths, file_id, mark_of, probe, resolve};
use crate::cli::error::{CliError, usage};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

impl Paths {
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
