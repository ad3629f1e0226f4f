//! Why a trajectory file was rejected, and where: [`WaypointFileError`] and [`Location`].

use std::fmt;
use std::path::Path;

use super::{CSV_HEADER, CSV_HEADER_NO_ROTATION, MAX_FILE_WAYPOINTS, UNIT_QUATERNION_TOLERANCE};

/// Where an error is: the file (when read from a path) and the 1-based line (when there is
/// one). Displays as the message's prefix, e.g. `trajectory.csv line 7: `.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// The file's path as given; `None` for text parsed with [`parse_waypoints`].
    ///
    /// [`parse_waypoints`]: super::parse_waypoints
    pub source_name: Option<String>,
    /// The 1-based line; `None` for errors about the whole file.
    pub line: Option<usize>,
}

impl Location {
    pub(super) fn line(line: usize) -> Self {
        Self {
            source_name: None,
            line: Some(line),
        }
    }

    pub(super) fn file(path: &Path) -> Self {
        Self {
            source_name: Some(path.display().to_string()),
            line: None,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.source_name, self.line) {
            (Some(name), Some(line)) => write!(f, "{name} line {line}: "),
            (Some(name), None) => write!(f, "{name}: "),
            (None, Some(line)) => write!(f, "line {line}: "),
            (None, None) => Ok(()),
        }
    }
}

/// Why a trajectory file was rejected. Each message starts with its [`Location`] (`at`) and
/// names the field (CSV column or TOML key) it is about.
#[derive(Debug, thiserror::Error)]
pub enum WaypointFileError {
    /// The file could not be read.
    #[error("{at}cannot read the trajectory file: {source}")]
    Read {
        /// The file.
        at: Location,
        /// The OS error.
        source: std::io::Error,
    },
    /// The extension is neither `.csv` nor `.toml`.
    #[error("{at}{}, expected `.csv` or `.toml`", extension_text(extension.as_deref()))]
    UnknownExtension {
        /// The file.
        at: Location,
        /// The extension without the dot; `None` if the name has none.
        extension: Option<String>,
    },
    /// The CSV has no header, or its first line is not one of the two headers.
    #[error(
        "{at}the header must be `{CSV_HEADER}` (or `{CSV_HEADER_NO_ROTATION}` to keep the start \
         rotation){}",
        header_found(found.as_deref())
    )]
    BadHeader {
        /// The header line, or the file if it has only blank and comment lines.
        at: Location,
        /// The line as found; `None`: the file has only blank and comment lines.
        found: Option<String>,
    },
    /// A CSV row has too few or too many columns.
    #[error("{at}{found} columns, expected {expected} (`{header}`)")]
    ColumnCount {
        /// The row.
        at: Location,
        /// Columns on the row.
        found: usize,
        /// Columns of the header.
        expected: usize,
        /// The header.
        header: &'static str,
    },
    /// A CSV value is not a number, or is empty where a number is required.
    #[error("{at}{field}: {}", not_a_number(text))]
    NotANumber {
        /// The row.
        at: Location,
        /// The column (`column qw`).
        field: String,
        /// The value as written (empty: missing).
        text: String,
    },
    /// A number is infinite or NaN.
    #[error("{at}{field}: `{text}` is not finite")]
    NonFinite {
        /// The line of the value.
        at: Location,
        /// The CSV column (`column x`) or TOML key (`translation_m[0]`).
        field: String,
        /// The value as written.
        text: String,
    },
    /// A rotation's norm is not 1 within [`UNIT_QUATERNION_TOLERANCE`].
    #[error(
        "{at}{field}: not a unit quaternion, norm {norm} (must be 1 within \
         {UNIT_QUATERNION_TOLERANCE})"
    )]
    NotUnit {
        /// The line of the rotation.
        at: Location,
        /// `columns qw,qx,qy,qz` or `rotation`.
        field: &'static str,
        /// Its norm.
        norm: f64,
    },
    /// Some waypoints have a `time_s` (or a TOML `rotation`) and some have none.
    #[error(
        "{at}{field}: {}, but the waypoint on line {first_line} has {} (give {field} on every \
         waypoint or on none)",
        if *given { "given" } else { "missing" },
        if *given { "none" } else { "one" }
    )]
    Mixed {
        /// The first waypoint that differs from the first one (the line of its value).
        at: Location,
        /// `time_s` or `rotation`.
        field: &'static str,
        /// The first waypoint's line.
        first_line: usize,
        /// Whether this waypoint has the field (and the first has not).
        given: bool,
    },
    /// The first time is not after the motion's start.
    #[error(
        "{at}time_s: the first waypoint's time {time_s} s must be > 0 (the motion starts at the \
         current pose at time 0)"
    )]
    FirstTimeNotPositive {
        /// The first waypoint's time.
        at: Location,
        /// Its value, seconds.
        time_s: f64,
    },
    /// A time is not after the previous waypoint's.
    #[error(
        "{at}time_s: {time_s} s is not after {previous_time_s} s on line {previous_line} (times \
         must strictly increase)"
    )]
    TimeNotIncreasing {
        /// The waypoint's time.
        at: Location,
        /// Its value, seconds.
        time_s: f64,
        /// The previous waypoint's time's line.
        previous_line: usize,
        /// The previous waypoint's time, seconds.
        previous_time_s: f64,
    },
    /// More than [`MAX_FILE_WAYPOINTS`].
    #[error(
        "{at}too many waypoints: {count}, at most {MAX_FILE_WAYPOINTS} are allowed (waypoint {} \
         is on this line)",
        MAX_FILE_WAYPOINTS + 1
    )]
    TooMany {
        /// The first waypoint over the limit.
        at: Location,
        /// Waypoints in the file.
        count: usize,
    },
    /// Not a single waypoint.
    #[error("{at}no waypoints, at least 1 is required")]
    NoWaypoints {
        /// The file.
        at: Location,
    },
    /// The TOML does not parse.
    #[error("{at}TOML syntax: {message}")]
    TomlSyntax {
        /// Where the parser stopped.
        at: Location,
        /// The parser's message.
        message: String,
    },
    /// A TOML key that is not known.
    #[error("{at}unknown key `{key}` {table}{hint}; the known keys are {}", known.join(", "))]
    UnknownKey {
        /// The key.
        at: Location,
        /// Its name.
        key: String,
        /// `at the top level` or `in [[waypoint]]`.
        table: &'static str,
        /// ` (did you mean ...?)` or empty.
        hint: String,
        /// The keys that table may have.
        known: &'static [&'static str],
    },
    /// A `[[waypoint]]` without `translation_m`.
    #[error("{at}[[waypoint]] has no translation_m (required: [x, y, z] in metres)")]
    MissingTranslation {
        /// The `[[waypoint]]` header.
        at: Location,
    },
    /// A TOML value of the wrong type or length, or a `frame` that is not `"base"` or `"tool"`.
    #[error("{at}{field}: expected {expected}, found {found}")]
    WrongType {
        /// The value.
        at: Location,
        /// The key, with the index for an array element (`translation_m[2]`).
        field: String,
        /// What it must be.
        expected: &'static str,
        /// What it is (`string "abc"`, `an array of 2`).
        found: String,
    },
}

fn extension_text(extension: Option<&str>) -> String {
    match extension {
        Some(e) => format!("unknown trajectory file extension `.{e}`"),
        None => "the trajectory file name has no extension".to_owned(),
    }
}

fn header_found(found: Option<&str>) -> String {
    let Some(found) = found else {
        return ", but the file has only blank and comment lines".to_owned();
    };
    let first = found.split(',').next().unwrap_or("").trim();
    let hint = if first.parse::<f64>().is_ok() {
        " (the header line is missing)"
    } else {
        ""
    };
    format!(", found `{found}`{hint}")
}

fn not_a_number(text: &str) -> String {
    if text.is_empty() {
        "empty, a number is required".to_owned()
    } else {
        format!("`{text}` is not a number")
    }
}

/// `match` arms binding `at` in every variant (for both `&` and `&mut`).
macro_rules! at_of {
    ($error:expr) => {
        match $error {
            WaypointFileError::Read { at, .. }
            | WaypointFileError::UnknownExtension { at, .. }
            | WaypointFileError::BadHeader { at, .. }
            | WaypointFileError::ColumnCount { at, .. }
            | WaypointFileError::NotANumber { at, .. }
            | WaypointFileError::NonFinite { at, .. }
            | WaypointFileError::NotUnit { at, .. }
            | WaypointFileError::Mixed { at, .. }
            | WaypointFileError::FirstTimeNotPositive { at, .. }
            | WaypointFileError::TimeNotIncreasing { at, .. }
            | WaypointFileError::TooMany { at, .. }
            | WaypointFileError::NoWaypoints { at }
            | WaypointFileError::TomlSyntax { at, .. }
            | WaypointFileError::UnknownKey { at, .. }
            | WaypointFileError::MissingTranslation { at }
            | WaypointFileError::WrongType { at, .. } => at,
        }
    };
}

impl WaypointFileError {
    /// Where the error is.
    #[must_use]
    pub fn location(&self) -> &Location {
        at_of!(self)
    }

    /// The 1-based line the error is on; `None` for errors about the whole file.
    #[must_use]
    pub fn line(&self) -> Option<usize> {
        self.location().line
    }

    /// The error with `name` (e.g. the file's path) at the start of its message.
    #[must_use]
    pub fn with_source_name(mut self, name: impl Into<String>) -> Self {
        at_of!(&mut self).source_name = Some(name.into());
        self
    }
}
