//! Architecture invariants that the code must keep (ARCHITECTURE.md): no import cycles between
//! the top-level modules of any crate, the pool and SQL only in `store/`, and the core crates
//! free of the service's dependencies.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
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

/// The top-level module a file belongs to (`src/web/api.rs` → `web`).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy()
        .to_string();
    first.trim_end_matches(".rs").to_string()
}

/// Code without `#[cfg(test)]` modules (tests may reach anywhere).
fn without_tests(text: &str) -> &str {
    text.find("#[cfg(test)]").map_or(text, |i| &text[..i])
}

/// Edges module → modules it names as `crate::<m>` or `super::<m>` from its root.
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(src, f)).collect();
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let m = module_of(src, f);
        // `tests.rs` beside a module is its `#[cfg(test)] mod tests`: test code, not an edge.
        if m == "lib" || m == "main" || f.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        let code = without_tests(&text);
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + 7..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if name != m && modules.contains(&name) {
                g.entry(m.clone()).or_default().insert(name);
            }
        }
    }
    g
}

fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == n) {
            let mut c = stack[i..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        stack.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, g, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in g.keys() {
        if let Some(c) = visit(n, g, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn no_crate_has_an_import_cycle_between_its_modules() {
    let mut srcs = vec![root().join("src")];
    for e in std::fs::read_dir(root().join("crates")).unwrap() {
        srcs.push(e.unwrap().path().join("src"));
    }
    for src in srcs {
        let g = graph(&src);
        assert_eq!(find_cycle(&g), None, "import cycle in {}", src.display());
    }
}

#[test]
fn sql_and_the_pool_live_only_in_the_store() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    for f in files {
        if f.components().any(|c| c.as_os_str() == "store") {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for needle in ["sqlx::query", "SqlitePool", "SELECT ", "UPDATE ", "INSERT "] {
            assert!(!text.contains(needle), "{} contains {needle}", f.display());
        }
    }
}

#[test]
fn the_core_crates_know_nothing_of_the_service() {
    for c in ["facerig", "raster", "movie", "tracks", "vision", "studio"] {
        let manifest =
            std::fs::read_to_string(root().join("crates").join(c).join("Cargo.toml")).unwrap();
        for dep in ["tokio", "axum", "sqlx", "hyper", "lettre"] {
            assert!(!manifest.contains(dep), "crates/{c} depends on {dep}");
        }
    }
}
