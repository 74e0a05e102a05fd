//! Reading: `/1` lines converted field by field, errors naming `file:line` and the field, media
//! checks, hidden returns, and the writer refusing what the reader would.

use std::path::Path;

use serde_json::{Value, json};
use tp2p_rollout::{
    FORMAT, Rollout, RolloutError, RolloutFile, TimedEvent, WAREHOUSE_KIND, WriteError, write_jsonl,
};

const V1: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../cli/tests/fixtures/label/rollouts_v1.jsonl"
);
/// The same rollouts as `/2` lines (written by a short Python script from the `/1` file).
const V2: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../cli/tests/fixtures/label/rollouts.jsonl"
);

#[test]
fn v1_lines_map_into_env_and_hidden() {
    let file = RolloutFile::read(Path::new(V1)).unwrap();
    let raw: Vec<Value> = std::fs::read_to_string(V1)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(file.rollouts.len(), raw.len());
    assert!(raw.len() > 10);
    for (r, v) in file.rollouts.iter().zip(&raw) {
        assert_eq!(v["format"], "tp2p-rollout/1");
        assert_eq!(json!(r.id), v["id"]);
        assert_eq!(json!(r.events), v["events"]);
        assert_eq!(json!(r.word), v["word"]);
        let env = r.env.as_ref().unwrap();
        assert_eq!(r.env_kind(), Some(WAREHOUSE_KIND));
        assert_eq!(env["config"], v["env"]["config"]);
        assert_eq!(env["layout"], v["env"]["layout"]);
        assert_eq!(env["actions"], v["actions"]);
        assert_eq!(env["states"], v["frames"]);
        assert_eq!(env["intended"], v["intended"]);
        assert_eq!(env["noise"], v["noise"]);
        assert_eq!(
            json!(r.steps),
            json!(v["actions"].as_array().unwrap().len())
        );
        let h = r.hidden.as_ref().unwrap();
        assert_eq!(json!(h.ret), json!(v["hidden"]["stage"].as_f64().unwrap()));
        assert_eq!(h.extra["stage"], v["hidden"]["stage"]);
        assert_eq!(h.extra["task_done"], v["hidden"]["task_done"]);
        assert_eq!(json!(r.terminated), v["terminated"]);
        assert_eq!(json!(r.truncated), v["truncated"]);
        assert!(r.video.is_none() && r.frames.is_none() && r.media_fps().is_none());
    }
    // Written back, it is /2 and reads back the same.
    let mut buf = Vec::new();
    write_jsonl(&file.rollouts, &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert!(
        text.lines()
            .all(|l| l.starts_with(&format!("{{\"format\":\"{FORMAT}\"")))
    );
    let back = RolloutFile::from_reader(text.as_bytes(), Path::new("x.jsonl")).unwrap();
    assert_eq!(back.rollouts, file.rollouts);
    assert_eq!(text, std::fs::read_to_string(V2).unwrap());
}

#[test]
fn v1_frames_must_be_one_more_than_the_actions() {
    let first = std::fs::read_to_string(V1)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_owned();
    let mut v: Value = serde_json::from_str(&first).unwrap();
    v["actions"].as_array_mut().unwrap().push(json!("left"));
    let err =
        RolloutFile::from_reader(v.to_string().as_bytes(), Path::new("old.jsonl")).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("old.jsonl:1: field \"frames\": has "),
        "{err}"
    );
}

fn line(id: usize, events: &[(usize, &str)]) -> String {
    let events: Vec<_> = events
        .iter()
        .map(|&(t, e)| json!({"t": t, "event": e}))
        .collect();
    let word: Vec<_> = events.iter().map(|e| e["event"].clone()).collect();
    json!({"format": FORMAT, "id": id, "events": events, "word": word}).to_string()
}

#[test]
fn errors_name_the_file_line_and_field() {
    let text = format!(
        "{}\n\n{}\n{{\"format\": \"tp2p-rollout/2\", \"id\": 2}}\n",
        line(0, &[]),
        line(1, &[(2, "a")])
    );
    let err = RolloutFile::from_reader(text.as_bytes(), Path::new("dir/r.jsonl")).unwrap_err();
    assert_eq!(err.to_string(), "dir/r.jsonl:4: field \"events\": missing");
    let dup = format!("{}\n{}\n", line(3, &[]), line(3, &[(1, "b")]));
    let err = RolloutFile::from_reader(dup.as_bytes(), Path::new("r.jsonl")).unwrap_err();
    assert_eq!(
        err.to_string(),
        "r.jsonl:2: field \"id\": 3 is also the id of line 1, expected ids unique in the file"
    );
    let err = RolloutFile::read(Path::new("/nonexistent/r.jsonl")).unwrap_err();
    assert!(matches!(err, RolloutError::Io { .. }));
    assert_eq!(err.to_string(), "cannot read /nonexistent/r.jsonl");
}

#[test]
fn event_times_and_media_checks() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.webm"), b"x").unwrap();
    std::fs::create_dir(dir.path().join("f")).unwrap();
    std::fs::write(dir.path().join("f/0.png"), b"x").unwrap();
    let lines = [
        json!({"format": FORMAT, "id": 0, "events": [{"t": 5, "event": "a"}, {"t": 6, "event": "b", "time_s": 9.0}], "word": ["a", "b"], "video": "a.webm", "fps": 10}),
        json!({"format": FORMAT, "id": 1, "events": [{"t": 2, "event": "a"}], "word": ["a"], "frames": {"fps": 4, "files": ["f/0.png", "f/1.png"]}}),
        json!({"format": FORMAT, "id": 2, "events": [{"t": 2, "event": "a"}], "word": ["a"]}),
    ];
    let path = dir.path().join("r.jsonl");
    let text = lines
        .iter()
        .map(Value::to_string)
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&path, text).unwrap();
    let file = RolloutFile::read(&path).unwrap();
    let r = &file.rollouts;
    assert_eq!(
        (r[0].event_time(0), r[0].event_time(1), r[0].event_time(2)),
        (Some(0.5), Some(9.0), None)
    );
    assert_eq!(r[1].event_time(0), Some(0.5));
    assert_eq!(r[2].event_time(0), None);
    assert_eq!(file.resolve("a.webm"), dir.path().join("a.webm"));
    let err = file.check_media().unwrap_err().to_string();
    assert_eq!(
        err,
        format!(
            "{}:2: field \"frames.files[1]\": {} is not a file, expected an existing file",
            path.display(),
            dir.path().join("f/1.png").display()
        )
    );
    let err = file.hidden_returns().unwrap_err().to_string();
    assert!(
        err.starts_with(&format!(
            "{}:1: field \"hidden.return\": missing",
            path.display()
        )),
        "{err}"
    );
}

#[test]
fn the_writer_refuses_what_the_reader_would_and_writes_nothing() {
    let ok = Rollout::new(
        0,
        vec![TimedEvent {
            t: 1,
            event: "a".into(),
            time_s: None,
        }],
    );
    let mut bad = Rollout::new(
        1,
        vec![TimedEvent {
            t: 1,
            event: "a".into(),
            time_s: Some(f64::NAN),
        }],
    );
    let mut out = Vec::new();
    let err = write_jsonl(&[ok.clone(), bad.clone()], &mut out).unwrap_err();
    assert!(matches!(err, WriteError::Invalid { id: 1, .. }), "{err}");
    assert_eq!(
        err.to_string(),
        "rollout 1: field \"events[0].time_s\": is NaN, expected a number >= 0"
    );
    assert!(out.is_empty());
    bad.events[0].time_s = None;
    bad.id = 0;
    let err = write_jsonl(&[ok.clone(), bad], &mut out).unwrap_err();
    assert!(
        err.to_string().starts_with("rollout 0: field \"id\""),
        "{err}"
    );
    assert!(out.is_empty());
    let mut w = ok;
    w.word.push("b".into());
    assert!(write_jsonl(&[w], &mut out).is_err());
    assert!(out.is_empty());
}
