//! Property tests: no input panics, and generated datasets read the same from JSONL and CSV
//! and survive `write_jsonl`.

mod common;
use common::unlined;
use proptest::prelude::*;
use tp2p_prefs::{Dataset, Format, ReadOptions};

fn all_options() -> [ReadOptions; 2] {
    [
        ReadOptions::default(),
        ReadOptions {
            format: None,
            skip_invalid: true,
        },
    ]
}

fn read_everything(bytes: &[u8]) {
    for opts in all_options() {
        for format in [Format::Jsonl, Format::Csv] {
            if let Ok(d) = Dataset::read(bytes, "fuzz", format, &opts) {
                // Whatever was accepted is consistent.
                assert!(!d.judgments().is_empty());
                for j in d.judgments() {
                    assert!(j.preferred < d.items().len() && j.rejected < d.items().len());
                    assert_ne!(j.preferred, j.rejected);
                }
                let _ = d.event_names();
                let mut out = Vec::new();
                d.write_jsonl(&mut out).unwrap();
            }
        }
    }
}

/// Fragments that make near-valid lines likelier than uniform bytes do.
fn fragment() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(br#"{"preferred": ["a"], "rejected": ["b"]}"#.to_vec()),
        Just(b"preferred,rejected".to_vec()),
        Just(br#"{"preferred": "#.to_vec()),
        Just(br#""rejected": "#.to_vec()),
        Just(br#""tie": true"#.to_vec()),
        Just(b"[\"x\", \"y\"]".to_vec()),
        Just(b"\"".to_vec()),
        Just(b",".to_vec()),
        Just(b"\n".to_vec()),
        Just(b"\r\n".to_vec()),
        Just(b"}".to_vec()),
        Just(vec![0xef, 0xbb, 0xbf]),
        Just(vec![0xff]),
        Just("é".as_bytes().to_vec()),
        proptest::collection::vec(any::<u8>(), 0..8),
    ]
}

/// An event name as people might write it, including characters JSON and CSV must escape.
fn event() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("pickup_key".to_string()),
        Just("open_door".to_string()),
        Just("drop,key".to_string()),
        Just("say\"hi\"".to_string()),
        Just("café".to_string()),
        Just("a\\b".to_string()),
        "[a-z]{1,3}",
    ]
}

type Row = (
    Vec<String>,
    Vec<String>,
    bool,
    Option<String>,
    Option<u16>,
    Option<u32>,
);

fn rows() -> impl Strategy<Value = Vec<Row>> {
    let word = || proptest::collection::vec(event(), 0..4);
    proptest::collection::vec(
        (
            word(),
            word(),
            any::<bool>(),
            proptest::option::of("[a-z, ]{0,5}"),
            proptest::option::of(any::<u16>()),
            proptest::option::of(any::<u32>()),
        ),
        1..20,
    )
}

fn csv_cell(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        read_everything(&bytes);
    }

    #[test]
    fn near_valid_input_never_panics(parts in proptest::collection::vec(fragment(), 0..30)) {
        read_everything(&parts.concat());
    }

    #[test]
    fn jsonl_and_csv_agree_and_round_trip(rows in rows()) {
        // Drop self-comparisons (always rejected) so both readers see only valid rows.
        let rows: Vec<Row> = rows.into_iter().filter(|r| r.0 != r.1).collect();
        prop_assume!(!rows.is_empty());
        let mut jsonl = String::new();
        let mut csv = String::from("preferred,rejected,tie,annotator,time_s,id\n");
        for (p, r, tie, ann, t, id) in &rows {
            let ann = ann.as_ref().map(|a| a.trim().to_string()).filter(|a| !a.is_empty());
            let time = t.map(|t| f64::from(t) / 8.0);
            let mut obj = serde_json::json!({"preferred": p, "rejected": r, "tie": tie});
            if let Some(a) = &ann { obj["annotator"] = a.clone().into(); }
            if let Some(t) = time { obj["time_s"] = t.into(); }
            if let Some(i) = id { obj["id"] = (*i).into(); }
            jsonl.push_str(&obj.to_string());
            jsonl.push('\n');
            csv.push_str(&[
                csv_cell(&p.join(" ")),
                csv_cell(&r.join(" ")),
                tie.to_string(),
                csv_cell(ann.as_deref().unwrap_or("")),
                time.map(|t| t.to_string()).unwrap_or_default(),
                id.map(|i| i.to_string()).unwrap_or_default(),
            ].join(","));
            csv.push('\n');
        }
        let opts = ReadOptions::default();
        let a = Dataset::read(jsonl.as_bytes(), "g.jsonl", Format::Jsonl, &opts).unwrap();
        let b = Dataset::read(csv.as_bytes(), "g.csv", Format::Csv, &opts).unwrap();
        prop_assert_eq!(a.items(), b.items());
        prop_assert_eq!(unlined(&a), unlined(&b));
        prop_assert_eq!(a.judgments().len(), rows.len());
        // Items are exactly the distinct words in order of first appearance.
        let mut expect: Vec<Vec<String>> = Vec::new();
        for (p, r, ..) in &rows {
            for w in [p, r] {
                if !expect.contains(w) { expect.push(w.clone()); }
            }
        }
        prop_assert_eq!(a.items(), expect.as_slice());

        let mut out = Vec::new();
        a.write_jsonl(&mut out).unwrap();
        let back = Dataset::read(&out[..], "back", Format::Jsonl, &opts).unwrap();
        prop_assert_eq!(back.items(), a.items());
        prop_assert_eq!(unlined(&back), unlined(&a));
    }
}
