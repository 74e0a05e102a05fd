//! The files the page may fetch: a table from (rollout id, media index) to a regular file,
//! built once from the rollouts before the server starts. A request names an entry of the
//! table, never a path, so nothing outside it can be served; a rollout's video is its entry 0,
//! and further media of a rollout (frame images, say) are further indices.
//!
//! Every path is resolved when it is entered (symbolic links followed, `..` removed) and must
//! then be a regular file: a link to a device, a FIFO or a folder is refused with an error that
//! names the rollout and the path. The operator's rollouts file decides which files are served;
//! the check is that each is a plain file, not that it lies in a particular folder.

use std::collections::HashMap;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

use crate::rollouts::RolloutSet;

/// One file the page may fetch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Media {
    /// The resolved path (no symbolic link left in it).
    pub path: PathBuf,
    /// Its `Content-Type`, from the file name's extension.
    pub content_type: &'static str,
}

/// Why a file cannot be served.
#[derive(Debug, thiserror::Error)]
pub enum MediaError {
    /// The path does not resolve (missing file, a dangling link, no permission).
    #[error("rollout {rollout}: cannot serve {}", path.display())]
    Io {
        /// The rollout id.
        rollout: usize,
        /// The path as given.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// The path resolves to something other than a regular file.
    #[error(
        "rollout {rollout}: {} is not a regular file (it resolves to {}); only regular files are served",
        path.display(),
        resolved.display()
    )]
    NotRegular {
        /// The rollout id.
        rollout: usize,
        /// The path as given.
        path: PathBuf,
        /// Where it leads.
        resolved: PathBuf,
    },
}

/// The table of files the page may fetch.
#[derive(Debug, Clone, Default)]
pub struct MediaTable {
    entries: HashMap<(usize, usize), Media>,
}

/// The `Content-Type` of a media file, by extension (videos and frame images).
pub fn content_type(path: &Path) -> &'static str {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("webm") => "video/webm",
        Some("ogv" | "ogg") => "video/ogg",
        Some("png") => "image/png",
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("webp") => "image/webp",
        _ => "video/mp4",
    }
}

impl MediaTable {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// The table of `set`: each rollout's video as its entry 0, its frame `i` as entry `1 + i`
    /// ([`RolloutSet::media_entries`]).
    ///
    /// # Errors
    /// As [`MediaTable::insert`].
    pub fn from_rollouts(set: &RolloutSet) -> Result<Self, MediaError> {
        let mut table = Self::new();
        for (id, k, path) in set.media_entries() {
            table.insert(id, k, path)?;
        }
        Ok(table)
    }

    /// Enters `path` as media `index` of rollout `rollout`, resolved.
    ///
    /// # Errors
    /// [`MediaError::Io`] if it does not resolve, [`MediaError::NotRegular`] if it is not a
    /// regular file.
    pub fn insert(&mut self, rollout: usize, index: usize, path: &Path) -> Result<(), MediaError> {
        let io = |source| MediaError::Io {
            rollout,
            path: path.to_path_buf(),
            source,
        };
        let resolved = path.canonicalize().map_err(io)?;
        if !resolved.metadata().map_err(io)?.is_file() {
            return Err(MediaError::NotRegular {
                rollout,
                path: path.to_path_buf(),
                resolved,
            });
        }
        let content_type = content_type(&resolved);
        self.entries.insert(
            (rollout, index),
            Media {
                path: resolved,
                content_type,
            },
        );
        Ok(())
    }

    /// Media `index` of rollout `rollout`.
    pub fn get(&self, rollout: usize, index: usize) -> Option<&Media> {
        self.entries.get(&(rollout, index))
    }

    /// Entries in the table.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

impl Media {
    /// Opens the file for reading and returns it with its length; the opened file is checked
    /// again (it may have been replaced since it was entered).
    ///
    /// # Errors
    /// The I/O error, or `InvalidInput` if it is no longer a regular file.
    pub fn open(&self) -> io::Result<(File, u64)> {
        // A FIFO put in its place would block `open`: check first, then check what was opened.
        if !std::fs::metadata(&self.path)?.is_file() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a regular file",
            ));
        }
        let f = File::open(&self.path)?;
        let m = f.metadata()?;
        if !m.is_file() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a regular file",
            ));
        }
        Ok((f, m.len()))
    }
}

/// A media file that is missing or not a regular file: the rollouts' fault.
impl tp2p_fault::Classify for MediaError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_are_resolved_and_only_regular_files_are_entered() {
        let dir = tempfile::tempdir().unwrap();
        let clip = dir.path().join("clip.webm");
        std::fs::write(&clip, b"webm").unwrap();
        let link = dir.path().join("link.webm");
        std::os::unix::fs::symlink(&clip, &link).unwrap();
        let to_dev = dir.path().join("dev.mp4");
        std::os::unix::fs::symlink("/dev/zero", &to_dev).unwrap();
        let mut t = MediaTable::new();
        t.insert(3, 0, &link).unwrap();
        let m = t.get(3, 0).unwrap();
        assert_eq!(m.path, clip.canonicalize().unwrap());
        assert_eq!(m.content_type, "video/webm");
        assert_eq!(m.open().unwrap().1, 4);
        let err = t.insert(4, 0, &to_dev).unwrap_err();
        assert!(
            err.to_string()
                .contains("is not a regular file (it resolves to /dev/zero)"),
            "{err}"
        );
        assert!(matches!(
            t.insert(5, 0, dir.path()),
            Err(MediaError::NotRegular { .. })
        ));
        assert!(matches!(
            t.insert(6, 0, &dir.path().join("missing.mp4")),
            Err(MediaError::Io { .. })
        ));
        assert_eq!((t.len(), t.get(4, 0)), (1, None));
    }
}
