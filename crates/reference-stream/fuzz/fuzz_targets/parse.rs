//! Any bytes: `Sample::parse` must not panic; whatever parses must emit, parse back to the same
//! sample and re-emit to the very bytes it came from.
#![no_main]

use libfuzzer_sys::fuzz_target;
use reference_stream::{SAMPLE_LEN, Sample, sequence_newer};

fuzz_target!(|data: &[u8]| {
    let Ok(sample) = Sample::parse(data) else {
        return;
    };
    let mut out = [0u8; SAMPLE_LEN];
    assert_eq!(sample.emit(&mut out), Ok(SAMPLE_LEN));
    assert_eq!(
        Sample::parse(&out),
        Ok(sample),
        "parse(emit(sample)) != sample"
    );
    assert_eq!(&out[..], data, "emit(parse(bytes)) != bytes");
    let _ = sample.rotation_norm_error();
    assert!(!sequence_newer(sample.sequence, sample.sequence));
    assert!(sequence_newer(
        sample.sequence.wrapping_add(1),
        sample.sequence
    ));
});
