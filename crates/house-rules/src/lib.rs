//! The house rules of the workspace, checked rather than only written down:
//!
//! - [`DependencyTable`]: the table "Crates and what each may depend on" of
//!   `docs/architecture.md`, parsed from the page itself, compared both ways with what
//!   `cargo metadata` says each crate depends on (a crate may use only what its row lists,
//!   and the row lists nothing the crate does not use, so the page stays true);
//! - [`outside_references`]: no comment or doc points at files outside the repository.
//!
//! The checks are plain functions of text, unit tested here; `tests/` runs them on the real
//! workspace.

use std::collections::{BTreeMap, BTreeSet};

/// Why a rule does not hold or its inputs cannot be read.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RuleError {
    /// The architecture page has no dependency table (or one without the expected columns).
    #[error("docs/architecture.md: no table with the columns `crate` and `may depend on`")]
    NoTable,
    /// A table row names a crate twice.
    #[error("docs/architecture.md: crate `{0}` has two rows")]
    DuplicateRow(String),
    /// `cargo metadata` output is not what it should be.
    #[error("cargo metadata: {0}")]
    Metadata(String),
}

/// Crate name to the crates it may depend on, from the architecture page.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DependencyTable {
    /// Normal (not dev, not build) dependencies allowed per crate.
    pub allowed: BTreeMap<String, BTreeSet<String>>,
}

/// The names in backticks of a table cell (`` `dq`, `nalgebra` `` gives both); text outside
/// backticks is commentary.
fn backticked(cell: &str) -> BTreeSet<String> {
    cell.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .filter(|s| !s.is_empty())
        .collect()
}

fn cells(line: &str) -> Vec<&str> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    t.split('|').map(str::trim).collect()
}

impl DependencyTable {
    /// Parses the first Markdown table of `page` whose header has the columns `crate` and
    /// `may depend on`. A crate's cell is its name in backticks; its dependencies are the
    /// names in backticks of its `may depend on` cell (none: `—`).
    ///
    /// # Errors
    /// [`RuleError::NoTable`], [`RuleError::DuplicateRow`].
    pub fn parse(page: &str) -> Result<Self, RuleError> {
        let lines: Vec<&str> = page.lines().collect();
        let header = lines
            .iter()
            .position(|l| {
                let c = cells(l);
                l.trim_start().starts_with('|')
                    && c.contains(&"crate")
                    && c.contains(&"may depend on")
            })
            .ok_or(RuleError::NoTable)?;
        let head = cells(lines[header]);
        let name_col = head
            .iter()
            .position(|c| *c == "crate")
            .ok_or(RuleError::NoTable)?;
        let deps_col = head
            .iter()
            .position(|c| *c == "may depend on")
            .ok_or(RuleError::NoTable)?;
        let mut allowed = BTreeMap::new();
        for line in lines[header + 2..]
            .iter()
            .take_while(|l| l.trim_start().starts_with('|'))
        {
            let c = cells(line);
            let (Some(name), Some(deps)) = (c.get(name_col), c.get(deps_col)) else {
                continue;
            };
            let Some(name) = backticked(name).into_iter().next() else {
                continue;
            };
            if allowed.insert(name.clone(), backticked(deps)).is_some() {
                return Err(RuleError::DuplicateRow(name));
            }
        }
        if allowed.is_empty() {
            return Err(RuleError::NoTable);
        }
        Ok(Self { allowed })
    }

    /// Every disagreement between the table and `actual` (crate to its normal dependencies),
    /// one sentence each; empty when they agree exactly.
    #[must_use]
    pub fn disagreements(&self, actual: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
        let mut out = Vec::new();
        for (name, deps) in actual {
            let Some(allowed) = self.allowed.get(name) else {
                out.push(format!("crate `{name}` has no row in the table"));
                continue;
            };
            for d in deps.difference(allowed) {
                out.push(format!(
                    "`{name}` depends on `{d}`, which its row does not allow"
                ));
            }
            for d in allowed.difference(deps) {
                out.push(format!(
                    "`{name}`'s row lists `{d}`, which it does not depend on (correct the table)"
                ));
            }
        }
        for name in self.allowed.keys().filter(|n| !actual.contains_key(*n)) {
            out.push(format!(
                "the table has a row for `{name}`, which is not a workspace crate"
            ));
        }
        out
    }
}

/// The normal dependencies of every workspace member, from the JSON of
/// `cargo metadata --format-version 1 --no-deps`.
///
/// # Errors
/// [`RuleError::Metadata`]: not JSON, or without the expected fields.
pub fn workspace_dependencies(
    metadata_json: &str,
) -> Result<BTreeMap<String, BTreeSet<String>>, RuleError> {
    let bad = |what: &str| RuleError::Metadata(what.to_owned());
    let v: serde_json::Value =
        serde_json::from_str(metadata_json).map_err(|e| RuleError::Metadata(e.to_string()))?;
    let mut out = BTreeMap::new();
    for p in v["packages"]
        .as_array()
        .ok_or_else(|| bad("no `packages`"))?
    {
        let name = p["name"]
            .as_str()
            .ok_or_else(|| bad("a package without `name`"))?;
        let deps = p["dependencies"]
            .as_array()
            .ok_or_else(|| bad("a package without `dependencies`"))?
            .iter()
            .filter(|d| d["kind"].is_null())
            .filter_map(|d| d["name"].as_str().map(str::to_owned))
            .collect();
        out.insert(name.to_owned(), deps);
    }
    Ok(out)
}

/// Markers of a reference to the team's notes outside the repository, each spelled in two
/// pieces so that this file does not match its own rule.
const OUTSIDE_MARKERS: [&str; 4] = [
    concat!("design", ".md"),
    concat!("reference", "/"),
    concat!("shared", "/"),
    concat!("aclog-paper", ".md"),
];

/// The lines of `text` (1-based) that refer to files outside the repository.
#[must_use]
pub fn outside_references(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| OUTSIDE_MARKERS.iter().any(|m| l.contains(m)))
        .map(|(i, l)| (i + 1, l.trim().to_owned()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAGE: &str = "# A\n\n| crate | role | may depend on | may not |\n|---|---|---|---|\n| `dq` | algebra | `nalgebra`, `thiserror` | I/O |\n| `alloc-count` | test support | — | being a dependency |\n\nafter\n";

    fn set(names: &[&str]) -> BTreeSet<String> {
        names.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn the_table_is_read_from_the_page() {
        let t = DependencyTable::parse(PAGE).unwrap();
        assert_eq!(t.allowed["dq"], set(&["nalgebra", "thiserror"]));
        assert_eq!(t.allowed["alloc-count"], set(&[]));
        assert_eq!(t.allowed.len(), 2);
    }

    #[test]
    fn a_page_without_the_table_is_an_error() {
        assert_eq!(
            DependencyTable::parse("| a | b |\n|---|---|\n"),
            Err(RuleError::NoTable)
        );
        let twice = PAGE.replace("| `alloc-count`", "| `dq`");
        assert_eq!(
            DependencyTable::parse(&twice),
            Err(RuleError::DuplicateRow("dq".into()))
        );
    }

    #[test]
    fn disagreements_go_both_ways() {
        let t = DependencyTable::parse(PAGE).unwrap();
        let mut actual = BTreeMap::new();
        actual.insert("dq".to_owned(), set(&["nalgebra", "tokio"]));
        actual.insert("alloc-count".to_owned(), set(&[]));
        actual.insert("new".to_owned(), set(&[]));
        let d = t.disagreements(&actual);
        assert_eq!(
            d,
            vec![
                "`dq` depends on `tokio`, which its row does not allow".to_owned(),
                "`dq`'s row lists `thiserror`, which it does not depend on (correct the table)"
                    .to_owned(),
                "crate `new` has no row in the table".to_owned(),
            ]
        );
        actual.remove("new");
        actual.insert("dq".to_owned(), set(&["nalgebra", "thiserror"]));
        assert!(t.disagreements(&actual).is_empty());
        actual.remove("alloc-count");
        assert_eq!(
            t.disagreements(&actual),
            vec!["the table has a row for `alloc-count`, which is not a workspace crate"]
        );
    }

    #[test]
    fn metadata_gives_normal_dependencies_only() {
        let json = r#"{"packages":[{"name":"a","dependencies":[
            {"name":"b","kind":null},{"name":"c","kind":"dev"},{"name":"d","kind":"build"}]}]}"#;
        let deps = workspace_dependencies(json).unwrap();
        assert_eq!(deps["a"], set(&["b"]));
        assert!(workspace_dependencies("{}").is_err());
    }

    #[test]
    fn outside_references_are_found_by_line() {
        let design = concat!("// see design", ".md §2");
        let netft = concat!("/// from reference", "/netft.md");
        let text = format!("fine\n{design}\nalso fine\n{netft}\n");
        assert_eq!(
            outside_references(&text),
            vec![(2, design.to_owned()), (4, netft.to_owned())]
        );
    }
}
