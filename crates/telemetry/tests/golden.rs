//! CDR golden bytes, derived by hand from the CDR rules (not from our encoder):
//! OMG CORBA 3.x Part 2, §9.3 "CDR Transfer Syntax" (primitives aligned to their size from the
//! start of the stream; string = ulong length including the NUL, chars, NUL; sequence = ulong
//! count, elements; arrays = elements only; structs = members in order) and the DDS-RTPS 2.x
//! §10 encapsulation header `CDR_LE` = `00 01` + two option bytes `00 00`; in ROS 2 the
//! alignment origin is the first byte after that header.

use telemetry::messages;
use telemetry::robot::Transform;

#[test]
fn std_msgs_string() {
    let mut buf = Vec::new();
    messages::string(&mut buf, "hi");
    #[rustfmt::skip]
    let want = [
        0x00, 0x01, 0x00, 0x00, // CDR_LE
        0x03, 0x00, 0x00, 0x00, // length 3 = "hi" + NUL
        b'h', b'i', 0x00,
    ];
    assert_eq!(buf, want);
    assert_eq!(messages::decode_string(&buf).unwrap(), "hi");
}

#[test]
fn geometry_msgs_wrench_stamped() {
    let mut buf = Vec::new();
    // stamp 1 s + 2 ns, frame "a", force (1, 2, 3) N, torque (-1, 0.5, 0) Nm.
    messages::wrench_stamped(
        &mut buf,
        1_000_000_002,
        "a",
        &[1.0, 2.0, 3.0, -1.0, 0.5, 0.0],
    );
    #[rustfmt::skip]
    let want = [
        0x00, 0x01, 0x00, 0x00,                          // CDR_LE
        0x01, 0x00, 0x00, 0x00,                          // 0: header.stamp.sec = 1
        0x02, 0x00, 0x00, 0x00,                          // 4: header.stamp.nanosec = 2
        0x02, 0x00, 0x00, 0x00,                          // 8: frame_id length 2
        b'a', 0x00,                                      // 12: "a" NUL
        0x00, 0x00,                                      // 14: pad to 16 for float64
        0, 0, 0, 0, 0, 0, 0xf0, 0x3f,                    // 16: force.x = 1.0
        0, 0, 0, 0, 0, 0, 0x00, 0x40,                    // 24: force.y = 2.0
        0, 0, 0, 0, 0, 0, 0x08, 0x40,                    // 32: force.z = 3.0
        0, 0, 0, 0, 0, 0, 0xf0, 0xbf,                    // 40: torque.x = -1.0
        0, 0, 0, 0, 0, 0, 0xe0, 0x3f,                    // 48: torque.y = 0.5
        0, 0, 0, 0, 0, 0, 0x00, 0x00,                    // 56: torque.z = 0.0
    ];
    assert_eq!(buf, want);
}

#[test]
fn sensor_msgs_joint_state() {
    let mut buf = Vec::new();
    messages::joint_state(&mut buf, 1_000_000_002, &["a"], &[1.0], &[], &[]);
    #[rustfmt::skip]
    let want = [
        0x00, 0x01, 0x00, 0x00,          // CDR_LE
        0x01, 0x00, 0x00, 0x00,          // 0: sec = 1
        0x02, 0x00, 0x00, 0x00,          // 4: nanosec = 2
        0x01, 0x00, 0x00, 0x00,          // 8: frame_id length 1 (empty + NUL)
        0x00,                            // 12: NUL
        0x00, 0x00, 0x00,                // 13: pad to 16
        0x01, 0x00, 0x00, 0x00,          // 16: name count 1
        0x02, 0x00, 0x00, 0x00,          // 20: length 2
        b'a', 0x00,                      // 24: "a" NUL
        0x00, 0x00,                      // 26: pad to 28
        0x01, 0x00, 0x00, 0x00,          // 28: position count 1
        0, 0, 0, 0, 0, 0, 0xf0, 0x3f,    // 32: 1.0 (already 8-aligned)
        0x00, 0x00, 0x00, 0x00,          // 40: velocity count 0
        0x00, 0x00, 0x00, 0x00,          // 44: effort count 0
    ];
    assert_eq!(buf, want);
}

#[test]
fn geometry_msgs_pose_stamped_orders_quaternion_xyzw() {
    let mut buf = Vec::new();
    let pose = Transform {
        translation: [0.0, 0.0, 1.0],
        rotation: [0.5, -0.5, 0.5, -0.5], // w, x, y, z
    };
    messages::pose_stamped(&mut buf, 0, "", &pose);
    // header: 0, 0, length 1, NUL, pad to 16; then 7 float64.
    assert_eq!(buf.len(), 4 + 16 + 7 * 8);
    let f = |k: usize| f64::from_le_bytes(buf[4 + 16 + 8 * k..4 + 24 + 8 * k].try_into().unwrap());
    assert_eq!([f(0), f(1), f(2)], [0.0, 0.0, 1.0]);
    assert_eq!(
        [f(3), f(4), f(5), f(6)],
        [-0.5, 0.5, -0.5, 0.5],
        "x, y, z, w"
    );
}
