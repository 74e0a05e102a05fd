//! Task files on disk: read and validated through the monitor's loader, written atomically.

use std::fs;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};

use atomic_write_file::AtomicWriteFile;
use tp2p_monitor::LoadError;

use crate::{Compiled, EncodeError};

/// Why a task file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// The file does not load; the source is the monitor's own [`LoadError`].
    #[error("cannot load task file {}", path.display())]
    Load {
        /// The file.
        path: PathBuf,
        /// What the monitor found wrong.
        #[source]
        source: LoadError,
    },
}

/// Why an output file was not written (the previous content, if any, is untouched).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The output path is one of the inputs.
    #[error("refusing to overwrite the input {} with the output", path.display())]
    OverwritesInput {
        /// The path given as both.
        path: PathBuf,
    },
    /// Writing failed.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// The task could not be encoded (a bug).
    #[error(transparent)]
    Encode(#[from] EncodeError),
}

/// A task read from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedTask {
    /// The file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub size: usize,
    /// Its content.
    pub task: Compiled,
}

/// Reads and validates a task file.
///
/// # Errors
/// [`ReadError`], naming the file.
pub fn read_task(path: &Path) -> Result<LoadedTask, ReadError> {
    let bytes = fs::read(path).map_err(|source| ReadError::Read {
        path: path.to_owned(),
        source,
    })?;
    let task = Compiled::from_bytes(&bytes).map_err(|source| ReadError::Load {
        path: path.to_owned(),
        source,
    })?;
    Ok(LoadedTask {
        path: path.to_owned(),
        size: bytes.len(),
        task,
    })
}

/// Whether two paths name the same existing file (symlinks resolved).
fn same_file(a: &Path, b: &Path) -> bool {
    match (fs::canonicalize(a), fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Refuses an output path that names one of the inputs (checked before any work is done, and
/// again by [`write_atomic`]).
///
/// # Errors
/// [`WriteError::OverwritesInput`].
pub fn check_not_input(output: &Path, inputs: &[&Path]) -> Result<(), WriteError> {
    if inputs.iter().any(|input| same_file(input, output)) {
        return Err(WriteError::OverwritesInput {
            path: output.to_owned(),
        });
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically with `atomic-write-file`: a temporary file in the same
/// directory, synced, renamed over `path`, and the directory synced. On any failure `path` is
/// untouched. Refuses to write over any of `inputs`.
///
/// # Errors
/// [`WriteError::OverwritesInput`], [`WriteError::Write`].
pub fn write_atomic(path: &Path, bytes: &[u8], inputs: &[&Path]) -> Result<(), WriteError> {
    check_not_input(path, inputs)?;
    let write_err = |source| WriteError::Write {
        path: path.to_owned(),
        source,
    };
    if path.file_name().is_none() {
        return Err(write_err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the output path has no file name",
        )));
    }
    // atomic-write-file 0.3 leaves its temporary file behind when the final rename fails, and
    // the usual cause is a directory in the way: refuse that before writing anything.
    if path.is_dir() {
        return Err(write_err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "the output path is a directory",
        )));
    }
    let mut file = AtomicWriteFile::options().open(path).map_err(write_err)?;
    file.write_all(bytes).map_err(write_err)?;
    // Dropping an uncommitted file removes the temporary file.
    file.commit().map_err(write_err)
}

impl Compiled {
    /// Encodes the task (checked by loading it back) and writes it atomically to `path`,
    /// refusing to overwrite any of `inputs`. Returns the file size.
    ///
    /// # Errors
    /// As [`Compiled::to_bytes`] and [`write_atomic`].
    pub fn write(&self, path: &Path, inputs: &[&Path]) -> Result<usize, WriteError> {
        let bytes = self.to_bytes()?;
        write_atomic(path, &bytes, inputs)?;
        Ok(bytes.len())
    }
}

impl tp2p_fault::Classify for ReadError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Read { source, .. } => tp2p_fault::Fault::of_read(source),
            Self::Load { .. } => tp2p_fault::Fault::Input,
        }
    }
}

/// Overwriting an input is the command's fault; a failed write or encoding is the run's.
impl tp2p_fault::Classify for WriteError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::input_if(matches!(self, Self::OverwritesInput { .. }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tp2p_monitor::Params;

    #[test]
    fn written_tasks_read_back_and_inputs_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.wfa");
        let t = crate::compile(&["a".to_owned()], &[], Params::paper()).unwrap();
        let size = t.write(&path, &[]).unwrap();
        let back = read_task(&path).unwrap();
        assert_eq!((back.size, back.task), (size, t.clone()));
        assert!(matches!(
            t.write(&path, &[path.as_path()]),
            Err(WriteError::OverwritesInput { .. })
        ));
        // No temporary files are left behind.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
        let missing = read_task(&dir.path().join("none.wfa")).unwrap_err();
        assert!(matches!(missing, ReadError::Read { .. }));
    }
}
