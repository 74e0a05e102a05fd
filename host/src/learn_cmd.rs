//! `tp2p train` and `tp2p study`: the stochastic branch of Algorithm 1 on the warehouse, with
//! the learner of [`tp2p_learn`].
//!
//! This file holds the CLI side (flags, the task from the pipeline or a file, progress bars,
//! output) and [`WarehouseEnv`], the warehouse seen as a [`tp2p_learn::Env`]. The adapter lives
//! here only because today the warehouse is in this crate; it belongs beside the learner once
//! the warehouse is a crate of its own.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand_chacha::ChaCha8Rng;
use tp2p_learn::study::{StudyEvent, StudySpec};
use tp2p_learn::{Arm, Env, Learner, Outcome, RunSpec, ShapingParams, Task};

use crate::error::HostError;
use crate::export;
use crate::pipeline::{self, PipelineConfig};
use crate::plan::warehouse::WarehouseSystem;
use crate::warehouse::{Action, EVENTS, SlipWarehouse, State, VIEW, Warehouse};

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
    /// [`crate::warehouse::WarehouseError::Slip`] unless `0 ≤ slip ≤ 1`.
    pub fn new(slip: f64) -> Result<Self, crate::warehouse::WarehouseError> {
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

/// Which events the pipeline's rollouts record, and so which words people compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Vocabulary {
    /// Object and door events plus enter_room2/leave_room2: "pass through the door" can be
    /// said, so sigma_max can be the task.
    Rooms,
    /// Object and door events only (the demo's): a wrong-side close looks like the task.
    Objects,
}

/// Settings shared by `tp2p train` and `tp2p study`.
#[derive(Debug, Clone, Args)]
pub struct LearnArgs {
    /// Train on this compiled task file instead of the pipeline's sigma_max (its event names
    /// are the warehouse's labels, room events included).
    #[arg(long, value_name = "FILE")]
    pub wfa: Option<PathBuf>,
    /// The vocabulary of the pipeline's rollouts (ignored with --wfa).
    #[arg(long, value_enum, default_value_t = Vocabulary::Rooms)]
    pub vocab: Vocabulary,
    /// Seed of the pipeline run (layout, rollouts, simulated answers) that yields sigma_max.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub pipeline_seed: u64,
    /// Probability that a movement action slips to another movement action.
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    pub slip: f64,
    /// Def. 4.7's progress bonus r_p.
    #[arg(long, value_name = "R", default_value_t = ShapingParams::default().r_p)]
    pub r_p: f64,
    /// Def. 4.7's off-task penalty r_c.
    #[arg(long, value_name = "R", default_value_t = ShapingParams::default().r_c)]
    pub r_c: f64,
    /// Potential at completion, Phi(n), for wfa-potential.
    #[arg(long, value_name = "X", default_value_t = ShapingParams::default().potential_scale)]
    pub potential_scale: f64,
    /// The learner.
    #[arg(long, value_enum, default_value_t = Learner::Ppo)]
    pub learner: Learner,
    /// Training frames per run.
    #[arg(long, value_name = "N", default_value_t = 1_000_000)]
    pub frames: u64,
    /// Held-out layouts in the final evaluation (layout seeds 0..N; training never uses them).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub eval_layouts: u64,
}

/// `tp2p train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// The arm: what the learner sees and is paid.
    #[arg(long, value_enum, default_value_t = Arm::WfaPaper)]
    pub arm: Arm,
    /// Seed of the network, the training layouts and the slips.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Settings.
    #[command(flatten)]
    pub learn: LearnArgs,
    /// Print one JSON object (with the learning curve) instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// `tp2p study`.
#[derive(Debug, Clone, Args)]
pub struct StudyArgs {
    /// Arms, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Arm::Plain, Arm::WfaPaper, Arm::WfaPotential])]
    pub arms: Vec<Arm>,
    /// Seeds per arm (0..N).
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub seeds: u64,
    /// Runs in parallel (one per core).
    #[arg(long, value_name = "N", default_value_t = default_threads())]
    pub threads: usize,
    /// Folder for study.csv, study.json and study.svg.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Settings.
    #[command(flatten)]
    pub learn: LearnArgs,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
}

/// The task to train on: the file's, or sigma_max from a simulated pipeline run.
fn task(args: &LearnArgs, err: &mut dyn Write) -> Result<Task, HostError> {
    let compiled = if let Some(path) = &args.wfa {
        export::read_task(path)?.task
    } else {
        let mut config = PipelineConfig {
            seed: args.pipeline_seed,
            ..PipelineConfig::default()
        };
        if args.vocab == Vocabulary::Rooms {
            config.rollouts.observed = WarehouseSystem::OBSERVED_WITH_ROOMS.to_vec();
        }
        let run = pipeline::run(&config, |_| {})?;
        run.task.ok_or(HostError::EmptySigmaMax {
            dataset: "the simulated judgments".to_owned(),
        })?
    };
    writeln!(err, "sigma_max = {}", compiled.sigma_max_names().join(" "))
        .map_err(HostError::Output)?;
    Ok(Task::new(
        compiled.vocabulary().to_vec(),
        compiled.wfa().clone(),
    ))
}

fn spec(args: &LearnArgs, arm: Arm, seed: u64) -> RunSpec {
    RunSpec {
        arm,
        learner: args.learner,
        frames: args.frames,
        seed,
        shaping: ShapingParams {
            r_p: args.r_p,
            r_c: args.r_c,
            potential_scale: args.potential_scale,
            ..ShapingParams::default()
        },
        eval_layouts: args.eval_layouts,
        ..RunSpec::default()
    }
}

fn bar(show: bool, len: u64) -> ProgressBar {
    let target = if show && std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let pb = ProgressBar::with_draw_target(Some(len), target);
    pb.set_style(
        ProgressStyle::with_template("[{bar:30}] {human_pos}/{human_len} frames {per_sec} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

fn slip_error(e: crate::warehouse::WarehouseError) -> HostError {
    HostError::Learn(tp2p_learn::LearnError::Env(Box::new(e)))
}

fn train(args: &TrainArgs) -> Result<tp2p_learn::RunReport, HostError> {
    let env = WarehouseEnv::new(args.learn.slip).map_err(slip_error)?;
    // Every arm gets the task: `plain` and `shaping-only` do not see it, but the log reports
    // the monitor's progress for all arms alike. sigma_max is part of the report, so the
    // pipeline's note is not printed as well.
    let task = task(&args.learn, &mut std::io::sink())?;
    let spec = spec(&args.learn, args.arm, args.seed);
    let pb = bar(!args.json, spec.frames);
    let report = tp2p_learn::run(&env, Some(&task), &spec, |p| {
        pb.set_position(p.frames);
        pb.set_message(format!("success {:.2}", p.success));
    })?;
    pb.finish_and_clear();
    Ok(report)
}

/// `tp2p demo --slip P`: sigma_max from the simulated pipeline (room vocabulary), then PPO on
/// the product with Def. 4.7's shaping for 400k frames, evaluated on held-out layouts.
///
/// # Errors
/// As [`train_cmd`].
pub fn demo_slip(slip: f64, seed: u64, json: bool, out: &mut dyn Write) -> Result<(), HostError> {
    let defaults = ShapingParams::default();
    let args = TrainArgs {
        arm: Arm::WfaPaper,
        seed,
        learn: LearnArgs {
            wfa: None,
            vocab: Vocabulary::Rooms,
            pipeline_seed: seed,
            slip,
            r_p: defaults.r_p,
            r_c: defaults.r_c,
            potential_scale: defaults.potential_scale,
            learner: Learner::Ppo,
            frames: 400_000,
            eval_layouts: 100,
        },
        json,
    };
    let report = train(&args)?;
    print_report(&report, json, out)
}

/// `tp2p train`: trains one arm, evaluates it on held-out layouts, prints the result.
///
/// # Errors
/// Bad flags or task file, a pipeline error, a learner error.
pub fn train_cmd(args: &TrainArgs, out: &mut dyn Write) -> Result<(), HostError> {
    let report = train(args)?;
    print_report(&report, args.json, out)
}

fn print_report(
    report: &tp2p_learn::RunReport,
    json: bool,
    out: &mut dyn Write,
) -> Result<(), HostError> {
    if json {
        let s = serde_json::to_string_pretty(report).map_err(HostError::Json)?;
        return writeln!(out, "{s}").map_err(HostError::Output);
    }
    if !report.sigma_max.is_empty() {
        writeln!(out, "sigma_max = {}", report.sigma_max.join(" ")).map_err(HostError::Output)?;
    }
    writeln!(
        out,
        "{} ({}) seed {}: {} frames in {:.1} s ({:.0} frames/s)\n\
         evaluation on {} held-out layouts: success {:.2}, env return {:.3}, shaped return {:.3}\n\
         frames to 90% training success: {}",
        report.arm,
        report.learner.name(),
        report.seed,
        report.frames,
        report.wall_s,
        report.frames_per_s,
        report.eval.episodes,
        report.success_rate,
        report.env_return,
        report.shaped_return,
        report
            .frames_to_90
            .map_or_else(|| "never".to_owned(), |f| f.to_string()),
    )
    .map_err(HostError::Output)
}

/// `tp2p study`: all arms × seeds on all cores; writes study.csv, study.json, study.svg.
///
/// # Errors
/// As [`train_cmd`], and output files that cannot be written.
pub fn study_cmd(
    args: &StudyArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), HostError> {
    let env = WarehouseEnv::new(args.learn.slip).map_err(slip_error)?;
    let task = task(&args.learn, err)?;
    let spec = StudySpec {
        arms: args.arms.clone(),
        seeds: args.seeds,
        threads: args.threads.max(1),
        base: spec(&args.learn, Arm::Plain, 0),
    };
    let runs = args.arms.len() as u64 * args.seeds;
    let pb = bar(!args.json, runs * args.learn.frames);
    let done = Mutex::new(vec![0_u64; usize::try_from(runs).unwrap_or(0)]);
    let study = tp2p_learn::study::run_study(&env, Some(&task), &spec, &|e| {
        if let (StudyEvent::Progress { job, frames }, Ok(mut d)) = (e, done.lock()) {
            if let Some(x) = d.get_mut(job) {
                *x = frames;
            }
            pb.set_position(d.iter().sum());
        }
    })?;
    pb.finish_and_clear();
    let files = tp2p_learn::study::write(&study, &args.out)?;
    if args.json {
        let s = serde_json::to_string_pretty(&study.summary).map_err(HostError::Json)?;
        return writeln!(out, "{s}").map_err(HostError::Output);
    }
    write!(out, "{}", study.table()).map_err(HostError::Output)?;
    writeln!(
        out,
        "wrote {}, {}, {} ({:.1} s)",
        files.csv.display(),
        files.json.display(),
        files.svg.display(),
        study.wall_s
    )
    .map_err(HostError::Output)
}
