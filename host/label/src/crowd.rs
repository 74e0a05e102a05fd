//! The crowd study (issue 21): several simulated annotators answer the same session, each
//! question going to one of them at random in proportion to its share, and `sigma_max` is
//! ranked from the written answers with Bradley–Terry (`bt`: every answer the same) and with
//! Crowd-BT (`crowd-bt`: one reliability `η` per annotator, Chen et al. 2013, see
//! `tp2p_bt`'s `crowd` module).
//!
//! The default crowd ([`crowd`]) is an oracle, a noisy (B-Pref "stoc") and a mistaken
//! annotator and a random one sharing what the backwards annotator (95 % flipped) leaves. With
//! the backwards share at 50 % or more, the majority of *answers* points the wrong way while
//! the majority of *annotators* does not: that is the case Crowd-BT's prior is for.
//!
//! With gold questions ([`CrowdGold`]: an expert's pairs from the hidden returns,
//! [`trial_gold`], mixed in by [`Session::with_gold`]) a third ranking is `bt` after dropping
//! the annotators whose gold accuracy is below a minimum ([`tp2p_prefs::gold`]); all three rank
//! the same answers, gold ones included.

use std::fmt::Write as _;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tp2p_bt::{
    FitParams, GoldCheck, Model, ReliabilityPrior, SummaryOptions, annotated_comparisons,
    fit_crowd, rank_checked,
};
use tp2p_prefs::gold::GoldPolicy;
use tp2p_prefs::{Dataset, DatasetBuilder, Format, Gold, NewJudgment, ReadOptions, Screen};

use crate::session::{Answerer, Session, SessionConfig, SessionError};
use crate::simulated::{Preset, Simulated, SimulatedHuman, answer_rng};
use crate::store::Opened;
use crate::strategy::Strategy;
use crate::study::{Trial, sigma_max};

/// One annotator of a crowd and the share of the questions it answers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Member {
    /// The simulated annotator.
    pub human: SimulatedHuman,
    /// Probability that a question goes to it (shares sum to 1).
    pub share: f64,
}

/// The default crowd: `backwards` of the questions to [`Preset::Backwards`], the rest split
/// evenly among [`Preset::Oracle`], [`Preset::Noisy`], [`Preset::Mistake`] and
/// [`Preset::Random`].
pub fn crowd(backwards: f64) -> Vec<Member> {
    let rest = (1.0 - backwards) / 4.0;
    let member = |preset, share| Member {
        human: SimulatedHuman::preset(preset),
        share,
    };
    vec![
        member(Preset::Oracle, rest),
        member(Preset::Noisy, rest),
        member(Preset::Mistake, rest),
        member(Preset::Random, rest),
        member(Preset::Backwards, backwards),
    ]
}

/// Gold questions in a crowd session: asked at `rate`, and a third ranking, `bt` after dropping
/// the annotators whose gold accuracy is below `min_accuracy`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CrowdGold {
    /// Share of the questions that are gold ones.
    pub rate: f64,
    /// The screen's minimum accuracy.
    pub min_accuracy: f64,
}

/// An expert's gold questions for `trial`, from the hidden returns: each word against the next
/// lower one by return (the hardest pairs to tell apart), best first, at most [`GOLD_PAIRS`]
/// (a warehouse trial has 5 words on average, so 3 of its 10 pairs). `None` when all words
/// have the same return.
pub fn trial_gold(trial: &Trial, returns: &[(usize, f64)]) -> Option<Gold> {
    let mut words: Vec<(&[String], f64)> = Vec::new();
    for b in &trial.behaviours {
        let r = returns
            .iter()
            .find(|(id, _)| *id == b.id)
            .map(|&(_, r)| r)?;
        if !words.iter().any(|(w, _)| *w == b.word.as_slice()) {
            words.push((&b.word, r));
        }
    }
    words.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut builder = DatasetBuilder::new("gold");
    for pair in words.windows(2) {
        let [(better, rb), (worse, rw)] = pair else {
            continue;
        };
        if rb > rw && builder.len() < GOLD_PAIRS {
            let judgment = NewJudgment {
                preferred: better,
                rejected: worse,
                ..NewJudgment::default()
            };
            builder.push(&judgment).ok()?;
        }
    }
    Gold::from_dataset(&builder.build().ok()?).ok()
}

/// Gold pairs per trial at most (a small expert set, as in practice).
pub const GOLD_PAIRS: usize = 3;

/// What one crowd session did.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdResult {
    /// Per budget (in the order given): `sigma_max` under `bt` was the true word.
    pub bt: Vec<bool>,
    /// The same under `crowd-bt`.
    pub crowd_bt: Vec<bool>,
    /// The same under `bt` after the gold screen (empty without gold questions).
    pub bt_gold: Vec<bool>,
    /// At the largest budget, each member's `η` (`None` without answers).
    pub eta: Vec<Option<f64>>,
    /// Answers written by each member.
    pub answers: Vec<usize>,
}

/// What [`crowd_sigma_max`] finds.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdTop {
    /// The top word.
    pub sigma_max: Vec<String>,
    /// Each annotator's `η`, by name (`None`: judgments without one).
    pub eta: Vec<(Option<String>, f64)>,
}

/// `sigma_max` of `jsonl`'s judgments under Crowd-BT (default priors; the first item on
/// ties to 1e-9, as [`sigma_max`]) and each annotator's `η` by name.
pub fn crowd_sigma_max(jsonl: &[u8]) -> Option<CrowdTop> {
    let d = Dataset::read(jsonl, "answers", Format::Jsonl, &ReadOptions::default()).ok()?;
    let (cmp, of, names) = annotated_comparisons(&d);
    let prior = ReliabilityPrior::default();
    let f = fit_crowd(
        d.items().len(),
        &cmp,
        &of,
        names.len(),
        &FitParams::default(),
        &prior,
    )
    .ok()?;
    let mut best = 0;
    for (i, s) in f.fit.scores.iter().enumerate() {
        if *s > f.fit.scores.get(best).copied().unwrap_or(f64::NEG_INFINITY) + 1e-9 {
            best = i;
        }
    }
    let eta = names
        .into_iter()
        .zip(f.reliability.iter().map(|r| r.eta))
        .collect();
    Some(CrowdTop {
        sigma_max: d.items().get(best).cloned()?,
        eta,
    })
}

/// The member answering the next question: drawn by share from `rng`.
fn pick(members: &[Member], rng: &mut ChaCha8Rng) -> usize {
    let mut u = rng.random::<f64>();
    for (k, m) in members.iter().enumerate() {
        if u < m.share {
            return k;
        }
        u -= m.share;
    }
    members.len().saturating_sub(1)
}

/// Runs one session of `strategy` on `trial` answered by `members` (each judging from the
/// hidden `returns`) up to the largest of `budgets`, and ranks the answers with both models
/// at each budget.
///
/// # Errors
/// Only an in-memory store failure, which cannot happen; reported rather than unwrapped.
pub fn run_crowd_trial(
    trial: &Trial,
    strategy: Strategy,
    budgets: &[usize],
    members: &[Member],
    returns: &[(usize, f64)],
    seed: u64,
    gold: Option<CrowdGold>,
) -> Result<CrowdResult, SessionError> {
    let max = budgets.iter().copied().max().unwrap_or(0);
    let config = SessionConfig {
        strategy,
        budget: max,
        seed,
        prefetch: 1,
        ..SessionConfig::default()
    };
    let opened = Opened::memory();
    let mut session = Session::new(&trial.behaviours, opened, config)?;
    let screen = match (gold, trial_gold(trial, returns)) {
        (Some(g), Some(set)) => {
            session.with_gold(set.clone(), g.rate)?;
            Screen::new(g.min_accuracy, GoldPolicy::Drop)
                .ok()
                .map(|s| (set, s))
        }
        _ => None,
    };
    let mut who: Vec<Simulated> = (0u64..)
        .zip(members)
        .map(|(k, m)| Simulated::new(m.human, returns.iter().copied(), answer_rng(seed * 16 + k)))
        .collect();
    let names: Vec<String> = who.iter().map(Answerer::annotator).collect();
    // Stream 3: shares no draws with the session (0), rollouts (1) or answers (2).
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(3);
    let mut result = CrowdResult {
        bt: Vec::new(),
        crowd_bt: Vec::new(),
        bt_gold: Vec::new(),
        eta: vec![None; members.len()],
        answers: vec![0; members.len()],
    };
    for b in 1..=max {
        let k = pick(members, &mut rng);
        if let Some(q) = session.questions(&names[k], b as f64).into_iter().next() {
            let v = who[k].answer(q.left, q.right);
            session.answer(&names[k], q.lease, v, Some(&names[k]), None, b as f64)?;
            result.answers[k] += 1;
        }
        if budgets.contains(&b) {
            record(&session, trial, &names, b == max, &mut result);
            if let Some((set, screen)) = &screen {
                let hit =
                    screened_sigma_max(&session, set, *screen).is_some_and(|w| w == trial.truth);
                result.bt_gold.push(hit);
            }
        }
    }
    Ok(result)
}

/// `sigma_max` under `bt` of the session's answers after `screen` on the `gold` questions.
fn screened_sigma_max(session: &Session, gold: &Gold, screen: Screen) -> Option<Vec<String>> {
    let d = session.dataset("answers").ok()??;
    let check = GoldCheck {
        gold,
        screen: Some(screen),
    };
    // Only the argmax is wanted: no draws, no prior sweep.
    let options = SummaryOptions {
        draws: 0,
        sensitivity: false,
        ..SummaryOptions::default()
    };
    let r = rank_checked(&d, Model::Bt, &FitParams::default(), &options, Some(&check)).ok()?;
    Some(r.sigma_max)
}

/// Ranks the session's answers so far with both models into `result` (the `η`s too when
/// `last`).
fn record(
    session: &Session,
    trial: &Trial,
    names: &[String],
    last: bool,
    result: &mut CrowdResult,
) {
    let bytes = session.store().memory_bytes().unwrap_or_default();
    result
        .bt
        .push(sigma_max(bytes).is_some_and(|w| w == trial.truth));
    let crowd = crowd_sigma_max(bytes);
    result
        .crowd_bt
        .push(crowd.as_ref().is_some_and(|c| c.sigma_max == trial.truth));
    if last && let Some(top) = crowd {
        for (name, e) in top.eta {
            if let Some(k) = names.iter().position(|n| Some(n) == name.as_ref()) {
                result.eta[k] = Some(e);
            }
        }
    }
}

/// One line of the crowd table: a model's accuracy at one budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrowdRow {
    /// The candidates.
    pub regime: String,
    /// Share of the questions answered by the backwards annotator.
    pub backwards: f64,
    /// The strategy.
    pub strategy: Strategy,
    /// The model ranking the answers.
    pub model: Model,
    /// Ranked after dropping the annotators below the gold screen's accuracy.
    pub gold: bool,
    /// The budget.
    pub budget: usize,
    /// Fraction of trials with `sigma_max` the true task.
    pub correct: f64,
    /// Trials.
    pub trials: usize,
}

/// One member's reliability at the largest budget, over the trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EtaRow {
    /// Share of the backwards annotator in this crowd.
    pub backwards: f64,
    /// The member's annotator name.
    pub annotator: String,
    /// Its share of the questions.
    pub share: f64,
    /// Mean answers per trial.
    pub answers: f64,
    /// Mean `η` over the trials where it answered.
    pub eta: Option<f64>,
    /// Fraction of trials in which the backwards annotator's `η` is below this member's
    /// (`None` for the backwards annotator itself).
    pub backwards_below: Option<f64>,
}

/// The study's rows for one crowd: accuracy per model and budget, and the `η` table.
pub fn crowd_rows(
    regime: &str,
    members: &[Member],
    strategy: Strategy,
    budgets: &[usize],
    results: &[CrowdResult],
) -> (Vec<CrowdRow>, Vec<EtaRow>) {
    let n = results.len().max(1) as f64;
    let backwards = members
        .iter()
        .position(|m| m.human.preset == Preset::Backwards);
    let share = backwards
        .and_then(|k| members.get(k))
        .map_or(0.0, |m| m.share);
    let mut rows = Vec::new();
    let mut rankings = vec![(Model::Bt, false), (Model::CrowdBt, false)];
    if results.iter().any(|r| !r.bt_gold.is_empty()) {
        rankings.push((Model::Bt, true));
    }
    for (model, gold) in rankings {
        for (i, &budget) in budgets.iter().enumerate() {
            let hits = results
                .iter()
                .filter(|r| {
                    let hit = match (model, gold) {
                        (Model::Bt, false) => &r.bt,
                        (Model::CrowdBt, _) => &r.crowd_bt,
                        (Model::Bt, true) => &r.bt_gold,
                    };
                    hit.get(i).copied().unwrap_or(false)
                })
                .count();
            rows.push(CrowdRow {
                regime: regime.to_owned(),
                backwards: share,
                strategy,
                model,
                gold,
                budget,
                correct: hits as f64 / n,
                trials: results.len(),
            });
        }
    }
    let etas = members
        .iter()
        .enumerate()
        .map(|(k, m)| eta_row(k, m, backwards, share, results))
        .collect();
    (rows, etas)
}

fn eta_row(
    k: usize,
    m: &Member,
    backwards: Option<usize>,
    share: f64,
    results: &[CrowdResult],
) -> EtaRow {
    let n = results.len().max(1) as f64;
    let etas: Vec<f64> = results
        .iter()
        .filter_map(|r| r.eta.get(k).copied().flatten())
        .collect();
    let below = backwards.filter(|&b| b != k).map(|b| {
        results
            .iter()
            .filter(|r| {
                match (
                    r.eta.get(b).copied().flatten(),
                    r.eta.get(k).copied().flatten(),
                ) {
                    (Some(eb), Some(ek)) => eb < ek,
                    // A member without answers cannot be compared: the trial does not count.
                    _ => false,
                }
            })
            .count() as f64
            / n
    });
    EtaRow {
        backwards: share,
        annotator: m.human.annotator(),
        share: m.share,
        answers: results
            .iter()
            .map(|r| r.answers.get(k).copied().unwrap_or(0) as f64)
            .sum::<f64>()
            / n,
        eta: (!etas.is_empty()).then(|| etas.iter().sum::<f64>() / etas.len() as f64),
        backwards_below: below,
    }
}

/// Both tables as Markdown: accuracy per (crowd, strategy, model) and budget, then the `η`s.
pub fn crowd_markdown(rows: &[CrowdRow], etas: &[EtaRow], budgets: &[usize]) -> String {
    let mut out = String::from("| candidates | backwards share | strategy | model |");
    for b in budgets {
        let _ = write!(out, " {b} |");
    }
    out.push_str("\n|---|---:|---|---|");
    out.push_str(&"---:|".repeat(budgets.len()));
    out.push('\n');
    for (i, r) in rows.iter().enumerate() {
        if i % budgets.len().max(1) == 0 {
            let gold = if r.gold { " + gold drop" } else { "" };
            let _ = write!(
                out,
                "| {} | {:.0}% | {} | {}{gold} |",
                r.regime,
                100.0 * r.backwards,
                r.strategy.name(),
                r.model
            );
        }
        let _ = write!(out, " {:.0}% |", 100.0 * r.correct);
        if i % budgets.len().max(1) + 1 == budgets.len() {
            out.push('\n');
        }
    }
    let last = budgets.iter().max().copied().unwrap_or(0);
    let _ = write!(
        out,
        "\n| backwards share | annotator | share | answers | mean η at {last} | backwards η below it |\n|---:|---|---:|---:|---:|---:|\n"
    );
    for e in etas {
        let eta = e.eta.map_or_else(|| "-".to_owned(), |x| format!("{x:.2}"));
        let below = e
            .backwards_below
            .map_or_else(|| "-".to_owned(), |x| format!("{:.0}%", 100.0 * x));
        let _ = writeln!(
            out,
            "| {:.0}% | {} | {:.0}% | {:.1} | {eta} | {below} |",
            100.0 * e.backwards,
            e.annotator,
            100.0 * e.share,
            e.answers
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rollouts::Behaviour;

    /// Six words whose hidden return is their index; the best is `w5`.
    fn trial() -> (Trial, Vec<(usize, f64)>) {
        let behaviours: Vec<Behaviour> = (0..6)
            .map(|i| Behaviour {
                id: i,
                word: vec![format!("w{i}")],
                video: None,
            })
            .collect();
        let returns = (0..6).map(|i| (i, i as f64)).collect();
        let truth = vec!["w5".to_owned()];
        (Trial { behaviours, truth }, returns)
    }

    #[test]
    /// Half of 80 answers from the backwards annotator, 10 from each other member: `bt` is
    /// wrong in 7 of 8 sessions, `crowd-bt` right in all 8 (measured).
    fn crowd_bt_sees_through_a_prolific_backwards_annotator() {
        let (trial, returns) = trial();
        let members = crowd(0.5);
        assert!((members.iter().map(|m| m.share).sum::<f64>() - 1.0).abs() < 1e-12);
        let results: Vec<CrowdResult> = (0..8)
            .map(|seed| {
                run_crowd_trial(
                    &trial,
                    Strategy::Random,
                    &[80],
                    &members,
                    &returns,
                    seed,
                    None,
                )
                .unwrap()
            })
            .collect();
        let (rows, etas) = crowd_rows("w6", &members, Strategy::Random, &[80], &results);
        let bt = rows.iter().find(|r| r.model == Model::Bt).unwrap();
        let cbt = rows.iter().find(|r| r.model == Model::CrowdBt).unwrap();
        assert!(cbt.correct > bt.correct, "{rows:?}");
        assert!(cbt.correct >= 0.75, "{rows:?}");
        let back = etas.last().unwrap();
        assert_eq!(back.annotator, "simulated-backwards");
        assert!(back.eta.unwrap() < 0.15, "{etas:?}");
        for e in &etas[..3] {
            assert!(e.backwards_below.unwrap() >= 0.875, "{etas:?}");
        }
        assert!(rows.iter().all(|r| !r.gold), "no gold rows without gold");
        let table = crowd_markdown(&rows, &etas, &[40]);
        assert!(
            table.contains("| w6 | 50% | random | crowd-bt |"),
            "{table}"
        );
    }

    /// The expert's gold set: neighbours by return, best first, three of them.
    #[test]
    fn trial_gold_pairs_come_from_the_returns() {
        let (trial, returns) = trial();
        let g = trial_gold(&trial, &returns).unwrap();
        let text: Vec<String> = g
            .pairs
            .iter()
            .map(|p| format!("{}>{}", p.better[0], p.worse[0]))
            .collect();
        assert_eq!(text, ["w5>w4", "w4>w3", "w3>w2"]);
    }

    /// With gold questions at 20 % and a screen at 60 %, `bt` after the screen does better than
    /// `bt` on a crowd where the backwards annotator gives half of the answers.
    #[test]
    fn the_gold_screen_rescues_bt() {
        let (trial, returns) = trial();
        let members = crowd(0.5);
        let gold = CrowdGold {
            rate: 0.2,
            min_accuracy: 0.6,
        };
        let results: Vec<CrowdResult> = (0..8)
            .map(|seed| {
                run_crowd_trial(
                    &trial,
                    Strategy::Random,
                    &[80],
                    &members,
                    &returns,
                    seed,
                    Some(gold),
                )
                .unwrap()
            })
            .collect();
        let (rows, etas) = crowd_rows("w6", &members, Strategy::Random, &[80], &results);
        let at = |gold: bool, model: Model| {
            rows.iter()
                .find(|r| r.gold == gold && r.model == model)
                .unwrap()
                .correct
        };
        assert!(at(true, Model::Bt) > at(false, Model::Bt), "{rows:?}");
        assert!(at(true, Model::Bt) >= 0.75, "{rows:?}");
        let table = crowd_markdown(&rows, &etas, &[80]);
        assert!(
            table.contains("| w6 | 50% | random | bt + gold drop |"),
            "{table}"
        );
    }
}
