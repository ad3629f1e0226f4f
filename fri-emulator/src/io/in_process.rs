//! The emulator on a thread of the calling process (a test rig, `dq-lab demo`), started
//! before its remote is known: it binds and serves first, and cycles once told the remote.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{RecvTimeoutError, Sender, bounded};

use super::{Bound, RunSettings, run_reporting};
use crate::report::Report;

/// How long [`InProcess::start`] waits for the sockets to be bound.
const START_TIMEOUT: Duration = Duration::from_secs(30);
/// How often the waiting thread looks at the stop flag.
const STOP_POLL: Duration = Duration::from_millis(20);

/// An emulator running on a thread of this process.
#[derive(Debug)]
pub struct InProcess {
    stop: Arc<AtomicBool>,
    remote: Option<Sender<SocketAddr>>,
    thread: Option<JoinHandle<anyhow::Result<Report>>>,
}

impl InProcess {
    /// Starts the emulator and returns once its sockets are bound and its web server runs,
    /// with the addresses it bound. It sends nothing until [`Self::connect`] names the remote
    /// (`network.remote` of `settings` is not used).
    ///
    /// # Errors
    /// Spawning the thread failed, or the run ended before it was ready (binding failed).
    pub fn start(settings: RunSettings) -> anyhow::Result<(InProcess, Bound)> {
        let stop = Arc::new(AtomicBool::new(false));
        let (bound_tx, bound_rx) = bounded::<Bound>(1);
        let (remote_tx, remote_rx) = bounded::<SocketAddr>(1);
        let thread = std::thread::Builder::new().name("emulator".into()).spawn({
            let stop = stop.clone();
            move || {
                let waiting = stop.clone();
                run_reporting(settings, stop, move |bound| {
                    let _ = bound_tx.send(bound);
                    // Bounded by the stop flag and by the handle: dropping it ends the wait.
                    loop {
                        if waiting.load(Ordering::Relaxed) {
                            anyhow::bail!("stopped before the remote was given");
                        }
                        match remote_rx.recv_timeout(STOP_POLL) {
                            Ok(remote) => return Ok(Some(remote)),
                            Err(RecvTimeoutError::Timeout) => {}
                            Err(RecvTimeoutError::Disconnected) => {
                                anyhow::bail!("the handle went before the remote was given")
                            }
                        }
                    }
                })
            }
        })?;
        let mut emulator = InProcess {
            stop,
            remote: Some(remote_tx),
            thread: Some(thread),
        };
        match bound_rx.recv_timeout(START_TIMEOUT) {
            Ok(bound) => Ok((emulator, bound)),
            Err(_) => match emulator.stop() {
                Some(Err(e)) => Err(e.context("the emulator did not start")),
                _ => anyhow::bail!("the emulator did not start within {START_TIMEOUT:?}"),
            },
        }
    }

    /// Names the remote (the daemon's bound FRI address): the first cycle follows at once.
    /// Only the first call counts.
    pub fn connect(&mut self, remote: SocketAddr) {
        if let Some(tx) = self.remote.take() {
            let _ = tx.send(remote);
        }
    }

    /// The emulator still runs (its scenario or duration has not ended).
    pub fn running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops it (if still running) and returns how its run ended (`None`: stopped before).
    pub fn stop(&mut self) -> Option<anyhow::Result<Report>> {
        self.stop.store(true, Ordering::Relaxed);
        let thread = self.thread.take()?;
        Some(
            thread
                .join()
                .unwrap_or_else(|_| Err(anyhow::anyhow!("the emulator thread panicked"))),
        )
    }
}

impl Drop for InProcess {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}
