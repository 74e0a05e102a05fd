//! # tp2p-prefs
//!
//! Human preference datasets: pairwise judgments between behaviours, read from JSON Lines or CSV,
//! or built in memory with [`DatasetBuilder`], and written back as canonical JSON Lines. The
//! first stage of the one-way flow preferences → ranking (`tp2p-bt`) → task file (`tp2p-task`).
//!
//! In the paper (Sec. 4.1) a behaviour is a word `σ ∈ Σ*` of events and the data set is a
//! collection of pairwise judgments `σ ≻ σ'` ("the person prefers `σ` to `σ'`"); Bradley–Terry
//! then ranks the distinct words. This module turns a file of such judgments into
//! [items](Dataset::items) (the distinct words, numbered in order of first appearance) and
//! [judgments](Dataset::judgments) between them.
//!
//! ```
//! use tp2p_prefs::{Dataset, Format, ReadOptions};
//! let text = r#"{"preferred": ["pickup_box", "open_door"], "rejected": ["open_door"]}
//! {"preferred": ["open_door"], "rejected": [], "tie": true}
//! "#;
//! let d = Dataset::read(text.as_bytes(), "prefs.jsonl", Format::Jsonl, &ReadOptions::default())?;
//! assert_eq!(d.items()[0], ["pickup_box", "open_door"]);
//! assert_eq!(d.items().len(), 3); // the empty word is item 2
//! assert!(d.judgments()[1].tie);
//! assert_eq!(d.event_names(), ["pickup_box", "open_door"]);
//! # Ok::<(), tp2p_prefs::DatasetError>(())
//! ```
//!
//! # Formats
//! **JSON Lines** (`.jsonl`, `.ndjson`, `.json`): one judgment per line, blank lines skipped:
//! ```text
//! {"preferred": ["pickup_key", "open_door"], "rejected": ["open_door"]}
//! {"preferred": [], "rejected": ["drop_box"], "tie": true, "annotator": "ann", "time_s": 4.2, "id": 7}
//! ```
//! `preferred` and `rejected` are required arrays of event names; `tie` (bool), `annotator`
//! (string), `time_s` (non-negative number of seconds the person took) and `id` (string or
//! integer, kept as a string) are optional, and `null` means absent. Any other field is an error.
//!
//! **CSV** (`.csv`): a header with the required columns `preferred,rejected` and any of
//! `tie,annotator,time_s,id`, in any order. Events in a cell are separated by whitespace; an
//! empty cell is the empty word. `tie` is `true`/`false`/`1`/`0` (case-insensitive) or empty
//! (false); those cells are trimmed, and empty `annotator`, `time_s`, `id` cells are absent.
//!
//! # Rules
//! - Event names are case-sensitive, non-empty and contain no whitespace (CSV could not
//!   represent it). ε is never written: the empty word is `[]` (or an empty CSV cell) and is a
//!   legal item.
//! - Identical words are the same item; items are numbered in order of first appearance,
//!   `preferred` before `rejected` within a judgment.
//! - A judgment comparing a word with itself is an error, even as a tie: it carries no
//!   information.
//! - A tie counts as half a win each way (`tp2p-bt` turns it into two comparisons of weight
//!   0.5).
//! - **Retractions** (JSON Lines only): a line `{"retract": "q3:r16-r17"}` withdraws the latest
//!   earlier judgment whose `id` is that string, as if its line were not there (an undo in
//!   `tp2p label`, which never rewrites a line it wrote). Items are numbered as if the
//!   retracted line were absent; a retraction naming no such judgment is a malformed line.
//! - **Can't-tell records** (JSON Lines only): a line
//!   `{"cannot_tell": [["pickup_key"], ["open_door"]], "annotator": "ann", "time_s": 3.1, "id": "q4:r2-r9"}`
//!   says the person saw those two words (left, right) and could not tell which is better. It is
//!   not a judgment (Bradley–Terry ignores it) but is kept in [`Dataset::cannot_tell`], so no
//!   answer is thrown away; a retraction naming its id withdraws it, as it does a judgment.
//! - A malformed line is an error naming `file:line:column`; nothing is half-accepted unless
//!   [`ReadOptions::skip_invalid`] is set, in which case [`Dataset::skipped`] says which lines
//!   were dropped and why. A UTF-8 byte-order mark at the start of the file is ignored.

mod csv_format;
mod error;
pub mod gold;
mod intern;
mod jsonl;
pub mod record;

use std::fmt;
use std::io::{self, BufRead, BufReader, Write};
use std::path::Path;

use serde::Serialize;

pub use error::{DatasetError, FIELDS, Location, Problem};
pub use gold::{Gold, GoldError, GoldPolicy, Screen};
pub use record::{CannotTellRecord, JudgmentRecord, Record, Retraction};

/// The fields of a judgment, shared by the JSON Lines keys and the CSV columns ([`FIELDS`]).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Field {
    Preferred,
    Rejected,
    Tie,
    Annotator,
    TimeS,
    Id,
}

impl Field {
    const ALL: [Self; 6] = [
        Self::Preferred,
        Self::Rejected,
        Self::Tie,
        Self::Annotator,
        Self::TimeS,
        Self::Id,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Preferred => "preferred",
            Self::Rejected => "rejected",
            Self::Tie => "tie",
            Self::Annotator => "annotator",
            Self::TimeS => "time_s",
            Self::Id => "id",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}
use intern::Interner;

/// The file format of a dataset. Names `jsonl` (also `ndjson`, `json`) and `csv`, any case,
/// derived (strum) for `FromStr`, `Display` and the file extensions [`Format::from_path`] knows.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, strum::IntoStaticStr, strum::EnumString,
)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
#[strum(
    serialize_all = "lowercase",
    ascii_case_insensitive,
    parse_err_ty = UnknownFormatName,
    parse_err_fn = unknown_format
)]
pub enum Format {
    /// JSON Lines: one JSON object per line.
    #[strum(to_string = "jsonl", serialize = "ndjson", serialize = "json")]
    Jsonl,
    /// Comma-separated values with a header.
    Csv,
}

impl Format {
    /// The format a file name's extension implies (case-insensitive): `.jsonl`, `.ndjson` and
    /// `.json` are JSON Lines, `.csv` is CSV (the names `FromStr` reads).
    pub fn from_path(path: &Path) -> Option<Self> {
        path.extension()?.to_str()?.parse().ok()
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.into())
    }
}

/// The error of parsing a [`Format`] name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown dataset format {0:?}; expected \"jsonl\" or \"csv\"")]
pub struct UnknownFormatName(pub String);

/// `FromStr`'s error for [`Format`] (strum's `parse_err_fn`).
fn unknown_format(name: &str) -> UnknownFormatName {
    UnknownFormatName(name.to_owned())
}

/// How to read a dataset.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// The format; `None` means "from the file extension" (required for [`Dataset::read_path`]
    /// only).
    pub format: Option<Format>,
    /// Drop malformed judgments (reported in [`Dataset::skipped`]) instead of failing. Problems
    /// with the file as a whole (missing file, CSV header) are still errors.
    pub skip_invalid: bool,
}

/// One judgment: the person preferred item `preferred` to item `rejected`, or (if `tie`) had
/// no preference between them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Judgment {
    /// 1-based line of the judgment in the file.
    pub line: usize,
    /// Item number of the preferred word (for a tie, the first one written).
    pub preferred: usize,
    /// Item number of the rejected word (for a tie, the second one written).
    pub rejected: usize,
    /// No preference: half a win each way.
    pub tie: bool,
    /// Who judged.
    pub annotator: Option<String>,
    /// Seconds the person took.
    pub time_s: Option<f64>,
    /// The judgment's id in the source (integers are kept as their decimal text).
    pub id: Option<String>,
}

/// A question the person saw and could not answer: a can't-tell record (JSON Lines only). Not a
/// judgment, and ignored by Bradley–Terry, but kept so that nothing the person said is lost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CannotTell {
    /// 1-based line of the record in the file.
    pub line: usize,
    /// The word shown on the left.
    pub left: Vec<String>,
    /// The word shown on the right.
    pub right: Vec<String>,
    /// Who looked.
    pub annotator: Option<String>,
    /// Seconds the person took.
    pub time_s: Option<f64>,
    /// The question's id (integers are kept as their decimal text).
    pub id: Option<String>,
}

/// A judgment dropped under [`ReadOptions::skip_invalid`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Skipped {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
    /// Why, as in the error message.
    pub reason: String,
}

/// A preference dataset: distinct words (items) and the judgments between them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Dataset {
    source: String,
    format: Format,
    items: Vec<Vec<String>>,
    judgments: Vec<Judgment>,
    cannot_tell: Vec<CannotTell>,
    skipped: Vec<Skipped>,
}

impl Dataset {
    /// Reads the file at `path`, in `opts.format` or else the format its extension implies.
    ///
    /// # Errors
    /// [`DatasetError::UnknownFormat`] if no format is given and the extension tells none,
    /// [`DatasetError::Io`] if the file cannot be opened or read, and the errors of
    /// [`Dataset::read`].
    pub fn read_path(path: &Path, opts: &ReadOptions) -> Result<Self, DatasetError> {
        let name = path.display().to_string();
        let Some(format) = opts.format.or_else(|| Format::from_path(path)) else {
            return Err(DatasetError::UnknownFormat { path: name });
        };
        let file = std::fs::File::open(path).map_err(|source| DatasetError::Io {
            path: name.clone(),
            source,
        })?;
        Self::read(BufReader::with_capacity(1 << 16, file), &name, format, opts)
    }

    /// Reads a dataset in `format` from `reader`; `source_name` is used in messages
    /// (`opts.format` is ignored).
    ///
    /// # Errors
    /// [`DatasetError::Invalid`] for the first malformed line (unless `opts.skip_invalid`),
    /// [`DatasetError::Empty`] if there are no judgments, [`DatasetError::AllInvalid`] if all
    /// were skipped, [`DatasetError::Io`] if reading fails.
    pub fn read(
        reader: impl BufRead,
        source_name: &str,
        format: Format,
        opts: &ReadOptions,
    ) -> Result<Self, DatasetError> {
        let mut b = Builder::new(source_name, opts.skip_invalid);
        match format {
            Format::Jsonl => jsonl::read(reader, &mut b)?,
            Format::Csv => csv_format::read(reader, &mut b)?,
        }
        b.finish(format)
    }

    /// The distinct words, indexed by item number.
    pub fn items(&self) -> &[Vec<String>] {
        &self.items
    }

    /// The judgments, in file order.
    pub fn judgments(&self) -> &[Judgment] {
        &self.judgments
    }

    /// The can't-tell records (questions the person could not answer), in file order.
    pub fn cannot_tell(&self) -> &[CannotTell] {
        &self.cannot_tell
    }

    /// The judgments dropped under [`ReadOptions::skip_invalid`], in file order.
    pub fn skipped(&self) -> &[Skipped] {
        &self.skipped
    }

    /// The file (or source) name.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The format it was read in.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The distinct event names, in order of first appearance (the alphabet Σ actually used).
    pub fn event_names(&self) -> Vec<&str> {
        let mut seen = std::collections::HashSet::new();
        let mut out = Vec::new();
        for name in self.items.iter().flatten() {
            if seen.insert(name.as_str()) {
                out.push(name.as_str());
            }
        }
        out
    }

    /// Writes the judgments as canonical JSON Lines: fields in the order `preferred, rejected,
    /// tie, annotator, time_s, id`, `tie` only when true, absent options omitted, ids as strings;
    /// can't-tell records among them in file order. Reading the output back gives the same items,
    /// judgments and can't-tell records (up to line numbers).
    ///
    /// # Errors
    /// Any error of `w`.
    pub fn write_jsonl(&self, mut w: impl Write) -> io::Result<()> {
        let mut cannot = self.cannot_tell.iter().peekable();
        for j in &self.judgments {
            while let Some(c) = cannot.next_if(|c| c.line < j.line) {
                write_line(&mut w, &CannotTellRecord::from(c))?;
            }
            write_line(&mut w, &JudgmentRecord::of(self, j))?;
        }
        for c in cannot {
            write_line(&mut w, &CannotTellRecord::from(c))?;
        }
        w.flush()
    }
}

fn write_line(mut w: impl Write, line: &impl Serialize) -> io::Result<()> {
    serde_json::to_writer(&mut w, line).map_err(io::Error::other)?;
    w.write_all(b"\n")
}

/// A word as text: events joined by spaces, `(empty)` for the empty word.
pub fn word_text(word: &[String]) -> String {
    if word.is_empty() {
        "(empty)".to_owned()
    } else {
        word.join(" ")
    }
}

/// One judgment to add to a [`DatasetBuilder`], by word.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NewJudgment<'a> {
    /// The preferred word (for a tie, the first one shown).
    pub preferred: &'a [String],
    /// The rejected word (for a tie, the second one shown).
    pub rejected: &'a [String],
    /// No preference.
    pub tie: bool,
    /// Who judged.
    pub annotator: Option<&'a str>,
    /// Seconds the person took.
    pub time_s: Option<f64>,
    /// The judgment's id.
    pub id: Option<&'a str>,
}

/// Builds a [`Dataset`] in memory under the same rules as the file readers, so a labelling
/// tool or a simulated human hands its judgments over as data, not as text to parse back.
/// Judgment `i` (from 1) gets line `i`, the line it has in [`Dataset::write_jsonl`]'s output.
///
/// ```
/// use tp2p_prefs::{DatasetBuilder, NewJudgment};
/// let (a, b) = (vec!["pickup_box".to_owned()], vec![]);
/// let mut builder = DatasetBuilder::new("session");
/// builder.push(&NewJudgment { preferred: &a, rejected: &b, ..NewJudgment::default() })?;
/// let d = builder.build()?;
/// assert_eq!(d.items(), [a, b]);
/// # Ok::<(), tp2p_prefs::DatasetError>(())
/// ```
pub struct DatasetBuilder {
    inner: Builder,
}

impl DatasetBuilder {
    /// An empty dataset; `source` names it in messages and in [`Dataset::source`].
    pub fn new(source: &str) -> Self {
        Self {
            inner: Builder::new(source, false),
        }
    }

    /// Adds one judgment.
    ///
    /// # Errors
    /// [`DatasetError::Invalid`] for an empty or whitespace event name or a word compared with
    /// itself, naming the judgment's line.
    pub fn push(&mut self, j: &NewJudgment<'_>) -> Result<(), DatasetError> {
        let line = self.inner.judgments.len() + 1;
        for (field, word) in [("preferred", j.preferred), ("rejected", j.rejected)] {
            for name in word {
                check_event(field, name).map_err(|p| self.inner.fatal(line, 1, p))?;
            }
        }
        self.inner.add(Parsed {
            line,
            preferred: j.preferred,
            rejected: j.rejected,
            tie: j.tie,
            annotator: j.annotator.map(str::to_owned),
            time_s: j.time_s,
            id: j.id.map(str::to_owned),
        })
    }

    /// Judgments added so far.
    pub fn len(&self) -> usize {
        self.inner.judgments.len()
    }

    /// Whether nothing was added.
    pub fn is_empty(&self) -> bool {
        self.inner.judgments.is_empty()
    }

    /// The dataset (written as JSON Lines when a file is wanted).
    ///
    /// # Errors
    /// [`DatasetError::Empty`] without judgments.
    pub fn build(self) -> Result<Dataset, DatasetError> {
        self.inner.finish(Format::Jsonl)
    }
}

/// One judgment as parsed, before interning; events borrow from the line where possible.
struct Parsed<'a, S: AsRef<str>> {
    line: usize,
    preferred: &'a [S],
    rejected: &'a [S],
    tie: bool,
    annotator: Option<String>,
    time_s: Option<f64>,
    id: Option<String>,
}

/// Collects judgments from a reader and applies the rules shared by both formats.
struct Builder {
    file: String,
    skip_invalid: bool,
    interner: Interner,
    judgments: Vec<Judgment>,
    cannot_tell: Vec<CannotTell>,
    skipped: Vec<Skipped>,
    first_problem: Option<Problem>,
    retracted: bool,
}

impl Builder {
    fn new(file: &str, skip_invalid: bool) -> Self {
        Self {
            file: file.to_string(),
            skip_invalid,
            interner: Interner::default(),
            judgments: Vec::new(),
            cannot_tell: Vec::new(),
            skipped: Vec::new(),
            first_problem: None,
            retracted: false,
        }
    }

    /// Withdraws the latest judgment or can't-tell record with `id` (a retraction record at
    /// `line`).
    fn retract(&mut self, line: usize, id: String) -> Result<(), DatasetError> {
        let has = |x: &Option<String>| x.as_deref() == Some(id.as_str());
        let judgment = self.judgments.iter().rposition(|j| has(&j.id));
        let cannot = self.cannot_tell.iter().rposition(|c| has(&c.id));
        // Of the two, the later line (`None` orders first).
        let judgment_line = judgment.and_then(|i| self.judgments.get(i)).map(|j| j.line);
        let cannot_line = cannot.and_then(|i| self.cannot_tell.get(i)).map(|c| c.line);
        match (judgment, cannot) {
            (Some(i), _) if judgment_line > cannot_line => {
                self.judgments.remove(i);
                self.retracted = true;
                Ok(())
            }
            (_, Some(i)) => {
                self.cannot_tell.remove(i);
                Ok(())
            }
            _ => self.reject(line, 1, Problem::UnknownRetraction { id }),
        }
    }

    fn location(&self, line: usize, column: usize) -> Location {
        Location {
            file: self.file.clone(),
            line,
            column,
        }
    }

    /// An error that is never skipped (e.g. in the CSV header).
    fn fatal(&self, line: usize, column: usize, problem: Problem) -> DatasetError {
        DatasetError::Invalid {
            at: self.location(line, column),
            problem,
        }
    }

    /// A malformed judgment: skipped if allowed, else the error.
    fn reject(&mut self, line: usize, column: usize, problem: Problem) -> Result<(), DatasetError> {
        if !self.skip_invalid {
            return Err(self.fatal(line, column, problem));
        }
        self.skipped.push(Skipped {
            line,
            column,
            reason: problem.to_string(),
        });
        if self.first_problem.is_none() {
            self.first_problem = Some(problem);
        }
        Ok(())
    }

    fn io(&self, source: io::Error) -> DatasetError {
        DatasetError::Io {
            path: self.file.clone(),
            source,
        }
    }

    fn add<S: AsRef<str>>(&mut self, p: Parsed<'_, S>) -> Result<(), DatasetError> {
        if let Some(problem) = self_comparison(p.preferred, p.rejected) {
            return self.reject(p.line, 1, problem);
        }
        let preferred = self.interner.word(p.preferred.iter().map(AsRef::as_ref));
        let rejected = self.interner.word(p.rejected.iter().map(AsRef::as_ref));
        self.judgments.push(Judgment {
            line: p.line,
            preferred,
            rejected,
            tie: p.tie,
            annotator: p.annotator,
            time_s: p.time_s,
            id: p.id,
        });
        Ok(())
    }

    fn finish(self, format: Format) -> Result<Dataset, DatasetError> {
        if self.judgments.is_empty() {
            return Err(match (self.first_problem, self.skipped.first()) {
                (Some(reason), Some(first)) => DatasetError::AllInvalid {
                    file: self.file,
                    skipped: self.skipped.len(),
                    line: first.line,
                    reason,
                },
                _ => DatasetError::Empty { file: self.file },
            });
        }
        let mut items = self.interner.into_items();
        let mut judgments = self.judgments;
        if self.retracted {
            items = renumber(items, &mut judgments);
        }
        Ok(Dataset {
            source: self.file,
            format,
            items,
            judgments,
            cannot_tell: self.cannot_tell,
            skipped: self.skipped,
        })
    }
}

/// The rule against comparing a word with itself (which carries no information), shared by
/// every reader.
fn self_comparison<S: AsRef<str>>(preferred: &[S], rejected: &[S]) -> Option<Problem> {
    let same = preferred.len() == rejected.len()
        && preferred
            .iter()
            .zip(rejected)
            .all(|(a, b)| a.as_ref() == b.as_ref());
    same.then(|| self_comparison_of(preferred.iter().map(AsRef::as_ref)))
}

/// The problem of a judgment comparing `word` (its event names) with itself.
fn self_comparison_of<'a>(word: impl Iterator<Item = &'a str>) -> Problem {
    let word: Vec<&str> = word.collect();
    let word = if word.is_empty() {
        "the empty word".to_string()
    } else {
        word.join(" ")
    };
    Problem::SelfComparison { word }
}

/// Renumbers items in order of first appearance in `judgments` and drops items no judgment
/// uses (left by retracted lines), so a dataset reads as if retracted lines were absent.
fn renumber(items: Vec<Vec<String>>, judgments: &mut [Judgment]) -> Vec<Vec<String>> {
    let mut new_of = vec![usize::MAX; items.len()];
    let mut order = Vec::new();
    let mut map = |old: usize| {
        let slot = new_of.get_mut(old)?;
        if *slot == usize::MAX {
            *slot = order.len();
            order.push(old);
        }
        Some(*slot)
    };
    for j in judgments.iter_mut() {
        j.preferred = map(j.preferred).unwrap_or(j.preferred);
        j.rejected = map(j.rejected).unwrap_or(j.rejected);
    }
    let mut items: Vec<Option<Vec<String>>> = items.into_iter().map(Some).collect();
    order
        .into_iter()
        .filter_map(|old| items.get_mut(old).and_then(Option::take))
        .collect()
}

/// 1-based character column of the byte at 1-based byte column `byte_col` of `line`
/// (`serde_json` counts bytes).
fn char_column(line: &str, byte_col: usize) -> usize {
    line.char_indices()
        .take_while(|&(i, _)| i < byte_col)
        .count()
        .max(1)
}

/// `bytes` as UTF-8, or the 1-based character column of the first invalid byte.
fn utf8(bytes: &[u8]) -> Result<&str, usize> {
    std::str::from_utf8(bytes).map_err(|e| {
        let valid = bytes.get(..e.valid_up_to()).unwrap_or_default();
        String::from_utf8_lossy(valid).chars().count() + 1
    })
}

/// Checks one event name (shared by both formats' rules; CSV names are whitespace-split).
fn check_event(field: &'static str, name: &str) -> Result<(), Problem> {
    if name.is_empty() {
        return Err(Problem::EmptyEvent { field });
    }
    if name.chars().any(char::is_whitespace) {
        return Err(Problem::WhitespaceInEvent {
            field,
            event: name.to_string(),
        });
    }
    Ok(())
}

impl tp2p_fault::Classify for UnknownFormatName {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}
