//! SCHED_FIFO for the cycle and receive threads (real-time mode), through the safe
//! `thread-priority` wrapper. Failure is not fatal: the caller warns and carries on.

use thread_priority::{
    RealtimeThreadSchedulePolicy, ScheduleParams, ThreadPriority, ThreadSchedulePolicy,
    set_thread_priority_and_policy, thread_native_id,
};

/// Puts the calling thread under SCHED_FIFO at `priority` (1..=99).
///
/// # Errors
/// The OS refusal as text (typically EPERM without CAP_SYS_NICE / RLIMIT_RTPRIO).
pub fn set_fifo(priority: u8) -> Result<(), String> {
    let params = ScheduleParams {
        sched_priority: i32::from(priority),
    };
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::from_posix(params),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| format!("{e:?}"))
}
