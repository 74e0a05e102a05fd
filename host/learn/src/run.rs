//! One training run: train an arm for a frame budget, log its curve, evaluate it on held-out
//! layouts (seeds disjoint from training's).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use tp2p_monitor::UnknownEvent;

use crate::LearnError;
use crate::batch::{ProductEnvs, Products};
use crate::env::Env;
use crate::ppo::{Episode, Ppo, PpoConfig, Progress};
use crate::product::{Arm, Product, ProductStep, ShapingParams, Task};
use crate::tabular::{QConfig, QLearner};

/// Training layouts are drawn from `TRAIN_LAYOUT_FLOOR..u32::MAX`; evaluation uses
/// `0..eval_layouts`, so the two never share a seed.
pub const TRAIN_LAYOUT_FLOOR: u64 = 1 << 20;

/// A fresh training layout seed.
pub(crate) fn train_layout(rng: &mut impl Rng) -> u64 {
    rng.random_range(TRAIN_LAYOUT_FLOOR..u64::from(u32::MAX))
}

/// Which learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Learner {
    /// PPO with the MLP ([`crate::ppo`]).
    #[default]
    Ppo,
    /// Tabular Q-learning on (observation, WFA state) ([`crate::tabular`]).
    Q,
    /// Tabular Q-learning with counterfactual experiences over the WFA states (CRM).
    QCrm,
}

impl Learner {
    /// Its name on the command line and in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Ppo => "ppo",
            Self::Q => "q",
            Self::QCrm => "q-crm",
        }
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// The arm.
    pub arm: Arm,
    /// The learner.
    pub learner: Learner,
    /// Training frames (rounded up to whole updates).
    pub frames: u64,
    /// Seeds the network, the layouts and the slips.
    pub seed: u64,
    /// PPO's settings.
    pub ppo: PpoConfig,
    /// Q-learning's settings.
    pub q: QConfig,
    /// Shaping constants.
    pub shaping: ShapingParams,
    /// Held-out layouts for the evaluation (seeds `0..eval_layouts`).
    pub eval_layouts: u64,
    /// A log point every this many frames (rounded to whole updates).
    pub log_every: u64,
    /// What an event name outside the task's vocabulary is (default: off-task).
    #[serde(default)]
    pub unknown: UnknownEvent,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            arm: Arm::WfaPaper,
            learner: Learner::Ppo,
            frames: 1_000_000,
            seed: 0,
            ppo: PpoConfig::default(),
            q: QConfig::default(),
            shaping: ShapingParams::default(),
            eval_layouts: 100,
            log_every: 20_480,
            unknown: UnknownEvent::OffTask,
        }
    }
}

/// The evaluation on held-out layouts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Evaluation {
    /// Layouts evaluated (one episode each).
    pub episodes: u64,
    /// Fraction of episodes in which the task was done.
    pub success_rate: f64,
    /// Mean environment return.
    pub env_return: f64,
    /// Mean shaped return (environment + shaping).
    pub shaped_return: f64,
    /// Mean final WFA progress.
    pub progress: f64,
}

/// One run's result (what `tp2p train --json` prints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// The arm.
    pub arm: Arm,
    /// The learner.
    pub learner: Learner,
    /// Frames trained.
    pub frames: u64,
    /// The seed.
    pub seed: u64,
    /// Evaluation success rate on the held-out layouts.
    pub success_rate: f64,
    /// Evaluation mean environment return.
    pub env_return: f64,
    /// Evaluation mean shaped return.
    pub shaped_return: f64,
    /// The full evaluation.
    pub eval: Evaluation,
    /// First logged frame count with training success ≥ 0.9 over the last 100 episodes.
    pub frames_to_90: Option<u64>,
    /// Wall-clock seconds of training and evaluation.
    pub wall_s: f64,
    /// Training frames per second (training time only, evaluation excluded).
    pub frames_per_s: f64,
    /// `sigma_max` of the task (empty without one).
    pub sigma_max: Vec<String>,
    /// The learning curve.
    pub log: Vec<Progress>,
}

/// First log point at which training success over a full window reached 0.9.
pub fn frames_to_90(log: &[Progress]) -> Option<u64> {
    log.iter()
        .find(|p| p.window_full && p.success >= 0.9)
        .map(|p| p.frames)
}

/// Runs `policy` for one episode on each layout `0..layouts`, on all of `envs` at once
/// (environment `i` starts on layout `i`, and each environment whose episode ends takes the next
/// layout not yet started; an environment left without one keeps stepping a spare episode whose
/// result is dropped). On one environment the layouts run in order.
///
/// # Errors
/// As the environments.
pub fn evaluate<B: ProductEnvs>(
    envs: &mut B,
    layouts: u64,
    seed: u64,
    mut policy: impl FnMut(&[f32], &mut ChaCha8Rng) -> usize,
) -> Result<Evaluation, B::Error> {
    // A stream of its own, so evaluating never shifts the training stream.
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_e7a1);
    let (n, d) = (envs.len(), envs.obs_len());
    let mut obs = vec![0.0; n * d];
    let mut steps = vec![ProductStep::default(); n];
    let mut actions = vec![0; n];
    let mut running = vec![Episode::default(); n];
    // The layout each environment plays (`None`: a spare episode).
    let mut playing: Vec<Option<u64>> = vec![None; n];
    let mut next = 0;
    for (i, slot) in playing.iter_mut().enumerate() {
        *slot = (next < layouts).then_some(next);
        envs.start(i, next.min(layouts.saturating_sub(1)))?;
        next += u64::from(next < layouts);
    }
    let mut sums = (0.0, 0.0, 0.0, 0.0);
    let mut finished = 0;
    while finished < layouts {
        envs.observe(&mut obs);
        for (a, row) in actions.iter_mut().zip(obs.chunks_exact(d.max(1))) {
            *a = policy(row, &mut rng);
        }
        envs.step(&actions, &mut rng, &mut steps)?;
        for (i, s) in steps.iter().enumerate() {
            let ep = &mut running[i];
            ep.env_return += s.outcome.reward;
            ep.shaped_return += s.reward();
            ep.progress = s.progress;
            ep.success |= s.outcome.success;
            if !s.done() {
                continue;
            }
            if playing[i].is_some() {
                sums.0 += f64::from(u8::from(ep.success));
                sums.1 += ep.env_return;
                sums.2 += ep.shaped_return;
                sums.3 += f64::from(ep.progress);
                finished += 1;
            }
            *ep = Episode::default();
            playing[i] = (next < layouts).then_some(next);
            if finished < layouts {
                envs.start(i, next.min(layouts.saturating_sub(1)))?;
            }
            next += u64::from(next < layouts);
        }
    }
    let n = layouts.max(1) as f64;
    Ok(Evaluation {
        episodes: layouts,
        success_rate: sums.0 / n,
        env_return: sums.1 / n,
        shaped_return: sums.2 / n,
        progress: sums.3 / n,
    })
}

/// Trains `spec.arm` on `env` (with `task` for the WFA arms) and evaluates it on one copy of
/// it, layout after layout. `progress` is called after every update.
///
/// # Errors
/// [`LearnError::EvalLayouts`] past [`TRAIN_LAYOUT_FLOOR`]; as [`Product::new`].
pub fn run<E: Env>(
    env: &E,
    task: Option<&Task>,
    spec: &RunSpec,
    mut progress: impl FnMut(&Progress),
) -> Result<RunReport, LearnError> {
    if spec.eval_layouts > TRAIN_LAYOUT_FLOOR {
        return Err(LearnError::EvalLayouts(spec.eval_layouts));
    }
    let template = Product::new(env.clone(), spec.arm, task, &spec.shaping, spec.unknown)?;
    let sigma_max = task.map_or_else(Vec::new, |t| {
        t.sigma_max().into_iter().map(str::to_owned).collect()
    });
    let eval = Products::new(&template, 1);
    match spec.learner {
        Learner::Ppo => run_ppo(
            Products::new(&template, spec.ppo.envs),
            Some(eval),
            spec,
            sigma_max,
            progress,
        ),
        Learner::Q | Learner::QCrm => {
            let start = Instant::now();
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
            let crm = spec.learner == Learner::QCrm;
            let mut q = QLearner::new(&template, spec.q, crm, &mut rng);
            let chunk = spec.log_every.max(1);
            let mut log = Vec::new();
            while q.frames < spec.frames {
                q.train(chunk.min(spec.frames - q.frames), &mut rng);
                let p = q.progress();
                log.push(p);
                progress(&p);
            }
            let train_s = start.elapsed().as_secs_f64();
            let mut eval = eval;
            let Ok(e) = evaluate(&mut eval, spec.eval_layouts, spec.seed, |o, r| q.act(o, r));
            Ok(report(spec, q.frames, (start, train_s), e, log, sigma_max))
        }
    }
}

/// Trains PPO for `spec.arm` on `envs` (already in product with the task; `spec.learner` is
/// taken to be PPO) and evaluates it on `eval` (`None`: on `envs` themselves, all at once).
/// `sigma_max` goes into the report. `progress` is called after every update.
///
/// # Errors
/// [`LearnError::EvalLayouts`] past [`TRAIN_LAYOUT_FLOOR`]; [`LearnError::Step`] when an
/// environment fails.
pub fn run_ppo<B: ProductEnvs>(
    envs: B,
    eval: Option<B>,
    spec: &RunSpec,
    sigma_max: Vec<String>,
    mut progress: impl FnMut(&Progress),
) -> Result<RunReport, LearnError> {
    if spec.eval_layouts > TRAIN_LAYOUT_FLOOR {
        return Err(LearnError::EvalLayouts(spec.eval_layouts));
    }
    let step_err = |e: B::Error| LearnError::Step(Box::new(e));
    let start = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut log = Vec::new();
    let mut next_log = spec.log_every;
    let mut ppo = Ppo::new(envs, spec.ppo, &mut rng).map_err(step_err)?;
    while ppo.frames < spec.frames {
        ppo.update(&mut rng).map_err(step_err)?;
        let p = ppo.progress();
        if ppo.frames >= next_log || ppo.frames >= spec.frames {
            log.push(p);
            next_log += spec.log_every;
        }
        progress(&p);
    }
    let train_s = start.elapsed().as_secs_f64();
    let frames = ppo.frames;
    let net = ppo.net.clone();
    let mut cache = crate::nn::Cache::default();
    let mut act = |o: &[f32], r: &mut ChaCha8Rng| crate::ppo::act(&net, &mut cache, o, r);
    let e = match eval {
        Some(mut envs) => evaluate(&mut envs, spec.eval_layouts, spec.seed, &mut act),
        None => evaluate(ppo.envs_mut(), spec.eval_layouts, spec.seed, &mut act),
    }
    .map_err(step_err)?;
    Ok(report(spec, frames, (start, train_s), e, log, sigma_max))
}

/// The report of a finished run.
fn report(
    spec: &RunSpec,
    frames: u64,
    (start, train_s): (Instant, f64),
    eval: Evaluation,
    log: Vec<Progress>,
    sigma_max: Vec<String>,
) -> RunReport {
    RunReport {
        arm: spec.arm,
        learner: spec.learner,
        frames,
        seed: spec.seed,
        success_rate: eval.success_rate,
        env_return: eval.env_return,
        shaped_return: eval.shaped_return,
        eval,
        frames_to_90: frames_to_90(&log),
        wall_s: start.elapsed().as_secs_f64(),
        frames_per_s: frames as f64 / train_s.max(1e-9),
        sigma_max,
        log,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_in_files_are_the_serde_names() {
        for l in [Learner::Ppo, Learner::Q, Learner::QCrm] {
            assert_eq!(serde_json::to_value(l).unwrap(), l.name());
        }
        for &a in Arm::ALL {
            assert_eq!(serde_json::to_value(a).unwrap(), a.name());
            assert_eq!(a.name().parse::<Arm>(), Ok(a));
        }
        assert_eq!(Arm::ALL.len(), 5);
    }

    #[test]
    fn frames_to_90_needs_a_full_window() {
        let p = |frames, success, window_full| Progress {
            frames,
            episodes: 0,
            success,
            env_return: 0.0,
            shaped_return: 0.0,
            progress: 0.0,
            window_full,
        };
        let log = [
            p(10, 1.0, false),
            p(20, 0.89, true),
            p(30, 0.9, true),
            p(40, 1.0, true),
        ];
        assert_eq!(frames_to_90(&log), Some(30));
        assert_eq!(frames_to_90(&log[..2]), None);
    }
}
