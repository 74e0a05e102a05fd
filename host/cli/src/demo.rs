//! `tp2p demo`: Algorithm 1 end to end on the warehouse, from candidate behaviours and a
//! **simulated** human's judgments to a WFA and a plan executed in the environment
//! ([`tp2p_pipeline`]), with progress bars, a short report and its files in `--out DIR`.
//!
//! `--seeds N` repeats the run over `N` seeds and reports how often `sigma_max` is the true
//! ordered task and how often the plan did the task: the number that has to be high with only
//! 15 answers. `--paper` is the paper's Example 2 ([`tp2p_task::example2`]).

use std::fmt;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use std::io::Write;

use anyhow::Context as _;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use tp2p_prefs::word_text;
use tp2p_task::{TaskSummary, write_atomic};
use tp2p_warehouse::LayoutChoice;
use tp2p_warehouse::record::write_jsonl;

use crate::cli::DemoArgs;
use crate::commands::emit;
use crate::render::Example2Table;
use tp2p_label::simulated::{Preset, SimulatedHuman};
use tp2p_pipeline::rollouts::RolloutConfig;
use tp2p_pipeline::{self as pipeline, Execution, Judgments, PipelineConfig, RunResult, Stage};

/// Settings of `tp2p demo` (the CLI's flags).
#[derive(Debug, Clone, PartialEq)]
pub struct DemoOptions {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Seed of the run (or the first of `--seeds`).
    pub seed: u64,
    /// Repeat over this many seeds and report rates instead of one run.
    pub seeds: Option<u64>,
    /// Questions for the simulated human.
    pub judgments: usize,
    /// Candidate rollouts.
    pub rollouts: usize,
    /// The simulated human.
    pub human: Preset,
    /// Use the built-in layout instead of one drawn from the seed.
    pub fixed: bool,
    /// Show progress bars (on a terminal, without `--json`).
    pub progress: bool,
}

/// `tp2p demo`: the paper's Example 2 with `--paper`, else the warehouse, once or over seeds.
pub(crate) fn run(a: &DemoArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if a.paper {
        let ex = tp2p_task::example2()?;
        return if a.json {
            crate::commands::print_json(out, &ex)
        } else {
            crate::commands::print(out, &Example2Table(&ex))
        };
    }
    if let Some(slip) = a.slip {
        return crate::learn_cmd::demo_slip(slip, a.seed, a.json, out);
    }
    let options = DemoOptions {
        out: a.out.clone(),
        seed: a.seed,
        seeds: a.seeds,
        judgments: a.judgments,
        rollouts: a.rollouts,
        human: a.human,
        fixed: a.fixed,
        progress: !a.json,
    };
    match a.seeds {
        Some(n) => emit(out, a.json, &seeds(&options, n)?),
        None => emit(out, a.json, &single(&options)?),
    }
}

fn config(o: &DemoOptions, seed: u64) -> PipelineConfig {
    PipelineConfig {
        seed,
        layout: if o.fixed {
            LayoutChoice::Fixed
        } else {
            LayoutChoice::Seeded
        },
        rollouts: RolloutConfig {
            count: o.rollouts,
            ..RolloutConfig::default()
        },
        judgments: o.judgments,
        human: SimulatedHuman::preset(o.human),
        ..PipelineConfig::default()
    }
}

fn bar(show: bool, len: u64, what: &str) -> ProgressBar {
    let target = if show && std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let pb = ProgressBar::with_draw_target(Some(len), target);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_prefix(what.to_owned());
    pb.enable_steady_tick(Duration::from_millis(100));
    pb
}

/// The files a single run writes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoFiles {
    /// The folder.
    pub dir: String,
    /// Candidate behaviours (`docs/rollouts.md`).
    pub rollouts: String,
    /// The simulated judgments (prefs JSON Lines; `tp2p infer` reads it).
    pub prefs: String,
    /// The compiled task file (absent if nothing was learned).
    pub task: Option<String>,
    /// Its automaton as Graphviz DOT.
    pub dot: Option<String>,
    /// Its picture, when graphviz's `dot` is installed.
    pub svg: Option<String>,
}

/// What a single `tp2p demo` run prints (`--json` is this struct).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoRun {
    /// The seed.
    pub seed: u64,
    /// `fixed` or `seeded`.
    pub layout: LayoutChoice,
    /// The simulated human's parameters.
    pub human: SimulatedHuman,
    /// Rollouts generated.
    pub rollouts: usize,
    /// Distinct words among them.
    pub distinct_words: usize,
    /// Rollouts that did the true task (hidden ground truth).
    pub rollouts_task_done: usize,
    /// Questions and answers.
    pub judgments: Judgments,
    /// The top of the ranking: (word, score), best first (at most 3).
    pub top: Vec<(Vec<String>, f64)>,
    /// `sigma_max`.
    pub sigma_max: Vec<String>,
    /// P(`sigma_max` is the best).
    pub p_best: Option<f64>,
    /// The true ordered task.
    pub true_task: Vec<String>,
    /// Whether `sigma_max` is it.
    pub correct: bool,
    /// The compiled task.
    pub task: Option<TaskSummary>,
    /// The plan, executed.
    pub execution: Option<Execution>,
    /// Files written.
    pub files: DemoFiles,
    /// Why there is no SVG, if there is none.
    pub svg_note: Option<String>,
}

fn summarise(
    r: &RunResult,
    layout: LayoutChoice,
    human: SimulatedHuman,
    files: DemoFiles,
) -> DemoRun {
    let mut words: Vec<&[String]> = r.rollouts.iter().map(|x| x.word.as_slice()).collect();
    words.sort();
    words.dedup();
    let top = r.inference.as_ref().map_or_else(Vec::new, |inf| {
        inf.summary
            .ranking
            .iter()
            .take(3)
            .filter_map(|&i| {
                let word = inf.words.get(i)?.clone();
                let score = inf.summary.items.iter().find(|x| x.item == i)?.score;
                Some((word, score))
            })
            .collect()
    });
    DemoRun {
        seed: r.seed,
        layout,
        human,
        rollouts: r.rollouts.len(),
        distinct_words: words.len(),
        rollouts_task_done: r.rollouts.iter().filter(|x| x.hidden.task_done).count(),
        judgments: r.judgments.clone(),
        top,
        sigma_max: r.sigma_max.clone(),
        p_best: r.p_best,
        true_task: pipeline::true_word(),
        correct: r.correct,
        task: r
            .task
            .as_ref()
            .and_then(|t| Some(t.summary(None, t.to_bytes().ok()?.len()))),
        execution: r.execution.clone(),
        files,
        svg_note: None,
    }
}

/// Writes the run's files into `dir`; returns their names and, without graphviz, why there is
/// no SVG.
fn write_files(dir: &Path, r: &RunResult) -> anyhow::Result<(DemoFiles, Option<String>)> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot write {}", dir.display()))?;
    let name = |f: &str| dir.join(f).display().to_string();
    let mut buf = Vec::new();
    write_jsonl(&r.rollouts, &mut buf).context("cannot encode the rollouts")?;
    write_atomic(&dir.join("rollouts.jsonl"), &buf, &[])?;
    let mut prefs = Vec::new();
    if let Some(d) = &r.judgments.dataset {
        d.write_jsonl(&mut prefs)
            .context("cannot encode the judgments")?;
    }
    write_atomic(&dir.join("prefs.jsonl"), &prefs, &[])?;
    let mut files = DemoFiles {
        dir: dir.display().to_string(),
        rollouts: name("rollouts.jsonl"),
        prefs: name("prefs.jsonl"),
        task: None,
        dot: None,
        svg: None,
    };
    let mut note = None;
    if let Some(task) = &r.task {
        task.write(&dir.join("task.wfa"), &[])?;
        let dot_path = dir.join("task.dot");
        write_atomic(&dot_path, tp2p_task::dot(task).as_bytes(), &[])?;
        files.task = Some(name("task.wfa"));
        files.dot = Some(name("task.dot"));
        let svg_path = dir.join("task.svg");
        match render_svg(&dot_path, &svg_path) {
            Ok(()) => files.svg = Some(name("task.svg")),
            Err(why) => note = Some(why),
        }
    }
    Ok((files, note))
}

/// Renders the DOT file with graphviz: `Ok(())`, or why there is no SVG.
fn render_svg(dot_path: &Path, svg_path: &Path) -> Result<(), String> {
    let how = format!(
        "render with: dot -Tsvg {} -o {}",
        dot_path.display(),
        svg_path.display()
    );
    match std::process::Command::new("dot")
        .arg("-Tsvg")
        .arg(dot_path)
        .arg("-o")
        .arg(svg_path)
        .output()
    {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!(
            "graphviz's dot failed ({}); {how}",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Err(_) => Err(format!("graphviz is not installed; {how}")),
    }
}

/// One run: generate, judge, infer, plan, execute; write the files; return the report.
///
/// # Errors
/// Write errors in `--out`, and the pipeline's errors (bugs).
pub fn single(o: &DemoOptions) -> anyhow::Result<DemoRun> {
    let cfg = config(o, o.seed);
    let pb = bar(o.progress, o.rollouts as u64 + 3, "demo");
    pb.set_message("candidate rollouts (planner + random-walk noise)");
    let result = pipeline::run(&cfg, |stage| match stage {
        Stage::Rollout(..) | Stage::Planned => pb.inc(1),
        Stage::Judged => {
            pb.inc(1);
            pb.set_message("Bradley–Terry, sigma_max, WFA");
        }
        Stage::Inferred => {
            pb.inc(1);
            pb.set_message("planning on the product");
        }
    })?;
    pb.finish_and_clear();
    let (files, note) = write_files(&o.out, &result)?;
    let mut run = summarise(&result, cfg.layout, cfg.human, files);
    run.svg_note = note;
    Ok(run)
}

/// What `tp2p demo --seeds N` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoSeeds {
    /// First seed.
    pub first_seed: u64,
    /// Runs.
    pub runs: u64,
    /// Questions per run.
    pub judgments: usize,
    /// Rollouts per run.
    pub rollouts: usize,
    /// The simulated human.
    pub human: SimulatedHuman,
    /// `fixed` or `seeded`.
    pub layout: LayoutChoice,
    /// Runs whose `sigma_max` is the true task.
    pub correct: u64,
    /// Runs whose plan did the task in the environment.
    pub success: u64,
    /// Mean P(best) over the runs that learned a task.
    pub mean_p_best: Option<f64>,
    /// Seeds where `sigma_max` was wrong.
    pub wrong_seeds: Vec<u64>,
}

/// Runs `o.seeds` seeds.
///
/// # Errors
/// The pipeline's errors (bugs).
pub fn seeds(o: &DemoOptions, n: u64) -> anyhow::Result<DemoSeeds> {
    let pb = bar(o.progress, n, "seeds");
    let mut out = DemoSeeds {
        first_seed: o.seed,
        runs: n,
        judgments: o.judgments,
        rollouts: o.rollouts,
        human: SimulatedHuman::preset(o.human),
        layout: config(o, o.seed).layout,
        correct: 0,
        success: 0,
        mean_p_best: None,
        wrong_seeds: Vec::new(),
    };
    let (mut p_sum, mut p_n) = (0.0, 0u32);
    for seed in o.seed..o.seed.saturating_add(n) {
        let r = pipeline::run(&config(o, seed), |_| {})?;
        out.correct += u64::from(r.correct);
        if !r.correct {
            out.wrong_seeds.push(seed);
        }
        out.success += u64::from(r.execution.as_ref().is_some_and(|e| e.success));
        if let Some(p) = r.p_best {
            p_sum += p;
            p_n += 1;
        }
        pb.inc(1);
        pb.set_message(format!("sigma_max right {}/{}", out.correct, pb.position()));
    }
    pb.finish_and_clear();
    out.mean_p_best = (p_n > 0).then(|| p_sum / f64::from(p_n));
    Ok(out)
}

fn frac(k: u64, n: u64) -> f64 {
    if n == 0 { 0.0 } else { k as f64 / n as f64 }
}

impl fmt::Display for DemoSeeds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "== tp2p demo over {} seeds ({}..{}): {} rollouts and {} questions to a simulated {} \
             human per run, {} layouts",
            self.runs,
            self.first_seed,
            self.first_seed.saturating_add(self.runs).saturating_sub(1),
            self.rollouts,
            self.judgments,
            self.human.preset.name(),
            self.layout.name()
        )?;
        writeln!(
            f,
            "sigma_max is the true task:            {:>4}/{} = {:.2}",
            self.correct,
            self.runs,
            frac(self.correct, self.runs)
        )?;
        writeln!(
            f,
            "the plan did the task in the env:      {:>4}/{} = {:.2}",
            self.success,
            self.runs,
            frac(self.success, self.runs)
        )?;
        if let Some(p) = self.mean_p_best {
            writeln!(f, "mean P(best) of sigma_max:             {p:.3}")?;
        }
        if !self.wrong_seeds.is_empty() {
            let shown: Vec<String> = self
                .wrong_seeds
                .iter()
                .take(10)
                .map(u64::to_string)
                .collect();
            writeln!(
                f,
                "seeds with a wrong sigma_max: {}{} (inspect one with tp2p demo --seed S)",
                shown.join(", "),
                if self.wrong_seeds.len() > 10 {
                    ", …"
                } else {
                    ""
                }
            )?;
        }
        Ok(())
    }
}

impl fmt::Display for DemoRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "== tp2p demo: Algorithm 1 on the warehouse (seed {}, {} layout, simulated human: {})",
            self.seed,
            self.layout.name(),
            self.human.preset.name()
        )?;
        writeln!(
            f,
            "true task (hidden from the pipeline): {}",
            self.true_task.join(" ")
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "1. candidate behaviours: {} rollouts, {} distinct words, {} do the true task → {}",
            self.rollouts, self.distinct_words, self.rollouts_task_done, self.files.rollouts
        )?;
        let j = &self.judgments;
        writeln!(
            f,
            "2. simulated judgments: {} asked, {} preferences, {} ties, {} skipped → {}",
            j.asked, j.preferred, j.ties, j.skipped, self.files.prefs
        )?;
        if self.top.is_empty() {
            writeln!(f, "3. Bradley–Terry: no answers, nothing to rank")?;
            return writeln!(f, "4. no task learned");
        }
        self.fmt_learned(f)?;
        if let Some(e) = &self.execution {
            fmt_execution(f, e)?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "next: tp2p infer {}   ·   tp2p demo --seeds 100 (how often 15 answers suffice)",
            self.files.prefs
        )
    }
}

impl DemoRun {
    /// Steps 3 and 4: the ranking, `sigma_max` and its WFA.
    fn fmt_learned(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "3. Bradley–Terry ranking (top {}):", self.top.len())?;
        for (i, (w, s)) in self.top.iter().enumerate() {
            writeln!(f, "   {}. {:>7.3}  {}", i + 1, s, word_text(w))?;
        }
        let p = self
            .p_best
            .map_or_else(|| "-".to_owned(), |p| format!("{p:.2}"));
        writeln!(
            f,
            "   sigma_max = {}  (P(best) = {p}; {})",
            word_text(&self.sigma_max),
            if self.correct {
                "the true task ✓"
            } else {
                "not the true task ✗"
            }
        )?;
        match (&self.task, &self.files.task) {
            (Some(t), Some(path)) => {
                writeln!(
                    f,
                    "4. accepting WFA: {} events, {} states, p = {}, c = {}, {} bytes → {}",
                    t.sigma_len, t.n_states, t.progress, t.stationary, t.file_size, path
                )?;
                match (&self.files.svg, &self.svg_note) {
                    (Some(svg), _) => writeln!(f, "   picture: {svg}")?,
                    (None, Some(note)) => writeln!(f, "   picture: {note}")?,
                    (None, None) => {}
                }
            }
            _ => writeln!(
                f,
                "4. no task learned (the simulated human gave no answers)"
            )?,
        }
        Ok(())
    }
}

/// Steps 5 and 6: the plan and its run in the environment.
fn fmt_execution(f: &mut fmt::Formatter<'_>, e: &Execution) -> fmt::Result {
    writeln!(
        f,
        "5. plan on the product ({}): {} actions, {} product states expanded",
        e.objective.name(),
        e.actions.len(),
        e.expanded
    )?;
    writeln!(f, "   events: {}", word_text(&e.word))?;
    writeln!(
        f,
        "6. executed in the environment: {} (ground-truth stage {}/6, Minigrid return {:.3})",
        if e.success {
            "task done ✓"
        } else {
            "task not done ✗"
        },
        e.stage,
        e.env_return
    )
}
