//! The candidate behaviours: a `tp2p-rollout/1` file (`docs/rollouts.md`) read with errors
//! that name `file:line`, and what the page shows of each rollout (never its simulated ground
//! truth `hidden`, nor `intended`).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use tp2p_warehouse::record::{ROLLOUT_FORMAT, Rollout};

/// One candidate behaviour.
#[derive(Debug, Clone, PartialEq)]
pub struct Behaviour {
    /// The rollout's `id`.
    pub id: usize,
    /// Its word of events.
    pub word: Vec<String>,
    /// A recorded video of it (the optional `video` field, resolved against the file's folder).
    pub video: Option<PathBuf>,
}

/// A rollouts file, read and checked.
#[derive(Debug, Clone)]
pub struct RolloutSet {
    /// The rollouts, in file order.
    pub rollouts: Vec<Rollout>,
    /// The behaviour of each rollout, same order.
    pub behaviours: Vec<Behaviour>,
}

/// Why a rollouts file was refused.
#[derive(Debug, thiserror::Error)]
pub enum RolloutsError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A line is not a rollout.
    #[error("{path}:{line}: expected a tp2p-rollout/1 rollout: {message}")]
    Line {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Labelling needs two distinct words.
    #[error(
        "{path}: {found} distinct word(s) among the rollouts; at least 2 are needed to ask anything"
    )]
    TooFewWords {
        /// The file.
        path: String,
        /// Distinct words found.
        found: usize,
    },
}

#[derive(Deserialize)]
struct Extra {
    #[serde(default)]
    video: Option<String>,
}

fn check(r: &Rollout, seen: &mut HashSet<usize>) -> Result<(), String> {
    if r.format != ROLLOUT_FORMAT {
        return Err(format!(
            "\"format\" is {:?}, expected {ROLLOUT_FORMAT:?}",
            r.format
        ));
    }
    if !seen.insert(r.id) {
        return Err(format!("\"id\" {} appears twice", r.id));
    }
    if r.frames.len() != r.actions.len() + 1 {
        return Err(format!(
            "{} frames for {} actions; expected actions + 1",
            r.frames.len(),
            r.actions.len()
        ));
    }
    let from_events: Vec<&str> = r.events.iter().map(|e| e.event.as_str()).collect();
    if from_events != r.word.iter().map(String::as_str).collect::<Vec<_>>() {
        return Err("\"word\" is not the events in order".to_owned());
    }
    Ok(())
}

impl RolloutSet {
    /// Reads and checks the rollouts file at `path`.
    ///
    /// # Errors
    /// [`RolloutsError`] naming the file and line; a video path that names no file is an
    /// error of its line.
    pub fn read(path: &Path) -> Result<Self, RolloutsError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| RolloutsError::Io {
            path: name.clone(),
            source,
        })?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        let mut set = Self {
            rollouts: Vec::new(),
            behaviours: Vec::new(),
        };
        let mut seen = HashSet::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let bad = |message: String| RolloutsError::Line {
                path: name.clone(),
                line: i + 1,
                message,
            };
            let r: Rollout = serde_json::from_str(line).map_err(|e| bad(e.to_string()))?;
            let extra: Extra = serde_json::from_str(line).map_err(|e| bad(e.to_string()))?;
            check(&r, &mut seen).map_err(&bad)?;
            let video = extra.video.map(|v| dir.join(v));
            if let Some(v) = &video
                && !v.is_file()
            {
                return Err(bad(format!("\"video\" {} is not a file", v.display())));
            }
            set.behaviours.push(Behaviour {
                id: r.id,
                word: r.word.clone(),
                video,
            });
            set.rollouts.push(r);
        }
        let distinct: HashSet<&[String]> =
            set.behaviours.iter().map(|b| b.word.as_slice()).collect();
        if distinct.len() < 2 {
            return Err(RolloutsError::TooFewWords {
                path: name,
                found: distinct.len(),
            });
        }
        Ok(set)
    }

    /// What the page shows of rollout `id`: environment, actions, events, word and frames
    /// (not `hidden`, `intended` or `noise`), and whether it has a video.
    pub fn display(&self, id: usize) -> Option<serde_json::Value> {
        let (r, b) = self
            .rollouts
            .iter()
            .zip(&self.behaviours)
            .find(|(r, _)| r.id == id)?;
        Some(serde_json::json!({
            "id": r.id,
            "env": r.env,
            "actions": r.actions,
            "events": r.events,
            "word": r.word,
            "frames": r.frames,
            "terminated": r.terminated,
            "truncated": r.truncated,
            "video": b.video.is_some(),
        }))
    }

    /// The rollout with `id`.
    pub fn get(&self, id: usize) -> Option<&Rollout> {
        self.rollouts.iter().find(|r| r.id == id)
    }
}
