//! What a task file holds: the summary `tp2p inspect` and `tp2p compile --json` print.

use std::fmt;
use std::path::Path;

use serde::Serialize;
use tp2p_monitor::FORMAT_MAGIC;
use tp2p_monitor::FORMAT_VERSION;
use tp2p_monitor::format::KIND_ACCEPTING;

use crate::{Compiled, FIRMWARE_CAPACITY};

impl Compiled {
    /// The summary of this task, as a file of `file_size` bytes at `path` (if any).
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
            n_events: self.vocabulary().len(),
            vocabulary: self.vocabulary().to_vec(),
            sigma_len: self.len(),
            sigma_max: self
                .sigma_max()
                .iter()
                .map(|&e| SigmaEvent {
                    id: e.id(),
                    name: self.name(e).unwrap_or("?").to_owned(),
                })
                .collect(),
            n_states: self.wfa().n_states(),
            max_score: self.wfa().max_score(),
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
