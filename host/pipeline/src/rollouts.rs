//! Candidate behaviours for people to compare (Alg. 1 line 1): warehouse rollouts that do
//! different orderings of the sub-tasks, some of them failing.
//!
//! Each rollout aims at an *intended ordering*: the true task's order with probability
//! [`RolloutConfig::p_true_order`], else a random selection of the task's events in random
//! order. The planner ([`tp2p_plan`], exact objective) drives the robot along the longest
//! prefix of that ordering it can follow; with a per-step probability of a random action
//! (drawn per rollout from [`RolloutConfig::noise_levels`]) the robot takes one
//! instead and replans from where it is. So rollouts differ in ordering, in completeness and in
//! accidental extra events. The file format, JSON Lines with one rollout per line, is
//! specified in `docs/rollouts.md` ([`tp2p_warehouse::record`]); it is what a labelling UI reads.

use rand::Rng;
use rand::seq::{IndexedRandom, SliceRandom};
use tp2p_monitor::{AcceptingWfa, Event, Monitor, Params};
use tp2p_plan::warehouse::WarehouseSystem;
use tp2p_plan::{EventMap, PlanConfig, PlanOutcome, TransitionSystem, plan};
use tp2p_warehouse::record::{Frame, Hidden, Rollout, TimedEvent, View};
use tp2p_warehouse::{Action, State, TRUE_TASK, Warehouse};

/// Longest intended ordering (the true task has 5 events).
const MAX_WORD: usize = 16;

/// How rollouts are generated.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutConfig {
    /// How many rollouts. Defaults to 24.
    pub count: usize,
    /// Probability that a rollout aims at the true ordering. Defaults to 0.35.
    pub p_true_order: f64,
    /// Per-step probabilities of a random action; each rollout draws one. Defaults to
    /// `[0.0, 0.05, 0.15]`.
    pub noise_levels: Vec<f64>,
    /// Longest rollout, in steps. Defaults to 200.
    pub max_steps: usize,
    /// The events recorded in each rollout's word (the planner that drives the robot always
    /// uses [`WarehouseSystem::OBSERVED`]). Defaults to [`WarehouseSystem::OBSERVED`];
    /// [`WarehouseSystem::OBSERVED_WITH_ROOMS`] adds walking between the rooms.
    pub observed: Vec<&'static str>,
}

impl Default for RolloutConfig {
    fn default() -> Self {
        Self {
            count: 24,
            p_true_order: 0.35,
            noise_levels: vec![0.0, 0.05, 0.15],
            max_steps: 200,
            observed: WarehouseSystem::OBSERVED.to_vec(),
        }
    }
}

/// The accepting WFA of `word` over the system's own events (ids are event indices).
fn word_wfa(system: &WarehouseSystem<'_>, word: &[&str]) -> Option<AcceptingWfa<MAX_WORD>> {
    let names = system.events();
    let ids: Option<Vec<Event>> = word
        .iter()
        .map(|w| {
            let i = names.iter().position(|n| n == w)?;
            Some(Event::new(u16::try_from(i).ok()?))
        })
        .collect();
    let n = u16::try_from(names.len()).ok()?;
    AcceptingWfa::new(&ids?, n, Params::paper()).ok()
}

/// The exact plan for `word` from `start`, as actions; `None` if no run follows it exactly.
fn plan_word(system: &WarehouseSystem<'_>, start: &State, word: &[&str]) -> Option<Vec<Action>> {
    let names = system.events();
    let wfa = word_wfa(system, word)?;
    let map = EventMap::new(&names, |x| {
        let i = names.iter().position(|n| *n == x)?;
        Some(Event::new(u16::try_from(i).ok()?))
    });
    let from = system.starting_at(start);
    match plan(&from, &wfa, &map, &PlanConfig::default()) {
        Ok(PlanOutcome::Found(p)) => Some(p.steps.iter().map(|s| s.action).collect()),
        _ => None,
    }
}

/// The longest prefix of `word` that can be followed exactly from `start`, and its plan.
fn plan_longest_prefix(
    system: &WarehouseSystem<'_>,
    start: &State,
    word: &[&str],
) -> Option<Vec<Action>> {
    (1..=word.len())
        .rev()
        .find_map(|j| plan_word(system, start, word.get(..j)?))
}

/// The intended ordering of one rollout.
fn draw_ordering(rng: &mut impl Rng, p_true: f64) -> Vec<&'static str> {
    let truth: Vec<&'static str> = TRUE_TASK.iter().map(|e| e.name()).collect();
    if rng.random_bool(p_true.clamp(0.0, 1.0)) {
        return truth;
    }
    let mut events = truth;
    events.shuffle(rng);
    let len = rng.random_range(1..=events.len());
    events.truncate(len);
    events
}

/// What one rollout did so far: its actions, events and frames.
struct Recorder {
    actions: Vec<Action>,
    events: Vec<TimedEvent>,
    frames: Vec<Frame>,
}

impl Recorder {
    fn new(s: &State) -> Self {
        Self {
            actions: Vec::new(),
            events: Vec::new(),
            frames: vec![Frame {
                t: 0,
                state: View::from(s),
            }],
        }
    }

    fn push(&mut self, a: Action, event: Option<&str>, next: &State) {
        self.actions.push(a);
        let t = self.actions.len();
        if let Some(name) = event {
            self.events.push(TimedEvent {
                t,
                event: name.to_owned(),
            });
        }
        self.frames.push(Frame {
            t,
            state: View::from(next),
        });
    }
}

/// Where the robot is heading: the queue of planned actions towards the rest of the intended
/// ordering, and the monitor of that ordering, which counts how much of it was done.
struct Pilot<'a> {
    system: WarehouseSystem<'a>,
    intended: &'a [&'a str],
    monitor: Option<Monitor<MAX_WORD>>,
    queue: Vec<Action>,
    stuck: bool,
}

impl Pilot<'_> {
    /// The next action: a random one with probability `noise` (then replan), else the plan's.
    fn next(&mut self, s: &State, noise: f64, rng: &mut impl Rng) -> Option<Action> {
        if rng.random_bool(noise.clamp(0.0, 1.0)) {
            self.queue.clear(); // replan after the slip
            return Some(
                Action::PAPER
                    .choose(rng)
                    .copied()
                    .unwrap_or(Action::Forward),
            );
        }
        if self.queue.is_empty() {
            let k = self
                .monitor
                .as_ref()
                .map_or(0, |m| usize::from(m.progress()));
            if k >= self.intended.len() || self.stuck {
                return None;
            }
            let rest = self.intended.get(k..).unwrap_or_default();
            match plan_longest_prefix(&self.system, s, rest) {
                Some(p) if !p.is_empty() => {
                    self.queue = p;
                    self.queue.reverse();
                }
                // Nothing of the rest can be done from here: wander a little and stop.
                _ => {
                    self.stuck = true;
                    let n = rng.random_range(3..=12);
                    self.queue = (0..n)
                        .filter_map(|_| Action::PAPER.choose(rng).copied())
                        .collect();
                }
            }
        }
        self.queue.pop()
    }

    /// Steps the ordering's monitor on the event of `s --a--> next` (in the pilot's own
    /// vocabulary, [`WarehouseSystem::OBSERVED`]).
    fn observe(&mut self, s: &State, a: Action, next: &State) {
        let Some(i) = self.system.observe_event(s, a, next) else {
            return;
        };
        if let (Some(m), Ok(id)) = (self.monitor.as_mut(), u16::try_from(i)) {
            // Ids are system event indices, all inside the monitor's vocabulary.
            let _ = m.step(Event::new(id));
        }
    }
}

/// Runs one rollout in `env` aiming at `intended`.
fn rollout(
    env: &Warehouse,
    id: usize,
    intended: &[&str],
    noise: f64,
    config: &RolloutConfig,
    rng: &mut impl Rng,
) -> Rollout {
    let system = WarehouseSystem::new(env);
    let monitor = word_wfa(&system, intended).map(|w| w.monitor());
    let mut pilot = Pilot {
        system,
        intended,
        monitor,
        queue: Vec::new(),
        stuck: false,
    };
    let recorder = WarehouseSystem::with_observed(env, &config.observed);
    let recorded = recorder.events();
    let mut s = env.reset();
    let mut rec = Recorder::new(&s);
    let (mut terminated, mut truncated) = (false, false);
    while rec.actions.len() < config.max_steps && !terminated && !truncated {
        let Some(a) = pilot.next(&s, noise, rng) else {
            break;
        };
        let t = env.step(&s, a);
        // The pilot steps its ordering on its own vocabulary; the word records `observed`.
        pilot.observe(&s, a, &t.state);
        let event = recorder.observe_event(&s, a, &t.state);
        rec.push(a, event.and_then(|i| recorded.get(i).copied()), &t.state);
        s = t.state;
        terminated = t.terminated;
        truncated = t.truncated;
    }
    Rollout {
        id,
        env: env.clone(),
        intended: intended.iter().map(|&e| e.to_owned()).collect(),
        noise,
        word: rec.events.iter().map(|e| e.event.clone()).collect(),
        actions: rec.actions,
        events: rec.events,
        frames: rec.frames,
        terminated,
        truncated,
        hidden: Hidden {
            stage: env.stage(&s),
            task_done: env.task_done(&s),
        },
    }
}

/// The hidden return of a warehouse rollout, which the simulated human scores it by
/// ([`Rollout::hidden_return`]: its final ground-truth stage, as the file's `hidden.return`).
pub fn hidden_return(r: &Rollout) -> f64 {
    r.hidden_return()
}

/// The hidden return of each rollout, by id, as a
/// [`Simulated`](tp2p_label::simulated::Simulated) answerer takes them.
pub fn hidden_returns(rollouts: &[Rollout]) -> Vec<(usize, f64)> {
    rollouts.iter().map(|r| (r.id, hidden_return(r))).collect()
}

/// Generates `config.count` rollouts in `env`.
pub fn generate(env: &Warehouse, config: &RolloutConfig, rng: &mut impl Rng) -> Vec<Rollout> {
    generate_with(env, config, rng, |_| {})
}

/// As [`generate`], calling `progress(i)` after rollout `i`.
pub fn generate_with(
    env: &Warehouse,
    config: &RolloutConfig,
    rng: &mut impl Rng,
    mut progress: impl FnMut(usize),
) -> Vec<Rollout> {
    (0..config.count)
        .map(|id| {
            let intended = draw_ordering(rng, config.p_true_order);
            let noise = config.noise_levels.choose(rng).copied().unwrap_or(0.0);
            let r = rollout(env, id, &intended, noise, config, rng);
            progress(id);
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use tp2p_warehouse::record::{read_jsonl, write_jsonl};

    #[test]
    fn rollouts_replay_and_round_trip() {
        let env = Warehouse::from_seed(3);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let rollouts = generate(&env, &RolloutConfig::default(), &mut rng);
        assert_eq!(rollouts.len(), 24);
        let mut done = 0;
        for r in &rollouts {
            // Frames are the replay: stepping the actions reproduces them, and the labels the
            // events.
            assert_eq!(r.frames.len(), r.actions.len() + 1);
            let mut s = env.reset();
            let mut word = Vec::new();
            for (t, &a) in r.actions.iter().enumerate() {
                let n = env.step(&s, a).state;
                if let Some(e) = env.label(&s, a, &n)
                    && WarehouseSystem::OBSERVED.contains(&e.name())
                {
                    word.push(e.name().to_owned());
                }
                s = n;
                assert_eq!(r.frames[t + 1].state, View::from(&s));
            }
            assert_eq!(word, r.word);
            assert_eq!(r.hidden.stage, env.stage(&s));
            done += usize::from(r.hidden.task_done);
        }
        // A mix: some do the whole task, some fail.
        assert!(done > 0 && done < rollouts.len(), "{done}");
        let mut buf = Vec::new();
        write_jsonl(&rollouts, &mut buf).unwrap();
        let back = read_jsonl(buf.as_slice(), std::path::Path::new("r.jsonl")).unwrap();
        assert_eq!(back, rollouts);
        // The file a labelling UI reads hides the ground truth from the frames.
        for line in String::from_utf8(buf.clone()).unwrap().lines() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            for f in v["env"]["states"].as_array().unwrap() {
                assert!(f["state"].get("stage").is_none(), "{f}");
            }
        }
        let err = read_jsonl(
            "{\"format\": 1}\n".as_bytes(),
            std::path::Path::new("r.jsonl"),
        )
        .unwrap_err();
        assert!(
            err.to_string().starts_with("r.jsonl:1: field \"format\""),
            "{err}"
        );
    }

    #[test]
    fn generation_is_seeded() {
        let env = Warehouse::fixed();
        let a = generate(
            &env,
            &RolloutConfig::default(),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let b = generate(
            &env,
            &RolloutConfig::default(),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(a, b);
    }

    #[test]
    fn the_room_vocabulary_only_adds_room_events() {
        // The pilot drives with its own vocabulary, so the same seed walks the same actions;
        // the recorded words differ only by enter_room2/leave_room2.
        let env = Warehouse::from_seed(7);
        let rooms = RolloutConfig {
            observed: WarehouseSystem::OBSERVED_WITH_ROOMS.to_vec(),
            ..RolloutConfig::default()
        };
        let a = generate(
            &env,
            &RolloutConfig::default(),
            &mut ChaCha8Rng::seed_from_u64(4),
        );
        let b = generate(&env, &rooms, &mut ChaCha8Rng::seed_from_u64(4));
        let mut with_rooms = 0;
        for (a, b) in a.iter().zip(&b) {
            assert_eq!(a.actions, b.actions);
            let objects: Vec<&String> = b.word.iter().filter(|e| !e.contains("room2")).collect();
            assert_eq!(objects, a.word.iter().collect::<Vec<_>>());
            with_rooms += usize::from(b.word.iter().any(|e| e == "enter_room2"));
        }
        assert!(with_rooms > 0, "no rollout entered room 2");
    }
}
