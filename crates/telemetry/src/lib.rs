//! Session logs of the dq-admittance daemon: the per-cycle record, its ROS 2 CDR encoding,
//! the MCAP writer and the reader replay uses.
//!
//! RT contract: [`CycleRecord`] and [`Event`] are `Copy`, fixed-size plain arrays; the RT
//! thread fills one per cycle on the stack and `try_send`s it into a bounded channel (a full
//! channel means "count the drop in [`CycleTiming::log_drops`]", never block). Everything else
//! here runs on the side thread: [`SessionLogWriter`] encodes into one reused buffer (no
//! allocation per message once it has grown) and writes MCAP with the `mcap` crate.
//!
//! File layout (`profile = "ros2"`, `ros2msg` schemas, `cdr` messages, zstd chunks with
//! message indexes; see `docs/replay.md`):
//!
//! | topic | type | rate |
//! |---|---|---|
//! | `/lwr/controller_state` | `dq_admittance_msgs/msg/ControllerState` | every cycle: exact replay inputs and outputs |
//! | `/lwr/joint_states`, `/lwr/joint_command` | `sensor_msgs/msg/JointState` | every `view_decimation` cycles |
//! | `/lwr/wrench` | `geometry_msgs/msg/WrenchStamped` | same |
//! | `/lwr/pose/{measured,reference,desired}` | `geometry_msgs/msg/PoseStamped` | same, each once set ([`robot::pose_defined`]) |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | every `tf_decimation` cycles (reference and desired frames once set) |
//! | `/tf_static`, `/robot_description`, `/lwr/config` | TF, `std_msgs/msg/String` | with each file's first message; config also on change |
//! | `/lwr/events`, `/rosout` | `dq_admittance_msgs/msg/Event`, `rcl_interfaces/msg/Log` | on event |
//! | `/lwr/flight_recorder` | `dq_admittance_msgs/msg/FlightRecorder` | on fault |
//!
//! plus a `config` metadata record and `config.toml` / `lwr4plus.urdf` attachments per file.
//! Files are append-only (chunks written whole) and in log-time order across channels; see
//! the writer's documentation and [`check_order`].

pub mod cdr;
mod error;
pub mod messages;
pub mod naming;
pub mod order;
mod reader;
mod record;
pub mod robot;
pub mod schemas;
mod writer;

pub use error::{CdrError, CdrErrorKind, TelemetryError};
pub use order::{OrderReport, check_order};
pub use reader::{ConfigSnapshot, LogItem, LogReader, MetadataRecord, RecoveryReport, read_all};
pub use record::{
    ControllerOutputs, CycleRecord, CycleTiming, Event, EventKind, FriInputs, JOINTS, MotionInput,
    MotionInputKind, SensorInputs, motion_change,
};
pub use writer::{
    LogOptions, MessageTap, SESSION_METADATA, SessionLogWriter, TappedMessage, WriterStats,
};
