//! The environment a learner acts in: a stochastic, labelled system (the robot of the paper's
//! Sec. 4, stochastic case) seen through a fixed-size observation.
//!
//! It is the stochastic sibling of the planner's `TransitionSystem`: states are hidden behind
//! [`Env::observe`], a step draws its outcome from the caller's generator, and each step reports
//! the label `L(s, a, s')` (an index into [`Env::events`], or ε) so that the product with the
//! accepting WFA ([`crate::Product`]) can be formed outside the environment.

use rand_chacha::ChaCha8Rng;

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcome {
    /// The environment's reward `R(s, a, s')`.
    pub reward: f64,
    /// The episode ended by the environment's rules (success or failure).
    pub terminated: bool,
    /// The episode hit its step limit (a time-out; not bootstrapped, as in torch-ac).
    pub truncated: bool,
    /// The label of the step, as an index into [`Env::events`]; `None` is ε.
    pub event: Option<usize>,
    /// Whether the task the environment secretly pays for is done (its ground truth).
    pub success: bool,
}

/// A stochastic labelled environment with a new layout per episode.
pub trait Env: Clone + Send {
    /// Length of [`Env::observe`]'s output.
    fn obs_len(&self) -> usize;
    /// Number of actions, `0..n_actions`.
    fn n_actions(&self) -> usize;
    /// Names of the events [`Outcome::event`] indexes.
    fn events(&self) -> Vec<String>;
    /// Starts an episode on the layout drawn from `layout_seed`.
    fn reset(&mut self, layout_seed: u64);
    /// One step with action `action`; randomness (slip) comes from `rng`.
    fn step(&mut self, action: usize, rng: &mut ChaCha8Rng) -> Outcome;
    /// Writes the current observation into `out` (`obs_len` values).
    fn observe(&self, out: &mut [f32]);
}

/// A small test environment: a corridor of `len` cells; the task is to reach the left end, then
/// the right end. Each end emits its event (`left_end`, `right_end`) when entered; the reward is
/// 1 on reaching the right end after the left one. The observation is the position only, so a
/// memoryless policy cannot tell whether the left end was visited: the WFA state adds exactly
/// the memory the task needs. Actions: 0 left, 1 right, 2 stay. Slip: with probability `slip`
/// the move goes the other way.
#[derive(Debug, Clone, PartialEq)]
pub struct Corridor {
    /// Number of cells.
    pub len: usize,
    /// Step limit.
    pub max_steps: u32,
    /// Probability that a move goes the other way.
    pub slip: f64,
    pos: usize,
    visited_left: bool,
    steps: u32,
}

impl Corridor {
    /// A corridor of `len ≥ 3` cells with step limit `max_steps`.
    pub fn new(len: usize, max_steps: u32, slip: f64) -> Self {
        Self {
            len: len.max(3),
            max_steps,
            slip,
            pos: len / 2,
            visited_left: false,
            steps: 0,
        }
    }
}

impl Env for Corridor {
    fn obs_len(&self) -> usize {
        self.len
    }

    fn n_actions(&self) -> usize {
        3
    }

    fn events(&self) -> Vec<String> {
        vec!["left_end".to_owned(), "right_end".to_owned()]
    }

    fn reset(&mut self, layout_seed: u64) {
        // Start anywhere strictly inside.
        let inner = u64::try_from(self.len - 2).unwrap_or(1);
        self.pos = 1 + usize::try_from(layout_seed % inner).unwrap_or(0);
        self.visited_left = false;
        self.steps = 0;
    }

    fn step(&mut self, action: usize, rng: &mut ChaCha8Rng) -> Outcome {
        use rand::Rng;
        self.steps += 1;
        let flip = self.slip > 0.0 && rng.random_bool(self.slip.clamp(0.0, 1.0));
        let dir = match (action, flip) {
            (0, false) | (1, true) => -1,
            (1, false) | (0, true) => 1,
            _ => 0,
        };
        let before = self.pos;
        self.pos = self.pos.saturating_add_signed(dir).min(self.len - 1);
        let mut out = Outcome::default();
        if self.pos != before && self.pos == 0 {
            out.event = Some(0);
            self.visited_left = true;
        } else if self.pos != before && self.pos == self.len - 1 {
            out.event = Some(1);
            if self.visited_left {
                out.reward = 1.0;
                out.terminated = true;
                out.success = true;
            }
        }
        out.truncated = !out.terminated && self.steps >= self.max_steps;
        out
    }

    fn observe(&self, out: &mut [f32]) {
        out.fill(0.0);
        if let Some(x) = out.get_mut(self.pos) {
            *x = 1.0;
        }
    }
}
