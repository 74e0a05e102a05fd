//! `tp2p label`: bad rollout files, simulated sessions and resume, and a kill -9
//! loop against the page server (nothing acknowledged is lost or duplicated).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tp2p_prefs::{Dataset, Format, ReadOptions};

const BIN: &str = env!("CARGO_BIN_EXE_tp2p");

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/label/rollouts.jsonl")
}

fn label(args: &[&str]) -> std::process::Output {
    Command::new(BIN).arg("label").args(args).output().unwrap()
}

#[test]
fn bad_rollout_files_name_file_and_line_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(fixture()).unwrap();
    let first: Vec<&str> = good.lines().take(3).collect();
    let edit = |line: &str, from: &str, to: &str| line.replacen(from, to, 1);
    let cases: Vec<(String, &str)> = vec![
        (
            format!("{}\n{{not json\n", first[0]),
            ":2: field \".\": not JSON (key must be a string",
        ),
        (
            format!(
                "{}\n{}\n",
                first[0],
                edit(first[1], "tp2p-rollout/2", "tp2p-rollout/9")
            ),
            ":2: field \"format\": is \"tp2p-rollout/9\", expected \"tp2p-rollout/2\"",
        ),
        (
            format!(
                "{}\n{}\n",
                first[0],
                edit(first[1], "\"id\":1,", "\"id\":0,")
            ),
            ":2: field \"id\": 0 is also the id of line 1",
        ),
        (
            format!(
                "{}\n{}\n",
                first[0],
                edit(first[1], "\"id\":1,", "\"id\":1,\"video\":\"nope.mp4\",")
            ),
            "is not a file",
        ),
        (
            format!(
                "{}\n{}\n",
                first[0],
                edit(
                    first[1],
                    "\"word\":[\"pickup_key\"",
                    "\"word\":[\"drop_key\""
                )
            ),
            ":2: field \"word\": is [\"drop_key\"",
        ),
        (
            format!("{}\n", first[0]),
            "1 distinct word(s) among the rollouts",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{i}.jsonl"));
        std::fs::write(&path, text).unwrap();
        let out = dir.path().join(format!("prefs{i}.jsonl"));
        let o = label(&[
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--simulate",
            "oracle",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        assert!(err.contains(want), "case {i}: {err}");
        assert!(err.contains(&format!("bad{i}.jsonl")), "case {i}: {err}");
        assert!(!out.exists(), "case {i}: wrote {}", out.display());
    }
}

#[test]
fn a_missing_rollouts_file_and_a_bad_stop_at_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("prefs.jsonl");
    let o = label(&[
        dir.path().join("none.jsonl").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--simulate",
        "oracle",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("none.jsonl"), "{err}");
    let o = label(&[
        fixture().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--simulate",
        "oracle",
        "--stop-at",
        "0",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--stop-at must be in (0, 1]"), "{err}");
    assert!(!out.exists());
}

fn read_dataset(path: &Path) -> Dataset {
    Dataset::read_path(
        path,
        &ReadOptions {
            format: Some(Format::Jsonl),
            skip_invalid: false,
        },
    )
    .unwrap()
}

#[test]
fn a_simulated_session_resumes_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("prefs.jsonl");
    let (fx, o) = (fixture(), out.to_str().unwrap().to_owned());
    let run = |budget: &str| {
        label(&[
            fx.to_str().unwrap(),
            "--out",
            &o,
            "--simulate",
            "mistake",
            "--strategy",
            "random",
            "--budget",
            budget,
        ])
    };
    assert!(run("4").status.success());
    let first = std::fs::read_to_string(&out).unwrap();
    assert_eq!(first.lines().count(), 4);
    let o2 = run("9");
    assert!(
        o2.status.success(),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    assert!(String::from_utf8_lossy(&o2.stderr).contains("resuming"));
    let all = std::fs::read_to_string(&out).unwrap();
    // The first four lines are untouched; ids continue and never repeat.
    assert!(all.starts_with(&first));
    let d = read_dataset(&out);
    let ids: Vec<String> = d
        .judgments()
        .iter()
        .map(|j| j.id.clone().unwrap())
        .collect();
    assert_eq!(ids.len(), 9);
    for (k, id) in ids.iter().enumerate() {
        assert!(id.starts_with(&format!("q{}:r", k + 1)), "{ids:?}");
    }
    // A prefs file from other rollouts is refused on resume (exit 2), and left alone, torn
    // tail included.
    let foreign = "{\"preferred\":[\"x\"],\"rejected\":[]}\n{\"pre";
    std::fs::write(&out, foreign).unwrap();
    let o3 = run("9");
    assert_eq!(o3.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o3.stderr)
            .contains("prefs.jsonl:1: an answer about a word none of the rollouts shows")
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), foreign);
}

#[test]
fn a_v1_file_is_labelled_as_its_v2_form() {
    let dir = tempfile::tempdir().unwrap();
    let v1 = fixture().with_file_name("rollouts_v1.jsonl");
    let answers = |rollouts: &Path, name: &str| {
        let out = dir.path().join(name);
        let o = label(&[
            rollouts.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--simulate",
            "noisy",
            "--budget",
            "12",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(out).unwrap()
    };
    let (a, b) = (answers(&fixture(), "v2.jsonl"), answers(&v1, "v1.jsonl"));
    assert_eq!(a.lines().count(), 12);
    assert_eq!(a, b);
}

/// One HTTP/1.1 request to the labelling server; `None` if the connection failed or broke.
fn http(port: u16, method: &str, path: &str, token: &str, body: &str) -> Option<(u16, String)> {
    http_with(port, method, path, token, body, "")
}

fn http_with(
    port: u16,
    method: &str,
    path: &str,
    token: &str,
    body: &str,
    extra: &str,
) -> Option<(u16, String)> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\nX-Token: {token}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n{extra}\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).ok()?;
    let mut reply = String::new();
    s.read_to_string(&mut reply).ok()?;
    let (head, body) = reply.split_once("\r\n\r\n")?;
    let code = head.split_whitespace().nth(1)?.parse().ok()?;
    Some((code, body.to_owned()))
}

struct Labeller {
    child: Child,
    port: u16,
    token: String,
    stderr: PathBuf,
}

fn start(rollouts: &Path, out: &Path, dir: &Path, k: usize) -> Labeller {
    start_with(rollouts, out, dir, k, "infogain")
}

fn start_with(rollouts: &Path, out: &Path, dir: &Path, k: usize, strategy: &str) -> Labeller {
    let (so, se) = (
        dir.join(format!("stdout{k}")),
        dir.join(format!("stderr{k}")),
    );
    let mut l = Labeller {
        child: Command::new(BIN)
            .args([
                "label",
                rollouts.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--budget",
                "25",
                "--strategy",
                strategy,
            ])
            .stdout(std::fs::File::create(&so).unwrap())
            .stderr(std::fs::File::create(&se).unwrap())
            .stdin(Stdio::null())
            .spawn()
            .unwrap(),
        port: 0,
        token: String::new(),
        stderr: se,
    };
    let t0 = Instant::now();
    loop {
        let text = std::fs::read_to_string(&so).unwrap_or_default();
        if let Some(url) = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("label at http://127.0.0.1:"))
        {
            let (port, token) = url.split_once("/?token=").unwrap();
            l.port = port.parse().unwrap();
            token.clone_into(&mut l.token);
            return l;
        }
        if t0.elapsed() > Duration::from_secs(20) {
            let _ = l.child.kill();
            let _ = l.child.wait();
            panic!("no URL printed");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn kill_9_at_random_moments_loses_nothing_acknowledged() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("prefs.jsonl");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut acknowledged: Vec<String> = Vec::new();
    let mut torn_reported = 0;
    let mut torn_made = 0;
    for round in 0..40 {
        let mut l = start(&fixture(), &out, dir.path(), round);
        let client = format!("c{round}");
        let answers_this_round = rng.random_range(0..4);
        let mut done = false;
        for a in 0..=answers_this_round {
            let Some((200, body)) = http(
                l.port,
                "GET",
                &format!("/api/questions?client={client}"),
                &l.token,
                "",
            ) else {
                panic!("questions failed");
            };
            let v: serde_json::Value = serde_json::from_str(&body).unwrap();
            let Some(q) = v["questions"].get(0) else {
                done = true;
                break;
            };
            let id = format!("q{}:r{}-r{}", q["q"], q["left"], q["right"]);
            let verdict = ["left", "right", "equal"][rng.random_range(0..3)];
            let body = format!(
                r#"{{"client":"{client}","annotator":"k9","lease":{},"verdict":"{verdict}","time_s":0.1}}"#,
                q["lease"]
            );
            if a == answers_this_round {
                // The last request races the kill: it may or may not be acknowledged.
                let (port, token) = (l.port, l.token.clone());
                let t =
                    std::thread::spawn(move || http(port, "POST", "/api/answer", &token, &body));
                std::thread::sleep(Duration::from_micros(rng.random_range(0..3000)));
                l.child.kill().unwrap();
                if let Some((200, _)) = t.join().unwrap() {
                    acknowledged.push(id);
                }
            } else if let Some((200, _)) = http(l.port, "POST", "/api/answer", &l.token, &body) {
                acknowledged.push(id);
            }
        }
        let _ = l.child.kill();
        l.child.wait().unwrap();
        torn_reported += usize::from(
            std::fs::read_to_string(&l.stderr)
                .unwrap()
                .contains("torn last line"),
        );
        if done {
            break;
        }
        // Now and then, what a crash in the middle of a write leaves: half a line.
        if round % 7 == 3 {
            let mut f = std::fs::OpenOptions::new().append(true).open(&out).unwrap();
            f.write_all(br#"{"preferred":["pickup_key"],"rej"#).unwrap();
            torn_made += 1;
        }
    }
    let mut l = start(&fixture(), &out, dir.path(), 99);
    l.child.kill().unwrap();
    l.child.wait().unwrap();
    torn_reported += usize::from(
        std::fs::read_to_string(&l.stderr)
            .unwrap()
            .contains("torn last line"),
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.ends_with('\n'));
    let d = read_dataset(&out);
    let ids: Vec<String> = d.judgments().iter().filter_map(|j| j.id.clone()).collect();
    let mut unique = ids.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), ids.len(), "duplicated ids: {ids:?}");
    for a in &acknowledged {
        assert!(ids.contains(a), "acknowledged {a} is missing from {ids:?}");
    }
    assert!(ids.len() >= acknowledged.len());
    assert!(
        acknowledged.len() >= 10,
        "only {} acknowledged",
        acknowledged.len()
    );
    eprintln!(
        "kill -9 loop: {} acknowledged, {} lines kept, {torn_made} torn tails cut",
        acknowledged.len(),
        ids.len()
    );
    assert_eq!(
        torn_reported, torn_made,
        "every torn tail is reported on resume"
    );
}

#[test]
fn only_the_videos_named_in_the_rollouts_file_are_served_with_ranges() {
    let dir = tempfile::tempdir().unwrap();
    // Text bytes, so the little client can read them as a string.
    let video: Vec<u8> = (0..256u16)
        .map(|i| b'A' + u8::try_from(i % 26).unwrap())
        .collect();
    std::fs::write(dir.path().join("r1.webm"), &video).unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap();
    std::fs::create_dir(dir.path().join("f")).unwrap();
    std::fs::write(dir.path().join("f/a.png"), b"png0").unwrap();
    std::fs::write(dir.path().join("f/b.webp"), b"webp1").unwrap();
    let with_video: Vec<String> = text
        .lines()
        .map(|l| l.replacen("\"id\":1,", "\"id\":1,\"video\":\"r1.webm\",", 1))
        .map(|l| {
            l.replacen(
                "\"id\":2,",
                "\"id\":2,\"frames\":{\"fps\":2,\"files\":[\"f/a.png\",\"f/b.webp\"]},",
                1,
            )
        })
        .collect();
    let rollouts = dir.path().join("rollouts.jsonl");
    std::fs::write(&rollouts, with_video.join("\n")).unwrap();
    let mut l = start_with(
        &rollouts,
        &dir.path().join("p.jsonl"),
        dir.path(),
        0,
        "random",
    );
    let get = |path: &str, extra: &str| http_with(l.port, "GET", path, &l.token, "", extra);
    let (code, body) = get("/video/1", "").unwrap();
    assert_eq!((code, body.len()), (200, 256));
    let (code, body) = get("/video/1", "Range: bytes=65-70\r\n").unwrap();
    assert_eq!((code, body.as_bytes()), (206, &video[65..=70]));
    assert_eq!(get("/video/0", "").unwrap().0, 404);
    assert_eq!(get("/video/r1.webm", "").unwrap().0, 404);
    assert_eq!(get("/video/../r1.webm", "").unwrap().0, 404);
    let rollout: serde_json::Value =
        serde_json::from_str(&get("/api/rollout/1", "").unwrap().1).unwrap();
    assert_eq!(rollout["video"], true);
    assert!(rollout.get("hidden").is_none() && rollout.get("intended").is_none());
    // Media: by rollout id and index (0 the video, 1 + i frame i), only those named in the file.
    let (code, body) = get("/media/2/2", "").unwrap();
    assert_eq!((code, body.as_str()), (200, "webp1"));
    assert_eq!(get("/media/2/1", "").unwrap(), (200, "png0".to_owned()));
    assert_eq!(get("/media/1/0", "").unwrap().1.len(), 256);
    for bad in [
        "/media/2/3",
        "/media/2/0",
        "/media/1/1",
        "/media/2",
        "/media/2/-1",
        "/media/f/a.png",
        "/media/../f/a.png",
        "/frame/2/0",
    ] {
        assert_eq!(get(bad, "").unwrap().0, 404, "{bad}");
    }
    let rollout: serde_json::Value =
        serde_json::from_str(&get("/api/rollout/2", "").unwrap().1).unwrap();
    assert_eq!(
        (rollout["frames"].clone(), rollout["fps"].clone()),
        (2.into(), 2.0.into())
    );
    let text = rollout.to_string();
    for secret in ["hidden", "intended", "noise", "stage", "task_done"] {
        assert!(!text.contains(secret), "{secret} shown: {text}");
    }
    assert_eq!(
        http_with(l.port, "GET", "/video/1", "wrong", "", "")
            .unwrap()
            .0,
        403
    );
    l.child.kill().unwrap();
    l.child.wait().unwrap();
}

/// A rollouts file of another environment (no warehouse data, a video per rollout): written
/// here, `hidden.return` for most rollouts.
fn other_env(dir: &Path, returns: &[Option<f64>]) -> PathBuf {
    let words = [
        vec!["pickup_key"],
        vec!["pickup_key", "open_door"],
        vec!["pickup_key", "open_door", "reach_goal"],
        vec!["open_door"],
    ];
    std::fs::write(dir.join("clip.webm"), b"not really a video").unwrap();
    let lines: Vec<String> = returns
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let word = &words[i % words.len()];
            let events: Vec<_> = word
                .iter()
                .enumerate()
                .map(|(k, e)| serde_json::json!({"t": 3 * k + 2, "event": e}))
                .collect();
            let mut v = serde_json::json!({"format": "tp2p-rollout/2", "id": i, "events": events,
                "word": word, "video": "clip.webm", "fps": 10, "env": {"id": "MiniGrid-DoorKey-8x8-v0"}});
            if let Some(r) = r {
                v["hidden"] = serde_json::json!({"return": r});
            }
            v.to_string()
        })
        .collect();
    let path = dir.join("doorkey.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

#[test]
fn simulate_and_study_any_file_with_hidden_returns() {
    let dir = tempfile::tempdir().unwrap();
    let returns: Vec<Option<f64>> = (0..12)
        .map(|i| Some(f64::from([1, 2, 3, 0][i % 4])))
        .collect();
    let file = other_env(dir.path(), &returns);
    let out = dir.path().join("prefs.jsonl");
    let o = label(&[
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--simulate",
        "oracle",
        "--budget",
        "6",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The oracle prefers the higher return: every judgment's preferred word has the higher one.
    let ret = |w: &[String]| match w.len() {
        3 => 3.0,
        2 => 2.0,
        _ if w == ["pickup_key"] => 1.0,
        _ => 0.0,
    };
    let d = read_dataset(&out);
    assert_eq!(d.judgments().len(), 6);
    for j in d.judgments() {
        assert!(
            ret(&d.items()[j.preferred]) > ret(&d.items()[j.rejected]),
            "{j:?}"
        );
    }
    let study = Command::new(BIN)
        .args([
            "label-study",
            "--rollouts",
            file.to_str().unwrap(),
            "--seeds",
            "3",
            "--synthetic",
            "0",
            "--humans",
            "oracle",
            "--strategies",
            "random",
            "--budgets",
            "6",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        study.status.success(),
        "{}",
        String::from_utf8_lossy(&study.stderr)
    );
    let rows: serde_json::Value = serde_json::from_slice(&study.stdout).unwrap();
    assert_eq!(rows[0]["regime"], "doorkey.jsonl", "{rows}");
    // The truth is the highest return's word, which the oracle finds with 6 answers on 4 words.
    assert_eq!(rows[0]["correct"], 1.0, "{rows}");

    // A rollout without hidden.return: refused, naming the file and its line, exit 2.
    let mut missing = returns.clone();
    missing[4] = None;
    let file = other_env(dir.path(), &missing);
    let out = dir.path().join("prefs2.jsonl");
    let o = label(&[
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--simulate",
        "oracle",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("doorkey.jsonl:5: field \"hidden.return\": missing"),
        "{err}"
    );
    // Two words sharing the highest return: no truth to study against.
    let tied: Vec<Option<f64>> = (0..4)
        .map(|i| Some(if i < 2 { 5.0 } else { 0.0 }))
        .collect();
    let file = other_env(dir.path(), &tied);
    let o = Command::new(BIN)
        .args([
            "label-study",
            "--rollouts",
            file.to_str().unwrap(),
            "--seeds",
            "1",
            "--synthetic",
            "0",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no single best word"), "{err}");
}

/// `label-study --crowd`: a backwards annotator with half of the questions; crowd-bt beats bt
/// on the warehouse layouts (the full table is in docs/crowd.md).
#[test]
fn label_study_crowd() {
    let study = Command::new(BIN)
        .args([
            "label-study",
            "--crowd",
            "0.5",
            "--seeds",
            "4",
            "--strategies",
            "random",
            "--budgets",
            "60",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        study.status.success(),
        "{}",
        String::from_utf8_lossy(&study.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&study.stdout).unwrap();
    let correct = |model: &str| {
        v["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["model"] == model)
            .unwrap()["correct"]
            .as_f64()
            .unwrap()
    };
    assert!(correct("crowd-bt") > correct("bt"), "{v}");
    let back = v["reliability"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["annotator"] == "simulated-backwards")
        .unwrap();
    assert!(back["eta"].as_f64().unwrap() < 0.2, "{v}");
    let o = Command::new(BIN)
        .args(["label-study", "--crowd", "1.5", "--seeds", "1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// `--gold`: a simulated backwards annotator is asked gold questions at the rate and its
/// accuracy on them is in the summary; a bad gold file is bad input and no answer file is made.
#[test]
fn label_gold_questions_score_the_annotator() {
    let dir = tempfile::tempdir().unwrap();
    let (out, gold) = (
        dir.path().join("prefs.jsonl"),
        dir.path().join("gold.jsonl"),
    );
    std::fs::write(
        &gold,
        "{\"preferred\":[\"pickup_key\",\"open_door\",\"close_door\",\"drop_key\",\"pickup_box\"],\"rejected\":[]}\n\
         {\"preferred\":[\"pickup_key\",\"drop_key\",\"pickup_key\"],\"rejected\":[]}\n",
    )
    .unwrap();
    let fx = fixture();
    let args = |gold: &str| {
        label(&[
            fx.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--simulate",
            "backwards",
            "--strategy",
            "random",
            "--budget",
            "20",
            "--gold",
            gold,
            "--gold-rate",
            "0.5",
        ])
    };
    let o = args(gold.to_str().unwrap());
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("gold questions: 2 pair(s) of"), "{stderr}");
    let row = stdout
        .lines()
        .find(|l| l.starts_with("simulated-backwards"))
        .unwrap_or_else(|| panic!("{stdout}"));
    // The gold column is the last: "<accuracy>% of <n>".
    let cols: Vec<&str> = row.split_whitespace().rev().take(3).collect();
    assert_eq!(cols[1], "of", "{row}");
    let (acc, n): (f64, usize) = (
        cols[2].trim_end_matches('%').parse().unwrap(),
        cols[0].parse().unwrap(),
    );
    assert!(acc <= 25.0 && n >= 5, "{row}");
    let bad = dir.path().join("bad.jsonl");
    std::fs::write(&bad, "{\"preferred\":[\"a\"],\"rejected\":[\"a\"]}\n").unwrap();
    std::fs::remove_file(&out).unwrap();
    let o = args(bad.to_str().unwrap());
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("cannot read the gold questions: ")
            && stderr.contains("bad.jsonl:1:1: the judgment compares a word with itself"),
        "{stderr}"
    );
    assert!(!out.exists());
    // A rate outside (0, 1]: exit 2, no answer file either.
    let o = label(&[
        fx.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--simulate",
        "oracle",
        "--gold",
        gold.to_str().unwrap(),
        "--gold-rate",
        "1.5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&o.stderr),
        "error: invalid --gold-rate: the rate of gold questions must be in (0, 1], found 1.5\n"
    );
    assert!(!out.exists());
}
