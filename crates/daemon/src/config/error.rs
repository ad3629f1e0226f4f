//! Configuration errors: every problem found in a file, each naming its key and line.

use std::fmt;

/// One problem in a configuration file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ConfigIssue {
    /// Dotted key (`admittance.stiffness_translation`), a section name for section-level
    /// problems, or empty for problems with the file itself (I/O, TOML syntax).
    pub key: String,
    /// 1-based line of the key (or of the section header, or of the syntax error).
    pub line: Option<usize>,
    /// What is wrong, e.g. `must be symmetric positive definite: leading minor 2 is -3`.
    pub message: String,
}

impl ConfigIssue {
    pub(crate) fn new(
        key: impl Into<String>,
        line: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            key: key.into(),
            line,
            message: message.into(),
        }
    }
}

/// Every problem found in one file (never empty when returned as an error).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ConfigErrors {
    /// Where the text came from (a path, or a name given by the caller).
    pub source: String,
    /// The problems, in file order.
    pub issues: Vec<ConfigIssue>,
}

// Written out because thiserror would take the `source` field as the error source.
impl std::error::Error for ConfigErrors {}

impl ConfigErrors {
    pub(crate) fn single(source: &str, issue: ConfigIssue) -> Self {
        Self {
            source: source.to_owned(),
            issues: vec![issue],
        }
    }

    /// The issues about `key`.
    pub fn about<'a>(&'a self, key: &'a str) -> impl Iterator<Item = &'a ConfigIssue> + 'a {
        self.issues.iter().filter(move |i| i.key == key)
    }
}

/// One line per issue, compiler style: `path:line: key: message`.
impl fmt::Display for ConfigErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.issues.len();
        writeln!(
            f,
            "{}: {n} configuration error{}",
            self.source,
            if n == 1 { "" } else { "s" }
        )?;
        for (i, issue) in self.issues.iter().enumerate() {
            write!(f, "{}", self.source)?;
            if let Some(line) = issue.line {
                write!(f, ":{line}")?;
            }
            if issue.key.is_empty() {
                write!(f, ": {}", issue.message)?;
            } else {
                write!(f, ": {}: {}", issue.key, issue.message)?;
            }
            if i + 1 < n {
                writeln!(f)?;
            }
        }
        Ok(())
    }
}
