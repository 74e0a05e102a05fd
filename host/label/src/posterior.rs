//! A Gaussian posterior over the Bradley–Terry strengths θ of the candidate words (Sec. 4.1
//! ranks the distinct words by θ; `sigma_max` is the arg-max), cheap enough to update after
//! every answer.
//!
//! Each word has an independent `N(μ_i, s_i)`, starting at the prior `N(0, 1)` (the prior of
//! `tp2p infer`'s default MAP fit, α = 0.5). An answer is absorbed by assumed-density
//! filtering with the probit link `P(i ≻ j) = Φ((θ_i − θ_j)/β)`, `β = 1.702` (the probit that
//! best matches the logistic of Bradley–Terry), i.e. the `TrueSkill` / ASAP update: with
//! `c² = β² + s_i + s_j`, `t = (μ_i − μ_j)/c`,
//! `μ_i += s_i v(t)/c`, `μ_j −= s_j v(t)/c`, `s_i ← s_i (1 − s_i w(t)/c²)`, where
//! `v = φ/Φ` and `w = v (v + t)`. A tie ("equal") is `TrueSkill`'s draw with margin
//! [`DRAW_MARGIN`]. The update costs O(1); undo replays the remaining answers.
//!
//! P(best) is estimated by Monte Carlo draws from the posterior with a fixed seed, so it is a
//! deterministic function of the answers.

// The update is written in the symbols of its derivation (t, c, v, w, s, m).
#![allow(clippy::many_single_char_names)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Probit scale matching the logistic `σ(x) ≈ Φ(x / 1.702)`.
pub const BETA: f64 = 1.702;
/// Half-width of the "equal" band in θ units (a tie means `|θ_i − θ_j| < DRAW_MARGIN`).
pub const DRAW_MARGIN: f64 = 0.5;
/// Draws used for P(best).
pub const P_BEST_DRAWS: usize = 2000;
const P_BEST_SEED: u64 = 0x7470_3270;
/// Variances never shrink below this (keeps the update finite after many answers).
const MIN_VAR: f64 = 1e-4;

/// The standard normal density.
pub fn phi(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// The standard normal distribution function.
pub fn big_phi(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// `v(t) = φ(t)/Φ(t)` and `w(t) = v (v + t)` of a win, stable for very negative `t`.
fn win_vw(t: f64) -> (f64, f64) {
    let denom = big_phi(t);
    let v = if denom < 1e-300 { -t } else { phi(t) / denom };
    (v, (v * (v + t)).clamp(0.0, 1.0))
}

/// `v` and `w` of a draw with margin `eps` (both in units of `c`), `TrueSkill`'s formulas.
fn draw_vw(t: f64, eps: f64) -> (f64, f64) {
    let (a, b) = (eps - t, -eps - t);
    let denom = (big_phi(a) - big_phi(b)).max(1e-300);
    let v = (phi(b) - phi(a)) / denom;
    let w = v * v + (a * phi(a) - b * phi(b)) / denom;
    (v, w.clamp(0.0, 1.0))
}

/// An answer the posterior absorbs: `winner` beat `loser`, or (if `tie`) they were equal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outcome {
    /// The preferred word (the first one, for a tie).
    pub winner: usize,
    /// The other word.
    pub loser: usize,
    /// "Equal".
    pub tie: bool,
}

/// The posterior: one independent Gaussian per word.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    mean: Vec<f64>,
    var: Vec<f64>,
}

impl Posterior {
    /// The prior `N(0, 1)` for `n` words.
    pub fn new(n: usize) -> Self {
        Self {
            mean: vec![0.0; n],
            var: vec![1.0; n],
        }
    }

    /// The prior updated by `outcomes` in order.
    pub fn from_outcomes(n: usize, outcomes: impl IntoIterator<Item = Outcome>) -> Self {
        let mut p = Self::new(n);
        for o in outcomes {
            p.update(o);
        }
        p
    }

    /// Number of words.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// Whether there are no words.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// Posterior means.
    pub fn means(&self) -> &[f64] {
        &self.mean
    }

    /// Posterior variances.
    pub fn variances(&self) -> &[f64] {
        &self.var
    }

    fn get(&self, i: usize) -> (f64, f64) {
        (
            self.mean.get(i).copied().unwrap_or(0.0),
            self.var.get(i).copied().unwrap_or(1.0),
        )
    }

    /// The posterior after `o`, for words `o.winner`, `o.loser`: `((μ_w, s_w), (μ_l, s_l))`.
    fn updated(&self, o: Outcome) -> ((f64, f64), (f64, f64)) {
        let ((mw, sw), (ml, sl)) = (self.get(o.winner), self.get(o.loser));
        let c = (BETA * BETA + sw + sl).sqrt();
        let t = (mw - ml) / c;
        let (v, w) = if o.tie {
            draw_vw(t, DRAW_MARGIN / c)
        } else {
            win_vw(t)
        };
        let shrink = |s: f64| (s * (1.0 - s * w / (c * c))).max(MIN_VAR);
        ((mw + sw * v / c, shrink(sw)), (ml - sl * v / c, shrink(sl)))
    }

    /// Absorbs one answer.
    pub fn update(&mut self, o: Outcome) {
        if o.winner == o.loser || o.winner >= self.len() || o.loser >= self.len() {
            return;
        }
        let ((mw, sw), (ml, sl)) = self.updated(o);
        if let (Some(m), Some(s)) = (self.mean.get_mut(o.winner), self.var.get_mut(o.winner)) {
            (*m, *s) = (mw, sw);
        }
        if let (Some(m), Some(s)) = (self.mean.get_mut(o.loser), self.var.get_mut(o.loser)) {
            (*m, *s) = (ml, sl);
        }
    }

    /// Predicted probability that `a` is preferred to `b` (ties ignored).
    pub fn p_prefers(&self, a: usize, b: usize) -> f64 {
        let ((ma, sa), (mb, sb)) = (self.get(a), self.get(b));
        big_phi((ma - mb) / (BETA * BETA + sa + sb).sqrt())
    }

    /// Expected information gain of asking about `(a, b)`: the expected KL divergence from the
    /// current posterior to the one-step update (as ASAP), over a win of either side.
    pub fn info_gain(&self, a: usize, b: usize) -> f64 {
        let p = self.p_prefers(a, b);
        let kl = |(m1, s1): (f64, f64), (m0, s0): (f64, f64)| {
            0.5 * (s1 / s0 + (m1 - m0).powi(2) / s0 - 1.0 + (s0 / s1).ln())
        };
        let (pa, pb) = (self.get(a), self.get(b));
        let (wa, lb) = self.updated(Outcome {
            winner: a,
            loser: b,
            tie: false,
        });
        let (wb, la) = self.updated(Outcome {
            winner: b,
            loser: a,
            tie: false,
        });
        p * (kl(wa, pa) + kl(lb, pb)) + (1.0 - p) * (kl(wb, pb) + kl(la, pa))
    }

    /// The word with the highest mean (`sigma_max`'s argmax, [`tp2p_bt::argmax`]: lowest index
    /// on ties).
    pub fn leader(&self) -> Option<usize> {
        tp2p_bt::argmax(&self.mean)
    }

    /// One draw of θ from the posterior.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        self.mean
            .iter()
            .zip(&self.var)
            .map(|(&m, &s)| {
                let z: f64 = StandardNormal.sample(rng);
                m + s.sqrt() * z
            })
            .collect()
    }

    /// P(word `i` has the largest θ) for every word, from [`P_BEST_DRAWS`] seeded draws.
    /// Words whose mean is more than 8 standard deviations below the leader's lower bound
    /// are given 0 without being drawn (they cannot win a draw in practice).
    pub fn p_best(&self) -> Vec<f64> {
        let n = self.len();
        let mut out = vec![0.0; n];
        let floor = self
            .mean
            .iter()
            .zip(&self.var)
            .map(|(&m, &s)| m - 8.0 * s.sqrt())
            .fold(f64::NEG_INFINITY, f64::max);
        let live: Vec<usize> = (0..n)
            .filter(|&i| {
                let (m, s) = self.get(i);
                m + 8.0 * s.sqrt() >= floor
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(P_BEST_SEED);
        for _ in 0..P_BEST_DRAWS {
            let mut best = (usize::MAX, f64::NEG_INFINITY);
            for &i in &live {
                let (m, s) = self.get(i);
                let z: f64 = StandardNormal.sample(&mut rng);
                let x = m + s.sqrt() * z;
                // `tp2p_bt::argmax`'s rule inline (this loop is hot, and draws tie with
                // probability 0): the first of equal values wins.
                if x > best.1 {
                    best = (i, x);
                }
            }
            if let Some(p) = out.get_mut(best.0) {
                *p += 1.0;
            }
        }
        for p in &mut out {
            *p /= P_BEST_DRAWS as f64;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn win(winner: usize, loser: usize) -> Outcome {
        Outcome {
            winner,
            loser,
            tie: false,
        }
    }

    #[test]
    fn normal_functions_match_known_values() {
        // Φ(1.959964) = 0.975 and φ(0) = 1/√(2π), from tables.
        assert!((big_phi(1.959_964) - 0.975).abs() < 1e-6);
        assert!((phi(0.0) - 0.398_942_280_4).abs() < 1e-9);
        let (v, w) = win_vw(-40.0);
        assert!(v.is_finite() && (0.0..=1.0).contains(&w));
    }

    #[test]
    fn a_win_moves_means_apart_and_shrinks_variances() {
        let mut p = Posterior::new(3);
        p.update(win(0, 1));
        let (m, s) = (p.means(), p.variances());
        assert!(m[0] > 0.0 && m[1] < 0.0 && (m[0] + m[1]).abs() < 1e-12);
        assert!(s[0] < 1.0 && s[1] < 1.0);
        assert_eq!((m[2], s[2]), (0.0, 1.0));
        // First update from a symmetric prior, by hand: c² = β² + 2, t = 0, v = φ(0)/0.5.
        let c = (BETA * BETA + 2.0).sqrt();
        let v = phi(0.0) / 0.5;
        assert!((m[0] - v / c).abs() < 1e-12);
        assert!((s[0] - (1.0 - v * v / (c * c))).abs() < 1e-12);
        assert!(p.p_prefers(0, 1) > 0.5);
    }

    #[test]
    fn a_tie_pulls_means_together() {
        let mut p = Posterior::from_outcomes(2, [win(0, 1)]);
        let gap = p.means()[0] - p.means()[1];
        p.update(Outcome {
            winner: 0,
            loser: 1,
            tie: true,
        });
        assert!(p.means()[0] - p.means()[1] < gap);
    }

    #[test]
    fn consistent_answers_make_the_true_best_likely() {
        // Word 2 beats everyone, repeatedly: P(best) concentrates on it.
        let outcomes = (0..4).flat_map(|_| [win(2, 0), win(2, 1), win(0, 1)]);
        let p = Posterior::from_outcomes(3, outcomes);
        assert_eq!(p.leader(), Some(2));
        let pb = p.p_best();
        assert!(pb[2] > 0.9, "{pb:?}");
        assert!((pb.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        // Information gain is higher for an uncertain pair than for a settled one.
        let fresh = Posterior::from_outcomes(4, outcomes_once());
        assert!(fresh.info_gain(2, 3) > fresh.info_gain(0, 1));
    }

    fn outcomes_once() -> Vec<Outcome> {
        (0..5).map(|_| win(0, 1)).collect()
    }
}
