//! The architecture's rules as tests (rust-analyzer's `tidy`): which workspace crate may depend
//! on which (docs/architecture.md, checked against `cargo metadata`), that every library crate
//! documents itself and denies missing docs, that no source file grows past 600 lines
//! without a comment saying why, and that no crate's modules import each other in a cycle.
//! Each checker is also run on a planted violation, so a rule that stopped looking would fail
//! here.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The workspace crates each library may depend on (normal dependencies; tests may use more),
/// and the crates allowed a direct Burn dependency.
const ALLOWED: &[(&str, &[&str])] = &[
    ("soe-scenario", &[]),
    ("soe-sim", &["soe-scenario"]),
    ("soe-metrics", &["soe-scenario"]),
    ("soe-planners", &["soe-scenario", "soe-sim", "soe-metrics"]),
    ("soe-features", &["soe-scenario"]),
    ("soe-models", &["soe-scenario", "soe-sim", "soe-features"]),
    ("soe-synth", &["soe-scenario", "soe-sim", "soe-planners"]),
    ("soe-compose", &["soe-scenario", "soe-sim", "soe-metrics"]),
    ("soe-eval", &["soe-scenario", "soe-sim", "soe-metrics"]),
    ("soe-import", &["soe-scenario"]),
    ("soe-results", &["soe-compose", "soe-metrics"]),
    ("soe-report", &["soe-scenario", "soe-results"]),
    (
        "soe-pipeline",
        &[
            "soe-scenario",
            "soe-sim",
            "soe-planners",
            "soe-metrics",
            "soe-synth",
            "soe-models",
            "soe-features",
            "soe-compose",
            "soe-eval",
            "soe-report",
            "soe-results",
        ],
    ),
];
const BURN_ALLOWED: &[&str] = &["soe-models"];
const LONG_FILE_LINES: usize = 600;
/// What a file over the limit must carry, followed by its reason.
const LONG_FILE_MARK: &str = "// tidy: long file:";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Normal (non-dev) dependencies of each workspace package, from `cargo metadata`.
fn dependency_edges() -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(workspace_root())
        .output()
        .expect("cargo metadata");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut edges = BTreeMap::new();
    for p in m["packages"].as_array().unwrap() {
        let deps = p["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["kind"].is_null() || d["kind"] == "build")
            .map(|d| d["name"].as_str().unwrap().to_string())
            .collect();
        edges.insert(p["name"].as_str().unwrap().to_string(), deps);
    }
    edges
}

/// Every edge the rules forbid, as "crate -> dependency (why)".
fn edge_violations(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    let allowed: BTreeMap<&str, &[&str]> = ALLOWED.iter().copied().collect();
    let mut bad = Vec::new();
    for (krate, deps) in edges {
        for dep in deps {
            if dep == "xtask" {
                bad.push(format!("{krate} -> xtask (nothing depends on the binary)"));
            }
            if dep == "burn" && !BURN_ALLOWED.contains(&krate.as_str()) {
                bad.push(format!("{krate} -> burn (only soe-models depends on Burn)"));
            }
            if let Some(ok) = allowed.get(krate.as_str())
                && dep.starts_with("soe-")
                && !ok.contains(&dep.as_str())
            {
                bad.push(format!("{krate} -> {dep} (not an edge of docs/architecture.md)"));
            }
        }
        if krate.starts_with("soe-") && krate != "soe-e2e" && !allowed.contains_key(krate.as_str())
        {
            bad.push(format!("{krate}: a library crate without rules here"));
        }
    }
    bad
}

#[test]
fn crates_depend_only_along_the_architecture_edges() {
    let edges = dependency_edges();
    assert!(edges.contains_key("soe-metrics") && edges.contains_key("xtask"));
    let bad = edge_violations(&edges);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    // A planted violation of each rule is caught.
    let mut planted = edges.clone();
    planted.get_mut("soe-metrics").unwrap().insert("soe-sim".into());
    planted.get_mut("soe-report").unwrap().insert("burn".into());
    planted.get_mut("soe-eval").unwrap().insert("xtask".into());
    let caught = edge_violations(&planted);
    assert_eq!(
        caught,
        [
            "soe-eval -> xtask (nothing depends on the binary)",
            "soe-metrics -> soe-sim (not an edge of docs/architecture.md)",
            "soe-report -> burn (only soe-models depends on Burn)",
        ]
    );
}

/// Library crates whose lib.rs lacks a crate doc or `#![deny(missing_docs)]`.
fn undocumented(libs: &[(String, String)]) -> Vec<String> {
    libs.iter()
        .filter(|(_, src)| {
            let first = src.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
            !first.starts_with("//!") || !src.contains("#![deny(missing_docs)]")
        })
        .map(|(name, _)| name.clone())
        .collect()
}

#[test]
fn every_library_crate_documents_itself() {
    let root = workspace_root();
    let mut libs = Vec::new();
    for entry in std::fs::read_dir(root.join("crates")).unwrap() {
        let lib = entry.unwrap().path().join("src").join("lib.rs");
        if lib.is_file() {
            libs.push((lib.display().to_string(), std::fs::read_to_string(&lib).unwrap()));
        }
    }
    assert!(libs.len() >= 10, "{} library crates", libs.len());
    let bad = undocumented(&libs);
    assert!(bad.is_empty(), "no crate doc or no #![deny(missing_docs)]: {bad:?}");
    let planted = vec![("planted".to_string(), "#![deny(missing_docs)]\npub fn f() {}".into())];
    assert_eq!(undocumented(&planted), ["planted"]);
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() && name != "target" && !name.starts_with('.') {
            rust_files(&p, out);
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// Files over the limit without the mark and a reason after it.
fn long_files(files: &[(String, String)]) -> Vec<String> {
    files
        .iter()
        .filter(|(_, src)| {
            src.lines().count() > LONG_FILE_LINES
                && !src.lines().any(|l| {
                    l.trim_start()
                        .strip_prefix(LONG_FILE_MARK)
                        .is_some_and(|why| why.trim().len() > 10)
                })
        })
        .map(|(name, src)| format!("{name}: {} lines", src.lines().count()))
        .collect()
}

#[test]
fn no_source_file_is_over_600_lines_without_saying_why() {
    let root = workspace_root();
    let mut paths = Vec::new();
    for dir in ["crates", "xtask", "tests"] {
        rust_files(&root.join(dir), &mut paths);
    }
    assert!(paths.len() > 100, "{} files", paths.len());
    let files: Vec<_> = paths
        .iter()
        .map(|p| (p.display().to_string(), std::fs::read_to_string(p).unwrap()))
        .collect();
    let bad = long_files(&files);
    assert!(bad.is_empty(), "split these or say why ({LONG_FILE_MARK} ...): {bad:?}");
    let long = "fn f() {}\n".repeat(LONG_FILE_LINES + 1);
    let excused =
        format!("{LONG_FILE_MARK} one table of 700 constants, read top to bottom\n{long}");
    let planted = vec![("planted.rs".to_string(), long), ("excused.rs".to_string(), excused)];
    assert_eq!(long_files(&planted), ["planted.rs: 601 lines"]);
}

/// A module path from the crate root, e.g. `["world", "net"]`; the root is `[]`.
type ModPath = Vec<String>;

/// The source with comments and string and char literals blanked (newlines kept, so line
/// numbers hold): a path in a doc comment or a message is not a dependency.
fn code_only(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let at = |i: usize| c.get(i).copied().unwrap_or('\0');
    let word = |i: usize| i < c.len() && (c[i].is_alphanumeric() || c[i] == '_');
    let (mut out, mut i) = (String::with_capacity(src.len()), 0);
    // Skips `c[i..end]`, keeping its newlines.
    let skip = |out: &mut String, i: &mut usize, end: usize| {
        let end = end.min(c.len());
        out.extend(c[*i..end].iter().filter(|&&ch| ch == '\n'));
        *i = end;
    };
    while i < c.len() {
        // A raw string's opening `r#*"` (also `br`), unless the `r` ends an identifier.
        let r = if at(i) == 'b' { i + 1 } else { i };
        let hashes = (r + 1..).take_while(|&j| at(j) == '#').count();
        let raw = at(r) == 'r' && at(r + 1 + hashes) == '"' && (i == 0 || !word(i - 1));
        let end = if at(i) == '/' && at(i + 1) == '/' {
            (i..c.len()).find(|&j| c[j] == '\n').unwrap_or(c.len())
        } else if at(i) == '/' && at(i + 1) == '*' {
            let (mut j, mut depth) = (i, 0);
            while j < c.len() {
                match (c[j], at(j + 1)) {
                    ('/', '*') => (depth, j) = (depth + 1, j + 2),
                    ('*', '/') => (depth, j) = (depth - 1, j + 2),
                    _ => j += 1,
                }
                if depth == 0 {
                    break;
                }
            }
            j
        } else if raw {
            let close = |j: usize| at(j) == '"' && (1..=hashes).all(|k| at(j + k) == '#');
            (r + 2 + hashes..c.len()).find(|&j| close(j)).map_or(c.len(), |j| j + 1 + hashes)
        } else if at(i) == '"' {
            let mut j = i + 1;
            while j < c.len() && c[j] != '"' {
                j += if c[j] == '\\' { 2 } else { 1 };
            }
            j + 1
        } else if at(i) == '\'' && at(i + 1) == '\\' {
            (i + 3..c.len()).find(|&j| c[j] == '\'').map_or(c.len(), |j| j + 1)
        } else if at(i) == '\'' && at(i + 2) == '\'' {
            i + 3
        } else {
            out.push(c[i]);
            i += 1;
            continue;
        };
        skip(&mut out, &mut i, end);
        out.push(' ');
    }
    out
}

/// Identifiers (`$crate` kept whole, so it never reads as `crate`), `::` and single
/// punctuation characters, each with its line.
fn tokens(src: &str) -> Vec<(String, usize)> {
    let c: Vec<char> = code_only(src).chars().collect();
    let word = |ch: char| ch.is_alphanumeric() || ch == '_' || ch == '$';
    let (mut out, mut line, mut i) = (Vec::new(), 1, 0);
    while i < c.len() {
        let len = if word(c[i]) {
            (i..c.len()).find(|&j| !word(c[j])).unwrap_or(c.len()) - i
        } else if c[i] == ':' && c.get(i + 1) == Some(&':') {
            2
        } else {
            1
        };
        if c[i] == '\n' {
            line += 1;
        } else if !c[i].is_whitespace() {
            out.push((c[i..i + len].iter().collect(), line));
        }
        i += len;
    }
    out
}

/// The leaves of the path or use tree at `toks[i..]` (`a::b::{c, d::e as f, g::*}`), each as
/// its segments and the name it binds; and the index after the tree.
fn use_tree(
    toks: &[(String, usize)],
    mut i: usize,
    prefix: &[String],
) -> (Vec<(ModPath, String)>, usize) {
    let tok = |i: usize| toks.get(i).map_or("", |t| t.0.as_str());
    let is_word = |s: &str| s.starts_with(|ch: char| ch.is_alphanumeric() || ch == '_');
    let mut path = prefix.to_vec();
    let mut leaves = Vec::new();
    loop {
        if is_word(tok(i)) {
            path.push(tok(i).to_string());
            i += 1;
            if tok(i) == "::" {
                i += 1;
                continue;
            }
            let mut name = path[path.len() - 1].clone();
            if tok(i) == "as" && is_word(tok(i + 1)) {
                name = tok(i + 1).to_string();
                i += 2;
            }
            leaves.push((path, name));
        } else if tok(i) == "{" {
            i += 1;
            while i < toks.len() && tok(i) != "}" {
                let (inner, next) = use_tree(toks, i, &path);
                leaves.extend(inner);
                i = next.max(i + 1);
                i += usize::from(tok(i) == ",");
            }
            i += 1;
        } else if tok(i) == "*" {
            leaves.push((path, "*".into()));
            i += 1;
        }
        return (leaves, i);
    }
}

/// A path starting `crate::`, `self::` or `super::` made absolute from module `at`.
fn absolute(path: &[String], at: &[String]) -> Option<ModPath> {
    let mut base = at.to_vec();
    let mut rest = path;
    match rest.first().map(String::as_str) {
        Some("crate") => (base, rest) = (Vec::new(), &rest[1..]),
        Some("self") => rest = &rest[1..],
        Some("super") => {
            while rest.first().is_some_and(|s| s == "super") {
                base.pop()?;
                rest = &rest[1..];
            }
        }
        _ => return None,
    }
    Some(base.into_iter().chain(rest.iter().cloned()).collect())
}

/// What one file names: (from module, absolute path, line) for every `crate::`, `super::`
/// and `self::` path and `use` leaf; and its `pub use` re-exports as (module, name, path).
type Scan = (Vec<(ModPath, ModPath, usize)>, Vec<(ModPath, String, ModPath)>);

fn scan_file(src: &str, file_mod: &[String], modules: &BTreeSet<ModPath>) -> Scan {
    let toks = tokens(src);
    let tok = |i: usize| toks.get(i).map_or("", |t| t.0.as_str());
    let (mut refs, mut reexports) = (Vec::new(), Vec::new());
    // Inline `mod name {` blocks open around the current token, with the brace depth outside.
    let (mut depth, mut inline) = (0, Vec::<(String, usize)>::new());
    let mut i = 0;
    while i < toks.len() {
        let line = toks[i].1;
        let at: ModPath =
            file_mod.iter().cloned().chain(inline.iter().map(|m| m.0.clone())).collect();
        match tok(i) {
            "mod" if tok(i + 2) == "{" => {
                inline.push((tok(i + 1).to_string(), depth));
                i += 2;
                continue;
            }
            "{" => depth += 1,
            "}" => {
                depth -= 1;
                if inline.last().is_some_and(|m| m.1 == depth) {
                    inline.pop();
                }
            }
            "use" => {
                // `pub use`, `pub(crate) use`: the names others reach through this module.
                let back = |k: usize| if i >= k { tok(i - k) } else { "" };
                let public =
                    back(1) == "pub" || (back(1) == ")" && (3..=5).any(|k| back(k) == "pub"));
                let (leaves, next) = use_tree(&toks, i + 1, &[]);
                for (path, name) in leaves {
                    // A relative `use child::...` names a child module of this one.
                    let child = || {
                        let local: ModPath = at.iter().chain(&path).cloned().collect();
                        modules.contains(&local[..=at.len()]).then_some(local)
                    };
                    let Some(target) = absolute(&path, &at).or_else(child) else { continue };
                    if public && inline.is_empty() && name != "*" {
                        reexports.push((at.clone(), name, target.clone()));
                    }
                    refs.push((at.clone(), target, line));
                }
                i = next.max(i + 1);
                continue;
            }
            "crate" | "super" | "self" if tok(i + 1) == "::" && (i == 0 || tok(i - 1) != "::") => {
                let (leaves, next) = use_tree(&toks, i, &[]);
                for (path, _) in leaves {
                    refs.extend(absolute(&path, &at).map(|target| (at.clone(), target, line)));
                }
                i = next.max(i + 1);
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    (refs, reexports)
}

/// The module a file under src/ defines: `foo.rs`, `foo/mod.rs` are `foo`, `lib.rs` and
/// `main.rs` the root; `None` for `bin/`, whose files are crates of their own.
fn file_module(rel: &str) -> Option<ModPath> {
    let mut parts: ModPath = rel.strip_suffix(".rs")?.split('/').map(String::from).collect();
    match parts.as_slice() {
        [first, ..] if first == "bin" => return None,
        [one] if one == "lib" || one == "main" => parts.clear(),
        [.., last] if last == "mod" => _ = parts.pop(),
        _ => {}
    }
    Some(parts)
}

/// Every cycle among the child modules of any one module of a crate, given its src/ files as
/// (path under src/, text): "parent: {a, b}: a -> b (file:line), b -> a (file:line)", each
/// edge with the first place that makes it. A child's own children count as the child; a
/// parent's items are below its children (lib.rs and mod.rs are not nodes); `crate::Name`
/// counts as the module a parent re-exports `Name` from.
fn module_cycles(files: &[(String, String)]) -> Vec<String> {
    let modules: BTreeSet<ModPath> = files
        .iter()
        .filter_map(|(rel, _)| file_module(rel))
        .flat_map(|p| (0..=p.len()).map(move |k| p[..k].to_vec()))
        .collect();
    let (mut refs, mut reexports) = (Vec::new(), BTreeMap::new());
    for (rel, src) in files {
        let Some(module) = file_module(rel) else { continue };
        let (r, e) = scan_file(src, &module, &modules);
        refs.extend(r.into_iter().map(|(from, to, line)| (from, to, format!("{rel}:{line}"))));
        reexports.extend(e.into_iter().map(|(at, name, to)| ((at, name), to)));
    }
    let mut graphs: BTreeMap<ModPath, BTreeMap<(String, String), String>> = BTreeMap::new();
    for (from, mut to, place) in refs {
        // Follow re-exports (a few hops: `crate::X` -> `train::X` -> `meta::X`).
        for _ in 0..8 {
            let hop = (1..=to.len()).find_map(|k| {
                let via: &ModPath = reexports.get(&(to[..k - 1].to_vec(), to[k - 1].clone()))?;
                Some(via.iter().chain(&to[k..]).cloned().collect::<ModPath>())
            });
            match hop {
                Some(next) if next != to => to = next,
                _ => break,
            }
        }
        let k = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
        if k < from.len().min(to.len())
            && modules.contains(&from[..=k])
            && modules.contains(&to[..=k])
        {
            let edges = graphs.entry(from[..k].to_vec()).or_default();
            edges.entry((from[k].clone(), to[k].clone())).or_insert(place);
        }
    }
    let mut cycles = Vec::new();
    for (parent, edges) in graphs {
        let parent = if parent.is_empty() { "crate".into() } else { parent.join("::") };
        for scc in strongly_connected(&edges) {
            let within: Vec<String> = edges
                .iter()
                .filter(|((a, b), _)| scc.contains(a) && scc.contains(b))
                .map(|((a, b), place)| format!("{a} -> {b} ({place})"))
                .collect();
            let members: Vec<&str> = scc.iter().map(String::as_str).collect();
            cycles.push(format!("{parent}: {{{}}}: {}", members.join(", "), within.join(", ")));
        }
    }
    cycles
}

/// The strongly connected components of more than one node: the nodes that reach each
/// other (a depth-first reachability per node; these graphs have tens of nodes).
fn strongly_connected(edges: &BTreeMap<(String, String), String>) -> BTreeSet<BTreeSet<String>> {
    let nodes: BTreeSet<&String> = edges.keys().flat_map(|(a, b)| [a, b]).collect();
    let reach = |v: &String| {
        let (mut seen, mut todo) = (BTreeSet::new(), vec![v]);
        while let Some(u) = todo.pop() {
            for ((_, w), _) in edges.range((u.clone(), String::new())..).take_while(|e| &e.0.0 == u)
            {
                if seen.insert(w) {
                    todo.push(w);
                }
            }
        }
        seen
    };
    let reached: BTreeMap<&String, BTreeSet<&String>> =
        nodes.iter().map(|&v| (v, reach(v))).collect();
    nodes
        .iter()
        .map(|&v| {
            let back = |w: &&String| reached[w].contains(v) && reached[v].contains(*w);
            nodes.iter().copied().filter(back).cloned().collect::<BTreeSet<String>>()
        })
        .filter(|scc| scc.len() > 1)
        .collect()
}

/// Every workspace member's src/ (crates/*, xtask, tests) as (crate folder, files).
fn crate_sources() -> Vec<(String, Vec<(String, String)>)> {
    let root = workspace_root();
    let crates = std::fs::read_dir(root.join("crates")).unwrap().map(|e| e.unwrap().path());
    let mut dirs: Vec<PathBuf> = crates.chain([root.join("xtask"), root.join("tests")]).collect();
    dirs.sort();
    let mut out = Vec::new();
    for dir in dirs.into_iter().filter(|d| d.join("src").is_dir()) {
        let mut paths = Vec::new();
        rust_files(&dir.join("src"), &mut paths);
        paths.sort();
        let files = paths.iter().map(|p| {
            let rel = p.strip_prefix(dir.join("src")).unwrap().to_string_lossy().replace('\\', "/");
            (rel, std::fs::read_to_string(p).unwrap())
        });
        out.push((dir.file_name().unwrap().to_string_lossy().into_owned(), files.collect()));
    }
    out
}

#[test]
fn no_module_import_cycles_inside_a_crate() {
    let crates = crate_sources();
    assert!(crates.len() >= 13, "{} crates", crates.len());
    let bad: Vec<String> = crates
        .iter()
        .flat_map(|(name, files)| {
            module_cycles(files).into_iter().map(move |c| format!("{name} {c}"))
        })
        .collect();
    assert!(
        bad.is_empty(),
        "module import cycles (move the shared item down):\n{}",
        bad.join("\n")
    );
}

fn fake(files: &[(&str, &str)]) -> Vec<(String, String)> {
    files.iter().map(|(p, s)| (p.to_string(), s.to_string())).collect()
}

#[test]
fn a_planted_module_cycle_is_found_and_paths_in_comments_and_strings_are_not() {
    let cyclic = fake(&[
        ("lib.rs", "mod a;\nmod b;\nmod c;\nmod d;\npub use c::Thing;\n"),
        ("a.rs", "use crate::b::f;\n#[cfg(test)]\nmod tests {\n    use super::*;\n}\n"),
        // Through lib.rs's re-export: b -> c.
        ("b.rs", "pub fn f() {\n    let _ = crate::Thing;\n}\n"),
        ("c.rs", "use crate::{a::A, d};\npub struct Thing;\n"),
        ("d/mod.rs", "mod x;\nmod y;\n"),
        ("d/x.rs", "use super::y::Y;\n"),
        ("d/y.rs", "pub struct Y;\nfn g() { super::super::d::x::h(); }\n"),
    ]);
    assert_eq!(
        module_cycles(&cyclic),
        [
            "crate: {a, b, c}: a -> b (a.rs:1), b -> c (b.rs:2), c -> a (c.rs:1)",
            "d: {x, y}: x -> y (d/x.rs:1), y -> x (d/y.rs:2)",
        ]
    );
    let acyclic = fake(&[
        ("lib.rs", "mod a;\nmod b;\nmod c;\n"),
        ("a.rs", "use crate::b::f;\n"),
        ("b.rs", "pub fn f() { crate::c::g() }\n"),
        (
            "c.rs",
            "//! Not a use of crate::a::A.\n/* nor crate::b::f /* nested */ crate::a */\n\
             pub fn g<'a>(x: &'a str) {\n    let _ = (\"crate::a::A\", r#\"super::b\"#, '{');\n}\n\
             fn b() {}\n#[cfg(test)]\nmod tests {\n    use super::{b, g};\n}\n\
             macro_rules! m { () => { $crate::a::A } }\nfn h() { b\"x\"; crate::c::g(\"\") }\n",
        ),
    ]);
    assert_eq!(module_cycles(&acyclic), Vec::<String>::new());
}
