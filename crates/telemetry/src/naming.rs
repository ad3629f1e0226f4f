//! Log file names: `dq-admittance-YYYYmmddTHHMMSSZ[-NNN].mcap`, UTC.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// Prefix of every log file name.
pub const FILE_PREFIX: &str = "dq-admittance-";
/// Extension of every log file.
pub const FILE_EXTENSION: &str = "mcap";

/// Civil date (proleptic Gregorian) of a day count since 1970-01-01 (H. Hinnant's
/// `civil_from_days`).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// `YYYYmmddTHHMMSSZ` of a time (UTC, whole seconds; times before 1970 print as 1970).
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, mo, d) = civil_from_days(days);
    format!(
        "{y:04}{mo:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// File name of part `part` of the session started at `stamp` (`utc_stamp` output): no
/// suffix for part 0, `-NNN` after.
pub fn file_name(stamp: &str, part: u32) -> String {
    if part == 0 {
        format!("{FILE_PREFIX}{stamp}.{FILE_EXTENSION}")
    } else {
        format!("{FILE_PREFIX}{stamp}-{part:03}.{FILE_EXTENSION}")
    }
}

/// Splits a log file name into its start stamp and part number.
pub fn parse_file_name(name: &str) -> Option<(&str, u32)> {
    let rest = name.strip_prefix(FILE_PREFIX)?;
    let rest = rest.strip_suffix(FILE_EXTENSION)?.strip_suffix('.')?;
    // The stamp is 16 characters: YYYYmmddTHHMMSSZ.
    let (stamp, suffix) = rest.split_at_checked(16)?;
    if !stamp.ends_with('Z') || stamp.as_bytes().get(8) != Some(&b'T') {
        return None;
    }
    match suffix {
        "" => Some((stamp, 0)),
        s => {
            let digits = s.strip_prefix('-')?;
            if digits.len() != 3 || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            Some((stamp, digits.parse().ok()?))
        }
    }
}

/// Log files in `dir`, in session then part order (so a whole session reads in sequence).
pub fn list_log_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let key = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(parse_file_name)
            .map(|(stamp, part)| (stamp.to_owned(), part));
        if let Some(key) = key {
            found.push((key, path));
        }
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn formats_known_instants() {
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        // 2024-02-29T23:59:59Z = 1709251199 (leap day).
        let t = UNIX_EPOCH + Duration::from_secs(1_709_251_199);
        assert_eq!(utc_stamp(t), "20240229T235959Z");
        // 2000-03-01T00:00:00Z = 951868800.
        let t = UNIX_EPOCH + Duration::from_secs(951_868_800);
        assert_eq!(utc_stamp(t), "20000301T000000Z");
    }

    #[test]
    fn names_round_trip() {
        let stamp = "20260102T030405Z";
        assert_eq!(file_name(stamp, 0), "dq-admittance-20260102T030405Z.mcap");
        assert_eq!(
            file_name(stamp, 7),
            "dq-admittance-20260102T030405Z-007.mcap"
        );
        for part in [0, 1, 42, 999] {
            assert_eq!(
                parse_file_name(&file_name(stamp, part)),
                Some((stamp, part))
            );
        }
        assert_eq!(parse_file_name("dq-admittance-2026.mcap"), None);
        assert_eq!(
            parse_file_name("dq-admittance-20260102T030405Z-7.mcap"),
            None
        );
        assert_eq!(parse_file_name("other-20260102T030405Z.mcap"), None);
    }
}
