//! The page server's limits through its library API (issue 18), with short timeouts: a huge
//! `Content-Length` is refused from the header, a stalled body or head does not hold up other
//! clients and is closed, and connections past the limit wait for a slot. Loopback only; the
//! same classes against the `tp2p` binary are in `host/cli/tests/label_adversarial.py`.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use tp2p_label::rollouts::RolloutSet;
use tp2p_label::server::{Limits, Server};
use tp2p_label::store::Opened;
use tp2p_label::{Session, SessionConfig};

struct Running {
    addr: SocketAddr,
    token: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Server>>,
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn fixture() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/tests/fixtures/label/rollouts.jsonl")
}

fn start(limits: Limits) -> Running {
    start_on(&fixture(), limits)
}

fn start_on(rollouts: &Path, limits: Limits) -> Running {
    let set = RolloutSet::read(rollouts).unwrap();
    let opened = Opened::memory();
    let session = Session::new(&set.behaviours, opened, SessionConfig::default()).unwrap();
    let token = "t0k3n".to_owned();
    let mut server = Server::bind_with(
        SocketAddr::from(([127, 0, 0, 1], 0)),
        token.clone(),
        "ann".to_owned(),
        session,
        set,
        limits,
    )
    .unwrap();
    let addr = server.addr();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let thread = std::thread::spawn(move || {
        server.serve(&flag, |_| {});
        server
    });
    Running {
        addr,
        token,
        stop,
        thread: Some(thread),
    }
}

fn connect(r: &Running) -> TcpStream {
    let s = TcpStream::connect(r.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s
}

/// Sends `head` (and nothing more) and returns the reply's status, `None` if the connection
/// closed without one.
fn status_of(mut s: TcpStream, head: &str) -> Option<u16> {
    s.write_all(head.as_bytes()).ok()?;
    let mut reply = Vec::new();
    let _ = s.read_to_end(&mut reply);
    let text = String::from_utf8_lossy(&reply);
    text.split_whitespace().nth(1)?.parse().ok()
}

fn get(r: &Running, path: &str) -> Option<u16> {
    let head = format!(
        "GET {path} HTTP/1.1\r\nHost: {}\r\nX-Token: {}\r\nConnection: close\r\n\r\n",
        r.addr, r.token
    );
    status_of(connect(r), &head)
}

fn short() -> Limits {
    Limits {
        head_timeout: Duration::from_millis(300),
        body_timeout: Duration::from_millis(300),
        ..Limits::default()
    }
}

#[test]
fn a_huge_content_length_is_refused_from_the_header() {
    let r = start(short());
    for token in ["wrong", r.token.as_str()] {
        let head = format!(
            "POST /api/answer HTTP/1.1\r\nHost: {}\r\nX-Token: {token}\r\nOrigin: http://{}\r\nContent-Length: 100000000000000\r\n\r\n",
            r.addr, r.addr
        );
        let code = status_of(connect(&r), &head);
        assert!(matches!(code, Some(403 | 413)), "{code:?}");
    }
    assert_eq!(get(&r, "/api/questions?client=a"), Some(200));
}

#[test]
fn a_stalled_body_or_head_holds_up_no_one_and_is_closed() {
    let r = start(short());
    let mut body = connect(&r);
    write!(
        body,
        "POST /api/answer HTTP/1.1\r\nHost: {}\r\nX-Token: {}\r\nOrigin: http://{}\r\nContent-Length: 2000\r\n\r\n{{\"cl",
        r.addr, r.token, r.addr
    )
    .unwrap();
    let mut head = connect(&r);
    write!(head, "GET / HTTP/1.1\r\nHost: {}\r\nX-To", r.addr).unwrap();
    // Served while both are stalled (the old server answered nobody until the body came).
    assert_eq!(get(&r, "/api/questions?client=b"), Some(200));
    // Then the body times out with a 408, and the head's connection is closed.
    assert_eq!(status_of(body, ""), Some(408));
    let mut rest = Vec::new();
    assert!(head.read_to_end(&mut rest).is_ok(), "closed, not timed out");
}

#[test]
fn connections_past_the_limit_wait_for_a_slot() {
    let r = start(Limits {
        connections: 2,
        ..Limits::default()
    });
    // Two idle connections take both slots: a third client's request is not read ...
    let mut idle: Vec<TcpStream> = (0..2).map(|_| connect(&r)).collect();
    std::thread::sleep(Duration::from_millis(200));
    let mut third = connect(&r);
    third
        .set_read_timeout(Some(Duration::from_millis(700)))
        .unwrap();
    write!(
        third,
        "GET /api/questions?client=c HTTP/1.1\r\nHost: {}\r\nX-Token: {}\r\nConnection: close\r\n\r\n",
        r.addr, r.token
    )
    .unwrap();
    let mut byte = [0u8; 1];
    assert!(third.read(&mut byte).is_err(), "served past the limit");
    // ... until one of them goes.
    drop(idle.pop());
    third
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut reply = Vec::new();
    third.read_to_end(&mut reply).unwrap();
    assert!(
        String::from_utf8_lossy(&reply).starts_with("HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&reply)
    );
}

#[test]
fn a_client_that_stops_reading_is_dropped() {
    // Rollout 1 gets a 64 MiB video (sparse), far more than the sockets' buffers hold.
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("big.webm");
    std::fs::File::create(&video)
        .unwrap()
        .set_len(64 << 20)
        .unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap();
    let rollouts = dir.path().join("rollouts.jsonl");
    let lines: Vec<String> = text
        .lines()
        .map(|l| l.replacen("\"id\":1,", "\"id\":1,\"video\":\"big.webm\",", 1))
        .collect();
    std::fs::write(&rollouts, lines.join("\n")).unwrap();
    let r = start_on(
        &rollouts,
        Limits {
            connections: 1,
            write_idle: Duration::from_millis(300),
            ..Limits::default()
        },
    );
    // The only slot: a client asks for the video and reads nothing.
    let mut stuck = connect(&r);
    write!(
        stuck,
        "GET /video/1 HTTP/1.1\r\nHost: {}\r\nX-Token: {}\r\n\r\n",
        r.addr, r.token
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(200));
    // Once its reply has made no progress for 300 ms it is dropped, and the next client is
    // served (without the write timeout it would wait for ever).
    assert_eq!(get(&r, "/api/questions?client=d"), Some(200));
    drop(stuck);
}
