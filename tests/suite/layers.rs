//! The library's layers (see `src/lib.rs`) are folders, and imports only point downward:
//! `human` ← `model` ← `transcription` ← `solver` ← `strategy` ← `io` (← the binary's `cli`).
//! Every `crate::…` path in `src/` counts, in a `use` line or written inline, and the module
//! graph has no cycle — the library's and the binary's `cli` modules alike. The checker itself
//! is tested on inputs that break each rule.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's layers, lowest first. `human` is a leaf every layer may use.
const LAYERS: [&str; 6] = ["human", "model", "transcription", "solver", "strategy", "io"];

fn rank(layer: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == layer)
}

/// A module by its path below `crate`, e.g. `model::cost` (a layer's own `mod.rs` is the layer).
type Module = String;

/// The module a source file under `src/` defines: `src/model/cost.rs` → `model::cost`,
/// `src/solver/mod.rs` → `solver`, `src/human.rs` → `human`.
fn module_of(relative: &Path) -> Module {
    let mut parts: Vec<String> = relative.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file name");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" {
        parts.push(stem.to_string());
    }
    parts.join("::")
}

/// Every module a file's code names through `crate::`, with the line it is named on. Comment
/// lines are skipped; a grouped `use crate::{…}` is refused (it would hide what is imported).
fn references(text: &str) -> Result<Vec<(Module, usize)>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let code = line.trim_start();
        if code.starts_with("//") {
            continue;
        }
        if code.contains("crate::{") {
            return Err(format!("line {}: a grouped `crate::{{…}}` import; name each layer's path", i + 1));
        }
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            let before = &rest[..at];
            rest = &rest[at + "crate::".len()..];
            // `$crate::` in macros and identifiers ending in `crate` are not paths into this crate.
            if before.ends_with('$') || before.ends_with(|c: char| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let path: Vec<&str> = rest
                .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .next()
                .unwrap_or("")
                .split("::")
                .filter(|s| !s.is_empty())
                .collect();
            // crate::layer::module (or crate::layer alone, or crate::human).
            let module = match path.as_slice() {
                [] => continue,
                [layer] => layer.to_string(),
                [layer, module, ..] if module.chars().next().is_some_and(|c| c.is_lowercase()) => {
                    format!("{layer}::{module}")
                }
                [layer, ..] => layer.to_string(),
            };
            out.push((module, i + 1));
        }
    }
    Ok(out)
}

fn layer_of(module: &str) -> &str {
    module.split("::").next().unwrap_or(module)
}

/// Upward imports, unknown layers and cycles in a module graph; empty when the layering holds.
fn violations(graph: &BTreeMap<Module, Vec<(Module, usize)>>) -> Vec<String> {
    let mut out = Vec::new();
    for (from, refs) in graph {
        let Some(own) = rank(layer_of(from)) else {
            out.push(format!("{from}: not in a layer folder ({})", LAYERS.join(", ")));
            continue;
        };
        for (to, line) in refs {
            match rank(layer_of(to)) {
                None => out.push(format!("{from}, line {line}: crate::{to} is in no layer")),
                Some(r) if r > own => out.push(format!(
                    "{from}, line {line}: imports crate::{to}, an upper layer ({} above {})",
                    layer_of(to),
                    layer_of(from)
                )),
                Some(_) => {}
            }
        }
    }
    out.extend(cycles(graph));
    out
}

/// The import cycles of a module graph (a module naming its own submodules or itself is not one).
fn cycles(graph: &BTreeMap<Module, Vec<(Module, usize)>>) -> Vec<String> {
    let mut out = Vec::new();
    let edges: BTreeMap<&str, BTreeSet<&str>> = graph
        .iter()
        .map(|(from, refs)| {
            let targets = refs
                .iter()
                .map(|(to, _)| to.as_str())
                .filter(|to| {
                    to != from && !to.starts_with(&format!("{from}::")) && !from.starts_with(&format!("{to}::"))
                })
                .filter(|to| graph.contains_key(*to))
                .collect();
            (from.as_str(), targets)
        })
        .collect();
    fn visit<'a>(
        node: &'a str,
        edges: &BTreeMap<&'a str, BTreeSet<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
        out: &mut Vec<String>,
    ) {
        state.insert(node, 1);
        stack.push(node);
        for &next in edges.get(node).into_iter().flatten() {
            match state.get(next) {
                Some(1) => {
                    let at = stack.iter().position(|n| *n == next).unwrap();
                    out.push(format!("import cycle: {} -> {next}", stack[at..].join(" -> ")));
                }
                Some(_) => {}
                None => visit(next, edges, state, stack, out),
            }
        }
        stack.pop();
        state.insert(node, 2);
    }
    let mut state = BTreeMap::new();
    for &node in edges.keys() {
        if !state.contains_key(node) {
            visit(node, &edges, &mut state, &mut Vec::new(), &mut out);
        }
    }
    out
}

/// Every `.rs` file below `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("read a source folder") {
            let path = entry.expect("a source folder entry").path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    walk(dir, &mut files);
    files.sort();
    files
}

/// The library's source files (the binary's `main.rs` and `cli/` are above every layer).
fn library_files(src: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("read src/") {
            let path = entry.expect("src/ entry").path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    walk(src, &mut files);
    files.retain(|f| {
        let rel = f.strip_prefix(src).unwrap();
        rel != Path::new("lib.rs") && rel != Path::new("main.rs") && !rel.starts_with("cli")
    });
    files.sort();
    files
}

#[test]
fn imports_point_only_downward_and_form_no_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut graph = BTreeMap::new();
    let mut problems = Vec::new();
    for file in library_files(&src) {
        let module = module_of(file.strip_prefix(&src).unwrap());
        let text = std::fs::read_to_string(&file).unwrap();
        match references(&text) {
            Ok(refs) => {
                graph.insert(module, refs);
            }
            Err(e) => problems.push(format!("{}: {e}", file.display())),
        }
    }
    assert!(graph.len() > 20, "only {} modules found under src/", graph.len());
    problems.extend(violations(&graph));
    assert!(problems.is_empty(), "the layering of src/ is broken:\n{}", problems.join("\n"));
}

/// The binary's `cli` modules (`src/cli/…`, which reach the library as `plan::…`) import each
/// other without a cycle: `run` (the order of work), `spatial` and `starts` share `phases`
/// below them instead of calling into each other.
#[test]
fn the_cli_modules_form_no_import_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut graph = BTreeMap::new();
    for file in rust_files(&src.join("cli")) {
        let module = module_of(file.strip_prefix(&src).unwrap());
        let text = std::fs::read_to_string(&file).unwrap();
        let refs = references(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!(
            refs.iter().all(|(to, _)| to == "cli" || to.starts_with("cli::")),
            "{}: the binary's modules name only crate::cli (the library is `plan::`): {refs:?}",
            file.display()
        );
        graph.insert(module, refs);
    }
    assert!(graph.len() > 10, "only {} cli modules found", graph.len());
    let found = cycles(&graph);
    assert!(found.is_empty(), "the cli modules import each other in a circle:\n{}", found.join("\n"));
    // The checker sees the circle this test was written against: run → spatial → run.
    let circle = |m: &str, to: &str| (m.to_string(), vec![(to.to_string(), 1)]);
    let old: BTreeMap<_, _> = [circle("cli::run", "cli::spatial"), circle("cli::spatial", "cli::run")].into();
    assert!(!cycles(&old).is_empty());
}

#[test]
fn the_binary_is_the_only_user_of_the_cli_and_the_library_never_names_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for file in library_files(&src) {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(!text.contains("crate::cli"), "{} names the binary's cli module", file.display());
    }
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let declared: BTreeSet<&str> = lib.lines().filter_map(|l| l.strip_prefix("pub mod ")?.strip_suffix(';')).collect();
    assert_eq!(declared, LAYERS.iter().copied().collect(), "lib.rs declares exactly the layers");
}

/// The checker finds what it is meant to find.
#[test]
fn the_checker_rejects_upward_imports_cycles_and_grouped_imports() {
    let graph = |entries: &[(&str, &[&str])]| -> BTreeMap<Module, Vec<(Module, usize)>> {
        entries.iter().map(|(m, refs)| (m.to_string(), refs.iter().map(|r| (r.to_string(), 1)).collect())).collect()
    };
    // Downward only: fine.
    assert!(violations(&graph(&[("io::summary", &["model::cost", "human"]), ("model::cost", &[])])).is_empty());
    // The domain importing the Ipopt boundary (the old problem → ipopt edge).
    let up = violations(&graph(&[("model::problem", &["solver::ipopt"]), ("solver::ipopt", &[])]));
    assert!(up.len() == 1 && up[0].contains("upper layer"), "{up:?}");
    // Two modules of one layer importing each other.
    let cycle = violations(&graph(&[("io::paths", &["io::output"]), ("io::output", &["io::paths"])]));
    assert!(cycle.iter().any(|v| v.contains("import cycle")), "{cycle:?}");
    // A file outside the layer folders.
    assert!(!violations(&graph(&[("planner", &[])])).is_empty());
    // References are found inline too, and grouped imports are refused.
    let refs = references("fn f() { crate::solver::ipopt::solve(); }\n// crate::io::config in a comment\n").unwrap();
    assert_eq!(refs, vec![("solver::ipopt".to_string(), 1)]);
    assert!(references("use crate::{model, io};").is_err());
    assert_eq!(references("use crate::model::cost::{CostTerms, cost_terms};").unwrap()[0].0, "model::cost");
}
