//! What both binaries need to name a problem in a TOML file by key and line: byte offsets to
//! lines, "did you mean" suggestions, and [`deserialize_all`], which reads a serde type whose
//! every key has a default and reports *every* bad key, not only the first serde meets.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeString, DeTable, DeValue};

/// Byte offset to 1-based line.
#[derive(Debug, Clone, Default)]
pub struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    /// The index of `text`.
    pub fn new(text: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self { starts }
    }

    /// 1-based line of the byte at `offset`.
    pub fn line(&self, offset: usize) -> usize {
        self.starts.partition_point(|&s| s <= offset).max(1)
    }
}

/// Up to two known names close to `unknown` (a typo, a missing or extra word part), best
/// first; empty if nothing is close.
pub fn suggest<'c>(unknown: &str, candidates: impl IntoIterator<Item = &'c str>) -> Vec<&'c str> {
    let threshold = (unknown.chars().count() / 3).max(1);
    let mut scored: Vec<(usize, &str)> = candidates
        .into_iter()
        .map(|c| (similarity_distance(unknown, c), c))
        .filter(|(d, _)| *d <= threshold)
        .collect();
    // Stable: ties keep the candidates' order.
    scored.sort_by_key(|(d, _)| *d);
    let best = scored.first().map(|(d, _)| *d);
    scored
        .into_iter()
        .filter(|(d, _)| Some(*d) == best)
        .take(2)
        .map(|(_, c)| c)
        .collect()
}

/// ` (did you mean `a`?)`, ` (did you mean `a` or `b`?)` or nothing; `open` and `close`
/// quote each name.
pub fn did_you_mean(suggestions: &[&str], open: &str, close: &str) -> String {
    match suggestions {
        [] => String::new(),
        [one] => format!(" (did you mean {open}{one}{close}?)"),
        [one, two, ..] => format!(" (did you mean {open}{one}{close} or {open}{two}{close}?)"),
    }
}

/// Edit distance to `candidate` or (plus one) to any `_`-prefix of it, so `stifness` is
/// close to `stiffness_translation`.
fn similarity_distance(unknown: &str, candidate: &str) -> usize {
    let mut best = levenshtein(unknown, candidate);
    for (i, _) in candidate.match_indices('_') {
        best = best.min(levenshtein(unknown, &candidate[..i]) + 1);
    }
    best
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut previous: Vec<usize> = (0..=b.len()).collect();
    let mut current = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        current[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = previous[j] + usize::from(ca != *cb);
            current[j + 1] = substitution.min(previous[j + 1] + 1).min(current[j] + 1);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[b.len()]
}

/// One problem in a TOML file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    /// Dotted key (`timing.sample_time_s`), or empty for a syntax error.
    pub key: String,
    /// 1-based line of the key (or of the syntax error).
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// `key: message (line N)`, so the text starts with the key.
impl std::fmt::Display for Issue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if !self.key.is_empty() {
            write!(f, "{}: ", self.key)?;
        }
        write!(f, "{}", self.message)?;
        match self.line {
            Some(line) => write!(f, " (line {line})"),
            None => Ok(()),
        }
    }
}

/// A file read by [`deserialize_all`]: the value and the line of every key (dotted).
#[derive(Debug)]
pub struct Read<T> {
    /// The value.
    pub value: T,
    /// Line of every key and table header, by dotted key.
    pub lines: BTreeMap<String, usize>,
}

impl<T> Read<T> {
    /// The line of `key`, or of the nearest table holding it (`krc.quality.ok_*` finds
    /// `[krc.quality]`).
    pub fn line_of(&self, key: &str) -> Option<usize> {
        let mut key = key;
        loop {
            if let Some(line) = self.lines.get(key) {
                return Some(*line);
            }
            key = key.rsplit_once('.')?.0;
        }
    }
}

/// Reads `T` from TOML text: every syntax error, or else every key serde refuses (a wrong
/// type, an unknown key with a suggestion), each with its dotted key and line.
///
/// `T` must give every key a default (`#[serde(default)]`), so that the file with only one
/// of its keys tells whether that key alone is acceptable: serde stops at the first problem,
/// so each key is tried on its own once the whole file is refused.
///
/// # Errors
/// The problems, in file order.
pub fn deserialize_all<T: DeserializeOwned>(text: &str) -> Result<Read<T>, Vec<Issue>> {
    let index = LineIndex::new(text);
    let (root, errors) = DeTable::parse_recoverable(text);
    if !errors.is_empty() {
        let issue = |e: &toml::de::Error| Issue {
            key: String::new(),
            line: e.span().map(|s| index.line(s.start)),
            message: format!("TOML syntax: {}", e.message()),
        };
        return Err(errors.iter().map(issue).collect());
    }
    let mut lines = BTreeMap::new();
    record_lines(root.get_ref(), "", &index, &mut lines);
    let whole = T::deserialize(toml::de::Deserializer::from(root.clone()));
    let first = match whole {
        Ok(value) => return Ok(Read { value, lines }),
        Err(e) => e,
    };
    let mut issues = Vec::new();
    isolate::<T>(&root, &mut Vec::new(), &index, &mut issues);
    if issues.is_empty() {
        // Only a combination of keys fails: report serde's own error.
        issues.push(Issue {
            key: String::new(),
            line: first.span().map(|s| index.line(s.start)),
            message: first.message().to_owned(),
        });
    }
    issues.sort_by_key(|i| i.line);
    Err(issues)
}

fn record_lines(
    table: &DeTable<'_>,
    prefix: &str,
    index: &LineIndex,
    lines: &mut BTreeMap<String, usize>,
) {
    for (key, value) in table.iter() {
        let dotted = format!("{prefix}{}", key.get_ref());
        lines.insert(dotted.clone(), index.line(key.span().start));
        if let Some(sub) = value.get_ref().as_table() {
            record_lines(sub, &format!("{dotted}."), index, lines);
        }
    }
}

type Path<'a> = Vec<(Spanned<DeString<'a>>, std::ops::Range<usize>)>;

/// Tries each key of `table` (at `path`) alone; a table is tried key by key, and reported
/// itself only when none of its keys is refused alone. Returns whether anything was found.
fn isolate<'a, T: DeserializeOwned>(
    table: &Spanned<DeTable<'a>>,
    path: &mut Path<'a>,
    index: &LineIndex,
    issues: &mut Vec<Issue>,
) -> bool {
    let before = issues.len();
    for (key, value) in table.get_ref().iter() {
        let Err(e) = T::deserialize(toml::de::Deserializer::from(alone(path, key, value))) else {
            continue;
        };
        if value.get_ref().is_table() {
            let sub = Spanned::new(
                value.span(),
                value.get_ref().as_table().cloned().unwrap_or_default(),
            );
            path.push((key.clone(), value.span()));
            let found = isolate::<T>(&sub, path, index, issues);
            path.pop();
            if found {
                continue;
            }
        }
        let mut dotted: Vec<&str> = path.iter().map(|(k, _)| k.get_ref().as_ref()).collect();
        dotted.push(key.get_ref().as_ref());
        issues.push(Issue {
            key: dotted.join("."),
            line: Some(index.line(key.span().start)),
            message: explain(e.message(), &dotted),
        });
    }
    issues.len() > before
}

/// The document holding only `key = value` inside the tables of `path`.
fn alone<'a>(
    path: &Path<'a>,
    key: &Spanned<DeString<'a>>,
    value: &Spanned<DeValue<'a>>,
) -> Spanned<DeTable<'a>> {
    let mut table = DeTable::new();
    table.insert(key.clone(), value.clone());
    let mut span = value.span();
    for (k, s) in path.iter().rev() {
        let mut outer = DeTable::new();
        outer.insert(k.clone(), Spanned::new(s.clone(), DeValue::Table(table)));
        table = outer;
        span = s.clone();
    }
    Spanned::new(span, table)
}

/// serde's message, with an unknown key said in the file's words and a suggestion taken
/// from the names serde expected.
fn explain(message: &str, dotted: &[&str]) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return message.to_owned();
    };
    let (name, expected) = rest.split_once('`').unwrap_or((rest, ""));
    let known: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let suggestions = suggest(name, known);
    match &dotted[..dotted.len() - 1] {
        [] => format!(
            "unknown section [{name}]{}",
            did_you_mean(&suggestions, "[", "]")
        ),
        section => format!(
            "unknown key `{name}` in [{}]{}",
            section.join("."),
            did_you_mean(&suggestions, "`", "`")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct File {
        timing: Timing,
    }

    #[derive(Debug, Default, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct Timing {
        sample_time_s: f64,
        lockstep: bool,
        quality: Quality,
    }

    #[derive(Debug, Default, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct Quality {
        min_packets: u32,
    }

    #[test]
    fn line_index_is_one_based() {
        let idx = LineIndex::new("a = 1\nb = 2\n\nc = 3");
        assert_eq!(idx.line(0), 1);
        assert_eq!(idx.line(6), 2);
        assert_eq!(idx.line(12), 3);
        assert_eq!(idx.line(13), 4);
    }

    #[test]
    fn suggestions_catch_typos_and_prefixes() {
        let names = [
            "inertia",
            "mass_kg",
            "stiffness_translation",
            "stiffness_rotation",
        ];
        assert_eq!(
            suggest("stifness", names),
            ["stiffness_translation", "stiffness_rotation"]
        );
        assert_eq!(suggest("mas_kg", names), ["mass_kg"]);
        assert!(suggest("banana", names).is_empty());
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(
            did_you_mean(&["a", "b"], "`", "`"),
            " (did you mean `a` or `b`?)"
        );
    }

    #[test]
    fn every_bad_key_is_reported_with_its_line() {
        let text = "[timing]\nsample_time_s = \"fast\"\nlockstp = true\n[timing.quality]\nmin_packets = -1\n[timng]\n";
        let issues = deserialize_all::<File>(text).unwrap_err();
        let shown: Vec<String> = issues.iter().map(ToString::to_string).collect();
        assert_eq!(shown.len(), 4, "{shown:?}");
        assert!(shown[0].starts_with("timing.sample_time_s: invalid type: string \"fast\""));
        assert!(shown[0].ends_with("(line 2)"), "{}", shown[0]);
        assert_eq!(
            shown[1],
            "timing.lockstp: unknown key `lockstp` in [timing] (did you mean `lockstep`?) (line 3)"
        );
        assert!(shown[2].starts_with("timing.quality.min_packets: invalid value: integer `-1`"));
        assert_eq!(
            shown[3],
            "timng: unknown section [timng] (did you mean [timing]?) (line 6)"
        );
    }

    #[test]
    fn a_good_file_reads_with_its_lines() {
        let read = deserialize_all::<File>(
            "[timing]\nlockstep = true\n\n[timing.quality]\nmin_packets = 3\n",
        )
        .unwrap();
        assert!(read.value.timing.lockstep);
        assert_eq!(read.value.timing.quality.min_packets, 3);
        assert_eq!(read.line_of("timing.lockstep"), Some(2));
        assert_eq!(read.line_of("timing.quality.ok_*"), Some(4));
        assert_eq!(read.line_of("network.remote"), None);
        let syntax = deserialize_all::<File>("[timing]\nlockstep = = true\n").unwrap_err();
        assert_eq!(syntax[0].line, Some(2));
        assert!(syntax[0].message.starts_with("TOML syntax"));
    }
}
