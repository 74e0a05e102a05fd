//! Planner tests: hand-made systems with known optimal plans, and random small systems against
//! an independent brute-force enumeration of action sequences.

// Small binary fractions and integers are compared exactly.
#![allow(clippy::float_cmp)]

use proptest::prelude::*;
use tp2p_monitor::{AcceptingWfa, Event, Params, StepKind, UnknownEvent};

use super::graph::GraphSystem;
use super::{
    EventMap, Objective, Plan, PlanConfig, PlanError, PlanOutcome, TransitionSystem, plan,
};

type Wfa = AcceptingWfa<8>;

/// A task over the vocabulary `vocab`, sigma_max by name.
fn task(sigma: &[&str], vocab: &[&str]) -> (Wfa, Vec<String>) {
    let ids: Vec<Event> = sigma
        .iter()
        .map(|s| Event::new(u16::try_from(vocab.iter().position(|v| v == s).unwrap()).unwrap()))
        .collect();
    let wfa = Wfa::new(&ids, u16::try_from(vocab.len()).unwrap(), Params::paper()).unwrap();
    (wfa, vocab.iter().map(|s| (*s).to_owned()).collect())
}

fn map_for(system: &GraphSystem, vocab: &[String]) -> EventMap {
    EventMap::new(&system.events(), |n| {
        vocab
            .iter()
            .position(|v| v == n)
            .map(|i| Event::new(u16::try_from(i).unwrap()))
    })
}

fn run(
    system: &GraphSystem,
    sigma: &[&str],
    vocab: &[&str],
    objective: Objective,
    step_cost: f64,
) -> Result<PlanOutcome<usize, usize>, PlanError> {
    let (wfa, vocab) = task(sigma, vocab);
    let config = PlanConfig {
        objective,
        step_cost,
        ..PlanConfig::default()
    };
    plan(system, &wfa, &map_for(system, &vocab), &config)
}

fn found(o: PlanOutcome<usize, usize>) -> Plan<usize, usize> {
    match o {
        PlanOutcome::Found(p) => p,
        PlanOutcome::Unreachable { .. } => panic!("expected a plan"),
    }
}

fn actions(system: &GraphSystem, p: &Plan<usize, usize>) -> Vec<String> {
    p.steps
        .iter()
        .map(|s| system.action_name(s.action).to_owned())
        .collect()
}

fn sys(json: &str) -> GraphSystem {
    GraphSystem::parse(json, "test.json").unwrap()
}

/// Two routes to do `a` then `b`: two expensive steps or four cheap ones.
const ROUTES: &str = r#"{
  "states": ["s", "x", "y1", "y2", "y3", "g"],
  "initial": "s",
  "edges": [
    {"from": "s", "action": "fast_a", "to": "x", "event": "a", "reward": -5},
    {"from": "x", "action": "fast_b", "to": "g", "event": "b", "reward": -5},
    {"from": "s", "action": "slow_a", "to": "y1", "event": "a", "reward": -1},
    {"from": "y1", "action": "walk1", "to": "y2", "reward": -1},
    {"from": "y2", "action": "walk2", "to": "y3", "reward": -1},
    {"from": "y3", "action": "slow_b", "to": "g", "event": "b", "reward": -1}
  ]
}"#;

#[test]
fn exact_maximises_reward_not_steps() {
    let s = sys(ROUTES);
    let p = found(run(&s, &["a", "b"], &["a", "b"], Objective::Exact, 0.0).unwrap());
    assert_eq!(actions(&s, &p), ["slow_a", "walk1", "walk2", "slow_b"]);
    assert_eq!(p.total_reward, -4.0);
    assert!(p.exact());
    assert_eq!(p.score, 1.5625);
    let states: Vec<(usize, u16)> = p.states.clone();
    assert_eq!(states, [(0, 0), (2, 1), (3, 1), (4, 1), (5, 2)]);
}

#[test]
fn step_cost_trades_reward_for_time() {
    // λ = 3: fast costs 2·(3+5) = 16, slow 4·(3+1) = 16, a tie broken by fewer steps.
    let s = sys(ROUTES);
    let p = found(run(&s, &["a", "b"], &["a", "b"], Objective::Exact, 3.0).unwrap());
    assert_eq!(actions(&s, &p), ["fast_a", "fast_b"]);
    assert_eq!(p.cost, 16.0);
}

#[test]
fn ties_break_to_file_order() {
    let s = sys(r#"{"states": ["s", "g"], "initial": "s", "edges": [
        {"from": "s", "action": "one", "to": "g", "event": "a", "reward": -1},
        {"from": "s", "action": "two", "to": "g", "event": "a", "reward": -1}]}"#);
    for _ in 0..3 {
        let p = found(run(&s, &["a"], &["a"], Objective::Exact, 0.0).unwrap());
        assert_eq!(actions(&s, &p), ["one"]);
    }
}

#[test]
fn unreachable_is_an_answer() {
    // `b` can only happen before `a`.
    let s = sys(r#"{"states": ["s", "t", "u"], "initial": "s", "edges": [
        {"from": "s", "action": "b", "to": "t", "event": "b"},
        {"from": "t", "action": "a", "to": "u", "event": "a"},
        {"from": "u", "action": "loop", "to": "u"},
        {"from": "t", "action": "back", "to": "t"}]}"#);
    let o = run(&s, &["a", "b"], &["a", "b"], Objective::Exact, 0.0).unwrap();
    assert_eq!(o, PlanOutcome::Unreachable { expanded: 1 });
    // Soft: the best word is `b a` (progress 1 after one off-task event) or the empty word
    // (progress 0, no deviation): ln p + ln c = ln 0.9375 < 0, so stopping at once wins.
    let p = found(run(&s, &["a", "b"], &["a", "b"], Objective::Soft, 0.0).unwrap());
    assert!(p.steps.is_empty());
    assert_eq!(p.score, 1.0);
}

#[test]
fn soft_takes_a_needed_detour_only_when_it_pays() {
    // The second half is behind an off-task event `c` (unknown to the task): exact is
    // impossible. Soft maximises ln f: finishing with one deviation is worth ln p + ln c more
    // than stopping after `a`, which is negative for the paper's p·c = 0.9375 < 1.
    let s = sys(
        r#"{"states": ["s", "t", "u", "g"], "initial": "s", "edges": [
        {"from": "s", "action": "a", "to": "t", "event": "a", "reward": -1},
        {"from": "t", "action": "c", "to": "u", "event": "c", "reward": -1},
        {"from": "u", "action": "b", "to": "g", "event": "b", "reward": -1}]}"#,
    );
    assert!(matches!(
        run(&s, &["a", "b"], &["a", "b"], Objective::Exact, 0.0).unwrap(),
        PlanOutcome::Unreachable { .. }
    ));
    let p = found(run(&s, &["a", "b"], &["a", "b"], Objective::Soft, 0.0).unwrap());
    assert_eq!(actions(&s, &p), ["a"]);
    assert_eq!(p.score, 1.25);
    // With p·c = 1.35 > 1 the detour pays.
    let (mut wfa, vocab) = task(&["a", "b"], &["a", "b"]);
    wfa = Wfa::new(wfa.sigma_max(), 2, Params::new(1.5, 0.9).unwrap()).unwrap();
    let config = PlanConfig {
        objective: Objective::Soft,
        ..PlanConfig::default()
    };
    let p = found(plan(&s, &wfa, &map_for(&s, &vocab), &config).unwrap());
    assert_eq!(actions(&s, &p), ["a", "c", "b"]);
    assert!(p.done() && !p.exact());
    assert_eq!(p.deviations, 1);
    assert_eq!(p.steps[1].kind, StepKind::Deviated);
    assert!((p.score - 1.5 * 1.5 * 0.9).abs() < 1e-12);
}

#[test]
fn cycles_with_positive_reward_need_a_step_cost() {
    let s = sys(r#"{"states": ["s", "g"], "initial": "s", "edges": [
        {"from": "s", "action": "spin", "to": "s", "reward": 2},
        {"from": "s", "action": "go", "to": "g", "event": "a", "reward": 1}]}"#);
    assert_eq!(
        run(&s, &["a"], &["a"], Objective::Exact, 0.0),
        Err(PlanError::RewardAboveStepCost {
            reward: 2.0,
            step_cost: 0.0
        })
    );
    // λ = 2: spinning is free but adds a step, so it is never taken.
    let p = found(run(&s, &["a"], &["a"], Objective::Exact, 2.0).unwrap());
    assert_eq!(actions(&s, &p), ["go"]);
    assert_eq!(p.total_reward, 1.0);
}

#[test]
fn repeated_events_are_off_task_in_exact() {
    // `a a b` is not sigma_max = `a b`: the second `a` is a deviation, so exact must avoid it.
    let s = sys(
        r#"{"states": ["s", "t", "g", "h"], "initial": "s", "edges": [
        {"from": "s", "action": "a1", "to": "t", "event": "a", "reward": 0},
        {"from": "t", "action": "a2", "to": "h", "event": "a", "reward": 0},
        {"from": "h", "action": "b", "to": "g", "event": "b", "reward": 0},
        {"from": "t", "action": "long", "to": "h", "reward": -3}]}"#,
    );
    let p = found(run(&s, &["a", "b"], &["a", "b"], Objective::Exact, 0.0).unwrap());
    assert_eq!(actions(&s, &p), ["a1", "long", "b"]);
}

/// A counter that never ends: the budget turns the search into an error.
struct Counter;
impl TransitionSystem for Counter {
    type State = u64;
    type Action = u8;
    fn initial(&self) -> u64 {
        0
    }
    fn actions(&self, _: &u64, out: &mut Vec<u8>) {
        out.push(0);
    }
    fn transition(&self, s: &u64, _: u8) -> u64 {
        s + 1
    }
    fn label(&self, _: &u64, _: u8, _: &u64) -> Option<usize> {
        None
    }
    fn reward(&self, _: &u64, _: u8, _: &u64) -> f64 {
        -1.0
    }
    fn events(&self) -> Vec<&str> {
        vec!["a"]
    }
}

#[test]
fn budget_turns_a_huge_search_into_an_error() {
    let (wfa, _) = task(&["a"], &["a"]);
    let config = PlanConfig {
        max_expanded: 1000,
        ..PlanConfig::default()
    };
    let events = EventMap::new(&["a"], |_| Some(Event::new(0)));
    assert_eq!(
        plan(&Counter, &wfa, &events, &config),
        Err(PlanError::Budget {
            expanded: 1000,
            limit: 1000
        })
    );
}

#[test]
fn the_unknown_event_rule_decides_names_outside_the_vocabulary() {
    // System events `a` (in the task) and `z` (not); sigma_max = a.
    let (wfa, _) = task(&["a"], &["a"]);
    let lookup = |n: &str| (n == "a").then_some(Event::new(0));
    let names = ["a", "z"];
    let step = |rule| {
        let map = super::EventMap::with_rule(&names, lookup, rule).unwrap();
        super::product_next(&wfa, &map, 0, Some(1))
    };
    assert_eq!(step(UnknownEvent::OffTask), (0, StepKind::Deviated));
    assert_eq!(step(UnknownEvent::Ignore), (0, StepKind::Epsilon));
    let e = super::EventMap::with_rule(&names, lookup, UnknownEvent::Error).unwrap_err();
    assert_eq!(e.name, "z");
    // The default map is off-task, and known events still advance.
    let map = EventMap::new(&names, lookup);
    assert_eq!(
        super::product_next(&wfa, &map, 0, Some(1)),
        (0, StepKind::Deviated)
    );
    assert_eq!(
        super::product_next(&wfa, &map, 0, Some(0)),
        (1, StepKind::Advanced)
    );
    assert_eq!(
        super::product_next(&wfa, &map, 0, None),
        (0, StepKind::Epsilon)
    );
}

// ---- brute force -------------------------------------------------------------------------

/// The best value over all action sequences of at most `depth` steps, by the objective's
/// ordering: (−ln f, Σ(λ − R), steps). Computed from the words directly, not the product.
fn brute_force(
    s: &GraphSystem,
    sigma: &[String],
    vocab: &[String],
    objective: Objective,
    step_cost: f64,
    depth: usize,
) -> Option<(f64, f64, usize)> {
    let (ln_p, ln_c) = (1.25f64.ln(), 0.75f64.ln());
    let mut best: Option<(f64, f64, usize)> = None;
    // (state, word so far, cost, steps)
    let mut stack = vec![(s.initial(), Vec::<String>::new(), 0.0f64, 0usize)];
    let mut acts = Vec::new();
    while let Some((state, word, cost, steps)) = stack.pop() {
        // Greedy prefix matching is the accepting WFA's semantics: k = matched, m = the rest.
        let mut k = 0;
        let mut m = 0u64;
        for e in &word {
            if k < sigma.len() && *e == sigma[k] && vocab.contains(e) {
                k += 1;
            } else {
                m += 1;
            }
        }
        let value = match objective {
            Objective::Exact => (word == sigma).then_some((0.0, cost, steps)),
            Objective::Soft => Some((
                -(k as f64 * ln_p + m as f64 * ln_c) + sigma.len() as f64 * ln_p,
                cost,
                steps,
            )),
        };
        if let Some(v) = value {
            let better = best.is_none_or(|b| {
                v.0.total_cmp(&b.0)
                    .then(v.1.total_cmp(&b.1))
                    .then(v.2.cmp(&b.2))
                    .is_lt()
            });
            if better {
                best = Some(v);
            }
        }
        if steps == depth {
            continue;
        }
        acts.clear();
        s.actions(&state, &mut acts);
        for &a in &acts {
            let next = s.transition(&state, a);
            let mut w = word.clone();
            if let Some(e) = s.label(&state, a, &next) {
                w.push(s.event_name(e).to_owned());
            }
            stack.push((
                next,
                w,
                cost + step_cost - s.reward(&state, a, &next),
                steps + 1,
            ));
        }
    }
    best
}

fn random_system() -> impl Strategy<Value = (String, Vec<String>, f64)> {
    let events = prop::option::of(prop::sample::select(vec!["a", "b", "c"]));
    let edge = (
        0..4usize,
        0..4usize,
        events,
        prop::sample::select(vec![-2.0, -1.0, -0.5, 0.0, 1.0]),
    );
    (
        1..=4usize,
        prop::collection::vec(edge, 0..8),
        prop::collection::vec(prop::sample::select(vec!["a", "b", "c"]), 1..=2),
    )
        .prop_map(|(n_states, edges, sigma)| {
            let states: Vec<String> = (0..n_states).map(|i| format!("\"q{i}\"")).collect();
            let mut seen = std::collections::HashSet::new();
            let mut rows = Vec::new();
            let mut max_r: f64 = 0.0;
            for (from, to, event, reward) in edges {
                let (from, to) = (from % n_states, to % n_states);
                // Two actions per state at most: `x` and `y`.
                let action = if seen.insert((from, 'x')) {
                    "x"
                } else if seen.insert((from, 'y')) {
                    "y"
                } else {
                    continue;
                };
                max_r = max_r.max(reward);
                let ev = event.map_or("null".to_owned(), |e| format!("\"{e}\""));
                rows.push(format!(
                    r#"{{"from": "q{from}", "action": "{action}", "to": "q{to}", "event": {ev}, "reward": {reward}}}"#
                ));
            }
            let json = format!(
                r#"{{"states": [{}], "initial": "q0", "edges": [{}]}}"#,
                states.join(", "),
                rows.join(", ")
            );
            (json, sigma.into_iter().map(str::to_owned).collect(), max_r)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn planner_matches_brute_force((json, sigma, max_r) in random_system(), soft in any::<bool>()) {
        let s = sys(&json);
        // The task knows a and b; c (when the system has it) is foreign, hence off-task.
        let vocab = ["a".to_owned(), "b".to_owned(), "c".to_owned()];
        let task_vocab: Vec<String> = vocab.iter().filter(|v| sigma.contains(v) || *v != "c").cloned().collect();
        let sigma_refs: Vec<&str> = sigma.iter().map(String::as_str).collect();
        let vocab_refs: Vec<&str> = task_vocab.iter().map(String::as_str).collect();
        let objective = if soft { Objective::Soft } else { Objective::Exact };
        let outcome = run(&s, &sigma_refs, &vocab_refs, objective, max_r).unwrap();
        // Optimal runs never repeat a product state, so this depth covers them all.
        let depth = s.states().len() * (sigma.len() + 1);
        let reference = brute_force(&s, &sigma, &task_vocab, objective, max_r, depth);
        match (outcome, reference) {
            (PlanOutcome::Unreachable { .. }, None) => {}
            (PlanOutcome::Found(p), Some((score, cost, steps))) => {
                prop_assert_eq!(p.steps.len(), steps);
                prop_assert!((p.cost - cost).abs() < 1e-9, "cost {} vs {}", p.cost, cost);
                let ln_p = 1.25f64.ln();
                let got = -p.log_score + f64::from(p.n) * ln_p;
                prop_assert!((got - score).abs() < 1e-9, "score {} vs {}", got, score);
                // Replay: the plan is a real run with the claimed word and rewards.
                let mut at = s.initial();
                let mut word = Vec::new();
                let mut reward = 0.0;
                for (i, st) in p.steps.iter().enumerate() {
                    prop_assert_eq!(p.states[i].0, at);
                    let mut acts = Vec::new();
                    s.actions(&at, &mut acts);
                    prop_assert!(acts.contains(&st.action));
                    let next = s.transition(&at, st.action);
                    if let Some(e) = s.label(&at, st.action, &next) {
                        word.push(s.event_name(e).to_owned());
                    }
                    reward += s.reward(&at, st.action, &next);
                    at = next;
                }
                prop_assert!((reward - p.total_reward).abs() < 1e-9);
                if !soft {
                    prop_assert_eq!(&word, &sigma);
                }
            }
            (o, r) => prop_assert!(false, "planner {:?} vs brute force {:?}", o, r),
        }
        // When sigma_max can be followed exactly, the soft objective finds a run just as good.
        if !soft
            && let PlanOutcome::Found(exact) = run(&s, &sigma_refs, &vocab_refs, Objective::Exact, max_r).unwrap()
        {
            let PlanOutcome::Found(p) = run(&s, &sigma_refs, &vocab_refs, Objective::Soft, max_r).unwrap() else {
                return Err(TestCaseError::fail("soft found nothing"));
            };
            prop_assert!(p.exact());
            prop_assert!((p.cost - exact.cost).abs() < 1e-9);
            prop_assert_eq!(p.steps.len(), exact.steps.len());
        }
    }
}

#[test]
fn system_file_errors_name_the_field() {
    let cases = [
        (
            r#"{"states": [], "initial": "a", "edges": []}"#,
            "test.json: states: expected at least one state",
        ),
        (
            r#"{"states": ["a"], "initial": "b", "edges": []}"#,
            "test.json: initial: unknown state \"b\"; expected one of \"a\"",
        ),
        (
            r#"{"states": ["a"], "initial": "a", "edges": [{"from": "a", "action": "go", "to": "z"}]}"#,
            "test.json: edges[0].to: unknown state \"z\"; expected one of \"a\"",
        ),
        (
            r#"{"states": ["a"], "initial": "a", "edges": [{"from": "a", "action": "go", "to": "a"}, {"from": "a", "action": "go", "to": "a"}]}"#,
            "test.json: edges[1]: state \"a\" already has action \"go\" (edges[0]); the system must be deterministic: one edge per (from, action)",
        ),
        (
            r#"{"states": ["a", "a"], "initial": "a", "edges": []}"#,
            "test.json: states[1]: duplicate state \"a\" (also states[0])",
        ),
        (
            r#"{"states": ["a"], "initial": "a", "edges": [{"from": "a", "action": "go", "to": "a", "reward": "x"}]}"#,
            "test.json: edges[0].reward (line 1, column 98): invalid type: string \"x\", expected f64",
        ),
        (
            r#"{"states": ["a"], "initial": "a", "edges": [{"from": "a", "action": "go", "to": "a", "evnt": "x"}]}"#,
            "test.json: edges[0].evnt (line 1, column 91): unknown field `evnt`, expected one of `from`, `action`, `to`, `event`, `reward`",
        ),
        (
            r#"{"states": ["a"], "initial": "a", "edges": [{"from": "a", "action": "go", "to": "a", "event": "two words"}]}"#,
            "test.json: edges[0].event: an event name must not contain whitespace (omit it or use null for ε)",
        ),
    ];
    for (json, want) in cases {
        let e = GraphSystem::parse(json, "test.json").unwrap_err();
        assert_eq!(e.to_string(), want);
    }
}
