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

use core::fmt;

use crate::{BuildError, Event, Params, StepError};

/// What one event did to the monitor (`advanced`, `deviated` or `epsilon` in JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StepKind {
    /// The event was the next one of `sigma_max`: progress rose by one, the score by `p`.
    Advanced,
    /// Any other non-ε event (including events after completion and [`Event::OTHER`]): the
    /// score fell by `c`.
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
    /// Its lower-case name, as in JSON: `advanced`, `deviated` or `epsilon`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Advanced => "advanced",
            Self::Deviated => "deviated",
            Self::Epsilon => "epsilon",
        }
    }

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
// `repr(C)`, fields a step reads first: their offsets stay small whatever `L` is, which ARMv6-M's
// 5-bit load and store offsets need.
#[derive(Clone, PartialEq)]
#[repr(C)]
pub struct AcceptingWfa<const L: usize> {
    n_events: u16,
    len: u16,
    /// `sigma_max` in `seq[..len]`, ε in the rest: `seq.get(k)` is then `sigma_max[k]` or ε
    /// for every `k <= n` (a step's lookup needs no load of the length), and the derived
    /// `PartialEq` compares `sigma_max`.
    seq: [Event; L],
    params: Params,
}

// As the derived one would print a `Vec` of `sigma_max` (the padding is no information).
#[expect(
    clippy::missing_fields_in_debug,
    reason = "len and seq are shown as sigma_max"
)]
impl<const L: usize> fmt::Debug for AcceptingWfa<L> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("AcceptingWfa")
            .field("sigma_max", &self.sigma_max())
            .field("n_events", &self.n_events)
            .field("params", &self.params)
            .finish()
    }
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
        let mut seq = [Event::EPSILON; L];
        let mut len = 0;
        for (position, &e) in (0u16..).zip(sigma_max) {
            if e.is_epsilon() {
                return Err(BuildError::EpsilonInSequence { position });
            }
            if e.id() >= n_events {
                return Err(BuildError::EventOutOfRange { position });
            }
            *seq.get_mut(usize::from(position))
                .ok_or(BuildError::SequenceTooLong)? = e;
            len = position + 1;
        }
        Ok(Self {
            n_events,
            len,
            seq,
            params,
        })
    }

    /// `sigma_max`.
    pub fn sigma_max(&self) -> &[Event] {
        // `len <= L` by construction.
        self.seq.get(..usize::from(self.len)).unwrap_or(&[])
    }

    /// `n`, the length of `sigma_max`.
    pub fn len(&self) -> u16 {
        self.len
    }

    /// Always `false`: a task has at least one event.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The number of states, `n + 1`.
    pub fn n_states(&self) -> usize {
        usize::from(self.len) + 1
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

    /// [`AcceptingWfa::next`] for a `k <= n` the caller guarantees, so it skips that check
    /// ([`Monitor::step`] makes the same decision on a cached `sigma_max[k]`). ε is tested
    /// first (the commonest event of a robot's stream); a match with `sigma_max[k]` needs no
    /// range check, since `sigma_max` holds only ids of the alphabet; at `k = n` the expected
    /// event is ε, which never gets here, so every non-ε event after completion is off-task.
    #[inline]
    fn next_from_valid(&self, k: u16, e: Event) -> Result<(u16, StepKind), StepError> {
        if e.is_epsilon() {
            Ok((k, StepKind::Epsilon))
        } else if self.expected_at(usize::from(k)) == e {
            Ok((k + 1, StepKind::Advanced))
        } else if e.id() < self.n_events || e.is_other() {
            Ok((k, StepKind::Deviated))
        } else {
            Err(StepError::UnknownEvent)
        }
    }

    /// `sigma_max[k]`, or ε for `k >= n` (ε never advances, so it stands for "nothing").
    #[inline]
    fn expected_at(&self, k: usize) -> Event {
        self.seq.get(k).copied().unwrap_or(Event::EPSILON)
    }

    /// `sigma_max[k]` widened, for `k >= n` a value no non-ε event has (ε's id, or `u32::MAX`
    /// past the capacity, which is cheaper to make than ε's id).
    #[inline]
    fn next_id(&self, k: usize) -> u32 {
        match self.seq.get(k) {
            Some(&e) => u32::from(e.id()),
            None => u32::MAX,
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
// The state `(k, m)` is held in a form a step reads cheaply (`state()` assembles it), ahead of the
// automaton (`repr(C)`) so that its offsets are small for any `L`, as in `AcceptingWfa`.
#[derive(Clone, PartialEq)]
#[repr(C)]
pub struct Monitor<const L: usize> {
    /// Progress `k`.
    progress: u16,
    last: Option<StepKind>,
    /// The id of `sigma_max[k]`, the one event that advances; once done, no event's id
    /// ([`AcceptingWfa::next_id`]). A function of `wfa` and `progress` (so the derived
    /// `PartialEq` means what it did), cached so that a step tests for progress with one
    /// compare instead of a bounds check and an indexed load.
    next: u32,
    /// `m`, saturating at `u64::MAX`, as two words: an off-task step on a 32-bit core then
    /// touches only the low one (the carry comes once per 2³² off-task events).
    deviations: Count64,
    wfa: AcceptingWfa<L>,
}

/// A `u64` counter kept as two `u32` words, incremented with saturation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Count64 {
    lo: u32,
    hi: u32,
}

impl Count64 {
    fn new(v: u64) -> Self {
        // Both fit: the `unwrap_or`s never apply.
        Self {
            lo: u32::try_from(v & u64::from(u32::MAX)).unwrap_or(u32::MAX),
            hi: u32::try_from(v >> 32).unwrap_or(u32::MAX),
        }
    }

    const fn get(self) -> u64 {
        ((self.hi as u64) << 32) | self.lo as u64
    }

    /// `self = self.saturating_add(1)`.
    #[inline]
    fn increment(&mut self) {
        let (lo, carry) = self.lo.overflowing_add(1);
        self.lo = lo;
        if carry {
            self.carry();
        }
    }

    /// The low word wrapped to 0: carry into the high word, or undo at `u64::MAX`.
    #[cold]
    #[inline]
    fn carry(&mut self) {
        if self.hi == u32::MAX {
            self.lo = u32::MAX;
        } else {
            self.hi += 1;
        }
    }
}

// The fields a reader knows: the automaton, the state `(k, m)` and the last step.
#[expect(
    clippy::missing_fields_in_debug,
    reason = "progress, next and deviations are shown as state"
)]
impl<const L: usize> fmt::Debug for Monitor<L> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Monitor")
            .field("wfa", &self.wfa)
            .field("state", &self.state())
            .field("last", &self.last)
            .finish()
    }
}

impl<const L: usize> Monitor<L> {
    /// A monitor for `wfa` at its initial state.
    pub const fn new(wfa: AcceptingWfa<L>) -> Self {
        let next = match wfa.seq.as_slice().first() {
            Some(e) => e.id() as u32,
            None => u32::MAX,
        };
        Self {
            wfa,
            progress: 0,
            next,
            deviations: Count64 { lo: 0, hi: 0 },
            last: None,
        }
    }

    /// Reads one event. O(1); on error nothing changes.
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] for ids outside the alphabet.
    #[inline]
    pub fn step(&mut self, e: Event) -> Result<Step, StepError> {
        self.step_with(e, |s| s)
    }

    /// [`Monitor::step`], handing the [`Step`] to `put` where each outcome is decided, before
    /// the monitor changes (so if `put` panics, the event was not read). For a caller that
    /// stores the step (the C API's out-parameter): each outcome then writes its own, where
    /// one returned `Step` makes the compiler merge the three writes and pay a register copy
    /// per event (README, "On microcontrollers").
    ///
    /// ```
    /// use tp2p_monitor::{AcceptingWfa, Event, Params, StepKind};
    /// let wfa = AcceptingWfa::<8>::new(&[Event::new(0)], 1, Params::paper())?;
    /// let mut m = wfa.monitor();
    /// let mut log = [None; 2];
    /// m.step_with(Event::EPSILON, |s| log[0] = Some(s.kind))?;
    /// m.step_with(Event::new(0), |s| log[1] = Some(s.kind))?;
    /// assert_eq!(log, [Some(StepKind::Epsilon), Some(StepKind::Advanced)]);
    /// assert!(m.step_with(Event::new(7), |_| unreachable!()).is_err());
    /// # Ok::<(), Box<dyn core::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// As [`Monitor::step`]; `put` is not called then.
    #[inline]
    pub fn step_with<R>(&mut self, e: Event, put: impl FnOnce(Step) -> R) -> Result<R, StepError> {
        // The decision of `AcceptingWfa::next_from_valid`, in its order (ε, `sigma_max[k]`, the
        // rest of the alphabet, unknown), on the cached `next`, which once done matches no
        // event (ε is ruled out first), so progress never passes `n`. `progress <= n` holds:
        // it starts at 0, rises only on a match (so `k < n`), and `set_state` refuses more.
        // One return per outcome, each writing only what changes (`progress` only on advance):
        // fewer instructions per event on Cortex-M (README, "On microcontrollers").
        let from = self.progress;
        if e.is_epsilon() {
            let r = put(Step {
                kind: StepKind::Epsilon,
                from,
                to: from,
            });
            self.last = Some(StepKind::Epsilon);
            return Ok(r);
        }
        if u32::from(e.id()) == self.next {
            // `from < n`, so neither `+ 1` overflows.
            let r = put(Step {
                kind: StepKind::Advanced,
                from,
                to: from + 1,
            });
            self.progress = from + 1;
            self.next = self.wfa.next_id(usize::from(from) + 1);
            self.last = Some(StepKind::Advanced);
            return Ok(r);
        }
        // `Event::OTHER` (a name outside the vocabulary, kept as off-task) deviates too.
        // One compare for both: shifted by 2, OTHER (`u16::MAX - 1`) is 0 and the alphabet
        // `2..n + 2` (ε, which would be 1, returned above); u32, so `n + 2` cannot wrap.
        if u32::from(e.id().wrapping_add(2)) < u32::from(self.wfa.n_events) + 2 {
            let r = put(Step {
                kind: StepKind::Deviated,
                from,
                to: from,
            });
            self.deviations.increment();
            self.last = Some(StepKind::Deviated);
            return Ok(r);
        }
        Err(StepError::UnknownEvent)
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
        self.progress = 0;
        self.next = self.wfa.next_id(0);
        self.deviations = Count64::default();
        self.last = None;
    }

    /// The current state.
    pub const fn state(&self) -> MonitorState {
        MonitorState {
            progress: self.progress,
            deviations: self.deviations.get(),
        }
    }

    /// Restores a state saved with [`Monitor::state`] (for example from a replay buffer).
    ///
    /// # Errors
    /// [`StepError::InvalidState`] if `state.progress > n`.
    pub fn set_state(&mut self, state: MonitorState) -> Result<(), StepError> {
        if state.progress > self.wfa.len() {
            return Err(StepError::InvalidState);
        }
        self.progress = state.progress;
        self.next = self.wfa.next_id(usize::from(state.progress));
        self.deviations = Count64::new(state.deviations);
        self.last = None;
        Ok(())
    }

    /// The automaton.
    pub const fn wfa(&self) -> &AcceptingWfa<L> {
        &self.wfa
    }

    /// Progress `k`.
    pub const fn progress(&self) -> u16 {
        self.progress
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
        self.progress == self.wfa.len()
    }

    /// The event that would advance the monitor, or `None` when done.
    pub fn expected(&self) -> Option<Event> {
        self.wfa
            .sigma_max()
            .get(usize::from(self.progress))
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
        f64::from(self.progress) * p.ln_progress()
            + self.deviations.get() as f64 * p.ln_stationary()
    }

    /// `f(w) = p^k c^m`; underflows to 0 after some thousands of off-task events, so compare
    /// long runs with [`Monitor::log_score`].
    pub fn score(&self) -> f64 {
        let p = self.wfa.params();
        libm::pow(p.progress(), f64::from(self.progress))
            * libm::pow(p.stationary(), self.deviations.get() as f64)
    }
}
