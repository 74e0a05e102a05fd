//! Which pair of candidate words to ask about next (Alg. 1 line 2: the person compares pairs;
//! the choice of pairs is ours). All strategies read the same [`Posterior`].
//!
//! - `random`: uniform among pairs of distinct words, no pair twice while unasked pairs remain
//!   (what `tp2p demo` does);
//! - `top2`: the most uncertain pair (predicted preference closest to ½) that involves one of
//!   the two words with the highest posterior mean;
//! - `infogain`: the pair of largest expected information gain (ASAP);
//! - `thompson`: top-two Thompson sampling: the arg-max of one posterior draw against the
//!   arg-max of a later draw that differs;
//! - `auto`: coverage first (every word is compared once, "king of the hill": the current
//!   leader against a word never compared), then the information gain of each pair weighted
//!   by the chance that one of its words is the best, so the questions aim at `sigma_max`.
//!   Only `auto` stops early, when P(best) reaches the stop threshold.
//!
//! With many words the scored pairs are subsampled as ASAP does: only the [`POOL`] words with
//! the highest upper bound `μ + 2σ` are paired (a word far below cannot become the best).

use std::collections::HashSet;

use rand::seq::IndexedRandom;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::posterior::Posterior;

/// Words paired by the scoring strategies when there are more candidates.
pub const POOL: usize = 200;

/// A pair-selection strategy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// Uniform among pairs of distinct words, each pair once before any repeats.
    Random,
    /// The most uncertain pair involving one of the current top two.
    Top2,
    /// The largest expected information gain.
    Infogain,
    /// Top-two Thompson sampling.
    Thompson,
    /// Coverage, then information gain aimed at the best word; stops at the P(best) threshold.
    Auto,
}

impl Strategy {
    /// All strategies.
    pub const ALL: [Self; 5] = [
        Self::Random,
        Self::Top2,
        Self::Infogain,
        Self::Thompson,
        Self::Auto,
    ];

    /// Its name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::Top2 => "top2",
            Self::Infogain => "infogain",
            Self::Thompson => "thompson",
            Self::Auto => "auto",
        }
    }

    /// Whether the strategy stops when P(best) reaches the threshold (else at the budget).
    pub const fn stops_early(self) -> bool {
        matches!(self, Self::Auto)
    }
}

/// What a strategy sees: the posterior and how often each pair has been asked.
#[derive(Debug)]
pub struct Context<'a> {
    /// The current posterior.
    pub posterior: &'a Posterior,
    /// Its P(best) per word.
    pub p_best: &'a [f64],
    /// Times each word was compared (answers and open questions).
    pub compared: &'a [usize],
    /// Times each unordered pair `(i, j)`, `i < j`, was asked.
    pub asked: &'a std::collections::HashMap<(usize, usize), usize>,
    /// Pairs currently out with another annotator: not chosen again while others exist.
    pub busy: &'a HashSet<(usize, usize)>,
}

/// An unordered pair, smaller index first.
pub fn ordered(a: usize, b: usize) -> (usize, usize) {
    if a < b { (a, b) } else { (b, a) }
}

impl Context<'_> {
    fn n(&self) -> usize {
        self.posterior.len()
    }

    fn free(&self, p: (usize, usize)) -> bool {
        p.0 != p.1 && !self.busy.contains(&ordered(p.0, p.1))
    }

    /// The words paired by scoring strategies (all, or the [`POOL`] with the best upper bound).
    fn pool(&self) -> Vec<usize> {
        let mut words: Vec<usize> = (0..self.n()).collect();
        if words.len() > POOL {
            let ub = |i: usize| {
                let m = self.posterior.means().get(i).copied().unwrap_or(0.0);
                let s = self.posterior.variances().get(i).copied().unwrap_or(1.0);
                m + 2.0 * s.sqrt()
            };
            words.sort_by(|&a, &b| ub(b).total_cmp(&ub(a)));
            words.truncate(POOL);
        }
        words
    }

    /// The free pair of `pairs` with the highest score; random among (near-)equal scores.
    fn best_of(
        &self,
        pairs: impl Iterator<Item = (usize, usize)>,
        score: impl Fn((usize, usize)) -> f64,
        rng: &mut ChaCha8Rng,
    ) -> Option<(usize, usize)> {
        let mut best: Vec<(usize, usize)> = Vec::new();
        let mut top = f64::NEG_INFINITY;
        for p in pairs.filter(|&p| self.free(p)) {
            let s = score(p);
            if s > top + 1e-12 {
                top = s;
                best.clear();
                best.push(p);
            } else if s >= top - 1e-12 {
                best.push(p);
            }
        }
        best.choose(rng).copied()
    }

    fn all_pairs(words: &[usize]) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for (k, &a) in words.iter().enumerate() {
            for &b in words.get(k + 1..).unwrap_or_default() {
                out.push(ordered(a, b));
            }
        }
        out
    }
}

impl Strategy {
    /// The next pair of words to ask about, or `None` if every pair is busy or there are
    /// fewer than two words.
    pub fn choose(self, ctx: &Context<'_>, rng: &mut ChaCha8Rng) -> Option<(usize, usize)> {
        if ctx.n() < 2 {
            return None;
        }
        let pick = match self {
            Self::Random => random(ctx, rng),
            Self::Top2 => top2(ctx, rng),
            Self::Infogain => {
                let pairs = Context::all_pairs(&ctx.pool());
                ctx.best_of(
                    pairs.into_iter(),
                    |(a, b)| ctx.posterior.info_gain(a, b),
                    rng,
                )
            }
            Self::Thompson => thompson(ctx, rng),
            Self::Auto => auto(ctx, rng),
        };
        // Whatever the strategy, a free pair if one exists.
        pick.or_else(|| random(ctx, rng))
    }
}

/// Uniform among the free pairs asked least often.
fn random(ctx: &Context<'_>, rng: &mut ChaCha8Rng) -> Option<(usize, usize)> {
    let n = ctx.n();
    let pairs = (0..n).flat_map(|a| (a + 1..n).map(move |b| (a, b)));
    let times = |p: (usize, usize)| ctx.asked.get(&p).copied().unwrap_or(0);
    let min = pairs.clone().filter(|&p| ctx.free(p)).map(times).min()?;
    let least: Vec<(usize, usize)> = pairs.filter(|&p| ctx.free(p) && times(p) == min).collect();
    least.choose(rng).copied()
}

fn top_two(ctx: &Context<'_>) -> Vec<usize> {
    let mut order = tp2p_bt::by_score(ctx.posterior.means());
    order.truncate(2);
    order
}

fn top2(ctx: &Context<'_>, rng: &mut ChaCha8Rng) -> Option<(usize, usize)> {
    let top = top_two(ctx);
    let pairs = top
        .iter()
        .flat_map(|&a| (0..ctx.n()).map(move |b| ordered(a, b)))
        .collect::<Vec<_>>();
    ctx.best_of(
        pairs.into_iter(),
        |(a, b)| {
            let p = ctx.posterior.p_prefers(a, b);
            p * (1.0 - p)
        },
        rng,
    )
}

fn thompson(ctx: &Context<'_>, rng: &mut ChaCha8Rng) -> Option<(usize, usize)> {
    for _ in 0..20 {
        let first = tp2p_bt::argmax(&ctx.posterior.sample(rng))?;
        for _ in 0..50 {
            let second = tp2p_bt::argmax(&ctx.posterior.sample(rng))?;
            if second != first && ctx.free((first, second)) {
                return Some(ordered(first, second));
            }
        }
    }
    None
}

fn auto(ctx: &Context<'_>, rng: &mut ChaCha8Rng) -> Option<(usize, usize)> {
    let unseen: Vec<usize> = (0..ctx.n())
        .filter(|&i| ctx.compared.get(i).copied().unwrap_or(0) == 0)
        .collect();
    if !unseen.is_empty() {
        // King of the hill: the leader among compared words (or another unseen word) against
        // an unseen one.
        let seen_leader = tp2p_bt::argmax_among(
            ctx.posterior.means(),
            (0..ctx.n()).filter(|&i| ctx.compared.get(i).copied().unwrap_or(0) > 0),
        );
        let mut order = unseen.clone();
        rand::seq::SliceRandom::shuffle(order.as_mut_slice(), rng);
        for &u in &order {
            let other = seen_leader.or_else(|| order.iter().copied().find(|&v| v != u));
            if let Some(o) = other
                && ctx.free((u, o))
            {
                return Some(ordered(u, o));
            }
        }
    }
    let pairs = Context::all_pairs(&ctx.pool());
    let pb = |i: usize| ctx.p_best.get(i).copied().unwrap_or(0.0);
    ctx.best_of(
        pairs.into_iter(),
        |(a, b)| ctx.posterior.info_gain(a, b) * (pb(a) + pb(b)),
        rng,
    )
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use rand::SeedableRng;

    use super::*;
    use crate::posterior::Outcome;

    fn ctx_for<'a>(
        p: &'a Posterior,
        pb: &'a [f64],
        compared: &'a [usize],
        asked: &'a HashMap<(usize, usize), usize>,
        busy: &'a HashSet<(usize, usize)>,
    ) -> Context<'a> {
        Context {
            posterior: p,
            p_best: pb,
            compared,
            asked,
            busy,
        }
    }

    #[test]
    fn random_asks_every_pair_once_before_repeating() {
        let p = Posterior::new(4);
        let pb = p.p_best();
        let mut asked = HashMap::new();
        let busy = HashSet::new();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..6 {
            let compared = [0; 4];
            let pair = Strategy::Random
                .choose(&ctx_for(&p, &pb, &compared, &asked, &busy), &mut rng)
                .unwrap();
            assert!(!asked.contains_key(&pair), "{pair:?} twice");
            asked.insert(pair, 1);
        }
        assert_eq!(asked.len(), 6);
    }

    #[test]
    fn busy_pairs_are_avoided_and_every_strategy_answers() {
        let p = Posterior::from_outcomes(
            3,
            [Outcome {
                winner: 0,
                loser: 1,
                tie: false,
            }],
        );
        let pb = p.p_best();
        let asked = HashMap::new();
        let busy: HashSet<_> = [(0, 1), (0, 2)].into_iter().collect();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for s in Strategy::ALL {
            let pair = s
                .choose(&ctx_for(&p, &pb, &[1, 1, 0], &asked, &busy), &mut rng)
                .unwrap();
            assert_eq!(pair, (1, 2), "{s:?}");
        }
    }

    #[test]
    fn auto_covers_unseen_words_against_the_leader_first() {
        let p = Posterior::from_outcomes(
            4,
            [Outcome {
                winner: 1,
                loser: 0,
                tie: false,
            }],
        );
        let pb = p.p_best();
        let asked = HashMap::new();
        let busy = HashSet::new();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pair = Strategy::Auto
            .choose(&ctx_for(&p, &pb, &[1, 1, 0, 0], &asked, &busy), &mut rng)
            .unwrap();
        assert!(pair == (1, 2) || pair == (1, 3), "{pair:?}");
    }
}
