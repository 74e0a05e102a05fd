//! Reading and writing rollouts files, with errors that name `file:line` and the field.

use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use crate::check::{Problem, check};
use crate::{FORMAT, FORMAT_V1, Rollout, v1};

/// Why a rollouts file was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RolloutError {
    /// The file could not be read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A line is not a rollout (or names a media file that is not there).
    #[error("{}:{line}: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The field and what was expected.
        problem: Problem,
    },
}

/// Why rollouts were not written (nothing was, then).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// A rollout breaks the format's rules.
    #[error("rollout {id}: {problem}")]
    Invalid {
        /// Its id.
        id: usize,
        /// The field and what was expected.
        problem: Problem,
    },
    /// Writing failed.
    #[error("cannot write rollouts")]
    Io(#[source] std::io::Error),
}

/// A rollouts file, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutFile {
    /// Where it was read from (media paths are relative to its folder).
    pub path: PathBuf,
    /// The rollouts in file order.
    pub rollouts: Vec<Rollout>,
    /// The 1-based line of each rollout, same order.
    pub lines: Vec<usize>,
}

/// The field a `serde` error is about, and its message: "missing field `x`" at path `p` is
/// about `p.x`.
fn serde_problem(e: &serde_path_to_error::Error<serde_json::Error>) -> Problem {
    let path = e.path().to_string();
    let message = e.inner().to_string();
    if let Some(rest) = message.strip_prefix("missing field `")
        && let Some((name, _)) = rest.split_once('`')
    {
        let field = if path == "." {
            name.to_owned()
        } else {
            format!("{path}.{name}")
        };
        return Problem::new(field, "missing");
    }
    Problem::new(path, message)
}

/// `serde` reads a struct from an array too (`[3, "x"]` as `{t: 3, event: "x"}`); the format
/// (and its schema) wants objects, so those fields are checked first.
fn objects(value: &Value, v1: bool) -> Result<(), Problem> {
    let object = |field: String, v: &Value, what: &str| {
        if v.is_object() {
            Ok(())
        } else {
            Err(Problem::new(
                field,
                format!("is {v}, expected an object {what}"),
            ))
        }
    };
    if let Some(Value::Array(events)) = value.get("events") {
        for (i, e) in events.iter().enumerate() {
            object(format!("events[{i}]"), e, "{t, event, time_s?}")?;
        }
    }
    if v1 {
        if let Some(Value::Array(frames)) = value.get("frames") {
            for (i, f) in frames.iter().enumerate() {
                object(format!("frames[{i}]"), f, "{t, state}")?;
            }
        }
        if let Some(h) = value.get("hidden") {
            object("hidden".to_owned(), h, "{stage, task_done}")?;
        }
    } else if let Some(f) = value.get("frames").filter(|f| !f.is_null()) {
        object("frames".to_owned(), f, "{fps, files}")?;
    }
    Ok(())
}

/// Reads one line's rollout, either version.
fn parse_line(line: &str) -> Result<Rollout, Problem> {
    let value: Value = serde_json::from_str(line).map_err(|e| {
        Problem::new(
            ".",
            format!("not JSON ({e}); expected one JSON object a line"),
        )
    })?;
    if !value.is_object() {
        return Err(Problem::new(".", "expected a JSON object"));
    }
    let expected = format!("expected {FORMAT:?} (or {FORMAT_V1:?})");
    let r = match value.get("format") {
        Some(Value::String(f)) if f == FORMAT => {
            objects(&value, false)?;
            serde_path_to_error::deserialize(value).map_err(|e| serde_problem(&e))?
        }
        Some(Value::String(f)) if f == FORMAT_V1 => {
            objects(&value, true)?;
            let old = serde_path_to_error::deserialize(value).map_err(|e| serde_problem(&e))?;
            v1::convert(old)?
        }
        Some(other) => return Err(Problem::new("format", format!("is {other}, {expected}"))),
        None => return Err(Problem::new("format", format!("missing, {expected}"))),
    };
    check(&r)?;
    Ok(r)
}

impl RolloutFile {
    /// Reads the rollouts file at `path`.
    ///
    /// # Errors
    /// [`RolloutError`]: the file cannot be read, or the first line that is not a rollout.
    pub fn read(path: &Path) -> Result<Self, RolloutError> {
        let file = std::fs::File::open(path).map_err(|source| RolloutError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_reader(std::io::BufReader::new(file), path)
    }

    /// Reads rollouts from `input`, naming it `path` in errors and resolving media against
    /// `path`'s folder.
    ///
    /// # Errors
    /// As [`Self::read`].
    pub fn from_reader(input: impl BufRead, path: &Path) -> Result<Self, RolloutError> {
        let mut out = Self {
            path: path.to_owned(),
            rollouts: Vec::new(),
            lines: Vec::new(),
        };
        let mut seen: HashMap<usize, usize> = HashMap::new();
        for (i, line) in input.lines().enumerate() {
            let line = line.map_err(|source| RolloutError::Io {
                path: path.to_owned(),
                source,
            })?;
            if line.trim().is_empty() {
                continue;
            }
            let r = parse_line(&line).map_err(|p| out.invalid_at(i + 1, p))?;
            if let Some(first) = seen.insert(r.id, i + 1) {
                let p = Problem::new(
                    "id",
                    format!(
                        "{} is also the id of line {first}, expected ids unique in the file",
                        r.id
                    ),
                );
                return Err(out.invalid_at(i + 1, p));
            }
            out.rollouts.push(r);
            out.lines.push(i + 1);
        }
        Ok(out)
    }

    fn invalid_at(&self, line: usize, problem: Problem) -> RolloutError {
        RolloutError::Invalid {
            path: self.path.clone(),
            line,
            problem,
        }
    }

    /// An error about rollout `index` (in file order): its file and line, the field and what
    /// was expected. For checks of callers (such as "needs `hidden.return`").
    pub fn invalid(
        &self,
        index: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> RolloutError {
        let line = self.lines.get(index).copied().unwrap_or(0);
        self.invalid_at(line, Problem::new(field, message))
    }

    /// The folder media paths are relative to.
    pub fn dir(&self) -> &Path {
        self.path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or_else(|| Path::new("."))
    }

    /// A media path of the file resolved against its folder (absolute paths stay).
    pub fn resolve(&self, name: &str) -> PathBuf {
        self.dir().join(name)
    }

    /// Checks that every `video` and every `frames.files` entry names an existing file.
    ///
    /// # Errors
    /// [`RolloutError::Invalid`] naming the first rollout's line and field whose file is missing.
    pub fn check_media(&self) -> Result<(), RolloutError> {
        for (i, r) in self.rollouts.iter().enumerate() {
            let named = r.video.iter().map(|v| ("video".to_owned(), v));
            let frames = r.frames.iter().flat_map(|f| {
                f.files
                    .iter()
                    .enumerate()
                    .map(|(k, v)| (format!("frames.files[{k}]"), v))
            });
            for (field, name) in named.chain(frames) {
                let p = self.resolve(name);
                if !p.is_file() {
                    let message =
                        format!("{} is not a file, expected an existing file", p.display());
                    return Err(self.invalid(i, field, message));
                }
            }
        }
        Ok(())
    }

    /// Every rollout's hidden return (what a simulated human answers from), in file order.
    ///
    /// # Errors
    /// [`RolloutError::Invalid`] naming the first rollout without `hidden.return`.
    pub fn hidden_returns(&self) -> Result<Vec<f64>, RolloutError> {
        self.rollouts
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.hidden_return().ok_or_else(|| {
                    self.invalid(
                        i,
                        "hidden.return",
                        "missing, expected a number: a simulated human answers from each rollout's hidden return",
                    )
                })
            })
            .collect()
    }
}

#[derive(Serialize)]
struct Line<'a> {
    format: &'static str,
    #[serde(flatten)]
    rollout: &'a Rollout,
}

/// Writes one rollout as a `tp2p-rollout/2` line (with its newline).
///
/// # Errors
/// [`WriteError::Invalid`] (nothing written) if `r` breaks the format's rules, else I/O errors.
pub fn write_line(r: &Rollout, out: &mut impl Write) -> Result<(), WriteError> {
    check(r).map_err(|problem| WriteError::Invalid { id: r.id, problem })?;
    let mut buf = serde_json::to_vec(&Line {
        format: FORMAT,
        rollout: r,
    })
    .map_err(|e| WriteError::Io(e.into()))?;
    buf.push(b'\n');
    out.write_all(&buf).map_err(WriteError::Io)
}

/// Writes rollouts as `tp2p-rollout/2` JSON Lines, having checked all of them first.
///
/// # Errors
/// [`WriteError::Invalid`] (nothing written) for the first rollout that breaks the rules or
/// repeats an id; else I/O errors of `out`.
pub fn write_jsonl(rollouts: &[Rollout], out: &mut impl Write) -> Result<(), WriteError> {
    let mut seen = std::collections::HashSet::new();
    for r in rollouts {
        check(r).map_err(|problem| WriteError::Invalid { id: r.id, problem })?;
        if !seen.insert(r.id) {
            return Err(WriteError::Invalid {
                id: r.id,
                problem: Problem::new("id", "appears twice, expected ids unique in the file"),
            });
        }
    }
    for r in rollouts {
        write_line(r, out)?;
    }
    Ok(())
}

impl tp2p_fault::Classify for RolloutError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Io { source, .. } => tp2p_fault::Fault::of_read(source),
            Self::Invalid { .. } => tp2p_fault::Fault::Input,
        }
    }
}

impl tp2p_fault::Classify for WriteError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::input_if(matches!(self, Self::Invalid { .. }))
    }
}
