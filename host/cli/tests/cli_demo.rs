//! `tp2p demo`: the files it writes are what the other tools read, it works without graphviz,
//! and `--seeds` reports rates.

use std::fs;
use std::path::Path;

use assert_cmd::Command;
use tempfile::TempDir;
use tp2p_monitor::TaskFile;
use tp2p_warehouse::record::read_jsonl;

fn tp2p(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tp2p"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn demo_writes_files_the_other_tools_read() {
    let dir = TempDir::new().unwrap();
    let (code, out, err) = tp2p(dir.path(), &["demo", "--out", "run", "--seed", "3"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "no progress bars without a terminal: {err}");
    assert!(out.contains("15 asked"), "{out}");
    let run = dir.path().join("run");
    let path = run.join("rollouts.jsonl");
    let rollouts = read_jsonl(
        fs::File::open(&path).map(std::io::BufReader::new).unwrap(),
        &path,
    )
    .unwrap();
    assert_eq!(rollouts.len(), 24);
    // The simulated judgments are an ordinary prefs dataset.
    let (code, infer_out, err) = tp2p(&run, &["infer", "prefs.jsonl", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&infer_out).unwrap();
    let bytes = fs::read(run.join("task.wfa")).unwrap();
    let task: TaskFile = TaskFile::load(&bytes).unwrap();
    let sigma: Vec<&str> = task
        .wfa()
        .sigma_max()
        .iter()
        .map(|&e| task.name(e).unwrap())
        .collect();
    let inferred: Vec<&str> = v["sigma_max"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert_eq!(sigma, inferred);
    assert!(run.join("task.dot").exists());
}

#[test]
fn demo_without_graphviz_writes_the_dot_and_says_so() {
    let dir = TempDir::new().unwrap();
    let empty = TempDir::new().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_tp2p"))
        .current_dir(dir.path())
        .env("PATH", empty.path())
        .args(["demo", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["files"]["svg"].is_null());
    assert!(
        v["svg_note"]
            .as_str()
            .unwrap()
            .starts_with("graphviz is not installed"),
        "{v}"
    );
    assert!(dir.path().join("tp2p-demo/task.dot").exists());
    assert!(!dir.path().join("tp2p-demo/task.svg").exists());
}

#[test]
fn demo_seeds_reports_rates() {
    let dir = TempDir::new().unwrap();
    let (code, out, err) = tp2p(dir.path(), &["demo", "--seeds", "5", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["runs"], 5);
    assert!(v["correct"].as_u64().unwrap() <= 5);
    assert!(
        !dir.path().join("tp2p-demo").exists(),
        "--seeds writes no files"
    );
    let (code, _, err) = tp2p(dir.path(), &["demo", "--out", "/dev/null/x"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.starts_with("error: cannot write /dev/null/x"), "{err}");
}
