//! Range-checked parsers of numeric command-line arguments (clap `value_parser`s): a value
//! outside its range is refused by clap with exit status 2 and a message naming the flag and
//! the range, before anything runs (an unchecked `--seconds 1e300` once panicked converting
//! to a `Duration`).

/// Longest run any subcommand accepts (s): one day.
pub const MAX_RUN_S: f64 = 86_400.0;

fn number(text: &str) -> Result<f64, String> {
    let x: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("expected a number, found {text:?}"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("must be finite, found {text}"))
    }
}

fn integer<T: std::str::FromStr + PartialOrd + std::fmt::Display>(
    text: &str,
    lo: T,
    hi: T,
) -> Result<T, String> {
    match text.trim().parse::<T>() {
        Ok(n) if n >= lo && n <= hi => Ok(n),
        _ => Err(format!("must be an integer in {lo}..={hi}, found {text:?}")),
    }
}

/// A number in `lo..=hi` (`lo` excluded when `open_lo`).
fn number_in(text: &str, lo: f64, hi: f64, open_lo: bool, unit: &str) -> Result<f64, String> {
    let x = number(text)?;
    let above = if open_lo { x > lo } else { x >= lo };
    if above && x <= hi {
        Ok(x)
    } else {
        let open = if open_lo { "(" } else { "[" };
        Err(format!(
            "must be within {open}{lo}, {hi}] {unit}, found {}",
            text.trim()
        ))
    }
}

/// A run length, s: `(0, 86400]`.
///
/// # Errors
/// A message with the range.
pub fn run_seconds(text: &str) -> Result<f64, String> {
    number_in(text, 0.0, MAX_RUN_S, true, "s")
}

/// A time to leave out, s: `[0, 86400]`.
///
/// # Errors
/// A message with the range.
pub fn skip_seconds(text: &str) -> Result<f64, String> {
    number_in(text, 0.0, MAX_RUN_S, false, "s")
}

/// An FRI sample time, s: `[0.001, 0.1]` (what the KRC supports).
///
/// # Errors
/// A message with the range.
pub fn sample_time(text: &str) -> Result<f64, String> {
    number_in(text, 0.001, 0.1, false, "s")
}

/// A simulation step, s: `(0, 0.1]`.
///
/// # Errors
/// A message with the range.
pub fn step_seconds(text: &str) -> Result<f64, String> {
    number_in(text, 0.0, 0.1, true, "s")
}

/// A simulated run, s: `(0, 3600]`.
///
/// # Errors
/// A message with the range.
pub fn simulated_seconds(text: &str) -> Result<f64, String> {
    number_in(text, 0.0, 3600.0, true, "s")
}

/// A joint-angle standard deviation, rad: `[0, 2 pi]`.
///
/// # Errors
/// A message with the range.
pub fn sigma_rad(text: &str) -> Result<f64, String> {
    number_in(text, 0.0, std::f64::consts::TAU, false, "rad")
}

/// A count of random samples: `1..=100000`.
///
/// # Errors
/// A message with the range.
pub fn sample_count(text: &str) -> Result<usize, String> {
    integer(text, 1, 100_000)
}

/// A CPU index: `0..=1023` (as `realtime.cpu`).
///
/// # Errors
/// A message with the range.
pub fn cpu(text: &str) -> Result<usize, String> {
    integer(text, 0, 1023)
}

/// A SCHED_FIFO priority, `0..=99` (0: none).
///
/// # Errors
/// A message with the range.
pub fn priority(text: &str) -> Result<i32, String> {
    integer(text, 0, 99)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_enforced_with_a_message() {
        assert_eq!(run_seconds("2.5"), Ok(2.5));
        for bad in ["0", "-1", "1e300", "nan", "inf", "x"] {
            assert!(run_seconds(bad).is_err(), "{bad}");
        }
        assert_eq!(
            run_seconds("1e300").unwrap_err(),
            "must be within (0, 86400] s, found 1e300"
        );
        assert_eq!(skip_seconds("0"), Ok(0.0));
        assert!(sample_time("0.0005").is_err());
        assert_eq!(sample_time("0.005"), Ok(0.005));
        assert!(sample_count("0").is_err());
        assert!(sample_count("18446744073709551615").is_err());
        assert_eq!(cpu("3"), Ok(3));
        assert!(priority("100").is_err());
        assert!(priority("-1").is_err());
    }
}
