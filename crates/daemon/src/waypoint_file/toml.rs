//! The TOML format: an optional `frame`, then `[[waypoint]]` tables.

use std::borrow::Cow;

use ::toml::Spanned;
use ::toml::de::{DeTable, DeValue};
use config_file::keys::{LineIndex, did_you_mean, suggest};

use super::{
    FileWaypoint, Frame, Location, WaypointFile, WaypointFileError, Waypoints, finite, unit,
};

const ROOT_KEYS: [&str; 2] = ["frame", "waypoint"];
const WAYPOINT_KEYS: [&str; 3] = ["time_s", "translation_m", "rotation"];
const TRANSLATION: &str = "an array of 3 numbers [x, y, z] (metres)";
const ROTATION: &str = "an array of 4 numbers [w, x, y, z] (a unit quaternion)";

type Key<'i> = Spanned<Cow<'i, str>>;
type Value<'i> = Spanned<DeValue<'i>>;

/// A table's entries in file order (the map's own order is by name).
fn in_file_order<'a, 'i>(table: &'a DeTable<'i>) -> Vec<(&'a Key<'i>, &'a Value<'i>)> {
    let mut entries: Vec<_> = table.iter().collect();
    entries.sort_by_key(|(key, _)| key.span().start);
    entries
}

/// A value as an error shows it: `string "abc"`, `integer 3`, `an array of 2`, ...
fn describe(value: &DeValue<'_>) -> String {
    match value {
        DeValue::String(s) => format!("string {s:?}"),
        DeValue::Integer(i) => format!("integer {i}"),
        DeValue::Float(f) => format!("float {f}"),
        DeValue::Boolean(b) => format!("boolean {b}"),
        DeValue::Datetime(d) => format!("datetime {d}"),
        DeValue::Array(a) => format!("an array of {}", a.len()),
        DeValue::Table(_) => "a table".to_owned(),
    }
}

/// Turns byte offsets into lines, and TOML values into waypoint fields.
struct Toml {
    index: LineIndex,
}

impl Toml {
    fn line<T>(&self, value: &Spanned<T>) -> usize {
        self.index.line(value.span().start)
    }

    fn wrong_type(
        &self,
        field: &str,
        expected: &'static str,
        value: &Value<'_>,
    ) -> WaypointFileError {
        let (at, field, found) = (
            Location::line(self.line(value)),
            field.to_owned(),
            describe(value.get_ref()),
        );
        WaypointFileError::WrongType {
            at,
            field,
            expected,
            found,
        }
    }

    /// A float or an integer (in any radix TOML allows).
    fn number(&self, field: &str, value: &Value<'_>) -> Result<f64, WaypointFileError> {
        let parsed = match value.get_ref() {
            DeValue::Float(f) => f.as_str().parse().ok().map(|v| (v, f.as_str())),
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|v| (v as f64, i.as_str())),
            _ => None,
        };
        let Some((v, text)) = parsed else {
            return Err(self.wrong_type(field, "a number", value));
        };
        finite(self.line(value), field, text, v)
    }

    fn vector<const N: usize>(
        &self,
        key: &str,
        expected: &'static str,
        value: &Value<'_>,
    ) -> Result<[f64; N], WaypointFileError> {
        let elements = match value.get_ref() {
            DeValue::Array(a) if a.len() == N => a,
            _ => return Err(self.wrong_type(key, expected, value)),
        };
        let mut out = [0.0; N];
        for (i, (o, e)) in out.iter_mut().zip(elements.iter()).enumerate() {
            *o = self.number(&format!("{key}[{i}]"), e)?;
        }
        Ok(out)
    }

    fn unknown(
        &self,
        key: &Key<'_>,
        table: &'static str,
        known: &'static [&'static str],
    ) -> WaypointFileError {
        let name = key.get_ref().as_ref();
        let hint = did_you_mean(&suggest(name, known.iter().copied()), "`", "`");
        WaypointFileError::UnknownKey {
            at: Location::line(self.line(key)),
            key: name.to_owned(),
            table,
            hint,
            known,
        }
    }

    /// The waypoint, and the lines of its time and rotation.
    fn waypoint(
        &self,
        value: &Value<'_>,
    ) -> Result<(FileWaypoint, usize, usize), WaypointFileError> {
        let Some(table) = value.get_ref().as_table() else {
            return Err(self.wrong_type("waypoint", "a table", value));
        };
        let line = self.line(value);
        let (mut time_line, mut rotation_line) = (line, line);
        let (mut time_s, mut translation_m, mut rotation) = (None, None, None);
        for (key, v) in in_file_order(table) {
            match key.get_ref().as_ref() {
                "time_s" => {
                    time_s = Some(self.number("time_s", v)?);
                    time_line = self.line(v);
                }
                "translation_m" => {
                    translation_m = Some(self.vector("translation_m", TRANSLATION, v)?);
                }
                "rotation" => {
                    rotation_line = self.line(v);
                    rotation = Some(unit(
                        rotation_line,
                        "rotation",
                        self.vector("rotation", ROTATION, v)?,
                    )?);
                }
                _ => return Err(self.unknown(key, "in [[waypoint]]", &WAYPOINT_KEYS)),
            }
        }
        let Some(translation_m) = translation_m else {
            return Err(WaypointFileError::MissingTranslation {
                at: Location::line(line),
            });
        };
        Ok((
            FileWaypoint {
                line,
                time_s,
                translation_m,
                rotation,
            },
            time_line,
            rotation_line,
        ))
    }
}

pub(super) fn parse_toml(text: &str) -> Result<WaypointFile, WaypointFileError> {
    let toml = Toml {
        index: LineIndex::new(text),
    };
    let root = DeTable::parse(text).map_err(|e| WaypointFileError::TomlSyntax {
        at: Location {
            source_name: None,
            line: e.span().map(|s| toml.index.line(s.start)),
        },
        message: e.message().trim().to_owned(),
    })?;
    let mut frame = Frame::Base;
    let mut waypoints = Waypoints::default();
    for (key, value) in in_file_order(root.get_ref()) {
        match (key.get_ref().as_ref(), value.get_ref()) {
            ("frame", DeValue::String(s)) if s == "base" => frame = Frame::Base,
            ("frame", DeValue::String(s)) if s == "tool" => frame = Frame::Tool,
            ("frame", _) => return Err(toml.wrong_type("frame", r#""base" or "tool""#, value)),
            ("waypoint", DeValue::Array(array)) => {
                for element in array {
                    let (waypoint, time_line, rotation_line) = toml.waypoint(element)?;
                    waypoints.push(waypoint, time_line, rotation_line)?;
                }
            }
            ("waypoint", _) => {
                return Err(toml.wrong_type("waypoint", "[[waypoint]] tables", value));
            }
            _ => return Err(toml.unknown(key, "at the top level", &ROOT_KEYS)),
        }
    }
    waypoints.finish(frame)
}
