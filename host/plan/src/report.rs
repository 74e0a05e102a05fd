//! A plan as a report by name: its steps, the product states it visits, its score and the
//! system events the task does not know (`tp2p plan`'s table and `--json`, `docs/plan.md`).
//! A report is built by planning ([`plan`], Lemma 4.6 or the soft objective of Alg. 1 line 7)
//! for a compiled task on any system that can name its states and actions ([`Names`]).

use std::fmt;

use serde::Serialize;
use tp2p_monitor::StepKind;
use tp2p_task::Compiled;
use tp2p_warehouse::Action;

use crate::graph::GraphSystem;
use crate::warehouse::{PlanState, WarehouseSystem, describe};
use crate::{
    EventMap, Objective, Plan, PlanConfig, PlanError, PlanOutcome, TransitionSystem, plan,
};

/// One step of a reported plan, by name.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportStep {
    /// Action name.
    pub action: String,
    /// State before.
    pub from: String,
    /// State after.
    pub to: String,
    /// Event name, `None` for ε.
    pub event: Option<String>,
    /// What it did to the monitor.
    pub kind: StepKind,
    /// Progress after the step.
    pub progress: u16,
    /// Reward.
    pub reward: f64,
}

/// A product state `(s, k)` by name.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProductState {
    /// System state.
    pub state: String,
    /// WFA progress `k`.
    pub progress: u16,
}

/// Whether a plan was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanStatus {
    /// The report holds an optimal plan.
    Found,
    /// No run of the system satisfies the objective.
    Unreachable,
}

/// What `tp2p plan` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanReport {
    /// Whether a plan was found.
    pub status: PlanStatus,
    /// The system file.
    pub system: String,
    /// The task file.
    pub task: String,
    /// `sigma_max`, by name.
    pub sigma_max: Vec<String>,
    /// The objective.
    pub objective: Objective,
    /// `λ`, the step cost.
    pub step_cost: f64,
    /// The steps (empty when unreachable).
    pub steps: Vec<ReportStep>,
    /// Product states visited (initial first).
    pub states: Vec<ProductState>,
    /// `Σ R`.
    pub total_reward: f64,
    /// `Σ (λ − R)`.
    pub cost: f64,
    /// Final progress.
    pub progress: u16,
    /// `|sigma_max|`.
    pub n: u16,
    /// Off-task events.
    pub deviations: u64,
    /// `f(w)` of the plan's word.
    pub score: f64,
    /// `ln f(w)`.
    pub log_score: f64,
    /// `f(sigma_max) = pⁿ`.
    pub max_score: f64,
    /// Whether all of `sigma_max` is done.
    pub done: bool,
    /// Whether the word is exactly `sigma_max`.
    pub exact: bool,
    /// Product states expanded.
    pub expanded: usize,
    /// System events the task does not know (treated as off-task).
    pub unknown_events: Vec<String>,
}

/// How a report names a system's states, actions and events.
pub trait Names: TransitionSystem {
    /// A state, by name.
    fn state_text(&self, s: &Self::State) -> String;
    /// An action, by name.
    fn action_text(&self, a: Self::Action) -> String;
    /// An event, by name (`?` for an index outside [`TransitionSystem::events`]).
    fn event_text(&self, e: usize) -> String {
        self.events()
            .get(e)
            .map_or_else(|| "?".to_owned(), |n| (*n).to_owned())
    }
}

impl Names for GraphSystem {
    fn state_text(&self, s: &usize) -> String {
        self.state_name(*s).to_owned()
    }
    fn action_text(&self, a: usize) -> String {
        self.action_name(a).to_owned()
    }
}

impl Names for WarehouseSystem<'_> {
    fn state_text(&self, s: &PlanState) -> String {
        describe(s)
    }
    fn action_text(&self, a: Action) -> String {
        a.name().to_owned()
    }
}

impl PlanReport {
    /// Plans for `task` on `system` with `config` (the system named `system_name`, the task
    /// file `task_name`) and reports the run, by name.
    ///
    /// # Errors
    /// [`PlanError`] for a budget overrun or an invalid step cost. An unreachable task is not
    /// an error: the report says so ([`PlanReport::status`]).
    pub fn new<T: Names>(
        system: &T,
        system_name: &str,
        task: &Compiled,
        task_name: &str,
        config: &PlanConfig,
    ) -> Result<Self, PlanError> {
        let names = system.events();
        let events = EventMap::new(&names, |n| task.event(n));
        let outcome = plan(system, task.wfa(), &events, config)?;
        let mut report = Self {
            status: PlanStatus::Unreachable,
            system: system_name.to_owned(),
            task: task_name.to_owned(),
            sigma_max: task
                .sigma_max_names()
                .into_iter()
                .map(str::to_owned)
                .collect(),
            objective: config.objective,
            step_cost: config.step_cost,
            steps: Vec::new(),
            states: Vec::new(),
            total_reward: 0.0,
            cost: 0.0,
            progress: 0,
            n: task.wfa().len(),
            deviations: 0,
            score: 0.0,
            log_score: f64::NEG_INFINITY,
            max_score: task.wfa().max_score(),
            done: false,
            exact: false,
            expanded: 0,
            unknown_events: events.unknown().map(|i| system.event_text(i)).collect(),
        };
        match outcome {
            PlanOutcome::Unreachable { expanded } => report.expanded = expanded,
            PlanOutcome::Found(p) => report.found(system, &p),
        }
        Ok(report)
    }

    /// Fills in the plan `p` of `system`.
    fn found<T: Names>(&mut self, system: &T, p: &Plan<T::State, T::Action>) {
        self.status = PlanStatus::Found;
        let text = |x: Option<&(T::State, u16)>| {
            x.map_or_else(|| "?".to_owned(), |x| system.state_text(&x.0))
        };
        self.steps = p
            .steps
            .iter()
            .zip(p.states.windows(2))
            .map(|(s, w)| ReportStep {
                action: system.action_text(s.action),
                from: text(w.first()),
                to: text(w.get(1)),
                event: s.event.map(|e| system.event_text(e)),
                kind: s.kind,
                progress: s.progress,
                reward: s.reward,
            })
            .collect();
        self.states = p
            .states
            .iter()
            .map(|(s, k)| ProductState {
                state: system.state_text(s),
                progress: *k,
            })
            .collect();
        self.total_reward = p.total_reward;
        self.cost = p.cost;
        self.progress = p.progress;
        self.deviations = p.deviations;
        self.score = p.score;
        self.log_score = p.log_score;
        self.done = p.done();
        self.exact = p.exact();
        self.expanded = p.expanded;
    }
}

impl fmt::Display for PlanReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.fmt_header(f)?;
        if self.status != PlanStatus::Found {
            return writeln!(
                f,
                "unreachable: no run of the system follows sigma_max exactly ({} product \
                 states searched, all reachable ones); --objective soft finds the best-scoring run",
                self.expanded
            );
        }
        if self.steps.is_empty() {
            writeln!(
                f,
                "the best run is the empty one: every reachable event lowers the score"
            )?;
        }
        self.fmt_steps(f)?;
        writeln!(
            f,
            "plan: {} steps, total reward {}, progress {}/{}{}, {} off-task, f = {} (max p^n = {}), \
             {} product states expanded",
            self.steps.len(),
            self.total_reward,
            self.progress,
            self.n,
            if self.exact {
                " (exactly sigma_max)"
            } else {
                ""
            },
            self.deviations,
            self.score,
            self.max_score,
            self.expanded
        )
    }
}

impl PlanReport {
    /// System, task, objective and the unknown-events note.
    fn fmt_header(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "system: {}", self.system)?;
        writeln!(
            f,
            "task:   {} (sigma_max = {})",
            self.task,
            self.sigma_max.join(" ")
        )?;
        match self.objective {
            Objective::Exact => writeln!(
                f,
                "objective: exact — follow sigma_max exactly (f = p^n), maximise Σ R − λ·steps \
                 (λ = {})",
                self.step_cost
            )?,
            Objective::Soft => writeln!(
                f,
                "objective: soft — maximise ln f = k ln p + m ln c, then Σ R − λ·steps (λ = {})",
                self.step_cost
            )?,
        }
        if !self.unknown_events.is_empty() {
            writeln!(
                f,
                "note: events unknown to the task count as off-task: {}",
                self.unknown_events.join(", ")
            )?;
        }
        Ok(())
    }

    /// The table of steps.
    fn fmt_steps(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let moves: Vec<String> = self
            .steps
            .iter()
            .map(|s| format!("{} → {}", s.from, s.to))
            .collect();
        let width = |it: &mut dyn Iterator<Item = usize>, title: &str| {
            it.max().unwrap_or(0).max(title.chars().count())
        };
        let wa = width(
            &mut self.steps.iter().map(|s| s.action.chars().count()),
            "action",
        );
        let wm = width(
            &mut moves.iter().map(|m| m.chars().count()),
            "state → state",
        );
        let we = width(
            &mut self
                .steps
                .iter()
                .map(|s| s.event.as_deref().map_or(1, |e| e.chars().count())),
            "event",
        );
        if !self.steps.is_empty() {
            writeln!(
                f,
                "{:>4}  {:<wa$}  {:<wm$}  {:<we$}  {:<9} {:>8} {:>8}",
                "step", "action", "state → state", "event", "kind", "progress", "reward"
            )?;
        }
        for (i, (s, m)) in self.steps.iter().zip(&moves).enumerate() {
            writeln!(
                f,
                "{:>4}  {:<wa$}  {:<wm$}  {:<we$}  {:<9} {:>8} {:>8}",
                i + 1,
                s.action,
                m,
                s.event.as_deref().unwrap_or("ε"),
                s.kind.name(),
                format!("{}/{}", s.progress, self.n),
                s.reward
            )?;
        }
        Ok(())
    }
}
