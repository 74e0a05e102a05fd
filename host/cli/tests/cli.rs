//! End-to-end tests of the `tp2p` binary: exit codes, stdout and stderr as insta snapshots.
//!
//! Every command runs inside a fresh temporary directory with relative paths, so snapshots hold
//! no machine-specific paths (a filter replaces the directory should one slip through).

// The paper's values are exact binary fractions, so they are compared exactly.
#![allow(clippy::float_cmp, clippy::unreadable_literal)]

use std::fs;
use std::path::Path;
use std::process::Stdio;

use assert_cmd::Command;
use clap::CommandFactory;
use tempfile::TempDir;
use tp2p_cli::cli::Cli;
use tp2p_monitor::{StepKind, TaskFile};

fn tp2p(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tp2p"));
    c.current_dir(dir)
        .env_remove("RUST_BACKTRACE")
        .env_remove("RUST_LIB_BACKTRACE")
        .env("COLUMNS", "100");
    c
}

/// Runs `tp2p args` in `dir` and returns (exit code, a transcript for a snapshot).
fn run(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = tp2p(dir).args(args).output().unwrap();
    let code = out.status.code().unwrap_or(-1);
    let transcript = format!(
        "$ tp2p {}\nexit: {code}\n--- stdout\n{}--- stderr\n{}",
        args.iter()
            .map(|a| if a.is_empty() || a.contains(' ') {
                format!("'{a}'")
            } else {
                (*a).to_owned()
            })
            .collect::<Vec<_>>()
            .join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (code, transcript)
}

fn regex_escape(s: &str) -> String {
    let mut out = String::new();
    for ch in s.chars() {
        if "\\.+*?()|[]{}^$#&-~".contains(ch) {
            out.push('\\');
        }
        out.push(ch);
    }
    out
}

fn settings(dir: &TempDir) -> insta::Settings {
    let mut s = insta::Settings::clone_current();
    let path = dir.path().display().to_string();
    s.add_filter(&regex_escape(&path), "[TMP]");
    // `tp2p demo` draws an SVG only where graphviz is installed.
    s.add_filter(
        r"(?m)^   picture: .*$",
        "   picture: [task.svg, or how to render task.dot]",
    );
    s.set_prepend_module_to_snapshot(false);
    s
}

/// A temp dir holding `t.wfa`, the paper's Example 2 task.
fn example2() -> TempDir {
    let dir = TempDir::new().unwrap();
    let (code, t) = run(
        dir.path(),
        &[
            "compile",
            "--sequence",
            "pickup_box,open_door",
            "-o",
            "t.wfa",
        ],
    );
    assert_eq!(code, 0, "{t}");
    dir
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn verify_cli() {
    Cli::command().debug_assert();
}

#[test]
fn compile_sequence() {
    let dir = TempDir::new().unwrap();
    let (code, t) = run(
        dir.path(),
        &[
            "compile",
            "--sequence",
            "pickup_box,open_door",
            "-o",
            "t.wfa",
        ],
    );
    assert_eq!(code, 0);
    settings(&dir).bind(|| insta::assert_snapshot!("compile", t));
    let (code, t) = run(
        dir.path(),
        &[
            "compile",
            "--sequence",
            "a,b,a",
            "--progress",
            "2",
            "--stationary",
            "0.5",
            "-o",
            "aba.wfa",
            "--json",
        ],
    );
    assert_eq!(code, 0);
    settings(&dir).bind(|| insta::assert_snapshot!("compile_json", t));
    assert_eq!(files(dir.path()), ["aba.wfa", "t.wfa"]);
}

#[test]
fn inspect_score_dot() {
    let dir = example2();
    let s = settings(&dir);
    for (name, args) in [
        ("inspect", &["inspect", "t.wfa"][..]),
        ("inspect_json", &["inspect", "t.wfa", "--json"]),
        (
            "score",
            &[
                "score",
                "t.wfa",
                "pickup_box",
                "pickup_box",
                "-",
                "open_door",
            ],
        ),
        (
            "score_json",
            &["score", "--json", "t.wfa", "open_door", "eps", "pickup_box"],
        ),
        ("score_empty", &["score", "t.wfa"]),
        // A name outside the vocabulary is off-task by default (the one unknown-event rule).
        (
            "score_unknown",
            &["score", "t.wfa", "pickup_box", "fly", "open_door"],
        ),
        ("dot", &["dot", "t.wfa"]),
        ("demo", &["demo"]),
        ("demo_paper", &["demo", "--paper"]),
    ] {
        let (code, t) = run(dir.path(), args);
        assert_eq!(code, 0, "{t}");
        s.bind(|| insta::assert_snapshot!(name, t));
    }
}

#[test]
fn dot_to_file() {
    let dir = example2();
    let (code, t) = run(dir.path(), &["dot", "t.wfa", "-o", "t.dot"]);
    assert_eq!(code, 0, "{t}");
    let (_, stdout) = run(dir.path(), &["dot", "t.wfa"]);
    let written = fs::read_to_string(dir.path().join("t.dot")).unwrap();
    assert!(stdout.contains(&written), "{stdout}\n{written}");
    assert!(written.contains("q2 [label=\"q2\", shape=doublecircle];"));
}

/// The round trip of the issue: compile → load with the firmware's default `TaskFile` →
/// the paper's Example 2 values (hand-computed: 1.25², 1.25·0.75·1.25).
#[test]
fn round_trip_matches_paper_example2() {
    let dir = example2();
    let bytes = fs::read(dir.path().join("t.wfa")).unwrap();
    let task: TaskFile<'_> = TaskFile::load(&bytes).unwrap();
    assert_eq!(task.vocabulary(), ["pickup_box", "open_door"]);
    assert_eq!(task.wfa().params().progress(), 1.25);
    assert_eq!(task.wfa().params().stationary(), 0.75);
    let pb = task.event("pickup_box").unwrap();
    let od = task.event("open_door").unwrap();
    assert_eq!(task.wfa().score(&[pb, od]).unwrap(), 1.5625);
    let mut m = task.monitor();
    let kinds: Vec<StepKind> = [pb, pb, od]
        .iter()
        .map(|&e| m.step(e).unwrap().kind)
        .collect();
    assert_eq!(
        kinds,
        [StepKind::Advanced, StepKind::Deviated, StepKind::Advanced]
    );
    assert_eq!(m.score(), 1.171875);
    assert_eq!((m.progress(), m.len()), (2, 2));
    assert!(m.is_done());

    // The CLI's own score agrees.
    let out = tp2p(dir.path())
        .args([
            "score",
            "--json",
            "t.wfa",
            "pickup_box",
            "pickup_box",
            "open_door",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["score"], 1.171875);
    assert_eq!(v["progress"], 2);
    assert_eq!(v["n"], 2);
    assert_eq!(v["done"], true);
    assert_eq!(v["deviations"], 1);
    assert_eq!(v["max_score"], 1.5625);
    assert_eq!(v["steps"][1]["kind"], "deviated");
}

/// Bad input gives a message and exit 2; runtime failures (features not wired) exit 1.
#[test]
#[allow(clippy::too_many_lines)] // one line per case
fn bad_input_table() {
    let dir = example2();
    let d = dir.path();
    let good = fs::read(d.join("t.wfa")).unwrap();
    fs::write(d.join("bad_magic.wfa"), b"NOPE\x01\x00\x00").unwrap();
    fs::write(d.join("truncated.wfa"), &good[..good.len() - 5]).unwrap();
    fs::write(d.join("short.wfa"), b"TP").unwrap();
    let mut trailing = good.clone();
    trailing.push(0);
    fs::write(d.join("trailing.wfa"), &trailing).unwrap();
    let mut v2 = good.clone();
    v2[4] = 2; // version varint
    fs::write(d.join("version2.wfa"), &v2).unwrap();
    fs::write(d.join("prefs.jsonl"), "{}\n").unwrap();

    let cases: &[(&[&str], i32)] = &[
        (&["inspect", "missing.wfa"], 2),
        (&["inspect", "."], 2),
        (&["inspect", "bad_magic.wfa"], 2),
        (&["inspect", "truncated.wfa"], 2),
        (&["inspect", "short.wfa"], 2),
        (&["inspect", "trailing.wfa"], 2),
        (&["inspect", "version2.wfa"], 2),
        (&["score", "bad_magic.wfa", "pickup_box"], 2),
        (&["dot", "truncated.wfa"], 2),
        (
            &["score", "t.wfa", "pickup_box", "fly", "--unknown", "error"],
            2,
        ),
        (&["score", "t.wfa", "pickup_box", "--unknown", "offtask"], 2),
        (
            &[
                "compile",
                "--sequence",
                "a",
                "--progress",
                "1",
                "-o",
                "x.wfa",
            ],
            2,
        ),
        (
            &[
                "compile",
                "--sequence",
                "a",
                "--progress",
                "nan",
                "-o",
                "x.wfa",
            ],
            2,
        ),
        (
            &[
                "compile",
                "--sequence",
                "a",
                "--stationary",
                "1",
                "-o",
                "x.wfa",
            ],
            2,
        ),
        (
            &[
                "compile",
                "--sequence",
                "a",
                "--stationary",
                "0",
                "-o",
                "x.wfa",
            ],
            2,
        ),
        (
            &[
                "compile",
                "--sequence",
                "a",
                "--stationary",
                "-0.5",
                "-o",
                "x.wfa",
            ],
            2,
        ),
        (&["compile", "--sequence", "", "-o", "x.wfa"], 2),
        (&["compile", "--sequence", "a,,b", "-o", "x.wfa"], 2),
        (&["compile", "prefs.jsonl", "-o", "prefs.jsonl"], 2),
        (&["dot", "t.wfa", "-o", "t.wfa"], 2),
        (&["compile", "--sequence", "a", "--bogus", "-o", "x.wfa"], 2),
        (&["compile", "--sequence", "a"], 2),
        (
            &["compile", "prefs.jsonl", "--sequence", "a", "-o", "x.wfa"],
            2,
        ),
        (
            &[
                "compile",
                "--sequence",
                "a",
                "--progress",
                "fast",
                "-o",
                "x.wfa",
            ],
            2,
        ),
        (&["score"], 2),
        (&["frobnicate"], 2),
        (&["infer", "prefs.jsonl"], 2),
        (&["compile", "prefs.jsonl", "-o", "x.wfa"], 2),
        (
            &["compile", "--sequence", "a", "-o", "no_such_dir/x.wfa"],
            1,
        ),
    ];
    let mut table = String::new();
    for (args, want) in cases {
        let (code, t) = run(d, args);
        assert_eq!(code, *want, "{t}");
        let stderr = t.split("--- stderr\n").nth(1).unwrap();
        assert!(stderr.starts_with("error"), "{t}");
        assert!(
            !stderr.contains("panicked") && !stderr.contains("Error {"),
            "{t}"
        );
        table.push_str(&t);
        table.push('\n');
    }
    settings(&dir).bind(|| insta::assert_snapshot!("bad_input", table));
    // No failed compile left anything behind, and the input and task are untouched.
    assert_eq!(
        files(d),
        [
            "bad_magic.wfa",
            "prefs.jsonl",
            "short.wfa",
            "t.wfa",
            "trailing.wfa",
            "truncated.wfa",
            "version2.wfa"
        ]
    );
    assert_eq!(fs::read(d.join("t.wfa")).unwrap(), good);
    assert_eq!(fs::read_to_string(d.join("prefs.jsonl")).unwrap(), "{}\n");
}

/// A missing input names the file and prints the OS error once (issue 21: it was printed twice).
#[test]
fn infer_missing_file_says_the_cause_once() {
    let dir = TempDir::new().unwrap();
    let (code, t) = run(dir.path(), &["infer", "missing.jsonl"]);
    assert_eq!(code, 2, "{t}");
    assert_eq!(t.matches("No such file or directory").count(), 1, "{t}");
    settings(&dir).bind(|| insta::assert_snapshot!("infer_missing", t));
}

#[test]
fn failing_compile_keeps_existing_output() {
    let dir = TempDir::new().unwrap();
    let d = dir.path();
    fs::write(d.join("out.wfa"), "old").unwrap();
    let (code, _) = run(
        d,
        &[
            "compile",
            "--sequence",
            "a,b",
            "--stationary",
            "2",
            "-o",
            "out.wfa",
        ],
    );
    assert_eq!(code, 2);
    assert_eq!(fs::read_to_string(d.join("out.wfa")).unwrap(), "old");
    // A failure at the rename (the output is a directory) removes the temporary file.
    fs::create_dir(d.join("taken")).unwrap();
    let (code, t) = run(d, &["compile", "--sequence", "a,b", "-o", "taken"]);
    assert_eq!(code, 1, "{t}");
    assert!(t.contains("error: cannot write taken"), "{t}");
    assert_eq!(files(d), ["out.wfa", "taken"]);
    assert!(files(&d.join("taken")).is_empty());
    // A successful compile replaces it.
    let (code, _) = run(d, &["compile", "--sequence", "a,b", "-o", "out.wfa"]);
    assert_eq!(code, 0);
    assert_eq!(&fs::read(d.join("out.wfa")).unwrap()[..4], b"TP2P");
}

#[test]
fn warns_past_firmware_capacity() {
    let dir = TempDir::new().unwrap();
    let seq: Vec<String> = (0..65).map(|i| format!("e{i}")).collect();
    let seq = seq.join(",");
    let (code, t) = run(
        dir.path(),
        &["compile", "--sequence", &seq, "-o", "big.wfa"],
    );
    assert_eq!(code, 0, "{t}");
    let stderr = t.split("--- stderr\n").nth(1).unwrap();
    assert_eq!(
        stderr,
        "warning: the task has 65 events and a sigma_max of length 65; firmware monitors with \
         the default capacity (64) will refuse it\n"
    );
    let bytes = fs::read(dir.path().join("big.wfa")).unwrap();
    assert!(
        TaskFile::<
            '_,
            { tp2p_monitor::format::DEFAULT_CAPACITY },
            { tp2p_monitor::format::DEFAULT_CAPACITY },
        >::load(&bytes)
        .is_err()
    );
    let (code, t) = run(dir.path(), &["inspect", "big.wfa", "--json"]);
    assert_eq!(code, 0);
    assert!(t.contains("\"fits_default_capacity\": false"), "{t}");
}

#[test]
fn closed_stdout_is_success() {
    let dir = example2();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_tp2p"))
        .current_dir(dir.path())
        .args(["demo", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn help_and_version() {
    let dir = TempDir::new().unwrap();
    let (code, t) = run(dir.path(), &["--help"]);
    assert_eq!(code, 0);
    for cmd in [
        "infer", "compile", "inspect", "score", "dot", "plan", "demo",
    ] {
        assert!(t.contains(cmd), "{t}");
    }
    let (code, t) = run(dir.path(), &["compile", "--help"]);
    assert_eq!(code, 0);
    for flag in [
        "--sequence",
        "--progress",
        "--stationary",
        "--method",
        "--alpha",
        "--json",
    ] {
        assert!(t.contains(flag), "{t}");
    }
    let (code, _) = run(dir.path(), &["--version"]);
    assert_eq!(code, 0);
}
