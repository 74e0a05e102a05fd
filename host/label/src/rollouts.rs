//! The candidate behaviours: a rollouts file (`tp2p-rollout/2`, or `/1`; `docs/rollouts.md`)
//! read by `tp2p-rollout`, with errors that name `file:line` and the field, and what the page
//! shows of each rollout: its word, each event's time on the media's clock, its media (a video
//! or image frames, served only from the list in the file) and, for the warehouse, the states
//! it draws natively. Never its simulated ground truth `hidden`, the generator's `intended`
//! ordering and `noise`, `policy`/`source`, or other `env` metadata.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use tp2p_rollout::{Rollout, RolloutError, RolloutFile, WAREHOUSE_KIND};
use tp2p_warehouse::record::Rollout as WarehouseRollout;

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
    /// The file as read.
    pub file: RolloutFile,
    /// The behaviour of each rollout, file order.
    pub behaviours: Vec<Behaviour>,
    /// The warehouse's typed view of each rollout whose `env.kind` is the warehouse's.
    pub warehouse: Vec<Option<WarehouseRollout>>,
    /// Each rollout's image frames, resolved (empty: none).
    frames: Vec<Vec<PathBuf>>,
}

/// Why a rollouts file was refused.
#[derive(Debug, thiserror::Error)]
pub enum RolloutsError {
    /// The file could not be read, or a line is not a rollout (names `file:line` and field).
    #[error(transparent)]
    File(#[from] RolloutError),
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

/// The image types the page shows, by file extension.
pub fn image_type(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "png" => Some("image/png"),
        "jpg" | "jpeg" => Some("image/jpeg"),
        "webp" => Some("image/webp"),
        _ => None,
    }
}

fn check_image_types(file: &RolloutFile) -> Result<(), RolloutError> {
    for (i, r) in file.rollouts.iter().enumerate() {
        let files = r.frames.iter().flat_map(|f| f.files.iter().enumerate());
        for (k, name) in files {
            if image_type(Path::new(name)).is_none() {
                return Err(file.invalid(
                    i,
                    format!("frames.files[{k}]"),
                    format!("is {name:?}, expected a .png, .jpg, .jpeg or .webp file"),
                ));
            }
        }
    }
    Ok(())
}

impl RolloutSet {
    /// Reads and checks the rollouts file at `path`: every media file must exist, every
    /// rollout whose `env.kind` is the warehouse's must be a warehouse rollout, and there must
    /// be two distinct words.
    ///
    /// # Errors
    /// [`RolloutsError`] naming the file and line.
    pub fn read(path: &Path) -> Result<Self, RolloutsError> {
        let file = RolloutFile::read(path)?;
        file.check_media()?;
        check_image_types(&file)?;
        let mut warehouse = Vec::new();
        for (i, r) in file.rollouts.iter().enumerate() {
            warehouse.push(if r.env_kind() == Some(WAREHOUSE_KIND) {
                let w = WarehouseRollout::from_v2(r).map_err(|(f, m)| file.invalid(i, f, m))?;
                Some(w)
            } else {
                None
            });
        }
        let behaviours: Vec<Behaviour> = file
            .rollouts
            .iter()
            .map(|r| Behaviour {
                id: r.id,
                word: r.word.clone(),
                video: r.video.as_deref().map(|v| file.resolve(v)),
            })
            .collect();
        let frames = file
            .rollouts
            .iter()
            .map(|r| {
                r.frames
                    .iter()
                    .flat_map(|f| f.files.iter().map(|n| file.resolve(n)))
                    .collect()
            })
            .collect();
        let distinct: HashSet<&[String]> = behaviours.iter().map(|b| b.word.as_slice()).collect();
        if distinct.len() < 2 {
            return Err(RolloutsError::TooFewWords {
                path: path.display().to_string(),
                found: distinct.len(),
            });
        }
        Ok(Self {
            file,
            behaviours,
            warehouse,
            frames,
        })
    }

    fn index(&self, id: usize) -> Option<usize> {
        self.file.rollouts.iter().position(|r| r.id == id)
    }

    /// The rollout with `id`.
    pub fn get(&self, id: usize) -> Option<&Rollout> {
        self.file.rollouts.get(self.index(id)?)
    }

    /// The warehouse view of rollout `id`, when it is a warehouse rollout.
    pub fn warehouse(&self, id: usize) -> Option<&WarehouseRollout> {
        self.warehouse.get(self.index(id)?)?.as_ref()
    }

    /// Media `k` of rollout `id`, a file named in the rollouts file (never a path from a
    /// request): `k = 0` its video, `k = 1 + i` its frame `i` (the page's `/media/<id>/<k>`).
    pub fn media(&self, id: usize, k: usize) -> Option<&Path> {
        let i = self.index(id)?;
        match k.checked_sub(1) {
            None => self.behaviours.get(i)?.video.as_deref(),
            Some(f) => self.frames.get(i)?.get(f).map(PathBuf::as_path),
        }
    }

    /// Every media file as `(rollout id, k, path)`, `k` as in [`Self::media`]: the table of
    /// files the page may fetch.
    pub fn media_entries(&self) -> impl Iterator<Item = (usize, usize, &Path)> {
        self.behaviours
            .iter()
            .zip(&self.frames)
            .flat_map(|(b, frames)| {
                let video = b.video.as_deref().map(|v| (b.id, 0, v));
                let frames = (1..).zip(frames).map(move |(k, f)| (b.id, k, f.as_path()));
                video.into_iter().chain(frames)
            })
    }

    /// The video of rollout `id`, as named in the rollouts file.
    pub fn video(&self, id: usize) -> Option<&Path> {
        self.behaviours.get(self.index(id)?)?.video.as_deref()
    }

    /// Every rollout's hidden return by id (what a simulated human answers from).
    ///
    /// # Errors
    /// [`RolloutError::Invalid`] naming the line of the first rollout without `hidden.return`.
    pub fn hidden_returns(&self) -> Result<Vec<(usize, f64)>, RolloutError> {
        let returns = self.file.hidden_returns()?;
        Ok(self
            .file
            .rollouts
            .iter()
            .map(|r| r.id)
            .zip(returns)
            .collect())
    }

    /// What the page shows of rollout `id`: its word, events with their times on the media's
    /// clock (`null`: not known, the page counts steps), whether it has a video, how many
    /// frames and at what rate, and the warehouse's drawing data (`warehouse`: `env`,
    /// `actions`, `states`) when it is one. Not `hidden`, `intended`, `noise`, `policy`,
    /// `source` or other `env` metadata.
    pub fn display(&self, id: usize) -> Option<serde_json::Value> {
        let i = self.index(id)?;
        let r = self.file.rollouts.get(i)?;
        let events: Vec<_> = r
            .events
            .iter()
            .enumerate()
            .map(
                |(k, e)| serde_json::json!({"t": e.t, "event": e.event, "time_s": r.event_time(k)}),
            )
            .collect();
        let warehouse =
            self.warehouse.get(i).and_then(Option::as_ref).map(
                |w| serde_json::json!({"env": w.env, "actions": w.actions, "states": w.frames}),
            );
        Some(serde_json::json!({
            "id": r.id,
            "events": events,
            "word": r.word,
            "steps": r.steps,
            "video": r.video.is_some(),
            "frames": self.frames.get(i).map_or(0, Vec::len),
            "fps": r.media_fps(),
            "warehouse": warehouse,
            "terminated": r.terminated,
            "truncated": r.truncated,
        }))
    }
}

impl tp2p_fault::Classify for RolloutsError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::File(e) => e.fault(),
            Self::TooFewWords { .. } => tp2p_fault::Fault::Input,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn media_by_id_and_index_only_as_named() {
        let dir = tempfile::tempdir().unwrap();
        for f in ["v.webm", "a.png", "b.jpg"] {
            std::fs::write(dir.path().join(f), f).unwrap();
        }
        let lines = [
            r#"{"format":"tp2p-rollout/2","id":4,"events":[],"word":[],"video":"v.webm","fps":2}"#,
            r#"{"format":"tp2p-rollout/2","id":7,"events":[{"t":1,"event":"a"}],"word":["a"],"frames":{"fps":1,"files":["a.png","b.jpg"]}}"#,
        ];
        let path = dir.path().join("r.jsonl");
        std::fs::write(&path, lines.join("\n")).unwrap();
        let set = RolloutSet::read(&path).unwrap();
        let d = dir.path();
        assert_eq!(set.media(4, 0), Some(d.join("v.webm").as_path()));
        assert_eq!(set.media(4, 1), None);
        assert_eq!(set.media(7, 0), None);
        assert_eq!(set.media(7, 2), Some(d.join("b.jpg").as_path()));
        assert_eq!(set.media(7, 3), None);
        let all: Vec<_> = set
            .media_entries()
            .map(|(id, k, p)| (id, k, p.to_owned()))
            .collect();
        assert_eq!(
            all,
            [
                (4, 0, d.join("v.webm")),
                (7, 1, d.join("a.png")),
                (7, 2, d.join("b.jpg"))
            ]
        );
        // A frame that is not an image is refused at reading, naming the line and field.
        std::fs::write(&path, lines[1].replace("b.jpg", "v.webm")).unwrap();
        let err = RolloutSet::read(&path).unwrap_err().to_string();
        assert!(err.ends_with(":1: field \"frames.files[1]\": is \"v.webm\", expected a .png, .jpg, .jpeg or .webp file"), "{err}");
    }
}
