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
    // Counting sort by the smaller item `i`, then a stable sort of each `i`'s run by `j`, all
    // in one buffer: at 10⁵ comparisons five times faster than a comparison sort, and equal
    // pairs stay in input order, so their weight sums do not depend on the sort.
    let mut start = vec![0usize; n_items + 1];
    for (index, c) in comparisons.iter().enumerate() {
        check_comparison(index, c, n_items)?;
        wins[c.winner] += c.weight;
        losses[c.loser] += c.weight;
        start[c.winner.min(c.loser) + 1] += 1;
    }
    for i in 0..n_items {
        start[i + 1] += start[i];
    }
    let empty = Pair {
        i: 0,
        j: 0,
        wij: 0.0,
        wji: 0.0,
    };
    let mut pairs = vec![empty; comparisons.len()];
    let mut next = start.clone();
    for c in comparisons {
        let pair = if c.winner < c.loser {
            Pair {
                i: c.winner,
                j: c.loser,
                wij: c.weight,
                wji: 0.0,
            }
        } else {
            Pair {
                i: c.loser,
                j: c.winner,
                wij: 0.0,
                wji: c.weight,
            }
        };
        pairs[next[pair.i]] = pair;
        next[pair.i] += 1;
    }
    for run in start.windows(2) {
        pairs[run[0]..run[1]].sort_by_key(|p| p.j);
    }
    pairs.dedup_by(|later, kept| {
        let same = later.i == kept.i && later.j == kept.j;
        if same {
            kept.wij += later.wij;
            kept.wji += later.wji;
        }
        same
    });
    Ok(Aggregated {
        n_items,
        pairs,
        wins,
        losses,
    })
}

fn check_comparison(index: usize, c: &Comparison, n_items: usize) -> Result<(), FitError> {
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
    Ok(())
}

/// `ln(1 + x)` for `x ≥ 0`, to a few ulps, by Goldberg's (1991, Thm. 4) `x · ln(u) / (u − 1)`
/// with `u = 1 ⊕ x`: one `ln`, several times cheaper than libm's `log1p` on the fit's hot path.
#[allow(clippy::float_cmp)] // `u == 1` exactly is the case the formula must not divide by.
pub(crate) fn ln_1p(x: f64) -> f64 {
    let u = 1.0 + x;
    if u == 1.0 { x } else { x * u.ln() / (u - 1.0) }
}

/// Per pair with `d = θ_i − θ_j`: `e = exp(−|d|)` and `ln(1 + e)`, from which
/// `log σ(d) = −(max(−d, 0) + ln(1 + e))`, `log σ(−d) = −(max(d, 0) + ln(1 + e))` and `σ(d)`
/// follow without overflow.
pub(crate) fn logistic_parts(d: f64) -> (f64, f64) {
    let e = (-d.abs()).exp();
    (e, ln_1p(e))
}

/// `w_ij log σ(d) + w_ji log σ(−d)` from [`logistic_parts`] (a zero weight adds nothing).
pub(crate) fn pair_log_likelihood(p: &Pair, d: f64, log1p: f64) -> f64 {
    let mut v = 0.0;
    if p.wij > 0.0 {
        v -= p.wij * ((-d).max(0.0) + log1p);
    }
    if p.wji > 0.0 {
        v -= p.wji * (d.max(0.0) + log1p);
    }
    v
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
                pair_log_likelihood(p, d, logistic_parts(d).1)
            })
            .sum()
    }
}

/// Adds `f(k, pair_k)` to `out[i]` and subtracts it from `out[j]` for every pair, in order.
/// Pairs are sorted by `i`, so the run sharing one `i` is summed in a register and added once:
/// a per-pair `out[i] +=` would chain every pair of the run through one memory location.
pub(crate) fn scatter_pairs(
    pairs: &[Pair],
    out: &mut [f64],
    mut f: impl FnMut(usize, &Pair) -> f64,
) {
    let Some(first) = pairs.first() else {
        return;
    };
    let (mut cur, mut acc) = (first.i, 0.0);
    for (k, p) in pairs.iter().enumerate() {
        if p.i != cur {
            out[cur] += acc;
            (cur, acc) = (p.i, 0.0);
        }
        let v = f(k, p);
        acc += v;
        out[p.j] -= v;
    }
    out[cur] += acc;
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
