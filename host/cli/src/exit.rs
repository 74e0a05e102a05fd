//! Exit codes of the `tp2p` tool and which errors map to which (stable; `docs/cli.md`).
//!
//! The libraries say what went wrong; only here is it decided whether that was the *input's*
//! fault ([`Exit::BadInput`], exit 2: a missing or corrupt file, an unknown event, a bad
//! parameter) or the run's ([`Exit::Failure`], exit 1: a disk error, an internal check), so
//! scripts can tell "fix your command" from "try again".

use std::io;

use tp2p_bt::{FitError, RankError};
use tp2p_ipc::IpcError;
use tp2p_label::rollouts::RolloutsError;
use tp2p_label::server::ServerError;
use tp2p_label::session::SessionError;
use tp2p_label::store::StoreError;
use tp2p_learn::LearnError;
use tp2p_plan::PlanError;
use tp2p_plan::graph::{ReadSystemError, SystemError};
use tp2p_prefs::DatasetError;
use tp2p_rollout::RolloutError;
use tp2p_task::{CompileError, ReadError, UnknownEvent, WriteError};
use tp2p_warehouse::WarehouseError;

/// Process exit status of the `tp2p` tool.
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

/// Bad usage that only the command line can name (a flag's value, a missing choice).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Usage(pub String);

/// Writing the command's output failed (a closed pipe is success).
#[derive(Debug, thiserror::Error)]
#[error("cannot write output")]
pub struct Output(#[source] pub io::Error);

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

fn fit_exit(e: &FitError) -> Exit {
    match e {
        FitError::Params(_) | FitError::NoMle { .. } => Exit::BadInput,
        _ => Exit::Failure,
    }
}

/// The answer file: unreadable or a line that is no record is the input's fault.
fn store_exit(e: &StoreError) -> Exit {
    match e {
        StoreError::Io { source, .. } => io_exit(source),
        StoreError::Line { .. } | StoreError::NotRegular { .. } => Exit::BadInput,
    }
}

fn session_exit(e: &SessionError) -> Exit {
    match e {
        SessionError::Store(s) => store_exit(s),
        SessionError::Resume { .. } => Exit::BadInput,
        SessionError::UnknownLease(_)
        | SessionError::NotYours(_)
        | SessionError::Expired { .. }
        | SessionError::BudgetSpent(_) => Exit::Failure,
    }
}

/// The exit code of an error of `tp2p-label` (`tp2p label`), if it is one.
fn label_exit(e: &(dyn std::error::Error + 'static)) -> Option<Exit> {
    if let Some(e) = e.downcast_ref::<RolloutsError>() {
        return Some(match e {
            RolloutsError::File(RolloutError::Io { source, .. }) => io_exit(source),
            _ => Exit::BadInput,
        });
    }
    if let Some(e) = e.downcast_ref::<StoreError>() {
        return Some(store_exit(e));
    }
    if let Some(e) = e.downcast_ref::<SessionError>() {
        return Some(session_exit(e));
    }
    e.downcast_ref::<ServerError>().map(|e| match e {
        ServerError::Session(s) => session_exit(s),
        // A video of the rollouts that is missing or not a regular file: the input's fault.
        ServerError::Media(_) => Exit::BadInput,
        _ => Exit::Failure,
    })
}

/// The learner's settings are the input's fault; its files and figure are the run's.
fn learn_exit(e: &LearnError) -> Exit {
    match e {
        LearnError::Write { source, .. } => io_exit(source),
        LearnError::Figure { .. } => Exit::Failure,
        _ => Exit::BadInput,
    }
}

/// The exit code of one error of the libraries, if it is one of theirs.
fn library_exit(e: &(dyn std::error::Error + 'static)) -> Option<Exit> {
    let input = |bad: bool| if bad { Exit::BadInput } else { Exit::Failure };
    if let Some(x) = label_exit(e) {
        return Some(x);
    }
    if let Some(e) = e.downcast_ref::<DatasetError>() {
        return Some(match e {
            DatasetError::Io { source, .. } => io_exit(source),
            _ => Exit::BadInput,
        });
    }
    if let Some(e) = e.downcast_ref::<RankError>() {
        return Some(match e {
            RankError::Fit(f) => fit_exit(f),
            _ => Exit::BadInput,
        });
    }
    if let Some(e) = e.downcast_ref::<ReadError>() {
        return Some(match e {
            ReadError::Read { source, .. } => io_exit(source),
            _ => Exit::BadInput,
        });
    }
    if let Some(e) = e.downcast_ref::<WriteError>() {
        return Some(input(matches!(e, WriteError::OverwritesInput { .. })));
    }
    if let Some(e) = e.downcast_ref::<ReadSystemError>() {
        return Some(match e {
            ReadSystemError::Read { source, .. } => io_exit(source),
            _ => Exit::BadInput,
        });
    }
    if let Some(e) = e.downcast_ref::<PlanError>() {
        return Some(input(!matches!(e, PlanError::Budget { .. })));
    }
    if let Some(e) = e.downcast_ref::<IpcError>() {
        return Some(input(matches!(e, IpcError::InvalidTask { .. })));
    }
    if let Some(e) = e.downcast_ref::<LearnError>() {
        return Some(learn_exit(e));
    }
    if let Some(e) = e.downcast_ref::<RolloutError>() {
        return Some(match e {
            RolloutError::Io { source, .. } => io_exit(source),
            _ => Exit::BadInput,
        });
    }
    let bad = e.is::<CompileError>()
        || e.is::<UnknownEvent>()
        || e.is::<SystemError>()
        || e.is::<WarehouseError>()
        || e.is::<tp2p_label::study::NoBestWord>()
        || e.is::<tp2p_monitor::ParamError>()
        || e.is::<tp2p_monitor::ShapeError>()
        || e.is::<tp2p_monitor::LoadError>()
        || e.is::<Usage>();
    bad.then_some(Exit::BadInput)
}

/// Whether `e` is a write to a closed pipe (`tp2p dot t.wfa | head`): success.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<Output>()
            .is_some_and(|o| o.0.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// The exit code for `e`: the first error in its chain that the libraries or the CLI know
/// decides; anything else is a runtime failure.
pub fn exit_code(e: &anyhow::Error) -> Exit {
    e.chain().find_map(library_exit).unwrap_or(Exit::Failure)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_split_input_from_runtime() {
        let missing = ReadError::Read {
            path: "x".into(),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        assert_eq!(exit_code(&missing.into()), Exit::BadInput);
        let disk = ReadError::Read {
            path: "x".into(),
            source: io::Error::other("disk on fire"),
        };
        assert_eq!(exit_code(&disk.into()), Exit::Failure);
        let e = anyhow::Error::from(CompileError::EmptySequence).context("while compiling");
        assert_eq!(exit_code(&e).code(), 2);
        assert_eq!(exit_code(&anyhow::anyhow!("a bug")).code(), 1);
        let pipe = anyhow::Error::from(Output(io::Error::from(io::ErrorKind::BrokenPipe)));
        assert!(is_broken_pipe(&pipe));
        assert!(!is_broken_pipe(&Output(io::Error::other("x")).into()));
    }
}
