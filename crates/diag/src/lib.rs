//! Diagnostics for `dq-admittance` and `fri-emulator`: one `tracing` subscriber writing to
//! stderr.
//!
//! - On a terminal (or any stream that is not the journal) a line reads
//!   `dq-admittance: warning: message`; info lines carry no level word.
//! - Under systemd, when `$JOURNAL_STREAM` names stderr's device and inode, every line starts
//!   with the sd-daemon priority prefix (`<3>` error, `<4>` warning, `<6>` info, `<7>` debug
//!   and trace), which journald turns into the entry's priority; the program name is left out
//!   (the journal has it).
//! - A write that fails (closed pipe, full disk, journald restarting) is dropped and counted
//!   ([`dropped`]); nothing here panics or reports the failure anywhere else.
//!
//! The level filter comes from `$RUST_LOG` (tracing-subscriber's `EnvFilter` syntax), `info`
//! when unset or invalid.

use std::sync::atomic::{AtomicU64, Ordering};

use tracing::{Event, Level, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields, MakeWriter};
use tracing_subscriber::layer::SubscriberExt as _;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt as _;

/// Diagnostic lines that could not be written since the process started.
static DROPPED: AtomicU64 = AtomicU64::new(0);

/// Diagnostic lines dropped because stderr refused them (EPIPE, ENOSPC, ...).
pub fn dropped() -> u64 {
    DROPPED.load(Ordering::Relaxed)
}

/// Where the lines go and how they look.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// `program: warning: message`.
    Plain,
    /// `<4>message` (journald's `SyslogLevelPrefix`).
    Journal,
}

impl Style {
    /// [`Style::Journal`] when `$JOURNAL_STREAM` (`DEVICE:INODE`, decimal) is stderr's file.
    pub fn detect() -> Self {
        let Ok(value) = std::env::var("JOURNAL_STREAM") else {
            return Self::Plain;
        };
        match stderr_id() {
            Some(id) if journal_stream_matches(&value, id) => Self::Journal,
            _ => Self::Plain,
        }
    }
}

/// Device and inode of fd 2 (fstat on a duplicate of it).
fn stderr_id() -> Option<(u64, u64)> {
    use std::os::fd::AsFd as _;
    use std::os::unix::fs::MetadataExt as _;
    let fd = std::io::stderr().as_fd().try_clone_to_owned().ok()?;
    let meta = std::fs::File::from(fd).metadata().ok()?;
    Some((meta.dev(), meta.ino()))
}

/// Whether `$JOURNAL_STREAM`'s `DEVICE:INODE` is `(dev, ino)`.
pub fn journal_stream_matches(value: &str, (dev, ino): (u64, u64)) -> bool {
    let Some((d, i)) = value.trim().split_once(':') else {
        return false;
    };
    d.parse::<u64>() == Ok(dev) && i.parse::<u64>() == Ok(ino)
}

/// The sd-daemon priority of a level (syslog numbering).
pub fn priority(level: Level) -> u8 {
    match level {
        Level::ERROR => 3,
        Level::WARN => 4,
        Level::INFO => 6,
        Level::DEBUG | Level::TRACE => 7,
    }
}

/// Installs the subscriber for the whole process (once; later calls do nothing).
pub fn init(program: &'static str) {
    init_with(program, Style::detect());
}

/// [`init`] with a chosen style.
pub fn init_with(program: &'static str, style: Style) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let layer = tracing_subscriber::fmt::layer()
        .log_internal_errors(false)
        .event_format(LineFormat { program, style })
        .with_writer(Stderr);
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(layer)
        .try_init();
}

/// One event as one line (each line of a multi-line message gets the journal prefix).
#[derive(Debug, Clone, Copy)]
pub struct LineFormat {
    /// Shown before the message in [`Style::Plain`] (unless the event comes from the
    /// emulator's crate, which names itself `fri-emulator`).
    pub program: &'static str,
    /// The style.
    pub style: Style,
}

impl<S, N> FormatEvent<S, N> for LineFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        let mut message = String::new();
        ctx.format_fields(Writer::new(&mut message), event)?;
        let meta = event.metadata();
        let level = *meta.level();
        match self.style {
            Style::Journal => {
                let p = priority(level);
                for line in message.lines() {
                    writeln!(writer, "<{p}>{line}")?;
                }
                Ok(())
            }
            Style::Plain => {
                let program = if meta.target().starts_with("fri_emulator") {
                    "fri-emulator"
                } else {
                    self.program
                };
                let word = match level {
                    Level::ERROR => "error: ",
                    Level::WARN => "warning: ",
                    Level::INFO => "",
                    Level::DEBUG => "debug: ",
                    Level::TRACE => "trace: ",
                };
                writeln!(writer, "{program}: {word}{message}")
            }
        }
    }
}

/// Stderr that never fails: a refused write is counted in [`dropped`] and reported as done.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stderr;

impl<'a> MakeWriter<'a> for Stderr {
    type Writer = Swallow<std::io::Stderr>;

    fn make_writer(&'a self) -> Self::Writer {
        Swallow(std::io::stderr())
    }
}

/// A writer whose errors are counted and swallowed (one formatted event is one `write`).
#[derive(Debug)]
pub struct Swallow<W>(pub W);

impl<W: std::io::Write> std::io::Write for Swallow<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.0.write_all(buf).is_err() {
            DROPPED.fetch_add(1, Ordering::Relaxed);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let _ = self.0.flush();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write as _;
    use std::sync::{Arc, Mutex};

    use super::*;

    /// Collects what the subscriber writes.
    #[derive(Clone, Default)]
    struct Capture(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Capture {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn formatted(style: Style, emit: impl FnOnce()) -> String {
        let capture = Capture::default();
        let out = capture.clone();
        let layer = tracing_subscriber::fmt::layer()
            .event_format(LineFormat {
                program: "dq-admittance",
                style,
            })
            .with_writer(move || out.clone());
        let subscriber = tracing_subscriber::registry().with(layer);
        tracing::subscriber::with_default(subscriber, emit);
        String::from_utf8(capture.0.lock().unwrap().clone()).unwrap()
    }

    #[test]
    fn journal_lines_carry_the_priority_prefix() {
        let text = formatted(Style::Journal, || {
            tracing::error!("fault");
            tracing::warn!("first\nsecond");
            tracing::info!("reload: no changes");
            tracing::debug!("detail");
        });
        assert_eq!(
            text,
            "<3>fault\n<4>first\n<4>second\n<6>reload: no changes\n<7>detail\n"
        );
    }

    #[test]
    fn plain_lines_name_the_program_and_the_level() {
        let text = formatted(Style::Plain, || {
            tracing::warn!("logging stopped");
            tracing::info!("running");
        });
        assert_eq!(
            text,
            "dq-admittance: warning: logging stopped\ndq-admittance: running\n"
        );
    }

    struct Refuses(std::io::ErrorKind);

    impl std::io::Write for Refuses {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(self.0.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Err(self.0.into())
        }
    }

    #[test]
    fn refused_writes_are_counted_not_returned() {
        let before = dropped();
        for kind in [
            std::io::ErrorKind::BrokenPipe,
            std::io::ErrorKind::StorageFull,
        ] {
            let mut w = Swallow(Refuses(kind));
            assert_eq!(w.write(b"line\n").unwrap(), 5);
            assert!(w.flush().is_ok());
        }
        // Other tests of this binary may drop lines too; ours are at least these two.
        assert!(dropped() >= before + 2);
    }

    #[test]
    fn journal_stream_is_matched_on_device_and_inode() {
        assert!(journal_stream_matches("8:12345", (8, 12345)));
        assert!(journal_stream_matches("8:12345\n", (8, 12345)));
        assert!(!journal_stream_matches("8:12346", (8, 12345)));
        assert!(!journal_stream_matches("9:12345", (8, 12345)));
        assert!(!journal_stream_matches("garbage", (8, 12345)));
        assert!(!journal_stream_matches("", (8, 12345)));
    }

    #[test]
    fn priorities_are_syslog_numbers() {
        assert_eq!(priority(Level::ERROR), 3);
        assert_eq!(priority(Level::WARN), 4);
        assert_eq!(priority(Level::INFO), 6);
        assert_eq!(priority(Level::DEBUG), 7);
        assert_eq!(priority(Level::TRACE), 7);
    }
}
