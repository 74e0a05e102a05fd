//! Events: the letters of the words a monitor reads.
//!
//! The monitor works on numeric ids; names live in the task file's vocabulary for tools.
//! ε (the empty event, "nothing happened this step") has its own id, [`Event::EPSILON`], and is
//! the identity: `T_ε = I` (Def. 4.2), so stepping it never changes anything.
//!
//! # Level or edge?
//! The paper's words are *edge*-triggered: one letter per thing that happened. Many robots emit
//! *level*-triggered labels instead ("holding key" is true for 40 consecutive steps). Fed
//! directly, every repeat after the first would count as an off-task event and be penalised.
//! - If your labeller already emits one event per occurrence, step the monitor with it directly.
//! - If it reports one label per step that stays on while a condition holds, pass it through
//!   [`EdgeTrigger`], which turns repeats into ε.
//! - If several labels can hold at once, keep them as a bit set and use [`RisingEdges`].

use serde::{Deserialize, Serialize};

/// An event id. Ids `0..n_events` index the task's vocabulary; `u16::MAX` is ε and
/// `u16::MAX - 1` is [`Event::OTHER`], an event outside the vocabulary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(transparent)]
pub struct Event(u16);

impl Event {
    /// The empty event ε: the identity for every automaton.
    pub const EPSILON: Self = Self(u16::MAX);
    /// "Something happened that the task has no name for": an event outside the task's
    /// vocabulary, kept by [`UnknownEvent::OffTask`]. The accepting WFA and its [`Monitor`]
    /// read it as an off-task event (a deviation: the score falls by `c`), whatever the
    /// alphabet; a [`DenseWfa`](crate::DenseWfa) has no such letter and refuses it.
    ///
    /// [`Monitor`]: crate::Monitor
    pub const OTHER: Self = Self(u16::MAX - 1);
    /// One more than the largest alphabet size any automaton here can have (alphabets hold
    /// fewer than this many events, so no id of theirs is [`Event::OTHER`] or ε).
    pub const MAX_EVENTS: u16 = u16::MAX;

    /// The event with this id. `Event::new(u16::MAX)` is ε.
    pub const fn new(id: u16) -> Self {
        Self(id)
    }

    /// The numeric id.
    pub const fn id(self) -> u16 {
        self.0
    }

    /// The id as an index, or `None` for ε.
    pub const fn index(self) -> Option<usize> {
        if self.is_epsilon() {
            None
        } else {
            Some(self.0 as usize)
        }
    }

    /// Whether this is ε.
    pub const fn is_epsilon(self) -> bool {
        self.0 == u16::MAX
    }

    /// Whether this is [`Event::OTHER`].
    pub const fn is_other(self) -> bool {
        self.0 == u16::MAX - 1
    }
}

/// The one rule for an event *name* outside the task's vocabulary, used by every consumer
/// (planner, learner, vector env, `TaskMonitor`, the IPC daemon, scoring). The paper's
/// alphabet is the task's; a robot's labeller may name more than `sigma_max` mentions, and
/// those events are something the robot did that the task did not ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum UnknownEvent {
    /// An off-task event: [`Event::OTHER`], a deviation (the score falls by `c`; Def. 4.7's
    /// shaping charges `r_c`). The default: doing things the task did not ask for counts.
    #[default]
    OffTask,
    /// ε: as if nothing happened.
    Ignore,
    /// Refused: the caller reports the name as an error.
    Error,
}

impl UnknownEvent {
    /// Every rule, in the order of the docs.
    pub const ALL: [Self; 3] = [Self::OffTask, Self::Ignore, Self::Error];

    /// Its name in files and on command lines: `off-task`, `ignore`, `error`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::OffTask => "off-task",
            Self::Ignore => "ignore",
            Self::Error => "error",
        }
    }

    /// The event a name stands for, given what the vocabulary says (`known`, `None` when the
    /// name is not in it): `known` itself, else [`Event::OTHER`], ε, or `None` (refused).
    pub const fn resolve(self, known: Option<Event>) -> Option<Event> {
        match (known, self) {
            (Some(e), _) => Some(e),
            (None, Self::OffTask) => Some(Event::OTHER),
            (None, Self::Ignore) => Some(Event::EPSILON),
            (None, Self::Error) => None,
        }
    }
}

impl core::fmt::Display for UnknownEvent {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

impl core::str::FromStr for UnknownEvent {
    type Err = UnknownRuleName;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or(UnknownRuleName)
    }
}

/// A name that is not an [`UnknownEvent`] rule (expected `off-task`, `ignore` or `error`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownRuleName;

impl core::fmt::Display for UnknownRuleName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("expected one of off-task, ignore, error")
    }
}

impl core::error::Error for UnknownRuleName {}

impl From<u16> for Event {
    fn from(id: u16) -> Self {
        Self(id)
    }
}

/// Turns a level-triggered label stream into events: a label repeated on consecutive steps
/// becomes ε after its first step.
///
/// ```
/// use tp2p_monitor::{EdgeTrigger, Event};
/// let holding = Event::new(3);
/// let mut edge = EdgeTrigger::new();
/// assert_eq!(edge.filter(holding), holding);
/// assert_eq!(edge.filter(holding), Event::EPSILON); // still holding: nothing new happened
/// assert_eq!(edge.filter(Event::EPSILON), Event::EPSILON); // label dropped
/// assert_eq!(edge.filter(holding), holding); // picked up again: a new event
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EdgeTrigger {
    last: Event,
}

impl EdgeTrigger {
    /// A trigger that has seen nothing yet.
    pub const fn new() -> Self {
        Self {
            last: Event::EPSILON,
        }
    }

    /// The event this step contributes: `label` on its first step, ε while it repeats.
    pub fn filter(&mut self, label: Event) -> Event {
        let out = if label == self.last {
            Event::EPSILON
        } else {
            label
        };
        self.last = label;
        out
    }

    /// Forget the previous label (at an episode boundary).
    pub fn reset(&mut self) {
        self.last = Event::EPSILON;
    }
}

impl Default for EdgeTrigger {
    fn default() -> Self {
        Self::new()
    }
}

/// Rising edges of a set of up to 64 simultaneous boolean labels (bit `i` = event `i`).
///
/// ```
/// use tp2p_monitor::{Event, RisingEdges};
/// let mut edges = RisingEdges::new();
/// let mut got = [Event::EPSILON; 2];
/// assert_eq!(edges.update(0b101, &mut got), 2); // events 0 and 2 switched on
/// assert_eq!(got, [Event::new(0), Event::new(2)]);
/// assert_eq!(edges.update(0b111, &mut got), 1); // only event 1 is new
/// assert_eq!(got[0], Event::new(1));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RisingEdges {
    last: u64,
}

impl RisingEdges {
    /// No label held yet.
    pub const fn new() -> Self {
        Self { last: 0 }
    }

    /// Records the labels that hold now and writes the ones that just switched on into `out`,
    /// in increasing id order. Returns how many were written; edges beyond `out.len()` are
    /// dropped (size `out` for the labels that can switch on in one step).
    pub fn update(&mut self, active: u64, out: &mut [Event]) -> usize {
        let mut rising = active & !self.last;
        self.last = active;
        let mut n = 0;
        for slot in out.iter_mut() {
            if rising == 0 {
                break;
            }
            // trailing_zeros of a non-zero u64 is < 64, so it fits a u16.
            let bit = u16::try_from(rising.trailing_zeros()).unwrap_or(Event::EPSILON.id());
            *slot = Event::new(bit);
            rising &= rising - 1;
            n += 1;
        }
        n
    }

    /// Forget the held labels (at an episode boundary).
    pub fn reset(&mut self) {
        self.last = 0;
    }
}
