//! Any bytes: `Measurement::parse` must not panic; whatever parses must re-emit to the same
//! bytes, and the session must take it (and answer it) without panicking.
#![no_main]

use fri::{KrlConvention, Measurement, RemoteSession, SessionConfig, StanfordConfig};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(msr) = Measurement::parse(data) else {
        return;
    };
    let mut out = [0u8; 916];
    assert_eq!(msr.emit(&mut out), Ok(916));
    assert_eq!(&out[..], data, "emit(parse(bytes)) != bytes");

    let config = SessionConfig {
        convention: KrlConvention::Stanford(StanfordConfig::default()),
        ..SessionConfig::default()
    };
    let Ok(mut session) = RemoteSession::new(config) else {
        return;
    };
    let _ = session.request_command_mode();
    let mut cmd = [0u8; 376];
    for _ in 0..3 {
        let status = session.on_measurement(&msr);
        let q = msr.measured_joint_positions();
        let result = session.answer(Some(&q), &mut cmd);
        if status.stale {
            assert!(result.is_err());
        } else if let Ok(n) = result {
            assert!(fri::Command::parse(&cmd[..n]).is_ok());
        }
    }
    let _ = msr.estimated_tcp_wrench_xyz();
    let _ = msr.jacobian_xyz();
    let _ = fri::geometry::frame_is_rigid(&msr.data.msr_cart_pos, 1e-5);
});
