//! Proximal policy optimisation (Schulman et al. 2017) as torch-ac implements it, on the product.
//!
//! The defaults are torch-ac's as rl-starter-files runs them (the paper's most likely setup):
//! 4 environments × 128 frames per update, 4 epochs over minibatches of 256, `γ = 0.99`,
//! GAE `λ = 0.95`, clip 0.2 on the ratio and on the value, entropy 0.01, value 0.5,
//! gradient norm 0.5, Adam with lr 1e-3 and eps 1e-8; advantages are not normalised.
//! Differences: an MLP on the flattened codes instead of the CNN ([`crate::nn`] says why),
//! one Rust process stepping the 4 environments in turn (torch-ac's `ParallelEnv` uses a process
//! per environment; the arithmetic is the same), and time-outs are bootstrapped.
//!
//! # Episode ends and the potential rule
//! A step that ends the episode by the environment's rules ([`EpisodeEnd::Terminated`]) cuts
//! the return there. A time-out ([`EpisodeEnd::Truncated`]) is not a state of the task (Pardo
//! et al., *Time Limits in Reinforcement Learning*, ICML 2018): its reward gains `γ V(s_T)`,
//! the value of the final observation, and only then is the trace cut, as Stable-Baselines3
//! does (torch-ac cuts it without the bootstrap). The monitor's potential rule prices a time-out
//! as a running step (`γΦ(k') − Φ(k)`, with `Φ = 0` only at `Terminated`), so with this
//! bootstrap the shaping terms telescope along every trajectory and the potential arm keeps the
//! optimal policies of the environment reward (Ng, Harada & Russell 1999).

use std::collections::VecDeque;

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use tp2p_monitor::EpisodeEnd;

use crate::batch::ProductEnvs;
use crate::nn::{Adam, Cache, Mlp, clip_grad_norm};
use crate::product::ProductStep;

/// PPO's hyperparameters (torch-ac's defaults; see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PpoConfig {
    /// Parallel environments.
    pub envs: usize,
    /// Frames per environment per update.
    pub frames_per_env: usize,
    /// Passes over each batch of experience.
    pub epochs: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Discount.
    pub gamma: f32,
    /// GAE's λ.
    pub lambda: f32,
    /// Clip range of the ratio and of the value.
    pub clip: f32,
    /// Entropy bonus coefficient.
    pub entropy: f32,
    /// Value loss coefficient.
    pub value: f32,
    /// Gradient norm limit.
    pub max_grad_norm: f32,
    /// Adam's learning rate.
    pub lr: f32,
    /// Adam's epsilon.
    pub adam_eps: f32,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            envs: 4,
            frames_per_env: 128,
            epochs: 4,
            batch: 256,
            gamma: 0.99,
            lambda: 0.95,
            clip: 0.2,
            entropy: 0.01,
            value: 0.5,
            max_grad_norm: 0.5,
            lr: 1e-3,
            adam_eps: 1e-8,
        }
    }
}

/// One finished episode, as the statistics see it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Episode {
    /// The environment's ground truth said the task was done.
    pub success: bool,
    /// Sum of environment rewards.
    pub env_return: f64,
    /// Sum of what the learner was paid (environment reward + shaping).
    pub shaped_return: f64,
    /// The monitor's progress at the end.
    pub progress: u16,
}

/// Running means over the last [`Window::SIZE`] episodes.
#[derive(Debug, Clone, Default)]
pub struct Window {
    episodes: VecDeque<Episode>,
    /// Episodes finished in total.
    pub total: u64,
}

impl Window {
    /// Episodes the means are over.
    pub const SIZE: usize = 100;

    /// Records one episode.
    pub fn push(&mut self, e: Episode) {
        if self.episodes.len() == Self::SIZE {
            self.episodes.pop_front();
        }
        self.episodes.push_back(e);
        self.total += 1;
    }

    /// Whether the window holds [`Window::SIZE`] episodes.
    pub fn is_full(&self) -> bool {
        self.episodes.len() == Self::SIZE
    }

    /// Episodes in the window.
    pub fn len(&self) -> usize {
        self.episodes.len()
    }

    /// Whether no episode has finished.
    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }

    /// Mean of `f` over the window (0 when empty).
    pub fn mean(&self, f: impl Fn(&Episode) -> f64) -> f64 {
        if self.episodes.is_empty() {
            return 0.0;
        }
        self.episodes.iter().map(f).sum::<f64>() / self.episodes.len() as f64
    }
}

/// The experience of one update, `rows = envs × frames_per_env`, row `t·envs + e`.
#[derive(Debug, Clone, Default)]
struct Buffer {
    obs: Vec<f32>,
    actions: Vec<usize>,
    logp: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    masks: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
}

/// A minibatch, gathered contiguously for the network.
#[derive(Debug, Clone, Default)]
pub(crate) struct MiniBatch {
    pub(crate) x: Vec<f32>,
    pub(crate) actions: Vec<usize>,
    pub(crate) old_logp: Vec<f32>,
    pub(crate) old_values: Vec<f32>,
    pub(crate) advantages: Vec<f32>,
    pub(crate) returns: Vec<f32>,
}

/// Softmax of `logits` into `probs`; returns `log Σ exp`.
fn softmax(logits: &[f32], probs: &mut [f32]) -> f32 {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for (p, z) in probs.iter_mut().zip(logits) {
        *p = (z - max).exp();
        sum += *p;
    }
    for p in probs.iter_mut() {
        *p /= sum;
    }
    max + sum.ln()
}

/// PPO's loss on a minibatch and its gradient with respect to the network's parameters
/// (written into `grad`); returns the loss.
pub(crate) fn loss_and_grad(
    net: &Mlp,
    cfg: &PpoConfig,
    mb: &MiniBatch,
    cache: &mut Cache,
    d_out: &mut Vec<f32>,
    grad: &mut [f32],
) -> f64 {
    let rows = mb.actions.len();
    let outs = net.outputs();
    let acts = outs - 1;
    net.forward(&mb.x, rows, cache);
    d_out.clear();
    d_out.resize(rows * outs, 0.0);
    let inv_b = 1.0 / rows as f32;
    let mut loss = 0.0_f64;
    for i in 0..rows {
        let out = &cache.out[i * outs..(i + 1) * outs];
        let (logits, v) = (&out[..acts], out[acts]);
        // The probabilities go into the row's gradient slots, each then turned into its
        // gradient in place (no buffer per minibatch).
        let d = &mut d_out[i * outs..(i + 1) * outs];
        let lse = softmax(logits, &mut d[..acts]);
        let entropy: f32 = -d[..acts]
            .iter()
            .zip(logits)
            .map(|(p, z)| p * (z - lse))
            .sum::<f32>();
        let a = mb.actions[i];
        let ratio = (logits[a] - lse - mb.old_logp[i]).exp();
        let adv = mb.advantages[i];
        let surr1 = ratio * adv;
        let surr2 = ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * adv;
        // ∂(−min(surr1, surr2))/∂log π(a): surr2 is the smaller only where it is clipped.
        let g_logp = if surr1 <= surr2 { -ratio * adv } else { 0.0 };
        for (j, (dz, z)) in d[..acts].iter_mut().zip(logits).enumerate() {
            let (p, onehot) = (*dz, if j == a { 1.0 } else { 0.0 });
            let logp = z - lse;
            *dz = inv_b * (g_logp * (onehot - p) + cfg.entropy * p * (logp + entropy));
        }
        let (ret, old_v) = (mb.returns[i], mb.old_values[i]);
        let delta = (v - old_v).clamp(-cfg.clip, cfg.clip);
        let v_clipped = old_v + delta;
        let (l1, l2) = ((v - ret).powi(2), (v_clipped - ret).powi(2));
        let g_v = if l1 >= l2 {
            2.0 * (v - ret)
        } else if (v - old_v).abs() < cfg.clip {
            2.0 * (v_clipped - ret)
        } else {
            0.0
        };
        d[acts] = inv_b * cfg.value * g_v;
        let term = -surr1.min(surr2) - cfg.entropy * entropy + cfg.value * l1.max(l2);
        loss += f64::from(term) / rows as f64;
    }
    net.backward(&mb.x, cache, d_out, grad);
    loss
}

/// Generalised advantage estimation, exactly torch-ac's recursion (a done cuts both the
/// bootstrap and the advantage trace; returns are `value + advantage`).
fn gae(cfg: &PpoConfig, b: &mut Buffer, next_values: &[f32]) {
    let (n_env, t_max) = (cfg.envs, cfg.frames_per_env);
    let (g, l) = (cfg.gamma, cfg.lambda);
    b.advantages.resize(n_env * t_max, 0.0);
    b.returns.resize(n_env * t_max, 0.0);
    for t in (0..t_max).rev() {
        for (e, &last_v) in next_values.iter().enumerate().take(n_env) {
            let r = t * n_env + e;
            let mask = b.masks[r];
            let (next_v, next_adv) = if t + 1 < t_max {
                (b.values[r + n_env], b.advantages[r + n_env])
            } else {
                (last_v, 0.0)
            };
            let delta = b.rewards[r] + g * next_v * mask - b.values[r];
            b.advantages[r] = delta + g * l * next_adv * mask;
            b.returns[r] = b.values[r] + b.advantages[r];
        }
    }
}

/// Progress of a training run, reported once per update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Frames so far.
    pub frames: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Training success rate over the last 100 episodes.
    pub success: f64,
    /// Mean environment return over the last 100 episodes.
    pub env_return: f64,
    /// Mean shaped return (environment + shaping) over the last 100 episodes.
    pub shaped_return: f64,
    /// Mean final WFA progress over the last 100 episodes.
    pub progress: f64,
    /// Whether the last 100 episodes are all in (else the means are over fewer).
    pub window_full: bool,
}

impl Progress {
    pub(crate) fn from_window(frames: u64, w: &Window) -> Self {
        Self {
            frames,
            episodes: w.total,
            success: w.mean(|e| f64::from(u8::from(e.success))),
            env_return: w.mean(|e| e.env_return),
            shaped_return: w.mean(|e| e.shaped_return),
            progress: w.mean(|e| f64::from(e.progress)),
            window_full: w.is_full(),
        }
    }
}

/// The acting side of the trainer: environments, their running returns, the layout stream.
struct Actors<B> {
    envs: B,
    running: Vec<Episode>,
    window: Window,
    obs_len: usize,
    steps: Vec<ProductStep>,
    actions: Vec<usize>,
    /// Final observations at time-outs (bootstrapped), and after an update's last step.
    finals: Vec<f32>,
    /// The values of the observations after an update's last step.
    next_values: Vec<f32>,
}

impl<B: ProductEnvs> Actors<B> {
    fn new(mut envs: B, rng: &mut ChaCha8Rng) -> Result<Self, B::Error> {
        let n = envs.len();
        for i in 0..n {
            envs.start(i, crate::train_layout(rng))?;
        }
        Ok(Self {
            obs_len: envs.obs_len(),
            envs,
            running: vec![Episode::default(); n],
            window: Window::default(),
            steps: vec![ProductStep::default(); n],
            actions: vec![0; n],
            finals: Vec::new(),
            next_values: Vec::new(),
        })
    }
}

/// Draws an action from the logits; returns it and its log-probability. Two passes over the
/// logits (the normaliser, then the running sum) instead of a probability buffer, so a step
/// allocates nothing.
pub(crate) fn sample(logits: &[f32], rng: &mut impl Rng) -> (usize, f32) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum: f32 = logits.iter().map(|z| (z - max).exp()).sum();
    let lse = max + sum.ln();
    let u: f32 = rng.random();
    let mut acc = 0.0;
    let mut pick = logits.len() - 1;
    for (i, z) in logits.iter().enumerate() {
        acc += (z - max).exp() / sum;
        if u < acc {
            pick = i;
            break;
        }
    }
    (pick, logits[pick] - lse)
}

/// A PPO learner on a batch of product environments.
pub struct Ppo<B> {
    cfg: PpoConfig,
    /// The actor-critic network.
    pub net: Mlp,
    adam: Adam,
    actors: Actors<B>,
    buf: Buffer,
    cache: Cache,
    mb: MiniBatch,
    grad: Vec<f32>,
    d_out: Vec<f32>,
    /// The minibatch order (scratch, kept between updates).
    order: Vec<usize>,
    /// Frames so far.
    pub frames: u64,
}

impl<B: ProductEnvs> Ppo<B> {
    /// A fresh learner on `envs` (their number replaces `cfg.envs`), each started on a
    /// training layout.
    ///
    /// # Errors
    /// As the environments' [`ProductEnvs::start`].
    pub fn new(envs: B, cfg: PpoConfig, rng: &mut ChaCha8Rng) -> Result<Self, B::Error> {
        let cfg = PpoConfig {
            envs: envs.len(),
            ..cfg
        };
        let net = Mlp::new(envs.obs_len(), envs.n_actions() + 1, rng);
        let len = net.len();
        Ok(Self {
            adam: Adam::new(len, cfg.lr, cfg.adam_eps),
            actors: Actors::new(envs, rng)?,
            net,
            cfg,
            buf: Buffer::default(),
            cache: Cache::default(),
            mb: MiniBatch::default(),
            grad: vec![0.0; len],
            d_out: Vec::new(),
            order: Vec::new(),
            frames: 0,
        })
    }

    /// Training statistics so far.
    pub fn progress(&self) -> Progress {
        Progress::from_window(self.frames, &self.actors.window)
    }

    /// Frames one update collects.
    pub fn frames_per_update(&self) -> u64 {
        (self.cfg.envs * self.cfg.frames_per_env) as u64
    }

    /// The environments (for an evaluation on the same ones).
    pub fn envs_mut(&mut self) -> &mut B {
        &mut self.actors.envs
    }

    /// Collects one batch of experience, then optimises on it.
    ///
    /// # Errors
    /// As the environments.
    pub fn update(&mut self, rng: &mut ChaCha8Rng) -> Result<(), B::Error> {
        self.collect(rng)?;
        self.optimise(rng);
        Ok(())
    }

    fn collect(&mut self, rng: &mut ChaCha8Rng) -> Result<(), B::Error> {
        let (n_env, t_max) = (self.cfg.envs, self.cfg.frames_per_env);
        let (d, outs) = (self.actors.obs_len, self.net.outputs());
        let rows = n_env * t_max;
        let b = &mut self.buf;
        b.obs.resize(rows * d, 0.0);
        for v in [&mut b.logp, &mut b.values, &mut b.rewards, &mut b.masks] {
            v.resize(rows, 0.0);
        }
        b.actions.resize(rows, 0);
        for t in 0..t_max {
            let obs = &mut b.obs[t * n_env * d..(t + 1) * n_env * d];
            self.actors.envs.observe(obs);
            self.net.forward(obs, n_env, &mut self.cache);
            for e in 0..n_env {
                let out = &self.cache.out[e * outs..(e + 1) * outs];
                let (a, logp) = sample(&out[..outs - 1], rng);
                let r = t * n_env + e;
                (b.actions[r], b.logp[r], b.values[r]) = (a, logp, out[outs - 1]);
                self.actors.actions[e] = a;
            }
            let actors = &mut self.actors;
            actors.envs.step(&actors.actions, rng, &mut actors.steps)?;
            // A time-out is not a terminal state: bootstrap it with the value of its final
            // observation, as Stable-Baselines3 does (the potential rule's `Truncated`
            // convention relies on it; see the module docs).
            let timed_out = actors.steps.iter().any(|s| s.end == EpisodeEnd::Truncated);
            if timed_out {
                actors.finals.resize(n_env * d, 0.0);
                actors.envs.observe(&mut actors.finals);
                self.net.forward(&actors.finals, n_env, &mut self.cache);
            }
            for e in 0..n_env {
                let step = actors.steps[e];
                let r = t * n_env + e;
                let bootstrap = if step.end == EpisodeEnd::Truncated {
                    self.cfg.gamma * self.cache.out[e * outs + outs - 1]
                } else {
                    0.0
                };
                #[allow(clippy::cast_possible_truncation)]
                let reward = step.reward() as f32;
                b.rewards[r] = reward + bootstrap;
                b.masks[r] = if step.done() { 0.0 } else { 1.0 };
                let run = &mut actors.running[e];
                run.env_return += step.outcome.reward;
                run.shaped_return += step.reward();
                run.progress = step.progress;
                run.success |= step.outcome.success;
                if step.done() {
                    actors.window.push(*run);
                    *run = Episode::default();
                    actors.envs.start(e, crate::train_layout(rng))?;
                }
            }
        }
        self.frames += rows as u64;
        // Values of the states after the last step, for bootstrapping (scratch reused).
        let actors = &mut self.actors;
        actors.finals.resize(n_env * d, 0.0);
        actors.envs.observe(&mut actors.finals);
        self.net.forward(&actors.finals, n_env, &mut self.cache);
        actors.next_values.clear();
        actors
            .next_values
            .extend((0..n_env).map(|e| self.cache.out[e * outs + outs - 1]));
        gae(&self.cfg, &mut self.buf, &actors.next_values);
        Ok(())
    }

    fn optimise(&mut self, rng: &mut ChaCha8Rng) {
        let rows = self.buf.actions.len();
        let d = self.actors.obs_len;
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        order.extend(0..rows);
        for _ in 0..self.cfg.epochs {
            order.shuffle(rng);
            for chunk in order.chunks(self.cfg.batch) {
                let mb = &mut self.mb;
                mb.x.clear();
                mb.actions.clear();
                mb.old_logp.clear();
                mb.old_values.clear();
                mb.advantages.clear();
                mb.returns.clear();
                for &i in chunk {
                    mb.x.extend_from_slice(&self.buf.obs[i * d..(i + 1) * d]);
                    mb.actions.push(self.buf.actions[i]);
                    mb.old_logp.push(self.buf.logp[i]);
                    mb.old_values.push(self.buf.values[i]);
                    mb.advantages.push(self.buf.advantages[i]);
                    mb.returns.push(self.buf.returns[i]);
                }
                loss_and_grad(
                    &self.net,
                    &self.cfg,
                    &self.mb,
                    &mut self.cache,
                    &mut self.d_out,
                    &mut self.grad,
                );
                clip_grad_norm(&mut self.grad, self.cfg.max_grad_norm);
                self.adam.step(&mut self.net.params, &self.grad);
            }
        }
        self.order = order;
    }

    /// The policy's action for one observation, sampled.
    pub fn act(&mut self, obs: &[f32], rng: &mut impl Rng) -> usize {
        act(&self.net, &mut self.cache, obs, rng)
    }
}

/// `net`'s action for one observation, sampled.
pub(crate) fn act(net: &Mlp, cache: &mut Cache, obs: &[f32], rng: &mut impl Rng) -> usize {
    let outs = net.outputs();
    net.forward(obs, 1, cache);
    sample(&cache.out[..outs - 1], rng).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ppo_gradient_matches_finite_differences_on_both_sides_of_the_clips() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (input, acts) = (6, 4);
        let net = Mlp::new(input, acts + 1, &mut rng);
        let cfg = PpoConfig::default();
        let rows = 8;
        let x: Vec<f32> = (0..rows * input)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut cache = Cache::default();
        net.forward(&x, rows, &mut cache);
        let mut probs = vec![0.0; acts];
        let mut mb = MiniBatch {
            x: x.clone(),
            ..MiniBatch::default()
        };
        // Ratios e^{±0.05} (inside the clip) and e^{±0.5} (outside), both signs of advantage;
        // value offsets ±0.05 (inside) and ±0.5 (outside).
        let offsets = [0.05_f32, -0.05, 0.5, -0.5];
        for i in 0..rows {
            let out = &cache.out[i * (acts + 1)..(i + 1) * (acts + 1)];
            let lse = softmax(&out[..acts], &mut probs);
            let a = i % acts;
            mb.actions.push(a);
            mb.old_logp.push(out[a] - lse - offsets[i % 4]);
            mb.advantages.push(if i < 4 { 1.0 } else { -0.7 });
            mb.old_values.push(out[acts] - offsets[(i + 1) % 4]);
            mb.returns
                .push(out[acts] + if (i / 2) % 2 == 0 { 2.0 } else { -1.5 });
        }
        let mut grad = vec![0.0; net.len()];
        let mut d_out = Vec::new();
        loss_and_grad(&net, &cfg, &mb, &mut cache, &mut d_out, &mut grad);
        let h = 2e-3_f32;
        let mut worst = 0.0_f64;
        for (i, &g) in grad.iter().enumerate() {
            let f = |delta: f32| {
                let mut n = net.clone();
                n.params[i] += delta;
                let mut g = vec![0.0; n.len()];
                loss_and_grad(
                    &n,
                    &cfg,
                    &mb,
                    &mut Cache::default(),
                    &mut Vec::new(),
                    &mut g,
                )
            };
            let fd = (f(h) - f(-h)) / (2.0 * f64::from(h));
            worst = worst.max((fd - f64::from(g)).abs() / (1e-2 + fd.abs()));
        }
        assert!(worst < 5e-2, "worst relative error {worst}");
    }

    /// One environment whose every step ends: at `[1, 0]` after a step, `[0, 1]` after a start,
    /// reward 0.5, ended by `end`.
    struct Ends {
        obs: [f32; 2],
        end: EpisodeEnd,
        starts: usize,
    }

    impl ProductEnvs for Ends {
        type Error = std::convert::Infallible;
        fn len(&self) -> usize {
            1
        }
        fn obs_len(&self) -> usize {
            2
        }
        fn n_actions(&self) -> usize {
            2
        }
        fn start(&mut self, _: usize, _: u64) -> Result<(), Self::Error> {
            self.obs = [0.0, 1.0];
            self.starts += 1;
            Ok(())
        }
        fn observe(&self, out: &mut [f32]) {
            out.copy_from_slice(&self.obs);
        }
        fn step(
            &mut self,
            _: &[usize],
            _: &mut ChaCha8Rng,
            out: &mut [ProductStep],
        ) -> Result<(), Self::Error> {
            self.obs = [1.0, 0.0];
            out[0] = ProductStep {
                outcome: crate::Outcome {
                    reward: 0.5,
                    terminated: self.end == EpisodeEnd::Terminated,
                    truncated: self.end == EpisodeEnd::Truncated,
                    ..crate::Outcome::default()
                },
                end: self.end,
                ..ProductStep::default()
            };
            Ok(())
        }
    }

    #[test]
    fn time_outs_are_bootstrapped_and_terminations_are_not() {
        for end in [EpisodeEnd::Truncated, EpisodeEnd::Terminated] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let cfg = PpoConfig {
                frames_per_env: 4,
                ..PpoConfig::default()
            };
            let envs = Ends {
                obs: [0.0; 2],
                end,
                starts: 0,
            };
            let mut ppo = Ppo::new(envs, cfg, &mut rng).unwrap();
            ppo.collect(&mut rng).unwrap();
            // The value of the final observation, from the network that collected.
            let mut cache = Cache::default();
            ppo.net.forward(&[1.0, 0.0], 1, &mut cache);
            let v_final = cache.out[2];
            assert!(v_final.abs() > 1e-4, "a value that shows in the sum");
            let want = if end == EpisodeEnd::Truncated {
                0.5 + cfg.gamma * v_final
            } else {
                0.5
            };
            for (&r, &m) in ppo.buf.rewards.iter().zip(&ppo.buf.masks) {
                assert!((r - want).abs() < 1e-6, "{end:?}: {r} vs {want}");
                assert!(m.abs() < f32::EPSILON, "the trace is cut");
            }
            // Every step ended, so every step but the last was followed by a start.
            assert_eq!(ppo.actors.envs.starts, 1 + 4);
            assert_eq!(ppo.progress().episodes, 4);
        }
    }

    #[test]
    fn gae_is_torch_acs_recursion() {
        // One environment, three steps, a done after step 1: the advantage at step 0 sees the
        // next step; step 1 is cut off.
        let (g, l) = (0.9_f32, 0.5_f32);
        let b = Buffer {
            rewards: vec![1.0, 2.0, 0.5],
            values: vec![0.1, 0.2, 0.3],
            masks: vec![1.0, 0.0, 1.0],
            ..Buffer::default()
        };
        let next = 0.4_f32;
        let a2 = 0.5 + g * next - 0.3;
        let a1 = 2.0 - 0.2;
        let a0 = (1.0 + g * 0.2 - 0.1) + g * l * a1;
        let mut b = b;
        let cfg = PpoConfig {
            envs: 1,
            frames_per_env: 3,
            gamma: g,
            lambda: l,
            ..PpoConfig::default()
        };
        gae(&cfg, &mut b, &[next]);
        for (got, want) in b.advantages.iter().zip([a0, a1, a2]) {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        assert!((b.returns[1] - (0.2 + a1)).abs() < 1e-6);
    }
}
