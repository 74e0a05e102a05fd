//! How much to trust a fit: Laplace standard errors, P(best), margin, α-sensitivity.
//!
//! With tens of judgments, the point estimate of eq. 6 hides how uncertain `sigma_max` is. We
//! approximate the posterior of θ by a Gaussian at the fit (Laplace): covariance = inverse of
//! the observed information `H` of the objective, in the centred parametrisation
//! (`Σ = P H⁻¹ P`, `P = I − 11ᵀ/n`, since only score differences are identified):
//! - `Map`: `H = 2αI + Σ_{i<j} c_ij (e_i − e_j)(e_i − e_j)ᵀ`, `c_ij = (w_ij + w_ji) p(1 − p)`
//!   (the exact Hessian of choix's objective);
//! - `Mm` with α > 0: likelihood part as above plus `α·w_i` on the diagonal, the curvature in θ
//!   of the Gamma-type prior `α(log w − w)` that MM's pseudo-counts stand for (approximate,
//!   because choix renormalises `Σw = n`);
//! - α = 0: `Σ = H⁺`, the pseudo-inverse on `Σθ = 0`, computed as `(H + 11ᵀ/n)⁻¹ − 11ᵀ/n`.
//!
//! This needs a dense `n × n` Cholesky factorisation, so it is skipped above
//! [`SummaryOptions::dense_limit`] items (fields become `None`, with the reason).
//!
//! P(top item is best) is estimated by sampling `d = θ_other − θ_top ~ N(μ, C)` and counting
//! draws where every `d < 0` ([`SummaryOptions::draws`] draws, fixed [`SummaryOptions::seed`],
//! `rand_chacha`'s `ChaCha8Rng`, whose stream is promised stable across versions). Only items whose z-score against the top item is below 8 (each has
//! `P(d > 0) < 7e-16` otherwise), at most 256 of them, enter the sample.
//!
//! Ties: scores are compared after rounding to multiples of 1e-9, and equal scores are ordered
//! by item index, so a symmetric dataset ranks items deterministically.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use super::data::{Aggregated, aggregate, sigmoid};
use super::{
    Comparison, Fit, FitError, FitParams, Identifiability, Method, Termination,
    check_identifiability, fit,
};

/// Grid of scores on which near-equal scores are treated as tied.
const TIE_QUANTUM: f64 = 1e-9;
/// Items further than this many standard deviations below the top item are left out of P(best).
const Z_CUTOFF: f64 = 8.0;
/// Cap on the items sampled for P(best).
const MAX_CANDIDATES: usize = 256;

/// Settings of [`summarize`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SummaryOptions {
    /// Largest `n_items` for which the dense Laplace covariance is computed.
    pub dense_limit: usize,
    /// Monte Carlo draws for P(best).
    pub draws: usize,
    /// Seed of those draws.
    pub seed: u64,
    /// Refit over [`alpha_grid`] and report whether `sigma_max` changes.
    pub sensitivity: bool,
}

impl Default for SummaryOptions {
    /// `dense_limit = 2000` (a 2000² Cholesky takes about a second), `draws = 10_000`
    /// (Monte Carlo standard error of P(best) ≤ 0.005), `seed = 0x7470_3270` ("tp2p"),
    /// `sensitivity = true`.
    fn default() -> Self {
        Self {
            dense_limit: 2000,
            draws: 10_000,
            seed: 0x7470_3270,
            sensitivity: true,
        }
    }
}

/// Per-item line of a [`Summary`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ItemSummary {
    /// Item index.
    pub item: usize,
    /// 1-based position in the ranking (ties broken by index).
    pub rank: usize,
    /// Centred log-strength θ.
    pub score: f64,
    /// Laplace standard error of θ (centred); `None` when not computed.
    pub se: Option<f64>,
    /// Weighted wins (a tie counts 0.5).
    pub wins: f64,
    /// Weighted losses (a tie counts 0.5).
    pub losses: f64,
}

/// The top item (`sigma_max` candidate) and how sure we are of it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopSummary {
    /// Index of the top item.
    pub item: usize,
    /// Its score.
    pub score: f64,
    /// Its standard error.
    pub se: Option<f64>,
    /// Other items with the same score (to 1e-9): the arg-max is not unique.
    pub tied_with: Vec<usize>,
    /// Laplace-posterior probability that the top item has the largest θ.
    pub p_best: Option<f64>,
    /// Monte Carlo draws behind `p_best`.
    pub p_best_draws: usize,
    /// Seed of those draws.
    pub p_best_seed: u64,
    /// Competitors included in the sample (z-score < 8, at most 256).
    pub p_best_candidates: usize,
    /// Second item of the ranking.
    pub runner_up: Option<usize>,
    /// `score(top) − score(runner_up)`.
    pub margin: Option<f64>,
    /// Standard error of that difference.
    pub margin_se: Option<f64>,
}

/// One refit of the α-sensitivity check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensitivityPoint {
    /// α of this refit.
    pub alpha: f64,
    /// Arg-max at this α.
    pub argmax: usize,
    /// Its score.
    pub top_score: f64,
    /// Score of the base fit's arg-max at this α.
    pub base_argmax_score: f64,
    /// Termination of the refit.
    pub termination: Termination,
}

/// Does `sigma_max` depend on the prior strength?
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    /// Method of all refits (the base fit's).
    pub method: Method,
    /// α of the base fit.
    pub base_alpha: f64,
    /// Arg-max of the base fit.
    pub base_argmax: usize,
    /// Refits, in grid order.
    pub points: Vec<SensitivityPoint>,
    /// Warning: at some grid α the base arg-max is no longer (tied) first.
    pub sigma_max_flips: bool,
}

/// Everything [`summarize`] reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Method of the fit.
    pub method: Method,
    /// α of the fit.
    pub alpha: f64,
    /// Number of items.
    pub n_items: usize,
    /// Termination of the fit.
    pub termination: Termination,
    /// One entry per item, in item order.
    pub items: Vec<ItemSummary>,
    /// Item indices, best first.
    pub ranking: Vec<usize>,
    /// The top item.
    pub top: TopSummary,
    /// Why `se` / `p_best` / `margin_se` are `None`, if they are.
    pub uncertainty_unavailable: Option<String>,
    /// α-sensitivity check (when requested).
    pub sensitivity: Option<Sensitivity>,
}

/// Identifiability, fit and summary together (what `tp2p infer` prints).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inference {
    /// Beat-graph diagnosis.
    pub identifiability: Identifiability,
    /// The fit.
    pub fit: Fit,
    /// Its summary.
    pub summary: Summary,
}

/// Ranking key: score rounded to the tie grid.
fn tie_key(score: f64) -> f64 {
    (score / TIE_QUANTUM).round()
}

/// Item indices by decreasing score, ties (to 1e-9) by increasing index.
fn ranking(scores: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| {
        tie_key(scores[b])
            .total_cmp(&tie_key(scores[a]))
            .then(a.cmp(&b))
    });
    order
}

/// The α grid of the sensitivity check: `α × {0.1, 1, 10}` for α > 0, `{0, 0.05, 0.5, 5}` for
/// α = 0 (the MLE against weak-to-strong priors).
pub fn alpha_grid(alpha: f64) -> Vec<f64> {
    if alpha > 0.0 {
        vec![0.1 * alpha, alpha, 10.0 * alpha]
    } else {
        vec![0.0, 0.05, 0.5, 5.0]
    }
}

/// Refits with `params` over [`alpha_grid`]`(params.alpha)` and compares arg-maxes with `base`
/// (the fit at `params`, reused for the grid point equal to `params.alpha`).
///
/// # Errors
/// Whatever [`fit`] returns for a grid point.
pub fn alpha_sensitivity(
    n_items: usize,
    comparisons: &[Comparison],
    params: &FitParams,
    base: &Fit,
) -> Result<Sensitivity, FitError> {
    let base_argmax = ranking(&base.scores).first().copied().unwrap_or(0);
    let mut points = Vec::new();
    for alpha in alpha_grid(params.alpha) {
        let refit;
        let f = if alpha.to_bits() == params.alpha.to_bits() {
            base
        } else {
            refit = fit(n_items, comparisons, &FitParams { alpha, ..*params })?;
            &refit
        };
        let argmax = ranking(&f.scores).first().copied().unwrap_or(0);
        points.push(SensitivityPoint {
            alpha,
            argmax,
            top_score: f.scores.get(argmax).copied().unwrap_or(0.0),
            base_argmax_score: f.scores.get(base_argmax).copied().unwrap_or(0.0),
            termination: f.termination,
        });
    }
    let sigma_max_flips = points
        .iter()
        .any(|p| tie_key(p.base_argmax_score) < tie_key(p.top_score));
    Ok(Sensitivity {
        method: params.method,
        base_alpha: params.alpha,
        base_argmax,
        points,
        sigma_max_flips,
    })
}

/// Centred Laplace covariance `P H⁻¹ P` (or `H⁺` for α = 0), see the module docs.
fn laplace_covariance(agg: &Aggregated, fit: &Fit) -> Result<DMatrix<f64>, String> {
    let n = agg.n_items;
    let theta = &fit.scores;
    let mut h = DMatrix::<f64>::zeros(n, n);
    for p in &agg.pairs {
        let prob = sigmoid(theta[p.i] - theta[p.j]);
        let c = (p.wij + p.wji) * prob * (1.0 - prob);
        h[(p.i, p.i)] += c;
        h[(p.j, p.j)] += c;
        h[(p.i, p.j)] -= c;
        h[(p.j, p.i)] -= c;
    }
    let alpha = fit.alpha;
    if alpha > 0.0 {
        match fit.method {
            Method::Map => {
                for i in 0..n {
                    h[(i, i)] += 2.0 * alpha;
                }
            }
            Method::Mm => {
                let max = theta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let e: Vec<f64> = theta.iter().map(|t| (t - max).exp()).collect();
                let sum: f64 = e.iter().sum();
                for (i, ei) in e.iter().enumerate() {
                    h[(i, i)] += alpha * n as f64 * ei / sum;
                }
            }
        }
    } else {
        h.add_scalar_mut(1.0 / n as f64);
    }
    let Some(chol) = h.cholesky() else {
        return Err(
            "the information matrix is not positive definite at the fit (scores \
                    are not identified; use alpha > 0)"
                .to_owned(),
        );
    };
    let k = chol.inverse();
    let row_mean: Vec<f64> = (0..n).map(|i| k.row(i).sum() / n as f64).collect();
    let total_mean = row_mean.iter().sum::<f64>() / n as f64;
    Ok(DMatrix::from_fn(n, n, |i, j| {
        k[(i, j)] - row_mean[i] - row_mean[j] + total_mean
    }))
}

/// Monte Carlo P(top has the largest θ) under `N(θ̂, Σ)`; returns (p, candidates).
fn p_best(
    scores: &[f64],
    sigma: &DMatrix<f64>,
    top: usize,
    options: &SummaryOptions,
) -> Result<(f64, usize), String> {
    let var_d = |i: usize| sigma[(i, i)] + sigma[(top, top)] - 2.0 * sigma[(i, top)];
    let mut cands: Vec<(f64, usize)> = (0..scores.len())
        .filter(|&i| i != top)
        .map(|i| {
            let sd = var_d(i).max(0.0).sqrt();
            let gap = scores[top] - scores[i];
            let z = if sd > 0.0 {
                gap / sd
            } else if gap > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
            (z, i)
        })
        .filter(|(z, _)| *z < Z_CUTOFF)
        .collect();
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    cands.truncate(MAX_CANDIDATES);
    let n_cand = cands.len();
    if n_cand == 0 || options.draws == 0 {
        return Ok((1.0, n_cand));
    }
    let idx: Vec<usize> = cands.iter().map(|cand| cand.1).collect();
    let mu: Vec<f64> = idx.iter().map(|&i| scores[i] - scores[top]).collect();
    let cov = DMatrix::from_fn(n_cand, n_cand, |a, b| {
        let (i, j) = (idx[a], idx[b]);
        sigma[(i, j)] - sigma[(i, top)] - sigma[(j, top)] + sigma[(top, top)]
    });
    let Some(chol) = cov.cholesky() else {
        return Err("the covariance of score differences is singular".to_owned());
    };
    let l = chol.l();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut z = vec![0.0; n_cand];
    let mut hits = 0usize;
    for _ in 0..options.draws {
        for zi in &mut z {
            *zi = StandardNormal.sample(&mut rng);
        }
        let best = (0..n_cand).all(|a| {
            let mut d = mu[a];
            for (b, zb) in z.iter().enumerate().take(a + 1) {
                d += l[(a, b)] * zb;
            }
            d < 0.0
        });
        if best {
            hits += 1;
        }
    }
    Ok((hits as f64 / options.draws as f64, n_cand))
}

/// 1-based position of each item in `order` (the ranking), indexed by item.
fn ranks(order: &[usize], n_items: usize) -> Vec<usize> {
    let mut rank = vec![0; n_items];
    for (pos, &i) in order.iter().enumerate() {
        rank[i] = pos + 1;
    }
    rank
}

/// The Laplace covariance, or why it is unavailable (too many items for the dense
/// factorisation, or an information matrix that is not positive definite).
fn covariance_or_reason(
    agg: &Aggregated,
    fit: &Fit,
    options: &SummaryOptions,
) -> (Option<DMatrix<f64>>, Option<String>) {
    let n_items = agg.n_items;
    if n_items > options.dense_limit {
        (
            None,
            Some(format!(
                "n_items = {n_items} exceeds the dense covariance limit {}",
                options.dense_limit
            )),
        )
    } else {
        match laplace_covariance(agg, fit) {
            Ok(s) => (Some(s), None),
            Err(reason) => (None, Some(reason)),
        }
    }
}

/// Standard error of item `i`'s score: the square root of its variance in `sigma`, if any.
fn standard_error(sigma: Option<&DMatrix<f64>>, i: usize) -> Option<f64> {
    sigma.map(|s| s[(i, i)].max(0.0).sqrt())
}

/// One [`ItemSummary`] per item, in item order: rank, score, standard error, wins and losses.
fn item_summaries(
    agg: &Aggregated,
    scores: &[f64],
    rank: &[usize],
    sigma: Option<&DMatrix<f64>>,
) -> Vec<ItemSummary> {
    (0..agg.n_items)
        .map(|i| ItemSummary {
            item: i,
            rank: rank[i],
            score: scores[i],
            se: standard_error(sigma, i),
            wins: agg.wins[i],
            losses: agg.losses[i],
        })
        .collect()
}

/// The top item's line: ties, P(best), runner-up and margin. A failing P(best) records its
/// reason in `unavailable` unless an earlier reason is already there.
fn top_summary(
    scores: &[f64],
    order: &[usize],
    sigma: Option<&DMatrix<f64>>,
    options: &SummaryOptions,
    unavailable: &mut Option<String>,
) -> TopSummary {
    let top = order.first().copied().unwrap_or(0);
    let runner_up = order.get(1).copied();
    let (p, candidates) = match sigma {
        Some(s) => match p_best(scores, s, top, options) {
            Ok((p, k)) => (Some(p), k),
            Err(reason) => {
                unavailable.get_or_insert(reason);
                (None, 0)
            }
        },
        None => (None, 0),
    };
    let margin_se = match (sigma, runner_up) {
        (Some(s), Some(r)) => Some(
            (s[(top, top)] + s[(r, r)] - 2.0 * s[(top, r)])
                .max(0.0)
                .sqrt(),
        ),
        _ => None,
    };
    let top_key = tie_key(scores[top]);
    TopSummary {
        item: top,
        score: scores[top],
        se: standard_error(sigma, top),
        tied_with: order
            .iter()
            .copied()
            .filter(|&i| i != top && tie_key(scores[i]).total_cmp(&top_key).is_eq())
            .collect(),
        p_best: p,
        p_best_draws: if p.is_some() { options.draws } else { 0 },
        p_best_seed: options.seed,
        p_best_candidates: candidates,
        runner_up,
        margin: runner_up.map(|r| scores[top] - scores[r]),
        margin_se,
    }
}

/// Summarises `fit` (obtained from `comparisons` with `params`): ranking, standard errors,
/// wins/losses, the top item's P(best) and margin, and optionally the α-sensitivity check.
///
/// # Errors
/// Invalid comparisons, `fit.scores.len() != n_items`, or a failing sensitivity refit.
pub fn summarize(
    n_items: usize,
    comparisons: &[Comparison],
    params: &FitParams,
    fit: &Fit,
    options: &SummaryOptions,
) -> Result<Summary, FitError> {
    let agg = aggregate(n_items, comparisons)?;
    if fit.scores.len() != n_items {
        return Err(FitError::ScoresLength {
            n_items,
            scores: fit.scores.len(),
        });
    }
    let scores = &fit.scores;
    let order = ranking(scores);
    let rank = ranks(&order, n_items);
    let (sigma, mut unavailable) = covariance_or_reason(&agg, fit, options);
    let items = item_summaries(&agg, scores, &rank, sigma.as_ref());
    let top = top_summary(scores, &order, sigma.as_ref(), options, &mut unavailable);
    let sensitivity = if options.sensitivity {
        Some(alpha_sensitivity(n_items, comparisons, params, fit)?)
    } else {
        None
    };
    Ok(Summary {
        method: fit.method,
        alpha: fit.alpha,
        n_items,
        termination: fit.termination,
        items,
        ranking: order,
        top,
        uncertainty_unavailable: unavailable,
        sensitivity,
    })
}

/// Identifiability check, [`fit`] and [`summarize`] in one call.
///
/// # Errors
/// As [`fit`] and [`summarize`].
pub fn infer(
    n_items: usize,
    comparisons: &[Comparison],
    params: &FitParams,
    options: &SummaryOptions,
) -> Result<Inference, FitError> {
    let identifiability = check_identifiability(n_items, comparisons);
    let fitted = fit(n_items, comparisons, params)?;
    let summary = summarize(n_items, comparisons, params, &fitted, options)?;
    Ok(Inference {
        identifiability,
        fit: fitted,
        summary,
    })
}
