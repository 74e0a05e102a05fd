//! Tabular Q-learning on the product state (observation, WFA state), with optional
//! counterfactual experiences over the WFA states (CRM: Toro Icarte et al., *Reward Machines*,
//! JAIR 2022, Sec. 4.3).
//!
//! A table row is keyed by a hash of the observation's bits, so "tabular" is over what the agent
//! sees (the 7×7×3 view, its heading, the WFA state), not over the hidden layout. One
//! environment, ε-greedy, one-step updates. With CRM each real step `(o, k, a, o')` with label
//! `e` also updates every other WFA state `k'`: the monitor would have moved `k' → next(k', e)`
//! and been priced by the same shaper, and the environment part is the same experience.

use std::collections::HashMap;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::env::Env;
use crate::ppo::{Episode, Progress, Window};
use crate::product::Product;

/// Q-learning's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QConfig {
    /// Learning rate.
    pub alpha: f32,
    /// Discount.
    pub gamma: f32,
    /// Exploration rate.
    pub epsilon: f32,
    /// Initial value of unseen rows (optimism drives exploration).
    pub init: f32,
}

impl Default for QConfig {
    fn default() -> Self {
        Self {
            alpha: 0.1,
            gamma: 0.99,
            epsilon: 0.1,
            init: 0.0,
        }
    }
}

/// FNV-1a over the observation's bits (one row per distinct observation).
fn key(obs: &[f32]) -> u64 {
    obs.iter().fold(0xcbf2_9ce4_8422_2325, |h, x| {
        (h ^ u64::from(x.to_bits())).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A tabular learner on one product environment.
pub struct QLearner<E> {
    cfg: QConfig,
    crm: bool,
    env: Product<E>,
    table: HashMap<u64, Vec<f32>>,
    actions: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    running: Episode,
    window: Window,
    /// Frames so far.
    pub frames: u64,
}

impl<E: Env> QLearner<E> {
    /// A fresh learner on a copy of `template`; `crm` adds counterfactual experiences.
    pub fn new(template: &Product<E>, cfg: QConfig, crm: bool, rng: &mut ChaCha8Rng) -> Self {
        let mut env = template.clone();
        env.reset(crate::train_layout(rng));
        let len = env.obs_len();
        Self {
            cfg,
            crm: crm && env.sees_state(),
            actions: env.n_actions(),
            env,
            table: HashMap::new(),
            obs: vec![0.0; len],
            next_obs: vec![0.0; len],
            running: Episode::default(),
            window: Window::default(),
            frames: 0,
        }
    }

    /// Training statistics so far.
    pub fn progress(&self) -> Progress {
        Progress::from_window(self.frames, &self.window)
    }

    fn row(&mut self, k: u64) -> &mut Vec<f32> {
        let (n, init) = (self.actions, self.cfg.init);
        self.table.entry(k).or_insert_with(|| vec![init; n])
    }

    /// The best action of row `k`, ties broken uniformly (an unseen row is all ties): breaking
    /// them towards the first action would have the agent turn left in every new state.
    // Exact ties are what is meant: equal table entries (unseen rows are all `init`).
    #[allow(clippy::float_cmp)]
    fn greedy(&self, k: u64, rng: &mut ChaCha8Rng) -> usize {
        let Some(q) = self.table.get(&k) else {
            return rng.random_range(0..self.actions);
        };
        let best = q.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let ties = q.iter().filter(|&&v| v == best).count();
        let pick = rng.random_range(0..ties.max(1));
        q.iter()
            .enumerate()
            .filter(|&(_, &v)| v == best)
            .nth(pick)
            .map_or(0, |(i, _)| i)
    }

    fn update(&mut self, s: u64, a: usize, r: f32, next: Option<u64>) {
        let target = r + next.map_or(0.0, |n| {
            let best = self.table.get(&n).map_or(self.cfg.init, |q| {
                q.iter().copied().fold(f32::NEG_INFINITY, f32::max)
            });
            self.cfg.gamma * best
        });
        let alpha = self.cfg.alpha;
        let q = &mut self.row(s)[a];
        *q += alpha * (target - *q);
    }

    /// Trains for `frames` more environment steps.
    pub fn train(&mut self, frames: u64, rng: &mut ChaCha8Rng) {
        let mut cf = Vec::new();
        for _ in 0..frames {
            self.env.observe(&mut self.obs);
            let s = key(&self.obs);
            let a = if rng.random::<f32>() < self.cfg.epsilon {
                rng.random_range(0..self.actions)
            } else {
                self.greedy(s, rng)
            };
            let step = self.env.step(a, rng);
            self.env.observe(&mut self.next_obs);
            let terminal = step.outcome.terminated;
            #[allow(clippy::cast_possible_truncation)]
            let r = step.reward() as f32;
            self.update(s, a, r, (!terminal).then(|| key(&self.next_obs)));
            if self.crm {
                self.counterfactual(a, &step, &mut cf);
            }
            self.frames += 1;
            let run = &mut self.running;
            run.env_return += step.outcome.reward;
            run.shaped_return += step.reward();
            run.progress = step.progress;
            run.success |= step.outcome.success;
            if step.done() {
                self.window.push(*run);
                self.running = Episode::default();
                self.env.reset(crate::train_layout(rng));
            }
        }
    }

    /// CRM: the same environment step from every other WFA state.
    fn counterfactual(
        &mut self,
        a: usize,
        step: &crate::ProductStep,
        cf: &mut Vec<(u16, u16, f64)>,
    ) {
        self.env.counterfactuals(step, cf);
        let real_from = self.env.last_from();
        for &(from, to, r) in cf.iter() {
            if from == real_from {
                continue;
            }
            let mut o = self.obs.clone();
            self.env.set_state_part(&mut o, from);
            let mut o2 = self.next_obs.clone();
            self.env.set_state_part(&mut o2, to);
            #[allow(clippy::cast_possible_truncation)]
            let r = r as f32;
            let next = (!step.outcome.terminated).then(|| key(&o2));
            self.update(key(&o), a, r, next);
        }
    }

    /// The ε-greedy action, as in training.
    pub fn act(&mut self, obs: &[f32], rng: &mut ChaCha8Rng) -> usize {
        if rng.random::<f32>() < self.cfg.epsilon {
            rng.random_range(0..self.actions)
        } else {
            self.greedy(key(obs), rng)
        }
    }
}
