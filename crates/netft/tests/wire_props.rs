//! Property tests: round trips and no panics on arbitrary bytes.

use netft::{
    Calibration, Command, RdtClient, RdtDatagram, RdtRecord, RdtRequest, Status, Wrench,
    wire::emit_datagram,
};
use proptest::prelude::*;

fn arb_record() -> impl Strategy<Value = RdtRecord> {
    (any::<u32>(), any::<u32>(), any::<u32>(), any::<[i32; 6]>()).prop_map(
        |(rdt_sequence, ft_sequence, status, counts)| RdtRecord {
            rdt_sequence,
            ft_sequence,
            status: Status(status),
            counts,
        },
    )
}

fn arb_command() -> impl Strategy<Value = Command> {
    prop_oneof![
        Just(Command::Stop),
        Just(Command::SingleBlock),
        Just(Command::RealTime),
        Just(Command::Buffered),
        Just(Command::MultiUnit),
        Just(Command::ResetThresholdLatch),
        Just(Command::SetSoftwareBias),
    ]
}

proptest! {
    #[test]
    fn record_round_trips(record in arb_record()) {
        prop_assert_eq!(RdtRecord::parse(&record.to_bytes()), Ok(record));
    }

    #[test]
    fn request_round_trips(command in arb_command(), sample_count in any::<u32>()) {
        let request = RdtRequest { command, sample_count };
        prop_assert_eq!(RdtRequest::parse(&request.to_bytes()), Ok(request));
    }

    #[test]
    fn buffered_datagrams_round_trip(records in prop::collection::vec(arb_record(), 1..=40)) {
        let mut buf = [0u8; 40 * 36];
        let len = emit_datagram(&records, &mut buf).unwrap();
        let datagram = RdtDatagram::new_checked(&buf[..len]).unwrap();
        prop_assert_eq!(datagram.records().collect::<Vec<_>>(), records);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let _ = RdtRecord::parse(&bytes);
        let _ = RdtRequest::parse(&bytes);
        let checked = RdtDatagram::new_checked(&bytes);
        let valid = !bytes.is_empty() && bytes.len() % 36 == 0 && bytes.len() <= 1440;
        prop_assert_eq!(checked.is_ok(), valid);
        let mut client = RdtClient::new();
        prop_assert_eq!(client.handle_datagram(&bytes).is_ok(), valid);
    }

    #[test]
    fn counts_si_round_trip_within_one_count(values in prop::array::uniform6(-2000.0f64..2000.0)) {
        let calibration = Calibration::mini45_si_145_5();
        let wrench = Wrench::from_array(values);
        let back = calibration.counts_to_wrench(&calibration.wrench_to_counts(&wrench));
        for (a, b) in back.to_array().iter().zip(values) {
            prop_assert!((a - b).abs() <= 0.5e-6 + 1e-12);
        }
    }
}
