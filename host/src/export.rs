//! Compiling `sigma_max` into the monitor's task file, and reading one back: inspect, score, DOT.
//!
//! The automaton is the accepting WFA `A^max` of the paper's Def. 4.3: for
//! `sigma_max = s_0 … s_{n−1}` a chain of states `q0 … qn`, where from `q_i` the event `s_i`
//! moves to `q_{i+1}` with weight `p > 1` and every other event stays with weight `0 < c < 1`,
//! so `f(sigma_max) = p^n` is the unique maximum (Lemma 4.4). The file is the postcard encoding
//! of [`tp2p_monitor::TaskFile`] (`docs/format.md`); everything here goes through the monitor's
//! own `store`/`load`, so the host can never write a file the monitor would read differently.
//!
//! The host uses larger capacities ([`HOST_CAPACITY`]) than firmware
//! ([`FIRMWARE_CAPACITY`]); [`Compiled::fits_capacity`] tells whether a firmware monitor with
//! the default capacity will accept a task.

use std::fmt::{self, Write as _};
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tp2p_monitor::format::KIND_ACCEPTING;
use tp2p_monitor::{
    AcceptingWfa, Event, FORMAT_MAGIC, FORMAT_VERSION, LoadError, ParamError, Params, StepKind,
    TaskFile,
};

use crate::error::HostError;

/// Largest vocabulary and `sigma_max` the host tools handle.
pub const HOST_CAPACITY: usize = 1024;
/// The capacity of a firmware monitor built with the default `TaskFile` type; larger tasks are
/// refused there.
pub const FIRMWARE_CAPACITY: usize = tp2p_monitor::format::DEFAULT_CAPACITY;
/// Tokens that `score` reads as the empty event ε, unless the vocabulary has an event so named.
pub const EPSILON_TOKENS: [&str; 3] = ["-", "eps", "ε"];

/// The task file type the host reads and writes.
pub type HostTask<'a> = TaskFile<'a, HOST_CAPACITY, HOST_CAPACITY>;

/// Validates `p` and `c`, naming the offending flag (`--progress` / `--stationary`) on error.
///
/// # Errors
/// [`HostError::Progress`] or [`HostError::Stationary`].
pub fn params(progress: f64, stationary: f64) -> Result<Params, HostError> {
    Params::new(progress, stationary).map_err(|source| match source {
        ParamError::Stationary => HostError::Stationary {
            value: stationary,
            source,
        },
        _ => HostError::Progress {
            value: progress,
            source,
        },
    })
}

/// Splits a `--sequence a,b,c` argument into event names (whitespace around names is trimmed).
///
/// # Errors
/// [`HostError::EmptySequence`] for an empty argument, [`HostError::EmptyEventName`] for an
/// empty name between commas.
pub fn parse_sequence(arg: &str) -> Result<Vec<String>, HostError> {
    if arg.trim().is_empty() {
        return Err(HostError::EmptySequence);
    }
    parse_names(arg, "sequence")
}

/// Splits a comma-separated list of event names (`--events a,b`); `what` names the list in
/// errors.
///
/// # Errors
/// [`HostError::EmptyEventName`] for an empty name between commas.
pub fn parse_names(arg: &str, what: &'static str) -> Result<Vec<String>, HostError> {
    let names: Vec<String> = arg.split(',').map(|s| s.trim().to_owned()).collect();
    check_names(&names, what)?;
    Ok(names)
}

fn check_names(names: &[String], what: &'static str) -> Result<(), HostError> {
    match names.iter().position(String::is_empty) {
        Some(i) => Err(HostError::EmptyEventName {
            position: i + 1,
            what,
        }),
        None => Ok(()),
    }
}

/// A compiled task: the vocabulary (`vocabulary()[i]` names event `i`) and the accepting WFA of
/// `sigma_max`. Owned, so it outlives the bytes it was loaded from.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    vocabulary: Vec<String>,
    wfa: AcceptingWfa<HOST_CAPACITY>,
}

/// Compiles `names` (`sigma_max`, by event name) into its accepting WFA.
///
/// The vocabulary is the distinct names of `names` in order of first appearance, then every
/// name of `vocabulary_extra` not already in it (when compiling from a dataset: all other events
/// seen there, so the monitor recognises off-task events instead of refusing them).
///
/// # Errors
/// [`HostError::EmptySequence`], [`HostError::EmptyEventName`], [`HostError::TooLarge`] past
/// [`HOST_CAPACITY`], [`HostError::Build`] if the monitor refuses the automaton.
pub fn compile_sequence(
    names: &[String],
    vocabulary_extra: &[String],
    params: Params,
) -> Result<Compiled, HostError> {
    if names.is_empty() {
        return Err(HostError::EmptySequence);
    }
    check_names(names, "sequence")?;
    check_names(vocabulary_extra, "vocabulary")?;
    if names.len() > HOST_CAPACITY {
        return Err(HostError::TooLarge {
            what: "sequence",
            found: names.len(),
            capacity: HOST_CAPACITY,
        });
    }
    let mut vocabulary: Vec<String> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for name in names.iter().chain(vocabulary_extra) {
        if !index.contains_key(name.as_str()) {
            index.insert(name.as_str(), vocabulary.len());
            vocabulary.push(name.clone());
        }
    }
    let too_large = || HostError::TooLarge {
        what: "vocabulary",
        found: vocabulary.len(),
        capacity: HOST_CAPACITY,
    };
    if vocabulary.len() > HOST_CAPACITY {
        return Err(too_large());
    }
    let n_events = u16::try_from(vocabulary.len()).map_err(|_| too_large())?;
    let mut events = Vec::with_capacity(names.len());
    for name in names {
        // Every name of the sequence was inserted above, and ids are below HOST_CAPACITY.
        let id = index
            .get(name.as_str())
            .and_then(|&i| u16::try_from(i).ok())
            .ok_or_else(too_large)?;
        events.push(Event::new(id));
    }
    let wfa = AcceptingWfa::new(&events, n_events, params).map_err(HostError::Build)?;
    Ok(Compiled { vocabulary, wfa })
}

impl Compiled {
    /// Decodes a task file with the monitor's own loader.
    ///
    /// # Errors
    /// The monitor's [`LoadError`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LoadError> {
        let task = HostTask::load(bytes)?;
        Ok(Self {
            vocabulary: task.vocabulary().iter().map(|&s| s.to_owned()).collect(),
            wfa: task.wfa().clone(),
        })
    }

    /// The task as the monitor's [`TaskFile`] type, borrowing the names.
    ///
    /// # Errors
    /// [`HostError::Verify`] if the monitor refuses the vocabulary (cannot happen for a
    /// `Compiled` built here).
    pub fn task_file(&self) -> Result<HostTask<'_>, HostError> {
        let names: Vec<&str> = self.vocabulary.iter().map(String::as_str).collect();
        TaskFile::new(&names, self.wfa.clone()).map_err(HostError::Verify)
    }

    /// Encodes the task file, then loads the bytes back with [`TaskFile::load`] and checks that
    /// they describe this very task.
    ///
    /// # Errors
    /// [`HostError::Encode`], [`HostError::Verify`] or [`HostError::RoundTrip`] (all would be bugs).
    pub fn to_bytes(&self) -> Result<Vec<u8>, HostError> {
        let task = self.task_file()?;
        let mut buf = vec![0u8; task.encoded_len_bound()];
        let len = task.store(&mut buf).map_err(HostError::Encode)?.len();
        buf.truncate(len);
        let same = HostTask::load(&buf).map_err(HostError::Verify)? == task;
        if !same {
            return Err(HostError::RoundTrip);
        }
        Ok(buf)
    }

    /// The event names; `vocabulary()[i]` names event `i`.
    pub fn vocabulary(&self) -> &[String] {
        &self.vocabulary
    }

    /// The automaton.
    pub fn wfa(&self) -> &AcceptingWfa<HOST_CAPACITY> {
        &self.wfa
    }

    /// `p` and `c`.
    pub fn params(&self) -> Params {
        *self.wfa.params()
    }

    /// `sigma_max` as event ids.
    pub fn sigma_max(&self) -> &[Event] {
        self.wfa.sigma_max()
    }

    /// `sigma_max` as event names.
    pub fn sigma_max_names(&self) -> Vec<&str> {
        self.sigma_max()
            .iter()
            .map(|&e| self.name(e).unwrap_or("?"))
            .collect()
    }

    /// The name of `e` (`None` for ε and ids outside the vocabulary).
    pub fn name(&self, e: Event) -> Option<&str> {
        self.vocabulary.get(e.index()?).map(String::as_str)
    }

    /// The id of the event called `name`.
    pub fn event(&self, name: &str) -> Option<Event> {
        let i = self.vocabulary.iter().position(|n| n == name)?;
        u16::try_from(i).ok().map(Event::new)
    }

    /// `n`, the length of `sigma_max`.
    pub fn len(&self) -> usize {
        self.sigma_max().len()
    }

    /// Always `false`: a task has at least one event.
    pub fn is_empty(&self) -> bool {
        self.sigma_max().is_empty()
    }

    /// Whether a monitor with capacity `capacity` (for both the vocabulary and `sigma_max`)
    /// loads this task; firmware uses [`FIRMWARE_CAPACITY`].
    pub fn fits_capacity(&self, capacity: usize) -> bool {
        self.vocabulary.len() <= capacity && self.len() <= capacity
    }

    /// A warning for stderr when firmware with the default capacity would refuse the task.
    pub fn capacity_warning(&self) -> Option<String> {
        if self.fits_capacity(FIRMWARE_CAPACITY) {
            return None;
        }
        Some(format!(
            "the task has {} events and a sigma_max of length {}; firmware monitors with the \
             default capacity ({FIRMWARE_CAPACITY}) will refuse it",
            self.vocabulary.len(),
            self.len()
        ))
    }

    /// The summary printed by `inspect` and `compile --json`.
    pub fn summary(&self, path: Option<&Path>, file_size: usize) -> TaskSummary {
        let params = self.params();
        TaskSummary {
            path: path.map(|p| p.display().to_string()),
            file_size,
            magic: String::from_utf8_lossy(&FORMAT_MAGIC).into_owned(),
            format_version: FORMAT_VERSION,
            kind: "accepting",
            kind_tag: KIND_ACCEPTING,
            progress: params.progress(),
            stationary: params.stationary(),
            n_events: self.vocabulary.len(),
            vocabulary: self.vocabulary.clone(),
            sigma_len: self.len(),
            sigma_max: self
                .sigma_max()
                .iter()
                .map(|&e| SigmaEvent {
                    id: e.id(),
                    name: self.name(e).unwrap_or("?").to_owned(),
                })
                .collect(),
            n_states: self.wfa.n_states(),
            max_score: self.wfa.max_score(),
            fits_default_capacity: self.fits_capacity(FIRMWARE_CAPACITY),
        }
    }
}

/// One event of `sigma_max` in a [`TaskSummary`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SigmaEvent {
    /// Event id (index into the vocabulary).
    pub id: u16,
    /// Event name.
    pub name: String,
}

/// What a task file holds; the JSON of `tp2p inspect --json` and `tp2p compile --json`
/// (field names are stable, see `docs/cli.md`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskSummary {
    /// The file, when there is one.
    pub path: Option<String>,
    /// Size of the encoded task file in bytes.
    pub file_size: usize,
    /// Header magic, `"TP2P"`.
    pub magic: String,
    /// Header format version.
    pub format_version: u16,
    /// Automaton kind, `"accepting"` (Def. 4.3).
    pub kind: &'static str,
    /// Header kind tag (0 for accepting).
    pub kind_tag: u8,
    /// Progress factor `p`.
    pub progress: f64,
    /// Stationary factor `c`.
    pub stationary: f64,
    /// Vocabulary size.
    pub n_events: usize,
    /// Event names by id.
    pub vocabulary: Vec<String>,
    /// `n`, the length of `sigma_max`.
    pub sigma_len: usize,
    /// `sigma_max`.
    pub sigma_max: Vec<SigmaEvent>,
    /// `n + 1`.
    pub n_states: usize,
    /// `f(sigma_max) = p^n`.
    pub max_score: f64,
    /// Whether firmware with the default capacity loads it.
    pub fits_default_capacity: bool,
}

impl fmt::Display for TaskSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(path) = &self.path {
            writeln!(f, "file        {path} ({} bytes)", self.file_size)?;
        } else {
            writeln!(f, "size        {} bytes", self.file_size)?;
        }
        writeln!(
            f,
            "format      {} version {}, kind {} ({})",
            self.magic, self.format_version, self.kind_tag, self.kind
        )?;
        let names: Vec<&str> = self.sigma_max.iter().map(|e| e.name.as_str()).collect();
        let ids: Vec<String> = self.sigma_max.iter().map(|e| e.id.to_string()).collect();
        writeln!(
            f,
            "sigma_max   {} (length {})",
            names.join(" → "),
            self.sigma_len
        )?;
        writeln!(f, "ids         {}", ids.join(" "))?;
        writeln!(
            f,
            "states      {} (q0 … q{}, q{} accepting)",
            self.n_states, self.sigma_len, self.sigma_len
        )?;
        writeln!(f, "p           {}", self.progress)?;
        writeln!(f, "c           {}", self.stationary)?;
        writeln!(f, "max score   {} (p^{})", self.max_score, self.sigma_len)?;
        if self.fits_default_capacity {
            writeln!(
                f,
                "firmware    fits the default capacity ({FIRMWARE_CAPACITY})"
            )?;
        } else {
            writeln!(
                f,
                "firmware    exceeds the default capacity ({FIRMWARE_CAPACITY}); firmware will refuse it"
            )?;
        }
        writeln!(f, "vocabulary  {} events", self.n_events)?;
        let width = self.n_events.saturating_sub(1).to_string().len();
        for (i, name) in self.vocabulary.iter().enumerate() {
            writeln!(f, "  {i:>width$}  {name}")?;
        }
        Ok(())
    }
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
/// [`HostError::Read`] or [`HostError::Load`], both naming the file.
pub fn read_task(path: &Path) -> Result<LoadedTask, HostError> {
    let bytes = fs::read(path).map_err(|source| HostError::Read {
        path: path.to_owned(),
        source,
    })?;
    let task = Compiled::from_bytes(&bytes).map_err(|source| HostError::Load {
        path: path.to_owned(),
        source,
    })?;
    Ok(LoadedTask {
        path: path.to_owned(),
        size: bytes.len(),
        task,
    })
}

/// `tp2p inspect`: what the task file at `path` holds.
///
/// # Errors
/// As [`read_task`].
pub fn inspect(path: &Path) -> Result<TaskSummary, HostError> {
    let loaded = read_task(path)?;
    Ok(loaded.task.summary(Some(path), loaded.size))
}

/// [`inspect`] on bytes already in memory.
///
/// # Errors
/// The monitor's [`LoadError`].
pub fn inspect_bytes(bytes: &[u8]) -> Result<TaskSummary, LoadError> {
    Ok(Compiled::from_bytes(bytes)?.summary(None, bytes.len()))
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
/// [`HostError::OverwritesInput`].
pub fn check_not_input(output: &Path, inputs: &[&Path]) -> Result<(), HostError> {
    if inputs.iter().any(|input| same_file(input, output)) {
        return Err(HostError::OverwritesInput {
            path: output.to_owned(),
        });
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, flushed to disk,
/// read back, then renamed over `path`. On any failure `path` is untouched and the temporary
/// file removed. Refuses to write over any of `inputs`.
///
/// # Errors
/// [`HostError::OverwritesInput`], [`HostError::Write`], [`HostError::ReadBack`].
pub fn write_atomic(path: &Path, bytes: &[u8], inputs: &[&Path]) -> Result<(), HostError> {
    check_not_input(path, inputs)?;
    let write_err = |source| HostError::Write {
        path: path.to_owned(),
        source,
    };
    let Some(file_name) = path.file_name() else {
        return Err(write_err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the output path has no file name",
        )));
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut attempt = 0u32;
    let (tmp, mut file) = loop {
        let tmp = dir.join(format!(
            ".{}.tmp{}-{attempt}",
            file_name.to_string_lossy(),
            std::process::id()
        ));
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(file) => break (tmp, file),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                attempt += 1;
            }
            Err(e) => return Err(write_err(e)),
        }
    };
    let result = (|| {
        file.write_all(bytes).map_err(write_err)?;
        file.sync_all().map_err(write_err)?;
        drop(file);
        if fs::read(&tmp).map_err(write_err)? != bytes {
            return Err(HostError::ReadBack {
                path: path.to_owned(),
            });
        }
        fs::rename(&tmp, path).map_err(write_err)
    })();
    if result.is_err() {
        // Best effort: the error being reported matters more than a failed cleanup.
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Encodes `task` (checked by loading it back) and writes it atomically to `path`, refusing to
/// overwrite any of `inputs`. Returns the file size.
///
/// # Errors
/// As [`Compiled::to_bytes`] and [`write_atomic`].
pub fn write_task(path: &Path, task: &Compiled, inputs: &[&Path]) -> Result<usize, HostError> {
    let bytes = task.to_bytes()?;
    write_atomic(path, &bytes, inputs)?;
    Ok(bytes.len())
}

/// What one event did, as printed by `tp2p score` (lower-case in JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// The next event of `sigma_max`: the score was multiplied by `p`.
    Advanced,
    /// Any other event: the score was multiplied by `c`.
    Deviated,
    /// ε: nothing changed.
    Epsilon,
}

impl From<StepKind> for Kind {
    fn from(k: StepKind) -> Self {
        match k {
            StepKind::Advanced => Self::Advanced,
            StepKind::Deviated => Self::Deviated,
            StepKind::Epsilon => Self::Epsilon,
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Self::Advanced => "advanced",
            Self::Deviated => "deviated",
            Self::Epsilon => "epsilon",
        })
    }
}

/// One row of a [`ScoreReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreStep {
    /// The token as given.
    pub input: String,
    /// The event's name, `None` for ε.
    pub event: Option<String>,
    /// The event's id, `None` for ε.
    pub id: Option<u16>,
    /// What it did.
    pub kind: Kind,
    /// Progress `k` after it.
    pub progress: u16,
    /// `f` of the word so far.
    pub score: f64,
    /// `ln f` of the word so far.
    pub log_score: f64,
}

/// The JSON of `tp2p score --json` (stable, see `docs/cli.md`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreReport {
    /// The task file, when there is one.
    pub path: Option<String>,
    /// One row per event given.
    pub steps: Vec<ScoreStep>,
    /// `f(w)`.
    pub score: f64,
    /// `ln f(w)`.
    pub log_score: f64,
    /// Progress `k`.
    pub progress: u16,
    /// `n`, the length of `sigma_max`.
    pub n: u16,
    /// Whether `k = n`.
    pub done: bool,
    /// Off-task events `m` (so `f = p^k c^m`).
    pub deviations: u64,
    /// `f(sigma_max) = p^n`, the best possible score.
    pub max_score: f64,
}

/// The vocabulary for an error message, shortened when long.
fn known_events(task: &Compiled) -> String {
    const SHOWN: usize = 20;
    let v = task.vocabulary();
    let mut s = v
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if v.len() > SHOWN {
        let _ = write!(s, ", … ({} more)", v.len() - SHOWN);
    }
    s
}

/// Resolves event tokens: a vocabulary name is that event; otherwise `-`, `eps` and `ε` are the
/// empty event ε (which datasets never contain, but monitor streams may).
///
/// # Errors
/// [`HostError::UnknownEvent`] naming the token and listing the vocabulary.
pub fn resolve_events(task: &Compiled, tokens: &[String]) -> Result<Vec<Event>, HostError> {
    tokens
        .iter()
        .enumerate()
        .map(|(i, tok)| {
            task.event(tok)
                .or_else(|| {
                    EPSILON_TOKENS
                        .contains(&tok.as_str())
                        .then_some(Event::EPSILON)
                })
                .ok_or_else(|| HostError::UnknownEvent {
                    name: tok.clone(),
                    position: i + 1,
                    known: known_events(task),
                })
        })
        .collect()
}

/// `tp2p score`: runs the monitor over the events named by `tokens` (see [`resolve_events`]).
///
/// # Errors
/// [`HostError::UnknownEvent`].
pub fn score(task: &Compiled, tokens: &[String]) -> Result<ScoreReport, HostError> {
    let events = resolve_events(task, tokens)?;
    let mut m = task.wfa().monitor();
    let mut steps = Vec::with_capacity(events.len());
    for (i, (tok, &e)) in tokens.iter().zip(&events).enumerate() {
        // Ids come from the vocabulary, so the monitor accepts them; report it as unknown if not.
        let step = m.step(e).map_err(|_| HostError::UnknownEvent {
            name: tok.clone(),
            position: i + 1,
            known: known_events(task),
        })?;
        steps.push(ScoreStep {
            input: tok.clone(),
            event: task.name(e).map(str::to_owned),
            id: e.index().map(|_| e.id()),
            kind: step.kind.into(),
            progress: step.to,
            score: m.score(),
            log_score: m.log_score(),
        });
    }
    Ok(ScoreReport {
        path: None,
        steps,
        score: m.score(),
        log_score: m.log_score(),
        progress: m.progress(),
        n: m.len(),
        done: m.is_done(),
        deviations: m.state().deviations,
        max_score: task.wfa().max_score(),
    })
}

impl fmt::Display for ScoreReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let w = self
            .steps
            .iter()
            .map(|s| s.input.chars().count())
            .chain([5])
            .max()
            .unwrap_or(5);
        writeln!(
            f,
            "{:>3}  {:<w$}  {:<8}  {:>8}  {:>12}  {:>10}",
            "#", "event", "step", "progress", "score", "log-score"
        )?;
        for (i, s) in self.steps.iter().enumerate() {
            writeln!(
                f,
                "{:>3}  {:<w$}  {:<8}  {:>8}  {:>12}  {:>10.6}",
                i + 1,
                s.input,
                s.kind,
                format!("{}/{}", s.progress, self.n),
                s.score,
                s.log_score
            )?;
        }
        writeln!(
            f,
            "score {} (log {:.6}), progress {}/{}{}, {} off-task, max {}",
            self.score,
            self.log_score,
            self.progress,
            self.n,
            if self.done { " done" } else { "" },
            self.deviations,
            self.max_score
        )
    }
}

/// Quotes a string for DOT.
fn dot_quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            _ => out.push(ch),
        }
    }
    out.push('"');
    out
}

/// Off-task self-loops list their events while short; longer lists are written `Σ∖{s_i}`.
const DOT_MAX_LISTED: usize = 4;
const DOT_MAX_LABEL: usize = 40;

/// `tp2p dot`: the automaton in Graphviz DOT, drawn like the paper's Figures 1 and 3: a
/// left-to-right chain `q0 … qn` with an entry arrow to `q0`, `qn` a double circle, progress
/// edges `s_i / p` and off-task self-loops `/ c` (ε loops are the identity and not drawn).
pub fn dot(task: &Compiled) -> String {
    let params = task.params();
    let (p, c) = (params.progress(), params.stationary());
    let names = task.sigma_max_names();
    let n = names.len();
    let mut s = String::new();
    // `write!` to a String cannot fail.
    let _ = writeln!(s, "digraph tp2p {{");
    let _ = writeln!(
        s,
        "  // accepting WFA of sigma_max = {}; p = {p}, c = {c}",
        names.join(" ").replace('\n', " ")
    );
    let _ = writeln!(s, "  rankdir=LR;");
    let _ = writeln!(s, "  node [shape=circle];");
    let _ = writeln!(s, "  start [shape=point, label=\"\"];");
    let _ = writeln!(s, "  start -> q0;");
    for i in 0..=n {
        let shape = if i == n { ", shape=doublecircle" } else { "" };
        let _ = writeln!(s, "  q{i} [label=\"q{i}\"{shape}];");
    }
    for i in 0..=n {
        let current = names.get(i).copied();
        let others: Vec<&str> = task
            .vocabulary()
            .iter()
            .map(String::as_str)
            .filter(|&v| Some(v) != current)
            .collect();
        if let Some(name) = current {
            let label = format!("{name} / {p}");
            let _ = writeln!(s, "  q{i} -> q{} [label={}];", i + 1, dot_quote(&label));
        }
        if others.is_empty() {
            continue;
        }
        let listed = others.join(", ");
        let label = if others.len() <= DOT_MAX_LISTED && listed.chars().count() <= DOT_MAX_LABEL {
            format!("{listed} / {c}")
        } else if let Some(name) = current {
            format!("Σ∖{{{name}}} / {c}")
        } else {
            format!("Σ / {c}")
        };
        let _ = writeln!(s, "  q{i} -> q{i} [label={}];", dot_quote(&label));
    }
    s.push_str("}\n");
    s
}

/// One behaviour scored by [`demo`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoBehaviour {
    /// What it shows.
    pub note: &'static str,
    /// The events (`ε` for the empty event).
    pub events: Vec<String>,
    /// Its score and progress.
    pub report: ScoreReport,
}

/// The output of `tp2p demo`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoReport {
    /// The compiled task.
    pub task: TaskSummary,
    /// Example behaviours and their scores.
    pub behaviours: Vec<DemoBehaviour>,
}

/// `tp2p demo`: compiles the paper's Example 2 (`sigma_max = pickup_box open_door`,
/// `p = 1.25`, `c = 0.75`) in memory and scores a few behaviours.
///
/// # Errors
/// Only on a bug (the inputs are fixed).
pub fn demo() -> Result<DemoReport, HostError> {
    let sequence = ["pickup_box".to_owned(), "open_door".to_owned()];
    let task = compile_sequence(&sequence, &[], Params::paper())?;
    let bytes = task.to_bytes()?;
    let cases: [(&str, &[&str]); 6] = [
        ("sigma_max itself: p^2", &["pickup_box", "open_door"]),
        (
            "one repeat: p·c·p (paper)",
            &["pickup_box", "pickup_box", "open_door"],
        ),
        ("ε changes nothing", &["pickup_box", "ε", "open_door"]),
        ("wrong order", &["open_door", "pickup_box"]),
        ("off-task only", &["open_door"]),
        ("nothing happened", &[]),
    ];
    let mut behaviours = Vec::with_capacity(cases.len());
    for (note, events) in cases {
        let events: Vec<String> = events.iter().map(|&e| e.to_owned()).collect();
        let report = score(&task, &events)?;
        behaviours.push(DemoBehaviour {
            note,
            events,
            report,
        });
    }
    Ok(DemoReport {
        task: task.summary(None, bytes.len()),
        behaviours,
    })
}

impl fmt::Display for DemoReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self
            .task
            .sigma_max
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        writeln!(
            f,
            "Paper Example 2: sigma_max = {}, p = {}, c = {} ({} states, {} bytes as a task file)",
            names.join(" → "),
            self.task.progress,
            self.task.stationary,
            self.task.n_states,
            self.task.file_size
        )?;
        let words: Vec<String> = self
            .behaviours
            .iter()
            .map(|b| crate::infer::word_text(&b.events))
            .collect();
        let w = words
            .iter()
            .map(|s| s.chars().count())
            .chain([9])
            .max()
            .unwrap_or(9);
        writeln!(
            f,
            "{:<w$}  {:>10}  {:>10}  {:>8}  note",
            "behaviour", "score", "log-score", "progress"
        )?;
        for (b, word) in self.behaviours.iter().zip(&words) {
            let r = &b.report;
            writeln!(
                f,
                "{word:<w$}  {:>10}  {:>10.6}  {:>8}  {}",
                r.score,
                r.log_score,
                format!("{}/{}{}", r.progress, r.n, if r.done { " ✓" } else { "" }),
                b.note
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
// The paper's values are exact binary fractions, so they are compared exactly.
#[allow(clippy::float_cmp, clippy::unreadable_literal)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|&s| s.to_owned()).collect()
    }

    #[test]
    fn vocabulary_is_first_appearance_then_extras() {
        let t = compile_sequence(
            &names(&["b", "a", "b"]),
            &names(&["c", "a", "d"]),
            Params::paper(),
        )
        .unwrap();
        assert_eq!(t.vocabulary(), names(&["b", "a", "c", "d"]).as_slice());
        let ids: Vec<u16> = t.sigma_max().iter().map(|e| e.id()).collect();
        assert_eq!(ids, [0, 1, 0]);
    }

    #[test]
    fn example2_scores_match_the_paper() {
        let t =
            compile_sequence(&names(&["pickup_box", "open_door"]), &[], Params::paper()).unwrap();
        let bytes = t.to_bytes().unwrap();
        let back = Compiled::from_bytes(&bytes).unwrap();
        assert_eq!(back, t);
        // Hand-computed: 1.25^2 and 1.25 * 0.75 * 1.25.
        assert_eq!(
            score(&back, &names(&["pickup_box", "open_door"]))
                .unwrap()
                .score,
            1.5625
        );
        let r = score(&back, &names(&["pickup_box", "pickup_box", "open_door"])).unwrap();
        assert_eq!(r.score, 1.171875);
        assert_eq!((r.progress, r.n, r.done, r.deviations), (2, 2, true, 1));
        let kinds: Vec<Kind> = r.steps.iter().map(|s| s.kind).collect();
        assert_eq!(kinds, [Kind::Advanced, Kind::Deviated, Kind::Advanced]);
    }

    #[test]
    fn epsilon_tokens_yield_to_vocabulary_names() {
        let t = compile_sequence(&names(&["eps", "b"]), &[], Params::paper()).unwrap();
        let r = score(&t, &names(&["eps", "-", "ε"])).unwrap();
        let kinds: Vec<Kind> = r.steps.iter().map(|s| s.kind).collect();
        assert_eq!(kinds, [Kind::Advanced, Kind::Epsilon, Kind::Epsilon]);
        assert_eq!(r.score, 1.25);
    }

    #[test]
    fn unknown_event_lists_vocabulary() {
        let t = compile_sequence(&names(&["a", "b"]), &[], Params::paper()).unwrap();
        let e = score(&t, &names(&["a", "zz"])).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("\"zz\"") && msg.contains("event 2") && msg.contains("a, b"));
        assert!(e.is_bad_input());
    }

    #[test]
    fn bad_params_name_the_flag() {
        let e = params(1.0, 0.5).unwrap_err();
        assert!(e.to_string().contains("--progress"));
        let e = params(1.5, 1.0).unwrap_err();
        assert!(e.to_string().contains("--stationary"));
        let e = params(f64::NAN, f64::NAN).unwrap_err();
        assert!(e.to_string().contains("--progress"));
    }

    #[test]
    fn sequence_parsing() {
        assert_eq!(parse_sequence(" a , b").unwrap(), names(&["a", "b"]));
        assert!(matches!(
            parse_sequence("  "),
            Err(HostError::EmptySequence)
        ));
        assert!(matches!(
            parse_sequence("a,,b"),
            Err(HostError::EmptyEventName { position: 2, .. })
        ));
    }

    #[test]
    fn capacity_warning_past_firmware_limit() {
        let extra: Vec<String> = (0..70).map(|i| format!("e{i}")).collect();
        let t = compile_sequence(&names(&["a"]), &extra, Params::paper()).unwrap();
        assert!(!t.fits_capacity(FIRMWARE_CAPACITY));
        assert!(t.capacity_warning().unwrap().contains("71 events"));
        // Firmware's default TaskFile refuses it, as the warning says.
        let bytes = t.to_bytes().unwrap();
        assert_eq!(
            TaskFile::<
                '_,
                { tp2p_monitor::format::DEFAULT_CAPACITY },
                { tp2p_monitor::format::DEFAULT_CAPACITY },
            >::load(&bytes),
            Err(LoadError::TooManyEvents { found: 71 })
        );
        let too_big: Vec<String> = (0..=HOST_CAPACITY).map(|i| format!("e{i}")).collect();
        assert!(matches!(
            compile_sequence(&names(&["a"]), &too_big, Params::paper()),
            Err(HostError::TooLarge {
                what: "vocabulary",
                ..
            })
        ));
    }

    #[test]
    fn dot_shortens_long_off_task_lists() {
        let extra: Vec<String> = (0..10).map(|i| format!("e{i}")).collect();
        let t = compile_sequence(&names(&["a", "b"]), &extra, Params::paper()).unwrap();
        let d = dot(&t);
        assert!(d.contains("q0 -> q0 [label=\"Σ∖{a} / 0.75\"];"), "{d}");
        assert!(d.contains("q2 -> q2 [label=\"Σ / 0.75\"];"), "{d}");
        assert!(d.contains("q1 -> q2 [label=\"b / 1.25\"];"), "{d}");
    }

    #[test]
    fn dot_quotes_names() {
        assert_eq!(dot_quote("a\"b\\c"), "\"a\\\"b\\\\c\"");
    }
}
