//! The `tp2p` command line: clap definitions and one small function per subcommand.
//!
//! The subcommands only parse, call [`crate::export`] and print; the binary maps the returned
//! [`HostError`] to an exit code ([`crate::error::Exit`]). Human output is a table; `--json`
//! output is stable and documented in `docs/cli.md`.
//!

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand, ValueEnum};
use serde::Serialize;
use tp2p_monitor::Params;

use crate::bt;
use crate::error::HostError;
use crate::export::{self, Compiled};
use crate::infer;
use crate::prefs::{Dataset, Format, ReadOptions};

/// TP2P: turn human preferences between robot behaviours into a task monitor.
///
/// Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input.
#[derive(Debug, Parser)]
#[command(name = "tp2p", version, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Rank the behaviours of a preference dataset with Bradley–Terry.
    Infer(InferArgs),
    /// Compile sigma_max (from a dataset or --sequence) into a task file.
    Compile(CompileArgs),
    /// Show what a task file holds.
    Inspect(InspectArgs),
    /// Score a sequence of events with a task file's monitor.
    Score(ScoreArgs),
    /// Print a task's automaton as Graphviz DOT.
    Dot(DotArgs),
    /// Plan on the product of a transition system (JSON graph) with a task (Lemma 4.6).
    Plan(PlanArgs),
    /// Run the pipeline on the built-in warehouse dataset (or --paper: Example 2), in memory.
    Demo(DemoArgs),
    /// Run a task's monitor as a daemon: events in, progress out, over iceoryx2.
    Monitor(crate::ipc_cmd::MonitorArgs),
    /// Send events (by name) to a running monitor.
    Emit(crate::ipc_cmd::EmitArgs),
    /// Show a running monitor's progress live.
    Watch(crate::ipc_cmd::WatchArgs),
    /// Learn the warehouse with a slipping robot on the product with the WFA (PPO or Q).
    Train(crate::learn_cmd::TrainArgs),
    /// Train arms × seeds on all cores; write study.csv, study.json and a figure (Fig. 4).
    Study(crate::learn_cmd::StudyArgs),
}

/// Preference dataset file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DatasetFormat {
    /// One JSON object per line.
    Jsonl,
    /// Comma-separated values with a header row.
    Csv,
}

/// Bradley–Terry estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// The paper's fixed point (Zermelo/Hunter MM) with choix.mm_pairwise's pseudo-count
    /// prior of strength --alpha.
    Mm,
    /// Maximum a posteriori, penalty alpha·Σθ² as in choix.opt_pairwise (Newton).
    Map,
}

/// How to read a preference dataset.
#[derive(Debug, Clone, Args)]
pub struct DatasetArgs {
    /// Dataset format [default: from the file extension].
    #[arg(long, value_enum)]
    pub format: Option<DatasetFormat>,
    /// Skip invalid records (reported on stderr) instead of failing on the first one.
    #[arg(long)]
    pub skip_invalid: bool,
}

/// How to fit Bradley–Terry.
#[derive(Debug, Clone, Args)]
pub struct FitArgs {
    /// Estimator.
    #[arg(long, value_enum, default_value_t = Method::Map)]
    pub method: Method,
    /// Prior strength: map penalises alpha·Σθ² (θ ~ N(0, 1/(2·alpha))); mm adds alpha
    /// pseudo-wins as choix.mm_pairwise does. 0 asks for the plain MLE, refused when it does
    /// not exist.
    #[arg(long, value_name = "A", default_value_t = bt::FitParams::default().alpha, allow_negative_numbers = true)]
    pub alpha: f64,
}

impl FitArgs {
    /// Validated fit parameters (default tolerance and iteration cap).
    ///
    /// # Errors
    /// [`HostError::Fit`] naming the bad value.
    pub fn params(&self) -> Result<bt::FitParams, HostError> {
        let d = bt::FitParams::default();
        let method = match self.method {
            Method::Mm => bt::Method::Mm,
            Method::Map => bt::Method::Map,
        };
        bt::FitParams::new(method, self.alpha, d.tol, d.max_iter)
            .map_err(|e| HostError::Fit(bt::FitError::Params(e)))
    }
}

impl DatasetArgs {
    /// Reads the dataset at `path` with these options.
    ///
    /// # Errors
    /// [`HostError::Dataset`] naming file:line:column.
    pub fn read(&self, path: &Path) -> Result<Dataset, HostError> {
        let opts = ReadOptions {
            format: self.format.map(|f| match f {
                DatasetFormat::Jsonl => Format::Jsonl,
                DatasetFormat::Csv => Format::Csv,
            }),
            skip_invalid: self.skip_invalid,
        };
        Ok(Dataset::read_path(path, &opts)?)
    }
}

/// Reports lines skipped with `--skip-invalid` on `err`.
fn report_skipped(dataset: &Dataset, err: &mut dyn Write) -> Result<(), HostError> {
    for s in dataset.skipped() {
        writeln!(
            err,
            "skipped {}:{}:{}: {}",
            dataset.source(),
            s.line,
            s.column,
            s.reason
        )
        .map_err(HostError::Output)?;
    }
    Ok(())
}

/// The accepting WFA's weights (Def. 4.3).
#[derive(Debug, Clone, Args)]
pub struct WeightArgs {
    /// Progress factor p > 1: weight of the next event of sigma_max.
    #[arg(long, value_name = "P", default_value_t = Params::PAPER_PROGRESS, allow_negative_numbers = true)]
    pub progress: f64,
    /// Stationary factor c, 0 < c < 1: weight of every other event.
    #[arg(long, value_name = "C", default_value_t = Params::PAPER_STATIONARY, allow_negative_numbers = true)]
    pub stationary: f64,
}

/// `tp2p infer PREFS`.
#[derive(Debug, Clone, Args)]
pub struct InferArgs {
    /// Preference dataset (.jsonl or .csv).
    #[arg(value_name = "PREFS")]
    pub prefs: PathBuf,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub dataset: DatasetArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub fit: FitArgs,
    /// Rows of the ranking table [default: all].
    #[arg(long, value_name = "N")]
    pub top: Option<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `tp2p compile (PREFS | --sequence A,B,C) -o TASK.wfa`.
#[derive(Debug, Clone, Args)]
pub struct CompileArgs {
    /// Preference dataset to infer sigma_max from (.jsonl or .csv).
    #[arg(
        value_name = "PREFS",
        required_unless_present = "sequence",
        conflicts_with = "sequence"
    )]
    pub prefs: Option<PathBuf>,
    /// Compile this sigma_max instead: comma-separated event names, e.g. pickup_box,open_door.
    #[arg(long, value_name = "A,B,C")]
    pub sequence: Option<String>,
    /// Further event names the monitor should know (as off-task events), e.g. pickup_ball,drop_box.
    /// A dataset's own event names are always included.
    #[arg(long, value_name = "X,Y")]
    pub events: Option<String>,
    /// Task file to write (atomically; never one of the inputs).
    #[arg(short, long, value_name = "TASK.wfa")]
    pub output: PathBuf,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub weights: WeightArgs,
    /// Dataset options (only with PREFS).
    #[command(flatten)]
    pub dataset: DatasetArgs,
    /// Estimator options (only with PREFS).
    #[command(flatten)]
    pub fit: FitArgs,
    /// Print the task as JSON instead of a summary line.
    #[arg(long)]
    pub json: bool,
}

/// `tp2p inspect TASK.wfa`.
#[derive(Debug, Clone, Args)]
pub struct InspectArgs {
    /// Task file.
    #[arg(value_name = "TASK.wfa")]
    pub task: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `tp2p score TASK.wfa EVENT...`.
#[derive(Debug, Clone, Args)]
pub struct ScoreArgs {
    /// Task file.
    #[arg(value_name = "TASK.wfa")]
    pub task: PathBuf,
    /// Events in order; `-`, `eps` or `ε` is the empty event (unless the task has an event of
    /// that name). Put `--` before names that start with `-`.
    #[arg(value_name = "EVENT")]
    pub events: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `tp2p dot TASK.wfa`.
#[derive(Debug, Clone, Args)]
pub struct DotArgs {
    /// Task file.
    #[arg(value_name = "TASK.wfa")]
    pub task: PathBuf,
    /// Write the DOT to this file (atomically) instead of stdout.
    #[arg(short, long, value_name = "FILE.dot")]
    pub output: Option<PathBuf>,
}

/// What `tp2p plan` optimises (see docs/plan.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlanObjective {
    /// Follow sigma_max exactly (f = p^n), maximising Σ R − λ·steps (Lemma 4.6).
    Exact,
    /// Maximise the log-score k ln p + m ln c first, then Σ R − λ·steps (Alg. 1 line 7).
    Soft,
}

/// `tp2p plan SYSTEM.json --wfa TASK.wfa`.
#[derive(Debug, Clone, Args)]
pub struct PlanArgs {
    /// Transition system as a JSON graph (states, initial, edges; see docs/plan.md).
    #[arg(
        value_name = "SYSTEM.json",
        required_unless_present = "warehouse",
        conflicts_with = "warehouse"
    )]
    pub system: Option<PathBuf>,
    /// Plan on the built-in warehouse instead: `fixed` or a layout seed.
    #[arg(long, value_name = "fixed|SEED")]
    pub warehouse: Option<crate::plan::report::WarehouseLayout>,
    /// Task file (from tp2p compile).
    #[arg(long, value_name = "TASK.wfa")]
    pub wfa: PathBuf,
    /// Objective.
    #[arg(long, value_enum, default_value_t = PlanObjective::Exact)]
    pub objective: PlanObjective,
    /// Cost λ of one step; every reward must be ≤ λ [default: max(0, largest reward)].
    #[arg(long, value_name = "L", allow_negative_numbers = true)]
    pub step_cost: Option<f64>,
    /// Give up (exit 1) after expanding this many product states.
    #[arg(long, value_name = "N", default_value_t = crate::plan::PlanConfig::DEFAULT_MAX_EXPANDED)]
    pub max_expanded: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The simulated human of `tp2p demo` (B-Pref's teachers; see docs/rollouts.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HumanPreset {
    /// Always prefers the behaviour that did more of the true task; ties when equal.
    Oracle,
    /// Bradley–Terry answers with temperature 1.
    Noisy,
    /// The oracle with 10 % of answers flipped.
    Mistake,
    /// The oracle, skipping pairs where neither did anything of the task.
    Skip,
    /// The oracle, answering "equal" when the two differ by at most one sub-task.
    Equal,
}

/// `tp2p demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Run the paper's Example 2 (sigma_max = pickup_box open_door) instead of the warehouse.
    #[arg(long)]
    pub paper: bool,
    /// Folder for rollouts.jsonl, prefs.jsonl, task.wfa, task.dot and task.svg.
    #[arg(long, value_name = "DIR", default_value = "tp2p-demo")]
    pub out: PathBuf,
    /// Seed of the layout, the rollouts and the simulated answers.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Repeat over N seeds (from --seed) and report how often sigma_max is the true task;
    /// writes no files.
    #[arg(long, value_name = "N")]
    pub seeds: Option<u64>,
    /// Questions asked of the simulated human (the paper's budget is 15).
    #[arg(long, value_name = "N", default_value_t = crate::pipeline::PAPER_JUDGMENTS)]
    pub judgments: usize,
    /// Candidate rollouts.
    #[arg(long, value_name = "N", default_value_t = crate::pipeline::rollouts::RolloutConfig::default().count)]
    pub rollouts: usize,
    /// The simulated human.
    #[arg(long, value_enum, default_value_t = HumanPreset::Oracle)]
    pub human: HumanPreset,
    /// Use the built-in layout instead of the one drawn from the seed.
    #[arg(long)]
    pub fixed: bool,
    /// Print JSON instead of a report (no progress bars).
    #[arg(long)]
    pub json: bool,
    /// The stochastic branch: moves slip with probability P, so the robot learns (PPO on the
    /// product with the WFA, 400k frames) instead of planning; sigma_max over room events too.
    #[arg(long, value_name = "P")]
    pub slip: Option<f64>,
}

impl Cli {
    /// Runs the parsed command, printing results to `out` and warnings to `err`.
    ///
    /// # Errors
    /// The command's [`HostError`]; [`HostError::exit`] gives the exit code.
    pub fn run(&self, out: &mut dyn Write, err: &mut dyn Write) -> Result<(), HostError> {
        match &self.command {
            Command::Infer(a) => infer_cmd(a, out, err),
            Command::Compile(a) => compile_cmd(a, out, err),
            Command::Inspect(a) => inspect_cmd(a, out),
            Command::Score(a) => score_cmd(a, out),
            Command::Dot(a) => dot_cmd(a, out),
            Command::Plan(a) => crate::plan::report::plan_cmd(
                a.system.as_deref(),
                a.warehouse,
                &a.wfa,
                &crate::plan::report::PlanOptions {
                    objective: match a.objective {
                        PlanObjective::Exact => crate::plan::Objective::Exact,
                        PlanObjective::Soft => crate::plan::Objective::Soft,
                    },
                    step_cost: a.step_cost,
                    max_expanded: a.max_expanded,
                },
                a.json,
                out,
            ),
            Command::Demo(a) => demo_cmd(a, out),
            Command::Monitor(a) => crate::ipc_cmd::monitor_cmd(a, err),
            Command::Emit(a) => crate::ipc_cmd::emit_cmd(a, out, err),
            Command::Watch(a) => crate::ipc_cmd::watch_cmd(a, out, err),
            Command::Train(a) => crate::learn_cmd::train_cmd(a, out),
            Command::Study(a) => crate::learn_cmd::study_cmd(a, out, err),
        }
    }
}

fn print(out: &mut dyn Write, text: &dyn std::fmt::Display) -> Result<(), HostError> {
    write!(out, "{text}").map_err(HostError::Output)
}

/// Prints `value` as JSON with `--json`, else as its human table.
fn emit(
    out: &mut dyn Write,
    json: bool,
    value: &(impl Serialize + std::fmt::Display),
) -> Result<(), HostError> {
    if json {
        print_json(out, value)
    } else {
        print(out, value)
    }
}

fn print_json(out: &mut dyn Write, value: &impl Serialize) -> Result<(), HostError> {
    let s = serde_json::to_string_pretty(value).map_err(HostError::Json)?;
    writeln!(out, "{s}").map_err(HostError::Output)
}

/// `tp2p infer PREFS`: reads the dataset, fits Bradley–Terry and prints the ranking with its
/// uncertainty.
///
/// # Errors
/// Dataset errors, invalid parameters, [`HostError::NoMle`].
pub fn infer_cmd(
    args: &InferArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), HostError> {
    let params = args.fit.params()?;
    let dataset = args.dataset.read(&args.prefs)?;
    report_skipped(&dataset, err)?;
    let mut report = infer::infer_dataset(&dataset, &params, &bt::SummaryOptions::default())?;
    report.rows = args.top;
    emit(out, args.json, &report)
}

/// Infers `sigma_max` from a dataset and compiles it; every event name of the dataset, and then
/// `extra`, goes into the vocabulary, so the monitor recognises off-task events too.
///
/// # Errors
/// As [`infer_cmd`], and [`HostError::EmptySigmaMax`] when the top word is empty.
pub fn compile_from_prefs(
    prefs: &Path,
    dataset: &DatasetArgs,
    fit: &FitArgs,
    params: Params,
    extra: &[String],
    err: &mut dyn Write,
) -> Result<Compiled, HostError> {
    let fit_params = fit.params()?;
    let data = dataset.read(prefs)?;
    report_skipped(&data, err)?;
    let report = infer::infer_dataset(&data, &fit_params, &bt::SummaryOptions::default())?;
    let task = infer::compile_sigma_max(&data, &report, params, extra)?;
    let p_best = report
        .summary
        .top
        .p_best
        .map_or_else(String::new, |p| format!(" (P(best) = {p:.2})"));
    writeln!(
        err,
        "sigma_max from {}: {}{p_best}",
        data.source(),
        infer::word_text(&report.sigma_max)
    )
    .map_err(HostError::Output)?;
    for w in &report.warnings {
        writeln!(err, "warning: {w}").map_err(HostError::Output)?;
    }
    Ok(task)
}

/// `tp2p compile`: builds the task, warns if firmware would refuse it, writes it atomically.
///
/// # Errors
/// Bad parameters or sequence, dataset errors, write errors.
pub fn compile_cmd(
    args: &CompileArgs,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), HostError> {
    let inputs: Vec<&Path> = args.prefs.iter().map(PathBuf::as_path).collect();
    export::check_not_input(&args.output, &inputs)?;
    let params = export::params(args.weights.progress, args.weights.stationary)?;
    let extra = match &args.events {
        Some(list) => export::parse_names(list, "--events list")?,
        None => Vec::new(),
    };
    let task = match (&args.sequence, &args.prefs) {
        (Some(seq), _) => export::compile_sequence(&export::parse_sequence(seq)?, &extra, params)?,
        (None, Some(prefs)) => {
            compile_from_prefs(prefs, &args.dataset, &args.fit, params, &extra, err)?
        }
        // clap requires one of the two.
        (None, None) => return Err(HostError::EmptySequence),
    };
    if let Some(w) = task.capacity_warning() {
        writeln!(err, "warning: {w}").map_err(HostError::Output)?;
    }
    let size = export::write_task(&args.output, &task, &inputs)?;
    let summary = task.summary(Some(&args.output), size);
    if args.json {
        return print_json(out, &summary);
    }
    let names: Vec<&str> = summary.sigma_max.iter().map(|e| e.name.as_str()).collect();
    writeln!(
        out,
        "wrote {} ({size} bytes): sigma_max = {} ({} events, {} states), p = {}, c = {}, max score {}",
        args.output.display(),
        names.join(" → "),
        summary.n_events,
        summary.n_states,
        summary.progress,
        summary.stationary,
        summary.max_score
    )
    .map_err(HostError::Output)
}

/// `tp2p inspect`.
///
/// # Errors
/// [`HostError::Read`] or [`HostError::Load`] (exit 2).
pub fn inspect_cmd(args: &InspectArgs, out: &mut dyn Write) -> Result<(), HostError> {
    let summary = export::inspect(&args.task)?;
    emit(out, args.json, &summary)
}

/// `tp2p score`.
///
/// # Errors
/// As [`inspect_cmd`], and [`HostError::UnknownEvent`] (exit 2).
pub fn score_cmd(args: &ScoreArgs, out: &mut dyn Write) -> Result<(), HostError> {
    let loaded = export::read_task(&args.task)?;
    let mut report = export::score(&loaded.task, &args.events)?;
    report.path = Some(args.task.display().to_string());
    emit(out, args.json, &report)
}

/// `tp2p dot`.
///
/// # Errors
/// As [`inspect_cmd`], and write errors with `-o`.
pub fn dot_cmd(args: &DotArgs, out: &mut dyn Write) -> Result<(), HostError> {
    let loaded = export::read_task(&args.task)?;
    let text = export::dot(&loaded.task);
    match &args.output {
        Some(path) => export::write_atomic(path, text.as_bytes(), &[args.task.as_path()]),
        None => print(out, &text),
    }
}

/// `tp2p demo`.
///
/// # Errors
/// Write errors in `--out`, output errors.
pub fn demo_cmd(args: &DemoArgs, out: &mut dyn Write) -> Result<(), HostError> {
    use crate::pipeline::human::Preset;
    if args.paper {
        let report = export::demo()?;
        return emit(out, args.json, &report);
    }
    if let Some(slip) = args.slip {
        return crate::learn_cmd::demo_slip(slip, args.seed, args.json, out);
    }
    let options = crate::demo::DemoOptions {
        out: args.out.clone(),
        seed: args.seed,
        seeds: args.seeds,
        judgments: args.judgments,
        rollouts: args.rollouts,
        human: match args.human {
            HumanPreset::Oracle => Preset::Oracle,
            HumanPreset::Noisy => Preset::Noisy,
            HumanPreset::Mistake => Preset::Mistake,
            HumanPreset::Skip => Preset::Skip,
            HumanPreset::Equal => Preset::Equal,
        },
        fixed: args.fixed,
        progress: !args.json,
    };
    match args.seeds {
        Some(n) => emit(out, args.json, &crate::demo::seeds(&options, n)?),
        None => emit(out, args.json, &crate::demo::single(&options)?),
    }
}
