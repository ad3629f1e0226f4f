//! The clocks: `CLOCK_REALTIME` (the wall clock the kernel stamps datagrams with),
//! `CLOCK_MONOTONIC`, and the session clock both binaries measure time and stamp logs with.
//!
//! The wall clock can step: chrony or NTP setting it after boot, an operator's `date -s`, a
//! process run under a faked clock. A step taken for elapsed time becomes a latency of an
//! hour, an age of zero, a timeout that never ends or one that fires at once. So everything
//! that measures time reads [`session_ns`]: ns on the wall clock's scale, anchored to the
//! wall clock once per process (at the first call) and from then on advanced by
//! `CLOCK_MONOTONIC`, which never steps (NTP slews it, as it slews the wall clock, so the two
//! agree to the slew between steps). Log stamps are session time too, so they never jump
//! inside a session; [`wall_offset_ns`] tells how far the wall clock has moved from it, which
//! is how a step is seen.

use std::sync::OnceLock;

use nix::time::{ClockId, clock_gettime};

use crate::timespec_ns;

/// `(wall clock, monotonic clock)` at the anchor, ns.
static ANCHOR: OnceLock<(u64, u64)> = OnceLock::new();

/// A kernel receive stamp older than this (or newer than the wall clock's now) cannot be the
/// datagram's arrival: the wall clock stepped between the arrival and the read, or the
/// process runs under a faked wall clock. Such a datagram is taken as received now. Longer
/// than any stall a process survives with its peer still sending (a 3 s `SIGSTOP` leaves
/// datagrams 3 s old in the queue, and those are real ages).
pub const MAX_STAMP_AGE_NS: u64 = 30_000_000_000;

/// `CLOCK_REALTIME`, ns since the epoch: the clock `SO_TIMESTAMPNS` stamps with. 0 in the
/// (impossible on Linux) case that the clock cannot be read. Not for measuring time: see
/// [`session_ns`].
pub fn realtime_ns() -> u64 {
    clock_gettime(ClockId::CLOCK_REALTIME).map_or(0, |ts| timespec_ns(ts.tv_sec(), ts.tv_nsec()))
}

/// `CLOCK_MONOTONIC`, ns since an unspecified start (boot); never steps.
pub fn monotonic_ns() -> u64 {
    clock_gettime(ClockId::CLOCK_MONOTONIC).map_or(0, |ts| timespec_ns(ts.tv_sec(), ts.tv_nsec()))
}

fn anchor() -> (u64, u64) {
    *ANCHOR.get_or_init(|| (realtime_ns(), monotonic_ns()))
}

/// The session clock, ns since the epoch: the wall clock at this process's first call, plus
/// the monotonic time since. For every deadline, latency, age, timeout and log stamp. Call it
/// once before the real-time loop starts (the first call takes the anchor; later ones are
/// two loads and one `clock_gettime`, no allocation).
pub fn session_ns() -> u64 {
    let (wall0, mono0) = anchor();
    wall0.saturating_add(monotonic_ns().saturating_sub(mono0))
}

/// How far the wall clock is from the session clock now, ns (positive: the wall clock is
/// ahead). Constant but for NTP's slew (well under 1 ms a second) until the wall clock steps.
pub fn wall_offset_ns() -> i64 {
    let session = session_ns();
    let wall = realtime_ns();
    if wall >= session {
        i64::try_from(wall - session).unwrap_or(i64::MAX)
    } else {
        i64::try_from(session - wall).map_or(i64::MIN, |d| -d)
    }
}

/// A kernel receive stamp (`CLOCK_REALTIME`, ns) as session time: now on the session clock
/// minus the datagram's age on the wall clock. An age that cannot be true (a stamp in the
/// future, or older than [`MAX_STAMP_AGE_NS`]: the wall clock stepped meanwhile) counts as 0.
pub fn session_of_kernel_stamp(kernel_ns: u64) -> u64 {
    let (now_session, now_wall) = (session_ns(), realtime_ns());
    let age = now_wall
        .checked_sub(kernel_ns)
        .filter(|age| *age <= MAX_STAMP_AGE_NS)
        .unwrap_or(0);
    now_session.saturating_sub(age)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realtime_ns_is_the_wall_clock() {
        let std_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        assert!(realtime_ns().abs_diff(std_ns) < 1_000_000_000);
    }

    #[test]
    fn the_session_clock_starts_on_the_wall_clock_and_never_goes_back() {
        let first = session_ns();
        assert!(first.abs_diff(realtime_ns()) < 1_000_000_000);
        let mut last = first;
        for _ in 0..10_000 {
            let now = session_ns();
            assert!(now >= last, "{now} after {last}");
            last = now;
        }
        assert!(wall_offset_ns().abs() < 1_000_000_000);
    }

    #[test]
    fn a_kernel_stamp_keeps_its_age_and_an_impossible_one_counts_as_now() {
        let wall = realtime_ns();
        let before = session_ns();
        // 20 ms old: 20 ms before now on the session clock.
        let s = session_of_kernel_stamp(wall.saturating_sub(20_000_000));
        assert!(s <= before.saturating_sub(19_000_000), "{s} vs {before}");
        // An hour in the future (the wall clock stepped back) or older than the bound (it
        // stepped forward): now.
        for stamp in [
            wall + 3_600_000_000_000,
            wall.saturating_sub(2 * MAX_STAMP_AGE_NS),
        ] {
            let s = session_of_kernel_stamp(stamp);
            assert!(s >= before, "{s} is before {before}");
        }
    }
}
