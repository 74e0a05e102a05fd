//! # tp2p-bt
//!
//! Ranking: Bradley–Terry inference over pairwise comparisons (paper Sec. 4.1, eq. 5/6), with
//! the diagnostics that say how far to trust `sigma_max` at the paper's data sizes. Takes
//! comparisons (or a `tp2p-prefs` dataset, [`rank`]) and returns typed results and warnings.
//!
//! ```
//! use tp2p_bt::{Comparison, FitParams, SummaryOptions, infer};
//! let beats = |winner, loser| Comparison { winner, loser, weight: 1.0 };
//! let data = [beats(0, 1), beats(0, 2), beats(1, 2), beats(2, 1)];
//! let inf = infer(3, &data, &FitParams::default(), &SummaryOptions::default())?;
//! assert_eq!(inf.summary.top.item, 0);
//! assert!(!inf.identifiability.has_mle()); // item 0 never loses: the prior decides the scale
//! # Ok::<(), tp2p_bt::FitError>(())
//! ```
//!
//! The paper models a judgment "word `a` is preferred to word `b`" as
//! `P(a ≻ b) = exp(θ_a) / (exp(θ_a) + exp(θ_b))` (eq. 5) and ranks words by the
//! estimated log-strengths `θ` (eq. 6); `sigma_max` is the arg-max. This module estimates `θ`
//! and, because preference datasets for TP2P are small (tens of judgments over tens of words),
//! says how much the estimate can be trusted:
//!
//! - [`check_identifiability`]: the directed "beat" graph (winner → loser). The maximum-likelihood
//!   estimate exists iff that graph is strongly connected (Zermelo 1929, Ford 1957); otherwise some
//!   item never loses (its θ runs to +∞) or a group of items only ever beats another.
//! - [`fit`]: two estimators with the exact semantics of the `choix` Python package (0.4.1):
//!   - [`Method::Mm`] = `choix.mm_pairwise` (Hunter's MM fixed point, regularised by
//!     pseudo-counts: `w_i ← (W_i + α) / (D_i + α)`), accelerated by SQUAREM;
//!   - [`Method::Map`] = `choix.opt_pairwise` (minimise `α·Σθ² − log L(θ)`), solved by a sparse
//!     Newton / preconditioned-CG method.
//! - [`summarize`] / [`infer`]: Laplace standard errors, P(top item is best), the margin to the
//!   runner-up, and an α-sensitivity check that warns when `sigma_max` flips with the prior.
//!
//! # The default prior: `Map`, α = 0.5 ⇒ `θ_i ~ N(0, 1)`
//!
//! `choix.opt_pairwise` penalises with `alpha * np.sum(params**2)` (verified in `choix/opt.py`),
//! i.e. a prior density `∝ exp(−α θ²) = exp(−θ² / (2σ²))` with `σ² = 1 / (2α)`. (choix's
//! docstring says "variance 1/alpha"; the code gives `1/(2α)`.) So α = 0.5 is a standard-normal
//! prior on each log-strength. We make it the default because:
//! - with the tens of judgments TP2P collects, the MLE usually does not exist (an undefeated word
//!   is common) — α = 0 would refuse the data, and a tiny α returns huge, meaningless scores;
//! - N(0, 1) says "a word beats an average word with probability between 12% and 88% (±2σ)
//!   before seeing data", which is weak compared to a handful of unanimous judgments, so the
//!   ranking is driven by the data as soon as there is some;
//! - it is scale-free in the number of items (unlike MM's pseudo-counts, which depend on the
//!   `Σw = n` normalisation) and gives a proper posterior for the Laplace approximation.
//!
//! # Weights and ties
//!
//! A [`Comparison`] carries a positive `f64` weight: the log-likelihood is
//! `Σ_k weight_k · log σ(θ_winner − θ_loser)`, exactly as if the comparison were repeated `weight`
//! times. A tie is encoded as two comparisons of weight 0.5, one each way (the "half win"
//! convention, as in chess scoring and Davidson's tie model with the tie parameter dropped): its
//! likelihood term `½ log σ(d) + ½ log σ(−d)` is still a Bradley–Terry likelihood, maximised at
//! `d = 0`, so a tie pulls two items together without adding any model parameter.

mod crowd;
mod data;
mod draws;
mod identifiability;
mod laplace;
mod map;
mod mm;
mod par;
mod report;
mod summary;

use std::fmt;

use serde::{Deserialize, Serialize};

pub use crowd::{
    CrowdError, CrowdFit, CrowdInference, Reliability, ReliabilityPrior, fit_crowd, infer_crowd,
};
pub use identifiability::{Identifiability, check_identifiability};
pub use report::{
    AnnotatorGold, AnnotatorSummary, CONFIDENT_P_BEST, GoldCheck, GoldUsed, RankError, Ranking,
    Warning, annotated_comparisons, comparisons, rank, rank_checked, rank_with,
};
pub use summary::{
    Inference, ItemSummary, Sensitivity, SensitivityPoint, Summary, SummaryOptions, TopSummary,
    Unavailable, alpha_grid, alpha_sensitivity, argmax, argmax_among, by_score, infer, summarize,
};

/// One pairwise outcome between items (indices into the dataset's item list).
///
/// A plain judgment is `weight = 1.0`; a tie is recorded as two comparisons of weight `0.5`,
/// one each way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Index of the preferred item.
    pub winner: usize,
    /// Index of the rejected item.
    pub loser: usize,
    /// Multiplicity of the outcome (> 0).
    pub weight: f64,
}

/// Which estimator [`fit`] runs. Its names (`mm`, `map`; `opt` is `map`'s alias, any case)
/// are derived (strum) for `FromStr` and [`Method::as_str`], as serde's and clap's are.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    Deserialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantArray,
)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
#[strum(
    serialize_all = "snake_case",
    ascii_case_insensitive,
    parse_err_ty = ParamError,
    parse_err_fn = unknown_method
)]
pub enum Method {
    /// `choix.mm_pairwise`: MM fixed point, α = pseudo-count added to wins and denominators.
    #[cfg_attr(
        feature = "clap",
        value(
            help = "The paper's fixed point (Zermelo/Hunter MM) with choix.mm_pairwise's \
                      pseudo-count prior of strength alpha"
        )
    )]
    Mm,
    /// `choix.opt_pairwise`: minimiser of `α·Σθ² − log L(θ)` (Gaussian prior, variance `1/(2α)`).
    #[cfg_attr(
        feature = "clap",
        value(
            alias = "opt",
            help = "Maximum a posteriori, penalty alpha·Σθ² as in choix.opt_pairwise (Newton)"
        )
    )]
    #[strum(to_string = "map", serialize = "opt")]
    Map,
}

impl Method {
    /// Both estimators.
    pub const ALL: &[Self] = <Self as strum::VariantArray>::VARIANTS;

    /// Stable lowercase name (`"mm"` / `"map"`), as used in JSON and on the command line.
    pub fn as_str(self) -> &'static str {
        self.into()
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `FromStr`'s error for [`Method`] (strum's `parse_err_fn`).
fn unknown_method(name: &str) -> ParamError {
    ParamError::UnknownMethod {
        name: name.to_owned(),
    }
}

/// Which model [`rank_with`] fits: one reliable judge, or a crowd of annotators of unequal
/// reliability. Names `bt`, `crowd-bt` (also `crowd_bt`, `crowdbt`; any case), derived (strum).
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    Deserialize,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantArray,
)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
#[strum(
    serialize_all = "kebab-case",
    ascii_case_insensitive,
    parse_err_ty = ParamError,
    parse_err_fn = unknown_model
)]
pub enum Model {
    /// Bradley–Terry: every answer counts the same (paper Sec. 4.1).
    #[default]
    #[cfg_attr(
        feature = "clap",
        value(help = "Bradley–Terry: every answer counts the same (paper Sec. 4.1)")
    )]
    Bt,
    /// Crowd-BT (Chen et al. 2013): one reliability per annotator, fitted with the strengths.
    #[cfg_attr(
        feature = "clap",
        value(help = "Crowd-BT (Chen et al. 2013): one reliability per annotator, fitted jointly")
    )]
    #[strum(to_string = "crowd-bt", serialize = "crowd_bt", serialize = "crowdbt")]
    CrowdBt,
}

impl Model {
    /// Both models.
    pub const ALL: &[Self] = <Self as strum::VariantArray>::VARIANTS;

    /// Stable name (`"bt"` / `"crowd-bt"`), as used in JSON and on the command line.
    pub fn as_str(self) -> &'static str {
        self.into()
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `FromStr`'s error for [`Model`] (strum's `parse_err_fn`).
fn unknown_model(name: &str) -> ParamError {
    ParamError::UnknownModel {
        name: name.to_owned(),
    }
}

/// Invalid [`FitParams`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// α must be a finite number ≥ 0.
    #[error("alpha must be finite and >= 0, got {alpha}")]
    Alpha {
        /// The rejected value.
        alpha: f64,
    },
    /// The tolerance must be a finite number > 0.
    #[error("tol must be finite and > 0, got {tol}")]
    Tol {
        /// The rejected value.
        tol: f64,
    },
    /// At least one iteration is needed to produce an estimate.
    #[error("max_iter must be >= 1, got {max_iter}")]
    MaxIter {
        /// The rejected value.
        max_iter: usize,
    },
    /// A method name other than `mm` or `map`.
    #[error("unknown method {name:?} (expected \"mm\" or \"map\")")]
    UnknownMethod {
        /// The rejected name.
        name: String,
    },
    /// A model name other than `bt` or `crowd-bt`.
    #[error("unknown model {name:?} (expected \"bt\" or \"crowd-bt\")")]
    UnknownModel {
        /// The rejected name.
        name: String,
    },
}

/// Settings of [`fit`].
///
/// `tol` has choix's meaning for both methods: convergence is declared when the mean absolute
/// change of the (centred) parameters between successive iterates is `<= tol` (choix's
/// `NormOfDifferenceTest(order=1)` for MM; scipy's Newton-CG `xtol` for MAP).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitParams {
    /// Estimator.
    pub method: Method,
    /// Regularisation strength (see [`Method`]); 0 = plain maximum likelihood.
    pub alpha: f64,
    /// Mean absolute parameter change at which iteration stops.
    pub tol: f64,
    /// Cap on iterations: MM map evaluations for `Mm`, Newton steps for `Map`.
    pub max_iter: usize,
}

impl Default for FitParams {
    /// `Map`, α = 0.5 (`θ_i ~ N(0, 1)`, see the module docs), `tol = 1e-9`, `max_iter = 10_000`
    /// (choix's MM default cap; Newton needs tens of steps).
    fn default() -> Self {
        Self {
            method: Method::Map,
            alpha: 0.5,
            tol: 1e-9,
            max_iter: 10_000,
        }
    }
}

impl FitParams {
    /// Validated constructor.
    ///
    /// # Errors
    /// [`ParamError`] when α is negative or non-finite, `tol` is not finite and positive, or
    /// `max_iter` is 0.
    pub fn new(method: Method, alpha: f64, tol: f64, max_iter: usize) -> Result<Self, ParamError> {
        let params = Self {
            method,
            alpha,
            tol,
            max_iter,
        };
        params.check()?;
        Ok(params)
    }

    /// Checks the invariants that [`FitParams::new`] enforces (the fields are public).
    ///
    /// # Errors
    /// See [`FitParams::new`].
    pub fn check(&self) -> Result<(), ParamError> {
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return Err(ParamError::Alpha { alpha: self.alpha });
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(ParamError::Tol { tol: self.tol });
        }
        if self.max_iter == 0 {
            return Err(ParamError::MaxIter {
                max_iter: self.max_iter,
            });
        }
        Ok(())
    }
}

/// Why iteration stopped. Not converging is a property of the result, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The mean absolute change fell to `tol` or below.
    Converged,
    /// `max_iter` was reached first; `scores` is the last iterate.
    MaxIterations,
}

/// Result of [`fit`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// Estimated log-strengths θ, one per item, centred to mean 0.
    pub scores: Vec<f64>,
    /// MM map evaluations (`Mm`) or Newton steps (`Map`) performed.
    pub iterations: usize,
    /// Why iteration stopped.
    pub termination: Termination,
    /// Mean absolute change of θ in the last iteration (compare with `tol`).
    pub final_delta: f64,
    /// Unpenalised Bradley–Terry log-likelihood `Σ weight · log σ(θ_w − θ_l)` at `scores`.
    pub log_likelihood: f64,
    /// Estimator used.
    pub method: Method,
    /// Regularisation strength used.
    pub alpha: f64,
}

/// Errors of [`fit`] and [`summarize`]. Non-convergence is not one of them
/// (see [`Termination::MaxIterations`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Invalid [`FitParams`].
    #[error(transparent)]
    Params(#[from] ParamError),
    /// There is nothing to rank.
    #[error("n_items is 0: nothing to rank")]
    NoItems,
    /// A comparison names an item outside `0..n_items`.
    #[error("comparison #{index}: item {item} is out of range (n_items = {n_items})")]
    ItemOutOfRange {
        /// Position of the comparison in the input slice.
        index: usize,
        /// The offending item index.
        item: usize,
        /// Number of items.
        n_items: usize,
    },
    /// An item compared with itself carries no information and breaks the MM update.
    #[error("comparison #{index}: item {item} is compared with itself")]
    SelfComparison {
        /// Position of the comparison in the input slice.
        index: usize,
        /// The item.
        item: usize,
    },
    /// Weights must be finite and > 0.
    #[error("comparison #{index}: weight must be finite and > 0, got {weight}")]
    InvalidWeight {
        /// Position of the comparison in the input slice.
        index: usize,
        /// The rejected weight.
        weight: f64,
    },
    /// α = 0 asks for the maximum-likelihood estimate, which does not exist for this data.
    #[error(
        "the maximum-likelihood estimate does not exist (alpha = 0): {reason}; use alpha > 0 \
         (e.g. the default map prior alpha = 0.5, theta ~ N(0, 1))"
    )]
    NoMle {
        /// Human-readable diagnosis (never-losing / never-winning / unjudged items, components).
        reason: String,
        /// The full diagnosis.
        identifiability: Box<Identifiability>,
    },
    /// A fit passed to [`summarize`] does not belong to `n_items` items.
    #[error("the fit has {scores} scores but n_items = {n_items}")]
    ScoresLength {
        /// Number of items given.
        n_items: usize,
        /// Number of scores in the fit.
        scores: usize,
    },
    /// A non-finite value appeared during iteration (should not happen for valid input).
    #[error("{method} iteration {iteration}: non-finite parameters")]
    NonFinite {
        /// Estimator.
        method: Method,
        /// Iteration at which it happened.
        iteration: usize,
    },
}

/// Estimates Bradley–Terry log-strengths for `n_items` items from `comparisons`.
///
/// # Errors
/// Invalid parameters or comparisons, and [`FitError::NoMle`] when α = 0 and the MLE does not
/// exist (beat graph not strongly connected, or some item is in no comparison).
pub fn fit(
    n_items: usize,
    comparisons: &[Comparison],
    params: &FitParams,
) -> Result<Fit, FitError> {
    params.check()?;
    let agg = data::aggregate(n_items, comparisons)?;
    fit_aggregated(&agg, comparisons, params, None)
}

/// [`fit`] on already aggregated comparisons, from `start` (a nearby fit's scores) or θ = 0.
pub(crate) fn fit_aggregated(
    agg: &data::Aggregated,
    comparisons: &[Comparison],
    params: &FitParams,
    start: Option<&[f64]>,
) -> Result<Fit, FitError> {
    let n_items = agg.n_items;
    if params.alpha == 0.0 && n_items > 1 {
        let ident = check_identifiability(n_items, comparisons);
        if !ident.has_mle() {
            return Err(FitError::NoMle {
                reason: ident.explain(),
                identifiability: Box::new(ident),
            });
        }
    }
    let start = start.map_or_else(|| vec![0.0; n_items], <[f64]>::to_vec);
    let (scores, iterations, termination, final_delta) = if n_items == 1 {
        (vec![0.0], 0, Termination::Converged, 0.0)
    } else {
        match params.method {
            Method::Mm => mm::run(agg, params, start)?,
            Method::Map => map::run(agg, params, start)?,
        }
    };
    let log_likelihood = agg.log_likelihood(&scores);
    Ok(Fit {
        scores,
        iterations,
        termination,
        final_delta,
        log_likelihood,
        method: params.method,
        alpha: params.alpha,
    })
}

impl tp2p_fault::Classify for ParamError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

/// Invalid parameters and data without an MLE are the input's; the rest are numerical failures
/// or a caller's bug.
impl tp2p_fault::Classify for FitError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::input_if(matches!(self, Self::Params(_) | Self::NoMle { .. }))
    }
}
