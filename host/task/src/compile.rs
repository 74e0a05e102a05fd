//! Compiling `sigma_max` into its accepting WFA (Def. 4.3): the one compile path of tp2p.

use std::collections::HashMap;
use std::fmt;

use tp2p_monitor::{AcceptingWfa, BuildError, Event, LoadError, Params, StoreError, TaskFile};

use tp2p_prefs::Dataset;

use crate::{FIRMWARE_CAPACITY, HOST_CAPACITY, HostTask};

/// Which list of event names an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ListKind {
    /// `sigma_max`.
    Sequence,
    /// The further vocabulary.
    Vocabulary,
}

impl fmt::Display for ListKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Sequence => "sequence",
            Self::Vocabulary => "vocabulary",
        })
    }
}

/// Why [`compile`] refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CompileError {
    /// The event sequence to compile is empty.
    #[error("the event sequence is empty; a task needs at least one event")]
    EmptySequence,
    /// An event name is empty.
    #[error("event name {position} of the {what} is empty")]
    EmptyEventName {
        /// 1-based position of the name.
        position: usize,
        /// Which list it is in.
        what: ListKind,
    },
    /// The task is larger than the host tools support.
    #[error("the {what} has {found} entries; the host tools support at most {capacity}")]
    TooLarge {
        /// Which list.
        what: ListKind,
        /// Its size.
        found: usize,
        /// The limit ([`HOST_CAPACITY`]).
        capacity: usize,
    },
    /// The monitor refused to build the automaton.
    #[error("cannot build the task automaton")]
    Build(#[source] BuildError),
    /// The top of a dataset's ranking is the empty word ([`task_from_ranking`]).
    #[error(
        "{dataset}: the top-ranked behaviour is the empty word (nothing happened); there is no \
         sigma_max to compile"
    )]
    EmptyTopWord {
        /// The dataset's source name.
        dataset: String,
    },
}

/// Why encoding a task failed (each would be a bug in the writer or the format).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// The monitor's encoder failed.
    #[error("cannot encode the task file")]
    Encode(#[source] StoreError),
    /// The bytes just encoded do not load back.
    #[error("the encoded task file does not load back")]
    Verify(#[source] LoadError),
    /// The encoded bytes load back as a different task.
    #[error("the encoded task file loads back as a different task")]
    RoundTrip,
}

/// Firmware monitors with the default capacity ([`FIRMWARE_CAPACITY`]) will refuse this task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CapacityWarning {
    /// Vocabulary size.
    pub events: usize,
    /// Length of `sigma_max`.
    pub sigma_len: usize,
}

impl fmt::Display for CapacityWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the task has {} events and a sigma_max of length {}; firmware monitors with the \
             default capacity ({FIRMWARE_CAPACITY}) will refuse it",
            self.events, self.sigma_len
        )
    }
}

/// A compiled task: the vocabulary (`vocabulary()[i]` names event `i`) and the accepting WFA of
/// `sigma_max`. Owned, so it outlives the bytes it was loaded from.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    vocabulary: Vec<String>,
    /// `vocabulary` inverted, so that naming an event costs one lookup (`Monitor.step` in
    /// Python resolves a name per event).
    ids: HashMap<String, u16>,
    wfa: AcceptingWfa<HOST_CAPACITY>,
}

fn check_names(names: &[String], what: ListKind) -> Result<(), CompileError> {
    match names.iter().position(String::is_empty) {
        Some(i) => Err(CompileError::EmptyEventName {
            position: i + 1,
            what,
        }),
        None => Ok(()),
    }
}

/// Compiles the top word of a ranking of `dataset` (Sec. 4.1's `sigma_max`, the field
/// `tp2p_bt::Ranking::sigma_max`) into its task, as `tp2p compile PREFS` does: the vocabulary
/// is every event of the dataset, then `extra`, so the monitor recognises off-task events too.
///
/// # Errors
/// [`CompileError::EmptyTopWord`] when `sigma_max` is the empty word (nothing to compile), and
/// [`compile`]'s errors.
pub fn task_from_ranking(
    dataset: &Dataset,
    sigma_max: &[String],
    params: Params,
    extra: &[String],
) -> Result<Compiled, CompileError> {
    if sigma_max.is_empty() {
        return Err(CompileError::EmptyTopWord {
            dataset: dataset.source().to_owned(),
        });
    }
    let mut vocabulary: Vec<String> = dataset
        .event_names()
        .into_iter()
        .map(str::to_owned)
        .collect();
    vocabulary.extend_from_slice(extra);
    compile(sigma_max, &vocabulary, params)
}

/// Compiles `sigma_max` (by event name) into its accepting WFA.
///
/// The vocabulary is the distinct names of `sigma_max` in order of first appearance, then every
/// name of `vocabulary_extra` not already in it (when compiling from a dataset: all other events
/// seen there, so the monitor recognises off-task events instead of refusing them).
///
/// # Errors
/// [`CompileError`]: an empty sequence or name, more than [`HOST_CAPACITY`] entries, or an
/// automaton the monitor refuses.
pub fn compile(
    sigma_max: &[String],
    vocabulary_extra: &[String],
    params: Params,
) -> Result<Compiled, CompileError> {
    if sigma_max.is_empty() {
        return Err(CompileError::EmptySequence);
    }
    check_names(sigma_max, ListKind::Sequence)?;
    check_names(vocabulary_extra, ListKind::Vocabulary)?;
    let too_large = |what, found| CompileError::TooLarge {
        what,
        found,
        capacity: HOST_CAPACITY,
    };
    if sigma_max.len() > HOST_CAPACITY {
        return Err(too_large(ListKind::Sequence, sigma_max.len()));
    }
    let mut vocabulary: Vec<String> = Vec::new();
    let mut index = HashMap::new();
    for name in sigma_max.iter().chain(vocabulary_extra) {
        if !index.contains_key(name.as_str()) {
            index.insert(name.as_str(), vocabulary.len());
            vocabulary.push(name.clone());
        }
    }
    let found = vocabulary.len();
    let n_events = u16::try_from(found)
        .ok()
        .filter(|_| found <= HOST_CAPACITY)
        .ok_or_else(|| too_large(ListKind::Vocabulary, found))?;
    // Every name of the sequence was inserted above, and ids are below HOST_CAPACITY.
    let events = sigma_max
        .iter()
        .map(|name| {
            let id = index
                .get(name.as_str())
                .and_then(|&i| u16::try_from(i).ok());
            id.map(Event::new)
                .ok_or_else(|| too_large(ListKind::Vocabulary, found))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let wfa = AcceptingWfa::new(&events, n_events, params).map_err(CompileError::Build)?;
    Ok(Compiled::from_parts(vocabulary, wfa))
}

impl Compiled {
    /// The task of `vocabulary` (ids below `HOST_CAPACITY`, so they fit `u16`) and `wfa`.
    fn from_parts(vocabulary: Vec<String>, wfa: AcceptingWfa<HOST_CAPACITY>) -> Self {
        let ids = (0u16..)
            .zip(&vocabulary)
            .map(|(i, n)| (n.clone(), i))
            .collect();
        Self {
            vocabulary,
            ids,
            wfa,
        }
    }

    /// Decodes a task file with the monitor's own loader.
    ///
    /// # Errors
    /// The monitor's [`LoadError`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LoadError> {
        let task = HostTask::load(bytes)?;
        Ok(Self::from_parts(
            task.vocabulary().iter().map(|&s| s.to_owned()).collect(),
            task.wfa().clone(),
        ))
    }

    /// The task as the monitor's [`TaskFile`] type, borrowing the names.
    ///
    /// # Errors
    /// [`EncodeError::Verify`] if the monitor refuses the vocabulary (cannot happen for a
    /// `Compiled` built here).
    pub fn task_file(&self) -> Result<HostTask<'_>, EncodeError> {
        let names: Vec<&str> = self.vocabulary.iter().map(String::as_str).collect();
        TaskFile::new(&names, self.wfa.clone()).map_err(EncodeError::Verify)
    }

    /// Encodes the task file, then loads the bytes back with [`TaskFile::load`] and checks that
    /// they describe this very task.
    ///
    /// # Errors
    /// [`EncodeError`] (all would be bugs).
    pub fn to_bytes(&self) -> Result<Vec<u8>, EncodeError> {
        let task = self.task_file()?;
        let mut buf = vec![0u8; task.encoded_len_bound()];
        let len = task.store(&mut buf).map_err(EncodeError::Encode)?.len();
        buf.truncate(len);
        let same = HostTask::load(&buf).map_err(EncodeError::Verify)? == task;
        if !same {
            return Err(EncodeError::RoundTrip);
        }
        Ok(buf)
    }

    /// The event names; `vocabulary()[i]` names event `i`.
    pub fn vocabulary(&self) -> &[String] {
        &self.vocabulary
    }

    /// The automaton.
    pub fn wfa(&self) -> &AcceptingWfa<HOST_CAPACITY> {
        &self.wfa
    }

    /// A monitor at progress 0, for planners, learners and daemons alike.
    pub fn monitor(&self) -> tp2p_monitor::Monitor<HOST_CAPACITY> {
        self.wfa.monitor()
    }

    /// `p` and `c`.
    pub fn params(&self) -> Params {
        *self.wfa.params()
    }

    /// `sigma_max` as event ids.
    pub fn sigma_max(&self) -> &[Event] {
        self.wfa.sigma_max()
    }

    /// `sigma_max` as event names.
    pub fn sigma_max_names(&self) -> Vec<&str> {
        self.sigma_max()
            .iter()
            .map(|&e| self.name(e).unwrap_or("?"))
            .collect()
    }

    /// The name of `e` (`None` for ε and ids outside the vocabulary).
    pub fn name(&self, e: Event) -> Option<&str> {
        self.vocabulary.get(e.index()?).map(String::as_str)
    }

    /// The id of the event called `name`.
    pub fn event(&self, name: &str) -> Option<Event> {
        self.ids.get(name).copied().map(Event::new)
    }

    /// `n`, the length of `sigma_max`.
    pub fn len(&self) -> usize {
        self.sigma_max().len()
    }

    /// Always `false`: a task has at least one event.
    pub fn is_empty(&self) -> bool {
        self.sigma_max().is_empty()
    }

    /// Whether a monitor with capacity `capacity` (for both the vocabulary and `sigma_max`)
    /// loads this task; firmware uses [`FIRMWARE_CAPACITY`].
    pub fn fits_capacity(&self, capacity: usize) -> bool {
        self.vocabulary.len() <= capacity && self.len() <= capacity
    }

    /// A warning when firmware with the default capacity would refuse the task.
    pub fn capacity_warning(&self) -> Option<CapacityWarning> {
        (!self.fits_capacity(FIRMWARE_CAPACITY)).then(|| CapacityWarning {
            events: self.vocabulary.len(),
            sigma_len: self.len(),
        })
    }
}

impl tp2p_fault::Classify for CompileError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

/// Each would be a bug in the writer or the format.
impl tp2p_fault::Classify for EncodeError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Run
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|&s| s.to_owned()).collect()
    }

    #[test]
    fn a_ranked_task_knows_every_event_of_its_dataset_then_the_extras() {
        let mut b = tp2p_prefs::DatasetBuilder::new("d.jsonl");
        for (p, r) in [(&["x", "y"][..], &["z"][..]), (&["y"], &[])] {
            b.push(&tp2p_prefs::NewJudgment {
                preferred: &names(p),
                rejected: &names(r),
                tie: false,
                annotator: None,
                time_s: None,
                id: None,
            })
            .unwrap();
        }
        let d = b.build().unwrap();
        let t =
            task_from_ranking(&d, &names(&["y"]), Params::paper(), &names(&["w", "x"])).unwrap();
        // sigma_max first, then the dataset's events in order of appearance, then the extras.
        assert_eq!(t.vocabulary(), names(&["y", "x", "z", "w"]));
        let empty = task_from_ranking(&d, &[], Params::paper(), &[]).unwrap_err();
        assert_eq!(
            empty,
            CompileError::EmptyTopWord {
                dataset: "d.jsonl".to_owned()
            }
        );
        assert!(
            empty.to_string().starts_with("d.jsonl: the top-ranked"),
            "{empty}"
        );
    }

    #[test]
    fn vocabulary_is_first_appearance_then_extras() {
        let t = compile(
            &names(&["b", "a", "b"]),
            &names(&["c", "a", "d"]),
            Params::paper(),
        )
        .unwrap();
        assert_eq!(t.vocabulary(), names(&["b", "a", "c", "d"]).as_slice());
        let ids: Vec<u16> = t.sigma_max().iter().map(|e| e.id()).collect();
        assert_eq!(ids, [0, 1, 0]);
    }

    #[test]
    fn empty_names_and_sequences_are_refused() {
        assert_eq!(
            compile(&[], &[], Params::paper()),
            Err(CompileError::EmptySequence)
        );
        assert_eq!(
            compile(&names(&["a", ""]), &[], Params::paper()),
            Err(CompileError::EmptyEventName {
                position: 2,
                what: ListKind::Sequence
            })
        );
    }

    #[test]
    fn capacity_warning_past_firmware_limit() {
        let extra: Vec<String> = (0..70).map(|i| format!("e{i}")).collect();
        let t = compile(&names(&["a"]), &extra, Params::paper()).unwrap();
        assert!(!t.fits_capacity(FIRMWARE_CAPACITY));
        assert!(
            t.capacity_warning()
                .unwrap()
                .to_string()
                .contains("71 events")
        );
        // Firmware's default TaskFile refuses it, as the warning says.
        let bytes = t.to_bytes().unwrap();
        assert_eq!(
            TaskFile::<'_, FIRMWARE_CAPACITY, FIRMWARE_CAPACITY>::load(&bytes),
            Err(LoadError::TooManyEvents { found: 71 })
        );
        let too_big: Vec<String> = (0..=HOST_CAPACITY).map(|i| format!("e{i}")).collect();
        assert!(matches!(
            compile(&names(&["a"]), &too_big, Params::paper()),
            Err(CompileError::TooLarge {
                what: ListKind::Vocabulary,
                ..
            })
        ));
    }
}
