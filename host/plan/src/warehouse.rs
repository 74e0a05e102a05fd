//! The warehouse ([`tp2p_warehouse`]) as a [`TransitionSystem`]: what the planner sees of it.
//!
//! - States are the environment's [`State`] with `step_count` cleared (time is not part of
//!   where the robot is, and keeping it would make every step a new product state), plus
//!   whether the episode has ended: an ended episode has no actions.
//! - Actions are the paper's six ([`Action::PAPER`]), in Minigrid's index order.
//! - Labels are the environment's edge-triggered events, restricted to a vocabulary the
//!   observer reports ([`WarehouseSystem::OBSERVED`] by default: the object and door events;
//!   walking between rooms is ε, as a person labelling the task would not name it).
//! - The reward is `−1` per step, so maximising reward is the shortest run (the environment's
//!   own success reward depends on the hidden ground truth, which a planner must not see).

use super::TransitionSystem;
use tp2p_warehouse::{Action, State, Warehouse};

/// A [`Warehouse`] seen as a deterministic transition system.
#[derive(Debug, Clone)]
pub struct WarehouseSystem<'a> {
    env: &'a Warehouse,
    start: PlanState,
    observed: Vec<&'static str>,
}

/// A planning state: the environment state without the step counter, and whether the episode
/// ended (success or a wrong box pickup).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PlanState {
    /// The environment state, `step_count = 0`.
    pub state: State,
    /// The episode ended here.
    pub ended: bool,
}

impl PlanState {
    /// `s` as a planning state.
    pub fn new(s: &State, ended: bool) -> Self {
        Self {
            state: State {
                step_count: 0,
                ..*s
            },
            ended,
        }
    }
}

impl<'a> WarehouseSystem<'a> {
    /// The events an observer reports by default.
    pub const OBSERVED: [&'static str; 7] = [
        "pickup_key",
        "open_door",
        "close_door",
        "drop_key",
        "pickup_box",
        "drop_box",
        "destroy_box",
    ];

    /// `env` from its reset state, labelled with [`WarehouseSystem::OBSERVED`].
    pub fn new(env: &'a Warehouse) -> Self {
        Self {
            env,
            start: PlanState::new(&env.reset(), false),
            observed: Self::OBSERVED.to_vec(),
        }
    }

    /// The same system started from `s` (to replan mid-episode).
    #[must_use]
    pub fn starting_at(&self, s: &State) -> Self {
        Self {
            start: PlanState::new(s, false),
            ..self.clone()
        }
    }

    /// The environment.
    pub fn env(&self) -> &Warehouse {
        self.env
    }

    /// The observed event of the environment step `prev --a--> next`, as an index into
    /// [`TransitionSystem::events`].
    pub fn observe_event(&self, prev: &State, a: Action, next: &State) -> Option<usize> {
        let e = self.env.label(prev, a, next)?;
        self.observed.iter().position(|&n| n == e.name())
    }
}

impl TransitionSystem for WarehouseSystem<'_> {
    type State = PlanState;
    type Action = Action;

    fn initial(&self) -> PlanState {
        self.start
    }

    fn actions(&self, s: &PlanState, out: &mut Vec<Action>) {
        if !s.ended {
            out.extend_from_slice(&Action::PAPER);
        }
    }

    fn transition(&self, s: &PlanState, a: Action) -> PlanState {
        let t = self.env.step(&s.state, a);
        PlanState::new(&t.state, t.terminated)
    }

    fn label(&self, s: &PlanState, a: Action, next: &PlanState) -> Option<usize> {
        // The label compares consecutive states; give them consecutive step counts.
        let next = State {
            step_count: 1,
            ..next.state
        };
        self.observe_event(&s.state, a, &next)
    }

    fn reward(&self, _: &PlanState, _: Action, _: &PlanState) -> f64 {
        -1.0
    }

    fn events(&self) -> Vec<&str> {
        self.observed.clone()
    }
}

/// A short text for a planning state: agent cell and heading, the door, what is carried, e.g.
/// `(3,2)→ locked key@(2,3) box@(8,3)`.
pub fn describe(s: &PlanState) -> String {
    use tp2p_warehouse::{Dir, DoorState, Place};
    let st = &s.state;
    let arrow = match st.dir {
        Dir::Right => '→',
        Dir::Down => '↓',
        Dir::Left => '←',
        Dir::Up => '↑',
    };
    let door = match st.door {
        DoorState::Locked => "locked",
        DoorState::Closed => "closed",
        DoorState::Open => "open",
    };
    let place = |what: &str, p: Place| match p {
        Place::Floor(q) => format!("{what}@({},{})", q.x, q.y),
        Place::Carried => format!("{what}:held"),
        Place::Gone => format!("{what}:gone"),
    };
    format!(
        "({},{}){arrow} {door} {} {}{}",
        st.agent.x,
        st.agent.y,
        place("key", st.key),
        place("box", st.box_place),
        if s.ended { " (ended)" } else { "" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EventMap, Objective, PlanConfig, PlanOutcome, plan};
    use tp2p_monitor::{AcceptingWfa, Event, Params};
    use tp2p_warehouse::TRUE_TASK;

    fn task(system: &WarehouseSystem<'_>, word: &[&str]) -> (AcceptingWfa<16>, EventMap) {
        let names = system.events();
        let ids: Vec<Event> = word
            .iter()
            .map(|w| Event::new(u16::try_from(names.iter().position(|n| n == w).unwrap()).unwrap()))
            .collect();
        let n = u16::try_from(names.len()).unwrap();
        let wfa = AcceptingWfa::new(&ids, n, Params::paper()).unwrap();
        let map = EventMap::new(&names, |x| {
            names
                .iter()
                .position(|n| *n == x)
                .map(|i| Event::new(u16::try_from(i).unwrap()))
        });
        (wfa, map)
    }

    #[test]
    fn the_true_task_plan_does_the_task_in_the_environment() {
        for seed in [0, 1, 2, 7, 42] {
            let env = Warehouse::from_seed(seed);
            let system = WarehouseSystem::new(&env);
            let word: Vec<&str> = TRUE_TASK.iter().map(|e| e.name()).collect();
            let (wfa, map) = task(&system, &word);
            let PlanOutcome::Found(p) = plan(&system, &wfa, &map, &PlanConfig::default()).unwrap()
            else {
                panic!("seed {seed}: the true task must be plannable");
            };
            assert!(p.exact());
            // Replay in the environment itself: the ground truth says the task is done.
            let mut s = env.reset();
            for step in &p.steps {
                let t = env.step(&s, step.action);
                s = t.state;
            }
            assert!(env.task_done(&s), "seed {seed}: stage {}", env.stage(&s));
            assert_eq!(p.steps.len(), bfs_shortest(&env, &word), "seed {seed}");
        }
    }

    /// Breadth-first search over environment states and matched prefix length, labelling with
    /// the environment's own `label` by name: the fewest steps whose word is exactly `word`.
    fn bfs_shortest(env: &Warehouse, word: &[&str]) -> usize {
        use std::collections::{HashSet, VecDeque};
        let observed = WarehouseSystem::OBSERVED;
        let start = State {
            step_count: 0,
            ..env.reset()
        };
        let mut seen = HashSet::from([(start, 0usize)]);
        let mut queue = VecDeque::from([(start, 0usize, 0usize, false)]);
        while let Some((s, k, d, ended)) = queue.pop_front() {
            if k == word.len() {
                return d;
            }
            if ended {
                continue;
            }
            for a in Action::PAPER {
                let t = env.step(&s, a);
                let e = env.label(&s, a, &t.state).map(tp2p_warehouse::Event::name);
                let k2 = match e {
                    Some(name) if observed.contains(&name) => {
                        if word[k] == name {
                            k + 1
                        } else {
                            continue;
                        }
                    }
                    _ => k,
                };
                let n = State {
                    step_count: 0,
                    ..t.state
                };
                if seen.insert((n, k2)) {
                    queue.push_back((n, k2, d + 1, t.terminated));
                }
            }
        }
        usize::MAX
    }

    #[test]
    fn impossible_orderings_are_unreachable() {
        let env = Warehouse::fixed();
        let system = WarehouseSystem::new(&env);
        // The door is locked until the key is held.
        let (wfa, map) = task(&system, &["open_door", "pickup_key"]);
        let o = plan(&system, &wfa, &map, &PlanConfig::default()).unwrap();
        assert!(matches!(o, PlanOutcome::Unreachable { .. }), "{o:?}");
        // Soft: any event lowers the score before one can advance, so the empty run is best.
        let config = PlanConfig {
            objective: Objective::Soft,
            ..PlanConfig::default()
        };
        let PlanOutcome::Found(p) = plan(&system, &wfa, &map, &config).unwrap() else {
            panic!()
        };
        assert!(p.steps.is_empty(), "{}", p.steps.len());
        assert!((p.score - 1.0).abs() < 1e-12);
    }
}
