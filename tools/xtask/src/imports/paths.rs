//! The modules a line of code names, for `cargo xtask imports`: the code of the line (no `//`
//! comment, string literals emptied), the paths in it that start with `crate`, `super`, `self` or
//! a child's name, brace lists expanded, and the module each path names, through the modules'
//! re-exports to the module that defines the item.

use std::collections::{BTreeMap, BTreeSet};

/// The code of a line: without a `//` comment, and with string literals emptied (`"…"`), so
/// paths written in strings and docs are not imports. (A raw string over several lines is
/// read as code; none of the crates has one holding a path.)
pub(super) fn code(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let (mut in_str, mut escaped) = (false, false);
    let mut prev = ' ';
    for ch in line.chars() {
        if in_str {
            if escaped {
                escaped = false;
            } else if ch == '\\' {
                escaped = true;
            } else if ch == '"' {
                in_str = false;
                out.push('"');
            }
            continue;
        }
        if ch == '/' && prev == '/' {
            out.pop();
            break;
        }
        // A char literal '"' is not the start of a string.
        if ch == '"' && !out.ends_with('\'') {
            in_str = true;
        }
        out.push(ch);
        prev = ch;
    }
    out
}

/// The paths a brace list expands to: `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
pub(super) fn expand(path: &str) -> Vec<String> {
    let Some(open) = path.find('{') else {
        return vec![path.trim().to_string()];
    };
    let prefix = &path[..open];
    let mut depth = 0i32;
    let mut end = path.len();
    for (i, ch) in path.char_indices().skip(open) {
        match ch {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    end = i;
                    break;
                }
            }
            _ => {}
        }
    }
    let inner = &path[open + 1..end.max(open + 1)];
    let (mut parts, mut depth, mut start) = (Vec::new(), 0i32, 0usize);
    for (i, ch) in inner.char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts
        .into_iter()
        .filter(|p| !p.trim().is_empty())
        .flat_map(|p| expand(&format!("{prefix}{}", p.trim())))
        .collect()
}

/// What each module re-exports (`pub use a::B;`, `pub use a::{B, C as D};`): item name → the
/// module that defines it (`None`: another crate's).
pub(super) type Reexports = BTreeMap<String, BTreeMap<String, Option<String>>>;

/// The module a path written in module `at` names: the longest prefix that is a module, then
/// through that module's re-exports to the module that defines the item. `None`: not a path
/// of this crate, or an item another crate defines.
pub(super) fn resolve(
    at: &str,
    path: &str,
    modules: &BTreeSet<String>,
    reexports: &Reexports,
) -> Option<String> {
    let (mut module, mut next) = resolve_module(at, path, modules)?;
    for _ in 0..8 {
        let Some(item) = next.as_deref() else { break };
        match reexports.get(&module).and_then(|r| r.get(item)) {
            Some(Some(target)) if *target != module => {
                module = target.clone();
                next = None;
            }
            Some(None) => return None,
            _ => break,
        }
    }
    Some(module)
}

/// The longest module prefix of `path` (written in module `at`) and the segment after it.
fn resolve_module(
    at: &str,
    path: &str,
    modules: &BTreeSet<String>,
) -> Option<(String, Option<String>)> {
    let mut segs: Vec<&str> = path.split("::").map(str::trim).collect();
    let mut base: Vec<String> = Vec::new();
    match segs.first().copied() {
        Some("crate") => {
            segs.remove(0);
        }
        Some("self") => {
            segs.remove(0);
            base = at
                .split("::")
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect();
        }
        Some("super") => {
            base = at
                .split("::")
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect();
            while segs.first() == Some(&"super") {
                segs.remove(0);
                base.pop()?;
            }
        }
        _ => return None,
    }
    let mut best = base.join("::");
    let mut cur = base;
    let mut next = None;
    for s in segs {
        let ident: String = s
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if ident.is_empty() {
            break;
        }
        cur.push(ident.clone());
        let m = cur.join("::");
        if modules.contains(&m) {
            best = m;
        } else {
            next = Some(ident);
            break;
        }
    }
    Some((best, next))
}

/// The re-exports of module `at` on one `pub use` statement.
pub(super) fn reexports_of(
    at: &str,
    statement: &str,
    children: &[String],
    modules: &BTreeSet<String>,
) -> Vec<(String, Option<String>)> {
    let body = statement
        .trim_start()
        .trim_start_matches("pub(crate) ")
        .trim_start_matches("pub ")
        .trim_start_matches("use ")
        .trim_end()
        .trim_end_matches(';');
    let mut out = Vec::new();
    for p in expand(body) {
        let (path, alias) = match p.split_once(" as ") {
            Some((a, b)) => (a.trim().to_string(), Some(b.trim().to_string())),
            None => (p.clone(), None),
        };
        let Some(last) = path.rsplit("::").next().map(str::to_string) else {
            continue;
        };
        let name = alias.unwrap_or(last);
        let first = path.split("::").next().unwrap_or("");
        let keyword = matches!(first, "crate" | "super" | "self");
        let target = if keyword || children.iter().any(|c| c == first) {
            let full = if keyword {
                path.clone()
            } else {
                format!("self::{path}")
            };
            resolve_module(at, &full, modules).map(|(m, _)| m)
        } else {
            None
        };
        out.push((name, target));
    }
    out
}

/// The path expressions of a line of code that start with `crate`, `super` or `self`, or with
/// the name of one of the module's own children (`children`: a path relative to the module),
/// braces included; the relative ones come back prefixed with `self::`.
pub(super) fn paths_in(line: &str, children: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let b = line.as_bytes();
    let mut kws: Vec<String> = vec!["crate::".into(), "super::".into(), "self::".into()];
    kws.extend(children.iter().map(|c| format!("{c}::")));
    for (k, kw) in kws.iter().enumerate() {
        let kw = kw.as_str();
        let relative = k >= 3;
        let mut from = 0;
        while let Some(i) = line[from..].find(kw) {
            let i = from + i;
            from = i + kw.len();
            // A whole word: not `mycrate::` or `$crate::`; a relative path not inside another
            // (`other::child::`).
            if i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'$') {
                continue;
            }
            if relative && i >= 2 && &line[i - 2..i] == "::" {
                continue;
            }
            // `super::super::x` is one path: skip the inner `super::`.
            if i >= 7 && &line[i - 7..i] == "super::" {
                continue;
            }
            let mut depth = 0i32;
            let mut end = line.len();
            for (j, ch) in line[i..].char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth < 0 {
                            end = i + j;
                            break;
                        }
                    }
                    c if depth == 0 && !(c.is_alphanumeric() || c == '_' || c == ':') => {
                        end = i + j;
                        break;
                    }
                    _ => {}
                }
            }
            let p = &line[i..end];
            out.push(if relative {
                format!("self::{p}")
            } else {
                p.to_string()
            });
        }
    }
    out
}
