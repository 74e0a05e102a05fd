//! The search behind [`plan`](super::plan): a `BinaryHeap` Dijkstra over the product states it
//! discovers, with lexicographic keys and first-in first-out ties (see the
//! [crate docs](super)).

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::collections::hash_map::{Entry, HashMap};

use tp2p_monitor::{AcceptingWfa, MonitorState, StepKind};

use super::{
    EventMap, Objective, Plan, PlanConfig, PlanError, PlanOutcome, PlanStep, TransitionSystem,
    product_next,
};

/// Lexicographic search key: (score cost, reward cost, steps); see the module docs.
#[derive(Debug, Clone, Copy)]
struct Key {
    score: f64,
    cost: f64,
    steps: u32,
}

impl Key {
    fn cmp(&self, other: &Self) -> Ordering {
        self.score
            .total_cmp(&other.score)
            .then(self.cost.total_cmp(&other.cost))
            .then(self.steps.cmp(&other.steps))
    }
}

/// A heap entry: either reaching product node `node` or stopping there (`stop`).
#[derive(Debug, Clone, Copy)]
struct Queued {
    key: Key,
    /// Insertion order: equal keys pop first-in first-out, so action order breaks ties.
    seq: u64,
    node: usize,
    deviations: u64,
    stop: bool,
}

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Queued {
    // Reversed: BinaryHeap is a max-heap.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .key
            .cmp(&self.key)
            .then(other.seq.cmp(&self.seq))
            .then(other.stop.cmp(&self.stop))
    }
}

/// A product state `(s, k)` the search has discovered.
struct Node<S, A> {
    state: S,
    k: u16,
    /// Best known key and how it was reached.
    best: Option<Key>,
    parent: Option<(usize, PlanStep<A>)>,
    settled: bool,
}

/// Runs the search for [`plan`](super::plan), whose caller has checked the step cost.
pub(super) fn run<T: TransitionSystem, const L: usize>(
    system: &T,
    wfa: &AcceptingWfa<L>,
    events: &EventMap,
    config: &PlanConfig,
) -> Result<PlanOutcome<T::State, T::Action>, PlanError> {
    Search::new(system, wfa, events, config).run()
}

/// One search: the inputs, the product nodes discovered so far and the frontier.
struct Search<'a, T: TransitionSystem, const L: usize> {
    system: &'a T,
    wfa: &'a AcceptingWfa<L>,
    events: &'a EventMap,
    config: &'a PlanConfig,
    soft: bool,
    /// `n = |sigma_max|`.
    n: u16,
    /// `ln p`, the score cost per unit of progress missing at the stop.
    ln_p: f64,
    /// `−ln c`, the score cost of one off-task event.
    neg_ln_c: f64,
    nodes: Vec<Node<T::State, T::Action>>,
    /// Product state `(s, k)` to its index in `nodes`.
    index: HashMap<(T::State, u16), usize>,
    heap: BinaryHeap<Queued>,
    /// The next insertion number ([`Queued::seq`]).
    seq: u64,
    /// Product states expanded.
    expanded: usize,
    /// Reused buffer for [`TransitionSystem::actions`].
    actions: Vec<T::Action>,
}

impl<'a, T: TransitionSystem, const L: usize> Search<'a, T, L> {
    /// A search whose frontier holds only the initial product state `(s₀, 0)`.
    fn new(
        system: &'a T,
        wfa: &'a AcceptingWfa<L>,
        events: &'a EventMap,
        config: &'a PlanConfig,
    ) -> Self {
        let mut search = Self {
            system,
            wfa,
            events,
            config,
            soft: config.objective == Objective::Soft,
            n: wfa.len(),
            ln_p: wfa.params().ln_progress(),
            neg_ln_c: -wfa.params().ln_stationary(),
            nodes: Vec::new(),
            index: HashMap::new(),
            heap: BinaryHeap::new(),
            seq: 0,
            expanded: 0,
            actions: Vec::new(),
        };
        let start = Key {
            score: 0.0,
            cost: 0.0,
            steps: 0,
        };
        search.nodes.push(Node {
            state: system.initial(),
            k: 0,
            best: Some(start),
            parent: None,
            settled: false,
        });
        search.index.insert((system.initial(), 0), 0);
        search.push(start, 0, 0, false);
        search
    }

    /// Pops the frontier until a stop entry ends the run or the reachable product is exhausted.
    fn run(mut self) -> Result<PlanOutcome<T::State, T::Action>, PlanError> {
        while let Some(entry) = self.heap.pop() {
            if self.nodes.get(entry.node).is_none() {
                continue;
            }
            if entry.stop {
                return Ok(PlanOutcome::Found(build_plan(
                    &self.nodes,
                    entry.node,
                    entry.deviations,
                    self.config,
                    self.wfa,
                    self.expanded,
                )));
            }
            self.expand(&entry)?;
        }
        Ok(PlanOutcome::Unreachable {
            expanded: self.expanded,
        })
    }

    /// Queues an entry numbered by insertion, so equal keys keep their order.
    fn push(&mut self, key: Key, node: usize, deviations: u64, stop: bool) {
        self.heap.push(Queued {
            key,
            seq: self.seq,
            node,
            deviations,
            stop,
        });
        self.seq += 1;
    }

    /// The score cost of `m` off-task events, plus `(n − k)·ln p` when the run stops at `k`.
    fn score_at(&self, k: u16, m: u64, stop: bool) -> f64 {
        let running = m as f64 * self.neg_ln_c;
        if stop {
            f64::from(self.n - k) * self.ln_p + running
        } else {
            running
        }
    }

    /// Settles the node of `entry`, queues stopping there and relaxes its successors.
    fn expand(&mut self, entry: &Queued) -> Result<(), PlanError> {
        let Some(node) = self.nodes.get_mut(entry.node) else {
            return Ok(());
        };
        if node.settled {
            return Ok(());
        }
        node.settled = true;
        let k = node.k;
        let state = node.state.clone();
        // Stopping here: the exact objective only at progress n (and m = 0, by pruning).
        if self.soft || k == self.n {
            let key = Key {
                score: self.score_at(k, entry.deviations, true),
                ..entry.key
            };
            self.push(key, entry.node, entry.deviations, true);
        }
        if k == self.n && !self.soft {
            // The first arrival at progress n ends the run; going on only adds cost.
            return Ok(());
        }
        self.expanded += 1;
        if self.expanded > self.config.max_expanded {
            return Err(PlanError::Budget {
                expanded: self.expanded - 1,
                limit: self.config.max_expanded,
            });
        }
        let mut actions = std::mem::take(&mut self.actions);
        actions.clear();
        self.system.actions(&state, &mut actions);
        let relaxed = actions
            .iter()
            .try_for_each(|&a| self.relax(entry, &state, k, a));
        self.actions = actions;
        relaxed
    }

    /// Takes action `a` from the expanded `(state, k)`; queues the successor if this improves it.
    fn relax(
        &mut self,
        entry: &Queued,
        state: &T::State,
        k: u16,
        a: T::Action,
    ) -> Result<(), PlanError> {
        let next = self.system.transition(state, a);
        let label = self.system.label(state, a, &next);
        let reward = self.system.reward(state, a, &next);
        check_reward(reward, self.config.step_cost)?;
        let (k2, kind) = product_next(self.wfa, self.events, k, label);
        if kind == StepKind::Deviated && !self.soft {
            return Ok(());
        }
        let m2 = entry.deviations + u64::from(kind == StepKind::Deviated);
        let key = Key {
            score: self.score_at(k2, m2, false),
            cost: entry.key.cost + (self.config.step_cost - reward),
            steps: entry.key.steps.saturating_add(1),
        };
        let step = PlanStep {
            action: a,
            event: label,
            kind,
            progress: k2,
            reward,
        };
        let id = self.intern(next, k2);
        let Some(target) = self.nodes.get_mut(id) else {
            return Ok(());
        };
        if target.settled
            || target
                .best
                .is_some_and(|b| b.cmp(&key) != Ordering::Greater)
        {
            return Ok(());
        }
        target.best = Some(key);
        target.parent = Some((entry.node, step));
        self.push(key, id, m2, false);
        Ok(())
    }

    /// The index of product state `(state, k)`, added unreached if it is new.
    fn intern(&mut self, state: T::State, k: u16) -> usize {
        match self.index.entry((state, k)) {
            Entry::Occupied(o) => *o.get(),
            Entry::Vacant(v) => {
                let id = self.nodes.len();
                self.nodes.push(Node {
                    state: v.key().0.clone(),
                    k,
                    best: None,
                    parent: None,
                    settled: false,
                });
                v.insert(id);
                id
            }
        }
    }
}

/// Refuses a reward the search cannot price: non-finite, or above the step cost (a negative cost).
fn check_reward(reward: f64, step_cost: f64) -> Result<(), PlanError> {
    if !reward.is_finite() {
        return Err(PlanError::NonFiniteReward(reward));
    }
    if reward > step_cost {
        return Err(PlanError::RewardAboveStepCost { reward, step_cost });
    }
    Ok(())
}

/// Walks the parent links back from `end` into a plan, scored by the monitor.
fn build_plan<S: Clone, A: Copy, const L: usize>(
    nodes: &[Node<S, A>],
    end: usize,
    deviations: u64,
    config: &PlanConfig,
    wfa: &AcceptingWfa<L>,
    expanded: usize,
) -> Plan<S, A> {
    let mut steps = Vec::new();
    let mut states = Vec::new();
    let mut at = end;
    while let Some(node) = nodes.get(at) {
        states.push((node.state.clone(), node.k));
        match &node.parent {
            Some((p, step)) => {
                steps.push(step.clone());
                at = *p;
            }
            None => break,
        }
    }
    steps.reverse();
    states.reverse();
    let progress = states.last().map_or(0, |s| s.1);
    let total_reward = steps.iter().fold(0.0, |acc, s| acc + s.reward);
    let cost = steps
        .iter()
        .fold(0.0, |acc, s| acc + (config.step_cost - s.reward));
    // The monitor is the one place scores are computed from (k, m).
    let mut monitor = wfa.monitor();
    let state = MonitorState {
        progress,
        deviations,
    };
    let (log_score, score) = match monitor.set_state(state) {
        Ok(()) => (monitor.log_score(), monitor.score()),
        Err(_) => (f64::NAN, f64::NAN),
    };
    Plan {
        objective: config.objective,
        states,
        steps,
        total_reward,
        cost,
        progress,
        n: wfa.len(),
        deviations,
        log_score,
        score,
        expanded,
    }
}
