//! `realtime.idle_poll`: keeps the RT CPU from halting between cycles.
//!
//! A CPU that halts when idle returns slowly and cold: on bare metal a deep C-state flushes
//! its caches; in a VM without a cpuidle driver (no haltpoll) the halt leaves the vCPU to the
//! host, which runs other work on the core and reschedules the vCPU only when the next
//! interrupt arrives. Both cost the next cycle up to tens of microseconds (docs/performance.md,
//! "Idle polling"). The kernel's answers are `idle=poll` or `cpuidle-haltpoll`, boot options;
//! this is the same from user space: a thread pinned to the RT CPU under `SCHED_IDLE`, the
//! lowest class there is, spinning. Every other thread on that CPU preempts it at once, so it
//! only fills time the CPU would spend halted. Price: the CPU shows 100 % busy and draws the
//! power of a busy core.

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

/// The spinning thread; stopped and joined on drop.
#[derive(Debug)]
pub struct IdlePoller {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl IdlePoller {
    /// Starts the poller on `cpu`. It spins only once it runs under `SCHED_IDLE` on that CPU;
    /// if either setting is refused it ends without spinning and the error is returned (a
    /// poller at normal priority would take CPU time from real work).
    ///
    /// # Errors
    /// Spawning the thread, pinning it to `cpu` or setting `SCHED_IDLE` failed.
    pub fn start(cpu: usize) -> io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let (setup_tx, setup_rx) = crossbeam_channel::bounded::<io::Result<()>>(1);
        let thread_stop = stop.clone();
        let thread = std::thread::Builder::new()
            .name("dq-idle-poll".into())
            .spawn(move || {
                let setup = super::sys::set_affinity(cpu)
                    .and_then(|()| super::sys::set_sched_idle())
                    .map_err(io::Error::from);
                let ok = setup.is_ok();
                let _ = setup_tx.send(setup);
                if !ok {
                    return;
                }
                while !thread_stop.load(Ordering::Relaxed) {
                    std::hint::spin_loop();
                }
            })?;
        let setup = setup_rx
            .recv()
            .unwrap_or_else(|_| Err(io::Error::other("the idle poller ended during setup")));
        let mut poller = Self {
            stop,
            thread: Some(thread),
        };
        match setup {
            Ok(()) => Ok(poller),
            Err(e) => {
                poller.join();
                Err(e)
            }
        }
    }

    fn join(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for IdlePoller {
    fn drop(&mut self) {
        self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_under_sched_idle_and_stops_on_drop() {
        let poller = IdlePoller::start(0).expect("SCHED_IDLE needs no privilege");
        let tid = {
            // The poller's thread is the only one named so in this process.
            let mut found = None;
            for entry in std::fs::read_dir("/proc/self/task").expect("procfs") {
                let path = entry.expect("task").path();
                let name = std::fs::read_to_string(path.join("comm")).unwrap_or_default();
                if name.trim() == "dq-idle-poll" {
                    found = Some(path);
                }
            }
            found.expect("the poller thread runs")
        };
        // /proc/<pid>/task/<tid>/stat: the policy is field 41, the 39th after the comm.
        let stat = std::fs::read_to_string(tid.join("stat")).expect("stat");
        let after_comm = &stat[stat.rfind(')').expect("comm") + 2..];
        let policy = after_comm.split(' ').nth(38).expect("policy field");
        assert_eq!(policy, libc::SCHED_IDLE.to_string());
        drop(poller);
        // The join returns once the thread has exited; the kernel drops its /proc entry a
        // moment later (on one busy CPU, not at once), so wait for that, bounded.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while tid.exists() && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(!tid.exists(), "the poller thread ended");
    }

    #[test]
    fn a_cpu_that_does_not_exist_is_an_error() {
        assert!(IdlePoller::start(libc::CPU_SETSIZE as usize - 1).is_err());
    }
}
