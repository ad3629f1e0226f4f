//! Control-socket requests: one line of JSON, `{"cmd": "status" | "tare" | "clear-fault" |
//! "stop"}`, or `{"cmd": "move" | "trajectory", "motion": {...}}` with a
//! [`MotionRequest`] (its `source` is the command's).
//! Parsing is pure (bytes in, typed request or typed error out) so it can be fuzzed.

use serde_json::Value;

use crate::plan::MotionRequest;

/// Longest request line, bytes (without its newline): a trajectory of the most waypoints a
/// plan takes fits.
pub const MAX_REQUEST_BYTES: usize = 16384;

/// What a client asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// The full status report.
    Status,
    /// Tare the sensor.
    Tare,
    /// Clear a latched fault.
    ClearFault,
    /// A move or a trajectory.
    Motion(MotionRequest),
    /// Brake any motion to rest.
    Stop,
}

/// Why a request line was not understood (the text is the reply's `error`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    /// The line is longer than [`MAX_REQUEST_BYTES`].
    #[error("request line longer than {limit} bytes")]
    TooLong {
        /// [`MAX_REQUEST_BYTES`].
        limit: usize,
    },
    /// The line is not UTF-8.
    #[error("bad request: not UTF-8 (byte {at})")]
    NotUtf8 {
        /// Offset of the first bad byte.
        at: usize,
    },
    /// The line is not JSON.
    #[error("bad request: {0}")]
    Json(String),
    /// The JSON has no string `"cmd"`.
    #[error("missing \"cmd\"")]
    MissingCmd,
    /// `"cmd"` names no command.
    #[error("unknown cmd {0:?} (status, tare, clear-fault, move, trajectory, stop)")]
    UnknownCmd(String),
    /// A motion's `"motion"` object is missing or malformed.
    #[error("bad motion: {0}")]
    Motion(String),
}

/// Parses one request line (without its newline; a trailing `\r` is allowed).
///
/// # Errors
/// [`RequestError`] naming what is wrong.
pub fn parse_request(line: &[u8]) -> Result<Request, RequestError> {
    if line.len() > MAX_REQUEST_BYTES {
        return Err(RequestError::TooLong {
            limit: MAX_REQUEST_BYTES,
        });
    }
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    let text = std::str::from_utf8(line).map_err(|e| RequestError::NotUtf8 {
        at: e.valid_up_to(),
    })?;
    let value: Value = serde_json::from_str(text).map_err(|e| RequestError::Json(e.to_string()))?;
    match value.get("cmd").and_then(Value::as_str) {
        Some("status") => Ok(Request::Status),
        Some("tare") => Ok(Request::Tare),
        Some("clear-fault") => Ok(Request::ClearFault),
        Some("stop") => Ok(Request::Stop),
        Some(cmd @ ("move" | "trajectory")) => {
            let Some(Value::Object(fields)) = value.get("motion") else {
                return Err(RequestError::Motion("missing object \"motion\"".into()));
            };
            let mut fields = fields.clone();
            fields.insert("source".into(), Value::String(cmd.to_owned()));
            serde_json::from_value(Value::Object(fields))
                .map(Request::Motion)
                .map_err(|e| RequestError::Motion(e.to_string()))
        }
        Some(other) => Err(RequestError::UnknownCmd(truncated(other))),
        None => Err(RequestError::MissingCmd),
    }
}

/// At most 64 characters of a client's text, for a reply.
fn truncated(text: &str) -> String {
    match text.char_indices().nth(64) {
        Some((i, _)) => format!("{}...", &text[..i]),
        None => text.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_commands_parse() {
        assert_eq!(parse_request(br#"{"cmd":"status"}"#), Ok(Request::Status));
        assert_eq!(parse_request(br#"{"cmd": "tare"}"#), Ok(Request::Tare));
        assert_eq!(
            parse_request(b"{\"cmd\":\"clear-fault\"}\r"),
            Ok(Request::ClearFault)
        );
    }

    #[test]
    fn bad_lines_give_typed_errors() {
        assert_eq!(parse_request(b"{}"), Err(RequestError::MissingCmd));
        assert_eq!(
            parse_request(br#"{"cmd":3}"#),
            Err(RequestError::MissingCmd)
        );
        assert_eq!(parse_request(b"[1,2]"), Err(RequestError::MissingCmd));
        assert_eq!(
            parse_request(br#"{"cmd":"reboot"}"#),
            Err(RequestError::UnknownCmd("reboot".into()))
        );
        assert_eq!(
            parse_request(b"{\"cmd\":\"\xff\"}"),
            Err(RequestError::NotUtf8 { at: 8 })
        );
        assert!(matches!(parse_request(b""), Err(RequestError::Json(_))));
        assert!(matches!(
            parse_request(b"{\"cmd\""),
            Err(RequestError::Json(_))
        ));
        let long = vec![b' '; MAX_REQUEST_BYTES + 1];
        assert_eq!(
            parse_request(&long),
            Err(RequestError::TooLong {
                limit: MAX_REQUEST_BYTES
            })
        );
        let e = RequestError::TooLong {
            limit: MAX_REQUEST_BYTES,
        };
        assert_eq!(e.to_string(), "request line longer than 16384 bytes");
    }

    #[test]
    fn motions_parse_and_a_bad_one_says_why() {
        let line = br#"{"cmd":"move","motion":{"relative":true,"waypoints":[{"translation_m":[0.05,0,0],"time_s":2.0}]}}"#;
        let Ok(Request::Motion(m)) = parse_request(line) else {
            panic!("not a motion");
        };
        assert_eq!(m.source, crate::plan::RequestSource::Move);
        assert!(m.relative && !m.replace);
        assert_eq!(m.waypoints[0].time_s, Some(2.0));
        assert_eq!(parse_request(br#"{"cmd":"stop"}"#), Ok(Request::Stop));
        let Err(RequestError::Motion(why)) = parse_request(
            br#"{"cmd":"trajectory","motion":{"waypoints":[{"translation_m":[0,0]}]}}"#,
        ) else {
            panic!("accepted");
        };
        assert!(why.contains("length 2"), "{why}");
        assert!(matches!(
            parse_request(br#"{"cmd":"move"}"#),
            Err(RequestError::Motion(_))
        ));
    }

    #[test]
    fn an_unknown_command_is_quoted_short() {
        let name = "x".repeat(1000);
        let line = format!(r#"{{"cmd":"{name}"}}"#);
        let Err(RequestError::UnknownCmd(quoted)) = parse_request(line.as_bytes()) else {
            panic!("not refused");
        };
        assert_eq!(quoted.len(), 64 + 3);
    }
}
