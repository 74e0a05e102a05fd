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
//! Standard errors need the diagonal of `H⁻¹`: a dense `n × n` blocked Cholesky factorisation and
//! triangular inverse (`laplace.rs`), up to [`SummaryOptions::dense_limit`] items. Above it the
//! standard errors become `None` (with the reason), while P(best) and the margin's standard
//! error are still given: they need only the covariance of the few differences `θ_c − θ_top`,
//! from conjugate-gradient solves with the sparse `H` (candidates screened with an upper bound
//! of each difference's variance, then by the exact one).
//!
//! P(top item is best) is estimated by sampling `d = θ_other − θ_top ~ N(μ, C)` and counting
//! draws where every `d < 0` ([`SummaryOptions::draws`] draws, fixed [`SummaryOptions::seed`],
//! `rand_chacha`'s `ChaCha8Rng`, whose stream is promised stable across versions; how the draws
//! are blocked and checked: `draws.rs`). Only items whose z-score against the top item is below
//! 8 (each has `P(d > 0) < 7e-16` otherwise), at most 256 of them, enter the sample.
//!
//! Ties: scores are compared after rounding to multiples of 1e-9, and equal scores are ordered
//! by item index, so a symmetric dataset ranks items deterministically.

use nalgebra::DMatrix;
use serde::Serialize;

use super::data::{Aggregated, aggregate};
use super::draws::count_best;
use super::laplace::{Dense, Information, Sparse};
use super::par::{both, join};
use super::{
    Comparison, Fit, FitError, FitParams, Identifiability, Method, Termination,
    check_identifiability, fit_aggregated,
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
    /// Largest `n_items` for which the dense Laplace covariance (standard errors of every item)
    /// is computed; above it only P(best) and the margin's standard error are (sparse solves).
    pub dense_limit: usize,
    /// Monte Carlo draws for P(best).
    pub draws: usize,
    /// Seed of those draws.
    pub seed: u64,
    /// Refit over [`alpha_grid`] and report whether `sigma_max` changes.
    pub sensitivity: bool,
}

impl Default for SummaryOptions {
    /// `dense_limit = 3000` (two 3000² matrices, 144 MB; `tp2p infer` on 3,000 items and
    /// 300,000 judgments takes 0.9 s in all), `draws = 10_000`
    /// (Monte Carlo standard error of P(best) ≤ 0.005), `seed = 0x7470_3270` ("tp2p"),
    /// `sensitivity = true`.
    fn default() -> Self {
        Self {
            dense_limit: 3000,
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
    pub uncertainty_unavailable: Option<Unavailable>,
    /// α-sensitivity check (when requested).
    pub sensitivity: Option<Sensitivity>,
}

/// Why part of the uncertainty is not given (serialised as its message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Unavailable {
    /// More items than the dense covariance handles: no standard errors (P(best) and the
    /// margin come from sparse solves).
    DenseLimit {
        /// Items of the fit.
        n_items: usize,
        /// [`SummaryOptions::dense_limit`].
        limit: usize,
    },
    /// The information matrix is not positive definite at the fit: nothing is given.
    NotPositiveDefinite,
    /// The covariance of the candidates' differences to the top item is singular: no P(best).
    SingularCovariance,
}

impl std::fmt::Display for Unavailable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::DenseLimit { n_items, limit } => write!(
                f,
                "n_items = {n_items} exceeds the dense covariance limit {limit}: no standard \
                 errors (P(best) and the margin use sparse solves)"
            ),
            Self::NotPositiveDefinite => f.write_str(
                "the information matrix is not positive definite at the fit (scores are not \
                 identified; use alpha > 0)",
            ),
            Self::SingularCovariance => {
                f.write_str("the covariance of score differences is singular")
            }
        }
    }
}

impl Serialize for Unavailable {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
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

/// Item indices by decreasing score, ties (scores equal to 1e-9) by increasing index: the
/// order of the ranking, whose first item is `sigma_max`'s.
pub fn by_score(scores: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| {
        tie_key(scores[b])
            .total_cmp(&tie_key(scores[a]))
            .then(a.cmp(&b))
    });
    order
}

/// The item with the highest score, ties (to 1e-9) by the lowest index: the one argmax that
/// picks `sigma_max` (the first of [`by_score`]), for fits, posterior means and draws alike.
/// `None` for no scores.
///
/// ```
/// assert_eq!(tp2p_bt::argmax(&[0.5, 2.0, 2.0 + 1e-12, 1.0]), Some(1));
/// assert_eq!(tp2p_bt::argmax(&[]), None);
/// // The order the candidates come in does not matter.
/// assert_eq!(tp2p_bt::argmax_among(&[3.0, 1.0, 3.0], [2, 1, 0]), Some(0));
/// ```
pub fn argmax(scores: &[f64]) -> Option<usize> {
    argmax_among(scores, 0..scores.len())
}

/// [`argmax`] over the items `among` only (indices outside `scores` are skipped).
pub fn argmax_among(scores: &[f64], among: impl IntoIterator<Item = usize>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for i in among {
        let Some(&s) = scores.get(i) else { continue };
        let better =
            best.is_none_or(|(b, bs)| tie_key(s).total_cmp(&tie_key(bs)).then(b.cmp(&i)).is_gt());
        if better {
            best = Some((i, s));
        }
    }
    best.map(|(i, _)| i)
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
/// (the fit at `params`, reused for the grid point equal to `params.alpha`). Each refit starts
/// from `base`'s scores, which are close to its optimum.
///
/// # Errors
/// Whatever [`fit`](crate::fit) returns for a grid point.
pub fn alpha_sensitivity(
    n_items: usize,
    comparisons: &[Comparison],
    params: &FitParams,
    base: &Fit,
) -> Result<Sensitivity, FitError> {
    params.check()?;
    let agg = aggregate(n_items, comparisons)?;
    if base.scores.len() != n_items {
        return Err(FitError::ScoresLength {
            n_items,
            scores: base.scores.len(),
        });
    }
    sensitivity_aggregated(&agg, comparisons, params, base)
}

/// The α-grid refits: `(α, fit)` for every grid point but `params.alpha`, in grid order.
pub(crate) type Refits = Result<Vec<(f64, Fit)>, FitError>;

/// [`alpha_sensitivity`] on aggregated comparisons.
fn sensitivity_aggregated(
    agg: &Aggregated,
    comparisons: &[Comparison],
    params: &FitParams,
    base: &Fit,
) -> Result<Sensitivity, FitError> {
    let refits = refit_grid(agg, comparisons, params, Some(&base.scores))?;
    Ok(sensitivity_from(params, base, &refits))
}

/// Fits every grid point of [`alpha_grid`] but `params.alpha`, from `start` (or θ = 0).
fn refit_grid(
    agg: &Aggregated,
    comparisons: &[Comparison],
    params: &FitParams,
    start: Option<&[f64]>,
) -> Refits {
    alpha_grid(params.alpha)
        .into_iter()
        .filter(|alpha| alpha.to_bits() != params.alpha.to_bits())
        .map(|alpha| {
            let at = FitParams { alpha, ..*params };
            at.check()?;
            Ok((alpha, fit_aggregated(agg, comparisons, &at, start)?))
        })
        .collect()
}

/// The sensitivity check from the base fit and the refits of the other grid points.
fn sensitivity_from(params: &FitParams, base: &Fit, refits: &[(f64, Fit)]) -> Sensitivity {
    let base_argmax = argmax(&base.scores).unwrap_or(0);
    let points: Vec<SensitivityPoint> = alpha_grid(params.alpha)
        .into_iter()
        .map(|alpha| {
            let f = refits
                .iter()
                .find(|(a, _)| a.to_bits() == alpha.to_bits())
                .map_or(base, |(_, f)| f);
            let argmax = argmax(&f.scores).unwrap_or(0);
            SensitivityPoint {
                alpha,
                argmax,
                top_score: f.scores.get(argmax).copied().unwrap_or(0.0),
                base_argmax_score: f.scores.get(base_argmax).copied().unwrap_or(0.0),
                termination: f.termination,
            }
        })
        .collect();
    let sigma_max_flips = points
        .iter()
        .any(|p| tie_key(p.base_argmax_score) < tie_key(p.top_score));
    Sensitivity {
        method: params.method,
        base_alpha: params.alpha,
        base_argmax,
        points,
        sigma_max_flips,
    }
}

/// The Laplace posterior, dense (standard errors for every item) or sparse (P(best) only).
enum Posterior<'a> {
    Dense(Dense),
    Sparse(Sparse<'a>),
}

impl Posterior<'_> {
    /// Standard error of item `i`'s centred score (dense path only).
    fn se(&self, i: usize) -> Option<f64> {
        match self {
            Self::Dense(d) => Some(d.variance(i).max(0.0).sqrt()),
            Self::Sparse(_) => None,
        }
    }

    /// `var(θ_i − θ_top)` for every `i`: exact (dense) or an upper bound (sparse).
    fn screening_variances(&self, top: usize) -> Result<Vec<f64>, Unavailable> {
        match self {
            Self::Dense(d) => Ok(d.diff_variances(top)),
            Self::Sparse(s) => s
                .diff_variance_bounds(top)
                .ok_or(Unavailable::NotPositiveDefinite),
        }
    }

    /// Covariance of `θ_c − θ_top` over `cands`.
    fn diff_covariance(&self, cands: &[usize], top: usize) -> Result<DMatrix<f64>, Unavailable> {
        match self {
            Self::Dense(d) => Ok(d.diff_covariance(cands, top)),
            Self::Sparse(s) => s
                .diff_covariance(cands, top)
                .ok_or(Unavailable::NotPositiveDefinite),
        }
    }
}

/// z-score of `θ_top − θ_i` given its variance (∞ for a sure gap, 0 for a sure tie).
fn z_score(gap: f64, var: f64) -> f64 {
    let sd = var.max(0.0).sqrt();
    if sd > 0.0 {
        gap / sd
    } else if gap > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// Competitors of `top` with z-score below [`Z_CUTOFF`], closest first, at most
/// [`MAX_CANDIDATES`].
fn candidates(scores: &[f64], var_d: &[f64], top: usize) -> Vec<usize> {
    let mut cands: Vec<(f64, usize)> = (0..scores.len())
        .filter(|&i| i != top)
        .map(|i| (z_score(scores[top] - scores[i], var_d[i]), i))
        .filter(|(z, _)| *z < Z_CUTOFF)
        .collect();
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    cands.truncate(MAX_CANDIDATES);
    cands.into_iter().map(|(_, i)| i).collect()
}

/// Candidates and the covariance of their differences to `top`. On the sparse path they were
/// screened with variance bounds; the exact variances screen and order them again.
fn candidate_block(
    scores: &[f64],
    posterior: &Posterior<'_>,
    top: usize,
) -> Result<(Vec<usize>, DMatrix<f64>), Unavailable> {
    let var_d = posterior.screening_variances(top)?;
    let idx = candidates(scores, &var_d, top);
    let cov = posterior.diff_covariance(&idx, top)?;
    if matches!(posterior, Posterior::Dense(_)) {
        return Ok((idx, cov));
    }
    let mut exact: Vec<(f64, usize)> = (0..idx.len())
        .map(|a| (z_score(scores[top] - scores[idx[a]], cov[(a, a)]), a))
        .filter(|(z, _)| *z < Z_CUTOFF)
        .collect();
    exact.sort_by(|x, y| x.0.total_cmp(&y.0).then(idx[x.1].cmp(&idx[y.1])));
    let keep: Vec<usize> = exact.into_iter().map(|(_, a)| a).collect();
    let sub = DMatrix::from_fn(keep.len(), keep.len(), |a, b| cov[(keep[a], keep[b])]);
    Ok((keep.into_iter().map(|a| idx[a]).collect(), sub))
}

/// Monte Carlo P(top has the largest θ) under `N(θ̂, Σ)`; returns (p, candidates).
fn p_best(
    scores: &[f64],
    posterior: &Posterior<'_>,
    top: usize,
    options: &SummaryOptions,
) -> Result<(f64, usize), Unavailable> {
    let (idx, cov) = candidate_block(scores, posterior, top)?;
    let n_cand = idx.len();
    if n_cand == 0 || options.draws == 0 {
        return Ok((1.0, n_cand));
    }
    let mu: Vec<f64> = idx.iter().map(|&i| scores[i] - scores[top]).collect();
    let Some(chol) = cov.cholesky() else {
        return Err(Unavailable::SingularCovariance);
    };
    let hits = count_best(&mu, &chol.l(), options.draws, options.seed);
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

/// The Laplace posterior, and why parts of it are unavailable: standard errors above
/// [`SummaryOptions::dense_limit`] items (P(best) and the margin then come from the sparse
/// path), or everything when the information matrix is not positive definite.
fn posterior_or_reason<'a>(
    info: Information<'a>,
    options: &SummaryOptions,
) -> (Option<Posterior<'a>>, Option<Unavailable>) {
    let n_items = info.n_items();
    if n_items > options.dense_limit {
        (
            Some(Posterior::Sparse(Sparse::new(info))),
            Some(Unavailable::DenseLimit {
                n_items,
                limit: options.dense_limit,
            }),
        )
    } else {
        match Dense::new(&info) {
            Some(d) => (Some(Posterior::Dense(d)), None),
            None => (None, Some(Unavailable::NotPositiveDefinite)),
        }
    }
}

/// Standard error of item `i`'s score, if the posterior gives one.
fn standard_error(posterior: Option<&Posterior<'_>>, i: usize) -> Option<f64> {
    posterior.and_then(|p| p.se(i))
}

/// One [`ItemSummary`] per item, in item order: rank, score, standard error, wins and losses.
fn item_summaries(
    agg: &Aggregated,
    scores: &[f64],
    rank: &[usize],
    posterior: Option<&Posterior<'_>>,
) -> Vec<ItemSummary> {
    (0..agg.n_items)
        .map(|i| ItemSummary {
            item: i,
            rank: rank[i],
            score: scores[i],
            se: standard_error(posterior, i),
            wins: agg.wins[i],
            losses: agg.losses[i],
        })
        .collect()
}

/// Standard error of `θ_top − θ_r`.
fn margin_se(posterior: &Posterior<'_>, top: usize, r: usize) -> Option<f64> {
    let var = match posterior {
        Posterior::Dense(d) => d.diff_variance(r, top),
        Posterior::Sparse(s) => s.diff_covariance(&[r], top)?[(0, 0)],
    };
    Some(var.max(0.0).sqrt())
}

/// The top item's line: ties, P(best), runner-up and margin. A failing P(best) records its
/// reason in `unavailable` unless an earlier reason is already there.
fn top_summary(
    scores: &[f64],
    order: &[usize],
    posterior: Option<&Posterior<'_>>,
    options: &SummaryOptions,
    unavailable: &mut Option<Unavailable>,
) -> TopSummary {
    let top = order.first().copied().unwrap_or(0);
    let runner_up = order.get(1).copied();
    let (p, candidates) = match posterior {
        Some(s) => match p_best(scores, s, top, options) {
            Ok((p, k)) => (Some(p), k),
            Err(reason) => {
                unavailable.get_or_insert(reason);
                (None, 0)
            }
        },
        None => (None, 0),
    };
    let margin_se = match (posterior, runner_up) {
        (Some(s), Some(r)) => margin_se(s, top, r),
        _ => None,
    };
    let top_key = tie_key(scores[top]);
    TopSummary {
        item: top,
        score: scores[top],
        se: standard_error(posterior, top),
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
    summarize_aggregated(&agg, comparisons, params, fit, options)
}

/// [`summarize`] on aggregated comparisons. The α-sensitivity refits (warm-started from `fit`)
/// run on a second thread while this one computes the posterior.
fn summarize_aggregated(
    agg: &Aggregated,
    comparisons: &[Comparison],
    params: &FitParams,
    fit: &Fit,
    options: &SummaryOptions,
) -> Result<Summary, FitError> {
    check_summary_inputs(agg, params, fit, options)?;
    std::thread::scope(|scope| {
        let refits = options
            .sensitivity
            .then(|| scope.spawn(|| refit_grid(agg, comparisons, params, Some(&fit.scores))));
        summary_with(agg, params, fit, options, || refits.map(join))
    })
}

fn check_summary_inputs(
    agg: &Aggregated,
    params: &FitParams,
    fit: &Fit,
    options: &SummaryOptions,
) -> Result<(), FitError> {
    if fit.scores.len() != agg.n_items {
        return Err(FitError::ScoresLength {
            n_items: agg.n_items,
            scores: fit.scores.len(),
        });
    }
    if options.sensitivity {
        params.check()?;
    }
    Ok(())
}

/// The summary of `fit`; `refits` is called once the posterior is done and yields the α-grid
/// refits (computed meanwhile on another thread) if the check was asked for.
fn summary_with(
    agg: &Aggregated,
    params: &FitParams,
    fit: &Fit,
    options: &SummaryOptions,
    refits: impl FnOnce() -> Option<Refits>,
) -> Result<Summary, FitError> {
    summary_from(
        agg,
        params,
        fit,
        options,
        Information::new(agg, fit),
        refits,
    )
}

/// [`summary_with`] for a model whose observed information per pair is `curvature` (in
/// `agg.pairs` order) instead of Bradley–Terry's: Crowd-BT given its reliabilities.
pub(crate) fn summary_with_curvature(
    agg: &Aggregated,
    params: &FitParams,
    fit: &Fit,
    options: &SummaryOptions,
    curvature: Vec<f64>,
    refits: impl FnOnce() -> Option<Refits>,
) -> Result<Summary, FitError> {
    check_summary_inputs(agg, params, fit, options)?;
    let info = Information::with_curvature(agg, fit, curvature);
    summary_from(agg, params, fit, options, info, refits)
}

/// The summary of `fit` under the Laplace posterior of `info`.
fn summary_from(
    agg: &Aggregated,
    params: &FitParams,
    fit: &Fit,
    options: &SummaryOptions,
    info: Information<'_>,
    refits: impl FnOnce() -> Option<Refits>,
) -> Result<Summary, FitError> {
    let scores = &fit.scores;
    let order = by_score(scores);
    let rank = ranks(&order, agg.n_items);
    let (posterior, mut unavailable) = posterior_or_reason(info, options);
    let items = item_summaries(agg, scores, &rank, posterior.as_ref());
    let top = top_summary(
        scores,
        &order,
        posterior.as_ref(),
        options,
        &mut unavailable,
    );
    let sensitivity = refits()
        .transpose()?
        .map(|fits| sensitivity_from(params, fit, &fits));
    Ok(Summary {
        method: fit.method,
        alpha: fit.alpha,
        n_items: agg.n_items,
        termination: fit.termination,
        items,
        ranking: order,
        top,
        uncertainty_unavailable: unavailable,
        sensitivity,
    })
}

/// Identifiability check, [`fit`](crate::fit) and [`summarize`] in one call.
///
/// # Errors
/// As [`fit`](crate::fit) and [`summarize`].
pub fn infer(
    n_items: usize,
    comparisons: &[Comparison],
    params: &FitParams,
    options: &SummaryOptions,
) -> Result<Inference, FitError> {
    params.check()?;
    // The beat graph's components (any input is safe there) beside the aggregation.
    let (identifiability, agg) = both(
        true,
        || check_identifiability(n_items, comparisons),
        || aggregate(n_items, comparisons),
    );
    let agg = agg?;
    // Newton converges from θ = 0 in about as many steps as from the base fit (7 against 6–7 at
    // 1,000 items), so MAP refits start at once, beside the base fit; MM converges linearly and
    // its refits wait for the base fit to start from.
    let (fitted, summary) = if options.sensitivity && params.method == Method::Map {
        std::thread::scope(|scope| {
            let refits = scope.spawn(|| refit_grid(&agg, comparisons, params, None));
            let fitted = fit_aggregated(&agg, comparisons, params, None)?;
            check_summary_inputs(&agg, params, &fitted, options)?;
            let summary = summary_with(&agg, params, &fitted, options, || Some(join(refits)))?;
            Ok::<_, FitError>((fitted, summary))
        })?
    } else {
        let fitted = fit_aggregated(&agg, comparisons, params, None)?;
        let summary = summarize_aggregated(&agg, comparisons, params, &fitted, options)?;
        (fitted, summary)
    };
    Ok(Inference {
        identifiability,
        fit: fitted,
        summary,
    })
}
