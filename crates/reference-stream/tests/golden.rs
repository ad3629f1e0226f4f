//! Golden bytes (tests/common) parsed and emitted, and every error, with its message.

mod common;

use common::{GOLDEN, golden, golden_with};
use reference_stream::{Field, MAX_ROTATION_NORM_ERROR, SAMPLE_LEN, Sample, Twist, WireError};

#[test]
fn golden_bytes_parse_to_the_golden_sample() {
    assert_eq!(Sample::parse(&GOLDEN), Ok(golden()));
}

#[test]
fn golden_sample_emits_the_golden_bytes() {
    let mut out = [0xAAu8; 130];
    assert_eq!(golden().emit(&mut out), Ok(SAMPLE_LEN));
    assert_eq!(out[..128], GOLDEN);
    assert_eq!(
        out[128..],
        [0xAA, 0xAA],
        "bytes beyond the sample are left alone"
    );
}

#[test]
fn without_twist_the_flag_is_clear_and_the_twist_bytes_zero() {
    let sample = Sample {
        twist: None,
        ..golden()
    };
    let mut out = [0xAAu8; 128];
    assert_eq!(sample.emit(&mut out), Ok(128));
    assert_eq!(out[..80], golden_with(6, &[0, 0])[..80]);
    assert_eq!(out[80..], [0u8; 48]);
    assert_eq!(Sample::parse(&out), Ok(sample));
}

#[test]
fn a_present_twist_of_zeros_is_kept_present() {
    let sample = Sample {
        twist: Some(Twist::default()),
        ..golden()
    };
    let mut out = [0u8; 128];
    sample.emit(&mut out).unwrap();
    assert_eq!(out[6], 1);
    assert_eq!(Sample::parse(&out), Ok(sample));
}

fn err(bytes: &[u8]) -> WireError {
    Sample::parse(bytes).unwrap_err()
}

#[test]
fn length_must_be_exactly_128() {
    for len in [0, 1, 127, 129, 256] {
        let mut b = [0u8; 256];
        b[..128].copy_from_slice(&GOLDEN);
        assert_eq!(err(&b[..len]), WireError::Length { len });
    }
    assert_eq!(
        err(&GOLDEN[..100]).to_string(),
        "reference sample: 100 bytes, exactly 128 expected"
    );
}

#[test]
fn header_errors_name_what_was_found() {
    let e = err(&golden_with(0, b"DQRX"));
    assert_eq!(e, WireError::Magic { found: *b"DQRX" });
    assert_eq!(
        e.to_string(),
        "reference sample: magic is b\"DQRX\", expected b\"DQRS\""
    );
    assert_eq!(
        err(&golden_with(0, &[0, 0xFF, b'R', b'S'])).to_string(),
        "reference sample: magic is b\"\\x00\\xffRS\", expected b\"DQRS\""
    );
    let e = err(&golden_with(4, &2u16.to_le_bytes()));
    assert_eq!(e, WireError::Version { found: 2 });
    assert_eq!(
        e.to_string(),
        "reference sample: version 2, only version 1 is understood"
    );
    // Big-endian 1 is version 256.
    assert_eq!(
        err(&golden_with(4, &[0, 1])),
        WireError::Version { found: 256 }
    );
    for flags in [0x0002u16, 0x0003, 0x8000, 0xFFFF] {
        assert_eq!(
            err(&golden_with(6, &flags.to_le_bytes())),
            WireError::Flags { found: flags }
        );
    }
    assert_eq!(
        WireError::Flags { found: 3 }.to_string(),
        "reference sample: flags 0x0003 have unknown bits set (only 0x0001 is defined)"
    );
    let e = err(&golden_with(12, &0x0100_0000u32.to_le_bytes()));
    assert_eq!(e, WireError::Reserved { found: 0x0100_0000 });
    assert_eq!(
        e.to_string(),
        "reference sample: reserved word is 0x01000000, must be 0"
    );
}

#[test]
fn every_float_field_must_be_finite() {
    let cases = [
        (16, Field::Time),
        (24, Field::Translation),
        (40, Field::Translation),
        (48, Field::Rotation),
        (72, Field::Rotation),
        (80, Field::AngularVelocity),
        (96, Field::AngularVelocity),
        (104, Field::LinearVelocity),
        (120, Field::LinearVelocity),
    ];
    for (offset, field) in cases {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = err(&golden_with(offset, &bad.to_le_bytes()));
            assert_eq!(e, WireError::NonFinite { field }, "offset {offset}");
        }
    }
    assert_eq!(
        WireError::NonFinite {
            field: Field::AngularVelocity
        }
        .to_string(),
        "reference sample: angular velocity is not finite"
    );
}

#[test]
fn errors_come_in_wire_order() {
    let mut b = golden_with(4, &9u16.to_le_bytes());
    b[0] = b'X';
    assert!(matches!(err(&b), WireError::Magic { .. }));
    let b = golden_with(16, &f64::NAN.to_le_bytes());
    let mut b2 = b;
    b2[12] = 1;
    assert!(matches!(err(&b2), WireError::Reserved { .. }));
    let mut b3 = b;
    b3[24..32].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(err(&b3), WireError::NonFinite { field: Field::Time });
}

#[test]
fn twist_bytes_without_the_flag_are_refused() {
    let plain = {
        let mut b = golden_with(6, &[0, 0]);
        b[80..].fill(0);
        b
    };
    assert_eq!(Sample::parse(&plain).unwrap().twist, None);
    for at in [80, 103, 104, 127] {
        let mut b = plain;
        b[at] = 0x80; // -0.0 is not all zero bytes
        assert_eq!(err(&b), WireError::TwistWithoutFlag, "byte {at}");
    }
    // Even a NaN there is this error: the flag says there is no twist to read.
    let b = golden_with(6, &[0, 0]);
    assert_eq!(err(&b), WireError::TwistWithoutFlag);
    assert_eq!(
        WireError::TwistWithoutFlag.to_string(),
        "reference sample: twist bytes 80..128 are not zero but the twist flag is clear"
    );
}

#[test]
fn emit_needs_128_bytes_and_finite_values() {
    let mut short = [0u8; 127];
    assert_eq!(
        golden().emit(&mut short),
        Err(WireError::Buffer { len: 127 })
    );
    assert_eq!(golden().emit(&mut []), Err(WireError::Buffer { len: 0 }));
    assert_eq!(
        WireError::Buffer { len: 127 }.to_string(),
        "reference sample: output buffer of 127 bytes, 128 needed"
    );
    let twist = golden().twist.unwrap();
    let cases = [
        (
            Sample {
                time_s: f64::NAN,
                ..golden()
            },
            Field::Time,
        ),
        (
            Sample {
                translation_m: [0.0, f64::INFINITY, 0.0],
                ..golden()
            },
            Field::Translation,
        ),
        (
            Sample {
                rotation: [1.0, 0.0, 0.0, f64::NAN],
                ..golden()
            },
            Field::Rotation,
        ),
        (
            Sample {
                twist: Some(Twist {
                    angular_rad_s: [f64::NAN; 3],
                    ..twist
                }),
                ..golden()
            },
            Field::AngularVelocity,
        ),
        (
            Sample {
                twist: Some(Twist {
                    linear_m_s: [0.0, 0.0, -f64::INFINITY],
                    ..twist
                }),
                ..golden()
            },
            Field::LinearVelocity,
        ),
    ];
    for (sample, field) in cases {
        let mut out = [0x55u8; 128];
        assert_eq!(sample.emit(&mut out), Err(WireError::NonFinite { field }));
        assert_eq!(out, [0x55u8; 128], "nothing written on error");
    }
}

#[test]
fn rotation_norm_error_is_distance_of_the_norm_from_one() {
    assert_eq!(golden().rotation_norm_error(), 0.0);
    let flipped = Sample {
        rotation: [-0.5, -0.5, 0.5, -0.5],
        ..golden()
    };
    assert_eq!(flipped.rotation_norm_error(), 0.0, "sign free");
    let double = Sample {
        rotation: [2.0, 0.0, 0.0, 0.0],
        ..golden()
    };
    assert_eq!(double.rotation_norm_error(), 1.0);
    let zero = Sample {
        rotation: [0.0; 4],
        ..golden()
    };
    assert_eq!(zero.rotation_norm_error(), 1.0);
    let s = 1.0 + 2e-6;
    let slightly = Sample {
        rotation: [s, 0.0, 0.0, 0.0],
        ..golden()
    };
    assert!(slightly.rotation_norm_error() > MAX_ROTATION_NORM_ERROR);
    // The parser takes a non-unit rotation as it is: refusing it is the receiver's call.
    let mut b = [0u8; 128];
    slightly.emit(&mut b).unwrap();
    assert_eq!(Sample::parse(&b).unwrap().rotation, [s, 0.0, 0.0, 0.0]);
}
