//! The stochastic warehouse for the RL branch (paper Sec. 4, stochastic systems).
//!
//! With probability `slip` a movement action (left, right, forward) is replaced by one of the
//! other two movement actions, each with probability `slip / 2`; pickup, drop, toggle and done
//! never slip. The outcome is then an ordinary [`Warehouse::step`], so all Minigrid rules,
//! rewards and the ground truth stay as in the deterministic task; `slip = 0` is that task.

use rand::Rng;

use super::{Action, State, Transition, Warehouse, WarehouseError};

/// [`Warehouse`] with slippery movement.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipWarehouse {
    /// The deterministic task underneath.
    pub inner: Warehouse,
    /// Probability that a movement action is replaced by another movement action.
    pub slip: f64,
}

impl SlipWarehouse {
    /// `inner` with slip probability `slip`.
    ///
    /// # Errors
    /// [`WarehouseError::Slip`] unless `0 <= slip <= 1`.
    pub fn new(inner: Warehouse, slip: f64) -> Result<Self, WarehouseError> {
        if !(0.0..=1.0).contains(&slip) {
            return Err(WarehouseError::Slip(slip));
        }
        Ok(Self { inner, slip })
    }

    /// The actions that may really be executed when `a` is chosen, with their probabilities
    /// (summing to 1; zero-probability entries are left out).
    pub fn outcomes(&self, a: Action) -> Vec<(Action, f64)> {
        let moves = [Action::Left, Action::Right, Action::Forward];
        if !moves.contains(&a) || self.slip == 0.0 {
            return vec![(a, 1.0)];
        }
        let mut out = vec![(a, 1.0 - self.slip)];
        out.extend(
            moves
                .into_iter()
                .filter(|&m| m != a)
                .map(|m| (m, self.slip / 2.0)),
        );
        out.retain(|&(_, p)| p > 0.0);
        out
    }

    /// The action executed when `a` is chosen, drawn from [`outcomes`](Self::outcomes).
    pub fn executed<R: Rng + ?Sized>(&self, a: Action, rng: &mut R) -> Action {
        let outcomes = self.outcomes(a);
        let mut u: f64 = rng.random();
        for &(b, p) in &outcomes {
            if u < p {
                return b;
            }
            u -= p;
        }
        // Rounding left u just above the last bucket.
        outcomes.last().map_or(a, |&(b, _)| b)
    }

    /// One stochastic step: draw the executed action, then step the deterministic task.
    pub fn step<R: Rng + ?Sized>(&self, s: &State, a: Action, rng: &mut R) -> Transition {
        self.inner.step(s, self.executed(a, rng))
    }

    /// The start state.
    pub fn reset(&self) -> State {
        self.inner.reset()
    }
}
