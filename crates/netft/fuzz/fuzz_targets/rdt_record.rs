//! Any datagram: checked, split and decoded without panicking; decoded records re-encode to
//! the same bytes; the client and the conditioner digest whatever comes out.
#![no_main]

use libfuzzer_sys::fuzz_target;
use netft::{Calibration, ConditionerConfig, RdtClient, RdtDatagram, RdtRecord, WrenchConditioner};

fuzz_target!(|data: &[u8]| {
    let _ = RdtRecord::parse(data);
    let mut client = RdtClient::new();
    let mut conditioner =
        WrenchConditioner::new(ConditionerConfig::new(Calibration::mini45_si_145_5()))
            .expect("default config is valid");
    if let Ok(datagram) = RdtDatagram::new_checked(data) {
        for (record, chunk) in datagram.records().zip(data.chunks_exact(36)) {
            assert_eq!(&record.to_bytes()[..], chunk);
            let _ = conditioner.step(
                Some(&record),
                &netft::nalgebra::Rotation3::identity(),
                0.001,
            );
        }
        assert!(client.handle_datagram(data).is_ok());
    } else {
        assert!(client.handle_datagram(data).is_err());
    }
});
