//! The layering ARCHITECTURE.md promises: every top-level module of the library
//! imports only from modules below it, so that no module imports one that imports
//! it back. Read from the source, so a new `use` that breaks the order fails here.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level modules from the ground up; a module may use only those before it.
const LAYERS: &[&[&str]] = &[
    &["diagnostic", "dsp", "parallel"],
    &["param", "interp"],
    &["quality"],
    &["codec"],
    &["clip"],
    &["platform"],
    &["synth"],
    &["behavior"],
    &["program"],
    &["bundle"],
    &["render"],
    &["scene"],
    &["engine"],
    &["sink"],
    &["export"],
    &["author", "picture"],
    &["playback"],
    &["capi"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// `crate::NAME` paths in code (comments stripped), and which top-level module
/// a name re-exported at the crate root comes from.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let tail = &rest[i + 7..];
            let name: String = tail
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                refs.insert(name);
            }
            rest = &rest[i + 7..];
        }
    }
    refs
}

/// Root re-exports (`pub use module::{A, B}`) as name → module.
fn root_exports(lib: &str) -> BTreeMap<String, String> {
    let mut map = BTreeMap::new();
    let flat = lib.replace('\n', " ");
    for stmt in flat.split(';') {
        let stmt = stmt.trim();
        let Some(rest) = stmt.strip_prefix("pub use ") else {
            continue;
        };
        let module = rest.split("::").next().unwrap().trim().to_owned();
        let names = match (rest.find('{'), rest.rfind('}')) {
            (Some(a), Some(b)) => rest[a + 1..b].to_owned(),
            _ => rest.rsplit("::").next().unwrap().to_owned(),
        };
        for n in names.split(',') {
            let n = n.trim();
            if !n.is_empty() {
                map.insert(n.to_owned(), module.clone());
            }
        }
    }
    map
}

#[test]
fn modules_import_only_from_the_layers_below_them() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let exports = root_exports(&lib);
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut bad = Vec::new();
    let mut seen = BTreeSet::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = top.trim_end_matches(".rs").to_owned();
        if module == "lib" || module == "main" || module == "cli" {
            continue;
        }
        let Some(own) = layer_of(&module) else {
            bad.push(format!("{}: module {module} is in no layer", rel.display()));
            continue;
        };
        seen.insert(module.clone());
        let text = std::fs::read_to_string(&f).unwrap();
        for name in crate_refs(&text) {
            let target = exports.get(&name).cloned().unwrap_or(name.clone());
            if target == module {
                continue;
            }
            match layer_of(&target) {
                Some(l) if l < own => {}
                Some(_) => bad.push(format!(
                    "{}: {module} uses crate::{name} (module {target}), which is not below it",
                    rel.display()
                )),
                None => bad.push(format!("{}: crate::{name} is in no layer", rel.display())),
            }
        }
    }
    assert!(bad.is_empty(), "layering broken:\n{}", bad.join("\n"));
    // A negative control: the checker must see real modules and real edges.
    assert!(
        seen.contains("behavior") && seen.contains("engine"),
        "{seen:?}"
    );
    assert!(crate_refs("use crate::clip::Clip; // crate::engine").contains("clip"));
    assert!(!crate_refs("// use crate::engine::Engine;").contains("engine"));
}
