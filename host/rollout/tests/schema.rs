//! The reader against the JSON Schema's verdicts (`docs/rollout.schema.json`).
//!
//! Hand-written lines (`tests/schema/{good,bad,semantic}.jsonl`) carry the expected verdict, and
//! `tests/schema/check_schema.py` (run by `.ci/run` with the Python `jsonschema` package) checks
//! the schema gives the same ones: good lines valid, bad lines invalid, semantic lines valid by
//! the schema but refused by the reader (rules a schema cannot state). Generated lines (seeded
//! random rollouts written by the writer, then mutated) get the reader's verdict here; with
//! `TP2P_ROLLOUT_SAMPLES=FILE` they are written there for the script to compare.

use std::io::Write as _;
use std::path::Path;

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use tp2p_rollout::{Frames, Hidden, Rollout, RolloutError, RolloutFile, TimedEvent, write_jsonl};

fn cases(name: &str) -> Vec<Value> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/schema/{name}.jsonl"));
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// A case's line: a JSON value, or raw text (a string) for lines that are not JSON.
fn text(c: &Value) -> String {
    c["line"]
        .as_str()
        .map_or_else(|| c["line"].to_string(), str::to_owned)
}

fn read_one(line: &str) -> Result<RolloutFile, RolloutError> {
    RolloutFile::from_reader(line.as_bytes(), Path::new("case.jsonl"))
}

#[test]
fn good_lines_are_read() {
    for c in cases("good") {
        let line = text(&c);
        let f = read_one(&line).unwrap_or_else(|e| panic!("{}: {e}", c["why"]));
        assert_eq!(f.rollouts.len(), 1);
    }
}

fn refused_at(c: &Value) {
    let line = text(c);
    let err = read_one(&line).expect_err(c["why"].as_str().unwrap());
    let RolloutError::Invalid { line, problem, .. } = &err else {
        panic!("{err}");
    };
    assert_eq!(*line, 1);
    assert_eq!(
        problem.field,
        c["field"].as_str().unwrap(),
        "{}: {err}",
        c["why"]
    );
    let text = err.to_string();
    assert!(text.starts_with("case.jsonl:1: field \""), "{text}");
}

#[test]
fn bad_lines_are_refused_naming_the_field() {
    for c in cases("bad") {
        refused_at(&c);
    }
}

#[test]
fn semantic_lines_are_refused_naming_the_field() {
    for c in cases("semantic") {
        refused_at(&c);
    }
}

fn random_rollout(id: usize, rng: &mut impl Rng) -> Rollout {
    let names = ["pickup_key", "open_door", "reach_goal", "a", "ü-event"];
    let steps = rng.random_range(0..40);
    let mut t = 1;
    let mut events = Vec::new();
    while steps > 0 && rng.random_bool(0.6) {
        t = rng.random_range(t..=steps);
        let time_s = rng
            .random_bool(0.3)
            .then(|| f64::from(rng.random_range(0..400u32)) / 8.0);
        let event = (*names.choose(rng).unwrap()).to_owned();
        events.push(TimedEvent { t, event, time_s });
    }
    let mut r = Rollout::new(id, events);
    r.steps = rng.random_bool(0.8).then_some(steps);
    match rng.random_range(0..3) {
        0 => {
            r.video = Some(format!("v/{id}.webm"));
            r.fps = rng.random_bool(0.8).then_some(10.0);
        }
        1 => {
            let files = (0..=steps).map(|i| format!("f/{id}/{i}.png")).collect();
            r.frames = Some(Frames { fps: 4.0, files });
        }
        _ => {}
    }
    if rng.random_bool(0.5) {
        let mut extra = serde_json::Map::new();
        extra.insert("success".to_owned(), json!(rng.random_bool(0.5)));
        r.hidden = Some(Hidden {
            ret: f64::from(rng.random_range(-8..8i32)) / 2.0,
            extra,
        });
    }
    if rng.random_bool(0.5) {
        r.env = Some(
            json!({"id": "MiniGrid-DoorKey-8x8-v0", "seed": id})
                .as_object()
                .unwrap()
                .clone(),
        );
        r.terminated = Some(rng.random_bool(0.5));
        r.truncated = Some(false);
        r.env_return = Some(0.5);
        r.policy = Some("random".to_owned());
    }
    r
}

/// Replacements that break a line by the schema's rules: the object (a JSON pointer), its key,
/// and the values tried. A value `"<remove>"` removes the key.
const BREAKS: &[(&str, &str, &str)] = &[
    ("", "format", r#"["<remove>", "tp2p-rollout/3", 2, ""]"#),
    ("", "id", r#"["<remove>", -1, 0.5, "1", null]"#),
    ("", "events", r#"["<remove>", {}, null]"#),
    ("", "word", r#"["<remove>", [1], "a"]"#),
    ("/events/0", "t", r#"["<remove>", 0, -1, 1.5, "1"]"#),
    ("/events/0", "event", r#"["<remove>", "", 1, null]"#),
    ("/events/0", "time_s", r#"[-0.5, "0", null]"#),
    ("", "fps", r#"[0, -3, "10", null]"#),
    (
        "",
        "frames",
        r#"[{"fps": 0, "files": ["a.png"]}, {"fps": 1, "files": []}, {"files": ["a"]}, [], [1, ["a"]]]"#,
    ),
    ("", "hidden", r#"[{}, {"return": "1"}, 3, null]"#),
    ("", "terminated", r#"[null, 1, "true"]"#),
    ("", "video", r#"[null, "", 3]"#),
    ("", "steps", "[null, -1, 2.5]"),
    ("", "env", r#"[null, [1], "x"]"#),
    ("", "env_return", r#"[null, "1"]"#),
    ("", "policy", "[null, 1]"),
];

/// Mutates a written line; returns whether only the reader's extra rules refuse the result.
fn mutate(v: &mut Value, rng: &mut impl Rng) -> bool {
    let has_events = v["events"].as_array().is_some_and(|e| !e.is_empty());
    match rng.random_range(0..10) {
        // The rules a schema cannot state.
        0 if has_events => {
            v["word"].as_array_mut().unwrap().push(json!("extra"));
            return true;
        }
        1 if has_events => {
            let last = v["events"].as_array().unwrap().last().unwrap()["t"]
                .as_u64()
                .unwrap();
            v["steps"] = json!(last - 1);
            return true;
        }
        // Unknown fields are fine.
        2 => v["unknown_field"] = json!({"any": [1, 2]}),
        _ => {
            let usable: Vec<_> = BREAKS
                .iter()
                .filter(|(at, _, _)| at.is_empty() || has_events)
                .collect();
            let (at, key, values) = **usable.choose(rng).unwrap();
            let values: Vec<Value> = serde_json::from_str(values).unwrap();
            let value = values.choose(rng).unwrap().clone();
            let object = v.pointer_mut(at).unwrap().as_object_mut().unwrap();
            if value == json!("<remove>") {
                object.remove(key);
            } else {
                object.insert(key.to_owned(), value);
            }
        }
    }
    false
}

#[test]
fn generated_lines_round_trip_and_mutations_get_a_verdict() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut samples = Vec::new();
    let (mut refused, mut kept) = (0, 0);
    for id in 0..400 {
        let r = random_rollout(id, &mut rng);
        let mut buf = Vec::new();
        write_jsonl(std::slice::from_ref(&r), &mut buf).unwrap();
        let line = String::from_utf8(buf).unwrap();
        let back = read_one(&line).unwrap();
        assert_eq!(back.rollouts, vec![r]);
        samples.push(json!({"line": line.trim_end(), "rust": true, "semantic": false}));
        let mut v: Value = serde_json::from_str(&line).unwrap();
        let semantic = mutate(&mut v, &mut rng);
        let text = v.to_string();
        let ok = read_one(&text).is_ok();
        if semantic {
            assert!(!ok, "{text}");
        }
        if ok {
            kept += 1;
        } else {
            refused += 1;
        }
        samples.push(json!({"line": text, "rust": ok, "semantic": semantic}));
    }
    // Most mutations break the line; a few (unknown fields) do not.
    assert!(refused > 250 && kept > 10, "refused {refused}, kept {kept}");
    if let Ok(path) = std::env::var("TP2P_ROLLOUT_SAMPLES") {
        let mut f = std::fs::File::create(path).unwrap();
        for s in samples {
            writeln!(f, "{s}").unwrap();
        }
    }
}
