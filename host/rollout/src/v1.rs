//! The warehouse-only `tp2p-rollout/1` lines, read into the same [`Rollout`]: the warehouse's
//! fields go into `env` (`kind` [`WAREHOUSE_KIND`], `config`, `layout`, `actions`, `states`
//! (v1's `frames`), `intended`, `noise`), and `hidden.return` is its `stage` (`stage` and
//! `task_done` kept beside it).

use serde::Deserialize;
use serde_json::{Map, Value, json};

use crate::check::Problem;
use crate::{Hidden, Rollout, TimedEvent, WAREHOUSE_KIND, de};

#[derive(Deserialize)]
pub(crate) struct Frame {
    #[serde(deserialize_with = "de::int")]
    t: usize,
    state: Map<String, Value>,
}

#[derive(Deserialize)]
pub(crate) struct OldHidden {
    #[serde(deserialize_with = "de::int")]
    stage: usize,
    task_done: bool,
}

#[derive(Deserialize)]
pub(crate) struct V1 {
    #[serde(deserialize_with = "de::int")]
    id: usize,
    env: Map<String, Value>,
    intended: Vec<String>,
    noise: f64,
    actions: Vec<String>,
    events: Vec<TimedEvent>,
    word: Vec<String>,
    frames: Vec<Frame>,
    terminated: bool,
    truncated: bool,
    hidden: OldHidden,
    #[serde(default, deserialize_with = "de::present")]
    video: Option<String>,
}

/// The `/2` form of a `/1` line.
pub(crate) fn convert(old: V1) -> Result<Rollout, Problem> {
    if old.frames.len() != old.actions.len() + 1 {
        return Err(Problem::new(
            "frames",
            format!(
                "has {} frames for {} actions, expected actions + 1",
                old.frames.len(),
                old.actions.len()
            ),
        ));
    }
    if let Some(i) = old.events.iter().position(|e| e.time_s.is_some()) {
        return Err(Problem::new(
            format!("events[{i}].time_s"),
            "is not a tp2p-rollout/1 field, expected {t, event} (time_s is /2's)",
        ));
    }
    for key in ["config", "layout"] {
        if !old.env.get(key).is_some_and(Value::is_object) {
            return Err(Problem::new(
                format!("env.{key}"),
                "missing, expected an object",
            ));
        }
    }
    let mut env = Map::new();
    env.insert("kind".to_owned(), json!(WAREHOUSE_KIND));
    env.extend(old.env);
    let states: Vec<Value> = old
        .frames
        .into_iter()
        .map(|f| json!({"t": f.t, "state": f.state}))
        .collect();
    env.insert("actions".to_owned(), json!(old.actions));
    env.insert("states".to_owned(), Value::Array(states));
    env.insert("intended".to_owned(), json!(old.intended));
    env.insert("noise".to_owned(), json!(old.noise));
    let mut extra = Map::new();
    extra.insert("stage".to_owned(), json!(old.hidden.stage));
    extra.insert("task_done".to_owned(), json!(old.hidden.task_done));
    let steps = old.actions.len();
    Ok(Rollout {
        steps: Some(steps),
        video: old.video,
        env: Some(env),
        hidden: Some(Hidden {
            ret: old.hidden.stage as f64,
            extra,
        }),
        terminated: Some(old.terminated),
        truncated: Some(old.truncated),
        word: old.word,
        ..Rollout::new(old.id, old.events)
    })
}
