//! # tp2p-pipeline: Algorithm 1 as a library
//!
//! Algorithm 1 of the paper end to end on the warehouse, with a **simulated** human
//! ([`tp2p_label::simulated`]): candidate rollouts (line 1, [`rollouts`]) → judgments (line 2)
//! → Bradley–Terry (line 3, [`tp2p_bt`]) → `sigma_max` and its accepting WFA (line 4,
//! [`tp2p_task::task_from_ranking`]) → a plan on the product (lines 5–7: Lemma 4.6's exact
//! objective, else the soft one) → executed in the environment, with the hidden ground truth
//! saying whether the task was done.
//!
//! [`run`] is one seeded run; `tp2p demo` prints it, writes its files and repeats it over many
//! seeds. Seeded streams are `ChaCha8Rng`, whose output is promised stable across versions, so
//! seeded runs (and the README's tables) survive upgrades.
//!
//! ```
//! use tp2p_pipeline::{PipelineConfig, run};
//! let r = run(&PipelineConfig { seed: 4, ..PipelineConfig::default() }, |_| {})?;
//! assert_eq!(r.judgments.asked, 15);
//! # Ok::<(), tp2p_pipeline::PipelineError>(())
//! ```

pub mod rollouts;

use std::collections::HashMap;

use rand::SeedableRng;
use rand::seq::IndexedRandom;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tp2p_bt::{FitParams, RankError, Ranking, SummaryOptions};
use tp2p_label::Verdict;
use tp2p_label::simulated::{Preset, SimulatedHuman};
use tp2p_monitor::Params;
use tp2p_plan::warehouse::WarehouseSystem;
use tp2p_plan::{EventMap, Objective, PlanConfig, PlanError, PlanOutcome, TransitionSystem, plan};
use tp2p_prefs::{Dataset, DatasetBuilder, DatasetError, NewJudgment};
use tp2p_task::{CompileError, Compiled, task_from_ranking};
use tp2p_warehouse::record::Rollout;
use tp2p_warehouse::{Action, LayoutChoice, TRUE_TASK, Warehouse};

use rollouts::{RolloutConfig, hidden_return};

/// Why a run failed. On generated candidates and simulated answers each is a bug; on a
/// caller's own rollouts and answers the cause says which input was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The answers did not make a dataset (Alg. 1 line 2).
    #[error("the answers are not a preference dataset")]
    Judgments(#[source] DatasetError),
    /// Bradley–Terry refused the answers (line 3).
    #[error("cannot rank the answers")]
    Rank(#[source] RankError),
    /// `sigma_max` did not compile into a task (line 4).
    #[error("cannot compile sigma_max")]
    Compile(#[source] CompileError),
    /// The planner failed (lines 5–7), e.g. its search budget ran out.
    #[error("cannot plan for sigma_max")]
    Plan(#[source] PlanError),
}

/// The paper's judgment budget (Sec. 5: about 15 answers).
pub const PAPER_JUDGMENTS: usize = 15;

/// Settings of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineConfig {
    /// Seeds the layout (with [`LayoutChoice::Seeded`]), the rollouts and the simulated answers.
    pub seed: u64,
    /// The layout: fixed, or drawn from [`PipelineConfig::seed`].
    pub layout: LayoutChoice,
    /// Candidate behaviours.
    pub rollouts: RolloutConfig,
    /// Questions asked of the simulated human. Defaults to [`PAPER_JUDGMENTS`].
    pub judgments: usize,
    /// The simulated human.
    pub human: SimulatedHuman,
    /// Bradley–Terry settings.
    pub fit: FitParams,
    /// `p`, `c` of the compiled WFA.
    pub params: Params,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            layout: LayoutChoice::Seeded,
            rollouts: RolloutConfig::default(),
            judgments: PAPER_JUDGMENTS,
            human: SimulatedHuman::preset(Preset::Oracle),
            fit: FitParams::default(),
            params: Params::paper(),
        }
    }
}

/// The stages of a run, for progress reporting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Rollout `i` of `n` was generated.
    Rollout(usize, usize),
    /// The simulated human answered.
    Judged,
    /// Bradley–Terry and the WFA are done.
    Inferred,
    /// The plan was found and executed.
    Planned,
}

/// What the simulated human was asked and answered.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Judgments {
    /// Questions asked.
    pub asked: usize,
    /// Answered with a preference.
    pub preferred: usize,
    /// Answered "equal".
    pub ties: usize,
    /// Skipped.
    pub skipped: usize,
    /// The answers as a dataset (`None` when nothing was answered); `tp2p demo` writes it as
    /// the prefs JSON Lines that `tp2p infer` reads.
    #[serde(skip)]
    pub dataset: Option<Dataset>,
}

/// The learned policy run in the environment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Execution {
    /// `exact` if `sigma_max` could be followed exactly, else `soft`.
    pub objective: Objective,
    /// The plan's actions.
    pub actions: Vec<Action>,
    /// The events it caused in the environment.
    pub word: Vec<String>,
    /// Product states the planner expanded.
    pub expanded: usize,
    /// The environment's ground truth at the end.
    pub stage: u8,
    /// Whether the true task was done (the environment's `task_done`).
    pub success: bool,
    /// The environment's return (Minigrid's success reward).
    pub env_return: f64,
}

/// One run of the pipeline.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The seed.
    pub seed: u64,
    /// The environment.
    pub env: Warehouse,
    /// Candidate behaviours.
    pub rollouts: Vec<Rollout>,
    /// The simulated judgments.
    pub judgments: Judgments,
    /// The ranking (`None` if the human answered nothing).
    pub inference: Option<Ranking>,
    /// The compiled task (`None` without a non-empty `sigma_max`).
    pub task: Option<Compiled>,
    /// `sigma_max`.
    pub sigma_max: Vec<String>,
    /// P(`sigma_max` is the best).
    pub p_best: Option<f64>,
    /// Whether `sigma_max` is the true ordered task.
    pub correct: bool,
    /// The plan executed (`None` without a task).
    pub execution: Option<Execution>,
}

/// The true task's word.
pub fn true_word() -> Vec<String> {
    TRUE_TASK.iter().map(|e| e.name().to_owned()).collect()
}

/// Distinct words of `rollouts`, each with the rollouts showing it, in order of first
/// appearance.
fn by_word(rollouts: &[Rollout]) -> Vec<(&[String], Vec<&Rollout>)> {
    let mut out: Vec<(&[String], Vec<&Rollout>)> = Vec::new();
    let mut index: HashMap<&[String], usize> = HashMap::new();
    for r in rollouts {
        let i = *index.entry(r.word.as_slice()).or_insert_with(|| {
            out.push((r.word.as_slice(), Vec::new()));
            out.len() - 1
        });
        if let Some(entry) = out.get_mut(i) {
            entry.1.push(r);
        }
    }
    out
}

/// Asks the simulated human `budget` questions about pairs of rollouts with different words
/// (uniformly among pairs of distinct words, each pair at most once while unasked pairs
/// remain) and returns the answers as a dataset.
fn ask(
    rollouts: &[Rollout],
    budget: usize,
    human: &SimulatedHuman,
    rng: &mut ChaCha8Rng,
) -> Result<Judgments, PipelineError> {
    let words = by_word(rollouts);
    let pairs: Vec<(usize, usize)> = (0..words.len())
        .flat_map(|i| (i + 1..words.len()).map(move |j| (i, j)))
        .collect();
    let mut out = Judgments {
        asked: 0,
        preferred: 0,
        ties: 0,
        skipped: 0,
        dataset: None,
    };
    if pairs.is_empty() {
        return Ok(out);
    }
    let annotator = human.annotator();
    let mut data = DatasetBuilder::new("simulated prefs.jsonl");
    let mut unasked = pairs.clone();
    for q in 0..budget {
        if unasked.is_empty() {
            unasked.clone_from(&pairs);
        }
        let pick = rand::Rng::random_range(rng, 0..unasked.len());
        let (i, j) = unasked.swap_remove(pick);
        let (Some((wa, ra)), Some((wb, rb))) = (words.get(i), words.get(j)) else {
            continue;
        };
        let (Some(a), Some(b)) = (ra.choose(rng), rb.choose(rng)) else {
            continue;
        };
        // Show the pair in random order, as a labelling UI would.
        let (a, b, wa, wb) = if rand::Rng::random_bool(rng, 0.5) {
            (a, b, wa, wb)
        } else {
            (b, a, wb, wa)
        };
        out.asked += 1;
        let (preferred, rejected, tie) = match human.answer(hidden_return(a), hidden_return(b), rng)
        {
            Verdict::Left => (wa, wb, false),
            Verdict::Right => (wb, wa, false),
            Verdict::Equal => (wa, wb, true),
            Verdict::Skip => {
                out.skipped += 1;
                continue;
            }
        };
        *(if tie {
            &mut out.ties
        } else {
            &mut out.preferred
        }) += 1;
        let id = format!("q{}:r{}-r{}", q + 1, a.id, b.id);
        data.push(&NewJudgment {
            preferred,
            rejected,
            tie,
            annotator: Some(&annotator),
            time_s: None,
            id: Some(&id),
        })
        .map_err(PipelineError::Judgments)?;
    }
    out.dataset = (!data.is_empty())
        .then(|| data.build())
        .transpose()
        .map_err(PipelineError::Judgments)?;
    Ok(out)
}

/// Runs the pipeline once; `progress` hears about each stage.
///
/// # Errors
/// [`PipelineError`], only on a bug (the inputs are generated): a judgment the dataset
/// refuses, a task the monitor refuses, a planner error.
pub fn run(
    config: &PipelineConfig,
    mut progress: impl FnMut(Stage),
) -> Result<RunResult, PipelineError> {
    let env = config.layout.build(config.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let n = config.rollouts.count;
    let rollouts = rollouts::generate_with(&env, &config.rollouts, &mut rng, |i| {
        progress(Stage::Rollout(i + 1, n));
    });
    let judgments = ask(&rollouts, config.judgments, &config.human, &mut rng)?;
    progress(Stage::Judged);
    let mut result = RunResult {
        seed: config.seed,
        env: env.clone(),
        rollouts,
        judgments,
        inference: None,
        task: None,
        sigma_max: Vec::new(),
        p_best: None,
        correct: false,
        execution: None,
    };
    if let Some(data) = result.judgments.dataset.clone() {
        learn(config, &data, &mut result)?;
    }
    progress(Stage::Inferred);
    if let Some(task) = &result.task {
        result.execution = Some(execute(&env, task)?);
    }
    progress(Stage::Planned);
    Ok(result)
}

/// Bradley–Terry on the answers, `sigma_max`, and its task (Alg. 1 lines 3–4).
fn learn(
    config: &PipelineConfig,
    data: &Dataset,
    result: &mut RunResult,
) -> Result<(), PipelineError> {
    let ranking = tp2p_bt::rank(data, &config.fit, &SummaryOptions::default())
        .map_err(PipelineError::Rank)?;
    result.sigma_max.clone_from(&ranking.sigma_max);
    result.p_best = ranking.summary.top.p_best;
    result.correct = ranking.sigma_max == true_word();
    let observed: Vec<String> = config
        .rollouts
        .observed
        .iter()
        .map(|&e| e.to_owned())
        .collect();
    if !ranking.sigma_max.is_empty() {
        let task = task_from_ranking(data, &ranking.sigma_max, config.params, &observed)
            .map_err(PipelineError::Compile)?;
        result.task = Some(task);
    }
    result.inference = Some(ranking);
    Ok(())
}

/// Plans for `task` on the warehouse (exact, else soft) and runs the plan in the environment.
///
/// # Errors
/// [`PipelineError::Plan`] if the search exceeds its budget.
pub fn execute(env: &Warehouse, task: &Compiled) -> Result<Execution, PipelineError> {
    let system = WarehouseSystem::new(env);
    let names = system.events();
    let map = EventMap::new(&names, |n| task.event(n));
    let mut config = PlanConfig::default();
    let mut outcome = plan(&system, task.wfa(), &map, &config).map_err(PipelineError::Plan)?;
    if matches!(outcome, PlanOutcome::Unreachable { .. }) {
        config.objective = Objective::Soft;
        outcome = plan(&system, task.wfa(), &map, &config).map_err(PipelineError::Plan)?;
    }
    let (actions, expanded) = match outcome {
        PlanOutcome::Found(p) => (p.steps.iter().map(|s| s.action).collect(), p.expanded),
        PlanOutcome::Unreachable { expanded } => (Vec::new(), expanded),
    };
    let mut s = env.reset();
    let mut word = Vec::new();
    let mut env_return = 0.0;
    for &a in &actions {
        let t = env.step(&s, a);
        if let Some(i) = system.observe_event(&s, a, &t.state) {
            word.push(names.get(i).copied().unwrap_or("?").to_owned());
        }
        env_return += t.reward;
        s = t.state;
        if t.terminated || t.truncated {
            break;
        }
    }
    Ok(Execution {
        objective: config.objective,
        actions,
        word,
        expanded,
        stage: env.stage(&s),
        success: env.task_done(&s),
        env_return,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seeded_run_is_reproducible_and_its_dataset_reads_back() {
        let config = PipelineConfig {
            seed: 4,
            ..PipelineConfig::default()
        };
        let a = run(&config, |_| {}).unwrap();
        let b = run(&config, |_| {}).unwrap();
        assert_eq!(a.judgments, b.judgments);
        assert_eq!(a.sigma_max, b.sigma_max);
        assert_eq!(a.judgments.asked, PAPER_JUDGMENTS);
        let lines = a.judgments.dataset.as_ref().unwrap().judgments().len();
        assert_eq!(lines, a.judgments.preferred + a.judgments.ties);
        // Success in the environment agrees with following the true task: if sigma_max is
        // the true word, the plan does the task.
        if a.correct {
            assert!(a.execution.as_ref().unwrap().success);
        }
    }

    #[test]
    fn with_the_oracle_the_true_task_usually_wins() {
        // Not a speed test: a quality floor over a handful of seeds, to catch a broken stage.
        let mut correct = 0;
        let mut success = 0;
        for seed in 0..10 {
            let config = PipelineConfig {
                seed,
                ..PipelineConfig::default()
            };
            let r = run(&config, |_| {}).unwrap();
            correct += usize::from(r.correct);
            success += usize::from(r.execution.is_some_and(|e| e.success));
        }
        assert!(correct >= 5, "sigma_max correct in {correct}/10");
        assert!(success >= correct, "{success} < {correct}");
    }
}
