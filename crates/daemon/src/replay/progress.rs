//! A progress bar on stderr, by bytes read: only when stderr is a terminal, redrawn at most
//! ten times a second, erased before anything else is printed.

use std::io::{IsTerminal as _, Write as _};
use std::time::{Duration, Instant};

/// Least time between two redraws.
const REDRAW: Duration = Duration::from_millis(100);
/// Width of the bar, characters.
const WIDTH: usize = 30;

/// True when stderr is a terminal.
pub(super) fn stderr_is_terminal() -> bool {
    std::io::stderr().is_terminal()
}

/// The bar (inert when not shown).
#[derive(Debug)]
pub(super) struct Progress {
    total: u64,
    done: u64,
    shown: bool,
    drawn: bool,
    last: Option<Instant>,
}

impl Progress {
    /// A bar over `total` bytes; `show = false` draws nothing.
    pub(super) fn new(total: u64, show: bool) -> Self {
        Self {
            total: total.max(1),
            done: 0,
            shown: show,
            drawn: false,
            last: None,
        }
    }

    /// `bytes` more were read.
    pub(super) fn advance(&mut self, bytes: u64) {
        self.done = self.done.saturating_add(bytes).min(self.total);
        if !self.shown || self.last.is_some_and(|t| t.elapsed() < REDRAW) {
            return;
        }
        self.last = Some(Instant::now());
        let fraction = self.done as f64 / self.total as f64;
        let filled = ((fraction * WIDTH as f64) as usize).min(WIDTH);
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\rreplay [{}{}] {:3.0} % of {:.1} MB",
            "#".repeat(filled),
            " ".repeat(WIDTH - filled),
            100.0 * fraction,
            self.total as f64 / 1e6
        );
        let _ = err.flush();
        self.drawn = true;
    }

    /// Erases the bar (before printing results).
    pub(super) fn clear(&mut self) {
        if self.drawn {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r{}\r", " ".repeat(WIDTH + 40));
            let _ = err.flush();
            self.drawn = false;
            self.last = None;
        }
    }
}
