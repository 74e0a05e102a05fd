//! Every kind of bad input, with its exact message and variant.

use std::path::Path;

use tp2p_prefs::{Dataset, DatasetError, Format, Problem, ReadOptions};

fn read(format: Format, data: &[u8]) -> Result<Dataset, DatasetError> {
    let name = match format {
        Format::Jsonl => "prefs.jsonl",
        Format::Csv => "prefs.csv",
    };
    Dataset::read(data, name, format, &ReadOptions::default())
}

fn wrong(field: &'static str, expected: &'static str, found: &str) -> Problem {
    Problem::WrongValue {
        field,
        expected,
        found: found.to_string(),
    }
}

const OK1: &str = r#"{"preferred": ["a"], "rejected": ["b"]}"#;

/// (input, expected Display, expected Problem). Columns were counted by hand (1-based
/// characters): the ruler `{"preferred": ["a"], "rejected": ` ends at column 33.
#[test]
#[allow(clippy::too_many_lines)] // one row per case
fn jsonl_bad_lines() {
    let cases: Vec<(String, &str, Problem)> = vec![
        (
            format!("{OK1}\n\n{}\n", r#"{"preferred": ["a"], "rejected": 3}"#),
            r#"prefs.jsonl:3:34: expected a JSON array of event names for "rejected", found a number"#,
            wrong("rejected", "a JSON array of event names", "a number"),
        ),
        (
            r#"{"preferred": "a b", "rejected": []}"#.into(),
            r#"prefs.jsonl:1:19: expected a JSON array of event names for "preferred", found a string"#,
            wrong("preferred", "a JSON array of event names", "a string"),
        ),
        (
            r#"{"preferred": {"x": 1}, "rejected": []}"#.into(),
            r#"prefs.jsonl:1:15: expected a JSON array of event names for "preferred", found an object"#,
            wrong("preferred", "a JSON array of event names", "an object"),
        ),
        (
            r#"{"preferred": null, "rejected": []}"#.into(),
            r#"prefs.jsonl:1:18: expected a JSON array of event names for "preferred", found null"#,
            wrong("preferred", "a JSON array of event names", "null"),
        ),
        (
            r#"{"preferred": ["a"], "rejected": [1]}"#.into(),
            r#"prefs.jsonl:1:35: expected an event name (a string) for "rejected", found a number"#,
            wrong("rejected", "an event name (a string)", "a number"),
        ),
        (
            r#"{"preferred": [["a"]], "rejected": []}"#.into(),
            r#"prefs.jsonl:1:16: expected an event name (a string) for "preferred", found an array"#,
            wrong("preferred", "an event name (a string)", "an array"),
        ),
        (
            r#"{"preferred": ["a"], "rejected": [""]}"#.into(),
            r#"prefs.jsonl:1:35: empty event name in "rejected"; event names must be non-empty (write the empty word as [])"#,
            Problem::EmptyEvent { field: "rejected" },
        ),
        (
            r#"{"preferred": ["a"], "rejected": ["open door"]}"#.into(),
            r#"prefs.jsonl:1:35: event name "open door" in "rejected" contains whitespace; event names must be single tokens"#,
            Problem::WhitespaceInEvent {
                field: "rejected",
                event: "open door".into(),
            },
        ),
        (
            r#"{"preferred": ["tab\there"], "rejected": []}"#.into(),
            r#"prefs.jsonl:1:16: event name "tab\there" in "preferred" contains whitespace; event names must be single tokens"#,
            Problem::WhitespaceInEvent {
                field: "preferred",
                event: "tab\there".into(),
            },
        ),
        (
            r#"{"preferred": ["a"], "rejected": ["b"], "foo": 1}"#.into(),
            r#"prefs.jsonl:1:41: unknown field "foo"; expected one of: preferred, rejected, tie, annotator, time_s, id"#,
            Problem::UnknownField {
                field: "foo".into(),
            },
        ),
        (
            r#"{"preferred": ["a"]}"#.into(),
            r#"prefs.jsonl:1:20: missing field "rejected"; a judgment needs "preferred" and "rejected""#,
            Problem::MissingField { field: "rejected" },
        ),
        (
            r#"{"rejected": ["a"]}"#.into(),
            r#"prefs.jsonl:1:19: missing field "preferred"; a judgment needs "preferred" and "rejected""#,
            Problem::MissingField { field: "preferred" },
        ),
        (
            r#"{"preferred": ["a"], "preferred": []}"#.into(),
            r#"prefs.jsonl:1:22: duplicate field "preferred""#,
            Problem::DuplicateField { field: "preferred" },
        ),
        (
            r#"{"preferred": ["a", "b"], "rejected": ["a", "b"]}"#.into(),
            "prefs.jsonl:1:1: the judgment compares a word with itself (a b); it carries no information",
            Problem::SelfComparison { word: "a b".into() },
        ),
        (
            r#"{"preferred": [], "rejected": [], "tie": true}"#.into(),
            "prefs.jsonl:1:1: the judgment compares a word with itself (the empty word); it carries no information",
            Problem::SelfComparison {
                word: "the empty word".into(),
            },
        ),
        (
            r#"{"preferred": ["a"], "rejected": ["b"],}"#.into(),
            "prefs.jsonl:1:40: invalid JSON: trailing comma",
            Problem::Json {
                message: "trailing comma".into(),
            },
        ),
        (
            r#"{"preferred": ["a"], "rejected": ["b"]} x"#.into(),
            "prefs.jsonl:1:41: invalid JSON: trailing characters",
            Problem::Json {
                message: "trailing characters".into(),
            },
        ),
        (
            r#"{"preferred": ["a"], "rejected": ["b"]"#.into(),
            "prefs.jsonl:1:38: invalid JSON: EOF while parsing an object",
            Problem::Json {
                message: "EOF while parsing an object".into(),
            },
        ),
        (
            "[1, 2]".into(),
            r#"prefs.jsonl:1:1: expected a JSON object (one judgment per line, with "preferred" and "rejected"), found an array"#,
            Problem::NotObject {
                found: "an array".into(),
            },
        ),
        (
            r#""preferred""#.into(),
            r#"prefs.jsonl:1:11: expected a JSON object (one judgment per line, with "preferred" and "rejected"), found a string"#,
            Problem::NotObject {
                found: "a string".into(),
            },
        ),
        (
            r#"{"preferred": [], "rejected": ["b"], "time_s": -1}"#.into(),
            r#"prefs.jsonl:1:49: expected a non-negative number of seconds for "time_s", found -1"#,
            wrong("time_s", "a non-negative number of seconds", "-1"),
        ),
        (
            r#"{"preferred": [], "rejected": ["b"], "time_s": "3"}"#.into(),
            r#"prefs.jsonl:1:50: expected a non-negative number of seconds for "time_s", found a string"#,
            wrong("time_s", "a non-negative number of seconds", "a string"),
        ),
        (
            r#"{"preferred": [], "rejected": ["b"], "id": 1.5}"#.into(),
            r#"prefs.jsonl:1:46: expected a string or an integer for "id", found a number with a fraction or exponent"#,
            wrong(
                "id",
                "a string or an integer",
                "a number with a fraction or exponent",
            ),
        ),
        (
            r#"{"preferred": [], "rejected": ["b"], "tie": "yes"}"#.into(),
            r#"prefs.jsonl:1:49: expected true or false for "tie", found a string"#,
            wrong("tie", "true or false", "a string"),
        ),
        (
            r#"{"preferred": [], "rejected": ["b"], "annotator": 7}"#.into(),
            r#"prefs.jsonl:1:51: expected a string for "annotator", found a number"#,
            wrong("annotator", "a string", "a number"),
        ),
        (
            // é is two bytes but one column.
            r#"{"preferred": ["é"], "rejected": 5}"#.into(),
            r#"prefs.jsonl:1:34: expected a JSON array of event names for "rejected", found a number"#,
            wrong("rejected", "a JSON array of event names", "a number"),
        ),
    ];
    for (input, message, problem) in cases {
        let err = read(Format::Jsonl, input.as_bytes()).expect_err(&input);
        assert_eq!(err.to_string(), message, "input: {input}");
        assert!(
            matches!(&err, DatasetError::Invalid { problem: p, .. } if *p == problem),
            "input: {input}: {err:?}"
        );
    }
}

#[test]
fn jsonl_not_utf8_names_the_column_of_the_bad_byte() {
    let err = read(
        Format::Jsonl,
        b"{\"preferred\": [\"\xc3\xa9\"], \"rejected\": [\"b\xff\"]}\n",
    )
    .unwrap_err();
    assert_eq!(err.to_string(), "prefs.jsonl:1:37: invalid UTF-8");
    assert_eq!(err.problem(), Some(&Problem::NotUtf8));
    let at = err.location().unwrap();
    assert_eq!((at.line, at.column), (1, 37));
}

#[test]
fn empty_inputs() {
    for (format, data) in [
        (Format::Jsonl, ""),
        (Format::Jsonl, "\n   \n\r\n\t\n"),
        (Format::Csv, ""),
        (Format::Csv, "\n\n"),
        (Format::Csv, "preferred,rejected\n"),
        (Format::Csv, "preferred,rejected\n\n\n"),
    ] {
        let err = read(format, data.as_bytes()).unwrap_err();
        let name = if format == Format::Csv {
            "prefs.csv"
        } else {
            "prefs.jsonl"
        };
        assert_eq!(
            err.to_string(),
            format!("{name}: no judgments: the file is empty or has only blank lines"),
            "{data:?}"
        );
        assert!(matches!(err, DatasetError::Empty { .. }));
    }
}

#[test]
fn csv_bad_inputs() {
    let cases: Vec<(&str, &str, Problem)> = vec![
        (
            "preferred,rejected,foo\na,b,c\n",
            "prefs.csv:1:20: unknown column \"foo\" in the CSV header; expected columns: preferred, rejected, tie, annotator, time_s, id",
            Problem::UnknownColumn {
                column: "foo".into(),
            },
        ),
        (
            "preferred,tie\na,\n",
            "prefs.csv:1:1: missing column \"rejected\" in the CSV header; required: preferred, rejected",
            Problem::MissingColumn { column: "rejected" },
        ),
        (
            "rejected\na\n",
            "prefs.csv:1:1: missing column \"preferred\" in the CSV header; required: preferred, rejected",
            Problem::MissingColumn {
                column: "preferred",
            },
        ),
        (
            "preferred,rejected,preferred\na,b,c\n",
            "prefs.csv:1:20: duplicate column \"preferred\" in the CSV header",
            Problem::DuplicateColumn {
                column: "preferred",
            },
        ),
        (
            "preferred,rejected\na b,c\nx,y,z\n",
            "prefs.csv:3:5: expected 2 fields as in the header, found 3",
            Problem::FieldCount {
                expected: 2,
                found: 3,
            },
        ),
        (
            // Blank lines are skipped but counted; a short record points at its end.
            "preferred,rejected\n\na b,c\n\nx\n",
            "prefs.csv:5:2: expected 2 fields as in the header, found 1",
            Problem::FieldCount {
                expected: 2,
                found: 1,
            },
        ),
        (
            "preferred,rejected,tie\n\"a b\",c,maybe\n",
            "prefs.csv:2:9: expected true, false, 1, 0 or an empty cell for \"tie\", found \"maybe\"",
            wrong("tie", "true, false, 1, 0 or an empty cell", "\"maybe\""),
        ),
        (
            "preferred,rejected,time_s\na,b,-2\n",
            "prefs.csv:2:5: expected a non-negative number of seconds or an empty cell for \"time_s\", found \"-2\"",
            wrong(
                "time_s",
                "a non-negative number of seconds or an empty cell",
                "\"-2\"",
            ),
        ),
        (
            "preferred,rejected,time_s\na,b,NaN\n",
            "prefs.csv:2:5: expected a non-negative number of seconds or an empty cell for \"time_s\", found \"NaN\"",
            wrong(
                "time_s",
                "a non-negative number of seconds or an empty cell",
                "\"NaN\"",
            ),
        ),
        (
            "preferred,rejected\na  b,a b\n",
            "prefs.csv:2:1: the judgment compares a word with itself (a b); it carries no information",
            Problem::SelfComparison { word: "a b".into() },
        ),
        (
            "preferred,rejected\n,\n",
            "prefs.csv:2:1: the judgment compares a word with itself (the empty word); it carries no information",
            Problem::SelfComparison {
                word: "the empty word".into(),
            },
        ),
        (
            // A quoted field spanning lines: the error is on the line where the field starts.
            "preferred,rejected,tie\n\"a\nb\",c,x\n",
            "prefs.csv:3:6: expected true, false, 1, 0 or an empty cell for \"tie\", found \"x\"",
            wrong("tie", "true, false, 1, 0 or an empty cell", "\"x\""),
        ),
    ];
    for (input, message, problem) in cases {
        let err = read(Format::Csv, input.as_bytes()).expect_err(input);
        assert_eq!(err.to_string(), message, "input: {input:?}");
        assert!(
            matches!(&err, DatasetError::Invalid { problem: p, .. } if *p == problem),
            "input: {input:?}: {err:?}"
        );
    }
}

#[test]
fn csv_not_utf8() {
    let err = read(Format::Csv, b"preferred,rejected\na,\xff\n").unwrap_err();
    assert_eq!(err.to_string(), "prefs.csv:2:3: invalid UTF-8");
    let err = read(Format::Csv, b"prefe\xffrred,rejected\na,b\n").unwrap_err();
    assert_eq!(err.to_string(), "prefs.csv:1:1: invalid UTF-8");
}

#[test]
fn missing_file_is_an_io_error_with_the_path() {
    let path = Path::new("/nonexistent/dir/prefs.jsonl");
    let err = Dataset::read_path(path, &ReadOptions::default()).unwrap_err();
    // The cause is the source only, so a chain (`{:#}`) prints it once.
    assert_eq!(err.to_string(), "cannot read /nonexistent/dir/prefs.jsonl");
    let source_text = std::error::Error::source(&err).map(ToString::to_string);
    assert_eq!(
        source_text.as_deref(),
        Some("No such file or directory (os error 2)")
    );
    let DatasetError::Io { path: p, source } = err else {
        panic!("not an io error: {err:?}");
    };
    assert_eq!(p, "/nonexistent/dir/prefs.jsonl");
    assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
}

#[test]
fn unknown_extension_needs_an_explicit_format() {
    let err = Dataset::read_path(Path::new("prefs.txt"), &ReadOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "prefs.txt: cannot tell the dataset format from the file name; expected extension .jsonl, .ndjson, .json or .csv, or set the format explicitly"
    );
    assert!(matches!(err, DatasetError::UnknownFormat { .. }));
}

#[test]
fn the_first_bad_line_fails_the_whole_file() {
    let data = format!("{OK1}\n{OK1}\nnot json\n{OK1}\n{{}}\n");
    let err = read(Format::Jsonl, data.as_bytes()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "prefs.jsonl:3:2: invalid JSON: expected ident"
    );
}

#[test]
fn skip_invalid_reports_every_dropped_line() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/prefs/some_invalid.jsonl");
    let opts = ReadOptions {
        format: None,
        skip_invalid: true,
    };
    let d = Dataset::read_path(&path, &opts).unwrap();
    assert_eq!(d.judgments().len(), 3);
    assert_eq!(
        d.judgments().iter().map(|j| j.line).collect::<Vec<_>>(),
        [1, 4, 8]
    );
    let report: Vec<(usize, usize, &str)> = d
        .skipped()
        .iter()
        .map(|s| (s.line, s.column, s.reason.as_str()))
        .collect();
    assert_eq!(
        report,
        [
            // serde_json reads "nonsense" as a misspelt `null`.
            (2, 2, "invalid JSON: expected ident"),
            (
                3,
                35,
                "event name \"open door\" in \"rejected\" contains whitespace; event names must be single tokens"
            ),
            (
                6,
                1,
                "the judgment compares a word with itself (a); it carries no information"
            ),
            (
                7,
                41,
                "unknown field \"foo\"; expected one of: preferred, rejected, tie, annotator, time_s, id"
            ),
            (9, 17, "invalid UTF-8"),
        ]
    );
    // Skipped lines leave no trace in the items: "open" and "door" never appear.
    assert_eq!(d.event_names(), ["a", "b", "c"]);
    // Without skip_invalid, the same file fails at line 2.
    let err = Dataset::read_path(&path, &ReadOptions::default()).unwrap_err();
    assert!(
        err.to_string()
            .ends_with("some_invalid.jsonl:2:2: invalid JSON: expected ident")
    );
}

#[test]
fn skip_invalid_with_nothing_left_is_an_error() {
    let opts = ReadOptions {
        format: None,
        skip_invalid: true,
    };
    let err = Dataset::read(&b"x\n{}\n"[..], "p.jsonl", Format::Jsonl, &opts).unwrap_err();
    assert_eq!(
        err.to_string(),
        "p.jsonl: no valid judgments: all 2 were invalid (first, at line 1: invalid JSON: expected value)"
    );
    assert!(matches!(
        err,
        DatasetError::AllInvalid {
            skipped: 2,
            line: 1,
            ..
        }
    ));
}

#[test]
fn csv_header_problems_are_fatal_even_when_skipping() {
    let opts = ReadOptions {
        format: None,
        skip_invalid: true,
    };
    let err =
        Dataset::read(&b"preferred,bogus\na,b\n"[..], "p.csv", Format::Csv, &opts).unwrap_err();
    assert!(matches!(
        err.problem(),
        Some(Problem::UnknownColumn { column }) if column == "bogus"
    ));
    // ... but records with extra columns are skipped.
    let d = Dataset::read(
        &b"preferred,rejected\na,b\na,b,c\nb,\n"[..],
        "p.csv",
        Format::Csv,
        &opts,
    )
    .unwrap();
    assert_eq!(d.judgments().len(), 2);
    assert_eq!(d.skipped().len(), 1);
    assert_eq!(d.skipped()[0].line, 3);
    assert_eq!(d.skipped()[0].column, 5);
}
