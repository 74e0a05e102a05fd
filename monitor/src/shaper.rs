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
//!   when `R` already defines the task and the monitor should only speed learning up. Pass
//!   `terminal = true` on the last step of an episode so that `Φ = 0` there (the condition for
//!   policy invariance in episodic tasks); the shaping terms then telescope to `−Φ(k_0) = 0`
//!   from the start state in the undiscounted case.
//!
//! Either way the shaping term and the environment reward are reported separately in [`Reward`].

use crate::{ScoreChange, ShapeError, Step};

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

    /// The shaped reward for one monitor step of a task of length `n`. `terminal` marks the
    /// last transition of an episode (used by the potential rule only).
    pub fn reward(&self, env: f64, step: &Step, n: u16, terminal: bool) -> Reward {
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
                let next = if terminal { 0.0 } else { phi(step.to) };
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
