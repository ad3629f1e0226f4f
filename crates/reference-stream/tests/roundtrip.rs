//! Round trips: emit -> parse is the identity bit for bit (a deterministic grid of awkward
//! values, then proptest), and any 128 bytes parse to a typed error or to a sample that
//! re-emits the same bytes.

mod common;

use proptest::prelude::*;
use reference_stream::{SAMPLE_LEN, Sample, Twist, WireError};

/// Finite values that break careless codecs: signed zero, subnormals, extremes, inexact.
const AWKWARD: [f64; 10] = [
    0.0,
    -0.0,
    5e-324,
    -2.2250738585072014e-308,
    f64::MAX,
    f64::MIN,
    1e-300,
    core::f64::consts::PI,
    -0.1,
    1.0,
];
const SEQUENCES: [u32; 6] = [0, 1, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFE, u32::MAX];

fn bits<const N: usize>(v: [f64; N]) -> [u64; N] {
    v.map(f64::to_bits)
}

fn same_bits(a: &Sample, b: &Sample) -> bool {
    a.sequence == b.sequence
        && a.time_s.to_bits() == b.time_s.to_bits()
        && bits(a.translation_m) == bits(b.translation_m)
        && bits(a.rotation) == bits(b.rotation)
        && match (a.twist, b.twist) {
            (None, None) => true,
            (Some(x), Some(y)) => {
                bits(x.angular_rad_s) == bits(y.angular_rad_s)
                    && bits(x.linear_m_s) == bits(y.linear_m_s)
            }
            _ => false,
        }
}

fn round_trip(sample: &Sample) -> [u8; SAMPLE_LEN] {
    let mut out = [0u8; SAMPLE_LEN];
    assert_eq!(sample.emit(&mut out), Ok(SAMPLE_LEN));
    let back = Sample::parse(&out).expect("what emit writes parses");
    assert!(same_bits(&back, sample), "{back:?} != {sample:?}");
    let mut again = [0u8; SAMPLE_LEN];
    back.emit(&mut again).unwrap();
    assert_eq!(again, out);
    out
}

#[test]
fn deterministic_grid_round_trips_bit_for_bit() {
    let n = AWKWARD.len();
    let v = |i: usize| AWKWARD[i % n];
    let mut count = 0;
    for (s, &sequence) in SEQUENCES.iter().enumerate() {
        for i in 0..n {
            for j in 0..n {
                let k = i * 7 + j * 3 + s;
                let twist = (k % 4 != 0).then(|| Twist {
                    angular_rad_s: [v(k), v(k + 1), v(k + 2)],
                    linear_m_s: [v(k + 3), v(k + 4), v(k + 5)],
                });
                let sample = Sample {
                    sequence,
                    time_s: v(i),
                    translation_m: [v(j), v(i + j), v(k)],
                    rotation: [v(i + 1), v(j + 2), v(k + 3), v(i + j + 4)],
                    twist,
                };
                let bytes = round_trip(&sample);
                assert_eq!(bytes[8..12], sequence.to_le_bytes());
                assert_eq!(bytes[16..24], v(i).to_le_bytes());
                count += 1;
            }
        }
    }
    assert_eq!(count, SEQUENCES.len() * n * n);
}

#[test]
fn golden_round_trips() {
    assert_eq!(round_trip(&common::golden()), common::GOLDEN);
}

fn finite() -> impl Strategy<Value = f64> {
    any::<u64>()
        .prop_map(f64::from_bits)
        .prop_filter("finite", |x| x.is_finite())
}

fn arr<const N: usize>() -> impl Strategy<Value = [f64; N]> {
    proptest::collection::vec(finite(), N).prop_map(|v| core::array::from_fn(|i| v[i]))
}

fn sample() -> impl Strategy<Value = Sample> {
    (
        any::<u32>(),
        finite(),
        arr::<3>(),
        arr::<4>(),
        proptest::option::of((arr::<3>(), arr::<3>())),
    )
        .prop_map(
            |(sequence, time_s, translation_m, rotation, twist)| Sample {
                sequence,
                time_s,
                translation_m,
                rotation,
                twist: twist.map(|(angular_rad_s, linear_m_s)| Twist {
                    angular_rad_s,
                    linear_m_s,
                }),
            },
        )
}

proptest! {
    #[test]
    fn any_finite_sample_round_trips(s in sample()) {
        round_trip(&s);
    }

    #[test]
    fn any_bytes_parse_or_fail_typed(mut bytes in proptest::collection::vec(any::<u8>(), 128),
                                     header in any::<bool>(), flags in 0u16..2) {
        if header {
            bytes[..16].copy_from_slice(&common::GOLDEN[..16]);
            bytes[6..8].copy_from_slice(&flags.to_le_bytes());
            bytes[12..16].fill(0);
        }
        match Sample::parse(&bytes) {
            Ok(s) => {
                let mut out = [0u8; SAMPLE_LEN];
                prop_assert_eq!(s.emit(&mut out), Ok(SAMPLE_LEN));
                prop_assert_eq!(&out[..], &bytes[..]);
            }
            Err(WireError::Length { .. } | WireError::Buffer { .. }) => {
                prop_assert!(false, "a 128-byte input cannot be a length error");
            }
            Err(_) => {}
        }
    }

    #[test]
    fn other_lengths_are_length_errors(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        prop_assume!(bytes.len() != SAMPLE_LEN);
        prop_assert_eq!(Sample::parse(&bytes), Err(WireError::Length { len: bytes.len() }));
    }
}
