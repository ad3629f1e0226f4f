//! Encoders for the standard ROS 2 message types we log, and decoders for the two we read back.

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::CdrError;
use crate::robot::Transform;
use crate::schemas;

/// `sensor_msgs/msg/JointState`. Empty slices encode as empty sequences (ROS: "not given").
pub fn joint_state(
    buf: &mut Vec<u8>,
    stamp_ns: u64,
    names: &[&str],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
) {
    let mut w = CdrWriter::new(buf);
    w.header(stamp_ns, "");
    w.string_sequence(names);
    w.f64_sequence(position);
    w.f64_sequence(velocity);
    w.f64_sequence(effort);
}

/// `geometry_msgs/msg/WrenchStamped` from `[fx, fy, fz, τx, τy, τz]` (N, Nm).
pub fn wrench_stamped(buf: &mut Vec<u8>, stamp_ns: u64, frame_id: &str, wrench: &[f64; 6]) {
    let mut w = CdrWriter::new(buf);
    w.header(stamp_ns, frame_id);
    for &v in wrench {
        w.f64(v);
    }
}

fn put_quaternion_xyzw(w: &mut CdrWriter<'_>, rotation: &[f64; 4]) {
    let [qw, qx, qy, qz] = *rotation;
    w.f64(qx);
    w.f64(qy);
    w.f64(qz);
    w.f64(qw);
}

/// `geometry_msgs/msg/PoseStamped`.
pub fn pose_stamped(buf: &mut Vec<u8>, stamp_ns: u64, frame_id: &str, pose: &Transform) {
    let mut w = CdrWriter::new(buf);
    w.header(stamp_ns, frame_id);
    for &v in &pose.translation {
        w.f64(v);
    }
    put_quaternion_xyzw(&mut w, &pose.rotation);
}

/// One entry of a `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Copy, Debug)]
pub struct StampedTransform<'a> {
    /// Parent frame (`header.frame_id`).
    pub parent: &'a str,
    /// Child frame.
    pub child: &'a str,
    /// Child pose in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`, every transform stamped `stamp_ns`.
pub fn tf_message(buf: &mut Vec<u8>, stamp_ns: u64, transforms: &[StampedTransform<'_>]) {
    let mut w = CdrWriter::new(buf);
    w.sequence_len(transforms.len());
    for t in transforms {
        w.header(stamp_ns, t.parent);
        w.string(t.child);
        for &v in &t.transform.translation {
            w.f64(v);
        }
        put_quaternion_xyzw(&mut w, &t.transform.rotation);
    }
}

/// `std_msgs/msg/String`.
pub fn string(buf: &mut Vec<u8>, text: &str) {
    CdrWriter::new(buf).string(text);
}

/// Decodes `std_msgs/msg/String`.
pub fn decode_string(bytes: &[u8]) -> Result<String, CdrError> {
    let mut r = CdrReader::new(bytes, schemas::STRING)?;
    let text = r.string("data")?.to_owned();
    r.finish()?;
    Ok(text)
}

/// `rcl_interfaces/msg/Log`.
pub fn log(buf: &mut Vec<u8>, stamp_ns: u64, level: u8, name: &str, msg: &str, function: &str) {
    let mut w = CdrWriter::new(buf);
    w.stamp(stamp_ns);
    w.u8(level);
    w.string(name);
    w.string(msg);
    w.string(file!());
    w.string(function);
    w.u32(0);
}

/// A decoded `rcl_interfaces/msg/Log`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogMessage {
    /// Epoch ns.
    pub stamp_ns: u64,
    /// Severity (`schemas::LOG_*`).
    pub level: u8,
    /// Logger name.
    pub name: String,
    /// Text.
    pub msg: String,
}

/// Decodes `rcl_interfaces/msg/Log`.
pub fn decode_log(bytes: &[u8]) -> Result<LogMessage, CdrError> {
    let mut r = CdrReader::new(bytes, schemas::LOG)?;
    let stamp_ns = r.stamp("stamp")?;
    let level = r.u8("level")?;
    let name = r.string("name")?.to_owned();
    let msg = r.string("msg")?.to_owned();
    r.string("file")?;
    r.string("function")?;
    r.u32("line")?;
    r.finish()?;
    Ok(LogMessage {
        stamp_ns,
        level,
        name,
        msg,
    })
}
