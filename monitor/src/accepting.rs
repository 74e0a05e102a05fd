//! The accepting WFA of `sigma_max` (Def. 4.3) and its compiled O(1) monitor.
//!
//! For `sigma_max = s_0 … s_{n−1}` the automaton has `n + 1` states (progress `0..=n`; the paper
//! writes `n`, which drops the accepting state), `t0 = e_0`, `tf = 1`, `T_ε = I` and
//!
//! `T_σ = c·I + Σ_{i: s_i = σ} (p·e_i e_{i+1}ᵀ − c·e_i e_iᵀ)`,
//!
//! with the state moving as a **row** vector, `tᵀ ← tᵀ T_σ` (the paper's column-vector update
//! is a slip). From `e_k`, event `σ` gives `p·e_{k+1}` if `σ = s_k` and `c·e_k` otherwise, so the
//! state is always `p^k c^m · e_k`, where `k` is the progress and `m` the number of off-task
//! (non-ε, non-advancing) events so far. [`Monitor`] keeps exactly `(k, m)` as integers: a step is
//! a compare and an increment, exact for any run length, and `ln f = k ln p + m ln c` is derived
//! on demand, so a million off-task events neither underflow nor blur the sign of a change.

use crate::{BuildError, Event, Params, StepError};

/// What one event did to the monitor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StepKind {
    /// The event was the next one of `sigma_max`: progress rose by one, the score by `p`.
    Advanced,
    /// Any other non-ε event (including events after completion): the score fell by `c`.
    Deviated,
    /// ε: nothing changed.
    Epsilon,
}

/// Direction of the score change over one step (what Def. 4.7's reward looks at).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ScoreChange {
    /// `f(w σ) > f(w)`.
    Rose,
    /// `f(w σ) < f(w)`.
    Fell,
    /// `f(w σ) = f(w)`.
    Unchanged,
}

impl ScoreChange {
    /// Compares two scores (or two log-scores). NaN compares as unchanged.
    pub fn between<T: PartialOrd>(before: &T, after: &T) -> Self {
        match after.partial_cmp(before) {
            Some(core::cmp::Ordering::Greater) => Self::Rose,
            Some(core::cmp::Ordering::Less) => Self::Fell,
            _ => Self::Unchanged,
        }
    }
}

impl StepKind {
    /// The score change this step caused. Exact: `p > 1` and `0 < c < 1` fix the sign.
    pub const fn score_change(self) -> ScoreChange {
        match self {
            Self::Advanced => ScoreChange::Rose,
            Self::Deviated => ScoreChange::Fell,
            Self::Epsilon => ScoreChange::Unchanged,
        }
    }
}

/// The accepting WFA `A^max` of `sigma_max`, held as the sequence itself (at most `L` events)
/// over an alphabet of `n_events` ids, with its [`Params`].
#[derive(Debug, Clone, PartialEq)]
pub struct AcceptingWfa<const L: usize> {
    sigma_max: heapless::Vec<Event, L>,
    n_events: u16,
    params: Params,
}

impl<const L: usize> AcceptingWfa<L> {
    /// Builds `A^max` for `sigma_max` over the alphabet `0..n_events`.
    ///
    /// # Errors
    /// [`BuildError`] if `sigma_max` is empty, longer than `L`, contains ε or an id
    /// `>= n_events`, or if `n_events` is 0 or `u16::MAX` (ε's id).
    pub fn new(sigma_max: &[Event], n_events: u16, params: Params) -> Result<Self, BuildError> {
        if n_events == 0 {
            return Err(BuildError::NoEvents);
        }
        if n_events == Event::MAX_EVENTS {
            return Err(BuildError::TooManyEvents);
        }
        if sigma_max.is_empty() {
            return Err(BuildError::EmptySequence);
        }
        // Progress is a u16, so n must fit one even when L is larger.
        if sigma_max.len() >= usize::from(u16::MAX) {
            return Err(BuildError::SequenceTooLong);
        }
        let mut seq = heapless::Vec::new();
        for (position, &e) in (0u16..).zip(sigma_max) {
            if e.is_epsilon() {
                return Err(BuildError::EpsilonInSequence { position });
            }
            if e.id() >= n_events {
                return Err(BuildError::EventOutOfRange { position });
            }
            seq.push(e).map_err(|_| BuildError::SequenceTooLong)?;
        }
        Ok(Self {
            sigma_max: seq,
            n_events,
            params,
        })
    }

    /// `sigma_max`.
    pub fn sigma_max(&self) -> &[Event] {
        &self.sigma_max
    }

    /// `n`, the length of `sigma_max`.
    pub fn len(&self) -> u16 {
        // Checked in `new`: the length is below u16::MAX.
        u16::try_from(self.sigma_max.len()).unwrap_or(u16::MAX)
    }

    /// Always `false`: a task has at least one event.
    pub fn is_empty(&self) -> bool {
        self.sigma_max.is_empty()
    }

    /// The number of states, `n + 1`.
    pub fn n_states(&self) -> usize {
        self.sigma_max.len() + 1
    }

    /// The alphabet size (ids `0..n_events`, ε excluded).
    pub const fn n_events(&self) -> u16 {
        self.n_events
    }

    /// `p` and `c`.
    pub const fn params(&self) -> &Params {
        &self.params
    }

    /// The transition function of the product construction: from progress `k`, event `e`
    /// leads to progress `k'` with the given kind. O(1).
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] for ids outside the alphabet, [`StepError::InvalidState`]
    /// for `k > n`.
    #[inline]
    pub fn next(&self, k: u16, e: Event) -> Result<(u16, StepKind), StepError> {
        if k > self.len() {
            return Err(StepError::InvalidState);
        }
        self.next_from_valid(k, e)
    }

    /// [`AcceptingWfa::next`] for a `k <= n` the caller guarantees ([`Monitor`] keeps it as an
    /// invariant), so the hot path skips that check. ε is tested first (the commonest event
    /// of a robot's stream); a match with `sigma_max[k]` needs no range check, since
    /// `sigma_max` holds only ids of the alphabet; at `k = n` `get` is `None`, so every
    /// non-ε event after completion is off-task.
    #[inline]
    fn next_from_valid(&self, k: u16, e: Event) -> Result<(u16, StepKind), StepError> {
        if e.is_epsilon() {
            Ok((k, StepKind::Epsilon))
        } else if self.sigma_max.get(usize::from(k)) == Some(&e) {
            Ok((k + 1, StepKind::Advanced))
        } else if e.id() < self.n_events {
            Ok((k, StepKind::Deviated))
        } else {
            Err(StepError::UnknownEvent)
        }
    }

    /// A monitor at the initial state `e_0`.
    pub fn monitor(&self) -> Monitor<L> {
        Monitor::new(self.clone())
    }

    /// `ln f(word)`.
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] if the word contains an id outside the alphabet.
    pub fn log_score(&self, word: &[Event]) -> Result<f64, StepError> {
        let mut m = self.monitor();
        m.run(word)?;
        Ok(m.log_score())
    }

    /// `f(word) = t0ᵀ T_{w1} ⋯ T_{wk} tf`. May underflow to 0 for very long words; use
    /// [`AcceptingWfa::log_score`] to compare those.
    ///
    /// # Errors
    /// As [`AcceptingWfa::log_score`].
    pub fn score(&self, word: &[Event]) -> Result<f64, StepError> {
        let mut m = self.monitor();
        m.run(word)?;
        Ok(m.score())
    }

    /// `f(sigma_max) = p^n`, the unique maximum of `f` over all words (Lemma 4.4).
    pub fn max_score(&self) -> f64 {
        libm::pow(self.params.progress(), f64::from(self.len()))
    }
}

/// The monitor's whole state: progress `k` (the WFA state `e_k`) and the number `m` of
/// off-task events. Small and `Copy`, so a learner can store it beside an observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MonitorState {
    /// Progress `k` in `0..=n`: the first `k` events of `sigma_max` have happened, in order.
    pub progress: u16,
    /// Off-task events so far (saturates at `u64::MAX`).
    pub deviations: u64,
}

/// One step of a [`Monitor`]: what happened and the progress before and after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Step {
    /// What the event did.
    pub kind: StepKind,
    /// Progress before the event.
    pub from: u16,
    /// Progress after the event.
    pub to: u16,
}

/// The compiled accepting monitor of `sigma_max`: O(1) steps, integer state, no allocation.
///
/// ```
/// use tp2p_monitor::{AcceptingWfa, Event, Params, StepKind};
/// let (pickup_box, open_door) = (Event::new(0), Event::new(1));
/// let wfa = AcceptingWfa::<8>::new(&[pickup_box, open_door], 2, Params::paper())?;
/// let mut m = wfa.monitor();
/// assert_eq!(m.step(pickup_box)?.kind, StepKind::Advanced);
/// assert_eq!(m.step(pickup_box)?.kind, StepKind::Deviated);
/// assert_eq!(m.step(Event::EPSILON)?.kind, StepKind::Epsilon);
/// assert_eq!(m.step(open_door)?.kind, StepKind::Advanced);
/// assert!(m.is_done());
/// assert!((m.score() - 1.171875).abs() < 1e-12); // 1.25 · 0.75 · 1.25
/// # Ok::<(), Box<dyn core::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor<const L: usize> {
    wfa: AcceptingWfa<L>,
    state: MonitorState,
    last: Option<StepKind>,
}

impl<const L: usize> Monitor<L> {
    /// A monitor for `wfa` at its initial state.
    pub const fn new(wfa: AcceptingWfa<L>) -> Self {
        Self {
            wfa,
            state: MonitorState {
                progress: 0,
                deviations: 0,
            },
            last: None,
        }
    }

    /// Reads one event. O(1); on error nothing changes.
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] for ids outside the alphabet.
    #[inline]
    pub fn step(&mut self, e: Event) -> Result<Step, StepError> {
        let from = self.state.progress;
        // `progress <= n` always holds: it starts at 0, rises only on a match with
        // `sigma_max[k]` (so `k < n`), and `set_state` refuses anything larger.
        let (to, kind) = self.wfa.next_from_valid(from, e)?;
        self.state.progress = to;
        if kind == StepKind::Deviated {
            self.state.deviations = self.state.deviations.saturating_add(1);
        }
        self.last = Some(kind);
        Ok(Step { kind, from, to })
    }

    /// Reads a whole word, stopping at the first unknown event (the events before it stay read).
    ///
    /// # Errors
    /// As [`Monitor::step`].
    pub fn run(&mut self, word: &[Event]) -> Result<(), StepError> {
        for &e in word {
            self.step(e)?;
        }
        Ok(())
    }

    /// Back to `e_0`.
    pub fn reset(&mut self) {
        self.state = MonitorState::default();
        self.last = None;
    }

    /// The current state.
    pub const fn state(&self) -> MonitorState {
        self.state
    }

    /// Restores a state saved with [`Monitor::state`] (for example from a replay buffer).
    ///
    /// # Errors
    /// [`StepError::InvalidState`] if `state.progress > n`.
    pub fn set_state(&mut self, state: MonitorState) -> Result<(), StepError> {
        if state.progress > self.wfa.len() {
            return Err(StepError::InvalidState);
        }
        self.state = state;
        self.last = None;
        Ok(())
    }

    /// The automaton.
    pub const fn wfa(&self) -> &AcceptingWfa<L> {
        &self.wfa
    }

    /// Progress `k`.
    pub const fn progress(&self) -> u16 {
        self.state.progress
    }

    /// `n`, the length of `sigma_max`.
    pub fn len(&self) -> u16 {
        self.wfa.len()
    }

    /// Always `false`; see [`AcceptingWfa::is_empty`].
    pub fn is_empty(&self) -> bool {
        self.wfa.is_empty()
    }

    /// Whether all of `sigma_max` has happened (progress `n`).
    pub fn is_done(&self) -> bool {
        self.state.progress == self.wfa.len()
    }

    /// The event that would advance the monitor, or `None` when done.
    pub fn expected(&self) -> Option<Event> {
        self.wfa
            .sigma_max
            .get(usize::from(self.state.progress))
            .copied()
    }

    /// What the last step did (`None` after construction or reset).
    pub const fn last(&self) -> Option<StepKind> {
        self.last
    }

    /// `ln f(w) = k ln p + m ln c` for the word `w` read so far. Exact up to one rounding of
    /// each product for any run length.
    pub fn log_score(&self) -> f64 {
        let p = self.wfa.params();
        f64::from(self.state.progress) * p.ln_progress()
            + self.state.deviations as f64 * p.ln_stationary()
    }

    /// `f(w) = p^k c^m`; underflows to 0 after some thousands of off-task events, so compare
    /// long runs with [`Monitor::log_score`].
    pub fn score(&self) -> f64 {
        let p = self.wfa.params();
        libm::pow(p.progress(), f64::from(self.state.progress))
            * libm::pow(p.stationary(), self.state.deviations as f64)
    }
}
