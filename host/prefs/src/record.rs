//! One serde type per record kind of a JSON Lines dataset line (module docs of the crate):
//! a judgment ([`JudgmentRecord`], a tie is a judgment with `"tie": true`), a can't-tell
//! ([`CannotTellRecord`]) and a retraction ([`Retraction`]), and [`Record`], the untagged line.
//! Their checks ([`Record::check`]) are the rules the dataset reader applies, so the reader,
//! the writer (`Dataset::write_jsonl`) and `tp2p label`'s answer file (append and resume) accept
//! the same lines.
//!
//! The dataset reader itself keeps its hand-written visitors and byte scanner (`jsonl.rs`,
//! `jsonl/fast.rs`): they name the column and the rule broken, and they read faster than
//! these derived types (measured by `examples/read_bench.rs`; numbers in [`Record`]'s docs).

use serde::{Deserialize, Serialize};

use crate::{CannotTell, Dataset, Judgment, Problem, check_event, self_comparison};

/// A judgment line, in the dataset's canonical field order:
/// `{"preferred": [..], "rejected": [..], "tie"?, "annotator"?, "time_s"?, "id"?}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JudgmentRecord {
    /// The preferred word (the left one for a tie).
    pub preferred: Vec<String>,
    /// The other word.
    pub rejected: Vec<String>,
    /// "Equal".
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tie: bool,
    /// Who answered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub annotator: Option<String>,
    /// Seconds the person took.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// The question's id (an integer is read as its decimal text).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "id_text"
    )]
    pub id: Option<String>,
}

impl JudgmentRecord {
    /// The record of judgment `j` of `d`, as [`Dataset::write_jsonl`] writes it.
    pub fn of(d: &Dataset, j: &Judgment) -> Self {
        let word = |i: usize| d.items.get(i).cloned().unwrap_or_default();
        Self {
            preferred: word(j.preferred),
            rejected: word(j.rejected),
            tie: j.tie,
            annotator: j.annotator.clone(),
            time_s: j.time_s,
            id: j.id.clone(),
        }
    }

    /// The reader's rules: event names non-empty without whitespace, `time_s` a non-negative
    /// number of seconds, and no word compared with itself.
    ///
    /// # Errors
    /// The first [`Problem`] found.
    pub fn check(&self) -> Result<(), Problem> {
        for name in &self.preferred {
            check_event("preferred", name)?;
        }
        for name in &self.rejected {
            check_event("rejected", name)?;
        }
        check_seconds(self.time_s)?;
        self_comparison(&self.preferred, &self.rejected).map_or(Ok(()), Err)
    }
}

/// What a `time_s` field must be.
pub(crate) const SECONDS: &str = "a non-negative number of seconds";

fn check_seconds(time_s: Option<f64>) -> Result<(), Problem> {
    match time_s {
        Some(t) if t < 0.0 || !t.is_finite() => Err(Problem::WrongValue {
            field: "time_s",
            expected: SECONDS,
            found: t.to_string(),
        }),
        _ => Ok(()),
    }
}

/// A can't-tell record as a JSON Lines line, the one shape the readers parse, `write_jsonl`
/// writes and `tp2p label` appends:
/// `{"cannot_tell": [left, right], "annotator"?, "time_s"?, "id"?}` (module docs). An integer
/// `id` is read as its decimal text, as for a judgment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CannotTellRecord {
    /// The word shown on the left, then the one on the right.
    pub cannot_tell: (Vec<String>, Vec<String>),
    /// Who looked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub annotator: Option<String>,
    /// Seconds the person took.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// The question's id.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "id_text"
    )]
    pub id: Option<String>,
}

impl From<&CannotTell> for CannotTellRecord {
    fn from(c: &CannotTell) -> Self {
        Self {
            cannot_tell: (c.left.clone(), c.right.clone()),
            annotator: c.annotator.clone(),
            time_s: c.time_s,
            id: c.id.clone(),
        }
    }
}

/// A string or an integer (kept as its decimal text), or `null`.
pub(crate) fn id_text<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    match Option::<serde_json::Value>::deserialize(d)? {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(serde_json::Value::String(s)) => Ok(Some(s)),
        Some(serde_json::Value::Number(n)) if n.is_i64() || n.is_u64() => Ok(Some(n.to_string())),
        Some(other) => Err(serde::de::Error::custom(format!(
            "id must be a string or an integer, found {other}"
        ))),
    }
}

impl CannotTellRecord {
    /// The judgment rules that apply (event names, seconds); the two words may be equal.
    ///
    /// # Errors
    /// The first [`Problem`] found.
    pub fn check(&self) -> Result<(), Problem> {
        let (left, right) = &self.cannot_tell;
        for name in left.iter().chain(right) {
            check_event("cannot_tell", name)?;
        }
        check_seconds(self.time_s)
    }
}

/// A retraction record `{"retract": "<id>"}`: withdraws the latest earlier judgment (or
/// can't-tell) with this id.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Retraction {
    /// The id of the record withdrawn.
    pub retract: String,
}

/// One line of a JSON Lines dataset (or of `tp2p label`'s answer file, which is one).
///
/// Deserialised untagged (the first kind that fits, in the order below: every kind denies
/// unknown fields, so at most one fits). The dataset reader does not use it: on 100,000
/// judgment lines (13.9 MB, every optional field;
/// `cargo run --release -p tp2p-prefs --example read_bench`, 2026-12-21, 2 shared cores under
/// load) the reader's visitors and byte scanner took 275–483 ms and this type through
/// `serde_path_to_error` (then [`Record::check`] and a `DatasetBuilder`) 682–1233 ms, 2.4–3.0×
/// slower; the reader also names the column and the rule broken. So the reader stays, and
/// shares the rules: [`JudgmentRecord::check`] calls the reader's own checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Record {
    /// An undo.
    Retract(Retraction),
    /// "Can't tell".
    CannotTell(CannotTellRecord),
    /// A judgment or a tie.
    Judgment(JudgmentRecord),
}

impl Record {
    /// Parses and checks one line. Untagged serde only says that no kind fits, so a line that
    /// fits none is reported with the judgment's error (the common kind).
    ///
    /// # Errors
    /// What is wrong, as text: serde's message (with its path) or the [`Problem`] of
    /// [`Record::check`].
    pub fn parse(line: &str) -> Result<Self, String> {
        let record = if let Ok(r) = serde_json::from_str::<Self>(line) {
            r
        } else {
            let de = &mut serde_json::Deserializer::from_str(line);
            Self::Judgment(serde_path_to_error::deserialize(de).map_err(|e| e.to_string())?)
        };
        record.check().map_err(|p| p.to_string())?;
        Ok(record)
    }

    /// The reader's rules for this kind ([`JudgmentRecord::check`],
    /// [`CannotTellRecord::check`]; a retraction has none).
    ///
    /// # Errors
    /// The first [`Problem`] found.
    pub fn check(&self) -> Result<(), Problem> {
        match self {
            Self::Retract(_) => Ok(()),
            Self::CannotTell(c) => c.check(),
            Self::Judgment(j) => j.check(),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use super::*;
    use crate::{Format, ReadOptions};

    fn reads(line: &str) -> bool {
        // Two judgments first, so a retraction leaves one and the file is not empty.
        let text = format!(
            "{{\"preferred\":[\"x\"],\"rejected\":[\"y\"],\"id\":\"0\"}}\n\
             {{\"preferred\":[\"y\"],\"rejected\":[\"z\"]}}\n{line}\n"
        );
        Dataset::read(
            Cursor::new(text),
            "t.jsonl",
            Format::Jsonl,
            &ReadOptions::default(),
        )
        .is_ok()
    }

    /// `Record::parse` and the dataset reader accept and refuse the same lines.
    #[test]
    fn records_and_the_reader_agree() {
        for line in [
            r#"{"preferred":["a"],"rejected":["b"]}"#,
            r#"{"preferred":["a"],"rejected":["b"],"tie":true,"annotator":"p","time_s":1.5,"id":7}"#,
            r#"{"cannot_tell":[["a"],["b"]],"id":"q1"}"#,
            r#"{"retract":"0"}"#,
            r#"{"preferred":["a",""],"rejected":["b"]}"#,
            r#"{"preferred":["a b"],"rejected":["b"]}"#,
            r#"{"preferred":["a"],"rejected":["a"]}"#,
            r#"{"preferred":["a"],"rejected":["b"],"time_s":-2}"#,
            r#"{"preferred":["a"],"rejected":["b"],"oops":1}"#,
            r#"{"preferred":["a"]}"#,
            r#"{"cannot_tell":[["a"],[""]]}"#,
        ] {
            assert_eq!(Record::parse(line).is_ok(), reads(line), "{line}");
        }
    }

    /// What `write_jsonl` writes parses back as the same records.
    #[test]
    fn the_writer_writes_records() {
        let text = "{\"preferred\":[\"a\"],\"rejected\":[],\"tie\":true,\"annotator\":\"p\",\"time_s\":2.0,\"id\":\"q\"}\n\
                    {\"cannot_tell\":[[\"a\"],[\"b\"]]}\n";
        let d = Dataset::read(
            Cursor::new(text),
            "t.jsonl",
            Format::Jsonl,
            &ReadOptions::default(),
        )
        .unwrap();
        let mut out = Vec::new();
        d.write_jsonl(&mut out).unwrap();
        let records: Vec<Record> = String::from_utf8(out)
            .unwrap()
            .lines()
            .map(|l| Record::parse(l).unwrap())
            .collect();
        assert_eq!(records.len(), 2);
        assert!(matches!(&records[0], Record::Judgment(j) if j.tie && j.rejected.is_empty()));
        assert!(matches!(&records[1], Record::CannotTell(_)));
    }
}
