//! A preference dataset → identifiability check → Bradley–Terry fit → a [`Ranking`] that says
//! how far to trust `sigma_max` (paper Sec. 4.1).
//!
//! The paper's regime (about 15 judgments) rarely has a finite maximum-likelihood estimate, so
//! the prior decides the scale of the scores and can decide `sigma_max` itself. The ranking
//! therefore carries, beside the scores, the beat-graph diagnosis, P(`sigma_max` is the best),
//! the margin to the runner-up, the α-sensitivity check, and typed [`Warning`]s built from
//! them.

use std::fmt;

use serde::{Serialize, Serializer};
use tp2p_prefs::{Dataset, Format, Skipped, word_text};

use crate::{
    Comparison, Fit, FitError, FitParams, Identifiability, Method, Summary, SummaryOptions,
    Termination, infer,
};

/// Below this P(best) the ranking warns that `sigma_max` is uncertain.
pub const CONFIDENT_P_BEST: f64 = 0.95;

/// One [`Comparison`] of weight 1 per judgment, or two of weight 0.5 (one each way) per tie,
/// in judgment order. Repeated judgments are not merged.
pub fn comparisons(dataset: &Dataset) -> Vec<Comparison> {
    let mut out = Vec::with_capacity(dataset.judgments().len());
    for j in dataset.judgments() {
        let c = |winner, loser, weight| Comparison {
            winner,
            loser,
            weight,
        };
        if j.tie {
            out.push(c(j.preferred, j.rejected, 0.5));
            out.push(c(j.rejected, j.preferred, 0.5));
        } else {
            out.push(c(j.preferred, j.rejected, 1.0));
        }
    }
    out
}

/// An item and its word, as warnings name it: `#3 (pickup_key open_door)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Labelled {
    /// The item.
    pub item: usize,
    /// Its word.
    pub word: Vec<String>,
}

impl fmt::Display for Labelled {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{} ({})", self.item, word_text(&self.word))
    }
}

/// What a user should know before trusting `sigma_max`. Its `kind` ([`Warning::kind`], e.g.
/// `no-mle`) is stable; `--json` writes `{"kind", "message"}`.
#[derive(Debug, Clone, PartialEq, strum::IntoStaticStr)]
#[strum(serialize_all = "kebab-case")]
#[non_exhaustive]
pub enum Warning {
    /// The MLE does not exist; the prior sets the scale.
    NoMle {
        /// Which items never lose or never win, and the components.
        reason: String,
        /// The estimator.
        method: Method,
        /// Its prior strength.
        alpha: f64,
    },
    /// The top items have equal scores; the first in file order was taken.
    Tied {
        /// The items tied with `sigma_max`.
        with: Vec<Labelled>,
    },
    /// P(best) is below [`CONFIDENT_P_BEST`].
    Uncertain {
        /// P(best).
        p_best: f64,
        /// `sigma_max` and the runner-up: the pair to ask about next.
        ask: Option<(Labelled, Labelled)>,
    },
    /// The argmax moves over the α grid.
    PriorFlips {
        /// (α, argmax) on the grid.
        moves: Vec<(f64, Labelled)>,
    },
    /// The fit stopped at its iteration cap.
    IterationCap {
        /// Iterations run.
        iterations: usize,
        /// Last change.
        delta: f64,
    },
    /// Invalid lines were skipped while reading.
    Skipped {
        /// How many.
        lines: usize,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoMle {
                reason,
                method,
                alpha,
            } => write!(
                f,
                "no finite maximum-likelihood estimate: {reason}; the prior ({method} alpha = \
                 {alpha}) sets the scale of the scores and can decide sigma_max"
            ),
            Self::Tied { with } => {
                let others: Vec<String> = with.iter().map(ToString::to_string).collect();
                write!(
                    f,
                    "sigma_max is tied with {}: the data cannot tell them apart; the first in \
                     file order was taken",
                    others.join(", ")
                )
            }
            Self::Uncertain { p_best, ask } => {
                write!(
                    f,
                    "sigma_max is uncertain: P(best) = {p_best:.2} under the Laplace posterior"
                )?;
                match ask {
                    Some((a, b)) => write!(f, "; ask for more judgments between {a} and {b}"),
                    None => Ok(()),
                }
            }
            Self::PriorFlips { moves } => {
                let moves: Vec<String> = moves
                    .iter()
                    .map(|(alpha, item)| format!("alpha {alpha} → {item}"))
                    .collect();
                write!(
                    f,
                    "sigma_max changes with the prior strength: {}",
                    moves.join(", ")
                )
            }
            Self::IterationCap { iterations, delta } => write!(
                f,
                "the fit stopped at the iteration cap ({iterations} iterations, last change \
                 {delta:.2e}); scores may be inaccurate"
            ),
            Self::Skipped { lines } => write!(f, "{lines} invalid line(s) were skipped"),
        }
    }
}

impl Warning {
    /// The stable name of the warning's kind (`no-mle`, `tied`, `uncertain`, `prior-flips`,
    /// `iteration-cap`, `skipped`), for scripts; the message may change wording.
    pub fn kind(&self) -> &'static str {
        self.into()
    }
}

/// Warnings serialise as `{"kind": "no-mle", "message": "..."}`.
impl Serialize for Warning {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct as _;
        let mut st = s.serialize_struct("Warning", 2)?;
        st.serialize_field("kind", self.kind())?;
        st.serialize_field("message", &self.to_string())?;
        st.end()
    }
}

/// A ranked dataset: everything `tp2p infer` reports (its `--json` is this struct).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ranking {
    /// The dataset's name (its path).
    pub source: String,
    /// Its format.
    pub format: Format,
    /// Judgments read.
    pub n_judgments: usize,
    /// Of which ties.
    pub n_ties: usize,
    /// Can't-tell records read (kept in the dataset, not ranked).
    pub n_cannot_tell: usize,
    /// Lines skipped while reading.
    pub skipped: Vec<Skipped>,
    /// The word of each item, by item index.
    pub words: Vec<Vec<String>>,
    /// Beat-graph diagnosis.
    pub identifiability: Identifiability,
    /// The fit (scores by item index, centred).
    pub fit: Fit,
    /// Ranking, standard errors, P(best), margin, α-sensitivity.
    pub summary: Summary,
    /// The top word: `sigma_max`.
    pub sigma_max: Vec<String>,
    /// What a user should know before trusting `sigma_max`.
    pub warnings: Vec<Warning>,
}

/// Why a dataset could not be ranked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RankError {
    /// `alpha = 0` on data whose maximum-likelihood estimate does not exist.
    #[error(
        "{dataset}: the maximum-likelihood estimate does not exist (alpha = 0): {reason}; use \
         alpha > 0 (the default, map with alpha = 0.5, is a N(0, 1) prior on the scores)"
    )]
    NoMle {
        /// The dataset.
        dataset: String,
        /// Which items never lose / never win, components.
        reason: String,
    },
    /// The fit failed (invalid parameters, or a numerical failure).
    #[error("cannot fit Bradley–Terry")]
    Fit(#[source] FitError),
}

/// Ranks the behaviours of `dataset`.
///
/// # Errors
/// [`RankError::NoMle`] for `alpha = 0` on data without a finite MLE (naming the items),
/// [`RankError::Fit`] for invalid parameters.
pub fn rank(
    dataset: &Dataset,
    params: &FitParams,
    options: &SummaryOptions,
) -> Result<Ranking, RankError> {
    let words = dataset.items().to_vec();
    let label = |item: usize| Labelled {
        item,
        word: words.get(item).cloned().unwrap_or_default(),
    };
    let inference = match infer(words.len(), &comparisons(dataset), params, options) {
        Ok(inf) => inf,
        Err(FitError::NoMle {
            identifiability, ..
        }) => {
            return Err(RankError::NoMle {
                dataset: dataset.source().to_owned(),
                reason: identifiability.explain_with(|i| label(i).to_string()),
            });
        }
        Err(e) => return Err(RankError::Fit(e)),
    };
    let summary = inference.summary;
    let sigma_max = words.get(summary.top.item).cloned().unwrap_or_default();
    let mut warnings = Vec::new();
    if !inference.identifiability.has_mle() {
        warnings.push(Warning::NoMle {
            reason: inference
                .identifiability
                .explain_with(|i| label(i).to_string()),
            method: params.method,
            alpha: params.alpha,
        });
    }
    warnings.extend(top_warnings(&summary, &label));
    if inference.fit.termination == Termination::MaxIterations {
        warnings.push(Warning::IterationCap {
            iterations: inference.fit.iterations,
            delta: inference.fit.final_delta,
        });
    }
    if !dataset.skipped().is_empty() {
        warnings.push(Warning::Skipped {
            lines: dataset.skipped().len(),
        });
    }
    Ok(Ranking {
        source: dataset.source().to_owned(),
        format: dataset.format(),
        n_judgments: dataset.judgments().len(),
        n_ties: dataset.judgments().iter().filter(|j| j.tie).count(),
        n_cannot_tell: dataset.cannot_tell().len(),
        skipped: dataset.skipped().to_vec(),
        words,
        identifiability: inference.identifiability,
        fit: inference.fit,
        summary,
        sigma_max,
        warnings,
    })
}

/// Warnings about the top of the ranking: ties, P(best), the prior's influence.
fn top_warnings(summary: &Summary, label: &dyn Fn(usize) -> Labelled) -> Vec<Warning> {
    let mut out = Vec::new();
    let top = &summary.top;
    if !top.tied_with.is_empty() {
        out.push(Warning::Tied {
            with: top.tied_with.iter().map(|&i| label(i)).collect(),
        });
    }
    if let Some(p) = top.p_best
        && p < CONFIDENT_P_BEST
    {
        out.push(Warning::Uncertain {
            p_best: p,
            ask: top.runner_up.map(|r| (label(top.item), label(r))),
        });
    }
    if let Some(s) = summary.sensitivity.as_ref().filter(|s| s.sigma_max_flips) {
        out.push(Warning::PriorFlips {
            moves: s
                .points
                .iter()
                .map(|pt| (pt.alpha, label(pt.argmax)))
                .collect(),
        });
    }
    out
}

impl tp2p_fault::Classify for RankError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Fit(f) => f.fault(),
            Self::NoMle { .. } => tp2p_fault::Fault::Input,
        }
    }
}
