//! Facts about a session that the config file does not hold but a replay needs: the KRL
//! convention (a command-line choice) and the sensor calibration in use (read from the
//! box when `sensor.calibration = "auto"`). Logged as the MCAP metadata record
//! [`telemetry::SESSION_METADATA`] in every file of a session.

use std::collections::BTreeMap;

use netft::{Calibration, ForceUnit, TorqueUnit};

use crate::rt::KrlChoice;

const KRL: &str = "krl";
const COUNTS_PER_FORCE: &str = "calibration.counts_per_force";
const COUNTS_PER_TORQUE: &str = "calibration.counts_per_torque";
const FORCE_UNIT: &str = "calibration.force_unit";
const TORQUE_UNIT: &str = "calibration.torque_unit";
const RATED_RANGE: &str = "calibration.rated_range";

/// The session facts as metadata entries. Numbers are written in Rust's shortest
/// round-trip form, so [`from_map`] gives back the identical values.
pub fn to_map(krl: KrlChoice, calibration: &Calibration) -> BTreeMap<String, String> {
    let krl = match krl {
        KrlChoice::Auto => "auto",
        KrlChoice::Stanford => "stanford",
    };
    let range: Vec<String> = calibration.rated_range.iter().map(f64::to_string).collect();
    BTreeMap::from([
        (KRL.to_owned(), krl.to_owned()),
        (
            COUNTS_PER_FORCE.to_owned(),
            calibration.counts_per_force.to_string(),
        ),
        (
            COUNTS_PER_TORQUE.to_owned(),
            calibration.counts_per_torque.to_string(),
        ),
        (
            FORCE_UNIT.to_owned(),
            calibration.force_unit.code().to_string(),
        ),
        (
            TORQUE_UNIT.to_owned(),
            calibration.torque_unit.code().to_string(),
        ),
        (RATED_RANGE.to_owned(), range.join(" ")),
    ])
}

/// Reads the facts back.
///
/// # Errors
/// A missing or unreadable entry, named.
pub fn from_map(map: &BTreeMap<String, String>) -> Result<(KrlChoice, Calibration), String> {
    let get = |key: &str| {
        map.get(key)
            .map(String::as_str)
            .ok_or_else(|| format!("session metadata has no `{key}`"))
    };
    let number = |key: &str| -> Result<f64, String> {
        let text = get(key)?;
        text.parse()
            .map_err(|_| format!("session metadata `{key}` = {text:?} is not a number"))
    };
    let code = |key: &str| -> Result<u8, String> {
        let text = get(key)?;
        text.parse()
            .map_err(|_| format!("session metadata `{key}` = {text:?} is not a unit code"))
    };
    let krl = match get(KRL)? {
        "auto" => KrlChoice::Auto,
        "stanford" => KrlChoice::Stanford,
        other => return Err(format!("session metadata `{KRL}` = {other:?} is unknown")),
    };
    let force_unit = ForceUnit::from_code(code(FORCE_UNIT)?)
        .ok_or_else(|| format!("session metadata `{FORCE_UNIT}` is not a force unit code"))?;
    let torque_unit = TorqueUnit::from_code(code(TORQUE_UNIT)?)
        .ok_or_else(|| format!("session metadata `{TORQUE_UNIT}` is not a torque unit code"))?;
    let range_text = get(RATED_RANGE)?;
    let values: Vec<f64> = range_text
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| format!("session metadata `{RATED_RANGE}` = {range_text:?} is not numbers"))?;
    let rated_range: [f64; 6] = values
        .try_into()
        .map_err(|_| format!("session metadata `{RATED_RANGE}` must hold 6 numbers"))?;
    let calibration = Calibration::new(
        number(COUNTS_PER_FORCE)?,
        number(COUNTS_PER_TORQUE)?,
        force_unit,
        torque_unit,
        rated_range,
    )
    .map_err(|e| format!("session metadata calibration: {e}"))?;
    Ok((krl, calibration))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let calibration = Calibration::new(
            1_000_000.0 / 3.0,
            1e6 + 0.1,
            ForceUnit::from_code(2).unwrap(),
            TorqueUnit::from_code(3).unwrap(),
            [145.0, 145.0, 290.0, 5.0, 5.0, 5.0 + 1e-12],
        )
        .unwrap();
        let map = to_map(KrlChoice::Stanford, &calibration);
        let (krl, back) = from_map(&map).unwrap();
        assert_eq!(krl, KrlChoice::Stanford);
        assert_eq!(back, calibration);
        let mut broken = map.clone();
        broken.remove(COUNTS_PER_TORQUE);
        let err = from_map(&broken).unwrap_err();
        assert!(err.contains(COUNTS_PER_TORQUE), "{err}");
    }
}
