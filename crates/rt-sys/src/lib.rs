//! The operating-system calls that real-time operation needs and `std` does not offer, for
//! both of the project's binaries (the daemon and the emulator), Linux only:
//!
//! - scheduling: SCHED_FIFO and SCHED_IDLE for the calling thread, CPU affinity,
//!   `mlockall` ([`set_fifo`], [`set_sched_idle`], [`set_affinity`], [`lock_memory`]);
//! - receiving: kernel receive timestamps (`SO_TIMESTAMPNS`), one datagram with its stamp
//!   ([`recv_timestamped`]), many without blocking in one `recvmmsg` ([`RecvBatch`]), a
//!   readiness wait with a nanosecond timeout ([`wait_readable`]);
//! - the clocks ([`clock`]): the wall clock the kernel stamps with ([`realtime_ns`]), the
//!   monotonic clock, and the session clock everything that measures time reads
//!   ([`session_ns`]: the wall clock at start, advanced by the monotonic clock);
//! - a TCP port bound now and listened on later, refusing connections meanwhile
//!   ([`UnlistenedTcp`]).
//!
//! Built on `nix` rather than `rustix`: `nix` wraps every call here but one (it has
//! `SO_TIMESTAMPNS` with its control message, `recvmmsg`, `ppoll`, `sched_setaffinity`,
//! `mlockall`, `clock_gettime`), while `rustix` lacks `recvmmsg`, the timestamp control
//! message and a scheduling-policy call. The one call neither wraps, `pthread_setschedparam`,
//! is the crate's one `unsafe` call; its only other `unsafe` is the `Send` impl of the
//! `recvmmsg` headers inside [`RecvBatch`] (raw pointers into its own buffers).
//!
//! Nothing on the receive path allocates: [`RecvBatch`] allocates its buffers once, in
//! [`RecvBatch::new`], and the errors are `Copy`.

pub mod clock;
mod recv;
mod tcp;

use nix::sched::CpuSet;
use nix::sys::mman::{MlockAllFlags, mlockall};
use nix::unistd::Pid;

pub use clock::{monotonic_ns, realtime_ns, session_ns, session_of_kernel_stamp, wall_offset_ns};
/// The error numbers in [`Error::Os`].
pub use nix::errno::Errno;
pub use recv::{RecvBatch, enable_timestamps, recv_timestamped, wait_readable};
pub use tcp::UnlistenedTcp;

/// What failed, and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// A system call returned an error.
    #[error("{call}: {errno}")]
    Os {
        /// The call (`"recvmsg"`, `"mlockall"`, ...).
        call: &'static str,
        /// Its error number.
        errno: Errno,
    },
    /// A CPU index the kernel's CPU set cannot hold.
    #[error("CPU {cpu} is beyond the {max} CPUs a CPU set holds")]
    CpuOutOfRange {
        /// The index asked for.
        cpu: usize,
        /// The set's size.
        max: usize,
    },
    /// A datagram whose source is neither IPv4 nor IPv6.
    #[error("{call}: the source address is neither IPv4 nor IPv6")]
    UnknownFamily {
        /// The receive call.
        call: &'static str,
    },
}

impl Error {
    /// The error number of a failed call (`None` for the other kinds).
    pub const fn errno(&self) -> Option<Errno> {
        match self {
            Self::Os { errno, .. } => Some(*errno),
            Self::CpuOutOfRange { .. } | Self::UnknownFamily { .. } => None,
        }
    }

    /// True when a receive ended for its timeout (`SO_RCVTIMEO` or a non-blocking socket
    /// with nothing waiting), not for a fault.
    pub fn is_timeout(&self) -> bool {
        matches!(self.errno(), Some(Errno::EAGAIN | Errno::ETIMEDOUT))
    }

    pub(crate) fn os(call: &'static str) -> impl Fn(Errno) -> Self {
        move |errno| Self::Os { call, errno }
    }
}

impl From<Error> for std::io::Error {
    fn from(e: Error) -> Self {
        match e {
            Error::Os { errno, .. } => Self::from(errno),
            Error::CpuOutOfRange { .. } => Self::new(std::io::ErrorKind::InvalidInput, e),
            Error::UnknownFamily { .. } => Self::new(std::io::ErrorKind::InvalidData, e),
        }
    }
}

/// Seconds and nanoseconds as ns, negative parts as 0, saturating.
pub(crate) fn timespec_ns(sec: i64, nsec: i64) -> u64 {
    (sec.max(0) as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(nsec.max(0) as u64)
}

/// SCHED_FIFO at `priority` (1..=99) for the calling thread.
///
/// # Errors
/// [`Error::Os`]: typically `EPERM` without CAP_SYS_NICE or an RLIMIT_RTPRIO that allows it,
/// `EINVAL` for a priority out of range.
pub fn set_fifo(priority: i32) -> Result<(), Error> {
    set_policy(libc::SCHED_FIFO, priority)
}

/// SCHED_IDLE (below every nice level; needs no privilege) for the calling thread.
///
/// # Errors
/// [`Error::Os`] if the kernel refuses.
pub fn set_sched_idle() -> Result<(), Error> {
    set_policy(libc::SCHED_IDLE, 0)
}

/// `pthread_setschedparam` on the calling thread. Neither `nix` nor `std` wraps a scheduling
/// policy call, hence the one `unsafe` block of the crate.
#[allow(unsafe_code)]
fn set_policy(policy: libc::c_int, priority: i32) -> Result<(), Error> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self() is the calling thread, alive for the call; `param` is a valid
    // sched_param the call only reads.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), policy, &raw const param) };
    if rc == 0 {
        Ok(())
    } else {
        // pthread functions return the error number instead of setting errno.
        Err(Error::Os {
            call: "pthread_setschedparam",
            errno: Errno::from_raw(rc),
        })
    }
}

/// Pins the calling thread to CPU `cpu` (0-based).
///
/// # Errors
/// [`Error::CpuOutOfRange`] beyond the CPU set's size; [`Error::Os`] (`EINVAL`) for a CPU
/// that does not exist or is not allowed.
pub fn set_affinity(cpu: usize) -> Result<(), Error> {
    let mut set = CpuSet::new();
    set.set(cpu).map_err(|_| Error::CpuOutOfRange {
        cpu,
        max: CpuSet::count(),
    })?;
    // Pid 0: the calling thread (Linux schedules threads, not processes).
    nix::sched::sched_setaffinity(Pid::from_raw(0), &set).map_err(Error::os("sched_setaffinity"))
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`: every page of the process, present and future,
/// stays in memory (no page fault on the RT path).
///
/// # Errors
/// [`Error::Os`]: `EPERM` without CAP_IPC_LOCK, `ENOMEM` beyond RLIMIT_MEMLOCK.
pub fn lock_memory() -> Result<(), Error> {
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(Error::os("mlockall"))
}

/// Keeps glibc's allocator to one arena for the whole process (`mallopt(M_ARENA_MAX, 1)`).
/// Call it first thing, before any thread allocates.
///
/// Why: by default every thread that allocates gets its own arena, reserved 64 MiB at a
/// time. Under `mlockall` each becomes locked memory (hundreds of MB of VmLck) and the first
/// allocation of a thread late in a session adds resident memory then. The service's RT
/// thread does not allocate, so the threads that share the one arena (side, calibration
/// reader) never contend with the loop.
///
/// # Errors
/// [`Error::Os`] (`EINVAL`) when the C library refuses the setting.
#[allow(unsafe_code)]
pub fn single_allocator_arena() -> Result<(), Error> {
    // SAFETY: mallopt only sets a tuning parameter of the allocator; it takes two integers,
    // touches no memory of ours and is safe to call from any thread.
    let ok = unsafe { libc::mallopt(libc::M_ARENA_MAX, 1) };
    if ok == 1 {
        Ok(())
    } else {
        Err(Error::Os {
            call: "mallopt(M_ARENA_MAX)",
            errno: Errno::EINVAL,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_arena_is_accepted() {
        assert_eq!(single_allocator_arena(), Ok(()));
        // Allocation still works after it, from another thread too.
        let v = std::thread::spawn(|| vec![1u8; 1 << 20]).join().unwrap();
        assert_eq!(v.len(), 1 << 20);
    }

    /// The calling thread's scheduling policy, from /proc (field 41 of `stat`).
    fn own_policy() -> i32 {
        let stat = std::fs::read_to_string("/proc/thread-self/stat").expect("procfs");
        let after_comm = &stat[stat.rfind(')').expect("comm") + 2..];
        after_comm
            .split(' ')
            .nth(38)
            .expect("policy field")
            .parse()
            .expect("a number")
    }

    #[test]
    fn timespec_parts_saturate() {
        assert_eq!(timespec_ns(2, 5), 2_000_000_005);
        assert_eq!(timespec_ns(-1, -1), 0);
        assert_eq!(timespec_ns(i64::MAX, 0), u64::MAX);
    }

    #[test]
    fn sched_idle_needs_no_privilege() {
        std::thread::spawn(|| {
            set_sched_idle().expect("SCHED_IDLE is allowed to anyone");
            assert_eq!(own_policy(), libc::SCHED_IDLE);
        })
        .join()
        .expect("thread");
    }

    #[test]
    fn sched_fifo_is_granted_or_refused_with_eperm() {
        std::thread::spawn(|| match set_fifo(1) {
            Ok(()) => assert_eq!(own_policy(), libc::SCHED_FIFO),
            Err(e) => {
                assert_eq!(e.errno(), Some(Errno::EPERM), "{e}");
                assert_eq!(own_policy(), libc::SCHED_OTHER);
            }
        })
        .join()
        .expect("thread");
    }

    #[test]
    fn a_priority_out_of_range_is_einval() {
        let e = std::thread::spawn(|| set_fifo(1000))
            .join()
            .expect("thread")
            .expect_err("priority 1000 does not exist");
        assert_eq!(
            e,
            Error::Os {
                call: "pthread_setschedparam",
                errno: Errno::EINVAL
            }
        );
    }

    #[test]
    fn affinity_to_a_cpu_we_run_on_succeeds() {
        let allowed = nix::sched::sched_getaffinity(Pid::from_raw(0)).expect("affinity");
        let cpu = (0..CpuSet::count())
            .find(|&c| allowed.is_set(c).unwrap_or(false))
            .expect("some CPU is allowed");
        std::thread::spawn(move || {
            set_affinity(cpu).expect("an allowed CPU");
            let now = nix::sched::sched_getaffinity(Pid::from_raw(0)).expect("affinity");
            let set: Vec<usize> = (0..CpuSet::count())
                .filter(|&c| now.is_set(c).unwrap_or(false))
                .collect();
            assert_eq!(set, [cpu]);
        })
        .join()
        .expect("thread");
    }

    #[test]
    fn affinity_beyond_the_set_is_out_of_range() {
        let max = CpuSet::count();
        assert_eq!(
            set_affinity(max),
            Err(Error::CpuOutOfRange { cpu: max, max })
        );
        // In the set but not a CPU of this machine: the kernel refuses.
        let e = set_affinity(max - 1).expect_err("no machine here has that many CPUs");
        assert_eq!(e.errno(), Some(Errno::EINVAL));
    }

    /// Locks this test process's memory for the rest of its (short) life, which harms no
    /// other test; unprivileged, the refusal must be the documented one.
    #[test]
    fn lock_memory_locks_or_is_refused_for_privilege() {
        let locked_kb = || -> u64 {
            let status = std::fs::read_to_string("/proc/self/status").expect("procfs");
            status
                .lines()
                .find_map(|l| l.strip_prefix("VmLck:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
                .expect("VmLck")
        };
        match lock_memory() {
            Ok(()) => assert!(locked_kb() > 0),
            Err(e) => {
                assert!(
                    matches!(e.errno(), Some(Errno::EPERM | Errno::ENOMEM)),
                    "{e}"
                );
                assert_eq!(locked_kb(), 0);
            }
        }
    }

    #[test]
    fn errors_name_the_call() {
        let e = Error::Os {
            call: "mlockall",
            errno: Errno::EPERM,
        };
        assert!(e.to_string().starts_with("mlockall: EPERM"), "{e}");
        assert_eq!(std::io::Error::from(e).raw_os_error(), Some(libc::EPERM));
        assert!(
            Error::Os {
                call: "recvmsg",
                errno: Errno::EAGAIN
            }
            .is_timeout()
        );
        assert!(!e.is_timeout());
    }
}
