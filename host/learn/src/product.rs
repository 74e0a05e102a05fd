//! The product of an environment with the accepting WFA of `sigma_max` (paper Def. 4.5, for a
//! stochastic robot: Alg. 1 lines 8–11), and the arms of the study.
//!
//! A product state is the environment's state plus the monitor's progress `k` (the WFA state
//! `e_k`). Each environment step's label is fed to the monitor ([`tp2p_monitor::Monitor::step`]);
//! the learner's reward is the environment's plus a shaping term from [`RewardShaper`]: Def. 4.7
//! (`+r_p` when the score rose, `−r_c` when it fell) or potential-based (`γΦ(k') − Φ(k)`).
//! Whether the learner *sees* `k` and whether it gets the shaping are the two things the arms
//! vary, so the study can say which part of the WFA helps.

use serde::{Deserialize, Serialize};
use tp2p_monitor::{
    AcceptingWfa, EnvStep, EpisodeEnd, Event, Monitor, ProductRule, RewardShaper, UnknownEvent,
};

use crate::LearnError;
use crate::env::{Env, Outcome};

/// Longest `sigma_max` a [`Task`] holds (the host's task capacity).
pub const CAPACITY: usize = 1024;

/// A compiled task: the accepting WFA of `sigma_max` and the names of its event ids.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    vocabulary: Vec<String>,
    wfa: AcceptingWfa<CAPACITY>,
}

impl Task {
    /// `wfa`, whose event `i` is named `vocabulary[i]`.
    pub fn new(vocabulary: Vec<String>, wfa: AcceptingWfa<CAPACITY>) -> Self {
        Self { vocabulary, wfa }
    }

    /// `sigma_max` by name.
    pub fn sigma_max(&self) -> Vec<&str> {
        self.wfa
            .sigma_max()
            .iter()
            .map(|e| {
                self.vocabulary
                    .get(usize::from(e.id()))
                    .map_or("?", String::as_str)
            })
            .collect()
    }

    /// Length `n` of `sigma_max`.
    pub fn len(&self) -> u16 {
        self.wfa.len()
    }

    /// Whether `sigma_max` is empty.
    pub fn is_empty(&self) -> bool {
        self.wfa.is_empty()
    }

    /// The event `name` stands for in the task's vocabulary, or `None`.
    pub fn event(&self, name: &str) -> Option<Event> {
        let i = self.vocabulary.iter().position(|v| v == name)?;
        Some(Event::new(u16::try_from(i).ok()?))
    }

    /// The names of the task's events; `vocabulary()[i]` names event `i`.
    pub fn vocabulary(&self) -> &[String] {
        &self.vocabulary
    }

    /// `name` by the rule `unknown` ([`UnknownEvent::resolve`]): its event if the vocabulary
    /// has it, else [`Event::OTHER`], ε, or `None` (refused).
    pub fn resolve(&self, name: &str, unknown: UnknownEvent) -> Option<Event> {
        unknown.resolve(self.event(name))
    }

    /// Checks that every event of `sigma_max` is among `emitted` (else the task could never
    /// advance).
    ///
    /// # Errors
    /// [`LearnError::UnknownEvent`] naming the first one missing.
    pub fn check_emitted(&self, emitted: &[String]) -> Result<&Self, LearnError> {
        let missing = self
            .sigma_max()
            .into_iter()
            .find(|s| !emitted.iter().any(|n| n == s));
        match missing {
            Some(event) => Err(LearnError::UnknownEvent {
                event: event.to_owned(),
                known: emitted.join(", "),
            }),
            None => Ok(self),
        }
    }

    /// Every name of `emitted` by the rule `unknown`.
    ///
    /// # Errors
    /// [`LearnError::OutsideVocabulary`] listing the names refused under
    /// [`UnknownEvent::Error`].
    pub fn resolve_all(
        &self,
        emitted: &[String],
        unknown: UnknownEvent,
    ) -> Result<Vec<Event>, LearnError> {
        let map: Vec<Option<Event>> = emitted.iter().map(|n| self.resolve(n, unknown)).collect();
        let refused: Vec<&str> = emitted
            .iter()
            .zip(&map)
            .filter(|(_, e)| e.is_none())
            .map(|(n, _)| n.as_str())
            .collect();
        if !refused.is_empty() {
            return Err(LearnError::OutsideVocabulary {
                events: refused.join(", "),
                known: self.vocabulary.join(", "),
            });
        }
        Ok(map.into_iter().flatten().collect())
    }
}

/// One arm of the study: what the learner sees and what it is paid.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantArray,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Arm {
    /// The observation and the environment's reward (no WFA).
    Plain,
    /// Observation + WFA state, environment reward + Def. 4.7's `±r_p/r_c` (the paper's setup).
    WfaPaper,
    /// Observation + WFA state, environment reward + potential-based shaping.
    WfaPotential,
    /// Observation + WFA state, environment reward only: the memory without the shaping.
    WfaState,
    /// Observation only, environment reward + Def. 4.7: the shaping without the memory.
    ShapingOnly,
}

impl Arm {
    /// All arms, in the order of the study's tables.
    pub const ALL: &[Self] = <Self as strum::VariantArray>::VARIANTS;

    /// Its name on the command line and in files (`plain`, `wfa-paper`, ...; `FromStr` reads
    /// it back). Derived (strum), as serde's and clap's are, so the three cannot drift.
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// Whether the learner sees the WFA state.
    pub const fn sees_state(self) -> bool {
        matches!(self, Self::WfaPaper | Self::WfaPotential | Self::WfaState)
    }

    /// Whether the arm uses a task at all.
    pub const fn needs_task(self) -> bool {
        !matches!(self, Self::Plain)
    }
}

impl std::fmt::Display for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The shaping constants shared by the arms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShapingParams {
    /// Def. 4.7's progress bonus.
    pub r_p: f64,
    /// Def. 4.7's off-task penalty.
    pub r_c: f64,
    /// The potential at completion, `Φ(n)`.
    pub potential_scale: f64,
    /// The learner's discount (the potential rule needs it).
    pub gamma: f64,
}

impl Default for ShapingParams {
    /// `r_p = 1`, `r_c = 0.1` (the pilot's working values; 0.1/0.1 was too weak), `Φ(n) = 5`
    /// (about `n·r_p` for the warehouse's task), `γ = 0.99`.
    fn default() -> Self {
        Self {
            r_p: 1.0,
            r_c: 0.1,
            potential_scale: 5.0,
            gamma: 0.99,
        }
    }
}

impl ShapingParams {
    /// The shaper `arm` uses, if any.
    ///
    /// # Errors
    /// [`LearnError::Shaping`] for constants the monitor refuses.
    pub fn shaper(&self, arm: Arm) -> Result<Option<RewardShaper>, LearnError> {
        let s = match arm {
            Arm::Plain | Arm::WfaState => return Ok(None),
            Arm::WfaPaper | Arm::ShapingOnly => RewardShaper::paper(self.r_p, self.r_c),
            Arm::WfaPotential => RewardShaper::potential(self.gamma, self.potential_scale),
        };
        s.map(Some).map_err(LearnError::Shaping)
    }
}

/// What one product step gave the learner.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProductStep {
    /// The environment's outcome.
    pub outcome: Outcome,
    /// The shaping term (0 without shaping).
    pub shaping: f64,
    /// The monitor's progress after the step (0 without a task).
    pub progress: u16,
    /// How the step left the episode ([`EpisodeEnd::from_flags`] of the outcome).
    pub end: EpisodeEnd,
}

impl ProductStep {
    /// What the learner is paid: environment reward plus shaping.
    pub fn reward(&self) -> f64 {
        self.outcome.reward + self.shaping
    }

    /// Whether the episode ended (either way).
    pub fn done(&self) -> bool {
        self.end.is_done()
    }
}

/// The task side of one product environment: the monitor of `sigma_max`, the arm's rule for
/// pricing its steps ([`ProductRule`], the one product step of every consumer) and what the
/// learner sees of it. [`Product`] pairs it with an [`Env`]; a batch stepped elsewhere (the
/// Python learner's environments) keeps one per environment.
#[derive(Debug, Clone)]
pub struct TaskState {
    monitor: Option<Monitor<CAPACITY>>,
    wfa: Option<AcceptingWfa<CAPACITY>>,
    rule: ProductRule,
    /// The last step's event and the progress before it (for counterfactual experiences).
    last: (Event, u16),
    sees_state: bool,
    n: u16,
}

impl TaskState {
    /// The task side for `arm`.
    ///
    /// # Errors
    /// [`LearnError::NoTask`] if the arm needs a task and none is given;
    /// [`LearnError::Shaping`] for bad constants.
    pub fn new(arm: Arm, task: Option<&Task>, shaping: &ShapingParams) -> Result<Self, LearnError> {
        if arm.needs_task() && task.is_none() {
            return Err(LearnError::NoTask(arm));
        }
        Ok(Self {
            monitor: task.map(|t| t.wfa.monitor()),
            wfa: task.map(|t| t.wfa.clone()),
            rule: ProductRule::new(shaping.shaper(arm)?, false),
            last: (Event::EPSILON, 0),
            sees_state: arm.sees_state() && task.is_some(),
            n: task.map_or(0, Task::len),
        })
    }

    /// Length of the WFA-state part of the observation: `n + 1` if the arm sees it, else 0.
    pub fn obs_len(&self) -> usize {
        if self.sees_state {
            usize::from(self.n) + 1
        } else {
            0
        }
    }

    /// Whether the observation includes the WFA state.
    pub fn sees_state(&self) -> bool {
        self.sees_state
    }

    /// Length of `sigma_max` (0 without a task).
    pub fn task_len(&self) -> u16 {
        self.n
    }

    /// Back to `e_0`, for a new episode.
    pub fn reset(&mut self) {
        if let Some(m) = &mut self.monitor {
            m.reset();
        }
    }

    /// The monitor's progress `k` (0 without a task).
    pub fn progress(&self) -> u16 {
        self.monitor.as_ref().map_or(0, Monitor::progress)
    }

    /// Writes the one-hot of `k` into `out` ([`TaskState::obs_len`] values; nothing if 0).
    pub fn write_state(&self, out: &mut [f32], k: u16) {
        out.fill(0.0);
        if let Some(x) = out.get_mut(usize::from(k)) {
            *x = 1.0;
        }
    }

    /// Writes the current WFA-state part of the observation.
    pub fn observe(&self, out: &mut [f32]) {
        self.write_state(out, self.progress());
    }

    /// One product step: the environment's `outcome`, labelled `event` (already resolved with
    /// the task's [`tp2p_monitor::UnknownEvent`] rule), steps the monitor, and the arm's shaper
    /// prices the monitor's step ([`ProductRule::step`]).
    pub fn step(&mut self, outcome: Outcome, event: Event) -> ProductStep {
        let end = EpisodeEnd::from_flags(outcome.terminated, outcome.truncated);
        let Some(m) = &mut self.monitor else {
            return ProductStep {
                outcome,
                end,
                ..ProductStep::default()
            };
        };
        let before = m.progress();
        self.last = (event, before);
        let env = EnvStep {
            reward: outcome.reward,
            end,
        };
        // Events come resolved against the task's vocabulary, so the monitor accepts them; a
        // refusal would be a bug, and is priced as ε rather than a panic.
        let p = self
            .rule
            .step(m, event, env)
            .unwrap_or_else(|_| self.rule.epsilon(before, self.n, env));
        ProductStep {
            outcome,
            shaping: p.reward.shaping,
            progress: p.step.to,
            end: p.end,
        }
    }

    /// The progress before the last step.
    pub fn last_from(&self) -> u16 {
        self.last.1
    }

    /// The last step seen from every WFA state `k` (`0..=n`): `(k, k', reward)` with `k'` where
    /// the automaton would have gone on the same event and the reward the rule would have paid.
    pub fn counterfactuals(&self, real: &ProductStep, out: &mut Vec<(u16, u16, f64)>) {
        out.clear();
        let Some(wfa) = &self.wfa else { return };
        let env = EnvStep {
            reward: real.outcome.reward,
            end: EpisodeEnd::from_flags(real.outcome.terminated, real.outcome.truncated),
        };
        for k in 0..=self.n {
            if let Ok(p) = self.rule.step_from(wfa, k, self.last.0, env) {
                out.push((k, p.step.to, p.reward.total()));
            }
        }
    }
}

/// An environment in product with a task's monitor, configured for one arm.
#[derive(Debug, Clone)]
pub struct Product<E> {
    env: E,
    task: TaskState,
    /// Environment event index → monitor event, by the task's [`UnknownEvent`] rule.
    map: Vec<Event>,
}

impl<E: Env> Product<E> {
    /// `env` in product with `task` for `arm`; event names the task does not know follow
    /// `unknown`.
    ///
    /// # Errors
    /// [`LearnError::NoTask`] if the arm needs a task and none is given;
    /// [`LearnError::UnknownEvent`] if `sigma_max` names an event the environment never emits
    /// (it could never advance); [`LearnError::OutsideVocabulary`] if the environment emits
    /// names the task does not know and `unknown` is [`UnknownEvent::Error`];
    /// [`LearnError::Shaping`] for bad constants.
    pub fn new(
        env: E,
        arm: Arm,
        task: Option<&Task>,
        shaping: &ShapingParams,
        unknown: UnknownEvent,
    ) -> Result<Self, LearnError> {
        let state = TaskState::new(arm, task, shaping)?;
        let names = env.events();
        let map = match task {
            Some(t) => t.check_emitted(&names)?.resolve_all(&names, unknown)?,
            None => vec![Event::EPSILON; names.len()],
        };
        Ok(Self {
            env,
            task: state,
            map,
        })
    }

    /// Observation length: the environment's, plus `n + 1` for the one-hot WFA state.
    pub fn obs_len(&self) -> usize {
        self.env.obs_len() + self.task.obs_len()
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.env.n_actions()
    }

    /// Whether the observation includes the WFA state.
    pub fn sees_state(&self) -> bool {
        self.task.sees_state()
    }

    /// The progress before the last step.
    pub fn last_from(&self) -> u16 {
        self.task.last_from()
    }

    /// Overwrites the WFA-state part of a product observation with the one-hot of `k`.
    pub fn set_state_part(&self, obs: &mut [f32], k: u16) {
        if let Some(part) = obs.get_mut(self.env.obs_len()..) {
            self.task.write_state(part, k);
        }
    }

    /// The last step seen from every WFA state (see [`TaskState::counterfactuals`]).
    pub fn counterfactuals(&self, real: &ProductStep, out: &mut Vec<(u16, u16, f64)>) {
        self.task.counterfactuals(real, out);
    }

    /// Length of `sigma_max` (0 without a task).
    pub fn task_len(&self) -> u16 {
        self.task.task_len()
    }

    /// Starts an episode on layout `layout_seed`, with the monitor at `e_0`.
    pub fn reset(&mut self, layout_seed: u64) {
        self.env.reset(layout_seed);
        self.task.reset();
    }

    /// Writes the product observation into `out` (`obs_len` values).
    pub fn observe(&self, out: &mut [f32]) {
        let (env_part, wfa_part) = out.split_at_mut(self.env.obs_len());
        self.env.observe(env_part);
        self.task.observe(wfa_part);
    }

    /// One product step: the environment moves, its label steps the monitor, the shaper prices
    /// the monitor's step.
    pub fn step(&mut self, action: usize, rng: &mut rand_chacha::ChaCha8Rng) -> ProductStep {
        let outcome = self.env.step(action, rng);
        let e = outcome
            .event
            .and_then(|i| self.map.get(i).copied())
            .unwrap_or(Event::EPSILON);
        self.task.step(outcome, e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Corridor;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use tp2p_monitor::Params;

    fn corridor_task() -> Task {
        let wfa = AcceptingWfa::new(&[Event::new(0), Event::new(1)], 2, Params::paper()).unwrap();
        Task::new(vec!["left_end".into(), "right_end".into()], wfa)
    }

    /// Walks the corridor (length 5, start cell 1+seed%3) with `actions`; returns the shaping
    /// terms and the final observation.
    fn walk(arm: Arm, shaping: &ShapingParams, actions: &[usize]) -> (Vec<f64>, Vec<f32>) {
        let task = corridor_task();
        let mut p = Product::new(
            Corridor::new(5, 100, 0.0),
            arm,
            Some(&task),
            shaping,
            UnknownEvent::OffTask,
        )
        .unwrap();
        p.reset(0); // start at cell 1
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let terms = actions
            .iter()
            .map(|&a| p.step(a, &mut rng).shaping)
            .collect();
        let mut obs = vec![0.0; p.obs_len()];
        p.observe(&mut obs);
        (terms, obs)
    }

    #[test]
    fn paper_shaping_pays_progress_and_charges_deviations() {
        let sp = ShapingParams {
            r_p: 1.0,
            r_c: 0.25,
            ..ShapingParams::default()
        };
        // From cell 1: right ×3 reaches the right end first (off-task), left ×4 the left end
        // (progress), right ×4 the right end (progress, done).
        let mut acts = vec![1, 1, 1];
        acts.extend([0; 4]);
        acts.extend([1; 4]);
        let (terms, obs) = walk(Arm::WfaPaper, &sp, &acts);
        let want = [0.0, 0.0, -0.25, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(terms.len(), want.len());
        for (g, w) in terms.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{terms:?}");
        }
        // The WFA part of the observation is the one-hot of k = 2 (after the 5 cells).
        assert_eq!(&obs[5..], &[0.0, 0.0, 1.0]);
    }

    #[test]
    fn potential_shaping_telescopes_to_zero_over_an_episode() {
        let sp = ShapingParams {
            gamma: 1.0,
            potential_scale: 3.0,
            ..ShapingParams::default()
        };
        let mut acts = vec![0; 2];
        acts.extend([1; 4]);
        let (terms, _) = walk(Arm::WfaPotential, &sp, &acts);
        assert!((terms[0] - 1.5).abs() < 1e-12, "{terms:?}"); // Φ(1) − Φ(0) = 3/2
        // The last step reaches k = 2 but ends the episode, so Φ = 0 there: −Φ(1).
        assert!((terms[5] + 1.5).abs() < 1e-12, "{terms:?}");
        assert!(terms.iter().sum::<f64>().abs() < 1e-12, "{terms:?}");
    }

    #[test]
    fn arms_control_what_is_seen_and_paid() {
        let sp = ShapingParams::default();
        let (terms, obs) = walk(Arm::WfaState, &sp, &[0, 0]);
        assert!(terms.iter().all(|&t| t == 0.0));
        assert_eq!(obs.len(), 5 + 3);
        let (terms, obs) = walk(Arm::ShapingOnly, &sp, &[0, 0]);
        assert!((terms[0] - sp.r_p).abs() < 1e-12);
        assert_eq!(obs.len(), 5);
        let env = Corridor::new(5, 10, 0.0);
        assert!(matches!(
            Product::new(env.clone(), Arm::WfaPaper, None, &sp, UnknownEvent::OffTask),
            Err(LearnError::NoTask(Arm::WfaPaper))
        ));
        let wfa = AcceptingWfa::new(&[Event::new(0)], 1, Params::paper()).unwrap();
        let bad = Task::new(vec!["fly".into()], wfa);
        let e =
            Product::new(env, Arm::WfaPaper, Some(&bad), &sp, UnknownEvent::OffTask).unwrap_err();
        assert!(e.to_string().contains("`fly`"), "{e}");
    }

    #[test]
    fn env_events_outside_the_vocabulary_follow_the_rule() {
        // The task knows only `right_end`; the corridor also emits `left_end`.
        let wfa = AcceptingWfa::new(&[Event::new(0)], 1, Params::paper()).unwrap();
        let task = Task::new(vec!["right_end".into()], wfa);
        let sp = ShapingParams {
            r_c: 0.25,
            ..ShapingParams::default()
        };
        let first_step = |rule| {
            let env = Corridor::new(5, 100, 0.0);
            let mut p = Product::new(env, Arm::WfaPaper, Some(&task), &sp, rule)?;
            p.reset(0); // cell 1: one step left enters the left end
            Ok::<_, LearnError>(p.step(0, &mut ChaCha8Rng::seed_from_u64(0)).shaping)
        };
        assert!((first_step(UnknownEvent::OffTask).unwrap() + 0.25).abs() < 1e-12);
        assert!(first_step(UnknownEvent::Ignore).unwrap().abs() < 1e-12);
        let e = first_step(UnknownEvent::Error).unwrap_err().to_string();
        assert!(e.contains("left_end") && e.contains("right_end"), "{e}");
    }

    #[test]
    fn counterfactuals_replay_the_event_from_every_wfa_state() {
        let task = corridor_task();
        let sp = ShapingParams {
            r_p: 1.0,
            r_c: 0.5,
            ..ShapingParams::default()
        };
        let mut p = Product::new(
            Corridor::new(5, 100, 0.0),
            Arm::WfaPaper,
            Some(&task),
            &sp,
            UnknownEvent::OffTask,
        )
        .unwrap();
        p.reset(0);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let step = p.step(0, &mut rng); // into the left end: event left_end
        let mut cf = Vec::new();
        p.counterfactuals(&step, &mut cf);
        assert_eq!(cf, vec![(0, 1, 1.0), (1, 1, -0.5), (2, 2, -0.5)]);
        assert_eq!(p.last_from(), 0);
    }
}
