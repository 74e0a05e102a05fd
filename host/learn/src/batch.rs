//! The product environments one learner acts in, stepped together (Alg. 1 lines 8–11 for a
//! batch of environments): what PPO and the evaluation need, whether the environments are Rust
//! [`Env`]s ([`Products`]) or live elsewhere (the Python learner's Gymnasium environments,
//! stepped in one callback per batch).
//!
//! Episodes do not reset by themselves: after [`ProductEnvs::step`] the observation of an
//! environment whose episode ended is its *final* observation (what a learner bootstraps a
//! time-out from), until the caller starts it again with [`ProductEnvs::start`].

use rand_chacha::ChaCha8Rng;

use crate::env::Env;
use crate::product::{Product, ProductStep};

/// A batch of product environments (each an environment with its task's monitor).
pub trait ProductEnvs {
    /// Why a step or a start failed (the Rust environments never fail).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of environments.
    fn len(&self) -> usize;

    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Length of one product observation.
    fn obs_len(&self) -> usize;

    /// Number of actions.
    fn n_actions(&self) -> usize;

    /// Starts an episode of environment `i` on layout `layout` (a reset seed), with its
    /// monitor at `e_0`.
    ///
    /// # Errors
    /// As the environment.
    fn start(&mut self, i: usize, layout: u64) -> Result<(), Self::Error>;

    /// Writes every product observation, row `i` for environment `i` (`len · obs_len` values).
    fn observe(&self, out: &mut [f32]);

    /// One product step of every environment with `actions[i]` (randomness from `rng`);
    /// `out[i]` receives environment `i`'s step.
    ///
    /// # Errors
    /// As the environment.
    fn step(
        &mut self,
        actions: &[usize],
        rng: &mut ChaCha8Rng,
        out: &mut [ProductStep],
    ) -> Result<(), Self::Error>;
}

/// Copies of one Rust [`Product`], stepped in turn on the caller's thread.
#[derive(Debug, Clone)]
pub struct Products<E> {
    envs: Vec<Product<E>>,
}

impl<E: Env> Products<E> {
    /// `n` copies of `template`.
    pub fn new(template: &Product<E>, n: usize) -> Self {
        Self {
            envs: vec![template.clone(); n],
        }
    }
}

impl<E: Env> ProductEnvs for Products<E> {
    type Error = std::convert::Infallible;

    fn len(&self) -> usize {
        self.envs.len()
    }

    fn obs_len(&self) -> usize {
        self.envs.first().map_or(0, Product::obs_len)
    }

    fn n_actions(&self) -> usize {
        self.envs.first().map_or(0, Product::n_actions)
    }

    fn start(&mut self, i: usize, layout: u64) -> Result<(), Self::Error> {
        if let Some(e) = self.envs.get_mut(i) {
            e.reset(layout);
        }
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        let d = self.obs_len();
        for (e, row) in self.envs.iter().zip(out.chunks_exact_mut(d.max(1))) {
            e.observe(row);
        }
    }

    fn step(
        &mut self,
        actions: &[usize],
        rng: &mut ChaCha8Rng,
        out: &mut [ProductStep],
    ) -> Result<(), Self::Error> {
        for ((e, &a), o) in self.envs.iter_mut().zip(actions).zip(out) {
            *o = e.step(a, rng);
        }
        Ok(())
    }
}
