//! `tp2p infer`: a preference dataset → identifiability check → Bradley–Terry fit → a ranking
//! that says how far to trust `sigma_max` (paper Sec. 4.1).
//!
//! The paper's regime (about 15 judgments) rarely has a finite maximum-likelihood estimate, so the
//! prior decides the scale of the scores and can decide `sigma_max` itself. The report therefore
//! carries, beside the ranking, the beat-graph diagnosis, P(`sigma_max` is the best), the margin
//! to the runner-up, the α-sensitivity check, and plain-language warnings built from them.

use std::fmt;

use serde::Serialize;

use tp2p_monitor::Params;

use crate::bt::{self, FitError, FitParams, Identifiability, Summary, SummaryOptions};
use crate::error::HostError;
use crate::export::{self, Compiled};
use crate::prefs::{Dataset, Format, Skipped};

/// Below this P(best) the report warns that `sigma_max` is uncertain.
pub const CONFIDENT_P_BEST: f64 = 0.95;

/// Everything `tp2p infer` prints (`--json` is this struct; see `docs/cli.md`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InferReport {
    /// The dataset's name (its path).
    pub source: String,
    /// Its format.
    pub format: Format,
    /// Judgments read.
    pub n_judgments: usize,
    /// Of which ties.
    pub n_ties: usize,
    /// Lines skipped with `--skip-invalid`.
    pub skipped: Vec<Skipped>,
    /// The word of each item, by item index.
    pub words: Vec<Vec<String>>,
    /// Beat-graph diagnosis.
    pub identifiability: Identifiability,
    /// The fit (scores by item index, centred).
    pub fit: bt::Fit,
    /// Ranking, standard errors, P(best), margin, α-sensitivity.
    pub summary: Summary,
    /// The top word: `sigma_max`.
    pub sigma_max: Vec<String>,
    /// What a user should know before trusting `sigma_max`.
    pub warnings: Vec<String>,
    /// Rows of the human table (all when `None`).
    #[serde(skip)]
    pub rows: Option<usize>,
}

/// A word as text: events joined by spaces, `(empty)` for the empty word.
pub fn word_text(word: &[String]) -> String {
    if word.is_empty() {
        "(empty)".to_owned()
    } else {
        word.join(" ")
    }
}

/// Compiles the `sigma_max` of `report` (inferred from `dataset`) into a task. The vocabulary
/// is every event name of the dataset, then `extra`, so the monitor recognises off-task events.
///
/// # Errors
/// [`HostError::EmptySigmaMax`] when the top word is empty, and the errors of
/// [`export::compile_sequence`].
pub fn compile_sigma_max(
    dataset: &Dataset,
    report: &InferReport,
    params: Params,
    extra: &[String],
) -> Result<Compiled, HostError> {
    if report.sigma_max.is_empty() {
        return Err(HostError::EmptySigmaMax {
            dataset: dataset.source().to_owned(),
        });
    }
    let mut vocabulary: Vec<String> = dataset
        .event_names()
        .into_iter()
        .map(str::to_owned)
        .collect();
    vocabulary.extend_from_slice(extra);
    export::compile_sequence(&report.sigma_max, &vocabulary, params)
}

/// Ranks the behaviours of `dataset`.
///
/// # Errors
/// [`HostError::NoMle`] for `alpha = 0` on data without a finite MLE (naming the items),
/// [`HostError::Fit`] for invalid parameters.
pub fn infer_dataset(
    dataset: &Dataset,
    params: &FitParams,
    options: &SummaryOptions,
) -> Result<InferReport, HostError> {
    let words = dataset.items().to_vec();
    let label = |i: usize| {
        format!(
            "#{i} ({})",
            words.get(i).map_or_else(String::new, |w| word_text(w))
        )
    };
    let comparisons = dataset.comparisons();
    let inference = match bt::infer(words.len(), &comparisons, params, options) {
        Ok(inf) => inf,
        Err(FitError::NoMle {
            identifiability, ..
        }) => {
            return Err(HostError::NoMle {
                dataset: dataset.source().to_owned(),
                reason: identifiability.explain_with(label),
            });
        }
        Err(e) => return Err(HostError::Fit(e)),
    };
    let summary = inference.summary;
    let top = summary.top.item;
    let sigma_max = words.get(top).cloned().unwrap_or_default();
    let mut warnings = Vec::new();
    let ident = &inference.identifiability;
    if !ident.has_mle() {
        warnings.push(format!(
            "no finite maximum-likelihood estimate: {}; the prior ({} alpha = {}) sets the scale \
             of the scores and can decide sigma_max",
            ident.explain_with(label),
            params.method,
            params.alpha
        ));
    }
    if !summary.top.tied_with.is_empty() {
        let others: Vec<String> = summary.top.tied_with.iter().map(|&i| label(i)).collect();
        warnings.push(format!(
            "sigma_max is tied with {}: the data cannot tell them apart; the first in file order \
             was taken",
            others.join(", ")
        ));
    }
    if let Some(p) = summary.top.p_best
        && p < CONFIDENT_P_BEST
    {
        let ask = summary.top.runner_up.map_or_else(String::new, |r| {
            format!(
                "; ask for more judgments between {} and {}",
                label(top),
                label(r)
            )
        });
        warnings.push(format!(
            "sigma_max is uncertain: P(best) = {p:.2} under the Laplace posterior{ask}"
        ));
    }
    if let Some(s) = summary.sensitivity.as_ref().filter(|s| s.sigma_max_flips) {
        let moves: Vec<String> = s
            .points
            .iter()
            .map(|pt| format!("alpha {} → {}", pt.alpha, label(pt.argmax)))
            .collect();
        warnings.push(format!(
            "sigma_max changes with the prior strength: {}",
            moves.join(", ")
        ));
    }
    if inference.fit.termination == bt::Termination::MaxIterations {
        warnings.push(format!(
            "the fit stopped at the iteration cap ({} iterations, last change {:.2e}); scores may \
             be inaccurate",
            inference.fit.iterations, inference.fit.final_delta
        ));
    }
    if !dataset.skipped().is_empty() {
        warnings.push(format!(
            "{} invalid line(s) were skipped (--skip-invalid)",
            dataset.skipped().len()
        ));
    }
    Ok(InferReport {
        source: dataset.source().to_owned(),
        format: dataset.format(),
        n_judgments: dataset.judgments().len(),
        n_ties: dataset.judgments().iter().filter(|j| j.tie).count(),
        skipped: dataset.skipped().to_vec(),
        words,
        identifiability: inference.identifiability,
        fit: inference.fit,
        summary,
        sigma_max,
        warnings,
        rows: None,
    })
}

fn opt(x: Option<f64>, prec: usize) -> String {
    x.map_or_else(|| "-".to_owned(), |v| format!("{v:.prec$}"))
}

impl fmt::Display for InferReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.summary;
        writeln!(
            f,
            "{}: {} judgments ({} ties) over {} distinct behaviours",
            self.source,
            self.n_judgments,
            self.n_ties,
            self.words.len()
        )?;
        let id = &self.identifiability;
        writeln!(
            f,
            "beat graph: {} strongly connected component(s), {} never lose, {} never win → {}",
            id.n_strong_components,
            id.never_lose.len(),
            id.never_win.len(),
            if id.has_mle() {
                "the MLE exists"
            } else {
                "no finite MLE; the prior regularises"
            }
        )?;
        writeln!(
            f,
            "fit: {} alpha = {}, {} after {} iteration(s), log-likelihood {:.4}",
            self.fit.method,
            self.fit.alpha,
            match self.fit.termination {
                bt::Termination::Converged => "converged",
                bt::Termination::MaxIterations => "stopped at the iteration cap",
            },
            self.fit.iterations,
            self.fit.log_likelihood
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:>4}  {:>5}  {:>8}  {:>6}  {:>5}  {:>6}  behaviour",
            "rank", "item", "score", "se", "wins", "losses"
        )?;
        let shown = self.rows.unwrap_or(s.ranking.len()).min(s.ranking.len());
        for &i in s.ranking.iter().take(shown) {
            let Some(it) = s.items.get(i) else { continue };
            let word = self.words.get(i).map_or_else(String::new, |w| word_text(w));
            writeln!(
                f,
                "{:>4}  {:>5}  {:>8.4}  {:>6}  {:>5.1}  {:>6.1}  {word}",
                it.rank,
                format!("#{i}"),
                it.score,
                opt(it.se, 3),
                it.wins,
                it.losses
            )?;
        }
        if shown < s.ranking.len() {
            writeln!(
                f,
                "   … {} more (use --top N or --json)",
                s.ranking.len() - shown
            )?;
        }
        writeln!(f)?;
        self.fmt_top(f)?;
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}

impl InferReport {
    /// The `sigma_max` block: P(best), margin, α-sensitivity.
    fn fmt_top(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.summary;
        writeln!(f, "sigma_max = {}", word_text(&self.sigma_max))?;
        let t = &s.top;
        match t.p_best {
            Some(p) => writeln!(
                f,
                "  P(best) = {p:.3} ({} posterior draws, seed {})",
                t.p_best_draws, t.p_best_seed
            )?,
            None => writeln!(
                f,
                "  P(best) not computed: {}",
                s.uncertainty_unavailable
                    .as_deref()
                    .unwrap_or("unavailable")
            )?,
        }
        if let (Some(r), Some(m)) = (t.runner_up, t.margin) {
            writeln!(
                f,
                "  margin to runner-up #{r}: {m:.4} ± {}",
                opt(t.margin_se, 4)
            )?;
        }
        if let Some(sens) = &s.sensitivity {
            let pts: Vec<String> = sens
                .points
                .iter()
                .map(|p| format!("{} → #{}", p.alpha, p.argmax))
                .collect();
            writeln!(
                f,
                "  alpha sensitivity: {} ({})",
                pts.join(", "),
                if sens.sigma_max_flips {
                    "FLIPS"
                } else {
                    "stable"
                }
            )?;
        }
        Ok(())
    }
}
