//! Reward shaping from the monitor (Def. 4.7), and a potential-based alternative.
//!
//! # Which one?
//! - [`Shaping::Paper`] is Def. 4.7: `r = R(s) + r_p` if the score rose, `R(s) − r_c` if it
//!   fell, `R(s)` if unchanged. It gives dense, easy-to-read feedback, but it is not
//!   potential-based: a policy can farm `r_p` only by progressing, yet the off-task penalty
//!   changes which environment-optimal behaviour is optimal (e.g. it punishes necessary detours
//!   that emit events). Use it when the monitor's task *is* the objective (the environment
//!   reward is 0 or only a success bonus), as in the paper.
//! - [`Shaping::Potential`] is `F = γ Φ(k') − Φ(k)` with `Φ(k) = scale · k / n` (Ng, Harada &
//!   Russell 1999). It provably keeps the optimal policies of the environment reward `R`; use it
//!   when `R` already defines the task and the monitor should only speed learning up.
//!
//! # Episode ends ([`EpisodeEnd`])
//! Each step says how the episode stands after it, as Gymnasium's `terminated`/`truncated`
//! do. The potential rule sets `Φ(k') = 0` only at [`EpisodeEnd::Terminated`], a terminal
//! state (the condition for policy invariance in episodic tasks: the terms telescope to
//! `−Φ(k_0) = 0` from the start state in the undiscounted case). A time-out
//! ([`EpisodeEnd::Truncated`]) is not a terminal state (Pardo et al., 2018, "Time limits in
//! reinforcement learning"): the shaping stays `γΦ(k') − Φ(k)`, and a learner keeps policy
//! invariance by bootstrapping the value of the state it was cut off in, as tp2p's PPO and
//! Stable-Baselines3 do. Def. 4.7's rule does not look at the end.
//!
//! Either way the shaping term and the environment reward are reported separately in [`Reward`].

use crate::{ScoreChange, ShapeError, Step};

/// How an episode stands after a step (Gymnasium's `terminated` / `truncated` as one value).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EpisodeEnd {
    /// The episode goes on.
    #[default]
    Running,
    /// It ended in a terminal state of the environment (success or failure).
    Terminated,
    /// It was cut off (a time limit) in a state that is not terminal.
    Truncated,
}

impl EpisodeEnd {
    /// From Gymnasium's two flags; `terminated` wins when both are set (the state is terminal
    /// whatever the clock says).
    pub const fn from_flags(terminated: bool, truncated: bool) -> Self {
        match (terminated, truncated) {
            (true, _) => Self::Terminated,
            (false, true) => Self::Truncated,
            (false, false) => Self::Running,
        }
    }

    /// Whether the episode ended, either way.
    pub const fn is_done(self) -> bool {
        !matches!(self, Self::Running)
    }
}

/// The shaping rule and its constants.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Shaping {
    /// Def. 4.7: `+r_p` when the score rose, `−r_c` when it fell.
    Paper {
        /// Progress bonus `r_p >= 0`.
        r_p: f64,
        /// Off-task penalty `r_c >= 0`.
        r_c: f64,
    },
    /// `F = γ Φ(k') − Φ(k)`, `Φ(k) = scale · k / n`.
    Potential {
        /// The learner's discount `γ` in `(0, 1]`; it must match the learner's.
        gamma: f64,
        /// `Φ` at completion.
        scale: f64,
    },
}

/// A shaped reward, split so a learner can log both parts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Reward {
    /// `R(s)`, as given.
    pub env: f64,
    /// The shaping term.
    pub shaping: f64,
}

impl Reward {
    /// `env + shaping`.
    pub fn total(&self) -> f64 {
        self.env + self.shaping
    }
}

/// Computes shaped rewards; validated once, then infallible per step.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RewardShaper {
    shaping: Shaping,
}

impl RewardShaper {
    /// Def. 4.7 with progress bonus `r_p` and off-task penalty `r_c`.
    ///
    /// # Errors
    /// [`ShapeError::Bonus`] unless both are finite and `>= 0`.
    pub fn paper(r_p: f64, r_c: f64) -> Result<Self, ShapeError> {
        Self::new(Shaping::Paper { r_p, r_c })
    }

    /// Potential-based shaping with discount `gamma` and `Φ(n) = scale`.
    ///
    /// # Errors
    /// [`ShapeError::Gamma`] unless `0 < gamma <= 1`; [`ShapeError::Scale`] if not finite.
    pub fn potential(gamma: f64, scale: f64) -> Result<Self, ShapeError> {
        Self::new(Shaping::Potential { gamma, scale })
    }

    /// Validates `shaping`.
    ///
    /// # Errors
    /// As [`RewardShaper::paper`] and [`RewardShaper::potential`].
    pub fn new(shaping: Shaping) -> Result<Self, ShapeError> {
        match shaping {
            Shaping::Paper { r_p, r_c } => {
                if !(r_p.is_finite() && r_p >= 0.0 && r_c.is_finite() && r_c >= 0.0) {
                    return Err(ShapeError::Bonus);
                }
            }
            Shaping::Potential { gamma, scale } => {
                if !(gamma > 0.0 && gamma <= 1.0) {
                    return Err(ShapeError::Gamma);
                }
                if !scale.is_finite() {
                    return Err(ShapeError::Scale);
                }
            }
        }
        Ok(Self { shaping })
    }

    /// The rule in use.
    pub const fn shaping(&self) -> Shaping {
        self.shaping
    }

    /// The shaped reward for one monitor step of a task of length `n`, the episode standing at
    /// `end` after it (the potential rule only looks at it: see [the module docs](self)).
    pub fn reward(&self, env: f64, step: &Step, n: u16, end: EpisodeEnd) -> Reward {
        let shaping = match self.shaping {
            Shaping::Paper { r_p, r_c } => Self::paper_term(r_p, r_c, step.kind.score_change()),
            Shaping::Potential { gamma, scale } => {
                let phi = |k: u16| {
                    if n == 0 {
                        0.0
                    } else {
                        scale * f64::from(k) / f64::from(n)
                    }
                };
                let next = match end {
                    EpisodeEnd::Terminated => 0.0,
                    EpisodeEnd::Running | EpisodeEnd::Truncated => phi(step.to),
                };
                gamma * next - phi(step.from)
            }
        };
        Reward { env, shaping }
    }

    /// Def. 4.7 for any automaton, from the direction of its score change (for a
    /// [`DenseWfa`](crate::DenseWfa) use [`ScoreChange::between`]). `None` for the potential
    /// rule, which needs progress rather than a score.
    pub fn reward_for_change(&self, env: f64, change: ScoreChange) -> Option<Reward> {
        match self.shaping {
            Shaping::Paper { r_p, r_c } => Some(Reward {
                env,
                shaping: Self::paper_term(r_p, r_c, change),
            }),
            Shaping::Potential { .. } => None,
        }
    }

    fn paper_term(r_p: f64, r_c: f64, change: ScoreChange) -> f64 {
        match change {
            ScoreChange::Rose => r_p,
            ScoreChange::Fell => -r_c,
            ScoreChange::Unchanged => 0.0,
        }
    }
}
