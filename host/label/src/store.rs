//! The durable answer file: the preference dataset (`tp2p_prefs` JSON Lines, what
//! `tp2p infer` reads), appended one line per answer and fsynced before the answer is
//! acknowledged. "Can't tell" appends a can't-tell record `{"cannot_tell": [left, right], ...}`
//! the same way (kept by the dataset readers, ignored by the ranking), so no answer is lost on a
//! restart. Undo appends a retraction record `{"retract": "<id>"}`, which every dataset reader
//! honours; an acknowledged line is never changed.
//!
//! On resume every complete line is parsed (an unreadable line is an error and nothing is
//! touched). A last line without its newline is what a crash during the write leaves: if it
//! does not parse it was never acknowledged, so it is cut off and reported ([`Torn`]); if it
//! parses (a hand-written file), its newline is added.
//!
//! A write or sync that fails while the process lives (a full disk, an I/O error) is undone the
//! same way before the error is returned: the file is cut back to its last complete line and
//! synced, so the answer is not acknowledged and the next one starts on a clean line. If even
//! the cut fails, it is retried before the next append, which is refused until it succeeds.
//! The answer file must be a regular file (a FIFO or a device is refused before it is opened).

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

// The answer file's lines are the dataset's records, parsed and checked by the dataset's rules,
// so resume accepts exactly the lines `tp2p infer` reads.
pub use tp2p_prefs::{CannotTellRecord, JudgmentRecord, Record, Retraction};

/// A torn last line that was cut off on resume.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Torn {
    /// Its 1-based line number.
    pub line: usize,
    /// Bytes removed.
    pub bytes: usize,
}

/// Errors of the answer file.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// Reading, writing or syncing failed (the cause is the source only, so it is printed once).
    #[error("answer file {path}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// The answer file exists but is not a regular file (a FIFO, a device, a folder).
    #[error("{path}: not a regular file; the answer file must be a regular file or not exist yet")]
    NotRegular {
        /// The file.
        path: String,
    },
    /// A complete line is neither a judgment, a can't-tell nor a retraction.
    #[error("{path}:{line}: expected a judgment, a can't-tell or a retraction record: {message}")]
    Line {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What the parser said.
        message: String,
    },
}

/// What resuming must fix before the next line is appended.
#[derive(Debug, Clone, Copy)]
enum Repair {
    /// Cut the file to this length (a torn last line).
    Truncate(u64),
    /// Add the missing newline of a complete last line.
    Newline,
}

/// Where the lines go: the answer file, or in tests a disk that fails on cue.
pub(crate) trait Medium: Send {
    /// Writes all of `bytes` at the end (it may fail after writing part of them).
    fn append(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Waits until what was written is on disk.
    fn sync(&mut self) -> io::Result<()>;
    /// Cuts the file to `len` bytes and waits until that is on disk.
    fn truncate(&mut self, len: u64) -> io::Result<()>;
}

impl Medium for File {
    fn append(&mut self, bytes: &[u8]) -> io::Result<()> {
        // The file is opened for appending: every write goes to its end.
        self.write_all(bytes)
    }

    fn sync(&mut self) -> io::Result<()> {
        self.sync_data()
    }

    fn truncate(&mut self, len: u64) -> io::Result<()> {
        self.set_len(len).and_then(|()| self.sync_all())
    }
}

enum Backend {
    File(Box<dyn Medium>),
    Memory(Vec<u8>),
}

/// The append-only answer file (or an in-memory one, for studies).
pub struct Store {
    backend: Backend,
    path: String,
    lines: usize,
    /// Bytes of complete lines (the file's length once `repair` is done).
    good: u64,
    repair: Option<Repair>,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store")
            .field("path", &self.path)
            .field("lines", &self.lines)
            .finish_non_exhaustive()
    }
}

/// What [`Store::open`] found.
#[derive(Debug)]
pub struct Opened {
    /// The store, positioned at the end.
    pub store: Store,
    /// The records already in the file, with their 1-based line numbers.
    pub records: Vec<(usize, Record)>,
    /// The torn last line, if one was cut off.
    pub torn: Option<Torn>,
}

impl Opened {
    /// An empty in-memory store, as simulated sessions and tests open.
    pub fn memory() -> Self {
        Self {
            store: Store::memory(),
            records: Vec::new(),
            torn: None,
        }
    }
}

fn parse_record(line: &str) -> Result<Record, String> {
    Record::parse(line)
}

/// Parses the complete lines of `text` (blank lines skipped).
fn parse_all(path: &str, text: &[u8]) -> Result<Vec<(usize, Record)>, StoreError> {
    let mut out = Vec::new();
    for (i, raw) in text.split(|&b| b == b'\n').enumerate() {
        let bad = |message: String| StoreError::Line {
            path: path.to_owned(),
            line: i + 1,
            message,
        };
        let line = std::str::from_utf8(raw).map_err(|e| bad(e.to_string()))?;
        if line.trim().is_empty() {
            continue;
        }
        out.push((i + 1, parse_record(line).map_err(bad)?));
    }
    Ok(out)
}

impl Store {
    /// Opens (or creates) the answer file at `path` for appending, after reading what is in it.
    ///
    /// # Errors
    /// [`StoreError::Line`] for a complete line that does not parse (the file is left as it
    /// was), [`StoreError::Io`] for I/O failures.
    pub fn open(path: &Path) -> Result<Opened, StoreError> {
        let name = path.display().to_string();
        let io = |source| StoreError::Io {
            path: name.clone(),
            source,
        };
        match std::fs::metadata(path) {
            // Opening a FIFO would block until a writer comes; a device is no answer file.
            Ok(m) if !m.is_file() => return Err(StoreError::NotRegular { path: name }),
            Ok(_) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(io(e)),
        }
        let mut bytes = Vec::new();
        let existed = match File::open(path) {
            Ok(mut f) => {
                f.read_to_end(&mut bytes).map_err(io)?;
                true
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => false,
            Err(e) => return Err(io(e)),
        };
        let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let (head, tail) = bytes.split_at(complete);
        let mut records = parse_all(&name, head)?;
        // Counting newlines of a file read once on resume; not a hot path.
        let lines = head.split(|&b| b == b'\n').count().saturating_sub(1);
        let tail_record = std::str::from_utf8(tail)
            .ok()
            .and_then(|t| parse_record(t).ok());
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io)?;
        let (mut torn, mut repair) = (None, None);
        let mut good = bytes.len() as u64;
        if let Some(r) = tail_record {
            records.push((lines + 1, r));
            repair = Some(Repair::Newline);
            good += 1;
        } else if !tail.is_empty() {
            good = complete as u64;
            repair = Some(Repair::Truncate(complete as u64));
            torn = Some(Torn {
                line: lines + 1,
                bytes: tail.len(),
            });
        }
        if !existed {
            sync_dir(path).map_err(io)?;
        }
        let lines = lines + usize::from(tail_record_present(&records, lines));
        Ok(Opened {
            store: Self {
                backend: Backend::File(Box::new(file)),
                path: name,
                lines,
                good,
                repair,
            },
            records,
            torn,
        })
    }

    /// Cuts the torn tail off (or completes a last line without its newline) found by
    /// [`Store::open`]; called once the records are known to fit, so a refused file is left
    /// as it was. Appending repairs first too.
    ///
    /// # Errors
    /// [`StoreError::Io`] if truncating, writing or syncing fails.
    pub fn repair(&mut self) -> Result<(), StoreError> {
        let (Some(repair), Backend::File(f)) = (self.repair.take(), &mut self.backend) else {
            return Ok(());
        };
        let result = match repair {
            Repair::Truncate(len) => f.truncate(len),
            // Idempotent: a newline written before a failed sync is not written twice.
            Repair::Newline => f
                .truncate(self.good - 1)
                .and_then(|()| f.append(b"\n"))
                .and_then(|()| f.sync()),
        };
        result.map_err(|source| {
            // Not done: tried again before the next append, which waits for it.
            self.repair = Some(repair);
            StoreError::Io {
                path: self.path.clone(),
                source,
            }
        })
    }

    /// An in-memory store (nothing is written to disk).
    pub fn memory() -> Self {
        Self {
            backend: Backend::Memory(Vec::new()),
            path: "(memory)".to_owned(),
            lines: 0,
            good: 0,
            repair: None,
        }
    }

    /// The file name, for messages.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Lines in the file.
    pub fn lines(&self) -> usize {
        self.lines
    }

    /// The bytes of an in-memory store (`None` for a file).
    pub fn memory_bytes(&self) -> Option<&[u8]> {
        match &self.backend {
            Backend::Memory(v) => Some(v),
            Backend::File(_) => None,
        }
    }

    /// Appends `record` as one line and, for a file, waits until it is on disk.
    ///
    /// # Errors
    /// [`StoreError::Io`] if writing or syncing fails; the answer is then not acknowledged and
    /// the file is cut back to its last complete line (synced) before this returns.
    pub fn append(&mut self, record: &Record) -> Result<(), StoreError> {
        self.repair()?;
        let mut line = match record {
            Record::Judgment(a) => serde_json::to_vec(a),
            Record::CannotTell(c) => serde_json::to_vec(c),
            Record::Retract(r) => serde_json::to_vec(r),
        }
        .map_err(|e| StoreError::Io {
            path: self.path.clone(),
            source: io::Error::other(e),
        })?;
        line.push(b'\n');
        let result = match &mut self.backend {
            Backend::Memory(v) => {
                v.extend_from_slice(&line);
                Ok(())
            }
            // One write per line: a crash leaves at most this line torn.
            Backend::File(f) => f.append(&line).and_then(|()| f.sync()).inspect_err(|_| {
                // Whatever part of the line reached the file is cut off, so the answer is
                // not there (it was not acknowledged) and the next one starts on a clean line.
                if f.truncate(self.good).is_err() {
                    self.repair = Some(Repair::Truncate(self.good));
                }
            }),
        };
        result.map_err(|source| StoreError::Io {
            path: self.path.clone(),
            source,
        })?;
        self.lines += 1;
        self.good += line.len() as u64;
        Ok(())
    }

    /// A store over `medium` holding nothing yet (tests inject failing disks).
    #[cfg(test)]
    pub(crate) fn on_medium(medium: Box<dyn Medium>) -> Self {
        Self {
            backend: Backend::File(medium),
            path: "(test medium)".to_owned(),
            lines: 0,
            good: 0,
            repair: None,
        }
    }
}

/// [`parse_record`] for tests of other modules.
#[cfg(test)]
pub(crate) fn tests_parse(line: &str) -> Record {
    parse_record(line).unwrap_or_else(|e| panic!("{e}"))
}

fn tail_record_present(records: &[(usize, Record)], lines: usize) -> bool {
    records.last().is_some_and(|(l, _)| *l == lines + 1)
}

/// Syncs the folder holding `path`, so a newly created file's name survives a crash.
fn sync_dir(path: &Path) -> io::Result<()> {
    let dir: PathBuf = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    File::open(dir)?.sync_all()
}

/// The answer file: unreadable or a line that is no record is the input's fault.
impl tp2p_fault::Classify for StoreError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Io { source, .. } => tp2p_fault::Fault::of_read(source),
            Self::Line { .. } | Self::NotRegular { .. } => tp2p_fault::Fault::Input,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(id: &str) -> Record {
        Record::Judgment(JudgmentRecord {
            preferred: vec!["a".into()],
            rejected: vec![],
            tie: false,
            annotator: Some("ann".into()),
            time_s: Some(1.5),
            id: Some(id.into()),
        })
    }

    #[test]
    fn appends_resume_and_a_torn_tail_is_cut() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.jsonl");
        let mut s = Store::open(&path).unwrap().store;
        s.append(&answer("q1:r0-r1")).unwrap();
        s.append(&Record::Retract(Retraction {
            retract: "q1:r0-r1".into(),
        }))
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "{\"preferred\":[\"a\"],\"rejected\":[],\"annotator\":\"ann\",\"time_s\":1.5,\"id\":\"q1:r0-r1\"}\n{\"retract\":\"q1:r0-r1\"}\n"
        );
        // A crash mid-line: the torn tail is cut, the acknowledged lines stay byte for byte.
        std::fs::write(&path, format!("{text}{{\"preferred\":[\"a")).unwrap();
        let mut o = Store::open(&path).unwrap();
        assert_eq!(o.torn, Some(Torn { line: 3, bytes: 16 }));
        assert_eq!(o.records.len(), 2);
        assert_eq!(o.store.lines(), 2);
        // Nothing changes until the records are accepted (`repair`).
        assert!(std::fs::read_to_string(&path).unwrap().len() > text.len());
        o.store.repair().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        // A complete last line without its newline is kept and completed.
        std::fs::write(&path, text.trim_end()).unwrap();
        let mut o = Store::open(&path).unwrap();
        assert_eq!((o.torn, o.records.len(), o.store.lines()), (None, 2, 2));
        o.store.repair().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    }

    #[test]
    fn a_bad_complete_line_is_an_error_and_the_file_is_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.jsonl");
        let text = "{\"preferred\":[],\"rejected\":[\"b\"]}\n{\"oops\":1}\n{\"pre";
        std::fs::write(&path, text).unwrap();
        let err = Store::open(&path).unwrap_err();
        assert!(
            err.to_string().contains("p.jsonl:2: expected a judgment"),
            "{err}"
        );
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    }

    /// Resume accepts exactly the lines `tp2p infer` reads: an empty event name, a word
    /// compared with itself or a negative time is refused (issue 21: they were accepted).
    #[test]
    fn resume_refuses_what_the_dataset_reader_refuses() {
        let dir = tempfile::tempdir().unwrap();
        for (line, says) in [
            (r#"{"preferred":["a",""],"rejected":["b"]}"#, "empty"),
            (
                r#"{"preferred":["a"],"rejected":["a"]}"#,
                "compares a word with itself",
            ),
            (
                r#"{"preferred":[],"rejected":[]}"#,
                "compares a word with itself",
            ),
            (
                r#"{"preferred":["a"],"rejected":["b"],"time_s":-1}"#,
                "non-negative",
            ),
            (r#"{"cannot_tell":[["a b"],["c"]]}"#, "whitespace"),
        ] {
            let path = dir.path().join("p.jsonl");
            std::fs::write(&path, format!("{line}\n")).unwrap();
            let err = Store::open(&path).unwrap_err().to_string();
            assert!(
                err.contains("p.jsonl:1:") && err.contains(says),
                "{line}: {err}"
            );
            let read = tp2p_prefs::Dataset::read_path(&path, &tp2p_prefs::ReadOptions::default());
            assert!(read.is_err(), "{line}: the dataset reader accepts it");
        }
    }

    /// A disk that takes `room` more bytes, then fails a write part-way (ENOSPC); `sync_fails`
    /// and `truncate_fails` make those fail too. The bytes are shared with the test.
    struct Flaky {
        bytes: std::sync::Arc<std::sync::Mutex<Vec<u8>>>,
        room: std::sync::Arc<std::sync::Mutex<(usize, bool, bool)>>,
    }

    impl Medium for Flaky {
        fn append(&mut self, b: &[u8]) -> io::Result<()> {
            let room = self.room.lock().unwrap().0;
            let n = b.len().min(room);
            self.bytes.lock().unwrap().extend_from_slice(&b[..n]);
            self.room.lock().unwrap().0 -= n;
            if n < b.len() {
                return Err(io::Error::from_raw_os_error(28)); // ENOSPC, after a short write
            }
            Ok(())
        }
        fn sync(&mut self) -> io::Result<()> {
            if self.room.lock().unwrap().1 {
                return Err(io::Error::other("sync failed"));
            }
            Ok(())
        }
        fn truncate(&mut self, len: u64) -> io::Result<()> {
            if self.room.lock().unwrap().2 {
                return Err(io::Error::other("truncate failed"));
            }
            self.bytes
                .lock()
                .unwrap()
                .truncate(usize::try_from(len).unwrap());
            Ok(())
        }
    }

    #[test]
    fn a_write_failing_mid_line_leaves_no_partial_line() {
        let bytes = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let room = std::sync::Arc::new(std::sync::Mutex::new((1000, false, false)));
        let mut s = Store::on_medium(Box::new(Flaky {
            bytes: bytes.clone(),
            room: room.clone(),
        }));
        s.append(&answer("q1:r0-r1")).unwrap();
        let one = bytes.lock().unwrap().clone();
        // The disk fills 10 bytes into the second line: refused, and the file is one line.
        room.lock().unwrap().0 = 10;
        assert!(s.append(&answer("q2:r0-r1")).is_err());
        assert_eq!(*bytes.lock().unwrap(), one);
        // The write succeeds but the sync fails: not acknowledged, so not in the file either.
        *room.lock().unwrap() = (1000, true, false);
        assert!(s.append(&answer("q2:r0-r1")).is_err());
        assert_eq!(*bytes.lock().unwrap(), one);
        // Mid-line again and the cut fails too: the next append cuts first, then writes.
        *room.lock().unwrap() = (10, false, true);
        assert!(s.append(&answer("q2:r0-r1")).is_err());
        assert_eq!(bytes.lock().unwrap().len(), one.len() + 10);
        *room.lock().unwrap() = (1000, false, true);
        assert!(
            s.append(&answer("q2:r0-r1")).is_err(),
            "refused until the cut works"
        );
        *room.lock().unwrap() = (1000, false, false);
        s.append(&answer("q3:r0-r1")).unwrap();
        let text = String::from_utf8(bytes.lock().unwrap().clone()).unwrap();
        let ids: Vec<_> = text
            .lines()
            .map(|l| match parse_record(l).unwrap() {
                Record::Judgment(a) => a.id.unwrap(),
                _ => panic!("{l}"),
            })
            .collect();
        assert_eq!(ids, ["q1:r0-r1", "q3:r0-r1"], "{text}");
        assert_eq!(s.lines(), 2);
    }

    #[test]
    fn a_fifo_or_a_device_is_refused_as_answer_file() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let err = Store::open(&fifo).unwrap_err();
            assert!(matches!(err, StoreError::NotRegular { .. }), "{err}");
        }
        for p in [Path::new("/dev/null"), dir.path()] {
            let err = Store::open(p).unwrap_err();
            assert!(err.to_string().contains("not a regular file"), "{err}");
        }
    }
}
