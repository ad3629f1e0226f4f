//! CDR encoders (into a reused buffer, no allocation once it has grown) and decoders of every
//! message type the session log carries.

mod custom;
mod standard;

pub(crate) use custom::controller_state_msg;
pub use custom::{
    FlightRecorderDump, controller_state, decode_controller_state, decode_event,
    decode_flight_recorder, decode_motion_input, event, flight_recorder, motion_input,
};
pub use standard::{
    LogMessage, StampedTransform, decode_log, decode_string, joint_state, log, pose_stamped,
    string, tf_message, wrench_stamped,
};
