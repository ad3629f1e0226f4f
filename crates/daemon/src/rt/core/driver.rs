//! The sequence of one cycle, written once: what the RT thread runs on every measurement and
//! what `replay --verify` runs on every logged one. The world enters through [`CycleIo`]:
//! the newest sensor record (read when the sequence needs it: before the command on
//! arrival, after the send when the command was prepared ahead), the send of the answer, and
//! a clock for the cycle's timings. The RT thread's implementation reads its sockets and
//! `clock_gettime`; replay's ([`LoggedIo`]) gives the logged record, sends nothing and has no
//! clock. So `replay --verify` checks the code that moved the arm, by construction.

use netft::RdtRecord;

use super::ahead::Arrival;
use super::{CycleCore, CycleOutcome};
use crate::config::AnswerMode;

/// What a cycle needs from outside the core.
pub trait CycleIo {
    /// The newest sensor record since the last cycle (`None`: none arrived) and the records
    /// lost so far, read now. `after_send_ns`: `None` when read on the measurement's arrival
    /// (the IO's own receive time of it stands for now), else the time of the send, from
    /// [`Self::now_ns`]. (The core's stamp of the measurement is the log's time, simulated
    /// time in lockstep: never the sensor link's clock.)
    fn newest_sample(&mut self, after_send_ns: Option<u64>) -> (Option<RdtRecord>, u64);
    /// The records lost so far, without reading the socket.
    fn sensor_lost_total(&mut self) -> u64;
    /// Sends the answer (the first bytes of the caller's buffer).
    fn send(&mut self, answer: &[u8]);
    /// Now, ns (the timings of the record; replay: 0).
    fn now_ns(&mut self) -> u64;
}

/// The cycle's timings, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CycleTimes {
    /// Time in the controller's stage (`on_arrival`) or preparing the next command
    /// (`ahead`).
    pub compute_ns: u64,
    /// When the answer went (or would have).
    pub sent_ns: u64,
}

/// Replay's (and the tests') world: the logged sensor record of the cycle, no socket, no
/// clock.
#[derive(Debug, Clone, Copy)]
pub struct LoggedIo {
    /// The cycle's sensor record as logged.
    pub sample: Option<RdtRecord>,
    /// Records lost so far, as logged.
    pub sensor_lost_total: u64,
}

impl CycleIo for LoggedIo {
    fn newest_sample(&mut self, _after_send_ns: Option<u64>) -> (Option<RdtRecord>, u64) {
        (self.sample, self.sensor_lost_total)
    }

    fn sensor_lost_total(&mut self) -> u64 {
        self.sensor_lost_total
    }

    fn send(&mut self, _answer: &[u8]) {}

    fn now_ns(&mut self) -> u64 {
        0
    }
}

impl CycleCore {
    /// One cycle on the measurement `msr` received at `rx_ns`, in the configured answer
    /// mode, up to and including the send; [`Self::finish_cycle`] follows (off the answer's
    /// path).
    pub fn run_cycle(
        &mut self,
        msr: &fri::Measurement,
        rx_ns: u64,
        io: &mut impl CycleIo,
        tx: &mut [u8],
    ) -> (CycleOutcome, CycleTimes) {
        match self.answer_mode {
            AnswerMode::OnArrival => self.run_on_arrival(msr, rx_ns, io, tx),
            AnswerMode::Ahead => self.run_ahead(msr, rx_ns, io, tx),
        }
    }

    /// A stale or duplicated measurement: no answer, no record.
    fn stale_cycle(&mut self, io: &mut impl CycleIo) -> (CycleOutcome, CycleTimes) {
        let sent_ns = io.now_ns();
        let times = CycleTimes {
            compute_ns: 0,
            sent_ns,
        };
        (self.stale(), times)
    }

    /// `on_arrival`: the sensor, the checks and the controller, then the send.
    fn run_on_arrival(
        &mut self,
        msr: &fri::Measurement,
        rx_ns: u64,
        io: &mut impl CycleIo,
        tx: &mut [u8],
    ) -> (CycleOutcome, CycleTimes) {
        // The measurement's receive time stands for "now" (no clock read before the answer).
        let (sample, sensor_lost_total) = io.newest_sample(None);
        let input = super::CycleInput {
            msr,
            sample,
            sensor_lost_total,
            rx_ns,
        };
        let Some(sensed) = self.sense(&input) else {
            return self.stale_cycle(io);
        };
        let mut compute_ns = 0;
        let command = self.supervise(&sensed.arrived()).then(|| {
            let t0 = io.now_ns();
            let command = self.command(&sensed);
            compute_ns = io.now_ns().saturating_sub(t0);
            command
        });
        let outcome = self.answer(&sensed, command.as_ref(), tx);
        if let Some(n) = outcome.answer {
            io.send(&tx[..n]);
        }
        let sent_ns = io.now_ns();
        (
            outcome,
            CycleTimes {
                compute_ns,
                sent_ns,
            },
        )
    }

    /// `ahead`: the checks on arrival and the send of the prepared command (or, when it
    /// cannot be used, the `on_arrival` cycle); then the sensor and the command for the next
    /// measurement.
    fn run_ahead(
        &mut self,
        msr: &fri::Measurement,
        rx_ns: u64,
        io: &mut impl CycleIo,
        tx: &mut [u8],
    ) -> (CycleOutcome, CycleTimes) {
        // The fallback's outcome (events included) waits here; the prepared answer's is small.
        let mut fallback = None;
        let (answer, answered) = match self.arrive_ahead(msr, rx_ns, tx) {
            Arrival::Stale => return self.stale_cycle(io),
            Arrival::Answered(answered) => (answered.answer, Some(answered)),
            Arrival::OnArrival(arrived) => {
                let (sample, lost) = io.newest_sample(None);
                let sensed = self.sense_sensor(&arrived, sample, lost);
                let command = self.command(&sensed);
                let outcome = self.answer(&sensed, Some(&command), tx);
                fallback = Some(outcome);
                (outcome.answer, None)
            }
        };
        if let Some(n) = answer {
            io.send(&tx[..n]);
        }
        let sent_ns = io.now_ns();
        // A fallback read the sensor before its answer; a record arriving since is the next
        // cycle's, so the sensor is read again only when it is still to be read.
        let (sample, lost) = if answered.is_some() {
            io.newest_sample(Some(sent_ns))
        } else {
            (None, io.sensor_lost_total())
        };
        let (events, _) = self.prepare_next(sample, lost);
        let compute_ns = io.now_ns().saturating_sub(sent_ns);
        let outcome = match (answered, fallback) {
            (Some(answered), _) => answered.outcome(events),
            (None, Some(mut outcome)) => {
                for event in events.iter() {
                    outcome.events.push(*event);
                }
                outcome
            }
            (None, None) => CycleOutcome::default(),
        };
        (
            outcome,
            CycleTimes {
                compute_ns,
                sent_ns,
            },
        )
    }
}
