//! From text to [`File`]: the TOML syntax check, the key walk (unknown sections and keys with
//! a suggestion, missing ones, the line of every key), then serde. [`Sink`] collects every
//! issue with its key and line, and has the range checks the validation pass applies.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use config_file::keys::{LineIndex, did_you_mean, suggest};

use super::error::ConfigIssue;
use super::file::{File, Key, describe};
use super::schema::{self, KeySpec};

/// Issues found so far, and where each key of the file is.
#[derive(Debug, Default)]
pub(crate) struct Sink {
    pub(crate) issues: Vec<ConfigIssue>,
    /// Line of each key.
    pub(crate) lines: BTreeMap<&'static str, usize>,
    /// The key whose value starts at this byte offset (how a [`Key`] finds its name).
    keys_at: BTreeMap<usize, &'static str>,
    /// Line of each section header.
    headers: BTreeMap<&'static str, usize>,
    index: LineIndex,
}

/// Parses and walks the text; every syntax error (with its line) on failure.
pub(crate) fn read(text: &str) -> Result<(File, Sink), Vec<ConfigIssue>> {
    let index = LineIndex::new(text);
    let (root, errors) = DeTable::parse_recoverable(text);
    if !errors.is_empty() {
        return Err(errors
            .iter()
            .map(|e| {
                let line = e.span().map(|s| index.line(s.start));
                ConfigIssue::new("", line, format!("TOML syntax: {}", e.message()))
            })
            .collect());
    }
    let mut sink = Sink {
        index,
        ..Sink::default()
    };
    sink.walk(root.get_ref());
    // The others are reported by the walk; every section serde sees is a table.
    let span = root.span();
    let tables: DeTable<'_> = root
        .into_inner()
        .into_iter()
        .filter(|(_, v)| v.get_ref().is_table())
        .collect();
    match File::deserialize(toml::de::Deserializer::from(Spanned::new(span, tables))) {
        Ok(file) => Ok((file, sink)),
        Err(e) => {
            let line = e.span().map(|s| sink.index.line(s.start));
            Err(vec![ConfigIssue::new("", line, e.message().to_owned())])
        }
    }
}

fn describe_raw(v: &Spanned<DeValue<'_>>) -> String {
    toml::Value::deserialize(ValueDeserializer::from(v.clone()))
        .map_or_else(|_| v.get_ref().type_str().to_owned(), |v| describe(&v))
}

impl Sink {
    /// Every section and key of the file against the schema.
    fn walk(&mut self, root: &DeTable<'_>) {
        for (key, value) in root.iter() {
            let name = key.get_ref().as_ref();
            let header = self.index.line(key.span().start);
            let line = Some(header);
            let Some(&section) = schema::SECTIONS.iter().find(|s| **s == name) else {
                let hint = did_you_mean(&suggest(name, schema::SECTIONS), "[", "]");
                let message = format!("unknown section [{name}]{hint}");
                self.issues.push(ConfigIssue::new(name, line, message));
                continue;
            };
            let Some(table) = value.get_ref().as_table() else {
                let message = format!("expected a section [{name}], found {}", describe_raw(value));
                self.issues.push(ConfigIssue::new(name, line, message));
                continue;
            };
            self.headers.insert(section, header);
            for (key, value) in table.iter() {
                let key_name = key.get_ref().as_ref();
                let line = self.index.line(key.span().start);
                if let Some(spec) = schema::find(section, key_name) {
                    self.lines.insert(spec.key, line);
                    self.keys_at.insert(value.span().start, spec.key);
                    continue;
                }
                let known = schema::keys_of(section).map(KeySpec::name);
                let hint = did_you_mean(&suggest(key_name, known), "`", "`");
                let what = if value.get_ref().is_table() {
                    "unknown table"
                } else {
                    "unknown key"
                };
                self.issues.push(ConfigIssue::new(
                    format!("{section}.{key_name}"),
                    Some(line),
                    format!("{what} `{key_name}` in [{section}]{hint}"),
                ));
            }
        }
        for section in schema::SECTIONS {
            let present = root.iter().any(|(k, _)| k.get_ref().as_ref() == section);
            // A section of optional keys only may be left out (files from before it).
            let optional = schema::keys_of(section).all(|k| !k.required);
            if !present && optional {
                continue;
            }
            if !present {
                let message = format!("missing section [{section}]");
                self.issues.push(ConfigIssue::new(section, None, message));
                continue;
            }
            if !self.headers.contains_key(section) {
                continue; // not a table: reported above
            }
            let missing = schema::keys_of(section)
                .filter(|k| k.required && !self.lines.contains_key(k.key))
                .map(|k| k.key);
            for key in missing.collect::<Vec<_>>() {
                self.missing(key, "");
            }
        }
    }

    /// A required key is not in the file (reported at its section header).
    fn missing(&mut self, key: &'static str, because: &str) {
        let Some(spec) = schema::find_dotted(key) else {
            return;
        };
        let (section, name) = (spec.section(), spec.name());
        let line = self.headers.get(section).copied();
        let message = format!("missing key `{name}` in [{section}]{because}");
        self.issues.push(ConfigIssue::new(key, line, message));
    }

    /// An error about a key by its dotted name (its line is known when it is in the file).
    pub(crate) fn error(&mut self, key: &'static str, message: impl Into<String>) {
        let line = self.lines.get(key).copied();
        self.issues.push(ConfigIssue::new(key, line, message));
    }

    /// An error about the key read as `k` (nothing if it is absent).
    pub(crate) fn report<T>(&mut self, k: &Key<T>, message: impl Into<String>) {
        if let Some(k) = k {
            let start = k.span().start;
            let key = self.keys_at.get(&start).copied().unwrap_or("");
            let line = Some(self.index.line(start));
            self.issues.push(ConfigIssue::new(key, line, message));
        }
    }

    /// The value of a key; `None` if it is absent or has the wrong type (reported).
    pub(crate) fn value<T: Clone>(&mut self, k: &Key<T>) -> Option<T> {
        match &k.as_ref()?.get_ref().0 {
            Ok(v) => Some(v.clone()),
            Err(message) => {
                self.report(k, message.clone());
                None
            }
        }
    }

    /// Whether a key another key's choice needs is present; reports it missing if not.
    pub(crate) fn require<T>(&mut self, k: &Key<T>, key: &'static str, because: &str) -> bool {
        if k.is_none() {
            self.missing(key, &format!(" (needed because {because})"));
        }
        k.is_some()
    }

    /// A number accepted by `ok`, else `rule` is reported.
    pub(crate) fn number_where(
        &mut self,
        k: &Key<f64>,
        ok: impl Fn(f64) -> bool,
        rule: &str,
    ) -> Option<f64> {
        let x = self.value(k)?;
        if ok(x) {
            return Some(x);
        }
        self.report(k, format!("{rule}, found {}", show(x)));
        None
    }

    /// A number `> 0`.
    pub(crate) fn positive(&mut self, k: &Key<f64>) -> Option<f64> {
        self.number_where(k, |x| x > 0.0, "must be > 0")
    }

    /// A number in `lo..=hi`; `unit` (with its leading space) for the message.
    pub(crate) fn number_in(&mut self, k: &Key<f64>, lo: f64, hi: f64, unit: &str) -> Option<f64> {
        let rule = format!("must be within {lo}..={hi}{unit}");
        self.number_where(k, |x| (lo..=hi).contains(&x), &rule)
    }

    /// A number in `(0, hi]`.
    pub(crate) fn positive_at_most(&mut self, k: &Key<f64>, hi: f64, unit: &str) -> Option<f64> {
        let rule = format!("must be > 0 and at most {hi}{unit}");
        self.number_where(k, |x| x > 0.0 && x <= hi, &rule)
    }

    /// An integer in `lo..=hi`.
    pub(crate) fn integer(&mut self, k: &Key<i64>, lo: i64, hi: i64) -> Option<i64> {
        let n = self.value(k)?;
        if (lo..=hi).contains(&n) {
            return Some(n);
        }
        self.report(k, format!("must be an integer in {lo}..={hi}, found {n}"));
        None
    }

    /// Three numbers, each at most `max` in magnitude (an offset, a position).
    pub(crate) fn offset(
        &mut self,
        k: &Key<dq::Vector3>,
        max: f64,
        unit: &str,
    ) -> Option<dq::Vector3> {
        let v = self.value(k)?;
        if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| x.abs() > max) {
            let message = format!("element [{i}] must be within -{max}..={max}{unit}, found {x}");
            self.report(k, message);
            return None;
        }
        Some(v)
    }
}

/// A number for a message: plain, or in exponent form when plain would be long.
pub(crate) fn show(x: f64) -> String {
    if x != 0.0 && !(1e-4..1e9).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_cover_toml_forms_and_keep_their_key() {
        let text = "[reload]\nramp_s = 0x10\n[logging]\ntf_rate_hz = 1_0.5\nrotate_size_mb = nan\n";
        let (file, mut sink) = read(text).unwrap();
        assert_eq!(sink.value(&file.reload.ramp_s), Some(16.0));
        assert_eq!(sink.value(&file.logging.tf_rate_hz), Some(10.5));
        assert_eq!(sink.value(&file.logging.rotate_size_mb), None);
        let last = sink.issues.last().unwrap();
        assert_eq!(
            (last.key.as_str(), last.line, last.message.as_str()),
            (
                "logging.rotate_size_mb",
                Some(5),
                "expected an integer, found a float (NaN)"
            )
        );
    }
}
