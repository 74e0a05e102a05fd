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
use tp2p_prefs::gold::{GoldAction, GoldScore};
use tp2p_prefs::{Dataset, Format, Gold, Screen, Skipped, word_text};

use crate::{
    Comparison, CrowdError, Fit, FitError, FitParams, Identifiability, Method, Model,
    ReliabilityPrior, Summary, SummaryOptions, Termination, infer, infer_crowd,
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

/// [`comparisons`] with, for each, the index of its judgment's annotator, and the annotators
/// by index (in order of first answer; judgments without one share the annotator `None`).
pub fn annotated_comparisons(
    dataset: &Dataset,
) -> (Vec<Comparison>, Vec<usize>, Vec<Option<String>>) {
    let mut names: Vec<Option<String>> = Vec::new();
    let mut index: std::collections::HashMap<Option<&str>, usize> =
        std::collections::HashMap::new();
    let mut of = Vec::with_capacity(dataset.judgments().len());
    for j in dataset.judgments() {
        let key = j.annotator.as_deref();
        let k = *index.entry(key).or_insert_with(|| {
            names.push(key.map(str::to_owned));
            names.len() - 1
        });
        of.push(k);
        if j.tie {
            of.push(k);
        }
    }
    (comparisons(dataset), of, names)
}

/// One annotator in a [`Ranking`] (`tp2p infer`'s table of annotators).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnnotatorSummary {
    /// The name in the dataset (`None`: judgments without an annotator).
    pub annotator: Option<String>,
    /// Judgments (ties included).
    pub n: usize,
    /// Crowd-BT's reliability `η` (`None` under `bt`).
    pub reliability: Option<f64>,
    /// Its standard error given the strengths.
    pub reliability_se: Option<f64>,
    /// Fraction of the annotator's non-tie judgments that the fitted ranking agrees with
    /// (a judgment between equal scores counts ½); `None` without non-tie judgments.
    pub agreement: Option<f64>,
    /// Their gold questions and what was done to them (`tp2p infer --gold` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gold: Option<AnnotatorGold>,
}

/// One annotator's answers to gold questions ([`tp2p_prefs::gold`]) and the screen's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnnotatorGold {
    /// Judgments on gold pairs.
    pub n: usize,
    /// Their gold accuracy; `None` without any.
    pub accuracy: Option<f64>,
    /// What the screen did (always `kept` without one).
    pub action: GoldAction,
    /// The weight each of their judgments had in the fit.
    pub weight: f64,
}

/// Gold questions to score the annotators by, and optionally a screen acting on the scores.
#[derive(Debug, Clone, Copy)]
pub struct GoldCheck<'a> {
    /// The gold questions.
    pub gold: &'a Gold,
    /// Drop or down-weight annotators below a minimum accuracy (`None`: only report).
    pub screen: Option<Screen>,
}

/// The gold questions a [`Ranking`] was checked against (`--json`'s `gold`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoldUsed {
    /// The gold file.
    pub source: String,
    /// Its pairs.
    pub pairs: usize,
    /// The screen, if any.
    pub screen: Option<Screen>,
}

impl GoldCheck<'_> {
    /// Each annotator's gold score and verdict, by name.
    fn verdicts(&self, dataset: &Dataset) -> Vec<(GoldScore, AnnotatorGold)> {
        self.gold
            .score(dataset)
            .into_iter()
            .map(|s| {
                let accuracy = s.accuracy();
                let (action, weight) = self
                    .screen
                    .map_or((GoldAction::Kept, 1.0), |sc| sc.action(accuracy));
                let g = AnnotatorGold {
                    n: s.n,
                    accuracy,
                    action,
                    weight,
                };
                (s, g)
            })
            .collect()
    }
}

/// The weight of each comparison of `dataset` (in [`comparisons`]' order: a tie's two
/// comparisons share its judgment's), by its annotator's verdict.
fn comparison_weights(dataset: &Dataset, verdicts: &[(GoldScore, AnnotatorGold)]) -> Vec<f64> {
    let mut out = Vec::with_capacity(dataset.judgments().len());
    for j in dataset.judgments() {
        let w = verdicts
            .iter()
            .find(|(s, _)| s.annotator == j.annotator)
            .map_or(1.0, |(_, g)| g.weight);
        out.push(w);
        if j.tie {
            out.push(w);
        }
    }
    out
}

/// Scales each comparison by its weight and leaves out those of weight 0 (with their entry in
/// `of`, the annotator index per comparison, when given).
fn apply_weights(cmp: &mut Vec<Comparison>, of: Option<&mut Vec<usize>>, weights: &[f64]) {
    let keep: Vec<bool> = weights.iter().map(|&w| w > 0.0).collect();
    if let Some(of) = of {
        let mut k = keep.iter();
        of.retain(|_| k.next().copied().unwrap_or(true));
    }
    let mut i = 0;
    cmp.retain_mut(|c| {
        let w = weights.get(i).copied().unwrap_or(1.0);
        i += 1;
        c.weight *= w;
        w > 0.0
    });
}

/// The annotators of `dataset` (names as from [`annotated_comparisons`]) with their agreement
/// with `scores`, and `reliability` when the model fitted one.
fn annotator_summaries(
    dataset: &Dataset,
    names: &[Option<String>],
    scores: &[f64],
    reliability: Option<&[crate::Reliability]>,
) -> Vec<AnnotatorSummary> {
    let mut out: Vec<AnnotatorSummary> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let r = reliability.and_then(|r| r.get(k));
            AnnotatorSummary {
                annotator: name.clone(),
                n: 0,
                reliability: r.map(|r| r.eta),
                reliability_se: r.and_then(|r| r.se),
                agreement: None,
                gold: None,
            }
        })
        .collect();
    let mut agree = vec![(0.0, 0usize); names.len()];
    for j in dataset.judgments() {
        let Some(k) = names
            .iter()
            .position(|n| n.as_deref() == j.annotator.as_deref())
        else {
            continue;
        };
        out[k].n += 1;
        if !j.tie {
            let d = scores.get(j.preferred).copied().unwrap_or(0.0)
                - scores.get(j.rejected).copied().unwrap_or(0.0);
            agree[k].0 += if d.abs() <= 1e-9 {
                0.5
            } else {
                f64::from(u8::from(d > 0.0))
            };
            agree[k].1 += 1;
        }
    }
    for (a, (sum, count)) in out.iter_mut().zip(agree) {
        a.agreement = (count > 0).then(|| sum / count as f64);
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
    /// An annotator disagrees with the fitted ranking on most of their answers.
    Contrary {
        /// The annotator (`None`: judgments without one).
        annotator: Option<String>,
        /// Their agreement with the ranking.
        agreement: f64,
        /// Their judgments.
        n: usize,
        /// The model that ranked.
        model: Model,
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
            Self::Contrary {
                annotator,
                agreement,
                n,
                model,
            } => {
                let who = annotator.as_deref().unwrap_or("(no annotator)");
                write!(
                    f,
                    "annotator {who} agrees with the ranking on {:.0}% of {n} judgment(s)",
                    100.0 * agreement
                )?;
                match model {
                    Model::Bt => {
                        f.write_str(": a crowd of unequal reliability (try the crowd-bt model)")
                    }
                    Model::CrowdBt => f.write_str(": crowd-bt counts their answers reversed"),
                }
            }
        }
    }
}

impl Warning {
    /// The stable name of the warning's kind (`no-mle`, `tied`, `uncertain`, `prior-flips`,
    /// `contrary`, `iteration-cap`, `skipped`), for scripts; the message may change wording.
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
    /// The model fitted.
    pub model: Model,
    /// Beat-graph diagnosis.
    pub identifiability: Identifiability,
    /// The fit (scores by item index, centred).
    pub fit: Fit,
    /// Ranking, standard errors, P(best), margin, α-sensitivity.
    pub summary: Summary,
    /// The annotators, in order of first judgment.
    pub annotators: Vec<AnnotatorSummary>,
    /// The top word: `sigma_max`.
    pub sigma_max: Vec<String>,
    /// What a user should know before trusting `sigma_max`.
    pub warnings: Vec<Warning>,
    /// The gold questions the annotators were scored on (`tp2p infer --gold` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gold: Option<GoldUsed>,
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
    /// The Crowd-BT model could not be set up (method, prior).
    #[error("cannot fit Crowd-BT")]
    Crowd(#[source] CrowdError),
}

/// Ranks the behaviours of `dataset` with Bradley–Terry ([`rank_with`] and [`Model::Bt`]).
///
/// # Errors
/// [`RankError::NoMle`] for `alpha = 0` on data without a finite MLE (naming the items),
/// [`RankError::Fit`] for invalid parameters.
pub fn rank(
    dataset: &Dataset,
    params: &FitParams,
    options: &SummaryOptions,
) -> Result<Ranking, RankError> {
    rank_with(dataset, Model::Bt, params, options)
}

/// What either model hands to the report.
struct Fitted {
    identifiability: Identifiability,
    fit: Fit,
    summary: Summary,
    reliability: Option<Vec<crate::Reliability>>,
}

/// Fits `model` (Crowd-BT with the default [`ReliabilityPrior`]).
fn fit_model(
    dataset: &Dataset,
    model: Model,
    params: &FitParams,
    options: &SummaryOptions,
    names: &mut Vec<Option<String>>,
    weights: Option<&[f64]>,
) -> Result<Fitted, CrowdError> {
    let n = dataset.items().len();
    match model {
        Model::Bt => {
            let mut cmp = comparisons(dataset);
            if let Some(w) = weights {
                apply_weights(&mut cmp, None, w);
            }
            let inf = infer(n, &cmp, params, options)?;
            Ok(Fitted {
                identifiability: inf.identifiability,
                fit: inf.fit,
                summary: inf.summary,
                reliability: None,
            })
        }
        Model::CrowdBt => {
            let (mut cmp, mut of, who) = annotated_comparisons(dataset);
            if let Some(w) = weights {
                apply_weights(&mut cmp, Some(&mut of), w);
            }
            *names = who;
            let prior = ReliabilityPrior::default();
            let inf = infer_crowd(n, &cmp, &of, names.len(), params, &prior, options)?;
            Ok(Fitted {
                identifiability: inf.identifiability,
                fit: inf.crowd.fit,
                summary: inf.summary,
                reliability: Some(inf.crowd.reliability),
            })
        }
    }
}

/// Ranks the behaviours of `dataset` with `model`.
///
/// # Errors
/// [`RankError::NoMle`] for `alpha = 0` on data without a finite MLE (naming the items),
/// [`RankError::Fit`] for invalid parameters, [`RankError::Crowd`] for a method other than
/// `map` with [`Model::CrowdBt`].
pub fn rank_with(
    dataset: &Dataset,
    model: Model,
    params: &FitParams,
    options: &SummaryOptions,
) -> Result<Ranking, RankError> {
    rank_checked(dataset, model, params, options, None)
}

/// [`rank_with`], with the annotators scored on gold questions and, under a [`Screen`],
/// dropped or down-weighted by it before the fit (each annotator's [`AnnotatorGold`] says
/// which).
///
/// # Errors
/// As [`rank_with`].
pub fn rank_checked(
    dataset: &Dataset,
    model: Model,
    params: &FitParams,
    options: &SummaryOptions,
    gold: Option<&GoldCheck<'_>>,
) -> Result<Ranking, RankError> {
    if model == Model::CrowdBt && params.method != Method::Map {
        return Err(RankError::Crowd(CrowdError::Method {
            method: params.method,
        }));
    }
    let words = dataset.items().to_vec();
    let label = |item: usize| Labelled {
        item,
        word: words.get(item).cloned().unwrap_or_default(),
    };
    let mut names = Vec::new();
    let verdicts = gold.map(|g| g.verdicts(dataset));
    let weights = verdicts
        .as_deref()
        .filter(|_| gold.is_some_and(|g| g.screen.is_some()))
        .map(|v| comparison_weights(dataset, v));
    let fitted = fit_model(
        dataset,
        model,
        params,
        options,
        &mut names,
        weights.as_deref(),
    );
    let inference = fitted.map_err(|e| match e {
        CrowdError::Fit(FitError::NoMle {
            identifiability, ..
        }) => RankError::NoMle {
            dataset: dataset.source().to_owned(),
            reason: identifiability.explain_with(|i| label(i).to_string()),
        },
        CrowdError::Fit(e) => RankError::Fit(e),
        e => RankError::Crowd(e),
    })?;
    if names.is_empty() {
        names = annotated_comparisons(dataset).2;
    }
    let mut annotators = annotator_summaries(
        dataset,
        &names,
        &inference.fit.scores,
        inference.reliability.as_deref(),
    );
    attach_gold(&mut annotators, verdicts.into_iter().flatten());
    let warnings = warnings(dataset, model, params, &inference, &annotators, &label);
    let summary = inference.summary;
    let sigma_max = words.get(summary.top.item).cloned().unwrap_or_default();
    Ok(Ranking {
        source: dataset.source().to_owned(),
        format: dataset.format(),
        n_judgments: dataset.judgments().len(),
        n_ties: dataset.judgments().iter().filter(|j| j.tie).count(),
        n_cannot_tell: dataset.cannot_tell().len(),
        skipped: dataset.skipped().to_vec(),
        words,
        model,
        identifiability: inference.identifiability,
        fit: inference.fit,
        summary,
        annotators,
        sigma_max,
        warnings,
        gold: gold.map(|g| GoldUsed {
            source: g.gold.source.clone(),
            pairs: g.gold.pairs.len(),
            screen: g.screen,
        }),
    })
}

/// Each annotator's gold verdict, on their summary.
fn attach_gold(
    annotators: &mut [AnnotatorSummary],
    verdicts: impl IntoIterator<Item = (GoldScore, AnnotatorGold)>,
) {
    for (s, g) in verdicts {
        if let Some(a) = annotators.iter_mut().find(|a| a.annotator == s.annotator) {
            if g.weight == 0.0 {
                // Left out of the fit: Crowd-BT's η for them would be its prior alone.
                (a.reliability, a.reliability_se) = (None, None);
            }
            a.gold = Some(g);
        }
    }
}

/// Fewest judgments for which an annotator's disagreement is worth a warning.
const CONTRARY_MIN_JUDGMENTS: usize = 5;

/// The warnings of a ranking, in a fixed order.
fn warnings(
    dataset: &Dataset,
    model: Model,
    params: &FitParams,
    inference: &Fitted,
    annotators: &[AnnotatorSummary],
    label: &dyn Fn(usize) -> Labelled,
) -> Vec<Warning> {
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
    warnings.extend(top_warnings(&inference.summary, label));
    for a in annotators {
        let left_out = a.gold.as_ref().is_some_and(|g| g.weight == 0.0);
        if let Some(agreement) = a.agreement
            && agreement < 0.5
            && a.n >= CONTRARY_MIN_JUDGMENTS
            && !left_out
        {
            warnings.push(Warning::Contrary {
                annotator: a.annotator.clone(),
                agreement,
                n: a.n,
                model,
            });
        }
    }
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
    warnings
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
            Self::Crowd(c) => c.fault(),
        }
    }
}
