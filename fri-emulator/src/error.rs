//! The library's error type: everything that can be wrong in the files and flags it is given.
//! (Protocol and model events during a run are not errors: they are [`crate::krc::Violation`]s
//! and counters in the report.)

/// A bad configuration or scenario, or a file that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// File name.
        path: String,
        /// OS message.
        message: String,
    },
    /// Not valid TOML, a wrong type, or an unknown key (the message names it).
    #[error("{0}")]
    Toml(String),
    /// Every problem found in a configuration file (syntax, types, unknown keys, values),
    /// each with its key and line; one per line of the message.
    #[error("{}", lines(.0))]
    Problems(Vec<config_file::keys::Issue>),
    /// A value outside its allowed range.
    #[error("{key}: {reason}")]
    Invalid {
        /// Dotted key, e.g. `timing.sample_time_s`.
        key: &'static str,
        /// What is required.
        reason: &'static str,
    },
}

fn lines(issues: &[config_file::keys::Issue]) -> String {
    let lines: Vec<String> = issues.iter().map(ToString::to_string).collect();
    lines.join("\n")
}

/// Shorthand for [`ConfigError::Invalid`].
pub(crate) fn invalid(key: &'static str, reason: &'static str) -> ConfigError {
    ConfigError::Invalid { key, reason }
}

/// Reads a config or scenario file (a regular file of at most 1 MiB; see `config_file`).
pub(crate) fn read_text(path: &std::path::Path) -> Result<String, ConfigError> {
    config_file::read(path).map_err(|e| ConfigError::Io {
        path: e.path,
        message: e.problem.to_string(),
    })
}

/// Parses TOML into `T` (unknown keys are refused by `T`'s serde attributes).
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Toml(e.to_string()))
}
