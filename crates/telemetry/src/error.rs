//! The crate's error type, and the small `Copy` CDR decode error.

use std::path::PathBuf;

/// What went wrong decoding one CDR field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CdrErrorKind {
    /// The encapsulation header is not little-endian CDR (`00 01 xx xx`).
    BadEncapsulation,
    /// The message ended inside this field.
    Truncated,
    /// A string without its NUL, empty (length 0) or not UTF-8.
    BadString,
    /// A sequence count larger than the bytes left could hold.
    BadLength,
    /// A value outside its type's range (a bool other than 0/1, nanoseconds >= 1e9, an
    /// unknown enumeration code).
    BadValue,
    /// Bytes left over after the last field: the message is not of the expected type.
    TrailingBytes,
}

/// A CDR decode failure naming the message type and the field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("CDR decode of {message}, field {field}: {kind:?}")]
pub struct CdrError {
    /// ROS 2 type name of the message being decoded.
    pub message: &'static str,
    /// Field that failed.
    pub field: &'static str,
    /// Why.
    pub kind: CdrErrorKind,
}

/// Errors of the MCAP session writer and reader.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TelemetryError {
    /// The log disk is full. The writer has stopped; the daemon keeps controlling.
    #[error("log disk full while writing {path}: logging stopped, control goes on")]
    DiskFull {
        /// File being written.
        path: PathBuf,
    },
    /// Any other I/O failure on a log file or directory.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// File or directory concerned.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP library refused a record (not an I/O error).
    #[error("MCAP error on {path}: {source}")]
    Mcap {
        /// File concerned.
        path: PathBuf,
        /// The library's error.
        #[source]
        source: mcap::McapError,
    },
    /// The writer stopped after an earlier error (reported once, when it happened).
    #[error("logging stopped after an earlier error")]
    Stopped,
    /// The config text given to the writer is not valid TOML.
    #[error("config snapshot is not valid TOML: {0}")]
    ConfigToml(String),
    /// An option is out of range.
    #[error("invalid telemetry option {field}: {reason}")]
    InvalidOption {
        /// Option name.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Every `-NNN` suffix for this start time is taken.
    #[error("no free log file name for {stem} in {dir}")]
    NamesExhausted {
        /// Directory.
        dir: PathBuf,
        /// Base name tried.
        stem: String,
    },
    /// A message failed to decode.
    #[error(transparent)]
    Cdr(#[from] CdrError),
    /// A topic's schema has this crate's name but another definition: the log was written
    /// by another version of dq-admittance, whose message layout this one cannot decode.
    #[error(
        "topic {topic}: schema {name} in this file differs from the one this dq-admittance \
         writes (the log comes from another version; read it with that version)"
    )]
    SchemaVersion {
        /// Topic.
        topic: String,
        /// Schema name.
        name: &'static str,
    },
    /// A topic carries a schema other than the one this crate writes.
    #[error("topic {topic} has schema {found}, expected {expected}")]
    SchemaMismatch {
        /// Topic.
        topic: String,
        /// Schema name found in the file.
        found: String,
        /// Schema name this crate writes there.
        expected: &'static str,
    },
}

impl TelemetryError {
    /// Classifies an MCAP error on `path`, separating a full disk from other failures.
    pub(crate) fn from_mcap(path: &std::path::Path, err: mcap::McapError) -> Self {
        match err {
            mcap::McapError::Io(io) => Self::from_io(path, io),
            other => Self::Mcap {
                path: path.to_path_buf(),
                source: other,
            },
        }
    }

    /// Classifies an I/O error on `path`.
    pub(crate) fn from_io(path: &std::path::Path, err: std::io::Error) -> Self {
        // ENOSPC = 28 and EDQUOT = 122 on Linux; StorageFull covers ENOSPC on current std.
        let full = err.kind() == std::io::ErrorKind::StorageFull
            || matches!(err.raw_os_error(), Some(28 | 122));
        if full {
            Self::DiskFull {
                path: path.to_path_buf(),
            }
        } else {
            Self::Io {
                path: path.to_path_buf(),
                source: err,
            }
        }
    }

    /// True for [`TelemetryError::DiskFull`].
    pub fn is_disk_full(&self) -> bool {
        matches!(self, Self::DiskFull { .. })
    }
}
