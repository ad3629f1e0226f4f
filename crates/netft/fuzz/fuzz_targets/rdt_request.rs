//! Any request bytes: parsed or rejected without panicking; accepted requests re-encode
//! exactly; the emulator's streamer handles them.
#![no_main]

use libfuzzer_sys::fuzz_target;
use netft::{RdtRequest, emulator::RdtStreamer};

fuzz_target!(|data: &[u8]| {
    if let Ok(request) = RdtRequest::parse(data) {
        assert_eq!(&request.to_bytes()[..], data);
    }
    let mut streamer = RdtStreamer::new(40).expect("valid buffer size");
    let _ = streamer.handle_request(data);
});
