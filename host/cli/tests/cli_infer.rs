//! `tp2p infer` and `tp2p compile PREFS`: datasets in, ranking and task files out.

#![allow(clippy::float_cmp)] // the paper's values are exact binary fractions

use std::fs;
use std::path::{Path, PathBuf};

use assert_cmd::Command;
use tempfile::TempDir;
use tp2p_monitor::{Event, TaskFile};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/data")
        .join(name)
}

fn tp2p(args: &[&str], dir: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tp2p"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn json(args: &[&str]) -> serde_json::Value {
    let dir = TempDir::new().unwrap();
    let (code, out, err) = tp2p(args, dir.path());
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

const WAREHOUSE_TOP: &str = "pickup_key open_door close_door drop_key pickup_box";

#[test]
fn infer_warehouse_table() {
    let dir = TempDir::new().unwrap();
    let prefs = data("warehouse_prefs.jsonl");
    let (code, out, err) = tp2p(
        &["infer", prefs.to_str().unwrap(), "--top", "3"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let out = out.replace(prefs.to_str().unwrap(), "warehouse_prefs.jsonl");
    insta::assert_snapshot!("infer_warehouse", out);
}

#[test]
fn infer_json_is_complete_and_honest() {
    let prefs = data("warehouse_prefs.jsonl");
    let v = json(&["infer", "--json", prefs.to_str().unwrap()]);
    let sigma: Vec<&str> = v["sigma_max"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert_eq!(sigma.join(" "), WAREHOUSE_TOP);
    assert_eq!(v["n_judgments"], 26);
    assert_eq!(v["n_ties"], 2);
    assert_eq!(v["words"].as_array().unwrap().len(), 13);
    let p = v["summary"]["top"]["p_best"].as_f64().unwrap();
    assert!(p > 0.0 && p < 1.0, "{p}");
    assert_eq!(v["identifiability"]["mle_exists"], false);
    // Scores are centred.
    let scores = v["fit"]["scores"].as_array().unwrap();
    let sum: f64 = scores.iter().map(|s| s.as_f64().unwrap()).sum();
    assert!(sum.abs() < 1e-9);
    let warnings = v["warnings"].as_array().unwrap();
    // Each warning is tagged with a stable kind beside its message.
    assert!(
        warnings.iter().any(|w| w["kind"] == "no-mle"
            && w["message"]
                .as_str()
                .unwrap()
                .contains("no finite maximum-likelihood estimate")),
        "{warnings:?}"
    );
}

/// `--method MAP` is `map`, as in Python (`tp2p.infer(..., method="MAP")`); `opt` is its alias.
#[test]
fn method_names_ignore_case() {
    let prefs = data("warehouse_prefs.jsonl");
    let p = prefs.to_str().unwrap();
    let map = json(&["infer", "--json", p, "--method", "map"]);
    for name in ["MAP", "Map", "opt", "OPT"] {
        assert_eq!(
            json(&["infer", "--json", p, "--method", name]),
            map,
            "{name}"
        );
    }
}

#[test]
fn csv_and_jsonl_give_the_same_ranking() {
    let a = json(&[
        "infer",
        "--json",
        data("warehouse_prefs.jsonl").to_str().unwrap(),
    ]);
    let b = json(&[
        "infer",
        "--json",
        data("warehouse_prefs.csv").to_str().unwrap(),
    ]);
    assert_eq!(a["fit"]["scores"], b["fit"]["scores"]);
    assert_eq!(a["sigma_max"], b["sigma_max"]);
}

#[test]
fn mm_and_map_agree_on_the_top_word() {
    let prefs = data("warehouse_prefs.jsonl");
    let mm = json(&["infer", "--json", "--method", "mm", prefs.to_str().unwrap()]);
    assert_eq!(mm["fit"]["method"], "mm");
    assert_eq!(
        mm["sigma_max"],
        json(&["infer", "--json", prefs.to_str().unwrap()])["sigma_max"]
    );
}

#[test]
fn bad_datasets_and_parameters() {
    let dir = TempDir::new().unwrap();
    let d = dir.path();
    fs::write(
        d.join("undefeated.jsonl"),
        "{\"preferred\": [\"a\"], \"rejected\": [\"b\"]}\n{\"preferred\": [\"a\"], \"rejected\": [\"c\"]}\n",
    )
    .unwrap();
    fs::write(
        d.join("bad_line.jsonl"),
        "{\"preferred\": [\"a\"], \"rejected\": [\"b\"]}\n{\"preferred\": [\"a\"], \"rejected\": 3}\n",
    )
    .unwrap();
    fs::write(
        d.join("empty_wins.jsonl"),
        "{\"preferred\": [], \"rejected\": [\"crash\"]}\n{\"preferred\": [], \"rejected\": [\"crash\", \"burn\"]}\n",
    )
    .unwrap();
    let cases: &[(&[&str], i32, &str)] = &[
        (
            &["infer", "undefeated.jsonl", "--alpha", "0"],
            2,
            "error: undefeated.jsonl: the maximum-likelihood estimate does not exist (alpha = 0): items never losing: [#0 (a)]",
        ),
        (&["infer", "bad_line.jsonl"], 2, "error: bad_line.jsonl:2:"),
        (&["infer", "undefeated.jsonl", "--alpha", "-1"], 2, "alpha"),
        (&["infer", "undefeated.jsonl", "--alpha", "nan"], 2, "alpha"),
        (&["infer", "missing.jsonl"], 2, "missing.jsonl"),
        (
            &["compile", "empty_wins.jsonl", "-o", "x.wfa"],
            2,
            "error: empty_wins.jsonl: the top-ranked behaviour is the empty word",
        ),
        (
            &["compile", "undefeated.jsonl", "--alpha", "0", "-o", "x.wfa"],
            2,
            "does not exist",
        ),
    ];
    for (args, want, msg) in cases {
        let (code, out, err) = tp2p(args, d);
        assert_eq!(code, *want, "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(out.is_empty(), "{args:?}: {out}");
    }
    assert!(!d.join("x.wfa").exists(), "a failed compile wrote a file");

    // --skip-invalid reports the skipped line and goes on.
    let (code, out, err) = tp2p(&["infer", "bad_line.jsonl", "--skip-invalid"], d);
    assert_eq!(code, 0, "{err}");
    assert!(err.starts_with("skipped bad_line.jsonl:2:"), "{err}");
    assert!(out.contains("1 invalid line(s) were skipped"), "{out}");
}

#[test]
fn compile_prefs_round_trip_through_the_monitor() {
    let dir = TempDir::new().unwrap();
    let prefs = data("warehouse_prefs.jsonl");
    let (code, out, err) = tp2p(
        &["compile", prefs.to_str().unwrap(), "-o", "warehouse.wfa"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("wrote warehouse.wfa"), "{out}");
    assert!(
        err.contains(&format!(
            "sigma_max from {}: {WAREHOUSE_TOP}",
            prefs.display()
        )),
        "{err}"
    );
    let bytes = fs::read(dir.path().join("warehouse.wfa")).unwrap();
    // Firmware capacity: the default TaskFile loads it.
    let task: TaskFile = TaskFile::load(&bytes).unwrap();
    let names: Vec<&str> = task
        .wfa()
        .sigma_max()
        .iter()
        .map(|&e| task.name(e).unwrap())
        .collect();
    assert_eq!(names.join(" "), WAREHOUSE_TOP);
    // Off-task events of the dataset are in the vocabulary, so the monitor can name them.
    for distractor in ["pickup_ball", "toggle_door", "drop_box"] {
        assert!(task.event(distractor).is_some(), "{distractor}");
    }
    let mut m = task.monitor();
    let ev = |n: &str| task.event(n).unwrap();
    m.run(&[ev("pickup_key"), ev("pickup_ball"), ev("open_door")])
        .unwrap();
    assert_eq!(m.progress(), 2);
    assert_eq!(m.score(), 1.25 * 0.75 * 1.25);
    assert!(m.step(Event::new(task.wfa().n_events())).is_err());
}

/// The round trip: compile from a dataset → monitor load → the paper's Example 2 values.
#[test]
fn paper_example2_from_preferences() {
    let dir = TempDir::new().unwrap();
    let prefs = data("paper_example2.jsonl");
    let (code, _, err) = tp2p(
        &["compile", prefs.to_str().unwrap(), "-o", "ex2.wfa"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    let bytes = fs::read(dir.path().join("ex2.wfa")).unwrap();
    let task: TaskFile = TaskFile::load(&bytes).unwrap();
    let (b, d) = (
        task.event("pickup_box").unwrap(),
        task.event("open_door").unwrap(),
    );
    assert_eq!(task.wfa().sigma_max(), &[b, d]);
    assert_eq!(task.wfa().score(&[b, d]).unwrap(), 1.5625);
    assert_eq!(task.wfa().score(&[b, b, d]).unwrap(), 1.171875);
    let v = json(&[
        "score",
        "--json",
        dir.path().join("ex2.wfa").to_str().unwrap(),
        "pickup_box",
        "pickup_box",
        "open_door",
    ]);
    assert_eq!(v["score"], 1.171875);
    assert_eq!(v["progress"], 2);
    assert_eq!(v["done"], true);
}

#[test]
fn extra_events_join_the_vocabulary() {
    let dir = TempDir::new().unwrap();
    let d = dir.path();
    let (code, _, err) = tp2p(
        &[
            "compile",
            "--sequence",
            "a,b",
            "--events",
            "c, d,a",
            "-o",
            "t.wfa",
        ],
        d,
    );
    assert_eq!(code, 0, "{err}");
    let v = json(&["inspect", "--json", d.join("t.wfa").to_str().unwrap()]);
    assert_eq!(v["vocabulary"], serde_json::json!(["a", "b", "c", "d"]));
    let v = json(&[
        "score",
        "--json",
        d.join("t.wfa").to_str().unwrap(),
        "a",
        "d",
        "b",
    ]);
    assert_eq!(v["score"], 1.171875);
    let (code, _, err) = tp2p(
        &[
            "compile",
            "--sequence",
            "a",
            "--events",
            "c,,d",
            "-o",
            "u.wfa",
        ],
        d,
    );
    assert_eq!(code, 2);
    assert_eq!(err, "error: event name 2 of the --events list is empty\n");
    assert!(!d.join("u.wfa").exists());
}

/// The crowd case of issue 21 (`host/bt/tests/crowd.rs` generates it): `bt` misses the task,
/// `--model crowd-bt` finds it and reports the backwards annotator.
#[test]
fn infer_crowd_bt_table_and_json() {
    let dir = TempDir::new().unwrap();
    let prefs = data("crowd_prefs.jsonl");
    let path = prefs.to_str().unwrap();
    let (code, out, err) = tp2p(
        &["infer", path, "--model", "crowd-bt", "--top", "3"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    insta::assert_snapshot!("infer_crowd", out.replace(path, "crowd_prefs.jsonl"));
    let bt = json(&["infer", "--json", path]);
    assert_ne!(bt["sigma_max"].as_array().unwrap().len(), 5);
    assert_eq!(bt["model"], "bt");
    assert!(bt["annotators"][0]["reliability"].is_null());
    let v = json(&["infer", "--json", "--model", "crowd-bt", path]);
    assert_eq!(v["model"], "crowd-bt");
    let sigma: Vec<&str> = v["sigma_max"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert_eq!(sigma.join(" "), WAREHOUSE_TOP);
    let annotators = v["annotators"].as_array().unwrap();
    let eta = |name: &str| {
        let a = annotators.iter().find(|a| a["annotator"] == name).unwrap();
        a["reliability"].as_f64().unwrap()
    };
    assert!(
        eta("cy") < eta("ann") && eta("cy") < eta("bob"),
        "{annotators:?}"
    );
    let n: u64 = annotators.iter().map(|a| a["n"].as_u64().unwrap()).sum();
    assert_eq!(n, 117);
    // The model is MAP only: mm is refused with exit code 2 and a message naming both.
    let (code, _, err) = tp2p(
        &["infer", path, "--model", "crowd-bt", "--method", "mm"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("crowd-bt fits by maximum a posteriori (map), not mm"),
        "{err}"
    );
}

/// `--gold`: the annotators' accuracy on an expert's gold questions; with `--gold-min` the
/// backwards annotator is dropped and Bradley–Terry finds the task it missed
/// (`host/bt/tests/crowd.rs` generates `gold_prefs.jsonl`).
#[test]
fn infer_gold_drops_the_backwards_annotator() {
    let dir = TempDir::new().unwrap();
    let (prefs, gold) = (data("gold_prefs.jsonl"), data("crowd_gold.jsonl"));
    let (path, gold) = (prefs.to_str().unwrap(), gold.to_str().unwrap());
    let sigma = |v: &serde_json::Value| {
        let w: Vec<&str> = v["sigma_max"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_str().unwrap())
            .collect();
        w.join(" ")
    };
    let plain = json(&["infer", "--json", path]);
    assert_ne!(sigma(&plain), WAREHOUSE_TOP);
    assert!(plain.get("gold").is_none() && plain["annotators"][0].get("gold").is_none());
    let args = [
        "infer",
        path,
        "--gold",
        gold,
        "--gold-min",
        "0.6",
        "--top",
        "3",
    ];
    let (code, out, err) = tp2p(&args, dir.path());
    assert_eq!(code, 0, "{err}");
    let out = out
        .replace(path, "gold_prefs.jsonl")
        .replace(gold, "crowd_gold.jsonl");
    insta::assert_snapshot!("infer_gold", out);
    let v = json(&[&args[..], &["--json"]].concat());
    assert_eq!(sigma(&v), WAREHOUSE_TOP);
    assert_eq!(v["gold"]["pairs"], 11);
    assert_eq!(v["gold"]["screen"]["policy"], "drop");
    let annotators = v["annotators"].as_array().unwrap();
    let cy = annotators.iter().find(|a| a["annotator"] == "cy").unwrap();
    assert_eq!(cy["gold"]["action"], "dropped");
    assert!(cy["gold"]["accuracy"].as_f64().unwrap() < 0.2, "{cy}");
    // Scored without a screen: every annotator kept, the fit as without --gold.
    let scored = json(&["infer", "--json", path, "--gold", gold]);
    assert_eq!(scored["fit"], plain["fit"]);
    assert!(
        scored["annotators"]
            .as_array()
            .unwrap()
            .iter()
            .all(|a| a["gold"]["action"] == "kept")
    );
}

/// A bad gold file, or a bad `--gold-min`: exit 2 and a message naming the line.
#[test]
fn infer_gold_bad_input() {
    let dir = TempDir::new().unwrap();
    let prefs = data("gold_prefs.jsonl");
    let path = prefs.to_str().unwrap();
    let bad = dir.path().join("g.jsonl");
    fs::write(
        &bad,
        "{\"preferred\":[\"a\"],\"rejected\":[\"b\"]}\n{\"preferred\":[\"a\"]}\n",
    )
    .unwrap();
    let (code, out, err) = tp2p(
        &["infer", path, "--gold", bad.to_str().unwrap()],
        dir.path(),
    );
    assert_eq!((code, out.as_str()), (2, ""), "{err}");
    assert_eq!(
        err.replace(bad.to_str().unwrap(), "g.jsonl"),
        "error: cannot read the gold questions: g.jsonl:2:19: missing field \"rejected\"; a \
         judgment needs \"preferred\" and \"rejected\"\n"
    );
    fs::write(
        &bad,
        "{\"preferred\":[\"a\"],\"rejected\":[\"b\"]}\n{\"preferred\":[\"b\"],\"rejected\":[\"a\"]}\n",
    )
    .unwrap();
    let (code, _, err) = tp2p(
        &["infer", path, "--gold", bad.to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("g.jsonl:2: the gold pair (a) vs (b) was given another answer at line 1"),
        "{err}"
    );
    let (code, _, err) = tp2p(
        &[
            "infer",
            path,
            "--gold",
            bad.to_str().unwrap(),
            "--gold-min",
            "1.5",
        ],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(
        err,
        "error: invalid --gold-min: the minimum gold accuracy must be in [0, 1], found 1.5\n"
    );
}
