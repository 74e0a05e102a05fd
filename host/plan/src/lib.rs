//! # tp2p-plan
//!
//! Planning on the product of a deterministic transition system with the accepting WFA of
//! `sigma_max` (paper Def. 4.5, Lemma 4.6, Alg. 1 lines 5–7): the [`TransitionSystem`] trait,
//! the product step that planners and learners share ([`product_next`]), the search, JSON graph
//! systems ([`graph`]), the warehouse as a system ([`warehouse`]) and a plan reported by name
//! ([`report`]).
//!
//! ```
//! use tp2p_monitor::{AcceptingWfa, Event, Params};
//! use tp2p_plan::graph::GraphSystem;
//! use tp2p_plan::{EventMap, PlanConfig, PlanOutcome, TransitionSystem, plan};
//! let system = GraphSystem::parse(r#"{"states": ["hall", "store"], "initial": "hall", "edges": [
//!     {"from": "hall", "action": "enter", "to": "store", "event": "open_door", "reward": -1},
//!     {"from": "store", "action": "grab", "to": "store", "event": "pickup_box", "reward": -1}]}"#,
//!     "inline")?;
//! // sigma_max = open_door pickup_box over the system's own two events.
//! let wfa = AcceptingWfa::<4>::new(&[Event::new(0), Event::new(1)], 2, Params::paper())?;
//! let names = system.events();
//! let map = EventMap::new(&names, |n| names.iter().position(|&x| x == n).map(|i| Event::new(i as u16)));
//! let PlanOutcome::Found(p) = plan(&system, &wfa, &map, &PlanConfig::default())? else { panic!() };
//! assert!(p.exact() && p.steps.len() == 2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A [`TransitionSystem`] is the robot: states, enabled actions, a deterministic transition,
//! a labeling function `L(s, a, s')` giving at most one event per step (ε otherwise), and a
//! reward `R(s, a, s')`. The **product** (Def. 4.5) pairs a system state `s` with the WFA's
//! progress `k`; an action moves `s` by the system and `k` by the automaton's own product
//! transition, [`AcceptingWfa::next`]. The product is implicit: states are discovered while
//! searching, so systems with millions of states are fine as long as the search is.
//!
//! # What is optimised
//! Every step costs `λ − R(s, a, s')`, where `λ` is the step cost ([`PlanConfig::step_cost`]);
//! [`plan`] refuses a transition with `R > λ` so all costs are non-negative and Dijkstra applies.
//! - [`Objective::Exact`] (Lemma 4.6): among the finite runs whose word (ε removed) is exactly
//!   `sigma_max`, i.e. those with `f(w) = pⁿ`, minimise `Σ(λ − R)` = maximise `Σ R − λ·T`
//!   (`T` = number of steps). With all rewards `≤ 0` (costs) and `λ = 0` this is Lemma 4.6's
//!   "maximise R" exactly; with positive rewards "maximise R" alone can be unbounded (repeat a
//!   rewarding cycle), so `λ ≥ max R` prices time. Product edges whose event would be off-task
//!   are pruned; the run ends on the first arrival at progress `n`.
//! - [`Objective::Soft`] (Alg. 1 line 7, for when `sigma_max` cannot be followed exactly):
//!   lexicographically, first maximise `ln f(w) = k·ln p + m·ln c` (progress `k` at the end, `m`
//!   off-task events), then minimise `Σ(λ − R)`. `ln f` is additive along a run, so it is a
//!   search cost too: `−ln c > 0` per off-task event while running, and `(n − k)·ln p ≥ 0` for
//!   stopping at progress `k` (`ln f` plus the constant `n·ln p`, so every term is non-negative).
//!   When the exact objective has a plan, the soft one returns a plan of the same value.
//!
//! Remaining ties go to the run with fewer steps, then to the earlier action in
//! [`TransitionSystem::actions`] order (the search is deterministic). A run never visits a
//! product state twice (that only adds cost and steps), so exhausting the reachable product
//! without reaching the goal proves there is no plan ([`PlanOutcome::Unreachable`]);
//! [`PlanConfig::max_expanded`] turns a search too large to finish into
//! [`PlanError::Budget`] instead of a hang.
//!
//! The search is a `BinaryHeap` Dijkstra over the states it discovers rather than petgraph's,
//! which needs the graph built first: the product is implicit and usually far larger than the
//! part the search visits.

pub mod graph;
pub mod report;
mod search;
pub mod warehouse;

use std::hash::Hash;

use serde::Serialize;
use tp2p_monitor::{AcceptingWfa, EnvStep, Event, ProductRule, StepKind, UnknownEvent};

/// A deterministic transition system with labels and rewards (the robot of Def. 4.5).
pub trait TransitionSystem {
    /// A state. Hashed once per product state the search discovers.
    type State: Clone + Eq + Hash;
    /// An action.
    type Action: Copy;

    /// The initial state.
    fn initial(&self) -> Self::State;

    /// Appends the actions enabled in `s` to `out` (cleared by the caller), in the order in
    /// which ties are broken.
    fn actions(&self, s: &Self::State, out: &mut Vec<Self::Action>);

    /// The successor of `s` under an enabled action `a`.
    fn transition(&self, s: &Self::State, a: Self::Action) -> Self::State;

    /// The event of the step `s --a--> next`, as an index into [`TransitionSystem::events`],
    /// or `None` for ε.
    fn label(&self, s: &Self::State, a: Self::Action, next: &Self::State) -> Option<usize>;

    /// The reward `R(s, a, next)`.
    fn reward(&self, s: &Self::State, a: Self::Action, next: &Self::State) -> f64;

    /// Names of the events [`TransitionSystem::label`] can return, by index.
    fn events(&self) -> Vec<&str>;
}

/// What [`plan`] optimises; see the [module docs](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// Follow `sigma_max` exactly (`f = pⁿ`), maximising reward (Lemma 4.6).
    #[default]
    Exact,
    /// Maximise the log-score first, then reward (Alg. 1 line 7).
    Soft,
}

impl Objective {
    /// Its name (`exact` or `soft`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::Soft => "soft",
        }
    }
}

/// Search settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanConfig {
    /// The objective. Defaults to [`Objective::Exact`].
    pub objective: Objective,
    /// `λ`, the cost of one step; every reward must be `≤ λ`. Defaults to `0` (rewards are
    /// costs, `R ≤ 0`).
    pub step_cost: f64,
    /// Give up with [`PlanError::Budget`] after expanding this many product states. Defaults
    /// to [`PlanConfig::DEFAULT_MAX_EXPANDED`].
    pub max_expanded: usize,
}

impl PlanConfig {
    /// The default search budget: 4 million product states (a few hundred MB at most).
    pub const DEFAULT_MAX_EXPANDED: usize = 4_000_000;
}

impl Default for PlanConfig {
    fn default() -> Self {
        Self {
            objective: Objective::Exact,
            step_cost: 0.0,
            max_expanded: Self::DEFAULT_MAX_EXPANDED,
        }
    }
}

/// Why [`plan`] could not answer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The budget ran out before the search could finish.
    #[error(
        "the search expanded {expanded} product states without finishing (budget \
         {limit}); the product is too large for this budget"
    )]
    Budget {
        /// Product states expanded.
        expanded: usize,
        /// The budget.
        limit: usize,
    },
    /// A transition's reward exceeds the step cost, so its cost would be negative.
    #[error(
        "a transition has reward {reward} > step cost {step_cost}; the step cost must be at \
         least the largest reward (maximising reward alone is unbounded when a rewarding cycle \
         can be repeated)"
    )]
    RewardAboveStepCost {
        /// The reward found.
        reward: f64,
        /// The step cost.
        step_cost: f64,
    },
    /// The step cost is not a finite number.
    #[error("the step cost must be finite, got {0}")]
    StepCost(f64),
    /// A reward is NaN or infinite.
    #[error("a transition has a non-finite reward {0}")]
    NonFiniteReward(f64),
}

/// One step of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanStep<A> {
    /// The action.
    pub action: A,
    /// The event it caused (index into the system's events), `None` for ε.
    pub event: Option<usize>,
    /// What the event did to the monitor.
    pub kind: StepKind,
    /// Progress after the step.
    pub progress: u16,
    /// `R` of the step.
    pub reward: f64,
}

/// A plan: the run from the initial product state and its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan<S, A> {
    /// The objective it optimises.
    pub objective: Objective,
    /// Product states `(s, k)` visited, starting with the initial one (`steps.len() + 1` entries).
    pub states: Vec<(S, u16)>,
    /// The steps.
    pub steps: Vec<PlanStep<A>>,
    /// `Σ R`.
    pub total_reward: f64,
    /// `Σ (λ − R)`, the minimised cost.
    pub cost: f64,
    /// Final progress `k`.
    pub progress: u16,
    /// `n = |sigma_max|`.
    pub n: u16,
    /// Off-task events `m`.
    pub deviations: u64,
    /// `ln f(w) = k ln p + m ln c`.
    pub log_score: f64,
    /// `f(w)`.
    pub score: f64,
    /// Product states expanded by the search.
    pub expanded: usize,
}

impl<S, A> Plan<S, A> {
    /// Whether the run does all of `sigma_max` (progress `n`).
    pub fn done(&self) -> bool {
        self.progress == self.n
    }

    /// Whether the run's word is exactly `sigma_max` (`f = pⁿ`).
    pub fn exact(&self) -> bool {
        self.done() && self.deviations == 0
    }
}

/// The answer of [`plan`].
#[derive(Debug, Clone, PartialEq)]
pub enum PlanOutcome<S, A> {
    /// An optimal plan.
    Found(Plan<S, A>),
    /// The whole reachable product was searched: no run follows `sigma_max` exactly (only
    /// [`Objective::Exact`]; the soft objective always has a plan, if only the empty one).
    Unreachable {
        /// Product states expanded (all the reachable ones that respect the objective).
        expanded: usize,
    },
}

/// How the system's events map to the automaton's: each system event name resolved once with
/// the [`UnknownEvent`] rule. A name the task does not know is off-task by default
/// ([`Event::OTHER`]: `T_σ = c·I` for any `σ` outside `sigma_max`, Def. 4.3), ε under
/// [`UnknownEvent::Ignore`], and refused under [`UnknownEvent::Error`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EventMap {
    /// What `lookup` said (`None`: not in the task's vocabulary).
    known: Vec<Option<Event>>,
    unknown: UnknownEvent,
}

/// A system event name that the task does not know, refused by [`UnknownEvent::Error`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the system's event `{name}` is not in the task's vocabulary (rule: {rule})")]
pub struct OutsideVocabulary {
    /// The first name refused.
    pub name: String,
    /// The rule that refused it.
    pub rule: UnknownEvent,
}

impl EventMap {
    /// Maps each system event name with `lookup` (e.g. `tp2p_task::Compiled::event`); names it
    /// does not know are off-task ([`UnknownEvent::OffTask`]).
    pub fn new(system_events: &[&str], lookup: impl Fn(&str) -> Option<Event>) -> Self {
        Self {
            known: system_events.iter().map(|n| lookup(n)).collect(),
            unknown: UnknownEvent::OffTask,
        }
    }

    /// As [`EventMap::new`], names the task does not know following `unknown`.
    ///
    /// # Errors
    /// [`OutsideVocabulary`] for the first such name under [`UnknownEvent::Error`].
    pub fn with_rule(
        system_events: &[&str],
        lookup: impl Fn(&str) -> Option<Event>,
        unknown: UnknownEvent,
    ) -> Result<Self, OutsideVocabulary> {
        let map = Self {
            unknown,
            ..Self::new(system_events, lookup)
        };
        let refused = map
            .unknown()
            .next()
            .filter(|_| unknown == UnknownEvent::Error);
        match refused {
            Some(i) => Err(OutsideVocabulary {
                name: system_events.get(i).map_or("?", |n| *n).to_owned(),
                rule: unknown,
            }),
            None => Ok(map),
        }
    }

    /// The task's event for system event `i`; `None` for an event the task does not know.
    pub fn get(&self, i: usize) -> Option<Event> {
        self.known.get(i).copied().flatten()
    }

    /// The event the automaton reads for system event `i`, by the rule (an index past the
    /// system's events is a name the task does not know).
    pub fn event(&self, i: usize) -> Event {
        // `Error` refused every unknown name in `with_rule`; an index past the list is off-task.
        self.unknown.resolve(self.get(i)).unwrap_or(Event::OTHER)
    }

    /// Indices of the system events the task does not know.
    pub fn unknown(&self) -> impl Iterator<Item = usize> + '_ {
        self.known
            .iter()
            .enumerate()
            .filter_map(|(i, e)| e.is_none().then_some(i))
    }

    /// The rule for names the task does not know.
    pub fn rule(&self) -> UnknownEvent {
        self.unknown
    }
}

/// One product transition (Def. 4.5): progress `k` under the step's event (`label`, an index
/// into the system's events, `None` for ε), by the one product step of every consumer
/// ([`ProductRule::step_from`], without shaping: the planner prices steps by its objective).
pub fn product_next<const L: usize>(
    wfa: &AcceptingWfa<L>,
    events: &EventMap,
    k: u16,
    label: Option<usize>,
) -> (u16, StepKind) {
    let e = label.map_or(Event::EPSILON, |i| events.event(i));
    // Every event the map gives is in the alphabet, OTHER or ε, so the automaton accepts it.
    ProductRule::default()
        .step_from(wfa, k, e, EnvStep::running(0.0))
        .map_or((k, StepKind::Deviated), |p| (p.step.to, p.step.kind))
}

/// Finds an optimal plan on the product of `system` with `wfa` (see the [module docs](self)).
///
/// # Errors
/// [`PlanError::Budget`] when the search needs more than `config.max_expanded` product
/// states, [`PlanError::RewardAboveStepCost`] / [`PlanError::NonFiniteReward`] /
/// [`PlanError::StepCost`] for rewards the objective cannot price.
pub fn plan<T: TransitionSystem, const L: usize>(
    system: &T,
    wfa: &AcceptingWfa<L>,
    events: &EventMap,
    config: &PlanConfig,
) -> Result<PlanOutcome<T::State, T::Action>, PlanError> {
    if !config.step_cost.is_finite() {
        return Err(PlanError::StepCost(config.step_cost));
    }
    search::run(system, wfa, events, config)
}

/// A budget that ran out is the run's; the rest are the system's or the parameters' fault.
impl tp2p_fault::Classify for PlanError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::input_if(!matches!(self, Self::Budget { .. }))
    }
}

impl tp2p_fault::Classify for OutsideVocabulary {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

#[cfg(test)]
mod tests;
