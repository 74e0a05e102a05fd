//! A dense weighted finite automaton (Def. 4.2) with compile-time capacity.
//!
//! `f(w) = t0ᵀ T_{w1} ⋯ T_{wk} tf` over at most `N` states and `K` events, with `T_ε = I`. The
//! state is a row vector updated as `tᵀ ← tᵀ T_σ`, O(N²) per event. This form holds any WFA,
//! including learned ones; for the accepting WFA of `sigma_max` use the O(1)
//! [`Monitor`](crate::Monitor), which agrees with [`DenseWfa::from_accepting`] on every word.

use nalgebra::{RealField, RowSVector, SMatrix, SVector};

use crate::{AcceptingWfa, BuildError, Event, StepError};

/// A WFA with `n_states <= N` states over `n_events <= K` events; unused rows and columns are 0.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseWfa<T: RealField + Copy, const N: usize, const K: usize> {
    n_states: usize,
    n_events: usize,
    initial: RowSVector<T, N>,
    final_weights: SVector<T, N>,
    transitions: [SMatrix<T, N, N>; K],
}

impl<T: RealField + Copy, const N: usize, const K: usize> DenseWfa<T, N, K> {
    /// An automaton with all weights 0.
    ///
    /// # Errors
    /// [`BuildError::TooManyStates`] / [`BuildError::TooManyEvents`] beyond the capacity,
    /// [`BuildError::NoEvents`] / [`BuildError::StateOutOfRange`] for zero sizes.
    pub fn new(n_states: usize, n_events: usize) -> Result<Self, BuildError> {
        if n_states == 0 {
            return Err(BuildError::StateOutOfRange);
        }
        if n_states > N {
            return Err(BuildError::TooManyStates);
        }
        if n_events == 0 {
            return Err(BuildError::NoEvents);
        }
        if n_events > K || n_events >= usize::from(Event::MAX_EVENTS) {
            return Err(BuildError::TooManyEvents);
        }
        Ok(Self {
            n_states,
            n_events,
            initial: RowSVector::zeros(),
            final_weights: SVector::zeros(),
            transitions: core::array::from_fn(|_| SMatrix::zeros()),
        })
    }

    /// The dense form of the accepting WFA of `sigma_max` (Def. 4.3).
    ///
    /// # Errors
    /// [`BuildError::TooManyStates`] if `n + 1 > N`, [`BuildError::TooManyEvents`] if the
    /// alphabet exceeds `K`.
    pub fn from_accepting<const L: usize>(wfa: &AcceptingWfa<L>) -> Result<Self, BuildError> {
        let mut d = Self::new(wfa.n_states(), usize::from(wfa.n_events()))?;
        let p: T = nalgebra::convert(wfa.params().progress());
        let c: T = nalgebra::convert(wfa.params().stationary());
        d.set_initial(0, T::one())?;
        for s in 0..d.n_states {
            d.set_final(s, T::one())?;
        }
        // T_σ = c·I + Σ_{i: s_i=σ} (p·e_i e_{i+1}ᵀ − c·e_i e_iᵀ)
        for e in 0..wfa.n_events() {
            for s in 0..d.n_states {
                d.set_transition(Event::new(e), s, s, c)?;
            }
        }
        for (i, &s) in wfa.sigma_max().iter().enumerate() {
            d.set_transition(s, i, i, T::zero())?;
            d.set_transition(s, i, i + 1, p)?;
        }
        Ok(d)
    }

    fn check(&self, state: usize, w: T) -> Result<(), BuildError> {
        if state >= self.n_states {
            return Err(BuildError::StateOutOfRange);
        }
        if !w.is_finite() {
            return Err(BuildError::NonFiniteWeight);
        }
        Ok(())
    }

    /// Sets `t0[state] = w`.
    ///
    /// # Errors
    /// [`BuildError::StateOutOfRange`], [`BuildError::NonFiniteWeight`].
    pub fn set_initial(&mut self, state: usize, w: T) -> Result<(), BuildError> {
        self.check(state, w)?;
        let slot = self
            .initial
            .get_mut(state)
            .ok_or(BuildError::StateOutOfRange)?;
        *slot = w;
        Ok(())
    }

    /// Sets `tf[state] = w`.
    ///
    /// # Errors
    /// As [`DenseWfa::set_initial`].
    pub fn set_final(&mut self, state: usize, w: T) -> Result<(), BuildError> {
        self.check(state, w)?;
        let slot = self
            .final_weights
            .get_mut(state)
            .ok_or(BuildError::StateOutOfRange)?;
        *slot = w;
        Ok(())
    }

    /// Sets `T_e[from, to] = w`.
    ///
    /// # Errors
    /// As [`DenseWfa::set_initial`], and [`BuildError::EventOutOfRange`] for ε or an id
    /// outside the alphabet (ε is always the identity).
    pub fn set_transition(
        &mut self,
        e: Event,
        from: usize,
        to: usize,
        w: T,
    ) -> Result<(), BuildError> {
        self.check(from, w)?;
        self.check(to, w)?;
        let position = e.id();
        let m = e
            .index()
            .filter(|&i| i < self.n_events)
            .and_then(|i| self.transitions.get_mut(i))
            .ok_or(BuildError::EventOutOfRange { position })?;
        let slot = m.get_mut((from, to)).ok_or(BuildError::StateOutOfRange)?;
        *slot = w;
        Ok(())
    }

    /// Number of states in use.
    pub const fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of events in the alphabet.
    pub const fn n_events(&self) -> usize {
        self.n_events
    }

    /// `T_e`, or `None` for ε or an unknown id.
    pub fn transition(&self, e: Event) -> Option<&SMatrix<T, N, N>> {
        e.index()
            .filter(|&i| i < self.n_events)
            .and_then(|i| self.transitions.get(i))
    }

    /// The initial row vector `t0ᵀ`.
    pub const fn start(&self) -> RowSVector<T, N> {
        self.initial
    }

    /// `tᵀ ← tᵀ T_e`; ε leaves `t` as it is. On error `t` is unchanged.
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] for ids outside the alphabet.
    #[inline]
    pub fn step(&self, t: &mut RowSVector<T, N>, e: Event) -> Result<(), StepError> {
        if e.is_epsilon() {
            return Ok(());
        }
        let m = self.transition(e).ok_or(StepError::UnknownEvent)?;
        *t *= m;
        Ok(())
    }

    /// `tᵀ tf`, the score of the word that led to `t`.
    pub fn weight(&self, t: &RowSVector<T, N>) -> T {
        t.iter()
            .zip(self.final_weights.iter())
            .fold(T::zero(), |acc, (&a, &b)| acc + a * b)
    }

    /// `f(word) = t0ᵀ T_{w1} ⋯ T_{wk} tf`.
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] if the word has an id outside the alphabet.
    pub fn score(&self, word: &[Event]) -> Result<T, StepError> {
        let mut t = self.start();
        for &e in word {
            self.step(&mut t, e)?;
        }
        Ok(self.weight(&t))
    }
}
