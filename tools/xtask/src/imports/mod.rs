//! `cargo xtask imports`: imports point one way. For every crate of the workspace, the modules
//! (one a file) and which module each one's code names (`crate::a::b`, `super::c`, `self::d`,
//! `use` lists with braces included), then every cycle of that graph: a module that imports a
//! module that imports it back, directly or through others. Declaring a child (`mod x;`) is not
//! an import; naming its items is. Comments and doc links are not code, and the test modules
//! (`tests.rs`, `*_tests.rs`, and what follows `#[cfg(test)]` at a file's end) are left out: a
//! test module reads its parent by design.
//!
//! The paths of a line of code and the modules they name are [`paths`]'s; this module reads the
//! files, builds each crate's graph and finds its cycles.

mod paths;

use paths::{Reexports, code, expand, paths_in, reexports_of, resolve};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The crates' source folders, from the workspace root.
pub const CRATES: &[&str] = &[
    "core/src",
    "hal/src",
    "targets/vision/src",
    "targets/sim/src",
    "targets/rosbag/src",
    "targets/ros2/src",
    "targets/perception/src",
    "targets/host/src",
    "targets/firmware/src",
    "tools/xtask/src",
];

/// One import: from a module to another, where.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Edge {
    pub from: String,
    pub to: String,
    pub file: PathBuf,
    pub line: usize,
}

/// The module path (`a::b`; `""` for the crate root) of `file` under `src`.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop()?;
    let stem = last.strip_suffix(".rs")?;
    if !matches!(stem, "lib" | "main" | "mod") {
        parts.push(stem.to_string());
    }
    Some(parts.join("::"))
}

fn is_test_file(file: &Path) -> bool {
    let name = file.file_name().map(|n| n.to_string_lossy().into_owned());
    name.is_some_and(|n| n == "tests.rs" || n.ends_with("_tests.rs"))
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Every import between modules of the crate whose sources are in `src`.
pub fn edges(src: &Path) -> Vec<Edge> {
    let mut files = Vec::new();
    rs_files(src, &mut files);
    let files: Vec<PathBuf> = files.into_iter().filter(|f| !is_test_file(f)).collect();
    // A binary next to a library is its own crate, which reaches the library by its name.
    let has_lib = src.join("lib.rs").exists();
    let files: Vec<PathBuf> = files
        .into_iter()
        .filter(|f| !(has_lib && f == &src.join("main.rs")))
        .collect();
    let modules: BTreeSet<String> = files.iter().filter_map(|f| module_of(src, f)).collect();
    let children_of = |at: &str| -> Vec<String> {
        let prefix = if at.is_empty() {
            String::new()
        } else {
            format!("{at}::")
        };
        modules
            .iter()
            .filter_map(|m| {
                m.strip_prefix(&prefix)
                    .filter(|c| !c.is_empty() && !c.contains("::"))
            })
            .map(String::from)
            .collect()
    };
    let mut reexports: Reexports = BTreeMap::new();
    for f in &files {
        let (Some(at), Ok(text)) = (module_of(src, f), std::fs::read_to_string(f)) else {
            continue;
        };
        let children = children_of(&at);
        let mut pending = String::new();
        for raw in text.lines() {
            let line = code(raw);
            let line = line.as_str();
            let t = line.trim_start();
            if pending.is_empty()
                && !(t.starts_with("pub use ") || t.starts_with("pub(crate) use "))
            {
                continue;
            }
            pending.push_str(line);
            if !line.contains(';') {
                continue;
            }
            let statement = std::mem::take(&mut pending);
            for (name, target) in reexports_of(&at, &statement, &children, &modules) {
                reexports
                    .entry(at.clone())
                    .or_default()
                    .insert(name, target);
            }
        }
    }
    let mut out = BTreeSet::new();
    for f in &files {
        let (Some(at), Ok(text)) = (module_of(src, f), std::fs::read_to_string(f)) else {
            continue;
        };
        let children = children_of(&at);
        // A `use` list can span lines: join each statement that starts with `use`.
        let mut pending = String::new();
        let mut pending_line = 0;
        let lines: Vec<&str> = text.lines().collect();
        for (n, raw) in lines.iter().enumerate() {
            let line = code(raw);
            let line = line.as_str();
            if line.trim_start().starts_with("#[cfg(test)]") {
                let next = lines.get(n + 1).map_or("", |l| l.trim_start());
                if next.starts_with("mod tests") || next.starts_with("#[path") {
                    break;
                }
            }
            let statement = if !pending.is_empty() {
                pending.push_str(line);
                if !line.contains(';') {
                    continue;
                }
                std::mem::take(&mut pending)
            } else if line.trim_start().starts_with("use ")
                || line.trim_start().starts_with("pub use ")
                || line.trim_start().starts_with("pub(crate) use ")
            {
                if !line.contains(';') {
                    pending = line.to_string();
                    pending_line = n + 1;
                    continue;
                }
                pending_line = n + 1;
                line.to_string()
            } else {
                pending_line = n + 1;
                line.to_string()
            };
            for p in paths_in(&statement, &children) {
                for e in expand(&p) {
                    if let Some(to) = resolve(&at, &e, &modules, &reexports)
                        && to != at
                    {
                        out.insert(Edge {
                            from: at.clone(),
                            to,
                            file: f.clone(),
                            line: pending_line,
                        });
                    }
                }
            }
        }
    }
    out.into_iter().collect()
}

/// The cycles of the graph: its strongly connected parts of more than one module.
pub fn cycles(edges: &[Edge]) -> Vec<Vec<String>> {
    let mut adj: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for e in edges {
        adj.entry(&e.from).or_default().insert(&e.to);
        adj.entry(&e.to).or_default();
    }
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(m) = stack.pop() {
            for &n in adj.get(m).into_iter().flatten() {
                if seen.insert(n) {
                    stack.push(n);
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&str, BTreeSet<&str>> = adj.keys().map(|&m| (m, reach(m))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for &m in adj.keys() {
        if done.contains(m) || !reaches[m].contains(m) {
            continue;
        }
        let part: Vec<String> = adj
            .keys()
            .filter(|&&n| reaches[m].contains(n) && reaches[n].contains(m))
            .map(|n| n.to_string())
            .collect();
        done.extend(
            part.iter()
                .map(|s| adj.get_key_value(s.as_str()).map_or("", |(k, _)| *k)),
        );
        out.push(part);
    }
    out
}

fn name(m: &str) -> &str {
    if m.is_empty() { "(crate root)" } else { m }
}

/// The command: prints each crate's module count and any cycle with the imports that make it.
pub fn imports_command() -> std::process::ExitCode {
    // xtask lives in tools/xtask.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut bad = 0;
    for c in CRATES {
        let src = root.join(c);
        let es = edges(&src);
        let cs = cycles(&es);
        println!(
            "{c:<26} {:>3} imports between modules, {} cycles",
            es.len(),
            cs.len()
        );
        for cycle in &cs {
            bad += 1;
            println!(
                "  cycle: {}",
                cycle.iter().map(|m| name(m)).collect::<Vec<_>>().join(", ")
            );
            for e in es
                .iter()
                .filter(|e| cycle.contains(&e.from) && cycle.contains(&e.to))
            {
                println!(
                    "    {} -> {}  ({}:{})",
                    name(&e.from),
                    name(&e.to),
                    e.file.strip_prefix(&root).unwrap_or(&e.file).display(),
                    e.line
                );
            }
        }
    }
    if bad == 0 {
        println!("imports: no module imports a module that imports it back");
        std::process::ExitCode::SUCCESS
    } else {
        println!("imports: {bad} cycles");
        std::process::ExitCode::FAILURE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(files: &[(&str, &str)]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "xtask-imports-{}-{}",
            std::process::id(),
            files.len() + files.iter().map(|f| f.1.len()).sum::<usize>()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        for (p, text) in files {
            let p = dir.join(p);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        dir
    }

    #[test]
    fn a_cycle_through_a_brace_list_and_super_is_found() {
        let d = tree(&[
            ("lib.rs", "mod a;\nmod b;\n"),
            ("a.rs", "use crate::{b::{Thing}, c};\n"),
            ("b/mod.rs", "mod c;\nfn f() { c::X::new(); }\n"),
            ("b/c.rs", "use super::super::a::Y;\n"),
        ]);
        let es = edges(&d);
        let cs = cycles(&es);
        assert_eq!(
            cs,
            vec![vec!["a".to_string(), "b".into(), "b::c".into()]],
            "{es:?}"
        );
    }

    #[test]
    fn declarations_comments_docs_and_tests_are_not_imports() {
        let d = tree(&[
            ("lib.rs", "//! [`crate::a`]\npub mod a;\npub mod b;\n"),
            (
                "a.rs",
                "use crate::b::Z; // crate::lib\nconst S: &str = \"crate::lib::x\";\n",
            ),
            (
                "b.rs",
                "/// see [`crate::a::A`]\npub struct Z;\n#[cfg(test)]\nmod tests {\n    use crate::a::A;\n}\n",
            ),
            ("b/tests.rs", "use crate::a::A;\n"),
        ]);
        let es = edges(&d);
        assert_eq!(es.len(), 1, "{es:?}");
        assert!(cycles(&es).is_empty());
    }
}
