//! Any bytes: `Command::parse` must not panic, and whatever parses must re-emit to the same bytes.
#![no_main]

use fri::Command;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(cmd) = Command::parse(data) else {
        return;
    };
    let mut out = [0u8; 376];
    assert_eq!(cmd.emit(&mut out), Ok(376));
    assert_eq!(&out[..], data, "emit(parse(bytes)) != bytes");
    let _ = cmd.cmd.flags.unsupported_bits();
    let mut seq = fri::KrcSequencer::default();
    let _ = seq.next_header();
    let _ = seq.on_command(&cmd);
    let _ = fri::session::mirroring_error(&fri::Measurement::default(), &cmd);
});
