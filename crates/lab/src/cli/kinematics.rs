//! `dq-lab kinematics`: LWR4+ FK, pose Jacobian and its derivative for joint vectors
//! read from stdin, one JSON object per output line.
//!
//! Input: one vector per line, numbers separated by spaces and/or commas; `#` starts a
//! comment; blank lines are skipped. 7 numbers are q (rad); 14 numbers are q then q̇ (rad/s).
//! The first bad line is reported on stderr with its 1-based number and the command exits
//! with status 2; the output of the lines before it has already been written.

use std::io::{self, BufRead, Write};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use dq::Vector7;
use kinematics::{LWR4_DOF, Lwr4};
use serde::Serialize;

use dq_admittance::output;

use super::{EXIT_BAD_INPUT, EXIT_IO};

/// Options of the `kinematics` subcommand.
#[derive(Debug, Args)]
pub(crate) struct KinematicsArgs {
    /// Where the pose is measured: the tool flange (0.078 m beyond the wrist) or DQ Robotics'
    /// KukaLw4Robot as shipped (identity effector, the wrist point).
    #[arg(long, value_enum, default_value_t = EffectorChoice::Flange)]
    effector: EffectorChoice,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum EffectorChoice {
    /// The tool flange, 1 + ε ½ 0.078 k in the last DH frame.
    Flange,
    /// No effector (identity): DQ Robotics' model as shipped.
    None,
}

/// What was wrong with an input line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum LineError {
    #[error("token {position} ({token:?}) is not a number")]
    NotANumber { position: usize, token: String },
    #[error("expected 7 numbers (q) or 14 numbers (q then q_dot), found {found}")]
    WrongCount { found: usize },
    #[error("{quantity}[{joint}] is not finite ({value})")]
    NonFinite {
        quantity: &'static str,
        joint: usize,
        value: f64,
    },
}

/// A parsed input line.
#[derive(Debug, Clone, Copy, PartialEq)]
struct JointInput {
    q: Vector7,
    q_dot: Option<Vector7>,
}

/// One output line; `jacobian_derivative` only when q̇ was given.
#[derive(Debug, Serialize)]
struct KinematicsRecord {
    q: [f64; LWR4_DOF],
    pose: [f64; 8],
    jacobian: [[f64; LWR4_DOF]; 8],
    #[serde(skip_serializing_if = "Option::is_none")]
    jacobian_derivative: Option<[[f64; LWR4_DOF]; 8]>,
}

/// Runs the subcommand on stdin/stdout/stderr.
pub(crate) fn run(args: &KinematicsArgs) -> ExitCode {
    let robot = match args.effector {
        EffectorChoice::Flange => Lwr4::with_flange(),
        EffectorChoice::None => Lwr4::dqrobotics(),
    };
    let stdin = io::stdin();
    match process(&robot, stdin.lock(), &mut output::Stdout) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BadLine { line, error }) => {
            eprintln!("dq-lab kinematics: line {line}: {error}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(Failure::Io(error)) if output::closed() => output::exit_after(&error, "kinematics"),
        Err(Failure::Io(error)) => {
            eprintln!("dq-lab kinematics: I/O error: {error}");
            ExitCode::from(EXIT_IO)
        }
    }
}

#[derive(Debug)]
enum Failure {
    BadLine { line: usize, error: LineError },
    Io(io::Error),
}

impl From<io::Error> for Failure {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

/// Reads every line, writes one JSON object per vector, stops at the first bad line.
fn process(robot: &Lwr4, input: impl BufRead, output: &mut impl Write) -> Result<(), Failure> {
    for (index, line) in input.lines().enumerate() {
        let line = line?;
        let parsed = parse_line(&line).map_err(|error| Failure::BadLine {
            line: index + 1,
            error,
        })?;
        if let Some(joints) = parsed {
            serde_json::to_writer(&mut *output, &record(robot, &joints))
                .map_err(io::Error::from)?;
            output.write_all(b"\n")?;
            // Flush per line so a caller feeding lines interactively sees each answer at once.
            output.flush()?;
        }
    }
    Ok(())
}

/// `Ok(None)` for a blank or comment-only line.
fn parse_line(line: &str) -> Result<Option<JointInput>, LineError> {
    let content = line.split_once('#').map_or(line, |(before, _)| before);
    let mut values = [0.0; 2 * LWR4_DOF];
    let mut found = 0;
    let tokens = content
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty());
    for (position, token) in tokens.enumerate() {
        let value: f64 = token.parse().map_err(|_| LineError::NotANumber {
            position: position + 1,
            token: token.to_owned(),
        })?;
        if found < values.len() {
            values[found] = value;
        }
        found += 1;
    }
    if found == 0 {
        return Ok(None);
    }
    if found != LWR4_DOF && found != 2 * LWR4_DOF {
        return Err(LineError::WrongCount { found });
    }
    if let Some(i) = values[..found].iter().position(|v| !v.is_finite()) {
        let (quantity, joint) = if i < LWR4_DOF {
            ("q", i)
        } else {
            ("q_dot", i - LWR4_DOF)
        };
        return Err(LineError::NonFinite {
            quantity,
            joint,
            value: values[i],
        });
    }
    let q = Vector7::from_column_slice(&values[..LWR4_DOF]);
    let q_dot = (found == 2 * LWR4_DOF).then(|| Vector7::from_column_slice(&values[LWR4_DOF..]));
    Ok(Some(JointInput { q, q_dot }))
}

fn record(robot: &Lwr4, joints: &JointInput) -> KinematicsRecord {
    let rows = |m: &kinematics::PoseJacobian<LWR4_DOF>| -> [[f64; LWR4_DOF]; 8] {
        core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]))
    };
    let (pose, jacobian, jacobian_derivative) = match joints.q_dot {
        Some(q_dot) => {
            let (x, j, jd) = robot.fk_jacobians(&joints.q, &q_dot);
            (x, j, Some(rows(&jd)))
        }
        None => {
            let (x, j) = robot.fk_jacobian(&joints.q);
            (x, j, None)
        }
    };
    KinematicsRecord {
        q: joints.q.into(),
        pose: pose.vec8().into(),
        jacobian: rows(&jacobian),
        jacobian_derivative,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separators_and_comments() {
        let parsed = parse_line("0.1, 0.2 0.3,0.4\t0.5 ,0.6 0.7  # trailing comment")
            .unwrap()
            .unwrap();
        assert_eq!(parsed.q, Vector7::from([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]));
        assert_eq!(parsed.q_dot, None);
        assert_eq!(parse_line("   # only a comment").unwrap(), None);
        assert_eq!(parse_line("").unwrap(), None);
        let both = parse_line("1 2 3 4 5 6 7 -1 -2 -3 -4 -5 -6 -7")
            .unwrap()
            .unwrap();
        assert_eq!(both.q_dot, Some(-both.q));
    }

    #[test]
    fn errors_say_what_is_wrong() {
        assert_eq!(parse_line("1 2 3"), Err(LineError::WrongCount { found: 3 }));
        assert_eq!(
            parse_line(&"1 ".repeat(20)),
            Err(LineError::WrongCount { found: 20 })
        );
        assert_eq!(
            parse_line("1 2 x 4 5 6 7"),
            Err(LineError::NotANumber {
                position: 3,
                token: "x".to_owned()
            })
        );
        assert!(matches!(
            parse_line("1 2 3 4 5 6 7 0 0 inf 0 0 0 0"),
            Err(LineError::NonFinite {
                quantity: "q_dot",
                joint: 2,
                ..
            })
        ));
        assert!(matches!(
            parse_line("NaN 2 3 4 5 6 7"),
            Err(LineError::NonFinite {
                quantity: "q",
                joint: 0,
                ..
            })
        ));
    }

    #[test]
    fn output_stops_at_the_bad_line() {
        let input = "0 0 0 0 0 0 0\n\n1 2 3\n0 0 0 0 0 0 0\n";
        let mut out = Vec::new();
        let err = process(&Lwr4::dqrobotics(), input.as_bytes(), &mut out).unwrap_err();
        assert!(matches!(
            err,
            Failure::BadLine {
                line: 3,
                error: LineError::WrongCount { found: 3 }
            }
        ));
        assert_eq!(String::from_utf8(out).unwrap().lines().count(), 1);
    }
}
