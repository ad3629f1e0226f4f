//! Whether the log file being written is still the file at its path. A file deleted under
//! its writer (`rm -rf` of the log directory, a cleanup job) gives no write error: the
//! writes go into an inode no one can open any more, and the session's log is lost without a
//! word until the next rotation. So the side thread holds a second descriptor of the file
//! and compares the two each [`LINK_CHECK_EVERY`].

use std::fs::File;
use std::os::unix::fs::MetadataExt as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How often the current log file is compared with its path.
pub(super) const LINK_CHECK_EVERY: Duration = Duration::from_secs(1);

/// The log file being written, as opened when it was created.
#[derive(Debug)]
pub(super) struct FileWatch {
    path: PathBuf,
    /// A read-only descriptor of the same inode: `fstat` on it says whether it is still linked.
    file: File,
    dev: u64,
    ino: u64,
}

impl FileWatch {
    /// Watches the file at `path` (just created by the writer).
    pub(super) fn open(path: &Path) -> std::io::Result<Self> {
        let file = File::open(path)?;
        let meta = file.metadata()?;
        Ok(Self {
            path: path.to_owned(),
            file,
            dev: meta.dev(),
            ino: meta.ino(),
        })
    }

    /// The watched path.
    pub(super) fn path(&self) -> &Path {
        &self.path
    }

    /// What happened to the file, if it is no longer the one at its path: unlinked, its path
    /// gone (with its directory), or the path now another file.
    pub(super) fn gone(&self) -> Option<String> {
        if let Ok(open) = self.file.metadata()
            && open.nlink() == 0
        {
            return Some("was deleted".into());
        }
        match std::fs::metadata(&self.path) {
            Ok(at_path) if (at_path.dev(), at_path.ino()) == (self.dev, self.ino) => None,
            Ok(_) => Some("was replaced by another file".into()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                Some("is gone (deleted with its directory?)".into())
            }
            Err(e) => Some(format!("cannot be looked at ({e})")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deleted_or_replaced_file_is_noticed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        std::fs::write(&path, b"x").unwrap();
        let watch = FileWatch::open(&path).unwrap();
        assert_eq!(watch.gone(), None);
        std::fs::remove_file(&path).unwrap();
        assert_eq!(watch.gone().as_deref(), Some("was deleted"));
        std::fs::write(&path, b"y").unwrap();
        assert_eq!(watch.gone().as_deref(), Some("was deleted"));

        std::fs::write(dir.path().join("b.mcap"), b"x").unwrap();
        let other = FileWatch::open(&dir.path().join("b.mcap")).unwrap();
        // Hard-linked elsewhere, then its path replaced: still linked, but not at its path.
        std::fs::hard_link(dir.path().join("b.mcap"), dir.path().join("keep")).unwrap();
        std::fs::remove_file(dir.path().join("b.mcap")).unwrap();
        assert_eq!(
            other.gone().as_deref(),
            Some("is gone (deleted with its directory?)")
        );
        std::fs::write(dir.path().join("b.mcap"), b"z").unwrap();
        assert_eq!(
            other.gone().as_deref(),
            Some("was replaced by another file")
        );
    }
}
