//! The workspace's shape, checked on every test run (`scripts/check.sh`):
//! no import cycle between the modules or files of any crate, and no
//! function in `crates/` longer than `MAX_FUNCTION_LINES`.

use std::path::{Path, PathBuf};
use structure::{CrateGraph, functions, rust_files, tokenize};

/// The style guide aims for 80; nothing may pass this. `STRUCTURE_FN_LINES=80`
/// lists the functions over the aim instead.
const MAX_FUNCTION_LINES: usize = 100;

fn max_function_lines() -> usize {
    std::env::var("STRUCTURE_FN_LINES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(MAX_FUNCTION_LINES)
}

fn crates_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates")
}

#[test]
fn no_crate_has_an_import_cycle() {
    let mut found = Vec::new();
    for krate in ["core", "cli", "viewer"] {
        let graph = CrateGraph::read(&crates_dir().join(krate).join("src")).expect("readable sources");
        assert!(graph.imports.len() > 5, "{krate}: too few files read");
        for cycle in graph.cycles() {
            let names: Vec<String> = cycle.iter().map(|m| m.join("::")).collect();
            found.push(format!("{krate}: {}", names.join(" <-> ")));
        }
    }
    assert!(
        found.is_empty(),
        "import cycles (a module or file that imports a sibling importing it back):\n{}",
        found.join("\n")
    );
}

#[test]
fn no_function_is_over_the_limit() {
    let (limit, mut long) = (max_function_lines(), Vec::new());
    let files = rust_files(&crates_dir()).expect("readable sources");
    assert!(files.len() > 50, "too few files read");
    for file in files {
        let text = std::fs::read_to_string(&file).expect("readable");
        for f in functions(&tokenize(&text)) {
            if f.lines > limit {
                long.push(format!(
                    "{}:{} fn {}: {} lines",
                    file.display(),
                    f.line,
                    f.name,
                    f.lines
                ));
            }
        }
    }
    assert!(long.is_empty(), "functions over {limit} lines:\n{}", long.join("\n"));
}
