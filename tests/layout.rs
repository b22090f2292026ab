//! The layout the module docs describe, kept so: no two modules of `src/`
//! import each other (neither two files nor two top-level folders), and the
//! online daemon does not import the offline study.
//!
//! Imports are read from the source text: every `crate::…` and `super::…`
//! path outside comments and test code (`tests.rs`, `*_tests.rs`, a
//! trailing `#[cfg(test)] mod tests { … }`), brace groups one level deep,
//! resolved to the longest path that is a file of `src/`. A module's use
//! of its own parent (the folder's `mod.rs`, where it is declared) is its
//! namespace, not an import, and is left out. Test code may cross layers:
//! the wire contract's round-trip test reads the message back through the
//! fleet's readers on purpose.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

type Module = Vec<String>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// `src/a/b.rs` → `a::b`; `src/a/mod.rs` → `a`; `src/lib.rs` → the root.
fn module_of(src: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut m: Module = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
    if matches!(m.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        m.pop();
    }
    m
}

fn is_test_file(file: &Path) -> bool {
    let stem = file.file_stem().unwrap().to_string_lossy();
    stem == "tests" || stem.ends_with("_tests")
}

/// The code of a file without comments and without a trailing test module.
fn code_of(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]")
            && lines
                .get(i + 1)
                .is_some_and(|n| n.trim_start().starts_with("mod tests {"))
        {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn ident_len(s: &str) -> usize {
    s.char_indices()
        .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_'))
        .map_or(s.len(), |(i, _)| i)
}

/// The path segments after `start` (`a::b::C`), and the items of a brace
/// group that follows it (`{x::Y, z}`), one level deep.
fn paths_at(s: &str) -> Vec<Vec<String>> {
    let mut head = Vec::new();
    let mut rest = s;
    loop {
        let n = ident_len(rest);
        if n == 0 {
            break;
        }
        head.push(rest[..n].to_string());
        rest = &rest[n..];
        match rest.strip_prefix("::") {
            Some(r) => rest = r,
            None => return vec![head],
        }
    }
    let Some(group) = rest.strip_prefix('{') else {
        return vec![head];
    };
    let end = group.find('}').unwrap_or(group.len());
    group[..end]
        .split(',')
        .map(|item| {
            let item = item.trim().trim_start_matches('{');
            let mut p = head.clone();
            p.extend(
                item.split("::")
                    .map(|seg| seg[..ident_len(seg)].to_string())
                    .take_while(|seg| !seg.is_empty()),
            );
            p
        })
        .collect()
}

/// The modules `file` (module `me`) imports, resolved against `modules`.
fn imports(code: &str, me: &Module, modules: &BTreeSet<Module>) -> BTreeSet<Module> {
    let mut found = BTreeSet::new();
    for (at, _) in code.match_indices("crate::").chain(code.match_indices("super::")) {
        let before = code[..at].chars().next_back();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        let mut base: Module = Vec::new();
        let mut rest = &code[at..];
        if let Some(r) = rest.strip_prefix("crate::") {
            rest = r;
        } else {
            // `super` of `a::b` (file `a/b.rs` or folder `a/b/mod.rs`) is `a`.
            base = me.clone();
            while let Some(r) = rest.strip_prefix("super::") {
                base.pop();
                rest = r;
            }
        }
        for tail in paths_at(rest) {
            let mut full = base.clone();
            full.extend(tail);
            while !full.is_empty() && !modules.contains(&full) {
                full.pop();
            }
            let own_parent = full.len() < me.len() && me.starts_with(&full);
            if !full.is_empty() && full != *me && !own_parent {
                found.insert(full);
            }
        }
    }
    found
}

struct Graph {
    edges: BTreeMap<Module, BTreeSet<Module>>,
}

fn graph() -> Graph {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeSet<Module> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut edges = BTreeMap::new();
    for f in files.iter().filter(|f| !is_test_file(f)) {
        let me = module_of(&src, f);
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        edges.insert(me.clone(), imports(&code, &me, &modules));
    }
    Graph { edges }
}

fn name(m: &[String]) -> String {
    format!("crate::{}", m.join("::"))
}

#[test]
fn no_two_files_import_each_other() {
    let g = graph();
    let mut pairs = Vec::new();
    for (a, to) in &g.edges {
        for b in to {
            if a < b && g.edges.get(b).is_some_and(|back| back.contains(a)) {
                pairs.push(format!("{} ⇄ {}", name(a), name(b)));
            }
        }
    }
    assert!(pairs.is_empty(), "modules that import each other: {pairs:#?}");
}

#[test]
fn no_two_top_level_modules_import_each_other() {
    let g = graph();
    let mut top: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, to) in &g.edges {
        let Some(ta) = a.first() else { continue };
        for b in to {
            if let Some(tb) = b.first()
                && tb != ta
            {
                top.entry(ta.clone()).or_default().insert(tb.clone());
            }
        }
    }
    let mut pairs = Vec::new();
    for (a, to) in &top {
        for b in to {
            if a < b && top.get(b).is_some_and(|back| back.contains(a)) {
                pairs.push(format!("crate::{a} ⇄ crate::{b}"));
            }
        }
    }
    assert!(pairs.is_empty(), "top-level modules that import each other: {pairs:#?}");
}

#[test]
fn the_daemon_does_not_import_the_study() {
    let g = graph();
    let bad: Vec<String> = g
        .edges
        .iter()
        .filter(|(a, _)| a.first().is_some_and(|t| t == "daemon"))
        .flat_map(|(a, to)| {
            to.iter()
                .filter(|b| b.first().is_some_and(|t| t == "study"))
                .map(move |b| format!("{} → {}", name(a), name(b)))
        })
        .collect();
    assert!(bad.is_empty(), "the daemon imports the study: {bad:#?}");
}

/// The reader itself finds what it should: a known one-way import, both
/// forms of `super`, and a brace group.
#[test]
fn the_reader_sees_imports() {
    let g = graph();
    let daemon_policy = vec!["closed_loop".to_string(), "daemon_policy".to_string()];
    let to = &g.edges[&daemon_policy];
    assert!(
        to.contains(&vec!["daemon".to_string(), "counters".to_string()]),
        "{to:?}"
    );
    assert!(to.contains(&vec!["dynamic".to_string(), "run".to_string()]), "{to:?}");
    let year = vec!["closed_loop".to_string(), "year".to_string()];
    assert!(g.edges[&year].contains(&daemon_policy), "super:: in a file module");
    let modules: BTreeSet<Module> = [
        vec!["a".to_string()],
        vec!["a".to_string(), "b".to_string()],
        vec!["c".to_string()],
    ]
    .into_iter()
    .collect();
    let me = vec!["c".to_string()];
    let found = imports("use crate::a::{b::X, Y};\nlet v = crate::a::b::f();", &me, &modules);
    assert_eq!(found.len(), 2, "{found:?}");
    let commented = imports("// use crate::a::b::X;\n", &me, &modules);
    assert_eq!(
        commented.len(),
        1,
        "comments are not dropped by imports() itself but by code_of()"
    );
    assert!(imports(&code_of("// use crate::a::b::X;\n"), &me, &modules).is_empty());
}
