//! The strategy study: how often `sigma_max` (the top word of Sec. 4.1's Bradley–Terry
//! ranking, as `tp2p infer` computes it from the answer file) is the true task after `b`
//! questions, and how many answers each strategy used, over many simulated sessions.
//!
//! One session per trial and strategy is run to the largest budget; since no strategy looks
//! at the budget, its state after `b` questions is what a session with budget `b` would end
//! with (for `auto`, the stop rule may end it earlier: then the answers used are fewer).
//! Every answer goes through [`Session`] and the in-memory [`Store`](crate::store::Store), and `sigma_max` is
//! refitted from the written lines with `tp2p_prefs`' dataset reader and `tp2p_bt`'s fit.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tp2p_bt::{FitParams, comparisons, fit};
use tp2p_prefs::{Dataset, Format, ReadOptions};

use crate::rollouts::Behaviour;
use crate::session::{Answerer, Session, SessionConfig, Verdict};
use crate::store::Opened;
use crate::strategy::Strategy;

/// One simulated labelling problem: the candidates and the word that is truly best.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The candidate behaviours.
    pub behaviours: Vec<Behaviour>,
    /// The true task's word (may be absent from the candidates: then no strategy can win).
    pub truth: Vec<String>,
}

/// A rollouts file has no single best word to study against.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{path}: no single best word: {} reach the highest hidden return {ret}; a study needs one word that is truly best",
    words.iter().map(|w| format!("[{}]", w.join(" "))).collect::<Vec<_>>().join(" and ")
)]
pub struct NoBestWord {
    /// The file.
    pub path: String,
    /// The highest hidden return.
    pub ret: f64,
    /// The words that reach it.
    pub words: Vec<Vec<String>>,
}

impl Trial {
    /// The trial of a rollouts file whose rollouts have hidden returns (`(id, return)`): the
    /// truth is the word of the rollouts with the highest return, the one a simulated oracle
    /// prefers to every other.
    ///
    /// # Errors
    /// [`NoBestWord`] when rollouts of two different words share the highest return.
    pub fn from_returns(
        path: &str,
        behaviours: &[Behaviour],
        returns: &[(usize, f64)],
    ) -> Result<Self, NoBestWord> {
        let ret = returns
            .iter()
            .map(|&(_, r)| r)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut words: Vec<Vec<String>> = Vec::new();
        for b in behaviours {
            // Exact: `ret` is one of the returns.
            let best = returns
                .iter()
                .any(|&(id, r)| id == b.id && r.total_cmp(&ret).is_eq());
            if best && !words.contains(&b.word) {
                words.push(b.word.clone());
            }
        }
        match words.as_slice() {
            [one] => Ok(Self {
                behaviours: behaviours.to_vec(),
                truth: one.clone(),
            }),
            _ => Err(NoBestWord {
                path: path.to_owned(),
                ret,
                words,
            }),
        }
    }
}

/// What one session did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrialResult {
    /// `correct[b]`: `sigma_max` was the true word after `b` questions (`b = 0..=budget`).
    pub correct: Vec<bool>,
    /// `answers[b]`: questions used by a session with budget `b`.
    pub used: Vec<usize>,
}

/// `sigma_max` of the judgments in `jsonl`, as `tp2p infer` ranks them (default MAP fit, the
/// first item on ties); `None` without judgments.
pub fn sigma_max(jsonl: &[u8]) -> Option<Vec<String>> {
    let d = Dataset::read(jsonl, "answers", Format::Jsonl, &ReadOptions::default()).ok()?;
    let f = fit(d.items().len(), &comparisons(&d), &FitParams::default()).ok()?;
    let mut best = 0;
    for (i, s) in f.scores.iter().enumerate() {
        if *s > f.scores.get(best).copied().unwrap_or(f64::NEG_INFINITY) + 1e-9 {
            best = i;
        }
    }
    d.items().get(best).cloned()
}

/// Runs one session of `strategy` on `trial` with `answerer`, up to `budget` questions.
///
/// # Errors
/// Only an in-memory store failure, which cannot happen; reported rather than unwrapped.
pub fn run_trial(
    trial: &Trial,
    strategy: Strategy,
    budget: usize,
    stop_at: f64,
    seed: u64,
    answerer: &mut dyn Answerer,
) -> Result<TrialResult, crate::session::SessionError> {
    let config = SessionConfig {
        strategy,
        budget,
        stop_at,
        seed,
        prefetch: 1,
        ..SessionConfig::default()
    };
    let opened = Opened::memory();
    let mut session = Session::new(&trial.behaviours, opened, config)?;
    let name = answerer.annotator();
    let correct_now = |s: &Session| {
        let bytes = s.store().memory_bytes().unwrap_or_default();
        sigma_max(bytes).is_some_and(|w| w == trial.truth)
    };
    let mut correct = vec![correct_now(&session)];
    let mut used = vec![0];
    for b in 1..=budget {
        let q = session.questions(&name, b as f64).into_iter().next();
        if let Some(q) = q {
            let v = answerer.answer(q.left, q.right);
            session.answer(&name, q.lease, v, Some(&name), None, b as f64)?;
            correct.push(correct_now(&session));
            used.push(b);
        } else {
            // Stopped (auto's rule): a larger budget ends the same way.
            correct.push(*correct.last().unwrap_or(&false));
            used.push(*used.last().unwrap_or(&0));
        }
    }
    Ok(TrialResult { correct, used })
}

/// A synthetic Bradley–Terry problem: `n` words `w0 … w{n−1}` with strengths θ ~ N(0, 1),
/// and the labeller who prefers `i` to `j` with probability `σ(θ_i − θ_j)`.
#[derive(Debug, Clone)]
pub struct Synthetic {
    /// True strengths.
    pub theta: Vec<f64>,
    rng: ChaCha8Rng,
}

impl Synthetic {
    /// A problem drawn from `seed` (on its own `ChaCha` stream, so a session seeded alike
    /// draws nothing in common with the truth).
    pub fn new(n: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        let theta = (0..n)
            .map(|_| rand_distr::Distribution::<f64>::sample(&rand_distr::StandardNormal, &mut rng))
            .collect();
        Self { theta, rng }
    }

    /// The candidates (one behaviour per word, id = word index) and the true best word.
    pub fn trial(&self) -> Trial {
        let word = |i: usize| vec![format!("w{i}")];
        let best = tp2p_bt::argmax(&self.theta).unwrap_or(0);
        Trial {
            behaviours: (0..self.theta.len())
                .map(|i| Behaviour {
                    id: i,
                    word: word(i),
                    video: None,
                })
                .collect(),
            truth: word(best),
        }
    }
}

impl Answerer for Synthetic {
    fn annotator(&self) -> String {
        "simulated-bt".to_owned()
    }

    fn answer(&mut self, left: usize, right: usize) -> Verdict {
        let d = self.theta.get(left).unwrap_or(&0.0) - self.theta.get(right).unwrap_or(&0.0);
        if self
            .rng
            .random_bool((1.0 / (1.0 + (-d).exp())).clamp(0.0, 1.0))
        {
            Verdict::Left
        } else {
            Verdict::Right
        }
    }
}

/// One row of the study table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The candidates (`warehouse`, `bt-8`, `bt-20`).
    pub regime: String,
    /// The simulated human.
    pub human: String,
    /// The strategy.
    pub strategy: Strategy,
    /// The budget.
    pub budget: usize,
    /// Fraction of trials with `sigma_max` the true task.
    pub correct: f64,
    /// Mean questions used.
    pub used: f64,
    /// Trials.
    pub trials: usize,
}

/// Averages `results` (one per trial) into rows for `budgets`.
pub fn rows(
    regime: &str,
    human: &str,
    strategy: Strategy,
    budgets: &[usize],
    results: &[TrialResult],
) -> Vec<Row> {
    let n = results.len().max(1) as f64;
    budgets
        .iter()
        .map(|&b| Row {
            regime: regime.to_owned(),
            human: human.to_owned(),
            strategy,
            budget: b,
            correct: results
                .iter()
                .filter(|r| r.correct.get(b).copied().unwrap_or(false))
                .count() as f64
                / n,
            used: results
                .iter()
                .map(|r| r.used.get(b).copied().unwrap_or(0) as f64)
                .sum::<f64>()
                / n,
            trials: results.len(),
        })
        .collect()
}

/// The table as Markdown: one line per (regime, human, strategy), `correct (used)` per budget.
pub fn markdown(rows: &[Row], budgets: &[usize]) -> String {
    let mut out = String::from("| candidates | human | strategy |");
    for b in budgets {
        let _ = write!(out, " {b} |");
    }
    out.push_str("\n|---|---|---|");
    out.push_str(&"---:|".repeat(budgets.len()));
    out.push('\n');
    let mut keys: Vec<(&str, &str, Strategy)> = Vec::new();
    for r in rows {
        let k = (r.regime.as_str(), r.human.as_str(), r.strategy);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (regime, human, strategy) in keys {
        let _ = write!(out, "| {regime} | {human} | {} |", strategy.name());
        for b in budgets {
            let cell = rows.iter().find(|r| {
                r.regime == regime && r.human == human && r.strategy == strategy && r.budget == *b
            });
            match cell {
                Some(r) if strategy.stops_early() => {
                    let _ = write!(out, " {:.0}% ({:.1}) |", 100.0 * r.correct, r.used);
                }
                Some(r) => {
                    let _ = write!(out, " {:.0}% |", 100.0 * r.correct);
                }
                None => out.push_str(" |"),
            }
        }
        out.push('\n');
    }
    out
}

/// Errors of [`plot`].
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The SVG file.
    pub path: String,
    /// Why.
    pub message: String,
}

/// Draws P(`sigma_max` correct) against the budget, one panel per (regime, human), one line
/// per strategy, as SVG.
///
/// # Errors
/// [`PlotError`] if the file cannot be written.
pub fn plot(rows: &[Row], path: &Path) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let mut panels: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !panels.contains(&(r.regime.as_str(), r.human.as_str())) {
            panels.push((r.regime.as_str(), r.human.as_str()));
        }
    }
    let cols = 3usize;
    let lines = panels.len().div_ceil(cols).max(1);
    let size = (1200u32, 330 * u32::try_from(lines).unwrap_or(1));
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((lines, cols));
    let max_b = rows.iter().map(|r| r.budget).max().unwrap_or(1);
    let colours = [&BLUE, &RED, &GREEN, &MAGENTA, &BLACK];
    for ((regime, human), area) in panels.iter().zip(areas.iter()) {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{regime}, {human}"), ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(0usize..max_b, 0.0f64..1.0)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("budget (questions)")
            .y_desc("P(sigma_max = true task)")
            .draw()
            .map_err(|e| err(&e))?;
        for (k, s) in Strategy::ALL.iter().enumerate() {
            let pts: Vec<(usize, f64)> = rows
                .iter()
                .filter(|r| r.regime == *regime && r.human == *human && r.strategy == *s)
                .map(|r| (r.budget, r.correct))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let colour = colours.get(k).copied().unwrap_or(&BLACK);
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.name())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(if regime.starts_with("bt") {
                SeriesLabelPosition::UpperLeft
            } else {
                SeriesLabelPosition::LowerRight
            })
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

impl tp2p_fault::Classify for PlotError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Run
    }
}

impl tp2p_fault::Classify for NoBestWord {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(id: usize, word: &[&str]) -> Behaviour {
        Behaviour {
            id,
            word: word.iter().map(|&w| w.to_owned()).collect(),
            video: None,
        }
    }

    #[test]
    fn the_truth_of_a_file_is_the_word_with_the_highest_return() {
        let bs = [
            b(0, &["a"]),
            b(1, &["a", "b"]),
            b(2, &["b"]),
            b(3, &["a", "b"]),
        ];
        let t =
            Trial::from_returns("r.jsonl", &bs, &[(0, 1.0), (1, 2.0), (2, 0.0), (3, 2.0)]).unwrap();
        assert_eq!(t.truth, ["a", "b"]);
        let e = Trial::from_returns("r.jsonl", &bs, &[(0, 2.0), (1, 2.0), (2, 0.0), (3, 1.0)])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.jsonl: no single best word: [a] and [a b] reach the highest hidden return 2; a study needs one word that is truly best"
        );
    }
}
