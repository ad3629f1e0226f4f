//! Any bytes as a session log: the log reader, then what `dq-admittance replay --verify`
//! runs (the summary pass, then the RT core re-run on the logged inputs), must return
//! (an error is fine) without panicking or allocating beyond what the bytes can hold.
//!
//! Seeds (`seeds/replay_log`): a one-second lockstep log and bit-flipped copies of it.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// One scratch file per fuzzing process (replay reads a path, as the CLI does).
fn scratch() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::var_os("FUZZ_SCRATCH")
            .map_or_else(std::env::temp_dir, PathBuf::from);
        dir.join(format!("replay-log-fuzz-{}.mcap", std::process::id()))
    })
}

fuzz_target!(|data: &[u8]| {
    let path = scratch();
    if std::fs::write(path, data).is_err() {
        return;
    }
    if let Ok(reader) = telemetry::LogReader::open(path) {
        for item in reader {
            if item.is_err() {
                break;
            }
        }
    }
    let options = dq_admittance::replay::ReplayOptions {
        log: path.clone(),
        verify: true,
        quiet: true,
        ..Default::default()
    };
    let _ = dq_admittance::replay::run(&options, &mut std::io::sink());
});
