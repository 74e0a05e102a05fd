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

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tp2p_bt::{FitParams, RankError, Ranking, SummaryOptions};
use tp2p_label::rollouts::{Behaviour, RolloutSet, RolloutsError};
use tp2p_label::session::{SessionError, run as run_session};
use tp2p_label::simulated::{Preset, Simulated, SimulatedHuman, answer_rng};
use tp2p_label::store::{Opened, Store, StoreError};
use tp2p_label::{Answerer, Session, SessionConfig, Strategy};
use tp2p_monitor::Params;
use tp2p_plan::warehouse::WarehouseSystem;
use tp2p_plan::{EventMap, Objective, PlanConfig, PlanError, PlanOutcome, TransitionSystem, plan};
use tp2p_prefs::{Dataset, DatasetError};
use tp2p_rollout::RolloutError;
use tp2p_task::{CompileError, Compiled, task_from_ranking};
use tp2p_warehouse::record::Rollout;
use tp2p_warehouse::{Action, LayoutChoice, TRUE_TASK, Warehouse};

use rollouts::{RolloutConfig, hidden_returns};

/// Why a run failed. On generated candidates and simulated answers each is a bug; on a
/// caller's own rollouts and answers the cause says which input was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The rollouts file was refused (Alg. 1 line 1).
    #[error("cannot read the rollouts")]
    Rollouts(#[source] RolloutsError),
    /// A simulated human was asked to answer, but a rollout has no `hidden.return`.
    #[error("cannot simulate the answers")]
    Returns(#[source] RolloutError),
    /// The answer file cannot be opened or read.
    #[error("cannot open the answers")]
    Answers(#[source] StoreError),
    /// The labelling session refused an answer or its answer file (Alg. 1 line 2).
    #[error("the labelling session failed")]
    Session(#[source] SessionError),
    /// The answers did not make a dataset (line 2).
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
    /// Seeds the layout (with [`LayoutChoice::Seeded`]), the rollouts, the session's pair
    /// choices and the simulated answers ([`candidates`]).
    pub seed: u64,
    /// The layout: fixed, or drawn from [`PipelineConfig::seed`].
    pub layout: LayoutChoice,
    /// Candidate behaviours.
    pub rollouts: RolloutConfig,
    /// Questions asked of the simulated human. Defaults to [`PAPER_JUDGMENTS`].
    pub judgments: usize,
    /// How the session chooses the pairs. Defaults to [`Strategy::Random`] (uniform among
    /// pairs of distinct words, each pair once before any repeats), which never stops before
    /// the budget.
    pub strategy: Strategy,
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
            strategy: Strategy::Random,
            human: SimulatedHuman::preset(Preset::Oracle),
            fit: FitParams::default(),
            params: Params::paper(),
        }
    }
}

/// Which events the rollouts record, and so which words people compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
// The variant docs are the CLI's --help text, where backticks would show literally.
#[allow(clippy::doc_markdown)]
pub enum Vocabulary {
    /// Object and door events plus enter_room2/leave_room2: "pass through the door" can be
    /// said, so sigma_max can be the task.
    #[default]
    Rooms,
    /// Object and door events only (the demo's): a wrong-side close looks like the task.
    Objects,
}

impl Vocabulary {
    /// Every vocabulary.
    pub const ALL: [Self; 2] = [Self::Rooms, Self::Objects];

    /// Its name on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Rooms => "rooms",
            Self::Objects => "objects",
        }
    }
}

impl PipelineConfig {
    /// The run whose `sigma_max` `tp2p train` and `tp2p study` learn: the defaults, seeded, with
    /// the rollouts recording `vocab`.
    pub fn for_learning(seed: u64, vocab: Vocabulary) -> Self {
        let mut config = Self {
            seed,
            ..Self::default()
        };
        if vocab == Vocabulary::Rooms {
            config.rollouts.observed = WarehouseSystem::OBSERVED_WITH_ROOMS.to_vec();
        }
        config
    }
}

/// The stages of a run, for progress reporting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Rollout `i` of `n` was generated.
    Rollout(usize, usize),
    /// The simulated human answered, Bradley–Terry ranked the answers and `sigma_max` was
    /// compiled.
    Judged,
    /// The result is assembled; planning starts.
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
    /// The judgments as a dataset (`None` when nothing was answered).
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
    /// The answer file the session wrote (prefs JSON Lines, can't-tell records included):
    /// what `tp2p label --simulate` writes, and what `tp2p infer` reads.
    pub answers: Vec<u8>,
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

/// The candidates of a run: the layout and `config.rollouts.count` rollouts in it, drawn on
/// stream 1 of the seed (the session's pair choices use stream 0 and the simulated answers
/// stream 2, so the three share no draws; `tp2p label-study` draws its warehouse trials the
/// same way).
pub fn candidates(
    config: &PipelineConfig,
    progress: impl FnMut(usize),
) -> (Warehouse, Vec<Rollout>) {
    let env = config.layout.build(config.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    rng.set_stream(1);
    let rollouts = rollouts::generate_with(&env, &config.rollouts, &mut rng, progress);
    (env, rollouts)
}

/// What a labelling session shows of each rollout: its id and word.
pub fn behaviours(rollouts: &[Rollout]) -> Vec<Behaviour> {
    rollouts
        .iter()
        .map(|r| Behaviour {
            id: r.id,
            word: r.word.clone(),
            video: None,
        })
        .collect()
}

/// Alg. 1 lines 2–4 on any candidates: what the answers say the task is.
#[derive(Debug)]
pub struct Learned {
    /// The session, with its answer file.
    pub session: Session,
    /// The questions and answers.
    pub judgments: Judgments,
    /// The ranking (`None` without judgments).
    pub ranking: Option<Ranking>,
    /// The compiled `sigma_max` (`None` without judgments or when it is the empty word).
    pub task: Option<Compiled>,
}

/// Alg. 1 lines 2–4 on any candidates: asks `answerer` (if any) through `session` until it
/// stops (one question at a time, so each choice sees every earlier answer), ranks the
/// session's judgments with Bradley–Terry and compiles `sigma_max` with the dataset's events
/// and `extra` as the vocabulary ([`task_from_ranking`]). Without an answerer the answers
/// already in the session's file are used.
///
/// # Errors
/// [`PipelineError::Session`] if an answer cannot be recorded, and the ranking's and the
/// compiler's errors.
pub fn learn_task(
    mut session: Session,
    answerer: Option<&mut dyn Answerer>,
    fit: &FitParams,
    params: Params,
    extra: &[String],
) -> Result<Learned, PipelineError> {
    if let Some(who) = answerer {
        run_session(&mut session, who).map_err(PipelineError::Session)?;
    }
    let dataset = session
        .dataset(session.store().path())
        .map_err(PipelineError::Judgments)?;
    let status = session.status();
    let ties = dataset
        .as_ref()
        .map_or(0, |d| d.judgments().iter().filter(|j| j.tie).count());
    let judgments = Judgments {
        asked: status.answered + status.skipped,
        preferred: status.answered - ties,
        ties,
        skipped: status.skipped,
        dataset,
    };
    let mut learned = Learned {
        session,
        judgments,
        ranking: None,
        task: None,
    };
    if let Some(data) = &learned.judgments.dataset {
        let ranking =
            tp2p_bt::rank(data, fit, &SummaryOptions::default()).map_err(PipelineError::Rank)?;
        if !ranking.sigma_max.is_empty() {
            let task = task_from_ranking(data, &ranking.sigma_max, params, extra)
                .map_err(PipelineError::Compile)?;
            learned.task = Some(task);
        }
        learned.ranking = Some(ranking);
    }
    Ok(learned)
}

/// Alg. 1 lines 2–4 on a rollouts file and its answer file: reads the candidates, opens (or
/// resumes) the answers at `answers`, lets `simulate` (if any) answer from the rollouts'
/// hidden returns until the session stops, then ranks and compiles as [`learn_task`]. Every
/// answer is on disk before the next question. Without `simulate` the answers already in the
/// file are used (e.g. a person's, from `tp2p label`).
///
/// # Errors
/// [`PipelineError::Rollouts`] for a rollouts file that is refused, [`PipelineError::Answers`]
/// for an answer file that cannot be opened or read, and [`learn_task`]'s errors.
pub fn learn_from_files(
    rollouts: &Path,
    answers: &Path,
    simulate: Option<SimulatedHuman>,
    session: SessionConfig,
    fit: &FitParams,
    params: Params,
) -> Result<Learned, PipelineError> {
    let set = RolloutSet::read(rollouts).map_err(PipelineError::Rollouts)?;
    let returns = match simulate {
        Some(_) => set.hidden_returns().map_err(PipelineError::Returns)?,
        None => Vec::new(),
    };
    let opened = Store::open(answers).map_err(PipelineError::Answers)?;
    let session = Session::new(&set.behaviours, opened, session).map_err(PipelineError::Session)?;
    let mut who = simulate.map(|h| Simulated::new(h, returns, answer_rng(session.config().seed)));
    let answerer = who.as_mut().map(|w| w as &mut dyn Answerer);
    learn_task(session, answerer, fit, params, &[])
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
    let n = config.rollouts.count;
    let (env, rollouts) = candidates(config, |i| progress(Stage::Rollout(i + 1, n)));
    let session_config = SessionConfig {
        strategy: config.strategy,
        budget: config.judgments,
        seed: config.seed,
        prefetch: 1,
        ..SessionConfig::default()
    };
    let opened = Opened::memory();
    let session = Session::new(&behaviours(&rollouts), opened, session_config)
        .map_err(PipelineError::Session)?;
    let mut who = Simulated::new(
        config.human,
        hidden_returns(&rollouts),
        answer_rng(config.seed),
    );
    let observed: Vec<String> = config
        .rollouts
        .observed
        .iter()
        .map(|&e| e.to_owned())
        .collect();
    let learned = learn_task(
        session,
        Some(&mut who),
        &config.fit,
        config.params,
        &observed,
    )?;
    progress(Stage::Judged);
    let sigma_max = learned
        .ranking
        .as_ref()
        .map(|r| r.sigma_max.clone())
        .unwrap_or_default();
    let mut result = RunResult {
        seed: config.seed,
        env: env.clone(),
        rollouts,
        answers: learned
            .session
            .store()
            .memory_bytes()
            .unwrap_or_default()
            .to_vec(),
        judgments: learned.judgments,
        p_best: learned.ranking.as_ref().and_then(|r| r.summary.top.p_best),
        inference: learned.ranking,
        task: learned.task,
        correct: sigma_max == true_word(),
        sigma_max,
        execution: None,
    };
    progress(Stage::Inferred);
    if let Some(task) = &result.task {
        result.execution = Some(execute(&env, task)?);
    }
    progress(Stage::Planned);
    Ok(result)
}

/// How often a run's `sigma_max` was the true task over a range of seeds ([`over_seeds`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedRates {
    /// Runs whose `sigma_max` is the true task.
    pub correct: u64,
    /// Runs whose plan did the task in the environment.
    pub success: u64,
    /// Mean P(best) over the runs that learned a task.
    pub mean_p_best: Option<f64>,
    /// Seeds where `sigma_max` was wrong.
    pub wrong_seeds: Vec<u64>,
}

/// Runs `config(seed)` for every seed of `seeds` and counts how often `sigma_max` was the
/// true task and the plan did it; `progress(seed, &rates)` hears about each finished run.
///
/// # Errors
/// [`run`]'s errors (bugs).
pub fn over_seeds(
    seeds: std::ops::Range<u64>,
    config: impl Fn(u64) -> PipelineConfig,
    mut progress: impl FnMut(u64, &SeedRates),
) -> Result<SeedRates, PipelineError> {
    let mut out = SeedRates {
        correct: 0,
        success: 0,
        mean_p_best: None,
        wrong_seeds: Vec::new(),
    };
    let (mut p_sum, mut p_n) = (0.0, 0u32);
    for seed in seeds {
        let r = run(&config(seed), |_| {})?;
        out.correct += u64::from(r.correct);
        if !r.correct {
            out.wrong_seeds.push(seed);
        }
        out.success += u64::from(r.execution.as_ref().is_some_and(|e| e.success));
        if let Some(p) = r.p_best {
            p_sum += p;
            p_n += 1;
        }
        progress(seed, &out);
    }
    out.mean_p_best = (p_n > 0).then(|| p_sum / f64::from(p_n));
    Ok(out)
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

/// Whose fault the stage's error is.
impl tp2p_fault::Classify for PipelineError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Rollouts(e) => e.fault(),
            Self::Returns(e) => e.fault(),
            Self::Answers(e) => e.fault(),
            Self::Session(e) => e.fault(),
            Self::Judgments(e) => e.fault(),
            Self::Rank(e) => e.fault(),
            Self::Compile(e) => e.fault(),
            Self::Plan(e) => e.fault(),
        }
    }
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
        // The answer file the session wrote reads back as the dataset that was ranked.
        let read = Dataset::read(
            a.answers.as_slice(),
            "answers",
            tp2p_prefs::Format::Jsonl,
            &tp2p_prefs::ReadOptions::default(),
        )
        .unwrap();
        let own = a.judgments.dataset.as_ref().unwrap();
        assert_eq!(read.judgments(), own.judgments());
        assert_eq!(read.items(), own.items());
        // Success in the environment agrees with following the true task: if sigma_max is
        // the true word, the plan does the task.
        if a.correct {
            assert!(a.execution.as_ref().unwrap().success);
        }
    }

    #[test]
    fn a_rollouts_file_is_labelled_durably_and_resumed() {
        let dir = tempfile::tempdir().unwrap();
        let config = PipelineConfig {
            seed: 2,
            ..PipelineConfig::default()
        };
        let (_, rollouts) = candidates(&config, |_| {});
        let path = dir.path().join("rollouts.jsonl");
        let mut buf = Vec::new();
        tp2p_warehouse::record::write_jsonl(&rollouts, &mut buf).unwrap();
        std::fs::write(&path, buf).unwrap();
        let answers = dir.path().join("prefs.jsonl");
        let session = SessionConfig {
            strategy: Strategy::Auto,
            ..SessionConfig::default()
        };
        let fit = FitParams::default();
        let oracle = SimulatedHuman::preset(Preset::Oracle);
        let first = learn_from_files(
            &path,
            &answers,
            Some(oracle),
            session,
            &fit,
            Params::paper(),
        )
        .unwrap();
        let ranking = first.ranking.as_ref().unwrap();
        assert_eq!(ranking.sigma_max, true_word());
        assert!(first.judgments.asked <= session.budget);
        // The file on disk is the dataset, ranked as `tp2p infer` ranks it.
        let read = Dataset::read_path(&answers, &tp2p_prefs::ReadOptions::default()).unwrap();
        let again = tp2p_bt::rank(&read, &fit, &SummaryOptions::default()).unwrap();
        assert_eq!(again.sigma_max, ranking.sigma_max);
        let size = std::fs::metadata(&answers).unwrap().len();
        // Without an answerer the file's answers are used as they are: nothing is appended.
        let resumed =
            learn_from_files(&path, &answers, None, session, &fit, Params::paper()).unwrap();
        assert_eq!(resumed.judgments, first.judgments);
        assert_eq!(std::fs::metadata(&answers).unwrap().len(), size);
        assert_eq!(
            resumed.task.unwrap().to_bytes().unwrap(),
            first.task.unwrap().to_bytes().unwrap()
        );
        // A rollouts file that is not one is refused, naming it.
        let err =
            learn_from_files(&answers, &answers, None, session, &fit, Params::paper()).unwrap_err();
        assert!(matches!(err, PipelineError::Rollouts(_)), "{err}");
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
        // over_seeds counts the same runs.
        let mut heard = 0;
        let rates = over_seeds(
            0..10,
            |seed| PipelineConfig {
                seed,
                ..PipelineConfig::default()
            },
            |_, _| heard += 1,
        )
        .unwrap();
        assert_eq!(
            (rates.correct, rates.success),
            (correct as u64, success as u64)
        );
        assert_eq!(rates.wrong_seeds.len() as u64, 10 - rates.correct);
        assert_eq!(heard, 10);
    }
}
