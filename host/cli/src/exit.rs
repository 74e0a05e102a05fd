//! Exit codes of the `tp2p` tool and which errors map to which (stable; `docs/cli.md`).
//!
//! The libraries say what went wrong; only here is it decided whether that was the *input's*
//! fault ([`Exit::BadInput`], exit 2: a missing or corrupt file, an unknown event, a bad
//! parameter) or the run's ([`Exit::Failure`], exit 1: a disk error, an internal check), so
//! scripts can tell "fix your command" from "try again".

use std::io;

use tp2p_fault::{Classify, Fault};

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

impl Classify for Usage {
    fn fault(&self) -> Fault {
        Fault::Input
    }
}

/// A failed write of the output is the run's (a closed pipe is success: [`is_broken_pipe`]).
impl Classify for Output {
    fn fault(&self) -> Fault {
        Fault::Run
    }
}

impl From<Fault> for Exit {
    /// The one place a class becomes an exit code.
    fn from(f: Fault) -> Self {
        match f {
            Fault::Input => Self::BadInput,
            Fault::Run => Self::Failure,
        }
    }
}

/// The error types the libraries and the CLI return, each of which says whose fault it is
/// ([`Classify`]; a type here that does not implement it does not compile). The test
/// `every_error_type_is_listed` checks that no error type of the workspace is missing.
macro_rules! classified {
    ($($(#[$m:meta])* $ty:ty),+ $(,)?) => {
        /// The class of `e`, if it is one of the listed error types.
        fn fault_of(e: &(dyn std::error::Error + 'static)) -> Option<Fault> {
            $($(#[$m])* if let Some(x) = e.downcast_ref::<$ty>() {
                return Some(Classify::fault(x));
            })+
            None
        }

        /// The listed types' names, for the completeness test.
        #[cfg(test)]
        const CLASSIFIED: &[&str] = &[$(stringify!($ty)),+];
    };
}

classified![
    Usage,
    Output,
    crate::plan_cmd::NoPlan,
    tp2p_monitor::ParamError,
    tp2p_monitor::BuildError,
    tp2p_monitor::StepError,
    tp2p_monitor::LoadError,
    tp2p_monitor::StoreError,
    tp2p_monitor::ShapeError,
    tp2p_monitor::UnknownRuleName,
    tp2p_prefs::DatasetError,
    tp2p_prefs::Problem,
    tp2p_prefs::UnknownFormatName,
    tp2p_prefs::GoldError,
    tp2p_prefs::gold::UnknownGoldPolicy,
    tp2p_rollout::RolloutError,
    tp2p_rollout::WriteError,
    tp2p_warehouse::WarehouseError,
    tp2p_warehouse::UnknownAction,
    tp2p_bt::ParamError,
    tp2p_bt::FitError,
    tp2p_bt::RankError,
    tp2p_bt::CrowdError,
    tp2p_task::CompileError,
    tp2p_task::EncodeError,
    tp2p_task::ReadError,
    tp2p_task::WriteError,
    tp2p_task::Example2Error,
    tp2p_task::UnknownEvent,
    tp2p_plan::PlanError,
    tp2p_plan::OutsideVocabulary,
    tp2p_plan::graph::SystemError,
    tp2p_plan::graph::ReadSystemError,
    tp2p_ipc::IpcError,
    tp2p_ipc::daemon::DaemonError,
    #[cfg(feature = "zenoh")]
    tp2p_bridge::BridgeError,
    tp2p_learn::LearnError,
    tp2p_learn::vector::VectorError,
    tp2p_learn::study::GatherError,
    tp2p_label::rollouts::RolloutsError,
    tp2p_label::server::ServerError,
    tp2p_label::media::MediaError,
    tp2p_label::study::PlotError,
    tp2p_label::study::NoBestWord,
    tp2p_label::session::SessionError,
    tp2p_label::store::StoreError,
    tp2p_pipeline::PipelineError,
];

/// Whether `e` is a write to a closed pipe (`tp2p dot t.wfa | head`): success.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<Output>()
            .is_some_and(|o| o.0.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// The exit code for `e`: the outermost classified error in its chain decides (wrapping errors
/// ask the ones they wrap); an error of none of the listed types (`anyhow!` text) is a runtime
/// failure.
pub fn exit_code(e: &anyhow::Error) -> Exit {
    e.chain()
        .find_map(fault_of)
        .map_or(Exit::Failure, Exit::from)
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use tp2p_task::{CompileError, ReadError};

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

    /// The crate folder of a listed type's path (`tp2p_label::store::StoreError` → host/label).
    fn folder(ty: &str) -> PathBuf {
        let krate = ty.split("::").next().unwrap_or("");
        let krate = if krate == "crate" { "" } else { krate };
        match krate.strip_prefix("tp2p_") {
            // `Usage`, `crate::plan_cmd::NoPlan`: the CLI's own.
            None => PathBuf::from("host/cli"),
            Some(name @ ("monitor" | "ipc" | "bridge")) => PathBuf::from(name),
            Some(name) => Path::new("host").join(name),
        }
    }

    /// The error types declared in `src`: derived `thiserror::Error`, monitor's `error_impls!`,
    /// or a hand `impl … Error for`.
    fn declared_errors(src: &str) -> Vec<String> {
        let mut out = Vec::new();
        let mut derived = false;
        for line in src.lines().map(str::trim) {
            if line.starts_with("#[derive(") && line.contains("Error") {
                derived = true;
            }
            let decl = line
                .strip_prefix("pub enum ")
                .or_else(|| line.strip_prefix("pub struct "));
            if let Some(rest) = decl {
                if derived {
                    out.push(
                        rest.split(['(', ' ', '{', '<', ';'])
                            .next()
                            .unwrap_or("")
                            .into(),
                    );
                }
                derived = false;
            }
            for marker in [
                "error_impls!(",
                "impl core::error::Error for ",
                "impl std::error::Error for ",
            ] {
                if let Some(rest) = line.strip_prefix(marker) {
                    out.push(rest.split([' ', '{', '<']).next().unwrap_or("").into());
                }
            }
        }
        out
    }

    fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap().map(Result::unwrap) {
            let path = entry.path();
            if path.is_dir() {
                rust_files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }

    /// Every error type of the crates the CLI uses is in `classified!`, so none silently
    /// becomes exit 1; and every listed type is classified as its crate says.
    #[test]
    fn every_error_type_is_listed() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut folders: Vec<PathBuf> = CLASSIFIED.iter().map(|t| folder(t)).collect();
        folders.extend(["host/cli", "host/label", "ipc"].map(PathBuf::from));
        folders.sort();
        folders.dedup();
        let mut missing = Vec::new();
        for dir in &folders {
            let mut files = Vec::new();
            rust_files(&root.join(dir).join("src"), &mut files);
            for file in files {
                let src = std::fs::read_to_string(&file).unwrap();
                // `$ty` is the macro's own parameter.
                for name in declared_errors(&src).into_iter().filter(|n| n != "$ty") {
                    let listed = CLASSIFIED
                        .iter()
                        .any(|t| folder(t) == *dir && t.rsplit("::").next() == Some(name.as_str()));
                    if !listed {
                        missing.push(format!("{} ({})", name, file.display()));
                    }
                }
            }
        }
        assert!(
            missing.is_empty(),
            "error types missing from classified!: {missing:#?}"
        );
        assert!(CLASSIFIED.len() > 30, "{CLASSIFIED:?}");
    }

    /// A wrapping error is as its cause: a missing answer file inside a session is bad input.
    #[test]
    fn wrappers_ask_their_cause() {
        let store = tp2p_label::store::StoreError::Io {
            path: "a.jsonl".into(),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        let session = tp2p_label::session::SessionError::Store(store);
        let server = tp2p_label::server::ServerError::Session(session);
        assert_eq!(exit_code(&server.into()), Exit::BadInput);
        let budget = tp2p_label::session::SessionError::BudgetSpent(3);
        assert_eq!(exit_code(&budget.into()), Exit::Failure);
    }
}
