//! Can't-tell records (`{"cannot_tell": [left, right], ...}`, written by `tp2p label` when the
//! person cannot tell): kept beside the judgments, never ranked, withdrawn by a retraction, and
//! written back by `write_jsonl` in their place.

use tp2p_prefs::{Dataset, DatasetError, Format, Problem, ReadOptions};

fn read(text: &str) -> Result<Dataset, DatasetError> {
    Dataset::read(
        text.as_bytes(),
        "p.jsonl",
        Format::Jsonl,
        &ReadOptions::default(),
    )
}

const J1: &str = r#"{"preferred": ["a"], "rejected": ["b"], "id": "q1:r0-r1"}"#;
const S2: &str =
    r#"{"cannot_tell": [["c"], []], "annotator": "ann", "time_s": 2.5, "id": "q2:r2-r3"}"#;
const J3: &str = r#"{"preferred": ["b"], "rejected": ["c"], "id": 3}"#;

#[test]
fn cannot_tell_records_are_kept_beside_the_judgments_and_not_ranked() {
    let d = read(&format!("{J1}\n{S2}\n{J3}\n")).unwrap();
    assert_eq!(d.judgments().len(), 2);
    // Their words are not items: only judgments make items.
    assert_eq!(d.items(), [["a"], ["b"], ["c"]]);
    let c = &d.cannot_tell()[0];
    assert_eq!(
        (c.line, c.left.as_slice(), c.right.as_slice()),
        (2, &["c".to_owned()][..], &[][..])
    );
    assert_eq!(
        (c.annotator.as_deref(), c.time_s, c.id.as_deref()),
        (Some("ann"), Some(2.5), Some("q2:r2-r3"))
    );
    // A file of can't-tell records only has nothing to rank.
    assert!(matches!(
        read(&format!("{S2}\n")),
        Err(DatasetError::Empty { .. })
    ));
}

#[test]
fn a_retraction_withdraws_the_later_of_a_judgment_and_a_cannot_tell_with_its_id() {
    let skip_then_undo = format!("{J1}\n{S2}\n{{\"retract\": \"q2:r2-r3\"}}\n");
    let d = read(&skip_then_undo).unwrap();
    assert!(d.cannot_tell().is_empty());
    assert_eq!(d.judgments().len(), 1);
    // Same id on a judgment before and a can't-tell after: the can't-tell goes first.
    let j = r#"{"preferred": ["a"], "rejected": ["b"], "id": "x"}"#;
    let s = r#"{"cannot_tell": [["a"], ["b"]], "id": "x"}"#;
    let d = read(&format!("{j}\n{s}\n{{\"retract\": \"x\"}}\n")).unwrap();
    assert!(d.cannot_tell().is_empty() && d.judgments().len() == 1);
    let d = read(&format!("{s}\n{j}\n{{\"retract\": \"x\"}}\n{J3}\n")).unwrap();
    assert_eq!((d.cannot_tell().len(), d.judgments().len()), (1, 1));
}

#[test]
fn write_jsonl_writes_them_back_in_place() {
    let d = read(&format!("{J1}\n{S2}\n{J3}\n")).unwrap();
    let mut out = Vec::new();
    d.write_jsonl(&mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[1],
        r#"{"cannot_tell":[["c"],[]],"annotator":"ann","time_s":2.5,"id":"q2:r2-r3"}"#
    );
    let again = read(&text).unwrap();
    assert_eq!(again.cannot_tell(), d.cannot_tell());
    assert_eq!(again.items(), d.items());
}

#[test]
fn malformed_cannot_tell_records_name_the_line_and_what_was_expected() {
    for (bad, says) in [
        (r#"{"cannot_tell": [["a"]]}"#, "invalid length 1"),
        (r#"{"cannot_tell": [["a b"], []]}"#, "contains whitespace"),
        (
            r#"{"cannot_tell": [["a"], []], "time_s": -1}"#,
            "non-negative",
        ),
        (
            r#"{"cannot_tell": [["a"], []], "id": 1.5}"#,
            "a string or an integer",
        ),
        (
            r#"{"cannot_tell": [["a"], []], "tie": true}"#,
            "unknown field `tie`",
        ),
    ] {
        let err = read(&format!("{J1}\n{bad}\n")).unwrap_err();
        let DatasetError::Invalid { at, problem } = &err else {
            panic!("{bad}: {err}");
        };
        assert_eq!((at.line, at.column), (2, 1), "{bad}");
        assert!(
            matches!(problem, Problem::CannotTell { .. }),
            "{bad}: {problem}"
        );
        let text = err.to_string();
        assert!(
            text.contains(says) && text.contains("expected {\"cannot_tell\""),
            "{bad}: {text}"
        );
    }
}
