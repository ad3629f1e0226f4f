//! Topic names, schema names and `ros2msg` schema texts of every channel.
//!
//! Schema text layout (what rosbag2 writes and Foxglove, PlotJuggler and `mcap-ros2-support`
//! read): the top-level `.msg` text, then each dependency once, preceded by a line of 80 `=`
//! and a line `MSG: pkg/Type`. Field types are written `pkg/Type`, as in `.msg` files.

/// Line separating the definitions of a `ros2msg` schema.
pub const SEPARATOR: &str =
    "================================================================================";

/// Package of our own message types.
pub const PACKAGE: &str = "dq_admittance_msgs";

/// `rcl_interfaces/msg/Log` severity: debug.
pub const LOG_DEBUG: u8 = 10;
/// `rcl_interfaces/msg/Log` severity: info.
pub const LOG_INFO: u8 = 20;
/// `rcl_interfaces/msg/Log` severity: warning.
pub const LOG_WARN: u8 = 30;
/// `rcl_interfaces/msg/Log` severity: error.
pub const LOG_ERROR: u8 = 40;
/// `rcl_interfaces/msg/Log` severity: fatal.
pub const LOG_FATAL: u8 = 50;

/// Measured joints (`sensor_msgs/msg/JointState`: q, no velocity, measured torque).
pub const TOPIC_JOINT_STATES: &str = "/lwr/joint_states";
/// Commanded joints (`sensor_msgs/msg/JointState`: q of the command only).
pub const TOPIC_JOINT_COMMAND: &str = "/lwr/joint_command";
/// Conditioned external wrench (`geometry_msgs/msg/WrenchStamped`, frame `lwr_reference`).
pub const TOPIC_WRENCH: &str = "/lwr/wrench";
/// KUKA's estimated external joint torques (`estExtJntTrq`) as `JointState` effort.
pub const TOPIC_KUKA_EXTERNAL_TORQUE: &str = "/lwr/kuka/external_torque";
/// KUKA's estimated external wrench at its TCP (`estExtTcpFT`).
pub const TOPIC_KUKA_EXTERNAL_WRENCH: &str = "/lwr/kuka/external_wrench";
/// Measured pose x (`geometry_msgs/msg/PoseStamped`, frame `lwr_base_link`).
pub const TOPIC_POSE_MEASURED: &str = "/lwr/pose/measured";
/// Reference pose x_r.
pub const TOPIC_POSE_REFERENCE: &str = "/lwr/pose/reference";
/// Desired pose x_d.
pub const TOPIC_POSE_DESIRED: &str = "/lwr/pose/desired";
/// Controller state with the exact replay inputs (`dq_admittance_msgs/msg/ControllerState`).
pub const TOPIC_CONTROLLER_STATE: &str = "/lwr/controller_state";
/// Structured events (`dq_admittance_msgs/msg/Event`).
pub const TOPIC_EVENTS: &str = "/lwr/events";
/// Flight-recorder dumps, one per fault (`dq_admittance_msgs/msg/FlightRecorder`).
pub const TOPIC_FLIGHT_RECORDER: &str = "/lwr/flight_recorder";
/// Full config TOML at start, at each reload and at the start of each file (`std_msgs/msg/String`).
pub const TOPIC_CONFIG: &str = "/lwr/config";
/// Link transforms at a reduced rate (`tf2_msgs/msg/TFMessage`).
pub const TOPIC_TF: &str = "/tf";
/// Fixed transforms, once per file.
pub const TOPIC_TF_STATIC: &str = "/tf_static";
/// The URDF, once per file (`std_msgs/msg/String`).
pub const TOPIC_ROBOT_DESCRIPTION: &str = "/robot_description";
/// Inputs that move the desired pose, as applied (`dq_admittance_msgs/msg/MotionInput`).
pub const TOPIC_MOTION_INPUT: &str = "/lwr/motion_input";
/// Human-readable events (`rcl_interfaces/msg/Log`).
pub const TOPIC_ROSOUT: &str = "/rosout";

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
/// `geometry_msgs/msg/WrenchStamped`.
pub const WRENCH_STAMPED: &str = "geometry_msgs/msg/WrenchStamped";
/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
/// `tf2_msgs/msg/TFMessage`.
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
/// `std_msgs/msg/String`.
pub const STRING: &str = "std_msgs/msg/String";
/// `rcl_interfaces/msg/Log`.
pub const LOG: &str = "rcl_interfaces/msg/Log";
/// `dq_admittance_msgs/msg/ControllerState`.
pub const CONTROLLER_STATE: &str = "dq_admittance_msgs/msg/ControllerState";
/// `dq_admittance_msgs/msg/Event`.
pub const EVENT: &str = "dq_admittance_msgs/msg/Event";
/// `dq_admittance_msgs/msg/MotionInput`.
pub const MOTION_INPUT: &str = "dq_admittance_msgs/msg/MotionInput";
/// `dq_admittance_msgs/msg/FlightRecorder`.
pub const FLIGHT_RECORDER: &str = "dq_admittance_msgs/msg/FlightRecorder";

const TIME_DEF: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const HEADER_DEF: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
const VECTOR3_DEF: &str = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const POINT_DEF: &str = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION_DEF: &str =
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";

/// Joins a top-level definition and its dependencies with the separator lines.
fn join(parts: &[&str]) -> String {
    let mut out = String::new();
    for (i, part) in parts.iter().enumerate() {
        if i > 0 {
            out.push_str(SEPARATOR);
            out.push('\n');
        }
        out.push_str(part);
    }
    out
}

/// Schema text of `sensor_msgs/msg/JointState`.
pub fn joint_state_definition() -> String {
    join(&[
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        HEADER_DEF,
        TIME_DEF,
    ])
}

/// Schema text of `geometry_msgs/msg/WrenchStamped`.
pub fn wrench_stamped_definition() -> String {
    join(&[
        "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
        HEADER_DEF,
        TIME_DEF,
        "MSG: geometry_msgs/Wrench\ngeometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
        VECTOR3_DEF,
    ])
}

/// Schema text of `geometry_msgs/msg/PoseStamped`.
pub fn pose_stamped_definition() -> String {
    join(&[
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
        HEADER_DEF,
        TIME_DEF,
        "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        POINT_DEF,
        QUATERNION_DEF,
    ])
}

/// Schema text of `tf2_msgs/msg/TFMessage`.
pub fn tf_message_definition() -> String {
    join(&[
        "geometry_msgs/TransformStamped[] transforms\n",
        "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        HEADER_DEF,
        TIME_DEF,
        "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        VECTOR3_DEF,
        QUATERNION_DEF,
    ])
}

/// Schema text of `std_msgs/msg/String`.
pub fn string_definition() -> String {
    "string data\n".to_owned()
}

/// Schema text of `rcl_interfaces/msg/Log`.
pub fn log_definition() -> String {
    join(&[
        "uint8 DEBUG=10\nuint8 INFO=20\nuint8 WARN=30\nuint8 ERROR=40\nuint8 FATAL=50\n\
         builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\n\
         string function\nuint32 line\n",
        TIME_DEF,
    ])
}

/// Event kinds of the first layout, the fields and the comments common to every layout.
const EVENT_KINDS_V1: &str = "# One event of a dq-admittance session. Which fields are meaningful depends on kind.\n\
     uint8 FRI_STATE_CHANGED=1\nuint8 FRI_QUALITY_CHANGED=2\nuint8 CONTROLLER_STATE_CHANGED=3\n\
     uint8 FAULT=4\nuint8 FAULT_CLEARED=5\nuint8 RELOAD=6\nuint8 TARE=7\nuint8 RECORDS_LOST=8\n\
     uint8 GAINS_APPLIED=9\nuint8 TARE_REQUESTED=10\nuint8 CLEAR_FAULT_REQUESTED=11\n\
     uint8 SHUTDOWN_REQUESTED=12\n";
/// Kinds added by the second layout (same fields).
const EVENT_KINDS_V2: &str = "uint8 ROBOT_SILENT=13\nuint8 ROBOT_BACK=14\nuint8 SENSOR_WAITING=15\n\
     uint8 SENSOR_STREAMING=16\nuint8 CALIBRATION_MISMATCH=17\n";
/// Kinds added by the third layout (same fields).
const EVENT_KINDS_V3: &str = "uint8 ARRIVAL_RATE=18\nuint8 STALL=19\nuint8 CLOCK_STEPPED=20\n\
     uint8 FOREIGN_SENDER=21\n";
const EVENT_FIELDS_V1: &str = "builtin_interfaces/Time stamp\n\
     uint64 cycle\n\
     uint8 kind\n\
     uint32 from   # previous state or quality code\n\
     uint32 to     # new state or quality code; RELOAD: 1 accepted, 0 refused;\n\
     # GAINS_APPLIED: ramp cycles; TARE_REQUESTED: samples\n\
     uint32 flags  # FAULT, FAULT_CLEARED: fault bits\n\
     uint64 lost   # RECORDS_LOST: records lost in this gap\n\
     uint64 total  # RECORDS_LOST: records lost since the session started;\n\
     # *_REQUESTED, GAINS_APPLIED: cycles processed before the command took effect\n\
     float64[6] values  # TARE: bias [Fx Fy Fz Tx Ty Tz], N and Nm, sensor frame\n";
const EVENT_FIELDS_V2: &str = "# ROBOT_SILENT, SENSOR_WAITING: to = ms since the last measurement or record;\n\
     # ROBOT_BACK: total = ms of silence; SENSOR_STREAMING: total = ms waited,\n\
     # lost = start requests sent so far; CALIBRATION_MISMATCH: total = cycles processed\n\
     # before, values = [cpf, cpt in use, cpf, cpt reported, 0, 0]\n";
const EVENT_FIELDS_V3: &str = "# ARRIVAL_RATE: total = cycles processed before, values = [mean period s,\n\
     # announced sample time s, 0, 0, 0, 0]; STALL: total = ms between two wake-ups,\n\
     # to = cycles missed; CLOCK_STEPPED: values[0] = step of the wall clock, s;\n\
     # FOREIGN_SENDER: from = IPv4 address (big-endian), to = port, total = datagrams\n";

/// Kinds added by the fourth layout (same fields).
const EVENT_KINDS_V4: &str = "uint8 MOTION=23\nuint8 EVENTS_LOST=24\n";
const EVENT_FIELDS_V4: &str = "# MOTION: from = change (1 started, 2 finished, 3 refused by the RT thread,\n\
     # 4 stream silent, 5 at rest, 6 ended by a fault), to = source (1 move, 2 trajectory,\n\
     # 3 stream), total = plan id; EVENTS_LOST: lost = events lost since the last report,\n\
     # total = since the session started\n";

/// Schema text of `dq_admittance_msgs/msg/Event` (this version writes it).
pub fn event_definition() -> String {
    join(&[
        &format!(
            "{EVENT_KINDS_V1}{EVENT_KINDS_V2}{EVENT_KINDS_V3}{EVENT_KINDS_V4}{EVENT_FIELDS_V1}{EVENT_FIELDS_V2}{EVENT_FIELDS_V3}{EVENT_FIELDS_V4}"
        ),
        TIME_DEF,
    ])
}

/// Schema text of `dq_admittance_msgs/msg/MotionInput`.
pub fn motion_input_definition() -> String {
    join(&[
        "# An input that moves the desired pose, as the RT thread applied it between two cycles.\n\
         uint8 WAYPOINT=1\nuint8 STOP=2\nuint8 STREAM_SAMPLE=3\n\
         builtin_interfaces/Time stamp\n\
         uint64 cycle\n\
         uint64 after_cycles  # cycles processed before it was applied\n\
         uint8 kind\n\
         uint8 source   # 1 move, 2 trajectory, 3 stream\n\
         bool replace   # the plan replaces a running motion\n\
         uint32 id      # plan id; STREAM_SAMPLE: the sender's sequence number\n\
         uint16 index   # waypoint index, from 0\n\
         uint16 count   # waypoints in the plan\n\
         float64 time   # WAYPOINT: s from the plan's start (NaN: from the limits);\n\
         # STREAM_SAMPLE: the sender's time, s\n\
         float64[8] pose  # unit dual quaternion P(w x y z) D(w x y z), base frame\n\
         bool has_twist\n\
         float64[6] twist  # angular rad/s, linear m/s, base frame\n",
        TIME_DEF,
    ])
}

/// Schema texts of `dq_admittance_msgs/msg/Event` written by earlier versions whose CDR layout
/// is the same (only kinds were added since), so their logs are read as they are.
pub fn event_definitions_compatible() -> [String; 3] {
    [
        join(&[&format!("{EVENT_KINDS_V1}{EVENT_FIELDS_V1}"), TIME_DEF]),
        join(&[
            &format!("{EVENT_KINDS_V1}{EVENT_KINDS_V2}{EVENT_FIELDS_V1}{EVENT_FIELDS_V2}"),
            TIME_DEF,
        ]),
        join(&[
            &format!(
                "{EVENT_KINDS_V1}{EVENT_KINDS_V2}{EVENT_KINDS_V3}{EVENT_FIELDS_V1}{EVENT_FIELDS_V2}{EVENT_FIELDS_V3}"
            ),
            TIME_DEF,
        ]),
    ]
}

/// Schema text of `dq_admittance_msgs/msg/ControllerState`.
pub fn controller_state_definition() -> String {
    join(&[&crate::messages::controller_state_msg(), TIME_DEF])
}

/// Schema text of `dq_admittance_msgs/msg/FlightRecorder`.
pub fn flight_recorder_definition() -> String {
    let mut nested = String::from("MSG: dq_admittance_msgs/ControllerState\n");
    nested.push_str(&crate::messages::controller_state_msg());
    join(&[
        "# The cycles the writer held when a fault latched, oldest first.\n\
         builtin_interfaces/Time stamp\nuint64 fault_cycle\nuint32 fault_flags\n\
         dq_admittance_msgs/ControllerState[] cycles\n",
        TIME_DEF,
        &nested,
    ])
}

/// Schema encoding of every channel: ROS 2 `.msg` definitions.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of every channel: ROS 2 CDR (little endian).
pub const MESSAGE_ENCODING: &str = "cdr";

/// One channel of the log: what a viewer of the file, or of the live view, is told about it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Topic name.
    pub topic: &'static str,
    /// Message type (`pkg/msg/Type`).
    pub schema_name: &'static str,
    /// Written at the start of each file (and on change) and offered "transient local": a
    /// subscriber that comes later needs the latest message, not only the next one.
    pub latched: bool,
}

impl ChannelSpec {
    /// The schema text of the channel's message type.
    pub fn schema_definition(&self) -> String {
        definition(self.schema_name).unwrap_or_default()
    }
}

const fn spec(topic: &'static str, schema_name: &'static str, latched: bool) -> ChannelSpec {
    ChannelSpec {
        topic,
        schema_name,
        latched,
    }
}

/// Every channel the writer registers, in the order it registers them (each file, and the
/// live view, advertise exactly these).
pub const CHANNELS: [ChannelSpec; 17] = [
    spec(TOPIC_JOINT_STATES, JOINT_STATE, false),
    spec(TOPIC_JOINT_COMMAND, JOINT_STATE, false),
    spec(TOPIC_WRENCH, WRENCH_STAMPED, false),
    spec(TOPIC_KUKA_EXTERNAL_TORQUE, JOINT_STATE, false),
    spec(TOPIC_KUKA_EXTERNAL_WRENCH, WRENCH_STAMPED, false),
    spec(TOPIC_POSE_MEASURED, POSE_STAMPED, false),
    spec(TOPIC_POSE_REFERENCE, POSE_STAMPED, false),
    spec(TOPIC_POSE_DESIRED, POSE_STAMPED, false),
    spec(TOPIC_CONTROLLER_STATE, CONTROLLER_STATE, false),
    spec(TOPIC_EVENTS, EVENT, false),
    spec(TOPIC_MOTION_INPUT, MOTION_INPUT, false),
    spec(TOPIC_FLIGHT_RECORDER, FLIGHT_RECORDER, false),
    spec(TOPIC_CONFIG, STRING, true),
    spec(TOPIC_TF, TF_MESSAGE, false),
    spec(TOPIC_TF_STATIC, TF_MESSAGE, true),
    spec(TOPIC_ROBOT_DESCRIPTION, STRING, true),
    spec(TOPIC_ROSOUT, LOG, false),
];

/// The schema text of a message type the writer uses, by its name.
pub fn definition(schema_name: &str) -> Option<String> {
    Some(match schema_name {
        JOINT_STATE => joint_state_definition(),
        WRENCH_STAMPED => wrench_stamped_definition(),
        POSE_STAMPED => pose_stamped_definition(),
        TF_MESSAGE => tf_message_definition(),
        STRING => string_definition(),
        LOG => log_definition(),
        CONTROLLER_STATE => controller_state_definition(),
        EVENT => event_definition(),
        MOTION_INPUT => motion_input_definition(),
        FLIGHT_RECORDER => flight_recorder_definition(),
        _ => return None,
    })
}

/// The channel of `topic`, if the writer has one.
pub fn channel(topic: &str) -> Option<&'static ChannelSpec> {
    CHANNELS.iter().find(|c| c.topic == topic)
}
