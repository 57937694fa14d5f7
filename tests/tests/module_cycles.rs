//! No import cycles between the modules of any crate (host workspace and firmware): within a crate, a module
//! that `use`s a sibling (through `crate::` or `super::`) may not be used by it back, directly or round a longer
//! loop. Test modules (`#[cfg(test)]` and below) and comments are not imports of the shipped code.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`sil::link`, `` for the crate root) -> source text of that module's file.
type Modules = BTreeMap<String, String>;

fn crate_modules(src: &Path) -> Modules {
    let mut out = Modules::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let rel = p.strip_prefix(src).unwrap().with_extension("");
                let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
                if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
                    parts.pop();
                }
                out.insert(parts.join("::"), std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    out
}

/// The code a module ships: up to its first `#[cfg(test)]`, without comment lines.
fn shipped_code(text: &str) -> String {
    let head = text.split("#[cfg(test)]").next().unwrap_or("");
    head.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n")
}

/// The identifiers following each occurrence of `prefix` (`crate::` or `super::`).
fn names_after<'a>(code: &'a str, prefix: &str) -> Vec<&'a str> {
    code.match_indices(prefix)
        .map(|(i, _)| {
            let rest = &code[i + prefix.len()..];
            let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
            &rest[..end]
        })
        .filter(|n| !n.is_empty())
        .collect()
}

/// Edges between siblings: for a reference from module `a` to module `b`, the children of their deepest common
/// ancestor that contain them (`sil::cases` -> `sil::link` is an edge; `sil::cases` -> `plot` is `sil` -> `plot`).
fn sibling_edges(mods: &Modules) -> BTreeSet<(String, String)> {
    let mut edges = BTreeSet::new();
    for (m, text) in mods {
        let code = shipped_code(text);
        let parent = m.rsplit_once("::").map(|(p, _)| p.to_string()).unwrap_or_default();
        let mut targets: Vec<String> = names_after(&code, "crate::").into_iter().map(str::to_string).collect();
        targets.extend(names_after(&code, "super::").into_iter().map(|n| {
            if parent.is_empty() {
                n.to_string()
            } else {
                format!("{parent}::{n}")
            }
        }));
        for d in targets {
            if !mods.contains_key(&d) {
                continue; // an item of the parent, not a module
            }
            let (mp, dp): (Vec<&str>, Vec<&str>) = (m.split("::").collect(), d.split("::").collect());
            let common = mp.iter().zip(&dp).take_while(|(a, b)| a == b).count();
            if common < mp.len() && common < dp.len() && !m.is_empty() {
                edges.insert((mp[..=common].join("::"), dp[..=common].join("::")));
            }
        }
    }
    edges
}

/// Every cycle of the sibling graph, each as the list of its modules.
fn cycles(edges: &BTreeSet<(String, String)>) -> Vec<Vec<String>> {
    let mut adj: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges {
        adj.entry(a).or_default().push(b);
    }
    let mut found = Vec::new();
    let mut state: BTreeMap<&str, u8> = BTreeMap::new();
    fn dfs<'a>(
        u: &'a str,
        adj: &BTreeMap<&'a str, Vec<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
        found: &mut Vec<Vec<String>>,
    ) {
        state.insert(u, 1);
        stack.push(u);
        for &v in adj.get(u).map(Vec::as_slice).unwrap_or(&[]) {
            match state.get(v) {
                Some(1) => {
                    let at = stack.iter().position(|&s| s == v).unwrap();
                    found.push(stack[at..].iter().map(|s| s.to_string()).collect());
                }
                None => dfs(v, adj, state, stack, found),
                _ => {}
            }
        }
        stack.pop();
        state.insert(u, 2);
    }
    let keys: Vec<&str> = adj.keys().copied().collect();
    for u in keys {
        if !state.contains_key(u) {
            dfs(u, &adj, &mut state, &mut Vec::new(), &mut found);
        }
    }
    found
}

fn crate_src_dirs(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if dir != root && (name == "target" || name.starts_with('.') || name == "fuzz") {
            continue;
        }
        if dir.join("Cargo.toml").is_file() && dir.join("src").is_dir() {
            out.push(dir.join("src"));
        }
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn no_module_of_any_crate_imports_round_a_cycle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let dirs = crate_src_dirs(root);
    // the host crates and the firmware's drivers and boards
    for must in ["controller-core/src", "protocol/src", "rotor/src", "host-sim/src", "firmware/drivers/src"] {
        assert!(dirs.iter().any(|d| d.ends_with(must)), "{must} not scanned: {dirs:?}");
    }
    let mut bad = Vec::new();
    for src in &dirs {
        for c in cycles(&sibling_edges(&crate_modules(src))) {
            bad.push(format!("{}: {}", src.strip_prefix(root).unwrap().display(), c.join(" -> ")));
        }
    }
    assert!(bad.is_empty(), "module import cycles:\n{}", bad.join("\n"));
}

#[test]
fn the_scan_finds_a_two_module_and_a_three_module_cycle() {
    let mods: Modules = [
        ("", "mod a; mod b; mod c; mod d;"),
        ("a", "use crate::b::X;"),
        ("b", "use crate::a::Y;\n// use crate::d::Z is a comment"),
        ("c", "use super::d::Z;"),
        ("d", "pub struct Z; use crate::e::W;"),
        ("e", "use crate::c::V;\n#[cfg(test)]\nmod tests { use crate::a::Y; }"),
        ("f", "use crate::g::Q;"),
        ("g", "#[cfg(test)]\nmod tests { use crate::f::P; }"),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    let mut found: Vec<BTreeSet<String>> =
        cycles(&sibling_edges(&mods)).into_iter().map(|c| c.into_iter().collect()).collect();
    found.sort();
    let want = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
    assert_eq!(found, vec![want(&["a", "b"]), want(&["c", "d", "e"])]);
}
