//! The log's time for the measurements and the shell's events.
//!
//! With `realtime.pacing = "sample_time"` it is the session clock: the kernel's receive
//! stamps. A lockstep simulator runs far faster than the wall clock (30-40 times on this
//! project's machines), so a log stamped with receive times would play that much too fast:
//! in lockstep the log's time is simulated time, the first measurement's receive time plus
//! the sample times the KRC counts since (`sendSeqCount`), and an event of the shell between
//! two measurements is stamped with the last measurement's log time plus the wall time since
//! it. The core takes the log's time as the measurement's stamp, so replay, fed the logged
//! stamps, sees what the live core saw.

/// The log's clock; see the module doc.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LogClock {
    /// Lockstep: simulated time.
    lockstep: bool,
    /// The sample time, ns.
    dt_ns: u64,
    /// The last fresh measurement: its `sendSeqCount`, log time and receive time, ns.
    last: Option<(u16, u64, u64)>,
}

/// A `sendSeqCount` step larger than this is a resync (the KRC restarted, or a long gap):
/// it counts as one sample time.
const MAX_COUNTED_STEP: u16 = 16;

impl LogClock {
    /// The clock for a loop with the sample time `dt_s`, in lockstep or not.
    pub(crate) fn new(lockstep: bool, dt_s: f64) -> Self {
        Self {
            lockstep,
            dt_ns: (dt_s * 1e9).round() as u64,
            last: None,
        }
    }

    /// The log time of a measurement with `sendSeqCount` `seq` received at `rx_ns`.
    pub(crate) fn measurement(&mut self, seq: u16, rx_ns: u64) -> u64 {
        if !self.lockstep {
            return rx_ns;
        }
        let Some((previous, log_ns, _)) = self.last else {
            self.last = Some((seq, rx_ns, rx_ns));
            return rx_ns;
        };
        let step = seq.wrapping_sub(previous);
        if step == 0 || step > u16::MAX / 2 {
            // A copy or an older one (the core takes it as stale): the last time.
            return log_ns;
        }
        // A jump past the counted steps (a resync) counts as one sample time.
        let counted = if step > MAX_COUNTED_STEP { 1 } else { step };
        let log_ns = log_ns + u64::from(counted) * self.dt_ns;
        self.last = Some((seq, log_ns, rx_ns));
        log_ns
    }

    /// The log time of an event the shell raises at `now_ns` (session clock).
    pub(crate) fn event(&self, now_ns: u64) -> u64 {
        match self.last {
            Some((_, log_ns, rx_ns)) if self.lockstep => log_ns + now_ns.saturating_sub(rx_ns),
            _ => now_ns,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_counts_sample_times_and_real_time_keeps_the_receive_stamps() {
        let mut real = LogClock::new(false, 0.005);
        assert_eq!(real.measurement(1, 1_000), 1_000);
        assert_eq!(real.measurement(2, 1_100), 1_100);
        assert_eq!(real.event(1_150), 1_150);

        let t0 = 1_000_000_000;
        let mut sim = LogClock::new(true, 0.005);
        assert_eq!(sim.measurement(7, t0), t0);
        // 150 µs of wall time later, one sample time of simulated time.
        assert_eq!(sim.measurement(8, t0 + 150_000), t0 + 5_000_000);
        // Two lost: three sample times.
        assert_eq!(sim.measurement(11, t0 + 300_000), t0 + 20_000_000);
        // A copy: the last time, nothing advances.
        assert_eq!(sim.measurement(11, t0 + 310_000), t0 + 20_000_000);
        // An event 40 µs of wall time after the last measurement.
        assert_eq!(sim.event(t0 + 340_000), t0 + 20_040_000);
        // A resync far ahead: one sample time; the wrap of the counter is a step of one.
        assert_eq!(sim.measurement(1_011, t0 + 400_000), t0 + 25_000_000);
        let mut wrap = LogClock::new(true, 0.001);
        wrap.measurement(u16::MAX, 0);
        assert_eq!(wrap.measurement(0, 10), 1_000_000);
    }
}
