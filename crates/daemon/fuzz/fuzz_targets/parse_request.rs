//! Any bytes as one control-socket request line: `parse_request` must not panic; a line over
//! the limit is `TooLong`; whatever parses is one of the three commands, and the error text
//! (the reply a client gets) stays short.
#![no_main]

use dq_admittance::side::request::{MAX_REQUEST_BYTES, Request, RequestError, parse_request};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match parse_request(data) {
        Ok(r) => {
            assert!(data.len() <= MAX_REQUEST_BYTES);
            assert!(matches!(
                r,
                Request::Status | Request::Tare | Request::ClearFault
            ));
        }
        Err(RequestError::TooLong { limit }) => {
            assert_eq!(limit, MAX_REQUEST_BYTES);
            assert!(data.len() > MAX_REQUEST_BYTES);
        }
        Err(e) => {
            assert!(data.len() <= MAX_REQUEST_BYTES);
            // Quoted client text is cut at 64 characters; serde_json's messages are short.
            assert!(e.to_string().len() < 512, "{e}");
        }
    }
});
