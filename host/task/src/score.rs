//! Scoring a sequence of events with the task's monitor, and the one rule that maps event
//! names to the task's events (for `score`, `emit` and anything else that takes names).

use std::fmt::{self, Write as _};

use serde::Serialize;
use tp2p_monitor::{Event, StepKind, UnknownEvent as UnknownRule};

use crate::Compiled;

/// Tokens read as the empty event ε, unless the vocabulary has an event so named.
pub const EPSILON_TOKENS: [&str; 3] = ["-", "eps", "ε"];

/// A name that is neither an event of the task nor ε.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown event {name:?} (event {position}); the task's events are: {known} \
     (use -, eps or ε for the empty event)"
)]
pub struct UnknownEvent {
    /// The name given.
    pub name: String,
    /// 1-based position among the names given.
    pub position: usize,
    /// The vocabulary, comma-separated (shortened when long).
    pub known: String,
}

/// One row of a [`ScoreReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreStep {
    /// The token as given.
    pub input: String,
    /// The event's name, `None` for ε.
    pub event: Option<String>,
    /// The event's id, `None` for ε.
    pub id: Option<u16>,
    /// What it did.
    pub kind: StepKind,
    /// Progress `k` after it.
    pub progress: u16,
    /// `f` of the word so far.
    pub score: f64,
    /// `ln f` of the word so far.
    pub log_score: f64,
}

/// A scored sequence (the JSON of `tp2p score --json`; stable, see `docs/cli.md`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreReport {
    /// The task file, when there is one.
    pub path: Option<String>,
    /// One row per event given.
    pub steps: Vec<ScoreStep>,
    /// `f(w)`.
    pub score: f64,
    /// `ln f(w)`.
    pub log_score: f64,
    /// Progress `k`.
    pub progress: u16,
    /// `n`, the length of `sigma_max`.
    pub n: u16,
    /// Whether `k = n`.
    pub done: bool,
    /// Off-task events `m` (so `f = p^k c^m`).
    pub deviations: u64,
    /// `f(sigma_max) = p^n`, the best possible score.
    pub max_score: f64,
}

impl Compiled {
    /// The vocabulary for an error message, comma-separated and shortened past 20 names.
    pub fn known_events(&self) -> String {
        const SHOWN: usize = 20;
        let v = self.vocabulary();
        let mut s = v
            .iter()
            .take(SHOWN)
            .map(String::as_str)
            .collect::<Vec<_>>()
            .join(", ");
        if v.len() > SHOWN {
            let _ = write!(s, ", … ({} more)", v.len() - SHOWN);
        }
        s
    }

    /// Resolves event tokens: a vocabulary name is that event; `-`, `eps` and `ε` are the empty
    /// event ε (which datasets never contain, but monitor streams may); any other name follows
    /// `rule`, the one unknown-event rule (off-task: [`Event::OTHER`], ignore: ε, error).
    ///
    /// # Errors
    /// [`UnknownEvent`] for the first token `rule` refuses, listing the vocabulary.
    pub fn resolve(
        &self,
        tokens: &[String],
        rule: UnknownRule,
    ) -> Result<Vec<Event>, UnknownEvent> {
        tokens
            .iter()
            .enumerate()
            .map(|(i, tok)| {
                rule.resolve(self.resolve_name(tok))
                    .ok_or_else(|| UnknownEvent {
                        name: tok.clone(),
                        position: i + 1,
                        known: self.known_events(),
                    })
            })
            .collect()
    }

    /// The one event-name rule of [`Compiled::resolve`] for one token: a vocabulary name is that
    /// event, `-`, `eps` and `ε` are ε, anything else is `None` (unknown).
    pub fn resolve_name(&self, token: &str) -> Option<Event> {
        self.event(token)
            .or_else(|| EPSILON_TOKENS.contains(&token).then_some(Event::EPSILON))
    }

    /// Runs the monitor over the events named by `tokens`, names outside the vocabulary
    /// following `rule` (see [`Compiled::resolve`]).
    ///
    /// # Errors
    /// [`UnknownEvent`].
    pub fn score(&self, tokens: &[String], rule: UnknownRule) -> Result<ScoreReport, UnknownEvent> {
        let events = self.resolve(tokens, rule)?;
        let mut m = self.monitor();
        let mut steps = Vec::with_capacity(events.len());
        for (i, (tok, &e)) in tokens.iter().zip(&events).enumerate() {
            // Ids come from the vocabulary (or are OTHER / ε), so the monitor accepts them.
            let step = m.step(e).map_err(|_| UnknownEvent {
                name: tok.clone(),
                position: i + 1,
                known: self.known_events(),
            })?;
            steps.push(ScoreStep {
                input: tok.clone(),
                event: self.name(e).map(str::to_owned),
                // `None` for ε and for a name kept as off-task (`Event::OTHER`).
                id: self.name(e).map(|_| e.id()),
                kind: step.kind,
                progress: step.to,
                score: m.score(),
                log_score: m.log_score(),
            });
        }
        Ok(ScoreReport {
            path: None,
            steps,
            score: m.score(),
            log_score: m.log_score(),
            progress: m.progress(),
            n: m.len(),
            done: m.is_done(),
            deviations: m.state().deviations,
            max_score: self.wfa().max_score(),
        })
    }
}

impl fmt::Display for ScoreReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let w = self
            .steps
            .iter()
            .map(|s| s.input.chars().count())
            .chain([5])
            .max()
            .unwrap_or(5);
        writeln!(
            f,
            "{:>3}  {:<w$}  {:<8}  {:>8}  {:>12}  {:>10}",
            "#", "event", "step", "progress", "score", "log-score"
        )?;
        for (i, s) in self.steps.iter().enumerate() {
            writeln!(
                f,
                "{:>3}  {:<w$}  {:<8}  {:>8}  {:>12}  {:>10.6}",
                i + 1,
                s.input,
                s.kind.name(),
                format!("{}/{}", s.progress, self.n),
                s.score,
                s.log_score
            )?;
        }
        writeln!(
            f,
            "score {} (log {:.6}), progress {}/{}{}, {} off-task, max {}",
            self.score,
            self.log_score,
            self.progress,
            self.n,
            if self.done { " done" } else { "" },
            self.deviations,
            self.max_score
        )
    }
}

impl tp2p_fault::Classify for UnknownEvent {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

#[cfg(test)]
// The paper's values are exact binary fractions, so they are compared exactly.
#[allow(clippy::float_cmp)]
mod tests {
    use tp2p_monitor::Params;

    use super::*;
    use crate::compile;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|&s| s.to_owned()).collect()
    }

    #[test]
    fn example2_scores_match_the_paper() {
        let t = compile(&names(&["pickup_box", "open_door"]), &[], Params::paper()).unwrap();
        let back = Compiled::from_bytes(&t.to_bytes().unwrap()).unwrap();
        assert_eq!(back, t);
        // Hand-computed: 1.25^2 and 1.25 * 0.75 * 1.25.
        let full = back
            .score(&names(&["pickup_box", "open_door"]), UnknownRule::Error)
            .unwrap();
        assert_eq!(full.score, 1.5625);
        let r = back
            .score(
                &names(&["pickup_box", "pickup_box", "open_door"]),
                UnknownRule::Error,
            )
            .unwrap();
        assert_eq!(r.score, 1.171875);
        assert_eq!((r.progress, r.n, r.done, r.deviations), (2, 2, true, 1));
        let kinds: Vec<StepKind> = r.steps.iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds,
            [StepKind::Advanced, StepKind::Deviated, StepKind::Advanced]
        );
    }

    #[test]
    fn epsilon_tokens_yield_to_vocabulary_names() {
        let t = compile(&names(&["eps", "b"]), &[], Params::paper()).unwrap();
        let r = t
            .score(&names(&["eps", "-", "ε"]), UnknownRule::Error)
            .unwrap();
        let kinds: Vec<StepKind> = r.steps.iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds,
            [StepKind::Advanced, StepKind::Epsilon, StepKind::Epsilon]
        );
        assert_eq!(r.score, 1.25);
    }

    #[test]
    fn unknown_event_lists_vocabulary() {
        let t = compile(&names(&["a", "b"]), &[], Params::paper()).unwrap();
        let msg = t
            .score(&names(&["a", "zz"]), UnknownRule::Error)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("\"zz\"") && msg.contains("event 2") && msg.contains("a, b"));
    }

    /// The one unknown-event rule: off-task scores `zz` as a deviation (`1.25 · 0.75`), ignore
    /// as ε (`1.25`), as the monitor's `Event::OTHER` and ε.
    #[test]
    fn unknown_names_follow_the_rule() {
        let t = compile(&names(&["a", "b"]), &[], Params::paper()).unwrap();
        let tokens = names(&["a", "zz"]);
        let off = t.score(&tokens, UnknownRule::OffTask).unwrap();
        assert_eq!((off.score, off.deviations), (1.25 * 0.75, 1));
        assert_eq!(off.steps[1].kind, StepKind::Deviated);
        assert_eq!(
            (off.steps[1].event.as_deref(), off.steps[1].id),
            (None, None)
        );
        let ignored = t.score(&tokens, UnknownRule::Ignore).unwrap();
        assert_eq!(
            (ignored.score, ignored.steps[1].kind),
            (1.25, StepKind::Epsilon)
        );
    }
}
