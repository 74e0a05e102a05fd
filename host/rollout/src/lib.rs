//! Rollout files: recorded behaviours of any environment or robot, one JSON object a line, in
//! the format `tp2p-rollout/2` (`docs/rollouts.md`, JSON Schema `docs/rollout.schema.json`).
//!
//! A rollout is what Algorithm 1 line 2 shows a person: a behaviour `ξ` and its word `L(ξ)` of
//! events (the labelling function's output, ε removed), here with the step that caused each
//! event and its time in the rollout's video or frames, so a page can mark each event as it
//! happens. Everything else is optional: the media (a video or image frames), free-form `env`
//! metadata (the warehouse keeps its native drawing data there), and `hidden`, the simulated
//! ground truth a scripted human answers from (never shown to a person).
//!
//! This crate is the one reader and writer of these files. [`RolloutFile::read`] reads `/2`
//! lines and the older warehouse-only `/1` lines, converted to the same [`Rollout`] (the
//! warehouse's fields go into `env` with `kind` [`WAREHOUSE_KIND`], `hidden.return` = its stage).
//! Every error names `file:line`, the field, and what was expected; [`write_jsonl`] checks each
//! rollout by the same rules before writing anything.

mod check;
mod de;
mod file;
mod v1;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

pub use check::Problem;
pub use file::{RolloutError, RolloutFile, WriteError, write_jsonl, write_line};

/// The format written: the value of each line's `format`.
pub const FORMAT: &str = "tp2p-rollout/2";

/// The older, warehouse-only format, still read.
pub const FORMAT_V1: &str = "tp2p-rollout/1";

/// `env.kind` of the warehouse's rollouts (its drawing data are in `env`).
pub const WAREHOUSE_KIND: &str = "tp2p-warehouse";

/// One event of a rollout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimedEvent {
    /// 1-based index of the environment step that caused it.
    #[serde(deserialize_with = "de::int")]
    pub t: usize,
    /// Its name (the labelling function's output).
    pub event: String,
    /// Its time in the rollout's video or frames, seconds from the first frame (default:
    /// `t / fps` when the media have an fps; see [`Rollout::event_time`]).
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub time_s: Option<f64>,
}

/// A rollout's frames: image files, frame `i` the state after `i` steps (frame 0: the reset).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frames {
    /// Frames per second.
    pub fps: f64,
    /// The image files (PNG, JPEG or `WebP`), relative to the rollouts file's folder or absolute.
    pub files: Vec<String>,
}

/// The simulated ground truth of a rollout: what a scripted human answers from. A labelling
/// UI for people must never show it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hidden {
    /// The hidden return: higher is better.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Anything else the writer kept (the warehouse: `stage`, `task_done`).
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// One rollout: one line of a rollouts file, whichever version it was read from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rollout {
    /// Unique in its file (preference ids such as `q3:r16-r17` refer to it).
    #[serde(deserialize_with = "de::int")]
    pub id: usize,
    /// The events, in order, each with the step that caused it.
    pub events: Vec<TimedEvent>,
    /// The events' names in order (ε removed): what judgments compare. Equals the events'.
    pub word: Vec<String>,
    /// Environment steps taken.
    #[serde(
        default,
        deserialize_with = "de::int_present",
        skip_serializing_if = "Option::is_none"
    )]
    pub steps: Option<usize>,
    /// A video file (MP4, `WebM` or Ogg), relative to the rollouts file's folder or absolute.
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub video: Option<String>,
    /// The video's frame rate (frame `i` = the state after `i` steps).
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub fps: Option<f64>,
    /// Image frames instead of (or beside) a video.
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub frames: Option<Frames>,
    /// Free-form metadata about the environment; `kind` [`WAREHOUSE_KIND`] holds the
    /// warehouse's drawing data.
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub env: Option<Map<String, Value>>,
    /// The simulated ground truth (not for display).
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub hidden: Option<Hidden>,
    /// The episode reached a terminal state.
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub terminated: Option<bool>,
    /// The episode was cut off (a time limit).
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub truncated: Option<bool>,
    /// The environment's own return.
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub env_return: Option<f64>,
    /// Which policy acted (e.g. `random`, `scripted`).
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub policy: Option<String>,
    /// Where the rollout came from (e.g. `robot-log`).
    #[serde(
        default,
        deserialize_with = "de::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub source: Option<String>,
}

impl Rollout {
    /// A rollout with only the required fields: `word` is the events' names.
    pub fn new(id: usize, events: Vec<TimedEvent>) -> Self {
        let word = events.iter().map(|e| e.event.clone()).collect();
        Self {
            id,
            events,
            word,
            steps: None,
            video: None,
            fps: None,
            frames: None,
            env: None,
            hidden: None,
            terminated: None,
            truncated: None,
            env_return: None,
            policy: None,
            source: None,
        }
    }

    /// The media's frame rate: the video's `fps` when there is a video, else the frames'.
    pub fn media_fps(&self) -> Option<f64> {
        if self.video.is_some() {
            self.fps
        } else {
            self.frames.as_ref().map(|f| f.fps)
        }
    }

    /// When event `i` happens in the media, seconds from the first frame: its `time_s`, else
    /// `t / fps` ([`Self::media_fps`]); `None` when neither is known (or there is no event `i`).
    pub fn event_time(&self, i: usize) -> Option<f64> {
        let e = self.events.get(i)?;
        e.time_s
            .or_else(|| self.media_fps().map(|fps| e.t as f64 / fps))
    }

    /// The hidden return, if the writer kept one.
    pub fn hidden_return(&self) -> Option<f64> {
        self.hidden.as_ref().map(|h| h.ret)
    }

    /// `env.kind`, if any.
    pub fn env_kind(&self) -> Option<&str> {
        self.env.as_ref()?.get("kind")?.as_str()
    }
}
