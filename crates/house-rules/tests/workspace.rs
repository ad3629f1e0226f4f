//! The house rules on the real workspace: the dependency table of docs/architecture.md is
//! what `cargo metadata` says, and nothing in the repository points at files outside it.

use std::path::{Path, PathBuf};
use std::process::Command;

use house_rules::{DependencyTable, outside_references, workspace_dependencies};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

#[test]
fn dependencies_are_the_table_of_the_architecture_page() {
    let page = std::fs::read_to_string(Path::new(ROOT).join("docs/architecture.md")).unwrap();
    let table = DependencyTable::parse(&page).unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(ROOT)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let actual = workspace_dependencies(&String::from_utf8(out.stdout).unwrap()).unwrap();
    let wrong = table.disagreements(&actual);
    assert!(
        wrong.is_empty(),
        "docs/architecture.md and the manifests disagree:\n{}",
        wrong.join("\n")
    );
}

/// Files a reader of the repository reads: sources, manifests, docs, scripts, units.
fn readable_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            // Build output, fuzzing corpora and artifacts are not the repository's text.
            if !["target", ".git", "corpus", "artifacts", "seeds", "fixtures"]
                .contains(&name.as_str())
            {
                readable_files(&path, out);
            }
        } else if [
            ".rs", ".md", ".toml", ".sh", ".py", ".service", ".urdf", "run",
        ]
        .iter()
        .any(|ext| name.ends_with(ext))
        {
            out.push(path);
        }
    }
}

#[test]
fn nothing_refers_to_files_outside_the_repository() {
    let mut files = Vec::new();
    readable_files(Path::new(ROOT), &mut files);
    assert!(
        files.len() > 100,
        "{} files found under {ROOT}",
        files.len()
    );
    let mut found = Vec::new();
    for f in files {
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        for (line, text) in outside_references(&text) {
            found.push(format!("{}:{line}: {text}", f.display()));
        }
    }
    assert!(
        found.is_empty(),
        "references outside the repository:\n{}",
        found.join("\n")
    );
}
