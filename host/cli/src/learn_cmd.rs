//! `tp2p train`, `tp2p study` and `tp2p demo --slip`: the stochastic branch of Algorithm 1 on
//! the warehouse, with the learner of [`tp2p_learn`] ([`tp2p_learn::WarehouseEnv`]).
//!
//! This file holds the CLI side only: flags, the task from the pipeline or a file, progress
//! bars and output.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tp2p_learn::study::{StudyEvent, StudySpec};
use tp2p_learn::{Arm, Learner, RunReport, RunSpec, ShapingParams, Task, WarehouseEnv};
use tp2p_monitor::UnknownEvent;

use crate::commands::{line, print_json};
use crate::exit::Usage;
use tp2p_pipeline::{self as pipeline, PipelineConfig, Vocabulary};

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
    /// Training frames per run (at least 1).
    #[arg(long, value_name = "N", default_value_t = 1_000_000, value_parser = frame_count)]
    pub frames: u64,
    /// Held-out layouts in the final evaluation (layout seeds 0..N; training never uses them).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub eval_layouts: u64,
    /// What a warehouse event outside the task's vocabulary is: off-task (a deviation, charged
    /// r_c), ignore (nothing happened) or error (refuse to train).
    #[arg(long, value_enum, value_name = "RULE", default_value_t = UnknownEvent::OffTask)]
    pub unknown: UnknownEvent,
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

/// `--frames`: a whole number of at least 1 (a run with no frames trains nothing).
fn frame_count(s: &str) -> Result<u64, String> {
    match s.parse::<u64>() {
        Ok(0) => Err("a run needs at least 1 frame to train on".to_owned()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("expected a whole number of frames: {e}")),
    }
}

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
}

/// The task to train on: the file's, or sigma_max from a simulated pipeline run.
fn task(args: &LearnArgs, err: &mut dyn Write) -> anyhow::Result<Task> {
    let compiled = if let Some(path) = &args.wfa {
        tp2p_task::read_task(path)?.task
    } else {
        let config = PipelineConfig::for_learning(args.pipeline_seed, args.vocab);
        let run = pipeline::run(&config, |_| {})?;
        run.task.ok_or_else(|| {
            Usage(
                "the simulated judgments: the top-ranked behaviour is the empty word (nothing \
                 happened); there is no sigma_max to learn"
                    .to_owned(),
            )
        })?
    };
    line(
        err,
        &format_args!("sigma_max = {}", compiled.sigma_max_names().join(" ")),
    )?;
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
        unknown: args.unknown,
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

fn train_run(args: &TrainArgs) -> anyhow::Result<RunReport> {
    let env = WarehouseEnv::new(args.learn.slip)?;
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
/// As [`train`].
pub fn demo_slip(slip: f64, seed: u64, json: bool, out: &mut dyn Write) -> anyhow::Result<()> {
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
            unknown: UnknownEvent::OffTask,
        },
        json,
    };
    let report = train_run(&args)?;
    print_report(&report, json, out)
}

/// `tp2p train`: trains one arm, evaluates it on held-out layouts, prints the result.
///
/// # Errors
/// Bad flags or task file, a pipeline error, a learner error.
pub fn train(args: &TrainArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let report = train_run(args)?;
    print_report(&report, args.json, out)
}

fn print_report(report: &RunReport, json: bool, out: &mut dyn Write) -> anyhow::Result<()> {
    if json {
        return print_json(out, report);
    }
    if !report.sigma_max.is_empty() {
        line(
            out,
            &format_args!("sigma_max = {}", report.sigma_max.join(" ")),
        )?;
    }
    line(
        out,
        &format_args!(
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
        ),
    )
}

/// `tp2p study`: all arms × seeds on all cores; writes study.csv, study.json, study.svg.
///
/// # Errors
/// As [`train`], and output files that cannot be written.
pub fn study(args: &StudyArgs, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
    let env = WarehouseEnv::new(args.learn.slip)?;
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
        return print_json(out, &study.summary);
    }
    crate::commands::print(out, &study.table())?;
    line(
        out,
        &format_args!(
            "wrote {}, {}, {} ({:.1} s)",
            files.csv.display(),
            files.json.display(),
            files.svg.display(),
            study.wall_s
        ),
    )
}
