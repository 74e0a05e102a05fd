//! Many warehouses stepped in one call, optionally each with its task monitor and shaped reward.
//!
//! This is the Rust side of `tp2p.gym.WarehouseVectorEnv`: one call steps every environment
//! (Minigrid's rules in [`Warehouse::step`], its view in [`Warehouse::observe`]), labels the step
//! with the warehouse's labeling function L, and takes the product step of every consumer
//! ([`ProductRule::step`]: the monitor of `sigma_max`, Def. 4.3, and the shaping term of
//! Def. 4.7 or the potential rule, [`RewardShaper`]). Warehouse events outside the task's
//! vocabulary follow the task's [`UnknownEvent`] rule. Python releases the GIL around it. Episodes reset in gymnasium's `NEXT_STEP` autoreset mode: the step after a
//! terminal one resets that environment, ignores its action and reports reward 0.
//!
//! Layouts: `reset(seed)` gives environment `i` the layout of `Warehouse::from_seed(seed + i)`
//! (the reference's `env.reset(seed=seed + i)`, gymnasium's seeding of vector envs), unless a
//! fixed layout seed is set; later episodes draw their layout seeds from a `ChaCha8Rng` per
//! environment seeded the same way, so a run is reproducible from its seed.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use tp2p_monitor::{
    AcceptingWfa, EnvStep, EpisodeEnd, Event, Monitor, ProductRule, RewardShaper, UnknownEvent,
};

use crate::CAPACITY as HOST_CAPACITY;
use tp2p_warehouse::{Action, Config, EVENTS, Observation, State, VIEW, Warehouse, WarehouseError};

/// Bytes of one observation image (`VIEW × VIEW × 3`).
pub const IMAGE_LEN: usize = VIEW * VIEW * 3;

/// Worker threads step at least this many environments each (fewer are not worth a thread).
pub const MIN_ENVS_PER_THREAD: usize = 128;

/// Event code in [`Batch::event`] for "no event" (ε).
pub const NO_EVENT: i16 = -1;

/// What the environments can be asked to do wrongly.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VectorError {
    /// The warehouse configuration is invalid.
    #[error(transparent)]
    Warehouse(#[from] WarehouseError),
    /// No environments.
    #[error("num_envs must be at least 1")]
    NoEnvs,
    /// `n_actions` is neither 6 nor 7.
    #[error("n_actions = {0}: expected 6 (the paper's actions) or 7 (with Minigrid's `done`)")]
    Actions(u8),
    /// One action per environment is needed.
    #[error("actions: expected {expected} values (one per environment), got {found}")]
    ActionCount {
        /// `num_envs`.
        expected: usize,
        /// Given.
        found: usize,
    },
    /// An action index outside the action space.
    #[error("actions[{index}] = {value}: expected an integer in 0..{n_actions}")]
    Action {
        /// Position in the batch.
        index: usize,
        /// The value.
        value: i64,
        /// The action space size.
        n_actions: u8,
    },
    /// The task does not know a warehouse event and the rule refuses such events.
    #[error(
        "task vocabulary lacks the warehouse event(s) {missing}; compile the task with \
         events=tp2p.gym.WAREHOUSE_EVENTS or pass unknown=\"off-task\" or \"ignore\""
    )]
    MissingEvents {
        /// The missing names, comma-separated.
        missing: String,
    },
}

/// The monitor side of a vector environment: `sigma_max`, the warehouse events as task events
/// (by the [`UnknownEvent`] rule), and the product rule (shaper, end at completion).
#[derive(Debug, Clone)]
pub struct TaskSpec {
    wfa: AcceptingWfa<HOST_CAPACITY>,
    /// `map[e]` is the task event for warehouse event `e` (its own, [`Event::OTHER`] or ε).
    map: [Event; EVENTS.len()],
    rule: ProductRule,
}

impl TaskSpec {
    /// Pairs the task (its vocabulary names events) with a shaper; warehouse events outside
    /// the vocabulary follow `unknown`; `terminate_on_done` ends an episode at completion.
    ///
    /// # Errors
    /// [`VectorError::MissingEvents`] under [`UnknownEvent::Error`] when the vocabulary lacks
    /// warehouse events.
    pub fn new(
        wfa: AcceptingWfa<HOST_CAPACITY>,
        vocabulary: &[String],
        shaper: RewardShaper,
        unknown: UnknownEvent,
        terminate_on_done: bool,
    ) -> Result<Self, VectorError> {
        let mut map = [Event::EPSILON; EVENTS.len()];
        let mut missing = Vec::new();
        for (slot, name) in map.iter_mut().zip(EVENTS) {
            let id = vocabulary.iter().position(|v| v == name);
            let known = id.and_then(|i| u16::try_from(i).ok()).map(Event::new);
            match unknown.resolve(known) {
                Some(e) => *slot = e,
                None => missing.push(name),
            }
        }
        if !missing.is_empty() {
            return Err(VectorError::MissingEvents {
                missing: missing.join(", "),
            });
        }
        Ok(Self {
            wfa,
            map,
            rule: ProductRule::new(Some(shaper), terminate_on_done),
        })
    }

    /// `n`, the length of `sigma_max`.
    pub fn len(&self) -> u16 {
        self.wfa.len()
    }

    /// Always `false`: a task has at least one event.
    pub fn is_empty(&self) -> bool {
        self.wfa.is_empty()
    }
}

/// The outputs of one batched call, one entry (or [`IMAGE_LEN`] bytes) per environment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Batch {
    /// Observation images, `(num_envs, 7, 7, 3)` in C order.
    pub image: Vec<u8>,
    /// Headings (Minigrid's direction index).
    pub direction: Vec<u8>,
    /// Reward: the environment's plus the shaping term.
    pub reward: Vec<f64>,
    /// The environment's own reward.
    pub env_reward: Vec<f64>,
    /// The shaping term (0 without a task).
    pub shaping: Vec<f64>,
    /// Episode ended.
    pub terminated: Vec<bool>,
    /// Step limit reached.
    pub truncated: Vec<bool>,
    /// Hidden ground truth stage 0..=6.
    pub stage: Vec<u8>,
    /// Warehouse event index of the step (into `EVENTS`), or [`NO_EVENT`].
    pub event: Vec<i16>,
    /// Monitor progress `k` after the step (0 without a task).
    pub progress: Vec<u16>,
}

/// One environment's outputs of a call besides its observation.
#[derive(Debug, Clone, Copy)]
struct Scalars {
    env_reward: f64,
    shaping: f64,
    terminated: bool,
    truncated: bool,
    stage: u8,
    event: i16,
    progress: u16,
}

impl Scalars {
    /// A fresh episode: reward 0, nothing happened.
    const START: Self = Self {
        env_reward: 0.0,
        shaping: 0.0,
        terminated: false,
        truncated: false,
        stage: 0,
        event: NO_EVENT,
        progress: 0,
    };
}

impl Batch {
    fn new(n: usize) -> Self {
        Self {
            image: vec![0; n * IMAGE_LEN],
            direction: vec![0; n],
            reward: vec![0.0; n],
            env_reward: vec![0.0; n],
            shaping: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            stage: vec![0; n],
            event: vec![NO_EVENT; n],
            progress: vec![0; n],
        }
    }

    fn columns(&mut self) -> Columns<'_> {
        Columns {
            image: &mut self.image,
            direction: &mut self.direction,
            reward: &mut self.reward,
            env_reward: &mut self.env_reward,
            shaping: &mut self.shaping,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            stage: &mut self.stage,
            event: &mut self.event,
            progress: &mut self.progress,
        }
    }
}

/// The columns of a [`Batch`] for a range of environments, so that worker threads write their
/// part in place.
struct Columns<'a> {
    image: &'a mut [u8],
    direction: &'a mut [u8],
    reward: &'a mut [f64],
    env_reward: &'a mut [f64],
    shaping: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
    stage: &'a mut [u8],
    event: &'a mut [i16],
    progress: &'a mut [u16],
}

/// `v` split after `n` entries (or at its end).
fn split<T>(v: &mut [T], n: usize) -> (&mut [T], &mut [T]) {
    let n = n.min(v.len());
    v.split_at_mut(n)
}

impl Columns<'_> {
    /// The first `n` environments and the rest.
    fn split_at(self, n: usize) -> (Self, Self) {
        let (image, image2) = split(self.image, n * IMAGE_LEN);
        let (direction, direction2) = split(self.direction, n);
        let (reward, reward2) = split(self.reward, n);
        let (env_reward, env_reward2) = split(self.env_reward, n);
        let (shaping, shaping2) = split(self.shaping, n);
        let (terminated, terminated2) = split(self.terminated, n);
        let (truncated, truncated2) = split(self.truncated, n);
        let (stage, stage2) = split(self.stage, n);
        let (event, event2) = split(self.event, n);
        let (progress, progress2) = split(self.progress, n);
        (
            Self {
                image,
                direction,
                reward,
                env_reward,
                shaping,
                terminated,
                truncated,
                stage,
                event,
                progress,
            },
            Columns {
                image: image2,
                direction: direction2,
                reward: reward2,
                env_reward: env_reward2,
                shaping: shaping2,
                terminated: terminated2,
                truncated: truncated2,
                stage: stage2,
                event: event2,
                progress: progress2,
            },
        )
    }

    /// Writes environment `i`'s outputs.
    fn put(&mut self, i: usize, obs: &Observation, s: &Scalars) {
        if let Some(dst) = self.image.get_mut(i * IMAGE_LEN..(i + 1) * IMAGE_LEN) {
            dst.copy_from_slice(&obs.image);
        }
        let cells = (
            self.direction.get_mut(i),
            self.reward.get_mut(i),
            self.env_reward.get_mut(i),
            self.shaping.get_mut(i),
            self.terminated.get_mut(i),
            self.truncated.get_mut(i),
            self.stage.get_mut(i),
            self.event.get_mut(i),
            self.progress.get_mut(i),
        );
        if let (
            Some(d),
            Some(r),
            Some(er),
            Some(sh),
            Some(te),
            Some(tr),
            Some(st),
            Some(ev),
            Some(pr),
        ) = cells
        {
            *d = obs.direction.index();
            *r = s.env_reward + s.shaping;
            *er = s.env_reward;
            *sh = s.shaping;
            *te = s.terminated;
            *tr = s.truncated;
            *st = s.stage;
            *ev = s.event;
            *pr = s.progress;
        }
    }
}

#[derive(Debug, Clone)]
struct Slot {
    world: Warehouse,
    state: State,
    rng: ChaCha8Rng,
    /// The last step ended the episode: the next one resets.
    needs_reset: bool,
    monitor: Option<Box<Monitor<HOST_CAPACITY>>>,
    /// The last observation and the state it shows (`None` after a change of world).
    seen: Option<(State, Observation)>,
}

impl Slot {
    /// `world.observe(&state)`, reusing the last observation when the state shows the same
    /// thing: `observe` is pure and ignores `step_count` and `stage`, and many steps change
    /// nothing else (a blocked move, a pickup facing nothing: about half of random actions).
    fn observe(&mut self) -> &Observation {
        let shown = State {
            step_count: 0,
            stage: 0,
            ..self.state
        };
        if self.seen.as_ref().is_some_and(|(s, _)| *s != shown) {
            self.seen = None;
        }
        let (world, state) = (&self.world, &self.state);
        &self
            .seen
            .get_or_insert_with(|| (shown, world.observe(state)))
            .1
    }

    /// A new world: the cached observation no longer applies.
    fn set_world(&mut self, world: Warehouse) {
        self.world = world;
        self.seen = None;
    }
}

/// `num_envs` warehouses with their monitors.
#[derive(Debug, Clone)]
pub struct VecWarehouse {
    config: Config,
    layout_seed: Option<u64>,
    n_actions: u8,
    task: Option<TaskSpec>,
    slots: Vec<Slot>,
    threads: usize,
}

impl VecWarehouse {
    /// `num_envs` environments of `config` (layouts from [`VecWarehouse::reset`]'s seed, or
    /// always `layout_seed`'s), with `n_actions` actions and an optional task.
    ///
    /// # Errors
    /// [`VectorError`] for an invalid configuration, no environments or a bad `n_actions`.
    pub fn new(
        num_envs: usize,
        config: Config,
        layout_seed: Option<u64>,
        n_actions: u8,
        task: Option<TaskSpec>,
    ) -> Result<Self, VectorError> {
        if num_envs == 0 {
            return Err(VectorError::NoEnvs);
        }
        if !(6..=7).contains(&n_actions) {
            return Err(VectorError::Actions(n_actions));
        }
        let world = Warehouse::from_config_seed(config.clone(), layout_seed.unwrap_or(0))?;
        let slot = Slot {
            state: world.reset(),
            world,
            rng: ChaCha8Rng::seed_from_u64(0),
            needs_reset: false,
            monitor: task.as_ref().map(|t| Box::new(t.wfa.monitor())),
            seen: None,
        };
        Ok(Self {
            config,
            layout_seed,
            n_actions,
            task,
            slots: vec![slot; num_envs],
            threads: 1,
        })
    }

    /// The number of environments.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always `false`: there is at least one environment.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The task, if any.
    pub fn task(&self) -> Option<&TaskSpec> {
        self.task.as_ref()
    }

    /// The warehouse and state of environment `i`.
    pub fn get(&self, i: usize) -> Option<(&Warehouse, &State)> {
        self.slots.get(i).map(|s| (&s.world, &s.state))
    }

    fn layout(&self, seed: u64) -> Warehouse {
        // The configuration was checked in `new`, so this cannot fail; fall back to the default
        // task rather than panic.
        Warehouse::from_config_seed(self.config.clone(), self.layout_seed.unwrap_or(seed))
            .unwrap_or_else(|_| Warehouse::from_seed(seed))
    }

    /// Steps on up to `threads` worker threads (at least [`MIN_ENVS_PER_THREAD`] environments
    /// each); 1, the default, steps on the caller's thread. The result does not depend on it.
    #[must_use]
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// Starts every environment; environment `i` is seeded with `seed + i`.
    pub fn reset(&mut self, seed: u64) -> Batch {
        let worlds: Vec<Warehouse> = (0..self.len() as u64)
            .map(|i| self.layout(seed.wrapping_add(i)))
            .collect();
        let mut out = Batch::new(self.len());
        let mut cols = out.columns();
        for (i, (slot, world)) in self.slots.iter_mut().zip(worlds).enumerate() {
            slot.rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(i as u64));
            slot.set_world(world);
            Self::restart(slot, i, &mut cols);
        }
        out
    }

    /// A new episode in `slot` on its current world: start state, fresh monitor.
    fn restart(slot: &mut Slot, i: usize, cols: &mut Columns<'_>) {
        slot.state = slot.world.reset();
        slot.needs_reset = false;
        if let Some(m) = slot.monitor.as_mut() {
            m.reset();
        }
        cols.put(i, slot.observe(), &Scalars::START);
    }

    /// Checks the actions and converts them.
    fn actions(&self, actions: &[i64]) -> Result<Vec<Action>, VectorError> {
        if actions.len() != self.len() {
            return Err(VectorError::ActionCount {
                expected: self.len(),
                found: actions.len(),
            });
        }
        actions
            .iter()
            .enumerate()
            .map(|(index, &value)| {
                u8::try_from(value)
                    .ok()
                    .filter(|&a| a < self.n_actions)
                    .and_then(Action::from_index)
                    .ok_or(VectorError::Action {
                        index,
                        value,
                        n_actions: self.n_actions,
                    })
            })
            .collect()
    }

    /// One step of every environment (see the module docs for autoreset). Nothing changes on
    /// error.
    ///
    /// # Errors
    /// [`VectorError::ActionCount`] or [`VectorError::Action`] naming the first bad entry.
    pub fn step(&mut self, actions: &[i64]) -> Result<Batch, VectorError> {
        let actions = self.actions(actions)?;
        let fixed = self.layout_seed.is_some();
        let (config, task) = (&self.config, self.task.as_ref());
        let step = |slots: &mut [Slot], acts: &[Action], mut cols: Columns<'_>| {
            for (i, (slot, &a)) in slots.iter_mut().zip(acts).enumerate() {
                Self::step_slot(slot, config, fixed, task, a, i, &mut cols);
            }
        };
        let mut out = Batch::new(self.len());
        let chunks = self
            .threads
            .min(self.slots.len() / MIN_ENVS_PER_THREAD)
            .max(1);
        if chunks == 1 {
            step(&mut self.slots, &actions, out.columns());
            return Ok(out);
        }
        let size = self.slots.len().div_ceil(chunks);
        std::thread::scope(|scope| {
            let mut rest = out.columns();
            for (slots, acts) in self.slots.chunks_mut(size).zip(actions.chunks(size)) {
                let (cols, tail) = rest.split_at(slots.len());
                rest = tail;
                scope.spawn(move || step(slots, acts, cols));
            }
        });
        Ok(out)
    }

    /// One environment's step, or its reset if the last step ended the episode.
    fn step_slot(
        slot: &mut Slot,
        config: &Config,
        fixed: bool,
        task: Option<&TaskSpec>,
        a: Action,
        i: usize,
        cols: &mut Columns<'_>,
    ) {
        if slot.needs_reset {
            if !fixed {
                let seed = slot.rng.next_u64();
                if let Ok(w) = Warehouse::from_config_seed(config.clone(), seed) {
                    slot.set_world(w);
                }
            }
            return Self::restart(slot, i, cols);
        }
        let t = slot.world.step(&slot.state, a);
        let event = slot.world.label(&slot.state, a, &t.state);
        slot.state = t.state;
        let mut end = EpisodeEnd::from_flags(t.terminated, t.truncated);
        let (mut shaping, mut progress) = (0.0, 0);
        if let (Some(task), Some(m)) = (task, slot.monitor.as_mut()) {
            let e = event
                .and_then(|e| task.map.get(usize::from(e.index())).copied())
                .unwrap_or(Event::EPSILON);
            // Mapped ids are the task's own, OTHER or ε, so the monitor accepts them.
            if let Ok(p) = task.rule.step(m, e, EnvStep { reward: 0.0, end }) {
                (shaping, end) = (p.reward.shaping, p.end);
            }
            progress = m.progress();
        }
        let terminated = end == EpisodeEnd::Terminated;
        slot.needs_reset = end.is_done();
        let scalars = Scalars {
            env_reward: t.reward,
            shaping,
            terminated,
            truncated: t.truncated,
            stage: t.state.stage,
            event: event.map_or(NO_EVENT, |e| i16::from(e.index())),
            progress,
        };
        cols.put(i, slot.observe(), &scalars);
    }
}

impl tp2p_fault::Classify for VectorError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

#[cfg(test)]
// Rewards here are exact sums of the paper's constants, so they are compared exactly.
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use tp2p_monitor::{Params, StepKind};
    use tp2p_task::compile;
    use tp2p_warehouse::TRUE_TASK;

    fn task(unknown: UnknownEvent, vocab_all: bool) -> Result<TaskSpec, VectorError> {
        let seq: Vec<String> = TRUE_TASK.iter().map(|e| e.name().to_owned()).collect();
        let extra: Vec<String> = if vocab_all {
            EVENTS.iter().map(|&s| s.to_owned()).collect()
        } else {
            Vec::new()
        };
        let c = compile(&seq, &extra, Params::paper()).unwrap();
        TaskSpec::new(
            c.wfa().clone(),
            c.vocabulary(),
            RewardShaper::paper(1.0, 0.1).unwrap(),
            unknown,
            false,
        )
    }

    #[test]
    fn batch_matches_single_warehouses_step_by_step() {
        let mut v = VecWarehouse::new(
            3,
            Config::default(),
            None,
            6,
            Some(task(UnknownEvent::Error, true).unwrap()),
        )
        .unwrap();
        let first = v.reset(40);
        // Independent reference: one Warehouse per seed, stepped by hand.
        let worlds: Vec<Warehouse> = (40..43).map(Warehouse::from_seed).collect();
        let mut states: Vec<State> = worlds.iter().map(Warehouse::reset).collect();
        for (i, w) in worlds.iter().enumerate() {
            assert_eq!(
                &first.image[i * IMAGE_LEN..(i + 1) * IMAGE_LEN],
                &w.observe(&states[i]).image[..]
            );
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let acts: Vec<i64> = (0..3).map(|_| i64::from(rng.next_u32() % 6)).collect();
            let out = v.step(&acts).unwrap();
            for (i, w) in worlds.iter().enumerate() {
                if out.terminated[i] || out.truncated[i] {
                    return; // autoreset draws a new layout; the prefix was compared
                }
                let a = Action::from_index(u8::try_from(acts[i]).unwrap()).unwrap();
                let t = w.step(&states[i], a);
                let ev = w.label(&states[i], a, &t.state);
                states[i] = t.state;
                assert_eq!(out.env_reward[i], t.reward);
                assert_eq!(out.event[i], ev.map_or(NO_EVENT, |e| i16::from(e.index())));
                assert_eq!(
                    &out.image[i * IMAGE_LEN..(i + 1) * IMAGE_LEN],
                    &w.observe(&states[i]).image[..]
                );
            }
        }
    }

    #[test]
    fn shaping_follows_an_independent_monitor() {
        // Reference: the compiled task's own monitor, stepped with the event's name.
        let seq: Vec<String> = TRUE_TASK.iter().map(|e| e.name().to_owned()).collect();
        let all: Vec<String> = EVENTS.iter().map(|&s| s.to_owned()).collect();
        let c = compile(&seq, &all, Params::paper()).unwrap();
        let mut m = c.wfa().monitor();
        let mut v = VecWarehouse::new(
            1,
            Config::default(),
            Some(3),
            6,
            Some(task(UnknownEvent::Error, true).unwrap()),
        )
        .unwrap();
        v.reset(0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut events = 0;
        for _ in 0..5000 {
            let out = v.step(&[i64::from(rng.next_u32() % 6)]).unwrap();
            if out.terminated[0] || out.truncated[0] {
                break;
            }
            let e = match out.event[0] {
                NO_EVENT => Event::EPSILON,
                e => c.event(EVENTS[usize::try_from(e).unwrap()]).unwrap(),
            };
            let kind = m.step(e).unwrap().kind;
            let expect = match kind {
                StepKind::Advanced => 1.0,
                StepKind::Deviated => -0.1,
                StepKind::Epsilon => 0.0,
            };
            events += usize::from(out.event[0] != NO_EVENT);
            assert_eq!(out.shaping[0], expect);
            assert_eq!(out.progress[0], m.progress());
            assert_eq!(out.reward[0], out.env_reward[0] + out.shaping[0]);
        }
        assert!(events > 0);
    }

    #[test]
    fn events_outside_the_vocabulary_follow_the_rule() {
        // The vocabulary is the true task's five events only; room and box events are not in it.
        let seq: Vec<String> = TRUE_TASK.iter().map(|e| e.name().to_owned()).collect();
        let c = compile(&seq, &[], Params::paper()).unwrap();
        let outside = |e: i16| {
            usize::try_from(e)
                .ok()
                .is_some_and(|i| !seq.iter().any(|n| n == EVENTS[i]))
        };
        for (rule, want) in [(UnknownEvent::OffTask, -0.1), (UnknownEvent::Ignore, 0.0)] {
            let spec = TaskSpec::new(
                c.wfa().clone(),
                c.vocabulary(),
                RewardShaper::paper(1.0, 0.1).unwrap(),
                rule,
                false,
            )
            .unwrap();
            let mut v = VecWarehouse::new(8, Config::default(), None, 6, Some(spec)).unwrap();
            v.reset(11);
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let mut seen = 0;
            for _ in 0..3000 {
                let acts: Vec<i64> = (0..8).map(|_| i64::from(rng.next_u32() % 6)).collect();
                let out = v.step(&acts).unwrap();
                for i in 0..8 {
                    if outside(out.event[i]) {
                        seen += 1;
                        assert_eq!(out.shaping[i], want, "{rule}");
                    }
                }
            }
            assert!(seen > 0, "random actions emit room events");
        }
    }

    #[test]
    fn threads_do_not_change_the_result() {
        let make = |threads| {
            VecWarehouse::new(
                300,
                Config::default(),
                None,
                6,
                Some(task(UnknownEvent::Error, true).unwrap()),
            )
            .unwrap()
            .with_threads(threads)
        };
        let (mut one, mut three) = (make(1), make(3));
        assert_eq!(one.reset(9), three.reset(9));
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..700 {
            let acts: Vec<i64> = (0..300).map(|_| i64::from(rng.next_u32() % 6)).collect();
            assert_eq!(one.step(&acts).unwrap(), three.step(&acts).unwrap());
        }
    }

    #[test]
    fn bad_input_is_an_error_naming_the_entry() {
        let mut v = VecWarehouse::new(2, Config::default(), None, 6, None).unwrap();
        v.reset(0);
        let e = v.step(&[0, 6]).unwrap_err();
        assert_eq!(e.to_string(), "actions[1] = 6: expected an integer in 0..6");
        assert!(matches!(
            v.step(&[0]),
            Err(VectorError::ActionCount {
                expected: 2,
                found: 1
            })
        ));
        assert!(matches!(
            VecWarehouse::new(0, Config::default(), None, 6, None),
            Err(VectorError::NoEnvs)
        ));
        let e = task(UnknownEvent::Error, false).unwrap_err().to_string();
        assert!(e.contains("enter_room2"), "{e}");
        assert!(task(UnknownEvent::Ignore, false).is_ok());
        assert!(task(UnknownEvent::OffTask, false).is_ok());
    }

    #[test]
    fn next_step_autoreset() {
        let mut v = VecWarehouse::new(1, Config::default(), None, 6, None).unwrap();
        v.reset(5);
        // Toggle destroys nothing useful; walk until truncation (660 steps of turning left).
        let mut steps = 0;
        loop {
            let out = v.step(&[0]).unwrap();
            steps += 1;
            if out.truncated[0] {
                break;
            }
        }
        assert_eq!(steps, 660);
        let out = v.step(&[2]).unwrap();
        assert!(!out.truncated[0] && !out.terminated[0]);
        assert_eq!(out.reward[0], 0.0);
        let (_, s) = v.get(0).unwrap();
        assert_eq!(s.step_count, 0, "the action after the end was the reset");
    }
}
