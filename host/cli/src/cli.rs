//! The `tp2p` command line: clap definitions, and [`Cli::run`], which hands each subcommand to
//! its function. Human output is a table; `--json` output is stable and documented in
//! `docs/cli.md`.

// Doc comments on the clap types are the `--help` text, where backticks would show literally.
#![allow(clippy::doc_markdown)]

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::str::FromStr;

use clap::{Args, Parser, Subcommand};
use tp2p_bt::{FitParams, Method, Model};
use tp2p_label::Strategy;
use tp2p_monitor::{Params, UnknownEvent};
use tp2p_plan::{Objective, PlanConfig};
use tp2p_prefs::{Format, GoldPolicy};
use tp2p_warehouse::LayoutChoice;

use crate::{commands, demo, ipc_cmd, label_cmd, learn_cmd, plan_cmd};
use tp2p_label::simulated::Preset;
use tp2p_pipeline::PAPER_JUDGMENTS;
use tp2p_pipeline::rollouts::RolloutConfig;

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
    /// Run Algorithm 1 on the warehouse with a simulated human, writing its files to --out (or
    /// --paper: Example 2).
    Demo(DemoArgs),
    /// Run a task's monitor as a daemon: events in, progress out, over iceoryx2.
    Monitor(ipc_cmd::MonitorArgs),
    /// Send events (by name) to a running monitor.
    Emit(ipc_cmd::EmitArgs),
    /// Show a running monitor's progress live.
    Watch(ipc_cmd::WatchArgs),
    /// Bridge a task's events and progress to Zenoh (other hosts), with explicit endpoints.
    #[cfg(feature = "zenoh")]
    Bridge(crate::bridge_cmd::BridgeArgs),
    /// Judge pairs of rollouts in a browser, a terminal (--tty) or simulated (--simulate).
    ///
    /// Each answer is a line of the preference dataset --out, synced before the next pair;
    /// undo appends a retraction; a restart resumes.
    Label(LabelArgs),
    /// Compare the pair-selection strategies of label with simulated humans.
    LabelStudy(LabelStudyArgs),
    /// Learn the warehouse with a slipping robot on the product with the WFA (PPO or Q).
    Train(learn_cmd::TrainArgs),
    /// Train arms × seeds on all cores; write study.csv, study.json and a figure (Fig. 4).
    Study(learn_cmd::StudyArgs),
}

/// How to read a preference dataset.
#[derive(Debug, Clone, Args)]
pub struct DatasetArgs {
    /// Dataset format [default: from the file extension].
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Skip invalid records (reported on stderr) instead of failing on the first one.
    #[arg(long)]
    pub skip_invalid: bool,
}

/// How to fit Bradley–Terry.
#[derive(Debug, Clone, Args)]
pub struct FitArgs {
    /// Model: bt (every answer counts the same) or crowd-bt (one reliability per annotator,
    /// fitted jointly; map only).
    #[arg(long, value_enum, ignore_case = true, default_value_t = Model::Bt)]
    pub model: Model,
    /// Estimator (case-insensitive, as `tp2p.infer(method=...)`).
    #[arg(long, value_enum, ignore_case = true, default_value_t = Method::Map)]
    pub method: Method,
    /// Prior strength: map penalises alpha·Σθ² (θ ~ N(0, 1/(2·alpha))); mm adds alpha
    /// pseudo-wins as choix.mm_pairwise does. 0 asks for the plain MLE, refused when it does
    /// not exist.
    #[arg(long, value_name = "A", default_value_t = FitParams::default().alpha, allow_negative_numbers = true)]
    pub alpha: f64,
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
    #[command(flatten)]
    #[allow(missing_docs)]
    pub gold: GoldArgs,
    /// Rows of the ranking table [default: all].
    #[arg(long, value_name = "N")]
    pub top: Option<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Gold questions for `tp2p infer`: score the annotators, and screen them.
#[derive(Debug, Clone, Args)]
pub struct GoldArgs {
    /// Gold questions (a preference dataset of known answers, e.g. an expert's own
    /// judgments): each annotator's accuracy on them is reported.
    #[arg(long, value_name = "FILE")]
    pub gold: Option<PathBuf>,
    /// Drop or down-weight (--gold-policy) annotators whose gold accuracy is below ACC
    /// (0 to 1); annotators without gold answers are kept.
    #[arg(
        long,
        value_name = "ACC",
        requires = "gold",
        allow_negative_numbers = true
    )]
    pub gold_min: Option<f64>,
    /// What happens below --gold-min: drop their judgments, or weight them by
    /// max(0, 2·accuracy − 1).
    #[arg(long, value_enum, ignore_case = true, default_value_t = GoldPolicy::Drop, requires = "gold_min")]
    pub gold_policy: GoldPolicy,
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
    /// A name outside the task's vocabulary: off-task (a deviation, the score falls by c),
    /// ignore (ε) or error.
    #[arg(long, value_enum, value_name = "RULE", default_value_t = UnknownEvent::OffTask)]
    pub unknown: UnknownEvent,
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
    pub warehouse: Option<WarehouseArg>,
    /// Task file (from tp2p compile).
    #[arg(long, value_name = "TASK.wfa")]
    pub wfa: PathBuf,
    /// Objective.
    #[arg(long, value_enum, default_value_t = Objective::Exact)]
    pub objective: Objective,
    /// Cost λ of one step; every reward must be ≤ λ [default: max(0, largest reward)].
    #[arg(long, value_name = "L", allow_negative_numbers = true)]
    pub step_cost: Option<f64>,
    /// Give up (exit 1) after expanding this many product states.
    #[arg(long, value_name = "N", default_value_t = PlanConfig::DEFAULT_MAX_EXPANDED)]
    pub max_expanded: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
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
    #[arg(long, value_name = "N", default_value_t = PAPER_JUDGMENTS)]
    pub judgments: usize,
    /// Candidate rollouts.
    #[arg(long, value_name = "N", default_value_t = RolloutConfig::default().count)]
    pub rollouts: usize,
    /// The simulated human.
    #[arg(long, value_enum, default_value_t = Preset::Oracle)]
    pub human: Preset,
    /// Pair selection, as in tp2p label (auto may stop before --judgments).
    #[arg(long, value_enum, default_value_t = Strategy::Random)]
    pub strategy: Strategy,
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

/// `tp2p label ROLLOUTS --out PREFS`.
#[derive(Debug, Clone, Args)]
pub struct LabelArgs {
    /// The candidate behaviours (tp2p-rollout/1, e.g. tp2p demo's rollouts.jsonl).
    #[arg(value_name = "ROLLOUTS")]
    pub rollouts: PathBuf,
    /// The answer file (preference dataset, JSON Lines); resumed if it exists.
    #[arg(long, value_name = "PREFS")]
    pub out: PathBuf,
    /// Pair selection.
    #[arg(long, value_enum, default_value_t = Strategy::Auto)]
    pub strategy: Strategy,
    /// Questions at most.
    #[arg(long, value_name = "N", default_value_t = 15)]
    pub budget: usize,
    /// auto stops when the sigma_max candidate's P(best) reaches this.
    #[arg(long, value_name = "P", default_value_t = 0.9)]
    pub stop_at: f64,
    /// Seed of pair choice and sides (and of the simulated answers).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Who answers (written with every answer; the page can change it).
    #[arg(long, value_name = "NAME", default_value = "person")]
    pub annotator: String,
    /// Listen on this address instead of 127.0.0.1 (prints a warning).
    #[arg(long, value_name = "ADDR")]
    pub listen: Option<SocketAddr>,
    /// Port on 127.0.0.1 (0: a free one).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Seconds a question stays reserved for the tab that got it.
    #[arg(long, value_name = "S", default_value_t = 120.0)]
    pub lease_s: f64,
    /// Label in this terminal instead of a browser.
    #[arg(long, conflicts_with = "simulate")]
    pub tty: bool,
    /// Answer with a simulated human (the demo's presets) through the same session code.
    #[arg(long, value_enum, value_name = "PRESET")]
    pub simulate: Option<Preset>,
    /// Gold questions (a preference dataset of known answers): mixed into every annotator's
    /// questions, and each annotator's accuracy on them reported (summary, operator page).
    #[arg(long, value_name = "FILE")]
    pub gold: Option<PathBuf>,
    /// Share of the questions that are gold ones, in (0, 1].
    #[arg(
        long,
        value_name = "R",
        default_value_t = 0.1,
        requires = "gold",
        allow_negative_numbers = true
    )]
    pub gold_rate: f64,
}

/// `tp2p label-study`.
#[derive(Debug, Clone, Args)]
pub struct LabelStudyArgs {
    /// Study the candidates of this rollouts file (tp2p-rollout/2, every rollout with
    /// hidden.return) instead of the warehouse's: --seeds sessions on it, the truth is the word
    /// with the highest hidden return.
    #[arg(long, value_name = "ROLLOUTS")]
    pub rollouts: Option<PathBuf>,
    /// Warehouse layouts (trials), from seed 0; with --rollouts, sessions on the file.
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub seeds: u64,
    /// Synthetic problems per size.
    #[arg(long, value_name = "N", default_value_t = 500)]
    pub synthetic: u64,
    /// Synthetic sizes (words).
    #[arg(long, value_delimiter = ',', default_value = "8,20")]
    pub sizes: Vec<usize>,
    /// Simulated humans on the warehouse.
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "oracle,mistake,noisy"
    )]
    pub humans: Vec<Preset>,
    /// Strategies.
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "random,top2,infogain,thompson,auto"
    )]
    pub strategies: Vec<Strategy>,
    /// Budgets reported.
    #[arg(long, value_delimiter = ',', default_value = "3,5,8,10,15,20,30")]
    pub budgets: Vec<usize>,
    /// The P(best) threshold of auto.
    #[arg(long, value_name = "P", default_value_t = 0.9)]
    pub stop_at: f64,
    /// Study a crowd instead: for each share S given, the backwards annotator answers S of the
    /// questions and an oracle, a noisy, a mistaken and a random annotator share the rest;
    /// sigma_max is ranked with bt and with crowd-bt (the humans and synthetic rows are not
    /// run).
    #[arg(long, value_name = "S,S", value_delimiter = ',')]
    pub crowd: Vec<f64>,
    /// With --crowd: mix gold questions (an expert's pairs from the hidden returns) into the
    /// questions at this rate, and rank a third way: bt after dropping the annotators whose
    /// gold accuracy is below --gold-min.
    #[arg(
        long,
        value_name = "R",
        requires = "crowd",
        allow_negative_numbers = true
    )]
    pub gold_rate: Option<f64>,
    /// The gold screen's minimum accuracy (with --gold-rate).
    #[arg(
        long,
        value_name = "ACC",
        default_value_t = 0.6,
        allow_negative_numbers = true
    )]
    pub gold_min: f64,
    /// Write the plot here (SVG).
    #[arg(long, value_name = "FILE.svg")]
    pub svg: Option<PathBuf>,
    /// Print the rows as JSON instead of the Markdown table.
    #[arg(long)]
    pub json: bool,
}

/// `tp2p plan --warehouse fixed|SEED`: the built-in layout or one drawn from a seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WarehouseArg {
    /// Fixed or seeded.
    pub layout: LayoutChoice,
    /// The seed (0 with the fixed layout).
    pub seed: u64,
}

impl FromStr for WarehouseArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "fixed" {
            return Ok(Self {
                layout: LayoutChoice::Fixed,
                seed: 0,
            });
        }
        s.parse()
            .map(|seed| Self {
                layout: LayoutChoice::Seeded,
                seed,
            })
            .map_err(|_| format!("expected `fixed` or a layout seed (an integer), got {s:?}"))
    }
}

impl Cli {
    /// Runs the parsed command, printing results to `out` and warnings to `err`.
    ///
    /// # Errors
    /// The command's error; [`crate::exit::exit_code`] gives the exit code.
    pub fn run(&self, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<()> {
        match &self.command {
            Command::Infer(a) => commands::infer(a, out, err),
            Command::Compile(a) => commands::compile(a, out, err),
            Command::Inspect(a) => commands::inspect(a, out),
            Command::Score(a) => commands::score(a, out),
            Command::Dot(a) => commands::dot(a, out),
            Command::Plan(a) => plan_cmd::run(a, out),
            Command::Demo(a) => demo::run(a, out),
            Command::Monitor(a) => ipc_cmd::monitor(a, err),
            Command::Emit(a) => ipc_cmd::emit(a, out, err),
            Command::Watch(a) => ipc_cmd::watch(a, out, err),
            #[cfg(feature = "zenoh")]
            Command::Bridge(a) => crate::bridge_cmd::bridge(a, err),
            Command::Label(a) => label_cmd::label(a, out, err),
            Command::LabelStudy(a) => label_cmd::study(a, out, err),
            Command::Train(a) => learn_cmd::train(a, out),
            Command::Study(a) => learn_cmd::study(a, out, err),
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn verify_cli() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
