//! Errors of the dataset readers: where (file, line, column) and what was wrong.

use std::fmt;

/// The columns (and JSON fields) a dataset may have, in canonical order.
pub const FIELDS: &str = "preferred, rejected, tie, annotator, time_s, id";

/// A position in a dataset file: 1-based line and 1-based column (in characters).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file name (or the source name given to [`Dataset::read`](super::Dataset::read)).
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// 1-based column, counted in characters (Unicode scalar values) from the start of the line.
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// What is wrong with one judgment line (JSONL) or record (CSV), or with the CSV header.
///
/// Kept separate from [`DatasetError`] so that `skip_invalid` can report the same reasons and
/// tests can match on the kind without comparing strings.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Problem {
    /// The line is not valid JSON (`serde_json`'s message, without its position).
    #[error("invalid JSON: {message}")]
    Json {
        /// `serde_json`'s description, e.g. "expected `,` or `}`".
        message: String,
    },
    /// The line is valid JSON but not an object.
    #[error(
        "expected a JSON object (one judgment per line, with \"preferred\" and \"rejected\"), found {found}"
    )]
    NotObject {
        /// What was found instead, e.g. "an array".
        found: String,
    },
    /// A JSON field that is not part of the format.
    #[error("unknown field \"{field}\"; expected one of: {FIELDS}")]
    UnknownField {
        /// The unexpected field name.
        field: String,
    },
    /// A JSON field given twice in one judgment.
    #[error("duplicate field \"{field}\"")]
    DuplicateField {
        /// The repeated field name.
        field: &'static str,
    },
    /// A required JSON field is absent.
    #[error("missing field \"{field}\"; a judgment needs \"preferred\" and \"rejected\"")]
    MissingField {
        /// "preferred" or "rejected".
        field: &'static str,
    },
    /// A field (or CSV cell) has the wrong type or an out-of-range value.
    #[error("expected {expected} for \"{field}\", found {found}")]
    WrongValue {
        /// The field or column name.
        field: &'static str,
        /// What the format allows there.
        expected: &'static str,
        /// What was there instead.
        found: String,
    },
    /// An event name is the empty string (ε is never written: an empty word is `[]`).
    #[error(
        "empty event name in \"{field}\"; event names must be non-empty (write the empty word as [])"
    )]
    EmptyEvent {
        /// "preferred" or "rejected".
        field: &'static str,
    },
    /// An event name contains whitespace, which the CSV format uses to separate events.
    #[error(
        "event name {event:?} in \"{field}\" contains whitespace; event names must be single tokens"
    )]
    WhitespaceInEvent {
        /// "preferred" or "rejected".
        field: &'static str,
        /// The offending name.
        event: String,
    },
    /// Both sides of a judgment are the same word: such a judgment carries no information.
    #[error("the judgment compares a word with itself ({word}); it carries no information")]
    SelfComparison {
        /// The word, events separated by spaces, or "the empty word".
        word: String,
    },
    /// The line (or CSV field) is not valid UTF-8; the column is that of the first bad byte.
    #[error("invalid UTF-8")]
    NotUtf8,
    /// The CSV header lacks a required column.
    #[error("missing column \"{column}\" in the CSV header; required: preferred, rejected")]
    MissingColumn {
        /// "preferred" or "rejected".
        column: &'static str,
    },
    /// The CSV header has a column that is not part of the format.
    #[error("unknown column \"{column}\" in the CSV header; expected columns: {FIELDS}")]
    UnknownColumn {
        /// The unexpected header name.
        column: String,
    },
    /// The CSV header names a column twice.
    #[error("duplicate column \"{column}\" in the CSV header")]
    DuplicateColumn {
        /// The repeated column name.
        column: &'static str,
    },
    /// A CSV record has more or fewer fields than the header.
    #[error("expected {expected} fields as in the header, found {found}")]
    FieldCount {
        /// Number of header columns.
        expected: usize,
        /// Number of fields in this record.
        found: usize,
    },
    /// A retraction record names an id that no earlier, unretracted judgment has.
    #[error("retraction of id {id:?}, but no earlier judgment with that id is left to retract")]
    UnknownRetraction {
        /// The id.
        id: String,
    },
    /// A can't-tell record that is malformed.
    #[error(
        "malformed can't-tell record ({message}); expected {{\"cannot_tell\": [[events], [events]]}} with optional annotator, time_s, id"
    )]
    CannotTell {
        /// What was wrong.
        message: String,
    },
    /// The CSV parser failed (csv's message).
    #[error("invalid CSV: {message}")]
    Csv {
        /// csv's description.
        message: String,
    },
}

/// Why a dataset could not be read.
///
/// Display is `file:line:column: message` for problems inside the file, `file: message`
/// otherwise. Match on the variant (and on [`Problem`] for [`DatasetError::Invalid`]) to test
/// for the kind.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// The file could not be opened or read (the cause is the source only, so it is printed once).
    #[error("cannot read {path}")]
    Io {
        /// The path (or source name).
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// No format was given and the file name's extension does not tell one.
    #[error(
        "{path}: cannot tell the dataset format from the file name; expected extension .jsonl, .ndjson, .json or .csv, or set the format explicitly"
    )]
    UnknownFormat {
        /// The path.
        path: String,
    },
    /// The file has no judgments: it is empty, has only blank lines, or (CSV) only a header.
    #[error("{file}: no judgments: the file is empty or has only blank lines")]
    Empty {
        /// The file name.
        file: String,
    },
    /// With `skip_invalid`, every judgment was invalid, so nothing is left.
    #[error(
        "{file}: no valid judgments: all {skipped} were invalid (first, at line {line}: {reason})"
    )]
    AllInvalid {
        /// The file name.
        file: String,
        /// How many lines were skipped.
        skipped: usize,
        /// Line of the first skipped judgment.
        line: usize,
        /// Why the first one was skipped.
        reason: Problem,
    },
    /// A line (or the CSV header) is malformed.
    #[error("{at}: {problem}")]
    Invalid {
        /// Where.
        at: Location,
        /// What.
        problem: Problem,
    },
}

impl DatasetError {
    /// The [`Problem`] of an [`DatasetError::Invalid`] error, for matching in callers and tests.
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            Self::Invalid { problem, .. } => Some(problem),
            _ => None,
        }
    }

    /// The location of an [`DatasetError::Invalid`] error.
    pub fn location(&self) -> Option<&Location> {
        match self {
            Self::Invalid { at, .. } => Some(at),
            _ => None,
        }
    }
}

impl tp2p_fault::Classify for Problem {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

impl tp2p_fault::Classify for DatasetError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Io { source, .. } => tp2p_fault::Fault::of_read(source),
            _ => tp2p_fault::Fault::Input,
        }
    }
}
