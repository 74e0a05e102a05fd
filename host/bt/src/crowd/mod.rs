//! Crowd-BT (Chen, Bennett, Collins-Thompson & Horvitz, "Pairwise ranking aggregation in a
//! crowdsourced setting", WSDM 2013, eq. 2): every annotator `k` has a reliability `η_k`, the
//! probability that they answer as the Bradley–Terry model of the true strengths would, and
//! answers the other way round otherwise:
//!
//! `P(i ≻ j | k) = η_k σ(θ_i − θ_j) + (1 − η_k) σ(θ_j − θ_i)`.
//!
//! `η_k = 1` is plain Bradley–Terry, `η_k = ½` an annotator whose answers carry no information,
//! `η_k < ½` one who reads the task backwards (their answers are evidence, reversed).
//!
//! # Priors
//! - Strengths: the Bradley–Terry prior of [`FitParams`] (`Map`, `α·Σθ²`, default
//!   `θ_i ~ N(0, 1)`), so a crowd fit and a `bt` fit of the same data differ only by `η`; `α > 0`
//!   ([`CrowdError::NoPrior`]: without it the posterior need not have a mode).
//! - Reliabilities: `η_k ~ Beta(a, b)`, default [`ReliabilityPrior::default`] `Beta(2, 1)`
//!   (density `2η`). Why: the likelihood is unchanged by `(θ, η) → (−θ, 1 − η)`, so *some*
//!   prior must say that annotators are more often right than wrong; `Beta(2, 1)` says it with
//!   the weight of one pseudo-answer per annotator (the MAP is
//!   `η_k = (Σ answers agreeing + a − 1) / (answers + a + b − 2)`), its mode is `η = 1` (an
//!   annotator with no evidence against them counts as in plain BT) and its density is 0 at
//!   `η = 0`. Because it is one factor per annotator, it sides with the majority of
//!   *annotators*, not of answers: that is what lets one prolific backwards annotator be found.
//!
//! # Fit: joint Newton for the MAP, with EM as its safeguard
//! The MAP maximises `Σ_c w_c ln(η_k σ(d) + (1 − η_k) σ(−d)) − α·Σθ² + Σ_k ln Beta(η_k; a, b)`,
//! `d = θ_winner − θ_loser`, over `θ` and `η ∈ [0, 1]^K` (Chen et al. fit online by moment
//! matching; we have the whole dataset, so we maximise the posterior). It is climbed by
//! projected Newton on `(θ, η)` jointly (`newton.rs`: the Hessian is the Bradley–Terry one
//! bordered by one row and column per annotator, solved by CG preconditioned through the
//! `K × K` Schur complement; reliabilities on a bound are held there). The mixture is not
//! concave, so wherever Newton finds no positive-definite system, no descent or no decrease, one
//! EM cycle is taken instead, and Newton tried again from there. EM: treat "annotator `k`
//! answered this comparison truthfully" as a latent variable. E-step:
//! `r = η σ(d) / (η σ(d) + (1 − η) σ(−d))`. M-step for `η`: the Beta MAP above, in closed form.
//! M-step for `θ`: the expected log-posterior is a Bradley–Terry log-posterior in which the
//! observed outcome has weight `r` and the reverse outcome weight `1 − r`, so it is the crate's
//! Newton MAP fit ([`crate::fit`]'s `Map`) on reweighted pairs, warm-started; accelerated by
//! SQUAREM. Each EM cycle never lowers the posterior, nor does a Newton step (Armijo), but EM
//! alone needs hundreds of cycles (it approaches a MAP on `η = 1` sublinearly) where Newton
//! takes about ten steps. The climb finds a local mode; it runs from two starts and keeps the
//! higher posterior: the Bradley–Terry fit in which every annotator's answers weigh the same in
//! total (the majority of annotators sets the starting ranking), and the plain one (the
//! majority of answers); each with `η_k` the Beta MAP of annotator `k`'s agreement with that
//! ranking.
//!
//! # Uncertainty
//! P(best), standard errors and the margin are those of [`crate::summarize`], under the Laplace
//! approximation of `θ`'s posterior **conditional on the fitted `η`**: `H = 2αI +` the observed
//! information of the mixture likelihood in `θ` at `η̂` (per comparison
//! `c = (b σ')² / u² − b σ'' / u`, `u = (1 − η) + b σ(d)`, `b = 2η − 1`; `c = σ(1 − σ)` at
//! `η = 1`). It ignores the uncertainty of `η` (it understates the spread when an annotator's
//! reliability is poorly determined). Each `η_k` gets its own Laplace standard error given `θ̂`.

mod newton;

use serde::{Deserialize, Serialize};

use super::data::{Aggregated, Pair, aggregate, sigmoid};
use super::summary::{Refits, summary_with_curvature};
use super::{
    Comparison, Fit, FitError, FitParams, Identifiability, Method, Summary, SummaryOptions,
    Termination, check_identifiability, fit_aggregated, map,
};

/// Mean absolute change of `θ` and of `η` in an EM cycle at which the climb stops.
const EM_TOL: f64 = 1e-8;
/// Tolerance of the Bradley–Terry fits that give the starting points.
const START_TOL: f64 = 1e-4;
/// Comparisons from which the two starts climb on two threads.
const PARALLEL_COMPARISONS: usize = 2000;
/// Cap on EM maps plus Newton steps.
const EM_MAX_ITER: usize = 5000;
/// Bound of the starting reliabilities, `[1 − ETA_START, ETA_START]`, and the MAP of an
/// annotator without answers under an improper prior.
const ETA_START: f64 = 0.95;

/// The `Beta(a, b)` prior on each annotator's reliability `η` (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityPrior {
    /// Pseudo-answers agreeing with the consensus, plus 1.
    pub a: f64,
    /// Pseudo-answers disagreeing, plus 1.
    pub b: f64,
}

impl Default for ReliabilityPrior {
    /// `Beta(2, 1)`: one pseudo-answer in favour of each annotator (module docs).
    fn default() -> Self {
        Self { a: 2.0, b: 1.0 }
    }
}

/// Invalid Crowd-BT input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CrowdError {
    /// The Beta parameters must be finite and `>= 1` (a proper prior with a finite MAP).
    #[error("the reliability prior Beta({a}, {b}) needs a >= 1 and b >= 1, both finite")]
    Prior {
        /// `a`.
        a: f64,
        /// `b`.
        b: f64,
    },
    /// Crowd-BT's M-step is the MAP Newton fit.
    #[error("crowd-bt fits by maximum a posteriori (map), not {method}")]
    Method {
        /// The method asked for.
        method: Method,
    },
    /// `α = 0`: without a prior on the strengths the posterior need not have a mode. A strength
    /// can run off to `±∞` while the reliabilities absorb the answers it then contradicts (the
    /// likelihood of each comparison stays above `min(η, 1 − η)`), even where the beat graph
    /// would give Bradley–Terry its MLE.
    #[error(
        "crowd-bt needs a prior on the strengths (alpha > 0): at alpha = 0 a strength can run off \
         to infinity while the reliabilities absorb the answers it contradicts"
    )]
    NoPrior,
    /// One annotator index per comparison is needed.
    #[error("{comparisons} comparisons but {annotators} annotator indices")]
    Lengths {
        /// Comparisons given.
        comparisons: usize,
        /// Annotator indices given.
        annotators: usize,
    },
    /// An annotator index outside `0..n_annotators`.
    #[error("comparison #{index}: annotator {annotator} is out of range (n_annotators = {n})")]
    AnnotatorOutOfRange {
        /// Position of the comparison.
        index: usize,
        /// The index.
        annotator: usize,
        /// Number of annotators.
        n: usize,
    },
    /// The fit itself failed.
    #[error(transparent)]
    Fit(#[from] FitError),
}

impl tp2p_fault::Classify for CrowdError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Fit(f) => f.fault(),
            // The prior and method are the caller's parameters; lengths and indices its data.
            _ => tp2p_fault::Fault::Input,
        }
    }
}

impl ReliabilityPrior {
    /// Checks `a, b >= 1` (finite).
    ///
    /// # Errors
    /// [`CrowdError::Prior`].
    pub fn check(&self) -> Result<(), CrowdError> {
        let ok = |x: f64| x.is_finite() && x >= 1.0;
        if ok(self.a) && ok(self.b) {
            Ok(())
        } else {
            Err(CrowdError::Prior {
                a: self.a,
                b: self.b,
            })
        }
    }

    /// `(a − 1) ln η + (b − 1) ln(1 − η)` (a zero exponent adds 0, even at the boundary).
    fn log_density(&self, eta: f64) -> f64 {
        let term = |k: f64, x: f64| if k == 0.0 { 0.0 } else { k * x.ln() };
        term(self.a - 1.0, eta) + term(self.b - 1.0, 1.0 - eta)
    }

    /// The Beta MAP of `η` from `agree` (weight of answers judged truthful) out of `n`.
    fn map(&self, agree: f64, n: f64) -> f64 {
        let den = n + self.a + self.b - 2.0;
        if den <= 0.0 {
            return ETA_START;
        }
        ((agree + self.a - 1.0) / den).clamp(0.0, 1.0)
    }
}

/// One annotator's fitted reliability.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reliability {
    /// MAP of `η`.
    pub eta: f64,
    /// Laplace standard error of `η` given the fitted strengths.
    pub se: Option<f64>,
    /// Total weight of the annotator's comparisons (a tie counts 1: two halves).
    pub n: f64,
}

/// A Crowd-BT fit: the strengths (as a [`Fit`]; `iterations` counts EM maps plus joint Newton
/// steps and `log_likelihood` is the mixture likelihood at `(θ̂, η̂)`) and one [`Reliability`]
/// per annotator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrowdFit {
    /// Strengths, iterations and termination.
    pub fit: Fit,
    /// Per annotator, by index.
    pub reliability: Vec<Reliability>,
    /// The prior used.
    pub prior: ReliabilityPrior,
}

/// [`infer_crowd`]'s result: as [`crate::Inference`], plus the reliabilities.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrowdInference {
    /// Beat-graph diagnosis of the raw comparisons.
    pub identifiability: Identifiability,
    /// The fit.
    pub crowd: CrowdFit,
    /// Ranking and uncertainty (conditional on the fitted `η`, module docs).
    pub summary: Summary,
}

/// The comparisons, with their annotators, mapped onto the aggregated pairs.
struct Problem<'a> {
    /// Aggregate of the raw comparisons (their wins, losses and pairs).
    agg: Aggregated,
    comparisons: &'a [Comparison],
    annotators: &'a [usize],
    n_annotators: usize,
    /// Per comparison: its pair in `agg.pairs`, and whether its winner is the pair's `i`.
    slot: Vec<(usize, bool)>,
    /// Where the Newton Hessian couples strengths and reliabilities.
    border: newton::Border,
}

impl<'a> Problem<'a> {
    fn new(
        n_items: usize,
        comparisons: &'a [Comparison],
        annotators: &'a [usize],
        n_annotators: usize,
    ) -> Result<Self, CrowdError> {
        if comparisons.len() != annotators.len() {
            return Err(CrowdError::Lengths {
                comparisons: comparisons.len(),
                annotators: annotators.len(),
            });
        }
        if let Some((index, &annotator)) = annotators
            .iter()
            .enumerate()
            .find(|(_, k)| **k >= n_annotators)
        {
            return Err(CrowdError::AnnotatorOutOfRange {
                index,
                annotator,
                n: n_annotators,
            });
        }
        let agg = aggregate(n_items, comparisons)?;
        let slot: Vec<(usize, bool)> = comparisons
            .iter()
            .map(|c| {
                let (i, j) = (c.winner.min(c.loser), c.winner.max(c.loser));
                let k = agg
                    .pairs
                    .binary_search_by(|p| (p.i, p.j).cmp(&(i, j)))
                    .unwrap_or(0);
                (k, c.winner == i)
            })
            .collect();
        let border = newton::Border::new(n_items, comparisons, annotators, |c| slot[c].0);
        Ok(Self {
            agg,
            comparisons,
            annotators,
            n_annotators,
            slot,
            border,
        })
    }

    /// The pairs with outcome weights `(forward, reverse)` per comparison, where forward is
    /// "the winner beats the loser"; wins and losses follow.
    fn reweighted(&self, weight: impl Fn(usize) -> (f64, f64)) -> Aggregated {
        let mut pairs: Vec<Pair> = self
            .agg
            .pairs
            .iter()
            .map(|p| Pair {
                wij: 0.0,
                wji: 0.0,
                ..*p
            })
            .collect();
        for (c, &(k, winner_is_i)) in self.slot.iter().enumerate() {
            let (fwd, rev) = weight(c);
            let p = &mut pairs[k];
            if winner_is_i {
                p.wij += fwd;
                p.wji += rev;
            } else {
                p.wji += fwd;
                p.wij += rev;
            }
        }
        let n = self.agg.n_items;
        let (mut wins, mut losses) = (vec![0.0; n], vec![0.0; n]);
        for p in &pairs {
            wins[p.i] += p.wij;
            wins[p.j] += p.wji;
            losses[p.i] += p.wji;
            losses[p.j] += p.wij;
        }
        Aggregated {
            n_items: n,
            pairs,
            wins,
            losses,
        }
    }

    /// Total comparison weight per annotator.
    fn annotator_weights(&self) -> Vec<f64> {
        let mut n = vec![0.0; self.n_annotators];
        for (c, &k) in self.comparisons.iter().zip(self.annotators) {
            n[k] += c.weight;
        }
        n
    }

    /// A starting point: the Bradley–Terry fit with every annotator's answers weighing the
    /// same in total (`equal_vote`) or every answer the same, and each `η` the Beta MAP of the
    /// annotator's agreement with that fit.
    fn start(
        &self,
        params: &FitParams,
        prior: &ReliabilityPrior,
        equal_vote: bool,
    ) -> Result<Em, FitError> {
        let n = self.annotator_weights();
        let active = n.iter().filter(|&&x| x > 0.0).count().max(1) as f64;
        let total: f64 = n.iter().sum();
        let agg = self.reweighted(|c| {
            let w = self.comparisons[c].weight;
            let k = self.annotators[c];
            (
                if equal_vote {
                    w * total / (active * n[k])
                } else {
                    w
                },
                0.0,
            )
        });
        // A starting point needs no more than the ranking and rough strengths.
        let rough = FitParams {
            tol: START_TOL.max(params.tol),
            ..*params
        };
        let theta = fit_aggregated(&agg, self.comparisons, &rough, None)?.scores;
        let mut agree = vec![0.0; self.n_annotators];
        for (c, &k) in self.comparisons.iter().zip(self.annotators) {
            let d = theta[c.winner] - theta[c.loser];
            agree[k] += c.weight
                * if d > 0.0 {
                    1.0
                } else if d < 0.0 {
                    0.0
                } else {
                    0.5
                };
        }
        // Strictly inside (0, 1): at η = 1 the E-step gives r = 1 and η could never move.
        let eta = agree
            .iter()
            .zip(&n)
            .map(|(&s, &nk)| prior.map(s, nk).clamp(1.0 - ETA_START, ETA_START))
            .collect();
        Ok(Em {
            theta,
            eta,
            r: vec![0.0; self.comparisons.len()],
        })
    }

    /// The log-posterior (up to a constant) at `em` with strength prior `alpha`.
    fn log_posterior(&self, em: &mut Em, alpha: f64, prior: &ReliabilityPrior) -> f64 {
        let log_lik = self.e_step(&em.theta, &em.eta, &mut em.r);
        log_lik - alpha * em.theta.iter().map(|t| t * t).sum::<f64>()
            + em.eta.iter().map(|&e| prior.log_density(e)).sum::<f64>()
    }

    /// One E-step at `(theta, eta)`: the posterior probability `r` that each comparison was
    /// answered truthfully, and the mixture log-likelihood.
    fn e_step(&self, theta: &[f64], eta: &[f64], truthful: &mut [f64]) -> f64 {
        let mut log_lik = 0.0;
        for (c, cmp) in self.comparisons.iter().enumerate() {
            let rel = eta[self.annotators[c]];
            let prob = sigmoid(theta[cmp.winner] - theta[cmp.loser]);
            let (honest, flipped) = (rel * prob, (1.0 - rel) * (1.0 - prob));
            let total = honest + flipped;
            truthful[c] = if total > 0.0 { honest / total } else { 0.5 };
            log_lik += cmp.weight * total.max(f64::MIN_POSITIVE).ln();
        }
        log_lik
    }
}

/// State of the EM iteration.
struct Em {
    theta: Vec<f64>,
    eta: Vec<f64>,
    r: Vec<f64>,
}

/// Fits Crowd-BT by joint Newton with EM as its safeguard (module docs): `annotators[c]` is
/// the annotator (in `0..n_annotators`) of `comparisons[c]`.
///
/// # Errors
/// [`CrowdError`] for invalid input, a non-`Map` method, `α = 0` or an invalid prior, and the
/// errors of [`crate::fit`].
pub fn fit_crowd(
    n_items: usize,
    comparisons: &[Comparison],
    annotators: &[usize],
    n_annotators: usize,
    params: &FitParams,
    prior: &ReliabilityPrior,
) -> Result<CrowdFit, CrowdError> {
    check(params, prior)?;
    let problem = Problem::new(n_items, comparisons, annotators, n_annotators)?;
    Ok(fit_problem(&problem, params, prior, None, Solver::Newton)?)
}

fn check(params: &FitParams, prior: &ReliabilityPrior) -> Result<(), CrowdError> {
    params.check().map_err(FitError::from)?;
    prior.check()?;
    if params.method != Method::Map {
        return Err(CrowdError::Method {
            method: params.method,
        });
    }
    if params.alpha == 0.0 {
        return Err(CrowdError::NoPrior);
    }
    Ok(())
}

/// How [`climb`] goes up: EM throughout (the first version's fit, which the tests compare
/// with), or joint Newton with an EM cycle wherever Newton declines a step (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Solver {
    #[cfg_attr(not(test), expect(dead_code, reason = "the tests' reference"))]
    Em,
    Newton,
}

/// The fit from `start` (a nearby fit), or from both [`Problem::start`] points, keeping the
/// higher posterior (the likelihood cannot tell a crowd from its mirror image,
/// `(θ, η) → (−θ, 1 − η)`; the prior can, and each climb only reaches the nearest mode).
fn fit_problem(
    problem: &Problem<'_>,
    params: &FitParams,
    prior: &ReliabilityPrior,
    start: Option<(&[f64], &[f64])>,
    solver: Solver,
) -> Result<CrowdFit, FitError> {
    if let Some((theta, eta)) = start {
        let em = Em {
            theta: theta.to_vec(),
            eta: eta.to_vec(),
            r: vec![0.0; problem.comparisons.len()],
        };
        return climb(problem, params, prior, em, solver).map(|(fit, _)| fit);
    }
    let from = |equal_vote| -> Result<(CrowdFit, f64), FitError> {
        let em = problem.start(params, prior, equal_vote)?;
        climb(problem, params, prior, em, solver)
    };
    // The two climbs are independent: on two threads once a thread costs less than the climb.
    let parallel = problem.comparisons.len() >= PARALLEL_COMPARISONS;
    let (a, b) = super::par::both(parallel, || from(true), || from(false));
    let ((a, pa), (b, pb)) = (a?, b?);
    Ok(if pb > pa { b } else { a })
}

/// Climbs from `em` to convergence; the fit and its log-posterior. It stops when a Newton step
/// changes `θ` and `η` by at most `params.tol` on average, or an EM cycle by at most
/// [`EM_TOL`].
fn climb(
    problem: &Problem<'_>,
    params: &FitParams,
    prior: &ReliabilityPrior,
    mut em: Em,
    solver: Solver,
) -> Result<(CrowdFit, f64), FitError> {
    let n = problem.annotator_weights();
    // Each M-step's Newton fit is warm-started and needs no more precision than EM itself.
    let inner = FitParams {
        tol: EM_TOL * 0.1,
        ..*params
    };
    let mut newton = (solver == Solver::Newton).then(|| newton::Newton::new(problem));
    let (mut iterations, mut delta, mut termination) = (0, f64::INFINITY, Termination::Converged);
    loop {
        if iterations >= EM_MAX_ITER {
            termination = Termination::MaxIterations;
            break;
        }
        if let Some(newton) = newton.as_mut()
            && let newton::Step::Moved(change) = newton.step(problem, params.alpha, prior, &mut em)
        {
            iterations += 1;
            delta = change;
            if delta <= params.tol {
                break;
            }
            continue;
        }
        let (steps, change) = squarem_step(problem, &inner, prior, &n, &mut em)?;
        (iterations, delta) = (iterations + steps, change);
        if delta <= EM_TOL {
            break;
        }
    }
    super::data::centre(&mut em.theta);
    let log_posterior = problem.log_posterior(&mut em, params.alpha, prior);
    let log_likelihood = problem.e_step(&em.theta, &em.eta, &mut em.r);
    let reliability = reliabilities(problem, prior, &em, &n);
    let fit = CrowdFit {
        fit: Fit {
            scores: em.theta,
            iterations,
            termination,
            final_delta: delta,
            log_likelihood,
            method: params.method,
            alpha: params.alpha,
        },
        reliability,
        prior: *prior,
    };
    Ok((fit, log_posterior))
}

/// One SQUAREM cycle (Varadhan & Roland 2008, scheme S3, as `mm.rs` uses for MM) on the EM
/// map `F` of `(θ, η)`: from `x₀`, `x₁ = F(x₀)`, `x₂ = F(x₁)`, `r = x₁ − x₀`,
/// `v = x₂ − 2x₁ + x₀`, step `s = −‖r‖/‖v‖ ≤ −1`, `x' = x₀ − 2sr + s²v` (η clamped into
/// `[1e-3, 1 − 1e-3]` unless `x₂` is nearer the boundary), stabilised by one more `F`; kept only if its log-posterior is at least `x₂`'s, so
/// the cycle never does worse than two EM steps. Plain EM crawls here: with an annotator near
/// `η = ½`, scaling `θ` up and that `η` towards ½ changes the likelihood little (1,388 EM
/// iterations at 200 items / 10,000 judgments). Returns (EM maps applied, last change).
fn squarem_step(
    problem: &Problem<'_>,
    inner: &FitParams,
    prior: &ReliabilityPrior,
    n: &[f64],
    em: &mut Em,
) -> Result<(usize, f64), FitError> {
    let x0 = (em.theta.clone(), em.eta.clone());
    let d1 = em_step(problem, inner, prior, n, em)?;
    if d1 <= EM_TOL {
        return Ok((1, d1));
    }
    let x1 = (em.theta.clone(), em.eta.clone());
    let d2 = em_step(problem, inner, prior, n, em)?;
    if d2 <= EM_TOL {
        return Ok((2, d2));
    }
    let x2 = (em.theta.clone(), em.eta.clone());
    let diff = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x - y).collect() };
    let (r_t, r_e) = (diff(&x1.0, &x0.0), diff(&x1.1, &x0.1));
    let v_t: Vec<f64> =
        x2.0.iter()
            .zip(&x1.0)
            .zip(&x0.0)
            .map(|((a, b), c)| a - 2.0 * b + c)
            .collect();
    let v_e: Vec<f64> =
        x2.1.iter()
            .zip(&x1.1)
            .zip(&x0.1)
            .map(|((a, b), c)| a - 2.0 * b + c)
            .collect();
    let norm = |a: &[f64], b: &[f64]| (a.iter().chain(b).map(|x| x * x).sum::<f64>()).sqrt();
    let (rn, vn) = (norm(&r_t, &r_e), norm(&v_t, &v_e));
    if !(vn > 0.0 && rn.is_finite()) {
        return Ok((2, d2));
    }
    let step = (-rn / vn).min(-1.0);
    let extrapolate = |x: &[f64], r: &[f64], v: &[f64]| -> Vec<f64> {
        x.iter()
            .zip(r)
            .zip(v)
            .map(|((x, r), v)| x - 2.0 * step * r + step * step * v)
            .collect()
    };
    let mut trial = Em {
        theta: extrapolate(&x0.0, &r_t, &v_t),
        // Not nearer the boundary than 1e-3 unless x₂ already is: near η = 1 the E-step gives
        // r ≈ 1 and EM could hardly move back.
        eta: extrapolate(&x0.1, &r_e, &v_e)
            .into_iter()
            .zip(&x2.1)
            .map(|(e, &at)| e.clamp(at.min(1e-3), at.max(1.0 - 1e-3)))
            .collect(),
        r: vec![0.0; em.r.len()],
    };
    let d3 = em_step(problem, inner, prior, n, &mut trial)?;
    let plain = problem.log_posterior(em, inner.alpha, prior);
    let accel = problem.log_posterior(&mut trial, inner.alpha, prior);
    if accel.is_finite() && accel >= plain && trial.theta.iter().all(|t| t.is_finite()) {
        let change = super::data::mean_abs_diff(&trial.theta, &x2.0)
            .max(super::data::mean_abs_diff(&trial.eta, &x2.1))
            .max(d3);
        *em = trial;
        Ok((3, change))
    } else {
        Ok((3, d2))
    }
}

/// One EM iteration; returns the larger of the mean absolute changes of `θ` and `η`.
fn em_step(
    problem: &Problem<'_>,
    inner: &FitParams,
    prior: &ReliabilityPrior,
    n: &[f64],
    em: &mut Em,
) -> Result<f64, FitError> {
    problem.e_step(&em.theta, &em.eta, &mut em.r);
    let mut agree = vec![0.0; problem.n_annotators];
    for (c, cmp) in problem.comparisons.iter().enumerate() {
        agree[problem.annotators[c]] += cmp.weight * em.r[c];
    }
    let eta: Vec<f64> = agree
        .iter()
        .zip(n)
        .map(|(&s, &nk)| prior.map(s, nk))
        .collect();
    let agg = problem.reweighted(|c| {
        let w = problem.comparisons[c].weight;
        (w * em.r[c], w * (1.0 - em.r[c]))
    });
    let (theta, ..) = if agg.n_items == 1 {
        (vec![0.0], 0, Termination::Converged, 0.0)
    } else {
        map::run(&agg, inner, em.theta.clone())?
    };
    let d_theta = super::data::mean_abs_diff(&theta, &em.theta);
    let d_eta = super::data::mean_abs_diff(&eta, &em.eta);
    em.theta = theta;
    em.eta = eta;
    Ok(d_theta.max(d_eta))
}

/// `η̂` with its Laplace standard error given `θ̂`: the curvature in `η` of
/// `Σ w ln(η q + (1 − η)(1 − q)) + ln Beta(η; a, b)` is `Σ w (2q − 1)² / u² + (a − 1)/η² +
/// (b − 1)/(1 − η)²`.
fn reliabilities(
    problem: &Problem<'_>,
    prior: &ReliabilityPrior,
    em: &Em,
    weights: &[f64],
) -> Vec<Reliability> {
    let mut info = vec![0.0; problem.n_annotators];
    for (c, cmp) in problem.comparisons.iter().enumerate() {
        let who = problem.annotators[c];
        let rel = em.eta[who];
        let prob = sigmoid(em.theta[cmp.winner] - em.theta[cmp.loser]);
        let total = rel * prob + (1.0 - rel) * (1.0 - prob);
        if total > 0.0 {
            info[who] += cmp.weight * (2.0 * prob - 1.0).powi(2) / (total * total);
        }
    }
    em.eta
        .iter()
        .zip(&info)
        .zip(weights)
        .map(|((&eta, &data_info), &n)| {
            let curv = data_info
                + if prior.a > 1.0 {
                    (prior.a - 1.0) / (eta * eta)
                } else {
                    0.0
                }
                + if prior.b > 1.0 {
                    (prior.b - 1.0) / ((1.0 - eta) * (1.0 - eta))
                } else {
                    0.0
                };
            Reliability {
                eta,
                se: (curv.is_finite() && curv > 0.0).then(|| curv.recip().sqrt()),
                n,
            }
        })
        .collect()
}

/// Per pair, the observed information in `d = θ_i − θ_j` of the mixture likelihood at the fit
/// (module docs), in `problem.agg.pairs` order.
fn curvature(problem: &Problem<'_>, theta: &[f64], eta: &[f64]) -> Vec<f64> {
    let mut curv = vec![0.0; problem.agg.pairs.len()];
    for (c, cmp) in problem.comparisons.iter().enumerate() {
        let rel = eta[problem.annotators[c]];
        let prob = sigmoid(theta[cmp.winner] - theta[cmp.loser]);
        // u = (1 − η) + b σ(d), b = 2η − 1; σ' and σ'' of d.
        let slope = 2.0 * rel - 1.0;
        let total = (1.0 - rel) + slope * prob;
        let d1 = prob * (1.0 - prob);
        let d2 = d1 * (1.0 - 2.0 * prob);
        if total > 0.0 {
            curv[problem.slot[c].0] +=
                cmp.weight * ((slope * d1 / total).powi(2) - slope * d2 / total);
        }
    }
    curv
}

/// The crowd fit, its ranking and its uncertainty in one call (what `tp2p infer --model
/// crowd-bt` prints). The α-sensitivity refits, each a crowd fit warm-started from this one,
/// run on a second thread while the posterior is computed.
///
/// # Errors
/// As [`fit_crowd`] and [`crate::summarize`].
pub fn infer_crowd(
    n_items: usize,
    comparisons: &[Comparison],
    annotators: &[usize],
    n_annotators: usize,
    params: &FitParams,
    prior: &ReliabilityPrior,
    options: &SummaryOptions,
) -> Result<CrowdInference, CrowdError> {
    check(params, prior)?;
    let problem = Problem::new(n_items, comparisons, annotators, n_annotators)?;
    let identifiability = check_identifiability(n_items, comparisons);
    let crowd = fit_problem(&problem, params, prior, None, Solver::Newton)?;
    let eta: Vec<f64> = crowd.reliability.iter().map(|r| r.eta).collect();
    let curv = curvature(&problem, &crowd.fit.scores, &eta);
    let summary = std::thread::scope(|scope| {
        let refits = options.sensitivity.then(|| {
            let (problem, crowd, eta) = (&problem, &crowd, &eta);
            scope.spawn(move || -> Refits {
                super::alpha_grid(params.alpha)
                    .into_iter()
                    .filter(|alpha| alpha.to_bits() != params.alpha.to_bits())
                    .map(|alpha| {
                        let at = FitParams { alpha, ..*params };
                        let start = Some((crowd.fit.scores.as_slice(), eta.as_slice()));
                        Ok((
                            alpha,
                            fit_problem(problem, &at, prior, start, Solver::Newton)?.fit,
                        ))
                    })
                    .collect()
            })
        });
        summary_with_curvature(&problem.agg, params, &crowd.fit, options, curv, || {
            refits.map(super::par::join)
        })
    })?;
    Ok(CrowdInference {
        identifiability,
        crowd,
        summary,
    })
}

#[cfg(test)]
mod tests;
