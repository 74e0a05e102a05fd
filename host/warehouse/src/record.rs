//! Recorded warehouse episodes: the warehouse's typed view of a `tp2p-rollout/2` line
//! (`docs/rollouts.md`), with actions, events and the states a person replays. What the demo's
//! candidate generator writes and the labelling page draws natively.
//!
//! The file is read and written only by `tp2p-rollout`; the warehouse's own data live in the
//! line's `env` (`kind` [`tp2p_rollout::WAREHOUSE_KIND`]: `config`, `layout`, `actions`,
//! `states`, `intended`, `noise`) and its ground truth in `hidden` (`return` = `stage`, and
//! `task_done`). [`Rollout::to_v2`] and [`Rollout::from_v2`] convert; a `/1` file reads the same.

use std::io::{BufRead, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};
use tp2p_rollout::{RolloutError, RolloutFile, WAREHOUSE_KIND, WriteError};

use crate::{Action, Dir, DoorState, Place, Pos, State, Warehouse};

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

/// One warehouse rollout, one line of `rollouts.jsonl` (see `docs/rollouts.md`; its file form
/// is [`Rollout::to_v2`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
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

/// The warehouse's data inside a v2 line's `env`.
#[derive(Deserialize)]
struct WarehouseEnv {
    #[serde(flatten)]
    env: Warehouse,
    actions: Vec<Action>,
    states: Vec<Frame>,
    intended: Vec<String>,
    noise: f64,
}

/// What the generator of the demo's candidates is called in `policy`.
pub const POLICY: &str = "tp2p-warehouse-pilot";

impl Rollout {
    /// The hidden return a simulated human scores this rollout by (the file's
    /// `hidden.return`): its final ground-truth stage, how many sub-tasks of the true ordered
    /// task were done, in order.
    pub fn hidden_return(&self) -> f64 {
        f64::from(self.hidden.stage)
    }

    /// The `tp2p-rollout/2` form: the warehouse's data in `env`, `hidden.return` = the stage.
    pub fn to_v2(&self) -> tp2p_rollout::Rollout {
        let mut env = Map::new();
        env.insert("kind".to_owned(), json!(WAREHOUSE_KIND));
        if let Ok(Value::Object(w)) = serde_json::to_value(&self.env) {
            env.extend(w);
        }
        env.insert("actions".to_owned(), json!(self.actions));
        env.insert("states".to_owned(), json!(self.frames));
        env.insert("intended".to_owned(), json!(self.intended));
        env.insert("noise".to_owned(), json!(self.noise));
        let mut extra = Map::new();
        extra.insert("stage".to_owned(), json!(self.hidden.stage));
        extra.insert("task_done".to_owned(), json!(self.hidden.task_done));
        let events = self
            .events
            .iter()
            .map(|e| tp2p_rollout::TimedEvent {
                t: e.t,
                event: e.event.clone(),
                time_s: None,
            })
            .collect();
        tp2p_rollout::Rollout {
            word: self.word.clone(),
            steps: Some(self.actions.len()),
            env: Some(env),
            hidden: Some(tp2p_rollout::Hidden {
                ret: self.hidden_return(),
                extra,
            }),
            terminated: Some(self.terminated),
            truncated: Some(self.truncated),
            policy: Some(POLICY.to_owned()),
            ..tp2p_rollout::Rollout::new(self.id, events)
        }
    }

    /// The warehouse view of a rollout read by `tp2p-rollout` (either version).
    ///
    /// # Errors
    /// `(field, what was expected)` when it is not a warehouse rollout: `env.kind` is not
    /// [`WAREHOUSE_KIND`], `env`'s data do not parse, `hidden` lacks `stage`/`task_done`, or
    /// the states are not one more than the actions.
    pub fn from_v2(r: &tp2p_rollout::Rollout) -> Result<Self, (String, String)> {
        let bad = |f: &str, m: String| (f.to_owned(), m);
        if r.env_kind() != Some(WAREHOUSE_KIND) {
            return Err(bad(
                "env.kind",
                format!("expected {WAREHOUSE_KIND:?} (a warehouse rollout)"),
            ));
        }
        let env = Value::Object(r.env.clone().unwrap_or_default());
        let w: WarehouseEnv = serde_path_to_error::deserialize(env)
            .map_err(|e| bad(&format!("env.{}", e.path()), e.inner().to_string()))?;
        if w.states.len() != w.actions.len() + 1 {
            return Err(bad(
                "env.states",
                format!(
                    "{} states for {} actions, expected actions + 1",
                    w.states.len(),
                    w.actions.len()
                ),
            ));
        }
        let extra = r.hidden.as_ref().map(|h| Value::Object(h.extra.clone()));
        let hidden: Hidden = extra
            .and_then(|h| serde_json::from_value(h).ok())
            .ok_or_else(|| bad("hidden", "expected {return, stage, task_done}".to_owned()))?;
        Ok(Self {
            id: r.id,
            env: w.env,
            intended: w.intended,
            noise: w.noise,
            actions: w.actions,
            events: r
                .events
                .iter()
                .map(|e| TimedEvent {
                    t: e.t,
                    event: e.event.clone(),
                })
                .collect(),
            word: r.word.clone(),
            frames: w.states,
            terminated: r.terminated.unwrap_or(false),
            truncated: r.truncated.unwrap_or(false),
            hidden,
        })
    }
}

/// Writes rollouts as `tp2p-rollout/2` JSON Lines (through `tp2p-rollout`).
///
/// # Errors
/// [`WriteError`]: a rollout breaks the format's rules (nothing written), or I/O errors of `out`.
pub fn write_jsonl(rollouts: &[Rollout], out: &mut impl Write) -> Result<(), WriteError> {
    let v2: Vec<_> = rollouts.iter().map(Rollout::to_v2).collect();
    tp2p_rollout::write_jsonl(&v2, out)
}

/// The warehouse rollouts of a file read by `tp2p-rollout`.
///
/// # Errors
/// [`RolloutError::Invalid`] naming the line and field of the first rollout that is not a
/// warehouse rollout.
pub fn from_file(file: &RolloutFile) -> Result<Vec<Rollout>, RolloutError> {
    file.rollouts
        .iter()
        .enumerate()
        .map(|(i, r)| Rollout::from_v2(r).map_err(|(field, m)| file.invalid(i, field, m)))
        .collect()
}

/// Reads warehouse rollouts (either version) from `input`, naming it `path` in errors.
///
/// # Errors
/// [`RolloutError`]: an I/O error, or the first line that is not a warehouse rollout.
pub fn read_jsonl(input: impl BufRead, path: &Path) -> Result<Vec<Rollout>, RolloutError> {
    from_file(&RolloutFile::from_reader(input, path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rollout of the fixed layout stepping `actions`, its events the environment's labels.
    fn stepped(id: usize, actions: &[Action]) -> Rollout {
        let env = Warehouse::fixed();
        let mut s = env.reset();
        let mut frames = vec![Frame {
            t: 0,
            state: View::from(&s),
        }];
        let mut events = Vec::new();
        for (i, &a) in actions.iter().enumerate() {
            let n = env.step(&s, a).state;
            if let Some(e) = env.label(&s, a, &n) {
                events.push(TimedEvent {
                    t: i + 1,
                    event: e.name().to_owned(),
                });
            }
            s = n;
            frames.push(Frame {
                t: i + 1,
                state: View::from(&s),
            });
        }
        Rollout {
            id,
            intended: vec!["pickup_key".to_owned()],
            noise: 0.05,
            actions: actions.to_vec(),
            word: events.iter().map(|e| e.event.clone()).collect(),
            events,
            frames,
            terminated: false,
            truncated: false,
            hidden: Hidden {
                stage: env.stage(&s),
                task_done: env.task_done(&s),
            },
            env,
        }
    }

    #[test]
    fn written_as_v2_and_read_back() {
        use Action::{Forward, Left, Pickup, Right};
        let rollouts = vec![
            stepped(0, &[Right, Forward, Forward, Left, Pickup]),
            stepped(
                1,
                &[Forward, Forward, Right, Forward, Forward, Pickup, Left],
            ),
            stepped(2, &[]),
        ];
        let mut buf = Vec::new();
        write_jsonl(&rollouts, &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        for (line, r) in text.lines().zip(&rollouts) {
            let v: Value = serde_json::from_str(line).unwrap();
            assert_eq!(v["format"], "tp2p-rollout/2");
            assert_eq!(v["env"]["kind"], WAREHOUSE_KIND);
            assert_eq!(v["hidden"]["return"], json!(f64::from(r.hidden.stage)));
            assert_eq!(v["steps"], json!(r.actions.len()));
            // The states a person sees hold no ground truth.
            for f in v["env"]["states"].as_array().unwrap() {
                assert!(f["state"].get("stage").is_none(), "{f}");
            }
        }
        let back = read_jsonl(text.as_bytes(), Path::new("r.jsonl")).unwrap();
        assert_eq!(back, rollouts);
    }

    #[test]
    fn other_environments_are_refused_naming_the_line() {
        let text = "{\"format\":\"tp2p-rollout/2\",\"id\":0,\"events\":[],\"word\":[]}\n";
        let err = read_jsonl(text.as_bytes(), Path::new("r.jsonl")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "r.jsonl:1: field \"env.kind\": expected \"tp2p-warehouse\" (a warehouse rollout)"
        );
    }
}
