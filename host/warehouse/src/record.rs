//! Recorded episodes: the rollout format `tp2p-rollout/1` (`docs/rollouts.md`), one JSON object
//! a line, with actions, events, and the frames a person replays. What labelling tools read and
//! what the demo's candidate generator writes.

use std::io::{BufRead, Write};

use serde::{Deserialize, Serialize};

use crate::{Action, Dir, DoorState, Place, Pos, State, Warehouse};

/// The version of the rollout format written to each line (`"format"`).
pub const ROLLOUT_FORMAT: &str = "tp2p-rollout/1";

/// One event of a rollout and the step that caused it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TimedEvent {
    /// 1-based step index (the event happened on the `t`-th action).
    pub t: usize,
    /// Its name.
    pub event: String,
}

/// The state after `t` actions (`t = 0` is the reset state).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    /// Actions taken so far.
    pub t: usize,
    /// What can be seen.
    pub state: View,
}

/// What a person watching sees of an environment state: everything but the hidden
/// ground-truth stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct View {
    /// Agent cell.
    pub agent: Pos,
    /// Agent heading.
    pub dir: Dir,
    /// The door.
    pub door: DoorState,
    /// The key.
    pub key: Place,
    /// The box.
    #[serde(rename = "box")]
    pub box_place: Place,
    /// Steps taken.
    pub step_count: u32,
}

impl From<&State> for View {
    fn from(s: &State) -> Self {
        Self {
            agent: s.agent,
            dir: s.dir,
            door: s.door,
            key: s.key,
            box_place: s.box_place,
            step_count: s.step_count,
        }
    }
}

/// The simulated ground truth of a rollout. A labelling UI must not show it: it is what the
/// simulated human secretly scores by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hidden {
    /// The environment's stage at the end (sub-tasks of the true ordered task done, in order).
    pub stage: u8,
    /// Whether the true task was completed.
    pub task_done: bool,
}

/// One rollout, one line of `rollouts.jsonl` (see `docs/rollouts.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rollout {
    /// [`ROLLOUT_FORMAT`].
    pub format: String,
    /// Index in its file, from 0.
    pub id: usize,
    /// The environment (grid size, layout, `max_steps`), so frames can be drawn.
    pub env: Warehouse,
    /// The ordering the generator aimed at.
    pub intended: Vec<String>,
    /// Per-step probability of a random action.
    pub noise: f64,
    /// The actions, in order.
    pub actions: Vec<Action>,
    /// The events, with the step that caused each.
    pub events: Vec<TimedEvent>,
    /// The word (events in order, ε removed): what people's judgments are about.
    pub word: Vec<String>,
    /// `actions.len() + 1` frames: the reset state, then the state after each action.
    pub frames: Vec<Frame>,
    /// The episode ended (success or a wrong box pickup).
    pub terminated: bool,
    /// The environment's step limit was reached.
    pub truncated: bool,
    /// Simulated ground truth (not for display).
    pub hidden: Hidden,
}

/// Why a rollouts file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadRolloutsError {
    /// Reading failed.
    #[error("cannot read rollouts")]
    Io(#[source] std::io::Error),
    /// A line is not a rollout.
    #[error("line {line}: {message}")]
    Invalid {
        /// 1-based line.
        line: usize,
        /// What was wrong, as the JSON reader says it.
        message: String,
    },
}

/// Writes rollouts as JSON Lines.
///
/// # Errors
/// I/O errors of `out`.
pub fn write_jsonl(rollouts: &[Rollout], out: &mut impl Write) -> std::io::Result<()> {
    for r in rollouts {
        serde_json::to_writer(&mut *out, r)?;
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// Reads rollouts written by [`write_jsonl`]; errors name the 1-based line.
///
/// # Errors
/// [`ReadRolloutsError`]: an I/O error, or the first line that is not a rollout.
pub fn read_jsonl(input: impl BufRead) -> Result<Vec<Rollout>, ReadRolloutsError> {
    let mut out = Vec::new();
    for (i, line) in input.lines().enumerate() {
        let line = line.map_err(ReadRolloutsError::Io)?;
        if line.trim().is_empty() {
            continue;
        }
        let r: Rollout = serde_json::from_str(&line).map_err(|e| ReadRolloutsError::Invalid {
            line: i + 1,
            message: e.to_string(),
        })?;
        out.push(r);
    }
    Ok(out)
}
