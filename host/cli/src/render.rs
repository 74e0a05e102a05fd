//! Human-readable tables of the libraries' reports, with the command line's hints (flag names)
//! that the libraries do not know.

use std::fmt;

use tp2p_bt::{AnnotatorGold, AnnotatorSummary, Model, Ranking, Termination, Warning};
use tp2p_prefs::gold::{GoldAction, GoldPolicy};
use tp2p_prefs::word_text;
use tp2p_task::Example2;

/// A warning as the command line prints it: with the flag that caused it, where there is one.
pub(crate) fn warning(w: &Warning) -> String {
    match w {
        Warning::Skipped { .. } => format!("{w} (--skip-invalid)"),
        _ => w.to_string(),
    }
}

/// `tp2p infer`'s table: the ranking, `sigma_max` with its uncertainty, the warnings.
pub(crate) struct RankingTable<'a> {
    ranking: &'a Ranking,
    /// Rows of the table (all when `None`).
    rows: Option<usize>,
}

impl<'a> RankingTable<'a> {
    /// The table of `ranking` with at most `rows` rows.
    pub(crate) fn new(ranking: &'a Ranking, rows: Option<usize>) -> Self {
        Self { ranking, rows }
    }
}

fn opt(x: Option<f64>, prec: usize) -> String {
    x.map_or_else(|| "-".to_owned(), |v| format!("{v:.prec$}"))
}

impl fmt::Display for RankingTable<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.ranking;
        let s = &r.summary;
        self.fmt_header(f)?;
        writeln!(f)?;
        writeln!(
            f,
            "{:>4}  {:>5}  {:>8}  {:>6}  {:>5}  {:>6}  behaviour",
            "rank", "item", "score", "se", "wins", "losses"
        )?;
        let shown = self.rows.unwrap_or(s.ranking.len()).min(s.ranking.len());
        for &i in s.ranking.iter().take(shown) {
            let Some(it) = s.items.get(i) else { continue };
            let word = r.words.get(i).map_or_else(String::new, |w| word_text(w));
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
        self.fmt_annotators(f)?;
        self.fmt_top(f)?;
        for w in &r.warnings {
            writeln!(f, "warning: {}", warning(w))?;
        }
        Ok(())
    }
}

impl RankingTable<'_> {
    /// The dataset, its beat graph and the fit, one line each.
    fn fmt_header(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.ranking;
        write!(
            f,
            "{}: {} judgments ({} ties) over {} distinct behaviours",
            r.source,
            r.n_judgments,
            r.n_ties,
            r.words.len()
        )?;
        if r.n_cannot_tell > 0 {
            write!(f, "; {} can't-tell answer(s), not ranked", r.n_cannot_tell)?;
        }
        writeln!(f)?;
        let id = &r.identifiability;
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
        let model = match r.model {
            Model::Bt => "",
            Model::CrowdBt => "crowd-bt, ",
        };
        writeln!(
            f,
            "fit: {model}{} alpha = {}, {} after {} iteration(s), log-likelihood {:.4}",
            r.fit.method,
            r.fit.alpha,
            match r.fit.termination {
                Termination::Converged => "converged",
                Termination::MaxIterations => "stopped at the iteration cap",
            },
            r.fit.iterations,
            r.fit.log_likelihood
        )
    }

    /// The annotators' table: under crowd-bt, or when more than one annotator answered.
    fn fmt_annotators(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.ranking;
        if r.model == Model::Bt && r.annotators.len() < 2 {
            return Ok(());
        }
        let screened = r.gold.as_ref().is_some_and(|g| g.screen.is_some());
        let table = AnnotatorTable::new(&r.annotators, r.gold.is_some(), screened);
        write!(f, "{table}")?;
        if let Some(g) = &r.gold {
            write!(f, "gold questions: {} ({} pairs)", g.source, g.pairs)?;
            if let Some(s) = g.screen {
                let policy = match s.policy {
                    GoldPolicy::Drop => "dropped",
                    GoldPolicy::Weight => "down-weighted",
                };
                write!(
                    f,
                    "; annotators below {:.0}% accuracy are {policy}",
                    100.0 * s.min_accuracy
                )?;
            }
            writeln!(f)?;
        }
        writeln!(f)
    }

    /// The `sigma_max` block: P(best), margin, α-sensitivity.
    fn fmt_top(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.ranking.summary;
        writeln!(f, "sigma_max = {}", word_text(&self.ranking.sigma_max))?;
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
                    .map_or_else(|| "unavailable".to_owned(), |u| u.to_string())
            )?,
        }
        if t.p_best.is_some()
            && let Some(why) = &s.uncertainty_unavailable
        {
            writeln!(f, "  standard errors not computed: {why}")?;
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

/// `tp2p demo --paper`: Example 2's task and behaviours.
pub(crate) struct Example2Table<'a>(pub(crate) &'a Example2);

impl fmt::Display for Example2Table<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = &self.0.task;
        let names: Vec<&str> = t.sigma_max.iter().map(|e| e.name.as_str()).collect();
        writeln!(
            f,
            "Paper Example 2: sigma_max = {}, p = {}, c = {} ({} states, {} bytes as a task file)",
            names.join(" → "),
            t.progress,
            t.stationary,
            t.n_states,
            t.file_size
        )?;
        let words: Vec<String> = self
            .0
            .behaviours
            .iter()
            .map(|b| word_text(&b.events))
            .collect();
        let w = words
            .iter()
            .map(|s| s.chars().count())
            .chain([9])
            .max()
            .unwrap_or(9);
        writeln!(
            f,
            "{:<w$}  {:>10}  {:>10}  {:>8}  note",
            "behaviour", "score", "log-score", "progress"
        )?;
        for (b, word) in self.0.behaviours.iter().zip(&words) {
            let r = &b.report;
            writeln!(
                f,
                "{word:<w$}  {:>10}  {:>10.6}  {:>8}  {}",
                r.score,
                r.log_score,
                format!("{}/{}{}", r.progress, r.n, if r.done { " ✓" } else { "" }),
                b.note
            )?;
        }
        Ok(())
    }
}

/// The annotators' table of `tp2p infer` and `tp2p label`: answers, reliability, agreement,
/// and with `gold` the gold accuracy and what was done to them.
pub(crate) struct AnnotatorTable<'a> {
    annotators: &'a [AnnotatorSummary],
    gold: bool,
    screened: bool,
}

impl<'a> AnnotatorTable<'a> {
    /// The table of `annotators`, with the gold accuracy if `gold` and what the screen did if
    /// `screened`.
    pub(crate) fn new(annotators: &'a [AnnotatorSummary], gold: bool, screened: bool) -> Self {
        Self {
            annotators,
            gold,
            screened,
        }
    }
}

impl fmt::Display for AnnotatorTable<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |a: &AnnotatorSummary| {
            a.annotator
                .clone()
                .unwrap_or_else(|| "(no annotator)".to_owned())
        };
        let w = self
            .annotators
            .iter()
            .map(|a| name(a).chars().count())
            .chain([9])
            .max()
            .unwrap_or(9);
        write!(
            f,
            "{:<w$}  {:>7}  {:>11}  {:>9}",
            "annotator", "answers", "reliability", "agreement"
        )?;
        if self.gold {
            write!(f, "  {:>13}", "gold accuracy")?;
        }
        if self.screened {
            f.write_str("  action")?;
        }
        writeln!(f)?;
        for a in self.annotators {
            let eta = match (a.reliability, a.reliability_se) {
                (Some(e), Some(se)) => format!("{e:.2} ± {se:.2}"),
                (Some(e), None) => format!("{e:.2}"),
                _ => "-".to_owned(),
            };
            let agree = a
                .agreement
                .map_or_else(|| "-".to_owned(), |x| format!("{:.0}%", 100.0 * x));
            write!(f, "{:<w$}  {:>7}  {eta:>11}  {agree:>9}", name(a), a.n)?;
            if self.gold {
                fmt_gold(f, a.gold.as_ref(), self.screened)?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

/// An annotator's gold columns: accuracy with its count, and what the screen did.
fn fmt_gold(f: &mut fmt::Formatter<'_>, g: Option<&AnnotatorGold>, screened: bool) -> fmt::Result {
    let acc = g.map_or_else(
        || "-".to_owned(),
        |g| {
            g.accuracy.map_or_else(
                || "-".to_owned(),
                |a| format!("{:.0}% of {}", 100.0 * a, g.n),
            )
        },
    );
    write!(f, "  {acc:>13}")?;
    if !screened {
        return Ok(());
    }
    let action = match g {
        None => "-".to_owned(),
        Some(g) => match g.action {
            GoldAction::Kept => "kept".to_owned(),
            GoldAction::Dropped => "dropped".to_owned(),
            GoldAction::Weighted => format!("weight {:.2}", g.weight),
        },
    };
    write!(f, "  {action}")
}
