//! Candidate behaviours for people to compare (Alg. 1 line 1): warehouse rollouts that do
//! different orderings of the sub-tasks, some of them failing.
//!
//! Each rollout aims at an *intended ordering*: the true task's order with probability
//! [`RolloutConfig::p_true_order`], else a random selection of the task's events in random
//! order. The planner ([`crate::plan`], exact objective) drives the robot along the longest
//! prefix of that ordering it can follow; with a per-step probability of a random action
//! (drawn per rollout from [`RolloutConfig::noise_levels`]) the robot takes one
//! instead and replans from where it is. So rollouts differ in ordering, in completeness and in
//! accidental extra events. The file format, JSON Lines with one rollout per line, is
//! specified in `docs/rollouts.md`; it is what a labelling UI reads.

use std::io::{BufRead, Write};

use rand::Rng;
use rand::seq::{IndexedRandom, SliceRandom};
use serde::{Deserialize, Serialize};
use tp2p_monitor::{AcceptingWfa, Event, Params};

use crate::plan::warehouse::WarehouseSystem;
use crate::plan::{EventMap, PlanConfig, PlanOutcome, TransitionSystem, plan};
use crate::warehouse::{Action, Dir, DoorState, Place, Pos, State, TRUE_TASK, Warehouse};

/// The version of the rollout format written to each line (`"format"`).
pub const ROLLOUT_FORMAT: &str = "tp2p-rollout/1";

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

/// One event of a rollout and the step that caused it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TimedEvent {
    /// 1-based step index (the event happened on the `t`-th action).
    pub t: usize,
    /// Its name.
    pub event: String,
}

/// The state after `t` actions (`t = 0` is the reset state).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    /// Actions taken so far.
    pub t: usize,
    /// What can be seen.
    pub state: View,
}

/// What a person watching sees of an environment state: everything but the hidden
/// ground-truth stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct View {
    /// Agent cell.
    pub agent: Pos,
    /// Agent heading.
    pub dir: Dir,
    /// The door.
    pub door: DoorState,
    /// The key.
    pub key: Place,
    /// The box.
    #[serde(rename = "box")]
    pub box_place: Place,
    /// Steps taken.
    pub step_count: u32,
}

impl From<&State> for View {
    fn from(s: &State) -> Self {
        Self {
            agent: s.agent,
            dir: s.dir,
            door: s.door,
            key: s.key,
            box_place: s.box_place,
            step_count: s.step_count,
        }
    }
}

/// The simulated ground truth of a rollout. A labelling UI must not show it: it is what the
/// simulated human secretly scores by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hidden {
    /// The environment's stage at the end (sub-tasks of the true ordered task done, in order).
    pub stage: u8,
    /// Whether the true task was completed.
    pub task_done: bool,
}

/// One rollout, one line of `rollouts.jsonl` (see `docs/rollouts.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rollout {
    /// [`ROLLOUT_FORMAT`].
    pub format: String,
    /// Index in its file, from 0.
    pub id: usize,
    /// The environment (grid size, layout, `max_steps`), so frames can be drawn.
    pub env: Warehouse,
    /// The ordering the generator aimed at.
    pub intended: Vec<String>,
    /// Per-step probability of a random action.
    pub noise: f64,
    /// The actions, in order.
    pub actions: Vec<Action>,
    /// The events, with the step that caused each.
    pub events: Vec<TimedEvent>,
    /// The word (events in order, ε removed): what people's judgments are about.
    pub word: Vec<String>,
    /// `actions.len() + 1` frames: the reset state, then the state after each action.
    pub frames: Vec<Frame>,
    /// The episode ended (success or a wrong box pickup).
    pub terminated: bool,
    /// The environment's step limit was reached.
    pub truncated: bool,
    /// Simulated ground truth (not for display).
    pub hidden: Hidden,
}

/// The exact plan for `word` from `start`, as actions; `None` if no run follows it exactly.
fn plan_word(system: &WarehouseSystem<'_>, start: &State, word: &[&str]) -> Option<Vec<Action>> {
    let names = system.events();
    let ids: Option<Vec<Event>> = word
        .iter()
        .map(|w| {
            let i = names.iter().position(|n| n == w)?;
            Some(Event::new(u16::try_from(i).ok()?))
        })
        .collect();
    let n = u16::try_from(names.len()).ok()?;
    let wfa = AcceptingWfa::<16>::new(&ids?, n, Params::paper()).ok()?;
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
    let recorder = WarehouseSystem::with_observed(env, &config.observed);
    let names = recorder.events();
    let mut s = env.reset();
    let mut frames = vec![Frame {
        t: 0,
        state: View::from(&s),
    }];
    let mut actions = Vec::new();
    let mut events = Vec::new();
    let (mut terminated, mut truncated) = (false, false);
    // Progress along the intended ordering (greedy prefix match, as the monitor counts).
    let mut k = 0;
    let mut queue: Vec<Action> = Vec::new();
    let mut stuck = false;
    while actions.len() < config.max_steps && !terminated && !truncated {
        let a = if rng.random_bool(noise.clamp(0.0, 1.0)) {
            queue.clear(); // replan after the slip
            Action::PAPER
                .choose(rng)
                .copied()
                .unwrap_or(Action::Forward)
        } else {
            if queue.is_empty() {
                if k >= intended.len() || stuck {
                    break;
                }
                match plan_longest_prefix(&system, &s, intended.get(k..).unwrap_or_default()) {
                    Some(p) if !p.is_empty() => {
                        queue = p;
                        queue.reverse();
                    }
                    // Nothing of the rest can be done from here: wander a little and stop.
                    _ => {
                        stuck = true;
                        let n = rng.random_range(3..=12);
                        queue = (0..n)
                            .filter_map(|_| Action::PAPER.choose(rng).copied())
                            .collect();
                    }
                }
            }
            match queue.pop() {
                Some(a) => a,
                None => break,
            }
        };
        let t = env.step(&s, a);
        actions.push(a);
        if let Some(i) = recorder.observe_event(&s, a, &t.state) {
            let name = names.get(i).copied().unwrap_or("?");
            if intended.get(k) == Some(&name) {
                k += 1;
            }
            events.push(TimedEvent {
                t: actions.len(),
                event: name.to_owned(),
            });
        }
        s = t.state;
        terminated = t.terminated;
        truncated = t.truncated;
        frames.push(Frame {
            t: actions.len(),
            state: View::from(&s),
        });
    }
    Rollout {
        format: ROLLOUT_FORMAT.to_owned(),
        id,
        env: env.clone(),
        intended: intended.iter().map(|&e| e.to_owned()).collect(),
        noise,
        actions,
        word: events.iter().map(|e| e.event.clone()).collect(),
        events,
        frames,
        terminated,
        truncated,
        hidden: Hidden {
            stage: env.stage(&s),
            task_done: env.task_done(&s),
        },
    }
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

/// Writes rollouts as JSON Lines.
///
/// # Errors
/// I/O errors of `out`.
pub fn write_jsonl(rollouts: &[Rollout], out: &mut impl Write) -> std::io::Result<()> {
    for r in rollouts {
        serde_json::to_writer(&mut *out, r)?;
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// Reads rollouts written by [`write_jsonl`]; errors name the 1-based line.
///
/// # Errors
/// An I/O error, or a line that is not a rollout (with the line number in the message).
pub fn read_jsonl(input: impl BufRead) -> std::io::Result<Vec<Rollout>> {
    let mut out = Vec::new();
    for (i, line) in input.lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let r: Rollout = serde_json::from_str(&line).map_err(|e| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("line {}: {e}", i + 1),
            )
        })?;
        out.push(r);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn rollouts_replay_and_round_trip() {
        let env = Warehouse::from_seed(3);
        let mut rng = StdRng::seed_from_u64(9);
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
        let back = read_jsonl(buf.as_slice()).unwrap();
        assert_eq!(back, rollouts);
        // The file a labelling UI reads hides the ground truth from the frames.
        for line in String::from_utf8(buf.clone()).unwrap().lines() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            for f in v["frames"].as_array().unwrap() {
                assert!(f["state"].get("stage").is_none(), "{f}");
            }
        }
        let err = read_jsonl("{\"format\": 1}\n".as_bytes()).unwrap_err();
        assert!(err.to_string().starts_with("line 1: "), "{err}");
    }

    #[test]
    fn generation_is_seeded() {
        let env = Warehouse::fixed();
        let a = generate(
            &env,
            &RolloutConfig::default(),
            &mut StdRng::seed_from_u64(1),
        );
        let b = generate(
            &env,
            &RolloutConfig::default(),
            &mut StdRng::seed_from_u64(1),
        );
        assert_eq!(a, b);
    }
}
