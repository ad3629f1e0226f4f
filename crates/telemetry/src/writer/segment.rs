//! One self-contained MCAP file: schemas, channels, config metadata and attachments at the
//! start; static transforms, the URDF and the config as messages at the log time of the file's
//! first message; then cycles and events; summary and footer at the end.
//!
//! Append-only: each chunk is built in memory and written, length and all, only once it is
//! complete (the `mcap` writer's buffered chunk mode), and the file is never seeked. A process
//! killed at any instant therefore leaves complete records followed by at most one cut record
//! whose length field is right, which streaming readers read up to the cut.
//! In log-time order: [`Segment::put_at_rate`] is the one function every encoded message passes
//! through (it writes them, and the static messages, with `put_raw`), and it never writes a
//! log time below the latest one written (`mcap doctor --strict-message-order`).

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};

use crate::error::TelemetryError;
use crate::messages::{self, StampedTransform};
use crate::record::{CycleRecord, Event};
use crate::robot::{self, Transform};
use crate::schemas::{self, CHANNELS, MESSAGE_ENCODING, SCHEMA_ENCODING};

use super::LogOptions;
use super::tap::{MessageTap, TappedMessage};
pub(crate) use super::tracked::Tracked;

/// Channel ids of one file (`ids[i]` is the id of [`schemas::CHANNELS`]`[i]`).
#[derive(Clone, Copy, Debug)]
struct Channels {
    ids: [u16; schemas::CHANNELS.len()],
    joint_states: u16,
    joint_command: u16,
    wrench: u16,
    kuka_external_torque: u16,
    kuka_external_wrench: u16,
    pose_measured: u16,
    pose_reference: u16,
    pose_desired: u16,
    controller_state: u16,
    events: u16,
    motion_input: u16,
    flight_recorder: u16,
    config: u16,
    tf: u16,
    tf_static: u16,
    robot_description: u16,
    rosout: u16,
}

/// QoS rosbag2 offers when playing a latched topic (transient local, reliable, keep last 1),
/// in the YAML layout of `offered_qos_profiles` (Humble and later accept the numeric form).
const LATCHED_QOS: &str = "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n  \
deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    \
nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    \
nsec: 854775807\n  avoid_ros_namespace_conventions: false\n";

/// What the start of every file repeats so that it opens alone.
#[derive(Debug)]
pub(crate) struct SessionStatics<'a> {
    pub(crate) config_toml: &'a str,
    pub(crate) config_metadata: &'a BTreeMap<String, String>,
    pub(crate) urdf: &'a str,
    pub(crate) session_stamp: &'a str,
    pub(crate) part: u32,
    /// Facts about the session the config file does not hold (metadata record `session`).
    pub(crate) session_info: &'a BTreeMap<String, String>,
    /// The observer of every message the segment writes, from its first static record on.
    pub(crate) tap: Option<&'a Arc<dyn MessageTap>>,
}

/// Name of the metadata record with the session facts (KRL convention, sensor calibration).
pub const SESSION_METADATA: &str = "session";

/// One open MCAP file.
pub(crate) struct Segment<W: Write + Seek> {
    writer: Writer<W>,
    path: PathBuf,
    ch: Channels,
    extent: Arc<AtomicU64>,
    pub(crate) first_ns: u64,
    chunk_start_ns: Option<u64>,
    event_seq: u32,
    /// Latest log time written, ns (`None` before the first message).
    latest_ns: Option<u64>,
    /// Messages whose own time was below `latest_ns` and that were logged at `latest_ns`.
    pub(crate) late_messages: u64,
    /// A cycle record was written (a file's age counts from its first one).
    cycled: bool,
    /// The static messages (`/tf_static`, `/robot_description`, `/lwr/config`), encoded,
    /// waiting for the first message's log time.
    statics: Vec<(u16, Vec<u8>)>,
    /// The observer of every message written.
    tap: Option<Arc<dyn MessageTap>>,
}

impl<W: Write + Seek> std::fmt::Debug for Segment<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Segment")
            .field("path", &self.path)
            .field("first_ns", &self.first_ns)
            .finish_non_exhaustive()
    }
}

impl<W: Write + Seek> Segment<W> {
    /// Writes the header and every static record, then closes the first chunk so they
    /// survive a crash right after.
    pub(crate) fn start(
        sink: W,
        extent: Arc<AtomicU64>,
        path: &Path,
        options: &LogOptions,
        statics: &SessionStatics<'_>,
        start_ns: u64,
        buf: &mut Vec<u8>,
    ) -> Result<Self, TelemetryError> {
        let err = |e| TelemetryError::from_mcap(path, e);
        let mut writer = WriteOptions::new()
            .profile("ros2")
            .library(concat!(
                "dq-admittance telemetry ",
                env!("CARGO_PKG_VERSION")
            ))
            .compression(Some(Compression::Zstd))
            .compression_level(options.compression_level)
            .compression_threads(options.compression_threads)
            .chunk_size(Some(options.chunk_bytes))
            // Build each chunk in memory and write it whole: no placeholder chunk record (length
            // all ones) is ever on disk for a crash to leave behind.
            .disable_seeking(true)
            .emit_message_indexes(true)
            .create(sink)
            .map_err(err)?;
        let ch = register_channels(&mut writer).map_err(err)?;
        let mut segment = Self {
            writer,
            path: path.to_path_buf(),
            ch,
            extent,
            first_ns: start_ns,
            chunk_start_ns: None,
            event_seq: 0,
            latest_ns: None,
            late_messages: 0,
            cycled: false,
            statics: Vec::new(),
            tap: statics.tap.cloned(),
        };
        segment.write_statics(statics, start_ns, buf)?;
        segment.flush()?;
        Ok(segment)
    }

    /// True once a cycle record was written.
    pub(crate) fn has_cycles(&self) -> bool {
        self.cycled
    }

    /// Bytes written to the file so far.
    pub(crate) fn bytes(&self) -> u64 {
        self.extent.load(Ordering::Relaxed)
    }

    fn err(&self, e: mcap::McapError) -> TelemetryError {
        TelemetryError::from_mcap(&self.path, e)
    }

    /// Writes one encoded message at the viewing rate (see [`Self::put_at_rate`]).
    fn put(
        &mut self,
        channel_id: u16,
        sequence: u32,
        stamp_ns: u64,
        data: &[u8],
    ) -> Result<(), TelemetryError> {
        self.put_at_rate(channel_id, sequence, stamp_ns, data, true)
    }

    /// Writes one encoded message: every message of the file passes through here.
    ///
    /// `stamp_ns` is the message's own time (its header stamp), epoch ns, and becomes the
    /// MCAP publish time. The log time is the same unless a message with a later log time
    /// was already written: then it is that later time (counted in `late_messages`), so the
    /// file stays in log-time order. The first message also writes the static messages, at
    /// its log time. `viewing`: see [`TappedMessage::viewing`].
    fn put_at_rate(
        &mut self,
        channel_id: u16,
        sequence: u32,
        stamp_ns: u64,
        data: &[u8],
        viewing: bool,
    ) -> Result<(), TelemetryError> {
        let log_ns = match self.latest_ns {
            Some(latest) if stamp_ns < latest => {
                self.late_messages += 1;
                latest
            }
            _ => stamp_ns,
        };
        self.latest_ns = Some(log_ns);
        if !self.statics.is_empty() {
            for (channel_id, data) in std::mem::take(&mut self.statics) {
                self.put_raw(channel_id, 0, log_ns, log_ns, &data, true)?;
            }
        }
        self.put_raw(channel_id, sequence, log_ns, stamp_ns, data, viewing)
    }

    /// Writes one message as it is, then shows it to the tap: every message of the file,
    /// static ones included, is written here, in file order (so the tap sees the log's
    /// messages in the log's order).
    fn put_raw(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_ns: u64,
        publish_ns: u64,
        data: &[u8],
        viewing: bool,
    ) -> Result<(), TelemetryError> {
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        self.chunk_start_ns.get_or_insert(log_ns);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| TelemetryError::from_mcap(&self.path, e))?;
        if let Some(tap) = &self.tap
            && let Some(i) = self.ch.ids.iter().position(|&id| id == channel_id)
        {
            tap.message(&TappedMessage {
                channel: &CHANNELS[i],
                sequence,
                log_time_ns: log_ns,
                data,
                viewing,
            });
        }
        Ok(())
    }

    fn write_statics(
        &mut self,
        statics: &SessionStatics<'_>,
        at_ns: u64,
        buf: &mut Vec<u8>,
    ) -> Result<(), TelemetryError> {
        let mut meta = statics.config_metadata.clone();
        meta.insert("session".into(), statics.session_stamp.into());
        meta.insert("part".into(), statics.part.to_string());
        meta.insert("toml".into(), statics.config_toml.into());
        self.writer
            .write_metadata(&Metadata {
                name: "config".into(),
                metadata: meta,
            })
            .map_err(|e| self.err(e))?;
        if !statics.session_info.is_empty() {
            self.write_metadata(SESSION_METADATA, statics.session_info.clone())?;
        }
        self.attach(
            at_ns,
            "config.toml",
            "application/toml",
            statics.config_toml,
        )?;
        self.attach(at_ns, "lwr4plus.urdf", "application/xml", statics.urdf)?;

        let statics_tf = [
            StampedTransform {
                parent: robot::WORLD_FRAME,
                child: robot::BASE_FRAME,
                transform: Transform::IDENTITY,
            },
            StampedTransform {
                parent: robot::LINK_NAMES[6],
                child: robot::FLANGE_FRAME,
                transform: robot::flange_origin(),
            },
        ];
        // Their stamp is the file's start; their log time that of the file's first message
        // (records queued before the file was opened may be older than its start).
        messages::tf_message(buf, at_ns, &statics_tf);
        self.statics.push((self.ch.tf_static, buf.clone()));
        messages::string(buf, statics.urdf);
        self.statics.push((self.ch.robot_description, buf.clone()));
        messages::string(buf, statics.config_toml);
        self.statics.push((self.ch.config, buf.clone()));
        Ok(())
    }

    pub(crate) fn attach(
        &mut self,
        at_ns: u64,
        name: &str,
        media_type: &str,
        text: &str,
    ) -> Result<(), TelemetryError> {
        self.writer
            .attach(&Attachment {
                log_time: at_ns,
                create_time: at_ns,
                name: name.into(),
                media_type: media_type.into(),
                data: std::borrow::Cow::Borrowed(text.as_bytes()),
            })
            .map_err(|e| self.err(e))
    }

    /// Every channel of one cycle. `view` and `tf` say whether the decimated channels are due.
    pub(crate) fn write_cycle(
        &mut self,
        rec: &CycleRecord,
        view: bool,
        tf: bool,
        buf: &mut Vec<u8>,
    ) -> Result<(), TelemetryError> {
        self.cycled = true;
        let t = rec.stamp_ns;
        // MCAP sequence numbers are u32; the payload carries the full u64 cycle.
        let seq = rec.cycle as u32;
        messages::controller_state(buf, rec);
        self.put_at_rate(self.ch.controller_state, seq, t, buf, view)?;
        let out = &rec.output;
        if view {
            let q = rec.measured_joints();
            let tau = rec.fri.msr_jnt_trq.map(f64::from);
            messages::joint_state(buf, t, &robot::JOINT_NAMES, &q, &[], &tau);
            self.put(self.ch.joint_states, seq, t, buf)?;
            messages::joint_state(
                buf,
                t,
                &robot::JOINT_NAMES,
                &out.joint_position_command,
                &[],
                &[],
            );
            self.put(self.ch.joint_command, seq, t, buf)?;
            messages::wrench_stamped(buf, t, robot::REFERENCE_FRAME, &rec.sensor.wrench);
            self.put(self.ch.wrench, seq, t, buf)?;
            let external = rec.fri.est_ext_jnt_trq.map(f64::from);
            messages::joint_state(buf, t, &robot::JOINT_NAMES, &[], &[], &external);
            self.put(self.ch.kuka_external_torque, seq, t, buf)?;
            // On the wire [Fx Fy Fz Tz Ty Tx] (Z-Y-X, as `friComm.h` orders them); in the
            // message [f; tau].
            let ft = rec.fri.est_ext_tcp_ft.map(f64::from);
            let kuka_wrench = [ft[0], ft[1], ft[2], ft[5], ft[4], ft[3]];
            messages::wrench_stamped(buf, t, robot::FLANGE_FRAME, &kuka_wrench);
            self.put(self.ch.kuka_external_wrench, seq, t, buf)?;
            // A pose the controller has not set yet (all zeros before command mode) is not
            // published: its quaternion (0, 0, 0, 0) is no rotation, and tf2 rejects it.
            for (ch, pose) in [
                (self.ch.pose_measured, &out.x),
                (self.ch.pose_reference, &out.x_r),
                (self.ch.pose_desired, &out.x_d),
            ] {
                if robot::pose_defined(pose) {
                    let pose = Transform::from_vec8(pose);
                    messages::pose_stamped(buf, t, robot::BASE_FRAME, &pose);
                    self.put(ch, seq, t, buf)?;
                }
            }
        }
        if tf {
            let joints = robot::joint_transforms(&rec.measured_joints());
            let mut entries = [StampedTransform {
                parent: robot::BASE_FRAME,
                child: robot::BASE_FRAME,
                transform: Transform::IDENTITY,
            }; 9];
            for (i, joint) in joints.iter().enumerate() {
                entries[i] = StampedTransform {
                    parent: if i == 0 {
                        robot::BASE_FRAME
                    } else {
                        robot::LINK_NAMES[i - 1]
                    },
                    child: robot::LINK_NAMES[i],
                    transform: *joint,
                };
            }
            let mut n = joints.len();
            for (frame, pose) in [
                (robot::REFERENCE_FRAME, &out.x_r),
                (robot::DESIRED_FRAME, &out.x_d),
            ] {
                if robot::pose_defined(pose) {
                    entries[n].child = frame;
                    entries[n].transform = Transform::from_vec8(pose);
                    n += 1;
                }
            }
            messages::tf_message(buf, t, &entries[..n]);
            self.put(self.ch.tf, seq, t, buf)?;
        }
        Ok(())
    }

    /// `/lwr/events` and `/rosout` for one event.
    pub(crate) fn write_event(
        &mut self,
        ev: &Event,
        buf: &mut Vec<u8>,
    ) -> Result<(), TelemetryError> {
        let seq = self.event_seq;
        self.event_seq = self.event_seq.wrapping_add(1);
        if let crate::EventKind::MotionInput(input) = &ev.kind {
            // An input, not news: its own channel, no /rosout line.
            messages::motion_input(buf, ev.stamp_ns, ev.cycle, input);
            return self.put(self.ch.motion_input, seq, ev.stamp_ns, buf);
        }
        messages::event(buf, ev);
        self.put(self.ch.events, seq, ev.stamp_ns, buf)?;
        let text = format!("cycle {}: {}", ev.cycle, ev.kind);
        messages::log(
            buf,
            ev.stamp_ns,
            ev.kind.log_level(),
            "dq_admittance",
            &text,
            "event",
        );
        self.put(self.ch.rosout, seq, ev.stamp_ns, buf)
    }

    /// A `/rosout` line that is not an [`Event`] (writer notices).
    pub(crate) fn write_notice(
        &mut self,
        stamp_ns: u64,
        level: u8,
        text: &str,
        buf: &mut Vec<u8>,
    ) -> Result<(), TelemetryError> {
        let seq = self.event_seq;
        self.event_seq = self.event_seq.wrapping_add(1);
        messages::log(
            buf,
            stamp_ns,
            level,
            "dq_admittance.telemetry",
            text,
            "notice",
        );
        self.put(self.ch.rosout, seq, stamp_ns, buf)
    }

    /// `/lwr/flight_recorder`.
    pub(crate) fn write_flight_recorder<'r>(
        &mut self,
        ev: &Event,
        flags: u32,
        cycles: impl ExactSizeIterator<Item = &'r CycleRecord>,
        buf: &mut Vec<u8>,
    ) -> Result<(), TelemetryError> {
        messages::flight_recorder(buf, ev.stamp_ns, ev.cycle, flags, cycles);
        self.put(self.ch.flight_recorder, ev.cycle as u32, ev.stamp_ns, buf)
    }

    /// A new config on `/lwr/config`.
    pub(crate) fn write_config(
        &mut self,
        at_ns: u64,
        sequence: u32,
        toml: &str,
        buf: &mut Vec<u8>,
    ) -> Result<(), TelemetryError> {
        messages::string(buf, toml);
        self.put(self.ch.config, sequence, at_ns, buf)
    }

    /// A metadata record (finishes the open chunk).
    pub(crate) fn write_metadata(
        &mut self,
        name: &str,
        map: BTreeMap<String, String>,
    ) -> Result<(), TelemetryError> {
        self.chunk_start_ns = None;
        self.writer
            .write_metadata(&Metadata {
                name: name.into(),
                metadata: map,
            })
            .map_err(|e| self.err(e))
    }

    /// Log time at which the open chunk received its first message.
    pub(crate) fn chunk_start_ns(&self) -> Option<u64> {
        self.chunk_start_ns
    }

    /// Closes the open chunk and hands everything to the OS (a `kill -9` after this loses
    /// nothing written so far).
    pub(crate) fn flush(&mut self) -> Result<(), TelemetryError> {
        self.chunk_start_ns = None;
        self.writer.flush().map_err(|e| self.err(e))
    }

    /// Writes the summary and footer, then flushes.
    pub(crate) fn finish(mut self) -> Result<PathBuf, TelemetryError> {
        self.writer.finish().map_err(|e| self.err(e))?;
        let mut sink = self.writer.into_inner();
        sink.flush()
            .map_err(|e| TelemetryError::from_io(&self.path, e))?;
        Ok(self.path)
    }
}

fn register_channels<W: Write + Seek>(w: &mut Writer<W>) -> Result<Channels, mcap::McapError> {
    let none = BTreeMap::new();
    let mut latched = BTreeMap::new();
    latched.insert("offered_qos_profiles".to_owned(), LATCHED_QOS.to_owned());
    let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
    let mut ids = [0u16; CHANNELS.len()];
    for (id, spec) in ids.iter_mut().zip(&CHANNELS) {
        let schema_id = match schema_ids.get(spec.schema_name) {
            Some(&id) => id,
            None => {
                let text = spec.schema_definition();
                let id = w.add_schema(spec.schema_name, SCHEMA_ENCODING, text.as_bytes())?;
                schema_ids.insert(spec.schema_name, id);
                id
            }
        };
        let meta = if spec.latched { &latched } else { &none };
        *id = w.add_channel(schema_id, spec.topic, MESSAGE_ENCODING, meta)?;
    }
    // In the order of `CHANNELS` (a test checks the topics).
    let [
        joint_states,
        joint_command,
        wrench,
        kuka_external_torque,
        kuka_external_wrench,
        pose_measured,
        pose_reference,
        pose_desired,
        controller_state,
        events,
        motion_input,
        flight_recorder,
        config,
        tf,
        tf_static,
        robot_description,
        rosout,
    ] = ids;
    Ok(Channels {
        ids,
        joint_states,
        joint_command,
        wrench,
        kuka_external_torque,
        kuka_external_wrench,
        pose_measured,
        pose_reference,
        pose_desired,
        controller_state,
        events,
        motion_input,
        flight_recorder,
        config,
        tf,
        tf_static,
        robot_description,
        rosout,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_slots_follow_the_table() {
        let topics = [
            schemas::TOPIC_JOINT_STATES,
            schemas::TOPIC_JOINT_COMMAND,
            schemas::TOPIC_WRENCH,
            schemas::TOPIC_KUKA_EXTERNAL_TORQUE,
            schemas::TOPIC_KUKA_EXTERNAL_WRENCH,
            schemas::TOPIC_POSE_MEASURED,
            schemas::TOPIC_POSE_REFERENCE,
            schemas::TOPIC_POSE_DESIRED,
            schemas::TOPIC_CONTROLLER_STATE,
            schemas::TOPIC_EVENTS,
            schemas::TOPIC_MOTION_INPUT,
            schemas::TOPIC_FLIGHT_RECORDER,
            schemas::TOPIC_CONFIG,
            schemas::TOPIC_TF,
            schemas::TOPIC_TF_STATIC,
            schemas::TOPIC_ROBOT_DESCRIPTION,
            schemas::TOPIC_ROSOUT,
        ];
        let table: Vec<&str> = CHANNELS.iter().map(|c| c.topic).collect();
        assert_eq!(table, topics);
        for c in &CHANNELS {
            assert!(!c.schema_definition().is_empty(), "{}", c.topic);
        }
    }
}
