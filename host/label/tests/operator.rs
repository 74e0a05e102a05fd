//! The operator view over HTTP (issue 21): `GET /operator` and `GET /api/annotators` show
//! each annotator's answers, Crowd-BT `η` and gold accuracy, behind the session token, with
//! client-chosen names escaped. Loopback only.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use tp2p_label::rollouts::RolloutSet;
use tp2p_label::server::Server;
use tp2p_label::store::Opened;
use tp2p_label::{Session, SessionConfig, Strategy, Verdict};
use tp2p_prefs::{DatasetBuilder, Gold, NewJudgment};

const MALLORY: &str = "<b>mallory</b>";

/// A session on the label fixture where word `i` is better than word `j` when `i < j`; gold
/// gives the first three neighbours; "ann" answers by the truth, [`MALLORY`] against it.
fn answered_session() -> (Session, RolloutSet) {
    let set = RolloutSet::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/tests/fixtures/label/rollouts.jsonl"),
    )
    .unwrap();
    let config = SessionConfig {
        strategy: Strategy::Random,
        budget: 60,
        prefetch: 1,
        ..SessionConfig::default()
    };
    let mut s = Session::new(&set.behaviours, Opened::memory(), config).unwrap();
    let words = s.words().to_vec();
    assert!(words.len() >= 4, "{words:?}");
    let mut b = DatasetBuilder::new("gold.jsonl");
    for i in 0..3 {
        b.push(&NewJudgment {
            preferred: &words[i],
            rejected: &words[i + 1],
            ..NewJudgment::default()
        })
        .unwrap();
    }
    let gold = Gold::from_dataset(&b.build().unwrap()).unwrap();
    assert_eq!(s.with_gold(gold, 0.5).unwrap(), 3);
    for t in 0..60u32 {
        let name = if t % 3 == 2 { MALLORY } else { "ann" };
        let q = s.questions(name, f64::from(t)).remove(0);
        let left_better = s.word_of(q.left).unwrap() < s.word_of(q.right).unwrap();
        let v = if left_better == (name == "ann") {
            Verdict::Left
        } else {
            Verdict::Right
        };
        s.answer(name, q.lease, v, Some(name), None, f64::from(t))
            .unwrap();
    }
    (s, set)
}

/// `GET path` with `token` in `X-Token` (none if empty): the status and the body.
fn get(addr: SocketAddr, path: &str, token: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let header = if token.is_empty() {
        String::new()
    } else {
        format!("X-Token: {token}\r\n")
    };
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\n{header}Connection: close\r\n\r\n"
    )
    .unwrap();
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).unwrap();
    let text = String::from_utf8(reply).unwrap();
    let code = text.split_whitespace().nth(1).unwrap().parse().unwrap();
    let body = text.split_once("\r\n\r\n").map(|(_, b)| b.to_owned());
    (code, body.unwrap_or_default())
}

#[test]
fn the_operator_view_shows_eta_and_gold_accuracy_behind_the_token() {
    let (session, set) = answered_session();
    let token = "t0k3n".to_owned();
    let addr = SocketAddr::from(([127, 0, 0, 1], 0));
    let mut server = Server::bind(addr, token.clone(), "ann".to_owned(), session, set).unwrap();
    let addr = server.addr();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let thread = std::thread::spawn(move || server.serve(&flag, |_| {}));

    for path in ["/operator", "/api/annotators"] {
        assert_eq!(get(addr, path, "wrong").0, 403, "{path}");
    }
    let (code, body) = get(addr, "/api/annotators", &token);
    assert_eq!(code, 200, "{body}");
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    let row = |name: &str| {
        v.as_array()
            .unwrap()
            .iter()
            .find(|a| a["annotator"] == name)
            .cloned()
            .unwrap()
    };
    let (ann, mallory) = (row("ann"), row(MALLORY));
    assert_eq!(
        (ann["n"].as_u64(), mallory["n"].as_u64()),
        (Some(40), Some(20))
    );
    assert_eq!(ann["gold"]["accuracy"], 1.0, "{ann}");
    assert_eq!(mallory["gold"]["accuracy"], 0.0, "{mallory}");
    assert!(mallory["gold"]["n"].as_u64().unwrap() >= 5, "{mallory}");
    let (e_ann, e_mal) = (
        ann["reliability"].as_f64().unwrap(),
        mallory["reliability"].as_f64().unwrap(),
    );
    assert!(e_mal < 0.3 && e_ann > 0.7, "{e_ann} {e_mal}");

    let (code, html) = get(addr, &format!("/operator?token={token}"), "");
    assert_eq!(code, 200, "{html}");
    assert!(!html.contains(MALLORY), "the name is escaped");
    assert!(html.contains("&lt;b&gt;mallory&lt;/b&gt;"), "{html}");
    assert!(html.contains("<td>ann</td><td>40</td>"), "{html}");
    assert!(html.contains("100% of"), "{html}");

    stop.store(true, Ordering::Relaxed);
    thread.join().unwrap();
}
