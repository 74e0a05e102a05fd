//! The warehouse ([`tp2p_warehouse`]) as a learner's [`Env`]: the stochastic robot of the
//! paper's Sec. 4 (Alg. 1 lines 8–11) on the case study, with a new layout every episode.

use rand_chacha::ChaCha8Rng;
use tp2p_warehouse::{Action, EVENTS, SlipWarehouse, State, VIEW, Warehouse, WarehouseError};

use crate::env::{Env, Outcome};

/// The warehouse as a learner's environment: a new layout ([`Warehouse::from_seed`]) every
/// episode, slippery movement ([`SlipWarehouse`]), the paper's six actions, the observation
/// Minigrid gives (7×7×3 codes, each divided by 10, then the heading one-hot) and every
/// warehouse event as a label ([`EVENTS`]).
#[derive(Debug, Clone)]
pub struct WarehouseEnv {
    slip: f64,
    env: SlipWarehouse,
    state: State,
}

impl WarehouseEnv {
    /// Observation length: 147 codes and 4 headings.
    pub const OBS_LEN: usize = VIEW * VIEW * 3 + 4;

    /// A warehouse learner environment with slip probability `slip`.
    ///
    /// # Errors
    /// [`WarehouseError::Slip`] unless `0 ≤ slip ≤ 1`.
    pub fn new(slip: f64) -> Result<Self, WarehouseError> {
        let env = SlipWarehouse::new(Warehouse::fixed(), slip)?;
        Ok(Self {
            slip,
            state: env.reset(),
            env,
        })
    }
}

impl Env for WarehouseEnv {
    fn obs_len(&self) -> usize {
        Self::OBS_LEN
    }

    fn n_actions(&self) -> usize {
        Action::PAPER.len()
    }

    fn events(&self) -> Vec<String> {
        EVENTS.iter().map(|&e| e.to_owned()).collect()
    }

    fn reset(&mut self, layout_seed: u64) {
        self.env = SlipWarehouse {
            inner: Warehouse::from_seed(layout_seed),
            slip: self.slip,
        };
        self.state = self.env.reset();
    }

    fn step(&mut self, action: usize, rng: &mut ChaCha8Rng) -> Outcome {
        let a = Action::PAPER.get(action).copied().unwrap_or(Action::Done);
        let t = self.env.step(&self.state, a, rng);
        let event = self.env.inner.label(&self.state, a, &t.state);
        self.state = t.state;
        Outcome {
            reward: t.reward,
            terminated: t.terminated,
            truncated: t.truncated,
            event: event.map(|e| usize::from(e.index())),
            success: self.env.inner.task_done(&t.state),
        }
    }

    fn observe(&self, out: &mut [f32]) {
        let o = self.env.inner.observe(&self.state);
        let (codes, dir) = out.split_at_mut(VIEW * VIEW * 3);
        for (x, &c) in codes.iter_mut().zip(o.image.iter()) {
            *x = f32::from(c) / 10.0;
        }
        dir.fill(0.0);
        if let Some(x) = dir.get_mut(usize::from(o.direction.index())) {
            *x = 1.0;
        }
    }
}
