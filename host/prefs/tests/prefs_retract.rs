//! Retraction records (`{"retract": "<id>"}`, written by `tp2p label` on undo): a dataset with
//! a retracted judgment reads exactly as the file without that judgment's line.

use tp2p_prefs::{Dataset, DatasetError, Format, Problem, ReadOptions};

fn read(text: &str, opts: &ReadOptions) -> Result<Dataset, DatasetError> {
    Dataset::read(text.as_bytes(), "p.jsonl", Format::Jsonl, opts)
}

/// A judgment without its line number: preferred, rejected, tie, id.
type Bare = (usize, usize, bool, Option<String>);

/// Items and judgments without the line numbers (which differ by construction).
fn shape(d: &Dataset) -> (Vec<Vec<String>>, Vec<Bare>) {
    let js = d
        .judgments()
        .iter()
        .map(|j| (j.preferred, j.rejected, j.tie, j.id.clone()))
        .collect();
    (d.items().to_vec(), js)
}

const A: &str = r#"{"preferred": ["a"], "rejected": ["b"], "id": "q1:r0-r1"}"#;
const B: &str = r#"{"preferred": ["c"], "rejected": ["a"], "id": "q2:r2-r0"}"#;
const C: &str = r#"{"preferred": ["b"], "rejected": ["d"], "tie": true, "id": "q3:r1-r3"}"#;

#[test]
fn a_retracted_line_reads_as_absent_with_items_renumbered() {
    let opts = ReadOptions::default();
    // Retracting the first judgment: item "b" first appears later, "a" is renumbered.
    let with = format!("{A}\n{B}\n{{\"retract\": \"q1:r0-r1\"}}\n{C}\n");
    let without = format!("{B}\n{C}\n");
    let (d, e) = (read(&with, &opts).unwrap(), read(&without, &opts).unwrap());
    assert_eq!(shape(&d), shape(&e));
    assert_eq!(d.items(), [["c"], ["a"], ["b"], ["d"]]);
    // (`tp2p_bt::comparisons` is a function of items and judgments, so it agrees too.)
    // Line numbers still point into the real file.
    assert_eq!(d.judgments()[1].line, 4);
}

#[test]
fn a_retraction_withdraws_the_latest_judgment_with_its_id_once() {
    let opts = ReadOptions::default();
    let again = A.replace(r#"["a"], "rejected": ["b"]"#, r#"["b"], "rejected": ["a"]"#);
    let text = format!("{A}\n{again}\n{{\"retract\": \"q1:r0-r1\"}}\n{B}\n");
    let d = read(&text, &opts).unwrap();
    assert_eq!(
        shape(&d),
        shape(&read(&format!("{A}\n{B}\n"), &opts).unwrap())
    );
    // A second retraction takes the earlier one; a third finds nothing.
    let text = format!("{text}{{\"retract\": \"q1:r0-r1\"}}\n");
    let d = read(&text, &opts).unwrap();
    assert_eq!(shape(&d), shape(&read(&format!("{B}\n"), &opts).unwrap()));
    let text = format!("{text}{{\"retract\": \"q1:r0-r1\"}}\n");
    let err = read(&text, &opts).unwrap_err();
    assert!(matches!(err.problem(), Some(Problem::UnknownRetraction { id }) if id == "q1:r0-r1"));
    assert_eq!(err.location().unwrap().line, 6);
    assert!(
        err.to_string().starts_with("p.jsonl:6:1: retraction of id"),
        "{err}"
    );
}

#[test]
fn a_retraction_before_its_judgment_or_of_everything() {
    let opts = ReadOptions::default();
    // Only earlier judgments can be retracted.
    let err = read(&format!("{{\"retract\": \"q1:r0-r1\"}}\n{A}\n"), &opts).unwrap_err();
    assert_eq!(err.location().unwrap().line, 1);
    // Skipped with skip_invalid, like any malformed line.
    let skip = ReadOptions {
        skip_invalid: true,
        ..ReadOptions::default()
    };
    let d = read(&format!("{{\"retract\": \"q9\"}}\n{A}\n"), &skip).unwrap();
    assert_eq!(d.skipped().len(), 1);
    assert_eq!(d.judgments().len(), 1);
    // Retracting every judgment leaves an empty dataset.
    let err = read(&format!("{A}\n{{\"retract\": \"q1:r0-r1\"}}\n"), &opts).unwrap_err();
    assert!(matches!(err, DatasetError::Empty { .. }), "{err}");
    // A line with "retract" and anything else is not a retraction: unknown field.
    let err = read(
        &format!("{A}\n{{\"retract\": \"q1:r0-r1\", \"x\": 1}}\n"),
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(err.problem(), Some(Problem::UnknownField { .. })),
        "{err}"
    );
}
