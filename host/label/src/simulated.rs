//! A **simulated** human who compares rollouts (Alg. 1 line 2), with the teacher models of
//! B-Pref (Lee et al., 2021, "B-Pref: Benchmarking Preference-Based Reinforcement Learning"),
//! answering through the same [`Session`](crate::Session) as a person ([`Simulated`] is an
//! [`Answerer`]).
//!
//! The simulated human secretly scores a rollout by its *hidden return*, a number per rollout
//! id that it is given and that no person sees (a rollout file's `hidden.return`; for the
//! warehouse, the ground-truth stage at the end: how many sub-tasks of the true ordered task
//! were done, in order). So it prefers behaviours that do more of the true task.
//! Given two rollouts with returns `r_a`, `r_b` it answers like B-Pref's scripted teacher:
//! 1. **skip** if both returns are below `skip_below` (neither shows anything useful);
//! 2. **equal** (a tie) if `|r_a − r_b| ≤ equal_within`;
//! 3. otherwise prefer `a` with probability `σ((r_a − r_b)/T)` (Bradley–Terry with
//!    temperature `T`; `T = 0` is B-Pref's perfectly rational `β = ∞`: always the higher
//!    return, a tie when equal);
//! 4. then flip the answer with probability `mistake`.
//!
//! The [presets](Preset) are B-Pref's teachers (myopic is left out: the hidden return here is
//! a final score, not a sum over steps), plus two members of a careless crowd (issue 21): one
//! who reads the task backwards (95 % flipped) and one who answers at random (50 %).

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::session::{Answerer, Verdict};

/// B-Pref's scripted teachers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Always right: the higher hidden return, a tie when equal.
    Oracle,
    /// Bradley–Terry answers with temperature 1 (B-Pref's "stoc", `β = 1`).
    Noisy,
    /// The oracle, but 10 % of answers flipped (B-Pref's "mistake", `ε = 0.1`).
    Mistake,
    /// The oracle, but skips pairs where both returns are 0 (B-Pref's "skip").
    Skip,
    /// The oracle, but a tie when the returns differ by at most 1 (B-Pref's "equal").
    Equal,
    /// Reads the task backwards: the oracle with 95 % of answers flipped (issue 21's crowd).
    Backwards,
    /// Answers at random: the oracle with half of the answers flipped (a spammer).
    Random,
}

impl Preset {
    /// All presets.
    pub const ALL: [Self; 7] = [
        Self::Oracle,
        Self::Noisy,
        Self::Mistake,
        Self::Skip,
        Self::Equal,
        Self::Backwards,
        Self::Random,
    ];

    /// Its name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Oracle => "oracle",
            Self::Noisy => "noisy",
            Self::Mistake => "mistake",
            Self::Skip => "skip",
            Self::Equal => "equal",
            Self::Backwards => "backwards",
            Self::Random => "random",
        }
    }
}

/// The simulated human's parameters (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimulatedHuman {
    /// Which preset these came from.
    pub preset: Preset,
    /// Bradley–Terry temperature `T ≥ 0`; 0 is perfectly rational.
    pub temperature: f64,
    /// Probability of flipping an answer.
    pub mistake: f64,
    /// Skip a pair when both returns are below this (`None`: never skip).
    pub skip_below: Option<f64>,
    /// Tie when the returns differ by at most this.
    pub equal_within: f64,
}

impl SimulatedHuman {
    /// The preset's parameters.
    pub const fn preset(preset: Preset) -> Self {
        let oracle = Self {
            preset,
            temperature: 0.0,
            mistake: 0.0,
            skip_below: None,
            equal_within: 0.0,
        };
        match preset {
            Preset::Oracle => oracle,
            Preset::Noisy => Self {
                temperature: 1.0,
                ..oracle
            },
            Preset::Mistake => Self {
                mistake: 0.1,
                ..oracle
            },
            Preset::Skip => Self {
                skip_below: Some(0.5),
                ..oracle
            },
            Preset::Equal => Self {
                equal_within: 1.0,
                ..oracle
            },
            Preset::Backwards => Self {
                mistake: 0.95,
                ..oracle
            },
            Preset::Random => Self {
                mistake: 0.5,
                ..oracle
            },
        }
    }

    /// The simulated answer to "which of `a` (left) and `b` (right) is better?", given their
    /// hidden returns.
    pub fn answer(&self, ra: f64, rb: f64, rng: &mut impl Rng) -> Verdict {
        if self.skip_below.is_some_and(|t| ra < t && rb < t) {
            return Verdict::Skip;
        }
        if (ra - rb).abs() <= self.equal_within {
            return Verdict::Equal;
        }
        let first = if self.temperature > 0.0 {
            let p = 1.0 / (1.0 + (-(ra - rb) / self.temperature).exp());
            rng.random_bool(p.clamp(0.0, 1.0))
        } else {
            ra > rb
        };
        let flip = self.mistake > 0.0 && rng.random_bool(self.mistake.clamp(0.0, 1.0));
        // Exclusive or: a mistake flips the answer.
        if first ^ flip {
            Verdict::Left
        } else {
            Verdict::Right
        }
    }

    /// The annotator name written with its answers: `simulated-<preset>`.
    pub fn annotator(&self) -> String {
        format!("simulated-{}", self.preset.name())
    }
}

/// The answers' stream of `seed`: stream 2 shares no draws with a session's choices (stream
/// 0) or a study's rollouts (stream 1).
pub fn answer_rng(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(2);
    rng
}

/// A [`SimulatedHuman`] answering a [`Session`](crate::Session)'s questions about rollouts by
/// id, from their hidden returns.
#[derive(Debug, Clone)]
pub struct Simulated {
    human: SimulatedHuman,
    returns: HashMap<usize, f64>,
    rng: ChaCha8Rng,
}

impl Simulated {
    /// `human` judging rollouts whose hidden returns are `returns` (`(rollout id, return)`),
    /// drawing its noise from `rng`. A question about an id without a return is skipped.
    pub fn new(
        human: SimulatedHuman,
        returns: impl IntoIterator<Item = (usize, f64)>,
        rng: ChaCha8Rng,
    ) -> Self {
        Self {
            human,
            returns: returns.into_iter().collect(),
            rng,
        }
    }

    /// The simulated human's parameters.
    pub fn human(&self) -> &SimulatedHuman {
        &self.human
    }
}

impl Answerer for Simulated {
    fn annotator(&self) -> String {
        self.human.annotator()
    }

    fn answer(&mut self, left: usize, right: usize) -> Verdict {
        let (Some(&a), Some(&b)) = (self.returns.get(&left), self.returns.get(&right)) else {
            return Verdict::Skip;
        };
        self.human.answer(a, b, &mut self.rng)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // rates of 0 and 1 are exact
mod tests {
    use super::*;

    fn rate(h: &SimulatedHuman, a: u8, b: u8, want: Verdict) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 20_000;
        (0..n)
            .filter(|_| h.answer(f64::from(a), f64::from(b), &mut rng) == want)
            .count() as f64
            / f64::from(n)
    }

    #[test]
    fn presets_answer_as_b_pref_defines_them() {
        let oracle = SimulatedHuman::preset(Preset::Oracle);
        assert_eq!(rate(&oracle, 5, 2, Verdict::Left), 1.0);
        assert_eq!(rate(&oracle, 2, 5, Verdict::Right), 1.0);
        assert_eq!(rate(&oracle, 3, 3, Verdict::Equal), 1.0);
        // Bradley–Terry, T = 1: P(first) = σ(1) for a one-stage difference.
        let noisy = SimulatedHuman::preset(Preset::Noisy);
        let p = rate(&noisy, 3, 2, Verdict::Left);
        assert!((p - 1.0 / (1.0 + (-1.0f64).exp())).abs() < 0.015, "{p}");
        let mistake = SimulatedHuman::preset(Preset::Mistake);
        let p = rate(&mistake, 6, 0, Verdict::Right);
        assert!((p - 0.1).abs() < 0.01, "{p}");
        let skip = SimulatedHuman::preset(Preset::Skip);
        assert_eq!(rate(&skip, 0, 0, Verdict::Skip), 1.0);
        assert_eq!(rate(&skip, 1, 0, Verdict::Left), 1.0);
        let equal = SimulatedHuman::preset(Preset::Equal);
        assert_eq!(rate(&equal, 3, 2, Verdict::Equal), 1.0);
        assert_eq!(rate(&equal, 4, 2, Verdict::Left), 1.0);
        let backwards = SimulatedHuman::preset(Preset::Backwards);
        let p = rate(&backwards, 6, 0, Verdict::Right);
        assert!((p - 0.95).abs() < 0.01, "{p}");
        let random = SimulatedHuman::preset(Preset::Random);
        let p = rate(&random, 6, 0, Verdict::Right);
        assert!((p - 0.5).abs() < 0.015, "{p}");
    }

    #[test]
    fn the_answerer_reads_returns_by_id_and_skips_unknown_ids() {
        let mut who = Simulated::new(
            SimulatedHuman::preset(Preset::Oracle),
            [(7, 1.0), (9, 4.0)],
            answer_rng(0),
        );
        assert_eq!(who.annotator(), "simulated-oracle");
        assert_eq!(who.answer(7, 9), Verdict::Right);
        assert_eq!(who.answer(9, 7), Verdict::Left);
        assert_eq!(who.answer(9, 8), Verdict::Skip);
    }
}
