//! Gold questions (issue 21): pairs of behaviours whose answer is known, mixed into an
//! annotator's questions to measure how often that annotator agrees with it (the "expert
//! validation set" with which Uni-RLHF filters crowds; the "test questions" of crowd-labelling platforms).
//!
//! A gold file is a preference dataset like any other, read by the same reader under the same
//! rules ([`Dataset::read_path`]), so any expert's own judgments serve as gold. Each judgment
//! gives the known answer to its unordered pair of words; a pair given twice must be given the
//! same answer.
//!
//! An annotator's gold accuracy ([`Gold::score`]) is scored *by pair*: every judgment of the
//! annotator on a gold pair counts, however the pair came to be asked (mixed in by `tp2p label`
//! or chosen by its strategy). So `tp2p label` and `tp2p infer` compute the same number from
//! the same answer file, and the file needs no mark saying which lines were gold. The credit of
//! one answer follows Bradley–Terry's reading of a tie as half a win each way: 1 for the gold
//! answer, 0 for the opposite one, ½ when exactly one of the two is a tie.

use std::collections::HashMap;
use std::path::Path;

use serde::Serialize;

use crate::{Dataset, DatasetError, ReadOptions, word_text};

/// Errors of a gold file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GoldError {
    /// The file is not a valid preference dataset (the cause names the line).
    #[error("cannot read the gold questions")]
    Read(#[source] DatasetError),
    /// One pair is given two different answers.
    #[error(
        "{file}:{line}: the gold pair ({a}) vs ({b}) was given another answer at line {first}; \
         a gold question has one known answer"
    )]
    Conflict {
        /// The gold file.
        file: String,
        /// The second answer's line.
        line: usize,
        /// The first answer's line.
        first: usize,
        /// One word of the pair.
        a: String,
        /// The other.
        b: String,
    },
    /// A minimum accuracy outside `[0, 1]`.
    #[error("the minimum gold accuracy must be in [0, 1], found {0}")]
    MinAccuracy(f64),
}

impl tp2p_fault::Classify for GoldError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Read(e) => e.fault(),
            Self::Conflict { .. } | Self::MinAccuracy(_) => tp2p_fault::Fault::Input,
        }
    }
}

/// The known answer to one pair: `better` ≻ `worse`, or a tie.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct GoldPair {
    /// The preferred word (the first one for a tie).
    pub better: Vec<String>,
    /// The other word.
    pub worse: Vec<String>,
    /// Equally good.
    pub tie: bool,
    /// Its line in the gold file.
    pub line: usize,
}

impl GoldPair {
    /// The credit of an answer `preferred ≻ rejected` (or a tie) on this pair: 1 when it is the
    /// gold answer, 0 when it is the opposite, ½ when exactly one of the two is a tie; `None`
    /// when the answer is about another pair.
    pub fn credit(&self, preferred: &[String], rejected: &[String], tie: bool) -> Option<f64> {
        let same = preferred == self.better.as_slice() && rejected == self.worse.as_slice();
        let swapped = preferred == self.worse.as_slice() && rejected == self.better.as_slice();
        if !(same || swapped) {
            return None;
        }
        Some(match (self.tie, tie) {
            (true, true) => 1.0,
            (false, false) => f64::from(u8::from(same)),
            _ => 0.5,
        })
    }
}

/// A set of gold questions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gold {
    /// The file (or source) name.
    pub source: String,
    /// The pairs, in file order (each unordered pair once).
    pub pairs: Vec<GoldPair>,
}

/// One annotator's answers to gold questions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoldScore {
    /// The annotator (`None`: judgments without one).
    pub annotator: Option<String>,
    /// Judgments on gold pairs.
    pub n: usize,
    /// Their summed credit ([`GoldPair::credit`]).
    pub correct: f64,
}

impl GoldScore {
    /// `correct / n`; `None` without gold answers.
    pub fn accuracy(&self) -> Option<f64> {
        (self.n > 0).then(|| self.correct / self.n as f64)
    }
}

impl Gold {
    /// Reads the gold file at `path` (JSON Lines or CSV, by extension) with the dataset reader.
    ///
    /// # Errors
    /// [`GoldError::Read`] for a file the reader refuses (its cause names `file:line:column`),
    /// [`GoldError::Conflict`] for a pair given two answers.
    pub fn read_path(path: &Path) -> Result<Self, GoldError> {
        let d = Dataset::read_path(path, &ReadOptions::default()).map_err(GoldError::Read)?;
        Self::from_dataset(&d)
    }

    /// The gold questions of a dataset's judgments.
    ///
    /// # Errors
    /// [`GoldError::Conflict`] for a pair given two different answers.
    pub fn from_dataset(d: &Dataset) -> Result<Self, GoldError> {
        let mut pairs: Vec<GoldPair> = Vec::new();
        let mut index: HashMap<(usize, usize), usize> = HashMap::new();
        let word = |i: usize| d.items().get(i).cloned().unwrap_or_default();
        for j in d.judgments() {
            let key = (j.preferred.min(j.rejected), j.preferred.max(j.rejected));
            let (better, worse) = (word(j.preferred), word(j.rejected));
            if let Some(&k) = index.get(&key) {
                let Some(first) = pairs.get(k) else { continue };
                if first.credit(&better, &worse, j.tie) != Some(1.0) {
                    return Err(GoldError::Conflict {
                        file: d.source().to_owned(),
                        line: j.line,
                        first: first.line,
                        a: word_text(&first.better),
                        b: word_text(&first.worse),
                    });
                }
                continue;
            }
            index.insert(key, pairs.len());
            pairs.push(GoldPair {
                better,
                worse,
                tie: j.tie,
                line: j.line,
            });
        }
        Ok(Self {
            source: d.source().to_owned(),
            pairs,
        })
    }

    /// Each annotator of `d` (in order of first judgment) with its answers to gold pairs;
    /// annotators without any have `n = 0`.
    pub fn score(&self, d: &Dataset) -> Vec<GoldScore> {
        // Gold pairs by the dataset's item numbers, so each judgment is one lookup.
        let item: HashMap<&[String], usize> = d
            .items()
            .iter()
            .enumerate()
            .map(|(i, w)| (w.as_slice(), i))
            .collect();
        let by_items: HashMap<(usize, usize), &GoldPair> = self
            .pairs
            .iter()
            .filter_map(|p| {
                let (a, b) = (
                    *item.get(p.better.as_slice())?,
                    *item.get(p.worse.as_slice())?,
                );
                Some(((a.min(b), a.max(b)), p))
            })
            .collect();
        let mut out: Vec<GoldScore> = Vec::new();
        for j in d.judgments() {
            let k = out
                .iter()
                .position(|s| s.annotator == j.annotator)
                .unwrap_or_else(|| {
                    out.push(GoldScore {
                        annotator: j.annotator.clone(),
                        n: 0,
                        correct: 0.0,
                    });
                    out.len() - 1
                });
            let key = (j.preferred.min(j.rejected), j.preferred.max(j.rejected));
            let word = |i: usize| d.items().get(i).map_or(&[][..], Vec::as_slice);
            let credit = by_items
                .get(&key)
                .and_then(|p| p.credit(word(j.preferred), word(j.rejected), j.tie));
            if let (Some(c), Some(s)) = (credit, out.get_mut(k)) {
                s.n += 1;
                s.correct += c;
            }
        }
        out
    }
}

/// What to do with an annotator whose gold accuracy is below [`Screen::min_accuracy`]. Its
/// names (`drop`, `weight`) are derived (strum) for `FromStr` and `Display`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, strum::IntoStaticStr, strum::EnumString,
)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
#[strum(
    serialize_all = "lowercase",
    ascii_case_insensitive,
    parse_err_ty = UnknownGoldPolicy,
    parse_err_fn = unknown_gold_policy
)]
pub enum GoldPolicy {
    /// Leave their judgments out.
    Drop,
    /// Keep them with weight `max(0, 2·accuracy − 1)`: 0 at chance, 1 when always right.
    Weight,
}

/// A name that is not a [`GoldPolicy`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown gold policy {0:?}; expected \"drop\" or \"weight\"")]
pub struct UnknownGoldPolicy(pub String);

impl tp2p_fault::Classify for UnknownGoldPolicy {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

/// `FromStr`'s error for [`GoldPolicy`] (strum's `parse_err_fn`).
fn unknown_gold_policy(name: &str) -> UnknownGoldPolicy {
    UnknownGoldPolicy(name.to_owned())
}

/// What was done to one annotator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GoldAction {
    /// Counted in full (accuracy at or above the minimum, or no gold answers to judge by).
    Kept,
    /// Left out.
    Dropped,
    /// Counted with a weight below 1.
    Weighted,
}

/// Which annotators to trust: those whose gold accuracy is at least `min_accuracy`; the
/// others are dropped or down-weighted by `policy`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Screen {
    /// The minimum gold accuracy, in `[0, 1]`.
    pub min_accuracy: f64,
    /// What happens below it.
    pub policy: GoldPolicy,
}

impl Screen {
    /// A screen at `min_accuracy`.
    ///
    /// # Errors
    /// [`GoldError::MinAccuracy`] outside `[0, 1]`.
    pub fn new(min_accuracy: f64, policy: GoldPolicy) -> Result<Self, GoldError> {
        if !(0.0..=1.0).contains(&min_accuracy) {
            return Err(GoldError::MinAccuracy(min_accuracy));
        }
        Ok(Self {
            min_accuracy,
            policy,
        })
    }

    /// The action for an annotator of `accuracy` (`None`: no gold answers, kept: there is no
    /// evidence against them) and the weight of each of their judgments.
    pub fn action(&self, accuracy: Option<f64>) -> (GoldAction, f64) {
        match accuracy {
            Some(a) if a < self.min_accuracy => match self.policy {
                GoldPolicy::Drop => (GoldAction::Dropped, 0.0),
                GoldPolicy::Weight => {
                    let w = (2.0 * a - 1.0).max(0.0);
                    let action = if w > 0.0 {
                        GoldAction::Weighted
                    } else {
                        GoldAction::Dropped
                    };
                    (action, w)
                }
            },
            _ => (GoldAction::Kept, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Format;

    fn dataset(text: &str) -> Dataset {
        Dataset::read(
            text.as_bytes(),
            "g.jsonl",
            Format::Jsonl,
            &ReadOptions::default(),
        )
        .unwrap()
    }

    fn gold() -> Gold {
        Gold::from_dataset(&dataset(
            "{\"preferred\":[\"a\"],\"rejected\":[\"b\"]}\n\
             {\"preferred\":[\"b\"],\"rejected\":[\"c\"],\"tie\":true}\n\
             {\"preferred\":[\"a\"],\"rejected\":[\"b\"],\"annotator\":\"expert2\"}\n",
        ))
        .unwrap()
    }

    /// Accuracy against cases computed by hand.
    #[test]
    fn accuracy_by_hand() {
        let g = gold();
        assert_eq!(g.pairs.len(), 2, "the repeated pair is one question");
        let answers = dataset(
            // p: a≻b right (1), b≻a wrong (0), b=c right (1), c≻b half (½), a≻c not gold.
            "{\"preferred\":[\"a\"],\"rejected\":[\"b\"],\"annotator\":\"p\"}\n\
             {\"preferred\":[\"b\"],\"rejected\":[\"a\"],\"annotator\":\"p\"}\n\
             {\"preferred\":[\"c\"],\"rejected\":[\"b\"],\"tie\":true,\"annotator\":\"p\"}\n\
             {\"preferred\":[\"c\"],\"rejected\":[\"b\"],\"annotator\":\"p\"}\n\
             {\"preferred\":[\"a\"],\"rejected\":[\"c\"],\"annotator\":\"p\"}\n\
             {\"preferred\":[\"a\"],\"rejected\":[\"b\"],\"tie\":true,\"annotator\":\"q\"}\n\
             {\"preferred\":[\"a\"],\"rejected\":[\"c\"]}\n",
        );
        let s = g.score(&answers);
        let names: Vec<Option<&str>> = s.iter().map(|s| s.annotator.as_deref()).collect();
        assert_eq!(names, [Some("p"), Some("q"), None]);
        assert_eq!((s[0].n, s[0].correct), (4, 2.5));
        assert_eq!(s[0].accuracy(), Some(0.625));
        // A tie on a strict gold pair: half.
        assert_eq!(s[1].accuracy(), Some(0.5));
        assert_eq!((s[2].n, s[2].accuracy()), (0, None));
    }

    #[test]
    fn a_pair_with_two_answers_names_both_lines() {
        let d = dataset(
            "{\"preferred\":[\"a\"],\"rejected\":[\"b\"]}\n\
             {\"preferred\":[\"c\"],\"rejected\":[\"b\"]}\n\
             {\"preferred\":[\"b\"],\"rejected\":[\"a\"]}\n",
        );
        let e = Gold::from_dataset(&d).unwrap_err();
        assert_eq!(
            e.to_string(),
            "g.jsonl:3: the gold pair (a) vs (b) was given another answer at line 1; a gold \
             question has one known answer"
        );
    }

    #[test]
    fn screens_drop_or_weight_below_the_minimum() {
        let drop = Screen::new(0.8, GoldPolicy::Drop).unwrap();
        assert_eq!(drop.action(Some(0.5)), (GoldAction::Dropped, 0.0));
        assert_eq!(drop.action(Some(0.8)), (GoldAction::Kept, 1.0));
        assert_eq!(drop.action(None), (GoldAction::Kept, 1.0));
        let weight = Screen::new(0.8, GoldPolicy::Weight).unwrap();
        let (action, w) = weight.action(Some(0.75));
        assert_eq!(action, GoldAction::Weighted);
        assert!((w - 0.5).abs() < 1e-12);
        assert_eq!(weight.action(Some(0.3)), (GoldAction::Dropped, 0.0));
        assert!(matches!(
            Screen::new(1.5, GoldPolicy::Drop),
            Err(GoldError::MinAccuracy(_))
        ));
    }
}
