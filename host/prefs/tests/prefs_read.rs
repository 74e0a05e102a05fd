//! Reading datasets: items, judgments, ties, formats, the example data and round trips.

mod common;
use common::unlined;
use std::path::{Path, PathBuf};

use tp2p_prefs::{Dataset, Format, ReadOptions};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/data")
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/prefs")
        .join(name)
}

fn jsonl(text: &str) -> Dataset {
    Dataset::read(
        text.as_bytes(),
        "t.jsonl",
        Format::Jsonl,
        &ReadOptions::default(),
    )
    .unwrap()
}

fn words(d: &Dataset) -> Vec<String> {
    d.items().iter().map(|w| w.join(" ")).collect()
}

#[test]
fn items_are_distinct_words_numbered_by_first_appearance() {
    let d = jsonl(concat!(
        r#"{"preferred": ["b", "a"], "rejected": ["a"]}"#,
        "\n",
        r#"{"preferred": [], "rejected": ["a", "b"]}"#,
        "\n\n",
        r#"{"preferred": ["a"], "rejected": ["b", "a"]}"#,
        "\n",
        r#"{"preferred": ["A"], "rejected": []}"#,
        "\n",
    ));
    // "b a" (0) and "a" (1) from line 1, then the empty word (2) before "a b" (3) on line 2;
    // "A" is not "a".
    assert_eq!(words(&d), ["b a", "a", "", "a b", "A"]);
    let pairs: Vec<(usize, usize, usize)> = d
        .judgments()
        .iter()
        .map(|j| (j.line, j.preferred, j.rejected))
        .collect();
    assert_eq!(pairs, [(1, 0, 1), (2, 2, 3), (4, 1, 0), (5, 4, 2)]);
    assert_eq!(d.event_names(), ["b", "a", "A"]);
    assert!(d.skipped().is_empty());
}

#[test]
fn ties_are_flagged() {
    let d = jsonl(concat!(
        r#"{"preferred": ["x"], "rejected": ["y"], "tie": true}"#,
        "\n",
        r#"{"preferred": ["y"], "rejected": ["x"], "tie": false}"#,
        "\n",
        r#"{"preferred": ["y"], "rejected": ["z"], "tie": null}"#,
        "\n",
    ));
    // How ties weigh in the fit is tp2p-bt's rule (its tests/from_dataset.rs).
    assert_eq!(
        d.judgments().iter().map(|j| j.tie).collect::<Vec<_>>(),
        [true, false, false]
    );
}

#[test]
fn optional_fields_escapes_and_nulls() {
    let d = jsonl(concat!(
        r#"{"id": 42, "time_s": 3, "annotator": "ann \"b\"", "rejected": ["open\u005fdoor"], "preferred": ["caf\u00e9"]}"#,
        "\r\n",
        r#"{"preferred": ["a"], "rejected": [], "annotator": null, "time_s": null, "id": "j-2"}"#,
        "\n",
        r#"{"preferred": ["a"], "rejected": [], "time_s": 0.25, "id": -7}"#,
    ));
    assert_eq!(words(&d), ["café", "open_door", "a", ""]);
    let j = d.judgments();
    assert_eq!(j[0].annotator.as_deref(), Some("ann \"b\""));
    assert_eq!(j[0].time_s, Some(3.0));
    assert_eq!(j[0].id.as_deref(), Some("42"));
    assert_eq!((j[1].annotator.as_deref(), j[1].time_s), (None, None));
    assert_eq!(j[1].id.as_deref(), Some("j-2"));
    assert_eq!((j[2].time_s, j[2].id.as_deref()), (Some(0.25), Some("-7")));
}

#[test]
fn csv_with_bom_crlf_spaces_and_any_column_order() {
    let d = Dataset::read_path(&fixture("bom_crlf.csv"), &ReadOptions::default()).unwrap();
    assert_eq!(d.format(), Format::Csv);
    assert_eq!(words(&d), ["b a", "", "c"]);
    let j = d.judgments();
    assert_eq!(j.len(), 2);
    assert_eq!(
        (j[0].line, j[0].preferred, j[0].rejected, j[0].tie),
        (2, 0, 1, true)
    );
    assert_eq!(j[0].id.as_deref(), Some("x1"));
    assert_eq!(
        (j[1].line, j[1].preferred, j[1].rejected, j[1].tie),
        (4, 2, 0, false)
    );
    assert_eq!(j[1].id, None);
}

#[test]
fn format_from_extension_and_override() {
    let p = |s: &str| Format::from_path(Path::new(s));
    assert_eq!(p("a.jsonl"), Some(Format::Jsonl));
    assert_eq!(p("a.NDJSON"), Some(Format::Jsonl));
    assert_eq!(p("dir.v2/a.json"), Some(Format::Jsonl));
    assert_eq!(p("a.CSV"), Some(Format::Csv));
    assert_eq!(p("a.txt"), None);
    assert_eq!(p("jsonl"), None);
    assert_eq!("csv".parse::<Format>(), Ok(Format::Csv));
    assert_eq!("JSONL".parse::<Format>(), Ok(Format::Jsonl));
    assert_eq!("NdJson".parse::<Format>(), Ok(Format::Jsonl));
    assert_eq!("json".parse::<Format>(), Ok(Format::Jsonl));
    assert_eq!(
        [Format::Jsonl, Format::Csv].map(|f| f.to_string()),
        ["jsonl", "csv"]
    );
    assert_eq!(
        "xml".parse::<Format>().unwrap_err().to_string(),
        "unknown dataset format \"xml\"; expected \"jsonl\" or \"csv\""
    );

    // A CSV file under a .txt name, read with an explicit format.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("prefs.txt");
    std::fs::write(&path, "preferred,rejected\na,b\n").unwrap();
    let opts = ReadOptions {
        format: Some(Format::Csv),
        skip_invalid: false,
    };
    let d = Dataset::read_path(&path, &opts).unwrap();
    assert_eq!(words(&d), ["a", "b"]);
    assert_eq!(d.source(), path.display().to_string());
    // The override wins over the extension: this JSONL file is not CSV.
    let err = Dataset::read_path(&data_dir().join("paper_example2.jsonl"), &opts).unwrap_err();
    assert!(err.to_string().contains("unknown column"), "{err}");
}

const FULL: &str = "pickup_key open_door close_door drop_key pickup_box";

#[test]
fn warehouse_example_csv_and_jsonl_agree() {
    let opts = ReadOptions::default();
    let j = Dataset::read_path(&data_dir().join("warehouse_prefs.jsonl"), &opts).unwrap();
    let c = Dataset::read_path(&data_dir().join("warehouse_prefs.csv"), &opts).unwrap();
    assert_eq!(j.items(), c.items());
    assert_eq!(unlined(&j), unlined(&c));
    // CSV records sit one line lower (the header).
    assert!(
        j.judgments()
            .iter()
            .zip(c.judgments())
            .all(|(a, b)| a.line + 1 == b.line)
    );

    // Hand-checked facts about the file.
    assert_eq!(j.judgments().len(), 26);
    assert_eq!(j.items().len(), 13);
    assert_eq!(j.items()[0].join(" "), FULL);
    assert_eq!(j.judgments().iter().filter(|x| x.tie).count(), 2);
    assert_eq!(
        j.event_names(),
        [
            "pickup_key",
            "open_door",
            "close_door",
            "drop_key",
            "pickup_box",
            "pickup_ball",
            "drop_box",
            "toggle_door"
        ]
    );
    let annotators: std::collections::BTreeSet<_> = j
        .judgments()
        .iter()
        .filter_map(|x| x.annotator.as_deref())
        .collect();
    assert_eq!(
        annotators.into_iter().collect::<Vec<_>>(),
        ["ann_a", "ann_b"]
    );
    assert!(
        j.judgments()
            .iter()
            .all(|x| x.time_s.is_some() && x.id.is_some())
    );
}

#[test]
fn paper_example2_data() {
    let d = Dataset::read_path(
        &data_dir().join("paper_example2.jsonl"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(d.items()[0].join(" "), "pickup_box open_door");
    assert_eq!(d.event_names(), ["pickup_box", "open_door"]);
    // The top word never loses.
    assert!(d.judgments().iter().all(|j| j.rejected != 0));
}

#[test]
fn write_jsonl_is_canonical() {
    let d = jsonl(concat!(
        r#"{"id": 9, "tie": true, "rejected": [], "preferred": ["a", "b"], "annotator": "x", "time_s": 1.5}"#,
        "\n",
        r#"{"preferred": [], "rejected": ["a"], "tie": false}"#,
        "\n",
    ));
    let mut out = Vec::new();
    d.write_jsonl(&mut out).unwrap();
    assert_eq!(
        String::from_utf8(out).unwrap(),
        concat!(
            r#"{"preferred":["a","b"],"rejected":[],"tie":true,"annotator":"x","time_s":1.5,"id":"9"}"#,
            "\n",
            r#"{"preferred":[],"rejected":["a"]}"#,
            "\n",
        )
    );
}

#[test]
fn round_trip_of_the_examples() {
    for name in [
        "warehouse_prefs.jsonl",
        "warehouse_prefs.csv",
        "paper_example2.jsonl",
    ] {
        let d = Dataset::read_path(&data_dir().join(name), &ReadOptions::default()).unwrap();
        let mut out = Vec::new();
        d.write_jsonl(&mut out).unwrap();
        let back = Dataset::read(&out[..], "back", Format::Jsonl, &ReadOptions::default()).unwrap();
        assert_eq!(back.items(), d.items(), "{name}");
        assert_eq!(unlined(&back), unlined(&d), "{name}");
        let mut again = Vec::new();
        back.write_jsonl(&mut again).unwrap();
        assert_eq!(out, again, "{name}: canonical output is a fixed point");
    }
}

#[test]
fn json_dump() {
    let d = jsonl(r#"{"preferred": ["a"], "rejected": [], "tie": true}"#);
    let v = serde_json::to_value(&d).unwrap();
    assert_eq!(
        v,
        serde_json::json!({
            "source": "t.jsonl",
            "format": "jsonl",
            "items": [["a"], []],
            "judgments": [{"line": 1, "preferred": 0, "rejected": 1, "tie": true,
                           "annotator": null, "time_s": null, "id": null}],
            "cannot_tell": [],
            "skipped": []
        })
    );
}

/// `cargo test --release -p tp2p-cli --test prefs_read -- --ignored --nocapture`
#[test]
#[ignore = "benchmark; run in release"]
fn bench_one_million_judgments() {
    use std::fmt::Write as _;
    let mut text = String::new();
    let ev = [
        "pickup_key",
        "open_door",
        "close_door",
        "drop_key",
        "pickup_box",
        "pickup_ball",
    ];
    let mut x: u64 = 1;
    let mut word = |s: &mut String| {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let n = usize::try_from((x >> 60) % 6).unwrap();
        s.push('[');
        for k in 0..n {
            if k > 0 {
                s.push_str(", ");
            }
            let _ = write!(
                s,
                "\"{}\"",
                ev[usize::try_from((x >> (8 * k + 8)) % 6).unwrap()]
            );
        }
        s.push(']');
    };
    for i in 0..1_000_000 {
        text.push_str(r#"{"preferred": "#);
        word(&mut text);
        text.push_str(r#", "rejected": "#);
        word(&mut text);
        let _ = writeln!(
            text,
            r#", "annotator": "ann_a", "time_s": 3.5, "id": {i}}}"#
        );
    }
    let opts = ReadOptions {
        format: None,
        skip_invalid: true,
    };
    let t = std::time::Instant::now();
    let d = Dataset::read(text.as_bytes(), "bench", Format::Jsonl, &opts).unwrap();
    let dt = t.elapsed();
    println!(
        "{} MB, {} judgments, {} skipped, {} items in {dt:?}",
        text.len() / 1_000_000,
        d.judgments().len(),
        d.skipped().len(),
        d.items().len()
    );
    assert_eq!(d.judgments().len() + d.skipped().len(), 1_000_000);
}
