//! Transition systems given as a small JSON graph file (`tp2p plan SYSTEM.json`).
//!
//! ```json
//! {
//!   "states": ["hall", "store"],
//!   "initial": "hall",
//!   "edges": [
//!     {"from": "hall", "action": "enter", "to": "store", "event": "open_door", "reward": -1},
//!     {"from": "store", "action": "grab", "to": "store", "event": "pickup_box", "reward": -1},
//!     {"from": "store", "action": "leave", "to": "hall", "reward": -1}
//!   ]
//! }
//! ```
//! `states` lists every state name (unique, non-empty); `initial` is one of them. Each edge is
//! one deterministic transition: `from --action--> to`, with an optional `event` (the label
//! `L`; absent or `null` is ε) and an optional `reward` (`R`, default 0). At most one edge per
//! `(from, action)`. Unknown fields are errors. The full description is `docs/plan.md`.

use std::collections::HashMap;
use std::fmt::{self, Write as _};
use std::path::Path;

use serde::Deserialize;

use super::TransitionSystem;

/// A transition system read from a JSON graph file.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphSystem {
    states: Vec<String>,
    initial: usize,
    events: Vec<String>,
    edges: Vec<Edge>,
    /// Edge indices leaving each state, in file order.
    out: Vec<Vec<usize>>,
}

/// One edge of a [`GraphSystem`].
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// Source state.
    pub from: usize,
    /// Action name.
    pub action: String,
    /// Target state.
    pub to: usize,
    /// Event index, `None` for ε.
    pub event: Option<usize>,
    /// Reward.
    pub reward: f64,
}

/// Why a system file was refused: the file, where in it, and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {field}{at}: {message}", at = self.at())]
pub struct SystemError {
    /// The file.
    pub file: String,
    /// The JSON path of the offending field (`edges[2].to`), or `.` for the whole document.
    pub field: String,
    /// Line and column, when the JSON parser knows them.
    pub position: Option<(usize, usize)>,
    /// What was wrong.
    pub message: String,
}

impl SystemError {
    fn at(&self) -> String {
        self.position
            .map_or_else(String::new, |(l, c)| format!(" (line {l}, column {c})"))
    }
}

/// Why [`GraphSystem::read_path`] failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadSystemError {
    /// The file could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a valid system.
    #[error(transparent)]
    Invalid(#[from] SystemError),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSystem {
    states: Vec<String>,
    initial: String,
    edges: Vec<RawEdge>,
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEdge {
    from: String,
    action: String,
    to: String,
    #[serde(default)]
    event: Option<String>,
    #[serde(default)]
    reward: f64,
}

fn bad_name(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("must not be empty")
    } else if name.chars().any(char::is_whitespace) {
        Some("must not contain whitespace")
    } else {
        None
    }
}

impl GraphSystem {
    /// Reads and validates a system file.
    ///
    /// # Errors
    /// [`ReadSystemError::Read`] if the file cannot be read, [`ReadSystemError::Invalid`]
    /// naming the field otherwise.
    pub fn read_path(path: &Path) -> Result<Self, ReadSystemError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReadSystemError::Read {
            path: path.to_owned(),
            source,
        })?;
        Ok(Self::parse(&text, &path.display().to_string())?)
    }

    /// Parses and validates a system from JSON text; `file` names it in errors.
    ///
    /// # Errors
    /// [`SystemError`] naming the field and what was expected.
    pub fn parse(text: &str, file: &str) -> Result<Self, SystemError> {
        let raw = deserialize(text, file)?;
        let check = Check::states(file, &raw.states)?;
        let initial = check.state(&raw.initial, "initial".into())?;
        let Transitions { events, edges, out } = check.edges(&raw.edges)?;
        Ok(Self {
            states: raw.states,
            initial,
            events,
            edges,
            out,
        })
    }

    /// State names, by index.
    pub fn states(&self) -> &[String] {
        &self.states
    }

    /// The name of state `i`.
    pub fn state_name(&self, i: usize) -> &str {
        self.states.get(i).map_or("?", String::as_str)
    }

    /// The edges, in file order (an action of the system is an edge index).
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// The name of the action of edge `a`.
    pub fn action_name(&self, a: usize) -> &str {
        self.edges.get(a).map_or("?", |e| e.action.as_str())
    }

    /// The name of event `i`.
    pub fn event_name(&self, i: usize) -> &str {
        self.events.get(i).map_or("?", String::as_str)
    }

    /// The largest reward of any edge (`None` without edges): the smallest valid step cost
    /// when it is positive.
    pub fn max_reward(&self) -> Option<f64> {
        self.edges.iter().map(|e| e.reward).reduce(f64::max)
    }
}

/// Parses the JSON shape, naming the field and position where serde stopped.
fn deserialize(text: &str, file: &str) -> Result<RawSystem, SystemError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let inner = e.inner();
        let position = (inner.line() > 0).then(|| (inner.line(), inner.column()));
        // serde_json appends " at line L column C"; the position is reported separately.
        let message = inner.to_string();
        let message = message
            .rfind(" at line ")
            .map_or(message.as_str(), |i| &message[..i])
            .to_owned();
        SystemError {
            file: file.to_owned(),
            field: e.path().to_string(),
            position,
            message,
        }
    })
}

/// Checks a parsed file after serde: its states are indexed, so edges can name them.
struct Check<'a> {
    file: &'a str,
    states: &'a [String],
    /// State name to index.
    index: HashMap<&'a str, usize>,
}

/// The edges of a checked file, with the event table and each state's outgoing edges.
struct Transitions {
    events: Vec<String>,
    edges: Vec<Edge>,
    out: Vec<Vec<usize>>,
}

impl<'a> Check<'a> {
    /// Indexes the states, refusing an empty list, a bad name or a duplicate (in that order).
    fn states(file: &'a str, states: &'a [String]) -> Result<Self, SystemError> {
        let mut check = Self {
            file,
            states,
            index: HashMap::new(),
        };
        if states.is_empty() {
            return Err(check.err("states".into(), "expected at least one state".into()));
        }
        for (i, s) in states.iter().enumerate() {
            if let Some(why) = bad_name(s) {
                return Err(check.err(format!("states[{i}]"), format!("a state name {why}")));
            }
            if let Some(j) = check.index.insert(s.as_str(), i) {
                return Err(check.err(
                    format!("states[{i}]"),
                    format!("duplicate state {s:?} (also states[{j}])"),
                ));
            }
        }
        Ok(check)
    }

    /// The error for `field`; found after parsing, so without a position.
    fn err(&self, field: String, message: String) -> SystemError {
        SystemError {
            file: self.file.to_owned(),
            field,
            position: None,
            message,
        }
    }

    /// The index of state `name`, given in `field`.
    fn state(&self, name: &str, field: String) -> Result<usize, SystemError> {
        self.index.get(name).copied().ok_or_else(|| {
            self.err(
                field,
                format!(
                    "unknown state {name:?}; expected one of {}",
                    shorten(self.states)
                ),
            )
        })
    }

    /// Checks the edges in file order: endpoints, action name, determinism, event name.
    fn edges(&self, raw: &[RawEdge]) -> Result<Transitions, SystemError> {
        let mut events: Vec<String> = Vec::new();
        let mut edges = Vec::with_capacity(raw.len());
        let mut out = vec![Vec::new(); self.states.len()];
        let mut seen: HashMap<(usize, &str), usize> = HashMap::new();
        for (i, e) in raw.iter().enumerate() {
            let from = self.state(&e.from, format!("edges[{i}].from"))?;
            let to = self.state(&e.to, format!("edges[{i}].to"))?;
            if let Some(why) = bad_name(&e.action) {
                return Err(self.err(
                    format!("edges[{i}].action"),
                    format!("an action name {why}"),
                ));
            }
            if let Some(j) = seen.insert((from, e.action.as_str()), i) {
                return Err(self.err(
                    format!("edges[{i}]"),
                    format!(
                        "state {:?} already has action {:?} (edges[{j}]); the system must be \
                         deterministic: one edge per (from, action)",
                        e.from, e.action
                    ),
                ));
            }
            let event = match &e.event {
                None => None,
                Some(name) => Some(self.event(&mut events, i, name)?),
            };
            if let Some(list) = out.get_mut(from) {
                list.push(i);
            }
            edges.push(Edge {
                from,
                action: e.action.clone(),
                to,
                event,
                reward: e.reward,
            });
        }
        Ok(Transitions { events, edges, out })
    }

    /// The index of event `name` of edge `i`, added to `events` on first use.
    fn event(&self, events: &mut Vec<String>, i: usize, name: &str) -> Result<usize, SystemError> {
        if let Some(why) = bad_name(name) {
            return Err(self.err(
                format!("edges[{i}].event"),
                format!("an event name {why} (omit it or use null for ε)"),
            ));
        }
        Ok(events.iter().position(|x| x == name).unwrap_or_else(|| {
            events.push(name.to_owned());
            events.len() - 1
        }))
    }
}

/// A list of names for an error message, shortened when long.
fn shorten(names: &[String]) -> String {
    const SHOW: usize = 12;
    let mut s = names
        .iter()
        .take(SHOW)
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOW {
        let _ = write!(s, ", … ({} states)", names.len());
    }
    s
}

impl TransitionSystem for GraphSystem {
    type State = usize;
    type Action = usize;

    fn initial(&self) -> usize {
        self.initial
    }

    fn actions(&self, s: &usize, out: &mut Vec<usize>) {
        if let Some(list) = self.out.get(*s) {
            out.extend_from_slice(list);
        }
    }

    fn transition(&self, s: &usize, a: usize) -> usize {
        self.edges.get(a).map_or(*s, |e| e.to)
    }

    fn label(&self, _: &usize, a: usize, _: &usize) -> Option<usize> {
        self.edges.get(a).and_then(|e| e.event)
    }

    fn reward(&self, _: &usize, a: usize, _: &usize) -> f64 {
        self.edges.get(a).map_or(0.0, |e| e.reward)
    }

    fn events(&self) -> Vec<&str> {
        self.events.iter().map(String::as_str).collect()
    }
}

impl fmt::Display for GraphSystem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} states, {} edges, {} events",
            self.states.len(),
            self.edges.len(),
            self.events.len()
        )
    }
}

impl tp2p_fault::Classify for SystemError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

impl tp2p_fault::Classify for ReadSystemError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Read { source, .. } => tp2p_fault::Fault::of_read(source),
            Self::Invalid(_) => tp2p_fault::Fault::Input,
        }
    }
}
