//! The one way configuration and scenario files are read (the daemon's configuration at
//! start, at reload, in `check-config` and in `replay --config`; the emulator's
//! configuration and scenarios): only a regular file, at most [`MAX_BYTES`], as UTF-8.
//!
//! The file is opened non-blocking (a FIFO put in its place cannot hang the reader), checked
//! on the open descriptor (no window between the check and the read), and read through a
//! bound, so a file that grows while read (or a device such as `/dev/zero`) stops at the
//! limit instead of filling memory.

pub mod keys;

use std::fs::{File, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

/// Largest configuration or scenario file, bytes (1 MiB; the shipped files are a few KiB).
pub const MAX_BYTES: u64 = 1 << 20;

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct ReadError {
    /// The file.
    pub path: String,
    /// What is wrong with it.
    #[source]
    pub problem: Problem,
}

/// What is wrong with a file (the [`ReadError`] names it).
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// Opening or reading failed.
    #[error("cannot read the file: {0}")]
    Io(std::io::Error),
    /// Not a regular file (a directory, a FIFO, a device, a socket).
    #[error("not a regular file (a {0})")]
    NotRegular(&'static str),
    /// Larger than the limit: its size, or the bytes read before the limit was passed.
    #[error("larger than {max} bytes (found {size}{}); not a configuration file", if *.grew { " or more" } else { "" })]
    TooLarge {
        /// The size found.
        size: u64,
        /// The limit.
        max: u64,
        /// True when the size was found by reading past the limit.
        grew: bool,
    },
    /// Not UTF-8 text; the offset of the first invalid byte.
    #[error("not UTF-8 text (byte {0})")]
    NotText(usize),
}

fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "directory"
    } else if t.is_fifo() {
        "FIFO"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else if t.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

/// Reads `path` as text, refusing anything but a regular file of at most `max` bytes.
///
/// # Errors
/// [`ReadError`], naming the path.
pub fn read_bounded(path: &Path, max: u64) -> Result<String, ReadError> {
    let fail = |problem| ReadError {
        path: path.display().to_string(),
        problem,
    };
    let file: File = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| fail(Problem::Io(e)))?;
    let meta = file.metadata().map_err(|e| fail(Problem::Io(e)))?;
    if !meta.is_file() {
        return Err(fail(Problem::NotRegular(kind_of(meta.file_type()))));
    }
    if meta.len() > max {
        return Err(fail(Problem::TooLarge {
            size: meta.len(),
            max,
            grew: false,
        }));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(Problem::Io(e)))?;
    if bytes.len() as u64 > max {
        return Err(fail(Problem::TooLarge {
            size: bytes.len() as u64,
            max,
            grew: true,
        }));
    }
    String::from_utf8(bytes).map_err(|e| fail(Problem::NotText(e.utf8_error().valid_up_to())))
}

/// [`read_bounded`] with [`MAX_BYTES`].
///
/// # Errors
/// [`ReadError`], naming the path.
pub fn read(path: &Path) -> Result<String, ReadError> {
    read_bounded(path, MAX_BYTES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_file_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.toml");
        std::fs::write(&p, "a = 1\n").unwrap();
        assert_eq!(read(&p).unwrap(), "a = 1\n");
    }

    #[test]
    fn a_file_over_the_limit_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.toml");
        std::fs::write(&p, vec![b'#'; 2 << 20]).unwrap();
        let e = read(&p).unwrap_err();
        assert!(
            matches!(e.problem, Problem::TooLarge { size, .. } if size == 2 << 20),
            "{e}"
        );
        assert!(e.to_string().starts_with(&p.display().to_string()), "{e}");
    }

    #[test]
    fn dev_zero_is_refused_as_a_device() {
        let e = read(Path::new("/dev/zero")).unwrap_err();
        assert!(
            matches!(e.problem, Problem::NotRegular("character device")),
            "{e}"
        );
    }

    #[test]
    fn a_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let e = read(dir.path()).unwrap_err();
        assert!(matches!(e.problem, Problem::NotRegular("directory")), "{e}");
    }

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo")
            .arg(&p)
            .status()
            .unwrap();
        assert!(made.success(), "mkfifo");
        let e = read(&p).unwrap_err();
        assert!(matches!(e.problem, Problem::NotRegular("FIFO")), "{e}");
    }

    #[test]
    fn binary_is_refused_as_not_text() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bin");
        std::fs::write(&p, [b'a', 0xff, b'b']).unwrap();
        assert!(matches!(
            read(&p).map_err(|e| e.problem),
            Err(Problem::NotText(1))
        ));
    }
}
