//! The shape of the code (issue 21): no function over 150 lines in `src/` and
//! `python/src/`, and no import cycle between the crate's files.
//!
//! Both read the sources as text, after blanking comments and the contents of
//! string and character literals (so a brace or a path in a string counts for
//! nothing). An import is any path the code names: `use crate::a::b`, `super::x`,
//! `reentry_fit::a` (the CLI's name for the crate), in a `use` or inline, resolved
//! to the deepest file it reaches (`crate::track::Track` is `src/track/mod.rs`,
//! where it is exported). A `mod` declaration is not an import.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `.rs` files under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// `src` with comments and the contents of string, raw-string and character
/// literals replaced by spaces (newlines kept, so line numbers hold).
fn blank(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = b.to_vec();
    let mut i = 0;
    let blank_to = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in out.iter_mut().take(to.min(b.len())).skip(from) {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |e| i + e);
            blank_to(&mut out, i, end);
            i = end;
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, i);
            while j < b.len() {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            blank_to(&mut out, i, j);
            i = j;
        } else if (rest.starts_with(b"r\"") || rest.starts_with(b"r#"))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            if rest.get(1 + hashes) != Some(&b'"') {
                i += 1;
                continue;
            }
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            let start = i + 2 + hashes;
            let end = b[start..]
                .windows(close.len())
                .position(|w| w == close.as_slice())
                .map_or(b.len(), |e| start + e + close.len());
            blank_to(&mut out, i + 1, end);
            i = end;
        } else if rest[0] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            blank_to(&mut out, i + 1, j);
            i = j + 1;
        } else if rest[0] == b'\'' {
            // A character literal ('x', '\n', '\u{feff}'), not a lifetime ('a).
            let close = if rest.get(1) == Some(&b'\\') {
                rest.iter().skip(2).position(|&c| c == b'\'').map(|p| p + 2)
            } else if rest.get(2) == Some(&b'\'') {
                Some(2)
            } else {
                // A multi-byte character.
                std::str::from_utf8(&rest[1..rest.len().min(6)])
                    .ok()
                    .or_else(|| std::str::from_utf8(&rest[1..rest.len().min(5)]).ok())
                    .and_then(|s| s.chars().next())
                    .filter(|c| c.len_utf8() > 1 && rest.get(1 + c.len_utf8()) == Some(&b'\''))
                    .map(|c| 1 + c.len_utf8())
            };
            match close {
                Some(c) if c < 12 => {
                    blank_to(&mut out, i + 1, i + c);
                    i += c + 1;
                }
                _ => i += 1,
            }
        } else {
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every `fn` with a body in `text` (blanked): (name, first line, lines).
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(at) = text[i..].find("fn ").map(|p| p + i) {
        i = at + 3;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let name: String = text[at + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // The body's brace: the first `{` outside parentheses and brackets, unless
        // a `;` (a declaration without a body) comes first.
        let mut depth = 0i32;
        let mut j = at + 3 + name.len();
        let body = loop {
            match b.get(j) {
                None => break None,
                Some(b'(' | b'[') => depth += 1,
                Some(b')' | b']') => depth -= 1,
                Some(b';') if depth <= 0 => break None,
                Some(b'{') if depth <= 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        let Some(open) = body else { continue };
        let mut d = 0i32;
        let mut k = open;
        while k < b.len() {
            match b[k] {
                b'{' => d += 1,
                b'}' => {
                    d -= 1;
                    if d == 0 {
                        break;
                    }
                }
                _ => {}
            }
            k += 1;
        }
        let first = text[..at].matches('\n').count() + 1;
        let last = text[..k.min(b.len())].matches('\n').count() + 1;
        out.push((name, first, last - first + 1));
    }
    out
}

#[test]
fn no_function_is_over_150_lines() {
    let mut long = Vec::new();
    for dir in ["src", "python/src"] {
        for f in rust_files(&root().join(dir)) {
            let text = blank(&std::fs::read_to_string(&f).unwrap());
            for (name, line, lines) in functions(&text) {
                if lines > 150 {
                    long.push(format!(
                        "{}:{line}: fn {name}: {lines} lines",
                        f.strip_prefix(root()).unwrap().display()
                    ));
                }
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over 150 lines:\n{}",
        long.join("\n")
    );
}

/// The tests run in release mode (the fits are too slow in debug builds), where a
/// `debug_assert!` is compiled out: a check that never runs. The crate's checks
/// are `assert!`s (each tested to fire) or tests.
#[test]
fn no_debug_assertion_that_never_runs() {
    let mut found = Vec::new();
    for dir in ["src", "python/src"] {
        for f in rust_files(&root().join(dir)) {
            let text = blank(&std::fs::read_to_string(&f).unwrap());
            for (i, line) in text.lines().enumerate() {
                if line.contains("debug_assert") {
                    found.push(format!(
                        "{}:{}",
                        f.strip_prefix(root()).unwrap().display(),
                        i + 1
                    ));
                }
            }
        }
    }
    assert!(found.is_empty(), "debug assertions: {found:?}");
}

#[test]
fn the_counter_sees_functions_and_ignores_strings_and_comments() {
    let src = "fn a() {\n    let s = \"}\";\n    // }\n    let c = '}';\n}\nfn b(x: &str) -> Result<(), String> { Ok(()) }\nfn decl();\n";
    let f = functions(&blank(src));
    assert_eq!(
        f,
        vec![("a".to_string(), 1, 5), ("b".to_string(), 6, 1)],
        "{f:?}"
    );
}

/// The module path (from the crate root) of the file `f` under `src/`.
fn module_of(src: &Path, f: &Path) -> Vec<String> {
    let rel = f.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The file of the deepest module that `path` (from the crate root) reaches.
fn file_of(src: &Path, path: &[String]) -> Option<PathBuf> {
    let mut found = None;
    for n in 1..=path.len() {
        let base = path[..n].iter().fold(src.to_path_buf(), |p, s| p.join(s));
        let (file, dir) = (base.with_extension("rs"), base.join("mod.rs"));
        if file.is_file() {
            found = Some(file);
        } else if dir.is_file() {
            found = Some(dir);
        } else {
            break;
        }
    }
    found
}

/// The paths `text` (blanked) names from the crate (`crate::`, `reentry_fit::`,
/// `super::`, `self::`), `use` groups expanded, resolved against `module`.
fn named_paths(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let b = text.as_bytes();
    for start in ["crate::", "reentry_fit::", "super::", "self::"] {
        let mut i = 0;
        while let Some(at) = text[i..].find(start).map(|p| p + i) {
            i = at + start.len();
            if at > 0
                && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_' || b[at - 1] == b':')
            {
                continue;
            }
            for tail in expand(&text[at..]) {
                let mut segs: Vec<String> = Vec::new();
                let mut base: Vec<String> = Vec::new();
                for (k, s) in tail.iter().enumerate() {
                    match (k, s.as_str()) {
                        (0, "crate" | "reentry_fit") => {}
                        (_, "super") if segs.is_empty() => {
                            if base.is_empty() {
                                base = module.to_vec();
                            }
                            base.pop();
                        }
                        (0, "self") => base = module.to_vec(),
                        _ => segs.push(s.clone()),
                    }
                }
                if tail[0] == "super" || tail[0] == "self" {
                    out.push(base.into_iter().chain(segs).collect());
                } else {
                    out.push(segs);
                }
            }
        }
    }
    out
}

/// The paths of a path expression at the start of `s`: `a::b::{c, d::e}` gives
/// [a, b, c] and [a, b, d, e]; a path without a group gives itself.
fn expand(s: &str) -> Vec<Vec<String>> {
    let mut segs = Vec::new();
    let mut rest = s;
    loop {
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            break;
        }
        rest = &rest[name.len()..];
        segs.push(name);
        if let Some(r) = rest.strip_prefix("::") {
            rest = r.trim_start();
            if let Some(group) = rest.strip_prefix('{') {
                // The group's items, split at top-level commas.
                let mut depth = 0;
                let mut items = vec![String::new()];
                for c in group.chars() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => break,
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            items.push(String::new());
                            continue;
                        }
                        _ => {}
                    }
                    items.last_mut().unwrap().push(c);
                }
                let mut out = vec![segs.clone()];
                for item in items {
                    let item = item.trim();
                    for tail in expand(item) {
                        if tail.first().is_some_and(|t| t != "self") {
                            out.push(segs.iter().cloned().chain(tail).collect());
                        }
                    }
                }
                return out;
            }
        } else {
            break;
        }
    }
    vec![segs]
}

#[test]
fn no_import_cycle_between_the_crate_files() {
    let src = root().join("src");
    let files = rust_files(&src);
    let mut edges: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
    for f in &files {
        let module = module_of(&src, f);
        let text = blank(&std::fs::read_to_string(f).unwrap());
        let to = edges.entry(f.clone()).or_default();
        for p in named_paths(&text, &module) {
            if let Some(g) = file_of(&src, &p).filter(|g| g != f) {
                to.insert(g);
            }
        }
    }
    // Tarjan's strongly connected components: a component of more than one file
    // is a cycle.
    struct State<'a> {
        edges: &'a BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        index: BTreeMap<&'a Path, usize>,
        low: BTreeMap<&'a Path, usize>,
        stack: Vec<&'a Path>,
        on: BTreeSet<&'a Path>,
        cycles: Vec<Vec<&'a Path>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a Path) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on.insert(v);
        for w in s.edges.get(v).into_iter().flatten() {
            let w = w.as_path();
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                comp.push(w);
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                s.cycles.push(comp);
            }
        }
    }
    let mut s = State {
        edges: &edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        cycles: Vec::new(),
    };
    for f in &files {
        if !s.index.contains_key(f.as_path()) {
            visit(&mut s, f);
        }
    }
    let show: Vec<String> = s
        .cycles
        .iter()
        .map(|c| {
            c.iter()
                .map(|p| p.strip_prefix(root()).unwrap().display().to_string())
                .collect::<Vec<_>>()
                .join(" <-> ")
        })
        .collect();
    assert!(show.is_empty(), "import cycles:\n{}", show.join("\n"));
    // The checker sees imports: the front end imports the library's fit.
    let cli = src.join("cli/fit.rs");
    assert!(
        edges[&cli].contains(&src.join("analysis.rs")),
        "{:?}",
        edges[&cli]
    );
}
