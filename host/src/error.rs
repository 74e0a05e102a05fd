//! Errors of the host tools, and the exit code each one maps to.
//!
//! Every variant says whether the *input* was at fault ([`Exit::BadInput`], exit 2: a missing or
//! corrupt file, an unknown event, a bad parameter) or the run failed for another reason
//! ([`Exit::Failure`], exit 1: a disk error, an internal check), so scripts can tell
//! "fix your command" from "try again".

use std::io;
use std::path::PathBuf;

use tp2p_monitor::{BuildError, LoadError, ParamError, StoreError};

/// Process exit status of the `tp2p` tool (stable; documented in `docs/cli.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Exit {
    /// Success (also when stdout was closed early, e.g. `tp2p dot t.wfa | head`).
    Success = 0,
    /// A runtime failure: I/O other than reading the named input, an internal check, or a
    /// command that is not available yet.
    Failure = 1,
    /// Bad usage or bad input: clap's usage errors, unreadable or invalid input files, invalid
    /// parameters, unknown events.
    BadInput = 2,
}

impl Exit {
    /// The numeric code.
    pub const fn code(self) -> u8 {
        self as u8
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> Self {
        Self::from(e.code())
    }
}

/// Errors of the host library. Messages are lower-case fragments meant to be printed as a chain
/// (`error: {:#}` with anyhow), so each variant names its own context and leaves the cause to
/// its source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HostError {
    /// A named input file could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// An output file could not be written.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: io::Error,
    },
    /// Writing to stdout or stderr failed (a closed pipe is reported as success by the binary).
    #[error("cannot write output")]
    Output(#[source] io::Error),
    /// A task file does not load; the source is the monitor's own [`LoadError`].
    #[error("cannot load task file {}", path.display())]
    Load {
        /// The file.
        path: PathBuf,
        /// What the monitor found wrong.
        #[source]
        source: LoadError,
    },
    /// `--progress` is not a valid progress factor.
    #[error("invalid --progress {value}")]
    Progress {
        /// The value given.
        value: f64,
        /// Why it was refused.
        #[source]
        source: ParamError,
    },
    /// `--stationary` is not a valid stationary factor.
    #[error("invalid --stationary {value}")]
    Stationary {
        /// The value given.
        value: f64,
        /// Why it was refused.
        #[source]
        source: ParamError,
    },
    /// The event sequence to compile is empty.
    #[error("the event sequence is empty; a task needs at least one event")]
    EmptySequence,
    /// An event name is empty (e.g. `--sequence a,,b`).
    #[error("event name {position} of the {what} is empty")]
    EmptyEventName {
        /// 1-based position of the name.
        position: usize,
        /// Which list it is in ("sequence" or "vocabulary").
        what: &'static str,
    },
    /// The task is larger than the host tools support.
    #[error("the {what} has {found} entries; the host tools support at most {capacity}")]
    TooLarge {
        /// "sequence" or "vocabulary".
        what: &'static str,
        /// Its size.
        found: usize,
        /// The limit ([`crate::export::HOST_CAPACITY`]).
        capacity: usize,
    },
    /// The monitor refused to build the automaton.
    #[error("cannot build the task automaton")]
    Build(#[source] BuildError),
    /// An event name given to `score` is not in the task's vocabulary.
    #[error(
        "unknown event {name:?} (event {position}); the task's events are: {known} \
         (use -, eps or ε for the empty event)"
    )]
    UnknownEvent {
        /// The name given.
        name: String,
        /// 1-based position among the events given.
        position: usize,
        /// The vocabulary, comma-separated (shortened when long).
        known: String,
    },
    /// The output path is one of the inputs.
    #[error("refusing to overwrite the input {} with the output", path.display())]
    OverwritesInput {
        /// The path given as both.
        path: PathBuf,
    },
    /// Encoding the task failed (a bug: the host buffer is sized from the task).
    #[error("cannot encode the task file")]
    Encode(#[source] StoreError),
    /// The bytes just encoded do not load back (a bug in the writer or the format).
    #[error("the encoded task file does not load back")]
    Verify(#[source] LoadError),
    /// The encoded bytes load back as a different task (a bug in the writer or the format).
    #[error("the encoded task file loads back as a different task")]
    RoundTrip,
    /// The written file differs from the encoded bytes (disk or filesystem trouble).
    #[error("{} does not read back as written", path.display())]
    ReadBack {
        /// The file.
        path: PathBuf,
    },
    /// Reward-shaping constants were refused by the monitor.
    #[error("invalid reward shaping")]
    Shape(#[source] tp2p_monitor::ShapeError),
    /// JSON output could not be produced.
    #[error("cannot produce JSON output")]
    Json(#[source] serde_json::Error),
    /// A preference dataset could not be read (the message names `file:line:column`).
    #[error(transparent)]
    Dataset(#[from] crate::prefs::DatasetError),
    /// Bradley–Terry fitting failed.
    #[error("cannot fit Bradley–Terry")]
    Fit(#[source] crate::bt::FitError),
    /// `alpha = 0` on data whose maximum-likelihood estimate does not exist.
    #[error(
        "{dataset}: the maximum-likelihood estimate does not exist (alpha = 0): {reason}; use \
         alpha > 0 (the default, map with alpha = 0.5, is a N(0, 1) prior on the scores)"
    )]
    NoMle {
        /// The dataset.
        dataset: String,
        /// Which items never lose / never win, components.
        reason: String,
    },
    /// A transition-system file is invalid (the message names the file and field).
    #[error(transparent)]
    System(#[from] crate::plan::graph::SystemError),
    /// The planner could not answer (budget) or cannot price the rewards (step cost).
    #[error("cannot plan")]
    Plan(#[source] crate::plan::PlanError),
    /// The search finished: no run follows the task (the report says more).
    #[error(
        "no plan: no run of the system satisfies the {objective} objective ({expanded} product \
         states searched)"
    )]
    NoPlan {
        /// The objective's name.
        objective: &'static str,
        /// Product states searched.
        expanded: usize,
    },
    /// `tp2p monitor`, `emit` or `watch` failed.
    #[error(transparent)]
    Ipc(#[from] crate::ipc_cmd::IpcCmdError),
    /// The top-ranked behaviour is the empty word, which is not a task.
    #[error(
        "{dataset}: the top-ranked behaviour is the empty word (nothing happened); there is no sigma_max to compile"
    )]
    EmptySigmaMax {
        /// The dataset.
        dataset: String,
    },
    /// The learner refused its settings or could not write its files.
    #[error("learner")]
    Learn(#[from] tp2p_learn::LearnError),
}

/// Reading a named input: a missing, unreadable or invalid file is the input's fault.
fn io_exit(e: &io::Error) -> Exit {
    match e.kind() {
        io::ErrorKind::NotFound
        | io::ErrorKind::PermissionDenied
        | io::ErrorKind::IsADirectory
        | io::ErrorKind::InvalidInput
        | io::ErrorKind::InvalidData => Exit::BadInput,
        _ => Exit::Failure,
    }
}

impl HostError {
    /// Which exit code this error maps to.
    pub fn exit(&self) -> Exit {
        match self {
            Self::Read { source, .. } => io_exit(source),
            Self::Load { .. }
            | Self::Progress { .. }
            | Self::Stationary { .. }
            | Self::EmptySequence
            | Self::EmptyEventName { .. }
            | Self::TooLarge { .. }
            | Self::Build(_)
            | Self::UnknownEvent { .. }
            | Self::OverwritesInput { .. }
            | Self::NoMle { .. }
            | Self::EmptySigmaMax { .. }
            | Self::System(_) => Exit::BadInput,
            Self::Plan(e) => match e {
                crate::plan::PlanError::Budget { .. } => Exit::Failure,
                _ => Exit::BadInput,
            },
            Self::Dataset(e) => match e {
                crate::prefs::DatasetError::Io { source, .. } => io_exit(source),
                _ => Exit::BadInput,
            },
            Self::Fit(e) => match e {
                crate::bt::FitError::Params(_) | crate::bt::FitError::NoMle { .. } => {
                    Exit::BadInput
                }
                _ => Exit::Failure,
            },
            Self::Ipc(e) => e.exit(),
            Self::Learn(e) => match e {
                tp2p_learn::LearnError::Write { source, .. } => io_exit(source),
                tp2p_learn::LearnError::Figure { .. } => Exit::Failure,
                _ => Exit::BadInput,
            },
            Self::Write { .. }
            | Self::NoPlan { .. }
            | Self::Output(_)
            | Self::Encode(_)
            | Self::Verify(_)
            | Self::RoundTrip
            | Self::ReadBack { .. }
            | Self::Shape(_)
            | Self::Json(_) => Exit::Failure,
        }
    }

    /// Whether the input was at fault (exit 2) rather than the run (exit 1).
    pub fn is_bad_input(&self) -> bool {
        self.exit() == Exit::BadInput
    }

    /// Whether this is a write to a closed pipe (`tp2p dot t.wfa | head`), which the binary
    /// treats as success.
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, Self::Output(e) if e.kind() == io::ErrorKind::BrokenPipe)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_split_input_from_runtime() {
        let missing = HostError::Read {
            path: "x".into(),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        assert_eq!(missing.exit(), Exit::BadInput);
        let disk = HostError::Read {
            path: "x".into(),
            source: io::Error::other("disk on fire"),
        };
        assert_eq!(disk.exit(), Exit::Failure);
        assert_eq!(HostError::RoundTrip.exit().code(), 1);
        assert_eq!(HostError::EmptySequence.exit().code(), 2);
        assert!(HostError::Output(io::Error::from(io::ErrorKind::BrokenPipe)).is_broken_pipe());
        assert!(!HostError::Output(io::Error::other("x")).is_broken_pipe());
    }
}
