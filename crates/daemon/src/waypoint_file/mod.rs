//! The operator's trajectory file (`dq-admittance trajectory FILE`): waypoints in CSV or
//! TOML, chosen by the extension, validated as a whole before the robot moves. Every error
//! names the line (1-based) and the field, and the file when read from a path.
//!
//! The motion starts at the current desired pose at time 0; each waypoint is a pose to reach
//! at `time_s` seconds after that start. Translations are in metres; rotations are unit
//! quaternions `w, x, y, z` (checked to 1e-6, then normalised). Both are in [`Frame::Base`]
//! unless a TOML file says `frame = "tool"`.
//!
//! CSV (`.csv`): the header `time_s,x,y,z,qw,qx,qy,qz`, or `time_s,x,y,z` to keep the start's
//! rotation; then one waypoint per row. `time_s` may be empty on every row (the daemon then
//! derives the times from its speed limits). Blank lines and `#` comment lines are skipped.
//!
//! ```text
//! # time_s, x, y, z (m), qw, qx, qy, qz
//! time_s,x,y,z,qw,qx,qy,qz
//! 2.0, 0.5, 0.0, 0.6, 1, 0, 0, 0
//! ```
//!
//! TOML (`.toml`):
//!
//! ```toml
//! frame = "base"                    # optional: "base" (default) or "tool"
//! [[waypoint]]
//! time_s = 2.0                      # optional, on every waypoint or on none
//! translation_m = [0.5, 0.0, 0.6]
//! rotation = [1.0, 0.0, 0.0, 0.0]   # optional (w, x, y, z), on every waypoint or on none
//! ```

mod csv;
mod error;
mod toml;

use std::path::Path;

pub use error::{Location, WaypointFileError};

/// Most waypoints one file may hold.
pub const MAX_FILE_WAYPOINTS: usize = 63;

/// How far from 1 a rotation quaternion's norm may be (it is then normalised).
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

/// The CSV header with rotations.
pub const CSV_HEADER: &str = "time_s,x,y,z,qw,qx,qy,qz";

/// The CSV header without rotations (every waypoint keeps the start's rotation).
pub const CSV_HEADER_NO_ROTATION: &str = "time_s,x,y,z";

/// The frame the waypoints' translations and rotations are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Frame {
    /// The robot's base frame (the default, and always for CSV).
    #[default]
    Base,
    /// The tool frame of the motion's start pose.
    Tool,
}

/// The format of a trajectory file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaypointFormat {
    /// Comma-separated rows under a header (`.csv`).
    Csv,
    /// `[[waypoint]]` tables (`.toml`).
    Toml,
}

impl WaypointFormat {
    /// The format named by `path`'s extension, `.csv` or `.toml` (any letter case).
    ///
    /// # Errors
    /// [`WaypointFileError::UnknownExtension`] for any other extension or none.
    pub fn from_path(path: &Path) -> Result<Self, WaypointFileError> {
        let extension = path.extension().map(|e| e.to_string_lossy().into_owned());
        match extension.as_deref().map(str::to_ascii_lowercase).as_deref() {
            Some("csv") => Ok(Self::Csv),
            Some("toml") => Ok(Self::Toml),
            _ => Err(WaypointFileError::UnknownExtension {
                at: Location::file(path),
                extension,
            }),
        }
    }
}

/// A validated trajectory file: at least 1 and at most [`MAX_FILE_WAYPOINTS`] waypoints,
/// times (if any) strictly increasing from above 0, rotations (if any) unit.
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointFile {
    /// The frame of every waypoint ([`Frame::Base`] for CSV).
    pub frame: Frame,
    /// The waypoints in file order; all have a time or none has, and likewise a rotation.
    pub waypoints: Vec<FileWaypoint>,
}

/// One pose to reach.
#[derive(Debug, Clone, PartialEq)]
pub struct FileWaypoint {
    /// Line of the file it is on (1-based): the CSV row, or the TOML `[[waypoint]]` header.
    pub line: usize,
    /// Seconds from the start of the motion (> 0, increasing); `None`: the daemon derives the
    /// time from its speed limits.
    pub time_s: Option<f64>,
    /// Position `[x, y, z]` in metres, in the file's [`Frame`].
    pub translation_m: [f64; 3],
    /// Orientation as a unit quaternion `[w, x, y, z]` (normalised), in the file's
    /// [`Frame`]; `None`: keep the rotation of the motion's start.
    pub rotation: Option<[f64; 4]>,
}

/// Reads and validates the trajectory file at `path`, its format chosen by the extension
/// (`.csv` or `.toml`). Error messages start with the path as given.
///
/// # Errors
/// [`WaypointFileError::UnknownExtension`], [`WaypointFileError::Read`], or any error of
/// [`parse_waypoints`].
pub fn read_waypoint_file(path: &Path) -> Result<WaypointFile, WaypointFileError> {
    let format = WaypointFormat::from_path(path)?;
    let text = std::fs::read_to_string(path).map_err(|source| WaypointFileError::Read {
        at: Location::file(path),
        source,
    })?;
    parse_waypoints(&text, format).map_err(|e| e.with_source_name(path.display().to_string()))
}

/// Parses and validates a trajectory file's text (LF or CRLF line endings, an optional
/// UTF-8 byte order mark). Errors name the line but no file (see
/// [`WaypointFileError::with_source_name`]).
///
/// # Errors
/// The first problem in file order (the waypoint count is checked last).
pub fn parse_waypoints(
    text: &str,
    format: WaypointFormat,
) -> Result<WaypointFile, WaypointFileError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    match format {
        WaypointFormat::Csv => csv::parse_csv(text),
        WaypointFormat::Toml => toml::parse_toml(text),
    }
}

/// The checks across waypoints (times and rotations all or none, times increasing, count),
/// with the line of each accepted waypoint's time.
#[derive(Debug, Default)]
struct Waypoints(Vec<FileWaypoint>, Vec<usize>);

impl Waypoints {
    /// Adds `w`, whose time is on `time_line` and rotation on `rotation_line`.
    fn push(
        &mut self,
        w: FileWaypoint,
        time_line: usize,
        rotation_line: usize,
    ) -> Result<(), WaypointFileError> {
        if let Some(first) = self.0.first() {
            let fields = [
                (
                    "time_s",
                    time_line,
                    w.time_s.is_some(),
                    first.time_s.is_some(),
                ),
                (
                    "rotation",
                    rotation_line,
                    w.rotation.is_some(),
                    first.rotation.is_some(),
                ),
            ];
            for (field, line, given, first_given) in fields {
                if given != first_given {
                    let (at, first_line) = (Location::line(line), first.line);
                    return Err(WaypointFileError::Mixed {
                        at,
                        field,
                        first_line,
                        given,
                    });
                }
            }
        }
        let at = Location::line(time_line);
        match (
            w.time_s,
            self.0.last().and_then(|p| p.time_s.zip(self.1.last())),
        ) {
            (Some(time_s), None) if time_s <= 0.0 => {
                return Err(WaypointFileError::FirstTimeNotPositive { at, time_s });
            }
            (Some(time_s), Some((previous_time_s, &previous_line)))
                if time_s <= previous_time_s =>
            {
                return Err(WaypointFileError::TimeNotIncreasing {
                    at,
                    time_s,
                    previous_line,
                    previous_time_s,
                });
            }
            _ => {}
        }
        self.0.push(w);
        self.1.push(time_line);
        Ok(())
    }

    fn finish(self, frame: Frame) -> Result<WaypointFile, WaypointFileError> {
        if self.0.is_empty() {
            return Err(WaypointFileError::NoWaypoints {
                at: Location::default(),
            });
        }
        if let Some(extra) = self.0.get(MAX_FILE_WAYPOINTS) {
            let (at, count) = (Location::line(extra.line), self.0.len());
            return Err(WaypointFileError::TooMany { at, count });
        }
        Ok(WaypointFile {
            frame,
            waypoints: self.0,
        })
    }
}

/// `value` if finite, else the error naming `field` and the `text` it was written as.
fn finite(line: usize, field: &str, text: &str, value: f64) -> Result<f64, WaypointFileError> {
    if value.is_finite() {
        return Ok(value);
    }
    let (at, field, text) = (Location::line(line), field.to_owned(), text.to_owned());
    Err(WaypointFileError::NonFinite { at, field, text })
}

/// `q` normalised, if its norm is 1 within [`UNIT_QUATERNION_TOLERANCE`].
fn unit(line: usize, field: &'static str, q: [f64; 4]) -> Result<[f64; 4], WaypointFileError> {
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() <= UNIT_QUATERNION_TOLERANCE {
        return Ok(q.map(|c| c / norm));
    }
    Err(WaypointFileError::NotUnit {
        at: Location::line(line),
        field,
        norm,
    })
}

#[cfg(test)]
mod tests;
