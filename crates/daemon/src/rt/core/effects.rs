//! What the core reports besides the answer: the events of a cycle or a command (a
//! fixed-capacity list, no heap), and its counters and latest values, which the RT shell
//! publishes into the [`Monitor`](crate::rt::Monitor).

use control::safety::Fault;
#[cfg(test)]
use control::safety::FaultKind;
use telemetry::Event;

use crate::rt::monitor::RtState;

/// Events one cycle or one command can raise at most: FRI state and quality, a tare, a
/// fault and the state changes around it come to 6; the rest is margin.
pub const EVENT_CAPACITY: usize = 16;

/// The events of one cycle or command, in the order they happened. `Copy`, no heap.
#[derive(Debug, Clone, Copy)]
pub struct EventList {
    events: [Option<Event>; EVENT_CAPACITY],
    len: usize,
    dropped: u32,
}

impl Default for EventList {
    fn default() -> Self {
        Self {
            events: [None; EVENT_CAPACITY],
            len: 0,
            dropped: 0,
        }
    }
}

impl EventList {
    /// Appends `event`; past [`EVENT_CAPACITY`] it is counted in [`Self::dropped`] instead.
    pub fn push(&mut self, event: Event) {
        match self.events.get_mut(self.len) {
            Some(slot) => {
                *slot = Some(event);
                self.len += 1;
            }
            None => self.dropped = self.dropped.saturating_add(1),
        }
    }

    /// The events, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Event> {
        self.events[..self.len].iter().flatten()
    }

    /// Number of events held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing happened.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Events that did not fit.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}

/// The latched fault as published: the first one latched since the last clear (a later
/// fault while one is latched changes nothing here). A clear zeroes only `bits`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PublishedFault {
    /// [`FaultKind::bit`] (0: none latched).
    pub bits: u32,
    /// Cycle it latched in.
    pub cycle: u64,
    /// The offending value (unit of the check).
    pub value: f64,
    /// The bound it crossed.
    pub limit: f64,
    /// Joint + 1 of a joint fault, 0 otherwise.
    pub joint: u64,
}

impl PublishedFault {
    pub(super) fn of(fault: &Fault) -> Self {
        let joint = fault.kind.joint().map_or(0, |j| u64::from(j) + 1);
        Self {
            bits: fault.kind.bit(),
            cycle: fault.cycle,
            value: fault.value,
            limit: fault.limit,
            joint,
        }
    }
}

/// The core's counters and latest values (the monitor fields the core owns), plain numbers
/// in the core's own state. Units as in [`Monitor`](crate::rt::Monitor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreCounters {
    /// FRI cycle index of the last fresh measurement (the heartbeat; events carry it).
    pub cycle: u64,
    /// Supervisor state.
    pub state: RtState,
    /// `intf.timestamp` of the last fresh measurement, s, KRC clock.
    pub krc_time_s: f64,
    /// `intf.state` of the last fresh measurement.
    pub fri_state: u16,
    /// `intf.quality` of the last fresh measurement.
    pub fri_quality: u16,
    /// Cycles in command mode.
    pub command_cycles: u64,
    /// The latched fault.
    pub fault: PublishedFault,
    /// Faults latched since start.
    pub faults_total: u64,
    /// Measurements lost (gaps in `sendSeqCount`).
    pub lost_measurements: u64,
    /// Duplicated or reordered measurements (the session's count).
    pub stale_measurements: u64,
    /// Single measurements far off the stream (the session's count).
    pub stray_measurements: u64,
    /// Far `sendSeqCount` jumps the stream continued from (the session's count).
    pub fri_resyncs: u64,
    /// Cycles without a new RDT record (the conditioner's count).
    pub sensor_held_cycles: u64,
    /// Gain sets applied.
    pub gain_updates: u64,
    /// A gain ramp is in progress.
    pub ramping: bool,
    /// Tares completed.
    pub tares: u64,
    /// Cycles answered with a command prepared ahead.
    pub answered_ahead: u64,
    /// Translation of x from x_d, base frame, m (zero until x_d is known).
    pub displacement_m: [f64; 3],
    /// Rotation angle of x from x_d, rad.
    pub rotation_rad: f64,
    /// Conditioned force in the base frame, N.
    pub force_n: [f64; 3],
    /// Largest |p - p_d| seen in command mode, m.
    pub max_displacement_m: f64,
    /// |F| when the largest displacement was seen, N.
    pub force_at_max_n: f64,
    /// Largest joint command step between two cycles, rad.
    pub max_command_step_rad: f64,
    /// The moving desired pose.
    pub motion: super::MotionCounters,
}

impl Default for CoreCounters {
    fn default() -> Self {
        Self {
            cycle: 0,
            state: RtState::Starting,
            krc_time_s: 0.0,
            fri_state: 0,
            fri_quality: 0,
            command_cycles: 0,
            fault: PublishedFault::default(),
            faults_total: 0,
            lost_measurements: 0,
            stale_measurements: 0,
            stray_measurements: 0,
            fri_resyncs: 0,
            sensor_held_cycles: 0,
            gain_updates: 0,
            ramping: false,
            tares: 0,
            answered_ahead: 0,
            displacement_m: [0.0; 3],
            rotation_rad: 0.0,
            force_n: [0.0; 3],
            max_displacement_m: 0.0,
            force_at_max_n: 0.0,
            max_command_step_rad: 0.0,
            motion: super::MotionCounters::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use telemetry::EventKind;

    use super::*;

    fn event(cycle: u64) -> Event {
        Event {
            stamp_ns: cycle * 10,
            cycle,
            kind: EventKind::ClearFaultRequested {
                after_cycles: cycle,
            },
        }
    }

    #[test]
    fn an_event_list_keeps_order_and_counts_what_does_not_fit() {
        let mut list = EventList::default();
        assert!(list.is_empty());
        let n = EVENT_CAPACITY as u64 + 3;
        for c in 0..n {
            list.push(event(c));
        }
        assert_eq!(list.len(), EVENT_CAPACITY);
        assert_eq!(list.dropped(), 3);
        let cycles: Vec<u64> = list.iter().map(|e| e.cycle).collect();
        let expected: Vec<u64> = (0..EVENT_CAPACITY as u64).collect();
        assert_eq!(cycles, expected);
    }

    #[test]
    fn a_joint_fault_is_published_with_its_joint_plus_one() {
        let fault = Fault {
            kind: FaultKind::JointVelocity(3),
            cycle: 42,
            value: 0.3,
            limit: 0.2,
        };
        let p = PublishedFault::of(&fault);
        assert_eq!(p.bits, FaultKind::JointVelocity(3).bit());
        assert_eq!((p.cycle, p.joint), (42, 4));
        let other = Fault {
            kind: FaultKind::SensorStale,
            ..fault
        };
        assert_eq!(PublishedFault::of(&other).joint, 0);
    }
}
