//! The house rules that bind every change (issue 24), read from the sources:
//! - the layers: each top-level module of src/ uses only modules of lower layers, as the table
//!   in docs/ARCHITECTURE.md ("Layers") sets them, so that no import circle can come back;
//! - no function longer than 120 lines, counted with its signature, tests aside.
//!
//! Edges are the `crate::<module>` paths outside comments, strings and `#[cfg(test)]` modules:
//! `use crate::{a, b::c}` groups give one edge per name, and a `pub use` re-export is an edge
//! of the module that re-exports. `crate::Error`, `crate::Result` (re-exported from error.rs)
//! count as error; `crate::TOOL` is the crate root's. src/main.rs, src/cli.rs and src/cmd/ are
//! the binary, above every layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FN_LINES: usize = 120;

/// `src` with comments, string and char literals blanked (newlines kept, so that line numbers
/// hold), lifetimes left alone.
fn blank(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let keep_lines = |out: &mut Vec<u8>, s: &[u8]| {
        out.extend(s.iter().map(|&c| if c == b'\n' { b'\n' } else { b' ' }))
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            keep_lines(&mut out, &rest[..end]);
            i += end;
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, 0);
            while j < rest.len() {
                if rest[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if rest[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            keep_lines(&mut out, &rest[..j]);
            i += j;
        } else if let Some(len) = raw_string_len(b, i) {
            keep_lines(&mut out, &b[i..i + len]);
            i += len;
        } else if b[i] == b'"' {
            let mut j = 1;
            while j < rest.len() && rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            keep_lines(&mut out, &rest[..(j + 1).min(rest.len())]);
            i += j + 1;
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '\u{..}', '"'), else a lifetime.
            let len = if rest.get(1) == Some(&b'\\') {
                rest.iter().skip(2).position(|&c| c == b'\'').map(|p| p + 3)
            } else {
                let ch = std::str::from_utf8(&rest[1..])
                    .ok()
                    .or_else(|| std::str::from_utf8(&rest[1..rest.len().min(5)]).ok())
                    .and_then(|s| s.chars().next());
                ch.map(char::len_utf8)
                    .filter(|&n| rest.get(1 + n) == Some(&b'\''))
                    .map(|n| n + 2)
            };
            match len {
                Some(n) => {
                    keep_lines(&mut out, &rest[..n]);
                    i += n;
                }
                None => {
                    out.push(b'\'');
                    i += 1;
                }
            }
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).expect("ASCII blanks keep UTF-8")
}

/// The length of a raw string literal (`r"…"`, `r#"…"#`, `br"…"`) starting at `i`.
fn raw_string_len(b: &[u8], i: usize) -> Option<usize> {
    if i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_') {
        return None;
    }
    let mut j = i;
    if b.get(j) == Some(&b'b') {
        j += 1;
    }
    if b.get(j) != Some(&b'r') {
        return None;
    }
    j += 1;
    let hashes = b[j..].iter().take_while(|&&c| c == b'#').count();
    j += hashes;
    if b.get(j) != Some(&b'"') {
        return None;
    }
    let close: Vec<u8> = std::iter::once(b'"')
        .chain(std::iter::repeat_n(b'#', hashes))
        .collect();
    let end = b[j + 1..].windows(close.len()).position(|w| w == close)?;
    Some(j + 1 + end + close.len() - i)
}

/// The index just past the `}` that closes the `{` at `open`.
fn close_of(s: &[u8], open: usize) -> usize {
    let mut depth = 0usize;
    for (k, &c) in s.iter().enumerate().skip(open) {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return k + 1;
                }
            }
            _ => {}
        }
    }
    s.len()
}

/// `s` (already blanked) without its `#[cfg(test)]` modules, lines kept.
fn without_tests(s: &str) -> String {
    let mut s = s.as_bytes().to_vec();
    let needle = b"#[cfg(test)]";
    let mut from = 0;
    while let Some(p) = s[from..].windows(needle.len()).position(|w| w == needle) {
        let at = from + p;
        let after = String::from_utf8_lossy(&s[at + needle.len()..]).to_string();
        let head = after.trim_start();
        let head = head.strip_prefix("pub ").unwrap_or(head).trim_start();
        let is_mod = head.starts_with("mod ") && {
            let line = head.split('\n').next().unwrap_or("");
            line.contains('{')
        };
        if !is_mod {
            from = at + needle.len();
            continue;
        }
        let open = at + s[at..].iter().position(|&c| c == b'{').expect("mod body");
        let end = close_of(&s, open);
        for c in &mut s[at..end] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
        from = end;
    }
    String::from_utf8(s).expect("blanks keep UTF-8")
}

fn ident_at(s: &[u8], mut i: usize) -> (String, usize) {
    while i < s.len() && s[i].is_ascii_whitespace() {
        i += 1;
    }
    let start = i;
    while i < s.len() && (s[i].is_ascii_alphanumeric() || s[i] == b'_') {
        i += 1;
    }
    (String::from_utf8_lossy(&s[start..i]).into_owned(), i)
}

/// The first names after `crate::` in `s` (blanked, tests removed), with their line numbers.
fn crate_uses(s: &str) -> Vec<(String, usize)> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(p) = s[i..].find("crate") {
        let at = i + p;
        i = at + 5;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let mut j = at + 5;
        while j < b.len() && b[j].is_ascii_whitespace() {
            j += 1;
        }
        if !s[j..].starts_with("::") {
            continue;
        }
        j += 2;
        while j < b.len() && b[j].is_ascii_whitespace() {
            j += 1;
        }
        let line = s[..at].matches('\n').count() + 1;
        if b.get(j) == Some(&b'{') {
            let end = close_of(b, j);
            let body = &b[j + 1..end - 1];
            let mut depth = 0;
            let mut start = 0;
            for k in 0..=body.len() {
                let c = body.get(k).copied().unwrap_or(b',');
                match c {
                    b'{' => depth += 1,
                    b'}' => depth -= 1,
                    b',' if depth == 0 => {
                        let (name, _) = ident_at(&body[start..k], 0);
                        if !name.is_empty() {
                            out.push((name, line));
                        }
                        start = k + 1;
                    }
                    _ => {}
                }
            }
            i = end;
        } else {
            let (name, _) = ident_at(b, j);
            if !name.is_empty() {
                out.push((name, line));
            }
        }
    }
    out
}

/// The top-level module a file of src/ belongs to; None for the binary and the crate root.
fn module_of(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    let m = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (!matches!(m.as_str(), "main" | "cli" | "cmd" | "lib")).then_some(m)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Every source file of src/, with its path relative to src/ and its text blanked, tests
/// removed.
fn sources() -> Vec<(PathBuf, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("source is UTF-8");
            let rel = p.strip_prefix(&src).expect("under src").to_path_buf();
            (rel, without_tests(&blank(&text)))
        })
        .collect()
}

/// One edge: from a module to another, seen in a file at a line.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Edge {
    from: String,
    to: String,
    file: PathBuf,
    line: usize,
}

fn edges(files: &[(PathBuf, String)]) -> Vec<Edge> {
    let mut out = Vec::new();
    for (rel, text) in files {
        let Some(from) = module_of(rel) else { continue };
        for (name, line) in crate_uses(text) {
            let to = match name.as_str() {
                "Error" | "Result" => "error".to_string(),
                "TOOL" | "self" | "super" => continue,
                _ => name,
            };
            if to != from {
                out.push(Edge {
                    from: from.clone(),
                    to,
                    file: rel.clone(),
                    line,
                });
            }
        }
    }
    out
}

/// The layers of docs/ARCHITECTURE.md's "Layers" table: module → layer number (higher is
/// further up). Rows read `| N | `a`, `b` | what |`.
fn layers(doc: &str) -> BTreeMap<String, u32> {
    let section = doc
        .split("\n## Layers")
        .nth(1)
        .expect("docs/ARCHITECTURE.md has a \"## Layers\" section");
    let section = section.split("\n## ").next().unwrap_or(section);
    let mut out = BTreeMap::new();
    for line in section.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 4 {
            continue;
        }
        let Ok(n) = cells[1].parse::<u32>() else {
            continue;
        };
        for m in cells[2].split(',') {
            let m = m.trim().trim_matches('`').trim_end_matches('/');
            let m = m.strip_prefix("src/").unwrap_or(m);
            let m = m.strip_suffix(".rs").unwrap_or(m);
            assert!(
                out.insert(m.to_string(), n).is_none(),
                "docs/ARCHITECTURE.md: {m} is in two layers"
            );
        }
    }
    assert!(
        !out.is_empty(),
        "docs/ARCHITECTURE.md: the Layers table has no rows"
    );
    out
}

/// The edges that do not go down a layer, as readable lines; modules missing from the table
/// count too.
fn violations(edges: &[Edge], layer: &BTreeMap<String, u32>) -> Vec<String> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for e in edges {
        let (Some(a), Some(b)) = (layer.get(&e.from), layer.get(&e.to)) else {
            let missing = if layer.contains_key(&e.from) {
                &e.to
            } else {
                &e.from
            };
            if seen.insert(missing.clone()) {
                out.push(format!(
                    "{missing} is in no layer of docs/ARCHITECTURE.md (src/{}:{})",
                    e.file.display(),
                    e.line
                ));
            }
            continue;
        };
        if b >= a {
            out.push(format!(
                "src/{}:{}: {} (layer {a}) uses {} (layer {b}): a module may use only lower layers",
                e.file.display(),
                e.line,
                e.from,
                e.to
            ));
        }
    }
    out
}

/// The cycles among modules, by the strongly connected components of the edges.
fn circles(edges: &[Edge]) -> Vec<BTreeSet<String>> {
    let mut graph: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for e in edges {
        graph.entry(&e.from).or_default().insert(&e.to);
        graph.entry(&e.to).or_default();
    }
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(n) = stack.pop() {
            for &m in &graph[n] {
                if seen.insert(m) {
                    stack.push(m);
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&str, BTreeSet<&str>> = graph.keys().map(|&n| (n, reach(n))).collect();
    let mut out: Vec<BTreeSet<String>> = Vec::new();
    for (&n, r) in &reaches {
        if !r.contains(n) {
            continue;
        }
        let comp: BTreeSet<String> = r
            .iter()
            .filter(|m| reaches[*m].contains(n))
            .map(|m| m.to_string())
            .collect();
        if !out.contains(&comp) {
            out.push(comp);
        }
    }
    out
}

/// Every function of `text` (blanked, tests removed): name, first line, lines with signature.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(p) = text[i..].find("fn ") {
        let at = i + p;
        i = at + 3;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let (name, mut j) = ident_at(b, at + 3);
        if name.is_empty() {
            continue;
        }
        // The body opens at the first `{` outside brackets; a `;` first is a declaration.
        let mut depth = 0i32;
        let open = loop {
            match b.get(j) {
                None => break None,
                Some(b'(' | b'[' | b'<') => depth += 1,
                Some(b')' | b']') => depth -= 1,
                Some(b'>') if b.get(j.wrapping_sub(1)) != Some(&b'-') => depth -= 1,
                Some(b';') if depth <= 0 => break None,
                Some(b'{') if depth <= 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        let Some(open) = open else { continue };
        let end = close_of(b, open);
        let line_start = text[..at].rfind('\n').map_or(0, |k| k + 1);
        let first = text[..line_start].matches('\n').count() + 1;
        let lines = text[line_start..end].matches('\n').count() + 1;
        out.push((name, first, lines));
    }
    out
}

#[test]
fn no_module_uses_its_own_or_a_higher_layer() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/ARCHITECTURE.md"))
            .expect("docs/ARCHITECTURE.md");
    let layer = layers(&doc);
    let files = sources();
    let modules: BTreeSet<String> = files.iter().filter_map(|(r, _)| module_of(r)).collect();
    let unlisted: Vec<&String> = modules.iter().filter(|m| !layer.contains_key(*m)).collect();
    assert!(
        unlisted.is_empty(),
        "modules missing from docs/ARCHITECTURE.md's Layers table: {unlisted:?}"
    );
    let stale: Vec<&String> = layer.keys().filter(|m| !modules.contains(*m)).collect();
    assert!(
        stale.is_empty(),
        "the Layers table lists modules src/ lacks: {stale:?}"
    );
    let e = edges(&files);
    assert!(
        e.len() > 100,
        "only {} edges read: the scanner is broken",
        e.len()
    );
    let bad = violations(&e, &layer);
    assert!(bad.is_empty(), "upward imports:\n{}", bad.join("\n"));
    let c = circles(&e);
    assert!(c.is_empty(), "import circles: {c:?}");
}

#[test]
fn no_function_is_longer_than_a_screen_and_a_half() {
    let mut all = Vec::new();
    for (rel, text) in sources() {
        for (name, line, n) in functions(&text) {
            all.push((n, format!("src/{}:{line} {name}", rel.display())));
        }
    }
    assert!(
        all.len() > 500,
        "only {} functions read: the scanner is broken",
        all.len()
    );
    all.sort_by(|a, b| b.cmp(a));
    let over: Vec<String> = all
        .iter()
        .filter(|(n, _)| *n > MAX_FN_LINES)
        .map(|(n, f)| format!("{f}: {n} lines"))
        .collect();
    let over80 = all.iter().filter(|(n, _)| *n > 80).count();
    eprintln!(
        "{} functions; {over80} over 80 lines; the longest: {}",
        all.len(),
        all.iter()
            .take(5)
            .map(|(n, f)| format!("{f} ({n})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert!(
        over.is_empty(),
        "functions over {MAX_FN_LINES} lines (split them along their seams):\n{}",
        over.join("\n")
    );
}

// The checks themselves, on made-up sources: each must catch what it is for.

#[test]
fn the_scanner_sees_groups_and_re_exports_but_not_comments_strings_or_tests() {
    let src = r##"
use crate::{alpha, beta::{x, y}, Error};
pub use crate::gamma::Thing;
// use crate::commented;
/* use crate::blocked; /* nested crate::deeper */ */
const S: &str = "crate::in_string";
const R: &str = r#"crate::in_raw "quoted" "#;
fn f<'a>(c: char) -> &'a str { if c == '"' { crate::delta::go() } else { "" } }
#[cfg(test)]
mod tests {
    use crate::only_in_tests;
}
fn g() { crate::epsilon::h(); }
"##;
    let names: Vec<String> = crate_uses(&without_tests(&blank(src)))
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(
        names,
        ["alpha", "beta", "Error", "gamma", "delta", "epsilon"],
        "blanked: {}",
        without_tests(&blank(src))
    );
}

#[test]
fn an_upward_import_and_a_circle_are_caught() {
    let layer: BTreeMap<String, u32> = [("low", 1), ("mid", 2), ("high", 3)]
        .into_iter()
        .map(|(m, n)| (m.to_string(), n))
        .collect();
    let e = |from: &str, to: &str| Edge {
        from: from.into(),
        to: to.into(),
        file: PathBuf::from(format!("{from}.rs")),
        line: 7,
    };
    assert!(violations(&[e("high", "mid"), e("mid", "low")], &layer).is_empty());
    let up = violations(&[e("low", "mid")], &layer);
    assert_eq!(up.len(), 1);
    assert!(
        up[0].contains("src/low.rs:7: low (layer 1) uses mid (layer 2)"),
        "{up:?}"
    );
    assert_eq!(
        violations(&[e("mid", "mid2")], &layer).len(),
        1,
        "an unlisted module"
    );
    let same: BTreeMap<String, u32> = [("a", 1), ("b", 1)]
        .into_iter()
        .map(|(m, n)| (m.to_string(), n))
        .collect();
    assert_eq!(violations(&[e("a", "b")], &same).len(), 1, "same layer");
    let c = circles(&[e("a", "b"), e("b", "c"), e("c", "a"), e("c", "d")]);
    assert_eq!(c.len(), 1);
    assert_eq!(
        c[0].iter().map(String::as_str).collect::<Vec<_>>(),
        ["a", "b", "c"]
    );
}

#[test]
fn function_lengths_count_the_signature_and_skip_declarations() {
    let src = "trait T { fn decl(&self) -> u8; }\n\
               pub(crate) fn long<T: Into<u8>>(\n    a: T,\n) -> Vec<u8> {\n    let v = vec![1];\n    if true { v } else { vec![] }\n}\n\
               fn one() {}\n";
    let f = functions(&blank(src));
    assert_eq!(
        f,
        [("long".to_string(), 2, 6), ("one".to_string(), 8, 1)],
        "{f:?}"
    );
}
