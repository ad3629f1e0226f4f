//! The command line's results on stdout. Every print returns an `io::Result`; a closed stdout
//! (`dq-admittance status | head -1`: EPIPE, as Rust ignores SIGPIPE) is remembered, and the
//! command then ends quietly with exit 0 ([`exit_after`], [`closed`]): the reader has what
//! it wanted.

use std::io::{self, Write};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once a write to stdout found the reading end gone.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Exit status for an output that could not be written (other than a closed stdout).
pub const EXIT_IO: u8 = 1;

/// Whether stdout's reader has gone (a write through [`Stdout`] got EPIPE).
pub fn closed() -> bool {
    CLOSED.load(Ordering::Relaxed)
}

/// Stdout for results: `std::io::stdout()` whose EPIPE is remembered for [`closed`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Stdout;

fn note<T>(result: io::Result<T>) -> io::Result<T> {
    if let Err(e) = &result
        && e.kind() == io::ErrorKind::BrokenPipe
    {
        CLOSED.store(true, Ordering::Relaxed);
    }
    result
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        note(io::stdout().write(buf))
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        note(io::stdout().lock().write_all(buf))
    }

    fn flush(&mut self) -> io::Result<()> {
        note(io::stdout().flush())
    }
}

/// Writes `args` to stdout and flushes (so a closed stdout shows now, not at exit).
///
/// # Errors
/// The write failed (EPIPE included; see [`closed`]).
pub fn print(args: std::fmt::Arguments<'_>) -> io::Result<()> {
    let mut out = Stdout;
    out.write_fmt(args)?;
    out.flush()
}

/// `print!` that returns the write's `io::Result` instead of panicking.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::output::print(::std::format_args!($($arg)*))
    };
}

/// `println!` that returns the write's `io::Result` instead of panicking.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::output::print(::std::format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::print(::std::format_args!("{}\n", ::std::format_args!($($arg)*)))
    };
}

/// The exit status of a command whose output failed with `e`: 0 and nothing on stderr when
/// stdout was closed; otherwise `who: cannot write the output: e` on stderr and [`EXIT_IO`].
pub fn exit_after(e: &io::Error, who: &str) -> ExitCode {
    if closed() || e.kind() == io::ErrorKind::BrokenPipe {
        return ExitCode::SUCCESS;
    }
    // Best effort: a closed stderr must not turn this into a panic either.
    let _ = writeln!(io::stderr(), "{who}: cannot write the output: {e}");
    ExitCode::from(EXIT_IO)
}
