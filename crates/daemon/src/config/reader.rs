//! Typed, span-aware reading of the parsed TOML document.
//!
//! Each getter reads one key of one section, records the key's line, and on a problem pushes
//! an issue (key, line, what is wrong) and returns `None`, so one pass collects every error.
//! Unknown sections and keys are reported against [`schema`], with a suggestion.

use std::collections::BTreeMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use dq::Quaternion;
use nalgebra::{SMatrix, SVector};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::error::ConfigIssue;
use super::schema::{self, KeySpec};

/// A quaternion read from the file must have `| ‖q‖ - 1 | ≤` this before it is normalised.
pub const QUATERNION_UNIT_TOLERANCE: f64 = 1e-6;

/// Byte offset to 1-based line.
#[derive(Debug)]
pub(crate) struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    pub(crate) fn new(text: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self { starts }
    }

    pub(crate) fn line(&self, offset: usize) -> usize {
        self.starts.partition_point(|&s| s <= offset).max(1)
    }
}

/// Issues found so far and the line of every key read.
#[derive(Debug, Default)]
pub(crate) struct Sink {
    pub(crate) issues: Vec<ConfigIssue>,
    pub(crate) lines: BTreeMap<&'static str, usize>,
}

impl Sink {
    /// An error about a key already read (its line is known) or missing (no line).
    pub(crate) fn error(&mut self, key: &'static str, message: impl Into<String>) {
        let line = self.lines.get(key).copied();
        self.issues.push(ConfigIssue::new(key, line, message));
    }
}

/// The parsed file.
#[derive(Debug)]
pub(crate) struct Document<'a> {
    root: Spanned<DeTable<'a>>,
    lines: LineIndex,
}

impl<'a> Document<'a> {
    /// Parses TOML, returning every syntax error (with its line) on failure.
    pub(crate) fn parse(text: &'a str) -> Result<Self, Vec<ConfigIssue>> {
        let lines = LineIndex::new(text);
        let (root, errors) = DeTable::parse_recoverable(text);
        if errors.is_empty() {
            return Ok(Self { root, lines });
        }
        Err(errors
            .iter()
            .map(|e| {
                let line = e.span().map(|s| lines.line(s.start));
                ConfigIssue::new("", line, format!("TOML syntax: {}", e.message()))
            })
            .collect())
    }

    /// Reports top-level entries that are not known sections.
    pub(crate) fn check_sections(&self, sink: &mut Sink) {
        for (key, value) in self.root.get_ref().iter() {
            let name = key.get_ref().as_ref();
            let line = Some(self.lines.line(key.span().start));
            if !schema::SECTIONS.contains(&name) {
                let hint = did_you_mean(&schema::suggest(name, schema::SECTIONS), "[", "]");
                sink.issues.push(ConfigIssue::new(
                    name,
                    line,
                    format!("unknown section [{name}]{hint}"),
                ));
            } else if !value.get_ref().is_table() {
                sink.issues.push(ConfigIssue::new(
                    name,
                    line,
                    format!(
                        "expected a section [{name}], found {}",
                        describe(value.get_ref())
                    ),
                ));
            }
        }
    }

    /// One section (reporting it missing, or its unknown keys).
    pub(crate) fn section<'r>(&'r self, name: &'static str, sink: &'r mut Sink) -> Section<'r, 'a> {
        let entry = self
            .root
            .get_ref()
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == name);
        let (table, header_line) = match entry {
            Some((key, value)) => (
                value.get_ref().as_table(),
                Some(self.lines.line(key.span().start)),
            ),
            None => (None, None),
        };
        if entry.is_none() {
            sink.issues.push(ConfigIssue::new(
                name,
                None,
                format!("missing section [{name}]"),
            ));
        }
        if let Some(table) = table {
            for (key, value) in table.iter() {
                let key_name = key.get_ref().as_ref();
                if schema::find(name, key_name).is_some() {
                    continue;
                }
                let known = schema::keys_of(name).map(KeySpec::name);
                let hint = did_you_mean(&schema::suggest(key_name, known), "`", "`");
                let what = if value.get_ref().is_table() {
                    "unknown table"
                } else {
                    "unknown key"
                };
                sink.issues.push(ConfigIssue::new(
                    format!("{name}.{key_name}"),
                    Some(self.lines.line(key.span().start)),
                    format!("{what} `{key_name}` in [{name}]{hint}"),
                ));
            }
        }
        Section {
            name,
            table,
            header_line,
            lines: &self.lines,
            sink,
        }
    }
}

fn did_you_mean(suggestions: &[&str], open: &str, close: &str) -> String {
    match suggestions {
        [] => String::new(),
        [one] => format!(" (did you mean {open}{one}{close}?)"),
        [one, two, ..] => format!(" (did you mean {open}{one}{close} or {open}{two}{close}?)"),
    }
}

/// How a value is described in "found ..." messages.
fn describe(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("a string ({s:?})"),
        DeValue::Integer(i) => format!("an integer ({i})"),
        DeValue::Float(f) => format!("a float ({f})"),
        DeValue::Boolean(b) => format!("a boolean ({b})"),
        DeValue::Datetime(d) => format!("a datetime ({d})"),
        DeValue::Array(a) => format!("an array of {}", a.len()),
        DeValue::Table(_) => "a table".to_owned(),
    }
}

/// A TOML integer or float as `f64` (`nan` and `inf` included; the caller checks finiteness).
fn number_of(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Integer(i) => {
            let digits = i.as_str().replace('_', "");
            i64::from_str_radix(&digits, i.radix())
                .ok()
                .map(|n| n as f64)
        }
        DeValue::Float(f) => f.as_str().replace('_', "").parse().ok(),
        _ => None,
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

/// One section of the document; getters push issues into the sink.
#[derive(Debug)]
pub(crate) struct Section<'r, 'a> {
    name: &'static str,
    table: Option<&'r DeTable<'a>>,
    header_line: Option<usize>,
    lines: &'r LineIndex,
    sink: &'r mut Sink,
}

impl<'r, 'a> Section<'r, 'a> {
    /// Whether the key is present in the file.
    pub(crate) fn has(&self, name: &str) -> bool {
        self.table
            .is_some_and(|t| t.iter().any(|(k, _)| k.get_ref().as_ref() == name))
    }

    /// Reports a problem with `name` (already read, so its line is known).
    pub(crate) fn error(&mut self, name: &str, message: impl Into<String>) {
        match schema::find(self.name, name) {
            Some(spec) => self.sink.error(spec.key, message),
            None => self.internal(name),
        }
    }

    /// A getter was called with a key the schema does not list: a bug, reported as an
    /// issue rather than a panic.
    fn internal(&mut self, name: &str) {
        self.sink.issues.push(ConfigIssue::new(
            format!("{}.{name}", self.name),
            None,
            "internal error: key read but not in the schema",
        ));
    }

    /// The raw value of a key; reports a missing required key.
    fn raw(&mut self, name: &str) -> Option<(&'static str, &'r DeValue<'a>)> {
        let Some(spec) = schema::find(self.name, name) else {
            self.internal(name);
            return None;
        };
        let table = self.table?;
        let found = table.iter().find(|(k, _)| k.get_ref().as_ref() == name);
        match found {
            Some((key, value)) => {
                self.sink
                    .lines
                    .insert(spec.key, self.lines.line(key.span().start));
                Some((spec.key, value.get_ref()))
            }
            None => {
                if spec.required {
                    self.sink.issues.push(ConfigIssue::new(
                        spec.key,
                        self.header_line,
                        format!("missing key `{name}` in [{}]", self.name),
                    ));
                }
                None
            }
        }
    }

    /// Like [`raw`](Self::raw) for a key needed by another key's choice.
    pub(crate) fn require(&mut self, name: &str, because: &str) -> bool {
        if self.has(name) {
            return true;
        }
        if let Some(spec) = schema::find(self.name, name) {
            self.sink.issues.push(ConfigIssue::new(
                spec.key,
                self.header_line,
                format!(
                    "missing key `{name}` in [{}] (needed because {because})",
                    self.name
                ),
            ));
        }
        false
    }

    /// A finite number (integer or float).
    pub(crate) fn number(&mut self, name: &str) -> Option<f64> {
        let (key, v) = self.raw(name)?;
        match number_of(v) {
            Some(x) if x.is_finite() => Some(x),
            Some(x) => {
                self.sink
                    .error(key, format!("must be a finite number, found {x}"));
                None
            }
            None => {
                self.sink
                    .error(key, format!("expected a number, found {}", describe(v)));
                None
            }
        }
    }

    /// A finite number `> 0`.
    pub(crate) fn positive(&mut self, name: &str) -> Option<f64> {
        self.number_where(name, |x| x > 0.0, "must be > 0")
    }

    /// A finite number `>= 0`.
    pub(crate) fn non_negative(&mut self, name: &str) -> Option<f64> {
        self.number_where(name, |x| x >= 0.0, "must be >= 0")
    }

    /// A finite number accepted by `ok`, else `rule` is reported.
    pub(crate) fn number_where(
        &mut self,
        name: &str,
        ok: impl Fn(f64) -> bool,
        rule: &str,
    ) -> Option<f64> {
        let x = self.number(name)?;
        if ok(x) {
            Some(x)
        } else {
            self.error(name, format!("{rule}, found {}", show(x)));
            None
        }
    }

    /// An integer in `lo..=hi`.
    pub(crate) fn integer(&mut self, name: &str, lo: i64, hi: i64) -> Option<i64> {
        let (key, v) = self.raw(name)?;
        let DeValue::Integer(i) = v else {
            self.sink
                .error(key, format!("expected an integer, found {}", describe(v)));
            return None;
        };
        let digits = i.as_str().replace('_', "");
        match i64::from_str_radix(&digits, i.radix()) {
            Ok(n) if (lo..=hi).contains(&n) => Some(n),
            _ => {
                self.sink
                    .error(key, format!("must be an integer in {lo}..={hi}, found {i}"));
                None
            }
        }
    }

    /// A boolean.
    pub(crate) fn boolean(&mut self, name: &str) -> Option<bool> {
        let (key, v) = self.raw(name)?;
        match v {
            DeValue::Boolean(b) => Some(*b),
            _ => {
                self.sink.error(
                    key,
                    format!("expected true or false, found {}", describe(v)),
                );
                None
            }
        }
    }

    /// A string.
    pub(crate) fn string(&mut self, name: &str) -> Option<&'r str> {
        let (key, v) = self.raw(name)?;
        match v {
            DeValue::String(s) => Some(s.as_ref()),
            _ => {
                self.sink
                    .error(key, format!("expected a string, found {}", describe(v)));
                None
            }
        }
    }

    /// One of the named choices.
    pub(crate) fn choice<T: Copy>(&mut self, name: &str, choices: &[(&str, T)]) -> Option<T> {
        let s = self.string(name)?;
        if let Some((_, t)) = choices.iter().find(|(n, _)| *n == s) {
            return Some(*t);
        }
        let names: Vec<String> = choices.iter().map(|(n, _)| format!("\"{n}\"")).collect();
        self.error(
            name,
            format!("must be one of {}, found \"{s}\"", names.join(", ")),
        );
        None
    }

    /// A socket address `ip:port`.
    pub(crate) fn socket_addr(&mut self, name: &str) -> Option<SocketAddr> {
        let s = self.string(name)?;
        match s.parse::<SocketAddr>() {
            Ok(a) => Some(a),
            Err(_) => {
                self.error(
                    name,
                    format!(
                        "expected an address and port like \"192.168.0.20:49938\", found \"{s}\""
                    ),
                );
                None
            }
        }
    }

    /// An IP address without port.
    pub(crate) fn ip_addr(&mut self, name: &str) -> Option<IpAddr> {
        let s = self.string(name)?;
        if let Ok(a) = s.parse::<IpAddr>() {
            return Some(a);
        }
        let hint = if s.parse::<SocketAddr>().is_ok() {
            " (give the address only, without a port)"
        } else {
            ""
        };
        self.error(
            name,
            format!("expected an IP address like \"192.168.0.20\", found \"{s}\"{hint}"),
        );
        None
    }

    /// A non-empty path.
    pub(crate) fn path(&mut self, name: &str) -> Option<PathBuf> {
        let s = self.string(name)?;
        if s.is_empty() {
            self.error(name, "must not be empty");
            return None;
        }
        Some(PathBuf::from(s))
    }

    /// Numbers of an array (each finite); reports the first bad element.
    fn numbers(
        &mut self,
        key: &'static str,
        items: &[Spanned<DeValue<'a>>],
        at: &str,
    ) -> Option<Vec<f64>> {
        let mut out = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            match number_of(item.get_ref()) {
                Some(x) if x.is_finite() => out.push(x),
                Some(x) => {
                    self.sink
                        .error(key, format!("element {at}[{i}] must be finite, found {x}"));
                    return None;
                }
                None => {
                    let what = describe(item.get_ref());
                    self.sink.error(
                        key,
                        format!("element {at}[{i}] must be a number, found {what}"),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    /// Exactly `N` finite numbers.
    pub(crate) fn vector<const N: usize>(&mut self, name: &str) -> Option<SVector<f64, N>> {
        let (key, v) = self.raw(name)?;
        let DeValue::Array(items) = v else {
            self.sink.error(
                key,
                format!("expected an array of {N} numbers, found {}", describe(v)),
            );
            return None;
        };
        if items.len() != N {
            self.sink.error(
                key,
                format!(
                    "expected an array of {N} numbers, found an array of {}",
                    items.len()
                ),
            );
            return None;
        }
        let xs = self.numbers(key, items, "")?;
        Some(SVector::from_iterator(xs))
    }

    /// A number (the same for every element) or an array of `N` numbers.
    pub(crate) fn vector_or_scalar<const N: usize>(
        &mut self,
        name: &str,
    ) -> Option<SVector<f64, N>> {
        let (key, v) = self.raw(name)?;
        if let Some(x) = number_of(v) {
            if x.is_finite() {
                return Some(SVector::repeat(x));
            }
            self.sink.error(key, format!("must be finite, found {x}"));
            return None;
        }
        match v {
            DeValue::Array(items) if items.len() == N => {
                let xs = self.numbers(key, items, "")?;
                Some(SVector::from_iterator(xs))
            }
            _ => {
                self.sink.error(
                    key,
                    format!(
                        "expected a number or an array of {N} numbers, found {}",
                        describe(v)
                    ),
                );
                None
            }
        }
    }

    /// A square matrix: a number `s` (`s I`), `N` numbers (a diagonal) or `N` rows of `N`.
    pub(crate) fn matrix<const N: usize>(&mut self, name: &str) -> Option<SMatrix<f64, N, N>> {
        let (key, v) = self.raw(name)?;
        let expected = format!("expected a {N}x{N} matrix, a {N}-element diagonal or a number");
        if let Some(x) = number_of(v) {
            if x.is_finite() {
                return Some(SMatrix::identity() * x);
            }
            self.sink.error(key, format!("must be finite, found {x}"));
            return None;
        }
        let DeValue::Array(items) = v else {
            self.sink
                .error(key, format!("{expected}, found {}", describe(v)));
            return None;
        };
        if items.len() != N {
            self.sink.error(
                key,
                format!("{expected}, found an array of {}", items.len()),
            );
            return None;
        }
        if items.iter().all(|i| !i.get_ref().is_array()) {
            let d = self.numbers(key, items, "")?;
            return Some(SMatrix::from_diagonal(&SVector::from_iterator(d)));
        }
        let mut m = SMatrix::<f64, N, N>::zeros();
        for (r, row) in items.iter().enumerate() {
            let DeValue::Array(cols) = row.get_ref() else {
                let what = describe(row.get_ref());
                self.sink.error(
                    key,
                    format!("{expected}: row {r} must be an array of {N} numbers, found {what}"),
                );
                return None;
            };
            if cols.len() != N {
                self.sink.error(
                    key,
                    format!(
                        "{expected}: row {r} must have {N} numbers, found an array of {}",
                        cols.len()
                    ),
                );
                return None;
            }
            let xs = self.numbers(key, cols, &format!("[{r}]"))?;
            for (c, x) in xs.into_iter().enumerate() {
                m[(r, c)] = x;
            }
        }
        Some(m)
    }

    /// A unit quaternion `[w, x, y, z]` (to [`QUATERNION_UNIT_TOLERANCE`]), normalised.
    pub(crate) fn unit_quaternion(&mut self, name: &str) -> Option<Quaternion> {
        let v = self.vector::<4>(name)?;
        let norm = v.norm();
        if (norm - 1.0).abs() > QUATERNION_UNIT_TOLERANCE {
            self.error(
                name,
                format!(
                    "must be a unit quaternion [w, x, y, z]: its norm is {norm} \
                     (tolerance {QUATERNION_UNIT_TOLERANCE:e})"
                ),
            );
            return None;
        }
        Some(Quaternion::from_vec4(&(v / norm)))
    }
}

#[cfg(test)]
#[path = "reader_tests.rs"]
mod tests;
