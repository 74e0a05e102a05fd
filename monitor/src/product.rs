//! One step of the product of an environment with the accepting WFA (Def. 4.5), priced by a
//! shaper (Def. 4.7 or the potential rule): the one function the planner's product, the
//! learner's product, the vector environment, Python's `TaskMonitor` and the IPC daemon step
//! with, so that they cannot disagree on progress, step kind, shaping or episode end.
//!
//! The inputs are what every consumer has: the step's event, already resolved from its name
//! with the one [`UnknownEvent`](crate::UnknownEvent) rule (a name outside the vocabulary is
//! [`Event::OTHER`], ε, or refused before it gets here), and the environment's outcome
//! ([`EnvStep`]: its reward and [`EpisodeEnd`]). A [`ProductRule`] holds what differs between
//! consumers: the shaper (none for a planner, which prices steps by its own objective) and
//! whether completing `sigma_max` ends the episode.
//!
//! ```
//! use tp2p_monitor::{AcceptingWfa, EnvStep, EpisodeEnd, Event, Params, ProductRule, RewardShaper, StepKind};
//! let wfa = AcceptingWfa::<8>::new(&[Event::new(0), Event::new(1)], 2, Params::paper())?;
//! let rule = ProductRule::new(Some(RewardShaper::paper(1.0, 0.1)?), true);
//! let mut m = wfa.monitor();
//! let s = rule.step(&mut m, Event::OTHER, EnvStep::running(0.0))?; // off-task
//! assert_eq!((s.step.kind, s.reward.shaping), (StepKind::Deviated, -0.1));
//! rule.step(&mut m, Event::new(0), EnvStep::running(0.0))?;
//! let s = rule.step(&mut m, Event::new(1), EnvStep::running(0.5))?;
//! // Completing sigma_max ends the episode under this rule; the env's reward is kept apart.
//! assert_eq!((s.end, s.reward.env, s.reward.shaping), (EpisodeEnd::Terminated, 0.5, 1.0));
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```

use crate::{
    AcceptingWfa, EpisodeEnd, Event, Monitor, Reward, RewardShaper, Step, StepError, StepKind,
};

/// What the environment said about one step: its reward and how the episode stands.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EnvStep {
    /// The environment's reward `R(s, a, s')`.
    pub reward: f64,
    /// How the episode stands after the step, by the environment's rules.
    pub end: EpisodeEnd,
}

impl EnvStep {
    /// A step with reward `reward` that did not end the episode.
    pub const fn running(reward: f64) -> Self {
        Self {
            reward,
            end: EpisodeEnd::Running,
        }
    }
}

/// One product step: the monitor's step, the reward split into the environment's part and the
/// shaping term, and how the episode stands after it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProductStep {
    /// What the event did to the monitor (kind, progress before and after).
    pub step: Step,
    /// The environment's reward and the shaping term (0 without a shaper).
    pub reward: Reward,
    /// The episode's end after the step: the environment's, or [`EpisodeEnd::Terminated`]
    /// when the rule ends episodes at completion and `sigma_max` just completed.
    pub end: EpisodeEnd,
}

/// How a consumer prices and ends product steps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProductRule {
    shaper: Option<RewardShaper>,
    end_on_done: bool,
}

impl ProductRule {
    /// Steps priced by `shaper` (`None`: shaping 0); with `end_on_done`, completing `sigma_max`
    /// terminates the episode (Python's `terminate_on_done`).
    pub const fn new(shaper: Option<RewardShaper>, end_on_done: bool) -> Self {
        Self {
            shaper,
            end_on_done,
        }
    }

    /// The shaper, if any.
    pub const fn shaper(&self) -> Option<&RewardShaper> {
        self.shaper.as_ref()
    }

    /// One product step on a running monitor: `event` steps it, then the step is priced.
    ///
    /// # Errors
    /// [`StepError::UnknownEvent`] for an id outside the alphabet (other than
    /// [`Event::OTHER`] and ε); nothing changes then.
    pub fn step<const L: usize>(
        &self,
        monitor: &mut Monitor<L>,
        event: Event,
        env: EnvStep,
    ) -> Result<ProductStep, StepError> {
        let step = monitor.step(event)?;
        Ok(self.price(step, monitor.len(), env))
    }

    /// The same step from progress `k` of `wfa`, without a monitor (a planner's search, or a
    /// counterfactual experience from another WFA state).
    ///
    /// # Errors
    /// As [`ProductRule::step`].
    pub fn step_from<const L: usize>(
        &self,
        wfa: &AcceptingWfa<L>,
        k: u16,
        event: Event,
        env: EnvStep,
    ) -> Result<ProductStep, StepError> {
        let (to, kind) = wfa.next(k, event)?;
        Ok(self.price(Step { kind, from: k, to }, wfa.len(), env))
    }

    /// An ε step at progress `k` of a task of length `n` (nothing happened), priced.
    pub fn epsilon(&self, k: u16, n: u16, env: EnvStep) -> ProductStep {
        let step = Step {
            kind: StepKind::Epsilon,
            from: k,
            to: k,
        };
        self.price(step, n, env)
    }

    /// Prices `step` of a task of length `n`.
    fn price(&self, step: Step, n: u16, env: EnvStep) -> ProductStep {
        let completed = step.kind == StepKind::Advanced && step.to == n;
        let end = if self.end_on_done && completed {
            EpisodeEnd::Terminated
        } else {
            env.end
        };
        let reward = self.shaper.as_ref().map_or(
            Reward {
                env: env.reward,
                shaping: 0.0,
            },
            |s| s.reward(env.reward, &step, n, end),
        );
        ProductStep { step, reward, end }
    }
}

#[cfg(test)]
// The shaping terms here are exact in binary.
#[allow(clippy::float_cmp, clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;
    use crate::Params;

    fn wfa() -> AcceptingWfa<4> {
        AcceptingWfa::new(&[Event::new(0), Event::new(1)], 3, Params::paper()).unwrap()
    }

    #[test]
    fn the_monitor_and_the_stateless_step_agree() {
        let wfa = wfa();
        let rule = ProductRule::new(Some(RewardShaper::potential(0.9, 2.0).unwrap()), false);
        let mut m = wfa.monitor();
        let ends = [
            EpisodeEnd::Running,
            EpisodeEnd::Truncated,
            EpisodeEnd::Terminated,
        ];
        let word = [
            Event::new(2),
            Event::OTHER,
            Event::new(0),
            Event::EPSILON,
            Event::new(1),
        ];
        for (i, &e) in word.iter().enumerate() {
            let env = EnvStep {
                reward: 0.25,
                end: ends[i % 3],
            };
            let k = m.progress();
            let free = rule.step_from(&wfa, k, e, env).unwrap();
            assert_eq!(rule.step(&mut m, e, env).unwrap(), free);
        }
        assert!(m.is_done());
        assert_eq!(m.state().deviations, 2, "id 2 and OTHER are off-task");
    }

    #[test]
    fn potential_rule_zeroes_phi_only_at_termination() {
        // Φ(k) = 2k/2 = k; from k = 0 on the first event of sigma_max.
        let rule = ProductRule::new(Some(RewardShaper::potential(0.5, 2.0).unwrap()), false);
        let at = |end| {
            let env = EnvStep { reward: 0.0, end };
            rule.step_from(&wfa(), 0, Event::new(0), env)
                .unwrap()
                .reward
                .shaping
        };
        assert_eq!(at(EpisodeEnd::Running), 0.5);
        assert_eq!(at(EpisodeEnd::Truncated), 0.5);
        assert_eq!(at(EpisodeEnd::Terminated), 0.0);
    }

    #[test]
    fn completion_ends_the_episode_only_when_asked() {
        let shaper = RewardShaper::potential(1.0, 1.0).unwrap();
        for end_on_done in [false, true] {
            let rule = ProductRule::new(Some(shaper), end_on_done);
            let s = rule
                .step_from(&wfa(), 1, Event::new(1), EnvStep::running(0.0))
                .unwrap();
            let want = if end_on_done {
                EpisodeEnd::Terminated
            } else {
                EpisodeEnd::Running
            };
            assert_eq!(s.end, want);
            // Φ(2) − Φ(1) = 0.5 while running; −Φ(1) at the terminal step.
            assert_eq!(s.reward.shaping, if end_on_done { -0.5 } else { 0.5 });
        }
        let none = ProductRule::default();
        let s = none
            .step_from(&wfa(), 0, Event::new(0), EnvStep::running(3.0))
            .unwrap();
        assert_eq!((s.reward.env, s.reward.shaping), (3.0, 0.0));
        assert!(
            none.step_from(&wfa(), 0, Event::new(3), EnvStep::running(0.0))
                .is_err()
        );
    }
}
