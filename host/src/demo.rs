//! `tp2p demo`: the whole pipeline on the built-in warehouse dataset, in memory.
//!
//! The warehouse task is the paper's case study: "pick up the key, open the door, go through and
//! close it, drop the key, pick up the box". The built-in dataset (`examples/data/
//! warehouse_prefs.jsonl`, 26 judgments by two annotators, with ties and two noisy answers) is
//! ranked with the default prior, its top word is compiled into a task file, and a few
//! behaviours are stepped through the monitor with the paper's reward shaping (Def. 4.7).

use std::fmt;
use std::io::Cursor;

use serde::Serialize;
use tp2p_monitor::{Params, RewardShaper, ScoreChange};

use crate::bt::{FitParams, SummaryOptions};
use crate::error::HostError;
use crate::export::{self, ScoreReport, TaskSummary};
use crate::infer::{self, InferReport};
use crate::prefs::{Dataset, Format, ReadOptions};

/// The built-in dataset.
pub const WAREHOUSE_PREFS: &str = include_str!("../../examples/data/warehouse_prefs.jsonl");
/// Its name in reports.
pub const WAREHOUSE_SOURCE: &str = "built-in warehouse_prefs.jsonl";
/// Def. 4.7 constants used by the demo: progress bonus and off-task penalty.
pub const DEMO_R_P: f64 = 1.0;
/// See [`DEMO_R_P`].
pub const DEMO_R_C: f64 = 0.1;

/// One behaviour stepped through the monitor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoRun {
    /// What it shows.
    pub note: &'static str,
    /// Score, progress and per-step kinds.
    pub report: ScoreReport,
    /// Sum of the Def. 4.7 shaping terms (`r_p` per advance, `−r_c` per deviation).
    pub shaped_return: f64,
}

/// Everything `tp2p demo` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WarehouseDemo {
    /// The ranking and its uncertainty.
    pub inference: InferReport,
    /// The compiled task.
    pub task: TaskSummary,
    /// Behaviours scored by the monitor.
    pub runs: Vec<DemoRun>,
    /// `r_p`, `r_c` of the shaping.
    pub r_p: f64,
    /// See `r_p`.
    pub r_c: f64,
}

/// Runs the demo.
///
/// # Errors
/// Only on a bug: the inputs are fixed.
pub fn warehouse() -> Result<WarehouseDemo, HostError> {
    let data = Dataset::read(
        Cursor::new(WAREHOUSE_PREFS),
        WAREHOUSE_SOURCE,
        Format::Jsonl,
        &ReadOptions::default(),
    )?;
    let mut inference =
        infer::infer_dataset(&data, &FitParams::default(), &SummaryOptions::default())?;
    inference.rows = Some(5);
    let task = infer::compile_sigma_max(&data, &inference, Params::paper(), &[])?;
    let bytes = task.to_bytes()?;
    let shaper = RewardShaper::paper(DEMO_R_P, DEMO_R_C).map_err(HostError::Shape)?;
    let cases: [(&str, &[&str]); 5] = [
        (
            "the whole task",
            &[
                "pickup_key",
                "open_door",
                "close_door",
                "drop_key",
                "pickup_box",
            ],
        ),
        (
            "a detour to the ball",
            &[
                "pickup_key",
                "pickup_ball",
                "open_door",
                "close_door",
                "drop_key",
                "pickup_box",
            ],
        ),
        (
            "left the door open",
            &["pickup_key", "open_door", "drop_key", "pickup_box"],
        ),
        (
            "level-triggered: key held 3 steps",
            &["pickup_key", "pickup_key", "pickup_key", "open_door"],
        ),
        (
            "same, edge-triggered (ε for repeats)",
            &["pickup_key", "ε", "ε", "open_door"],
        ),
    ];
    let mut runs = Vec::with_capacity(cases.len());
    for (note, events) in cases {
        let tokens: Vec<String> = events.iter().map(|&e| e.to_owned()).collect();
        let report = export::score(&task, &tokens)?;
        // Def. 4.7 looks only at whether the score rose or fell, which the report's log-scores say.
        let mut before = 0.0; // ln f(ε)
        let mut shaped_return = 0.0;
        for step in &report.steps {
            let change = ScoreChange::between(&before, &step.log_score);
            shaped_return += shaper
                .reward_for_change(0.0, change)
                .map_or(0.0, |r| r.shaping);
            before = step.log_score;
        }
        runs.push(DemoRun {
            note,
            report,
            shaped_return,
        });
    }
    Ok(WarehouseDemo {
        inference,
        task: task.summary(None, bytes.len()),
        runs,
        r_p: DEMO_R_P,
        r_c: DEMO_R_C,
    })
}

impl fmt::Display for WarehouseDemo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "== 1. Rank the behaviours people compared (Bradley–Terry, default prior)"
        )?;
        write!(f, "{}", self.inference)?;
        writeln!(f)?;
        writeln!(f, "== 2. Compile sigma_max into a task file (Def. 4.3)")?;
        writeln!(
            f,
            "{} events, {} states, p = {}, c = {}, f(sigma_max) = p^n = {}, {} bytes{}",
            self.task.sigma_len,
            self.task.n_states,
            self.task.progress,
            self.task.stationary,
            self.task.max_score,
            self.task.file_size,
            if self.task.fits_default_capacity {
                " (fits the firmware monitor)"
            } else {
                ""
            }
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "== 3. Monitor behaviours (reward: +{} per advance, −{} per off-task event)",
            self.r_p, self.r_c
        )?;
        writeln!(
            f,
            "{:<38} {:>9} {:>8} {:>7}  events",
            "behaviour", "score", "progress", "shaping"
        )?;
        for r in &self.runs {
            let events: Vec<&str> = r.report.steps.iter().map(|s| s.input.as_str()).collect();
            writeln!(
                f,
                "{:<38} {:>9.5} {:>8} {:>+7.2}  {}",
                r.note,
                r.report.score,
                format!(
                    "{}/{}{}",
                    r.report.progress,
                    r.report.n,
                    if r.report.done { " ✓" } else { "" }
                ),
                r.shaped_return,
                events.join(" ")
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "next: tp2p compile examples/data/warehouse_prefs.jsonl -o warehouse.wfa && tp2p dot warehouse.wfa"
        )
    }
}
