//! The crates' module graphs point one way: no module imports a module that imports it back
//! (issue 16, "crates of one concern"). A module's imports are every path it names through
//! `crate::`, `super::` or `self::`, and every child module it names; a path ends at the
//! deepest module it reaches. What a module's ancestors define (the crate root's `Vec2`, a
//! parent's error type) is its namespace, not an import: those edges are not counted. Doc
//! comments and `mod tests` are not read. Cycles between crates cannot exist: cargo refuses
//! them.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every library of the workspace, by its `src/` directory.
const CRATES: [&str; 9] = [
    "src",
    "protocol/src",
    "plant/src",
    "controller/src",
    "dashboard/src",
    "sim/src",
    "link/src",
    "harness/src",
    "sweep/src",
];

type Module = Vec<String>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `src/a/b.rs` and `src/a/b/mod.rs` → `[a, b]`; `lib.rs`, `main.rs` → `[]`.
fn module_of(root: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(root).unwrap().with_extension("");
    let mut parts: Module =
        rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The source without `//` comments and without `mod tests { … }`.
fn code_of(text: &str) -> String {
    let lines: Vec<&str> = text
        .lines()
        .map(|l| match l.find("//") {
            Some(i) if !l[..i].contains('"') => &l[..i],
            _ => l,
        })
        .collect();
    let mut code = lines.join("\n");
    while let Some(start) = code.find("mod tests {") {
        let mut depth = 0;
        let mut end = code.len();
        for (i, c) in code[start..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = start + i + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        code.replace_range(start..end, "");
    }
    code
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths that start at `text[at..]` (`a::b::C`, or each member of `a::{b::C, d}`).
fn paths_at(text: &str, at: usize) -> Vec<Vec<String>> {
    let mut segments = Vec::new();
    let mut rest = &text[at..];
    loop {
        let len = rest.find(|c: char| !is_ident(c)).unwrap_or(rest.len());
        if len == 0 {
            break;
        }
        segments.push(rest[..len].to_owned());
        rest = &rest[len..];
        let Some(next) = rest.strip_prefix("::") else { break };
        rest = next;
        if let Some(group) = rest.strip_prefix('{') {
            // Split the group at its top-level commas.
            let (mut depth, mut start, mut out) = (0, 0, Vec::new());
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        out.push(&group[start..i]);
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(&group[start..i]);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            return out
                .into_iter()
                .flat_map(|member| {
                    let t = member.trim_start();
                    paths_at(t, 0).into_iter().map(|tail| [segments.clone(), tail].concat())
                })
                .collect();
        }
    }
    vec![segments]
}

/// The module graph of one crate: module → the modules it imports.
fn graph(root: &Path) -> BTreeMap<Module, BTreeSet<Module>> {
    let mut files = Vec::new();
    rust_files(root, &mut files);
    let modules: BTreeMap<Module, String> = files
        .iter()
        .map(|f| (module_of(root, f), code_of(&std::fs::read_to_string(f).unwrap())))
        .collect();
    let known: BTreeSet<&Module> = modules.keys().collect();
    let deepest = |path: &[String]| -> Module {
        (0..=path.len()).rev().map(|n| path[..n].to_vec()).find(|m| known.contains(m)).unwrap()
    };
    let mut edges = BTreeMap::new();
    for (module, code) in &modules {
        let children: BTreeSet<&str> = known
            .iter()
            .filter(|m| m.len() == module.len() + 1 && m.starts_with(module))
            .map(|m| m[module.len()].as_str())
            .collect();
        let mut to = BTreeSet::new();
        for (at, _) in code.char_indices() {
            if at > 0 && code[..at].chars().next_back().is_some_and(|c| is_ident(c) || c == ':') {
                continue;
            }
            for path in paths_at(code, at) {
                // `pub(crate)` and a lone `self` name no module.
                let Some(first) = path.first().filter(|_| path.len() > 1) else { continue };
                let target = match first.as_str() {
                    "crate" => deepest(&path[1..]),
                    "super" | "self" => {
                        let mut base = module.clone();
                        let mut rest = &path[..];
                        while let Some((head, tail)) = rest.split_first() {
                            match head.as_str() {
                                "super" => {
                                    base.pop();
                                }
                                "self" => {}
                                _ => break,
                            }
                            rest = tail;
                        }
                        deepest(&[base, rest.to_vec()].concat())
                    }
                    child if path.len() > 1 && children.contains(child) => {
                        deepest(&[module.clone(), path.clone()].concat())
                    }
                    _ => continue,
                };
                if !module.starts_with(&target) {
                    to.insert(target);
                }
            }
        }
        edges.insert(module.clone(), to);
    }
    edges
}

/// A cycle of the graph, if it has one (as the modules along it).
fn cycle(edges: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    fn visit(
        m: &Module,
        edges: &BTreeMap<Module, BTreeSet<Module>>,
        state: &mut BTreeMap<Module, u8>,
        stack: &mut Vec<Module>,
    ) -> Option<Vec<Module>> {
        state.insert(m.clone(), 1);
        stack.push(m.clone());
        for n in edges.get(m).into_iter().flatten() {
            match state.get(n).copied().unwrap_or(0) {
                1 => {
                    let from = stack.iter().position(|s| s == n).unwrap();
                    let mut c = stack[from..].to_vec();
                    c.push(n.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(n, edges, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(m.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    edges.keys().find_map(|m| {
        if state.contains_key(m) { None } else { visit(m, edges, &mut state, &mut Vec::new()) }
    })
}

fn name(m: &Module) -> String {
    if m.is_empty() { "(root)".to_owned() } else { m.join("::") }
}

#[test]
fn no_module_imports_a_module_that_imports_it_back() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    for dir in CRATES {
        let edges = graph(&workspace.join(dir));
        assert!(edges.len() > 1, "{dir}: the modules were read");
        if let Some(c) = cycle(&edges) {
            found.push(format!("{dir}: {}", c.iter().map(name).collect::<Vec<_>>().join(" → ")));
        }
    }
    assert!(found.is_empty(), "import cycles:\n{}", found.join("\n"));
}

/// The reader finds a cycle where there is one: otherwise the test above could not fail.
#[test]
fn the_cycle_check_sees_a_cycle() {
    let dir = std::env::temp_dir().join(format!("slidewire-layout-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::write(dir.join("lib.rs"), "mod a;\nmod b;\npub use b::Thing;\n").unwrap();
    std::fs::write(dir.join("a/mod.rs"), "mod c;\nuse crate::{b::X, Thing};\n").unwrap();
    std::fs::write(dir.join("a/c.rs"), "// use crate::b; (a comment)\npub(crate) fn f() {}\n")
        .unwrap();
    std::fs::write(
        dir.join("b.rs"),
        "use super::a::c::f;\n#[cfg(test)]\nmod tests {\n    use crate::a;\n}\n",
    )
    .unwrap();
    let edges = graph(&dir);
    let m = |s: &str| {
        if s.is_empty() { vec![] } else { s.split("::").map(str::to_owned).collect::<Module>() }
    };
    assert_eq!(edges[&m("")], BTreeSet::from([m("b")]));
    // `Thing` is the root's: a namespace, not an import.
    assert_eq!(edges[&m("a")], BTreeSet::from([m("b")]));
    assert_eq!(edges[&m("a::c")], BTreeSet::new());
    assert_eq!(edges[&m("b")], BTreeSet::from([m("a::c")]));
    assert_eq!(cycle(&edges), None);
    std::fs::write(dir.join("a/c.rs"), "use crate::b::Z;\n").unwrap();
    // b → a::c → b.
    assert_eq!(cycle(&graph(&dir)), Some(vec![m("b"), m("a::c"), m("b")]));
    std::fs::remove_dir_all(&dir).unwrap();
}
