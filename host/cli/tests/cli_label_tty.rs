//! `--tty` under a real terminal (tmux): the side-by-side replay is drawn, keys answer, undo
//! retracts, q quits, and the answer file has exactly those lines.
//!
//! Needs tmux; without it the test says so and passes, unless `TP2P_REQUIRE_TMUX` is set
//! (`.ci/run` sets it after installing tmux).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_tp2p");

fn tmux(args: &[&str]) -> String {
    let o = Command::new("tmux").args(args).output().expect("tmux runs");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn screen(name: &str) -> String {
    tmux(&["capture-pane", "-p", "-t", name])
}

fn wait_for(name: &str, what: &str) -> String {
    let t0 = Instant::now();
    loop {
        let s = screen(name);
        if s.contains(what) {
            return s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no {what:?} on screen:\n{s}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn the_terminal_ui_answers_undoes_and_quits() {
    if Command::new("tmux").arg("-V").output().is_err() {
        assert!(
            std::env::var_os("TP2P_REQUIRE_TMUX").is_none(),
            "tmux is required"
        );
        eprintln!("tmux not installed: skipping the terminal test");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("prefs.jsonl");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/label/rollouts.jsonl");
    let name = format!("tp2p-label-test-{}", std::process::id());
    let cmd = format!(
        "{BIN} label {} --out {} --tty --strategy random --budget 5 --annotator tty-test; sleep 30",
        fixture.display(),
        out.display()
    );
    tmux(&[
        "new-session",
        "-d",
        "-s",
        &name,
        "-x",
        "150",
        "-y",
        "45",
        &cmd,
    ]);
    let s = wait_for(&name, "question 1 of 5");
    assert!(
        s.contains("LEFT  q1:r") && s.contains("RIGHT r") && s.contains("###########"),
        "{s}"
    );
    tmux(&["send-keys", "-t", &name, "Left"]);
    wait_for(&name, "question 2 of 5");
    tmux(&["send-keys", "-t", &name, "Down"]);
    wait_for(&name, "question 3 of 5");
    tmux(&["send-keys", "-t", &name, "u"]);
    wait_for(&name, "last answer withdrawn");
    tmux(&["send-keys", "-t", &name, "Right"]);
    wait_for(&name, "question 3 of 5");
    tmux(&["send-keys", "-t", &name, "q"]);
    let s = wait_for(&name, "answers, 0 skipped, of 5");
    tmux(&["kill-session", "-t", &name]);
    let got = lines(&out);
    assert_eq!(got.len(), 4, "{got:?}\n{s}");
    assert!(
        got.iter()
            .all(|l| l.get("retract").is_some() || l["annotator"] == "tty-test")
    );
    assert_eq!(got[1]["tie"], true);
    assert_eq!(got[2]["retract"], got[1]["id"]);
    // The re-asked question shows the same two rollouts as the withdrawn one.
    let pair = |v: &serde_json::Value| {
        v["id"]
            .as_str()
            .unwrap()
            .split(':')
            .nth(1)
            .unwrap()
            .to_owned()
    };
    assert_eq!(pair(&got[3]), pair(&got[1]));
}
