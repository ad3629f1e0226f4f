//! The CSV format: a header, then one waypoint per row.

use super::{
    CSV_HEADER, CSV_HEADER_NO_ROTATION, FileWaypoint, Frame, Location, WaypointFile,
    WaypointFileError, Waypoints, finite, unit,
};

const CSV_COLUMNS: [&str; 8] = ["time_s", "x", "y", "z", "qw", "qx", "qy", "qz"];

/// CSV column `i` of a row on `line`: `None` if empty.
fn csv_number(line: usize, fields: &[&str], i: usize) -> Result<Option<f64>, WaypointFileError> {
    let (text, field) = (fields[i], format!("column {}", CSV_COLUMNS[i]));
    match text.parse::<f64>() {
        _ if text.is_empty() => Ok(None),
        Ok(value) => finite(line, &field, text, value).map(Some),
        Err(_) => Err(WaypointFileError::NotANumber {
            at: Location::line(line),
            field,
            text: text.to_owned(),
        }),
    }
}

/// CSV column `i` of a row on `line`, which must not be empty.
fn csv_required(line: usize, fields: &[&str], i: usize) -> Result<f64, WaypointFileError> {
    csv_number(line, fields, i)?.ok_or_else(|| WaypointFileError::NotANumber {
        at: Location::line(line),
        field: format!("column {}", CSV_COLUMNS[i]),
        text: String::new(),
    })
}

pub(super) fn parse_csv(text: &str) -> Result<WaypointFile, WaypointFileError> {
    let mut lines = (1..)
        .zip(text.split('\n'))
        .map(|(n, l)| (n, l.strip_suffix('\r').unwrap_or(l).trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(WaypointFileError::BadHeader {
            at: Location::default(),
            found: None,
        });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let (expected, header) = match names.len() {
        8 if names == CSV_COLUMNS => (8, CSV_HEADER),
        4 if names == CSV_COLUMNS[..4] => (4, CSV_HEADER_NO_ROTATION),
        _ => {
            let (at, found) = (Location::line(header_line), Some(header.to_owned()));
            return Err(WaypointFileError::BadHeader { at, found });
        }
    };
    let mut waypoints = Waypoints::default();
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != expected {
            let (at, found) = (Location::line(line), fields.len());
            return Err(WaypointFileError::ColumnCount {
                at,
                found,
                expected,
                header,
            });
        }
        let number = |i| csv_required(line, &fields, i);
        let time_s = csv_number(line, &fields, 0)?;
        let translation_m = [number(1)?, number(2)?, number(3)?];
        let rotation = match expected {
            8 => Some(unit(
                line,
                "columns qw,qx,qy,qz",
                [number(4)?, number(5)?, number(6)?, number(7)?],
            )?),
            _ => None,
        };
        waypoints.push(
            FileWaypoint {
                line,
                time_s,
                translation_m,
                rotation,
            },
            line,
            line,
        )?;
    }
    waypoints.finish(Frame::Base)
}
