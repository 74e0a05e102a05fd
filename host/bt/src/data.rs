//! Validation and aggregation of comparisons into distinct unordered pairs.
//!
//! Every estimator works on the aggregated form: the likelihood only depends on the total weight
//! of "i beats j" and "j beats i" per unordered pair, so 1,000,000 judgments among few pairs cost
//! as little as the pairs, and each sweep is `O(#pairs)`.

use super::{Comparison, FitError};

/// An unordered pair `{i, j}` (`i < j`) with the total weight of each outcome.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pair {
    pub(crate) i: usize,
    pub(crate) j: usize,
    /// Total weight of "i beats j".
    pub(crate) wij: f64,
    /// Total weight of "j beats i".
    pub(crate) wji: f64,
}

/// Comparisons aggregated per unordered pair, plus weighted win/loss counts per item.
#[derive(Debug, Clone)]
pub(crate) struct Aggregated {
    pub(crate) n_items: usize,
    pub(crate) pairs: Vec<Pair>,
    pub(crate) wins: Vec<f64>,
    pub(crate) losses: Vec<f64>,
}

/// Validates `comparisons` against `n_items` and aggregates them.
pub(crate) fn aggregate(
    n_items: usize,
    comparisons: &[Comparison],
) -> Result<Aggregated, FitError> {
    if n_items == 0 {
        return Err(FitError::NoItems);
    }
    let mut wins = vec![0.0; n_items];
    let mut losses = vec![0.0; n_items];
    let mut keyed: Vec<(usize, usize, f64, f64)> = Vec::with_capacity(comparisons.len());
    for (index, c) in comparisons.iter().enumerate() {
        for item in [c.winner, c.loser] {
            if item >= n_items {
                return Err(FitError::ItemOutOfRange {
                    index,
                    item,
                    n_items,
                });
            }
        }
        if c.winner == c.loser {
            return Err(FitError::SelfComparison {
                index,
                item: c.winner,
            });
        }
        if !(c.weight.is_finite() && c.weight > 0.0) {
            return Err(FitError::InvalidWeight {
                index,
                weight: c.weight,
            });
        }
        wins[c.winner] += c.weight;
        losses[c.loser] += c.weight;
        if c.winner < c.loser {
            keyed.push((c.winner, c.loser, c.weight, 0.0));
        } else {
            keyed.push((c.loser, c.winner, 0.0, c.weight));
        }
    }
    keyed.sort_unstable_by_key(|k| (k.0, k.1));
    let mut pairs: Vec<Pair> = Vec::new();
    for (i, j, wij, wji) in keyed {
        match pairs.last_mut() {
            Some(last) if last.i == i && last.j == j => {
                last.wij += wij;
                last.wji += wji;
            }
            _ => pairs.push(Pair { i, j, wij, wji }),
        }
    }
    Ok(Aggregated {
        n_items,
        pairs,
        wins,
        losses,
    })
}

/// `log σ(x) = −softplus(−x)`, stable for large |x|.
pub(crate) fn log_sigmoid(x: f64) -> f64 {
    -softplus(-x)
}

/// `log(1 + e^x)`, stable for large |x|.
pub(crate) fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// `σ(x) = 1 / (1 + e^−x)`, stable for large |x|.
pub(crate) fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

impl Aggregated {
    /// `Σ_pairs wij·log σ(θi − θj) + wji·log σ(θj − θi)`.
    pub(crate) fn log_likelihood(&self, theta: &[f64]) -> f64 {
        self.pairs
            .iter()
            .map(|p| {
                let d = theta[p.i] - theta[p.j];
                let mut v = 0.0;
                if p.wij > 0.0 {
                    v += p.wij * log_sigmoid(d);
                }
                if p.wji > 0.0 {
                    v += p.wji * log_sigmoid(-d);
                }
                v
            })
            .sum()
    }
}

/// Subtracts the mean in place.
pub(crate) fn centre(x: &mut [f64]) {
    if x.is_empty() {
        return;
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    for v in x {
        *v -= mean;
    }
}

/// Mean absolute difference `‖a − b‖₁ / n`.
pub(crate) fn mean_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64
}
