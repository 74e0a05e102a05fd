//! `tp2p plan SYSTEM.json --wfa TASK.wfa`: the example system, unreachable tasks, the soft
//! objective, JSON output and file errors, as insta snapshots; and `--warehouse`.

#![allow(clippy::float_cmp, clippy::cast_precision_loss)] // integer-valued rewards compare exactly

use std::fs;
use std::path::Path;

use assert_cmd::Command;
use tempfile::TempDir;

const SYSTEM: &str = include_str!("../../../examples/data/warehouse_system.json");

fn run(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tp2p"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    let code = out.status.code().unwrap_or(-1);
    let t = format!(
        "$ tp2p {}\nexit: {code}\n--- stdout\n{}--- stderr\n{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (code, t)
}

/// A temp dir with the example system and two tasks: the warehouse task and one that is
/// impossible in it (the box is behind the door the key opens).
fn setup() -> TempDir {
    let dir = TempDir::new().unwrap();
    fs::write(dir.path().join("system.json"), SYSTEM).unwrap();
    for (seq, out) in [
        (
            "pickup_key,open_door,close_door,drop_key,pickup_box",
            "task.wfa",
        ),
        ("pickup_box,pickup_key", "backwards.wfa"),
    ] {
        let (code, t) = run(dir.path(), &["compile", "--sequence", seq, "-o", out]);
        assert_eq!(code, 0, "{t}");
    }
    dir
}

fn snapshot(name: &str, t: &str) {
    let mut s = insta::Settings::clone_current();
    s.set_prepend_module_to_snapshot(false);
    s.bind(|| insta::assert_snapshot!(name, t));
}

#[test]
fn plans_the_example_system() {
    let dir = setup();
    let (code, t) = run(dir.path(), &["plan", "system.json", "--wfa", "task.wfa"]);
    assert_eq!(code, 0);
    snapshot("plan_example", &t);
    let (code, t) = run(
        dir.path(),
        &["plan", "system.json", "--wfa", "task.wfa", "--json"],
    );
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(
        t.split("--- stdout\n")
            .nth(1)
            .unwrap()
            .split("--- stderr")
            .next()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(v["status"], "found");
    assert_eq!(v["exact"], true);
    assert_eq!(v["total_reward"], -9.0);
    assert_eq!(v["steps"].as_array().unwrap().len(), 6);
    assert_eq!(v["states"].as_array().unwrap().len(), 7);
    snapshot("plan_example_json", &t);
}

#[test]
fn unreachable_task_is_a_clear_answer() {
    let dir = setup();
    let (code, t) = run(
        dir.path(),
        &["plan", "system.json", "--wfa", "backwards.wfa"],
    );
    assert_eq!(code, 1);
    snapshot("plan_unreachable", &t);
    let (code, t) = run(
        dir.path(),
        &[
            "plan",
            "system.json",
            "--wfa",
            "backwards.wfa",
            "--objective",
            "soft",
        ],
    );
    assert_eq!(code, 0);
    snapshot("plan_soft", &t);
}

#[test]
fn budget_and_step_cost_errors() {
    let dir = setup();
    let (code, t) = run(
        dir.path(),
        &[
            "plan",
            "system.json",
            "--wfa",
            "task.wfa",
            "--max-expanded",
            "3",
        ],
    );
    assert_eq!(code, 1, "{t}");
    assert!(t.contains("budget 3"), "{t}");
    let (code, t) = run(
        dir.path(),
        &[
            "plan",
            "system.json",
            "--wfa",
            "task.wfa",
            "--step-cost",
            "-2",
        ],
    );
    assert_eq!(code, 2, "{t}");
    assert!(t.contains("reward -1 > step cost -2"), "{t}");
    // A larger step cost weighs time against reward, the plan here is the same.
    let (code, t) = run(
        dir.path(),
        &[
            "plan",
            "system.json",
            "--wfa",
            "task.wfa",
            "--step-cost",
            "1",
        ],
    );
    assert_eq!(code, 0, "{t}");
    assert!(t.contains("6 steps, total reward -9"), "{t}");
}

#[test]
fn bad_system_files_exit_2_naming_the_field() {
    let dir = setup();
    let bad = [
        ("missing.json", None),
        (
            "syntax.json",
            Some("{\"states\": [\"a\"],\n \"initial\": \"a\",\n \"edges\": [}\n"),
        ),
        (
            "field.json",
            Some(
                "{\"states\": [\"a\"], \"initial\": \"a\", \"edges\": [{\"from\": \"a\", \"to\": \"a\"}]}",
            ),
        ),
        (
            "state.json",
            Some(
                "{\"states\": [\"a\"], \"initial\": \"a\", \"edges\": [{\"from\": \"a\", \"action\": \"go\", \"to\": \"b\"}]}",
            ),
        ),
    ];
    let mut all = String::new();
    for (name, text) in bad {
        if let Some(text) = text {
            fs::write(dir.path().join(name), text).unwrap();
        }
        let (code, t) = run(dir.path(), &["plan", name, "--wfa", "task.wfa"]);
        assert_eq!(code, 2, "{t}");
        all.push_str(&t);
    }
    let (code, t) = run(dir.path(), &["plan", "system.json", "--wfa", "system.json"]);
    assert_eq!(code, 2, "{t}");
    all.push_str(&t);
    snapshot("plan_bad_input", &all);
}

#[test]
fn plans_on_the_built_in_warehouse() {
    let dir = setup();
    let (code, t) = run(
        dir.path(),
        &[
            "plan",
            "--warehouse",
            "fixed",
            "--wfa",
            "task.wfa",
            "--json",
        ],
    );
    assert_eq!(code, 0, "{t}");
    let json = t
        .split("--- stdout\n")
        .nth(1)
        .unwrap()
        .split("--- stderr")
        .next()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(json).unwrap();
    assert_eq!(v["exact"], true);
    let events: Vec<&str> = v["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["event"].as_str())
        .collect();
    assert_eq!(
        events,
        [
            "pickup_key",
            "open_door",
            "close_door",
            "drop_key",
            "pickup_box"
        ]
    );
    // Shortest: every step costs 1.
    assert_eq!(
        v["total_reward"].as_f64().unwrap(),
        -(v["steps"].as_array().unwrap().len() as f64)
    );
    let (code, t) = run(
        dir.path(),
        &["plan", "--warehouse", "7", "--wfa", "backwards.wfa"],
    );
    assert_eq!(code, 1, "{t}");
    assert!(t.contains("unreachable"), "{t}");
    let (code, t) = run(
        dir.path(),
        &[
            "plan",
            "system.json",
            "--warehouse",
            "7",
            "--wfa",
            "task.wfa",
        ],
    );
    assert_eq!(code, 2, "{t}");
}
