//! The local labelling page over HTTP (one thread; every request is a few milliseconds).
//!
//! Security: the server binds where it is told (127.0.0.1 by default, the caller warns for
//! other addresses); every request must carry the session token (`?token=` or the
//! `X-Token` header), else 403; the `Host` header must name the served address (stops DNS
//! rebinding), else 403; the only files served are the videos and frames named in the
//! rollouts file, looked up by rollout id and index — a request never names a path.
//!
//! Routes: `GET /` the page (HTML, JS and CSS embedded in the binary); `GET /api/questions`,
//! `POST /api/answer`, `POST /api/undo` (JSON, below); `GET /api/rollout/<id>` what the page
//! shows of a rollout; `GET /video/<id>` its video; `GET /media/<id>/<k>` its media `k` (0 the
//! video, `1 + i` frame `i`).

use std::fmt::Write as _;
use std::io::Read;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rand::TryRngCore;
use serde::{Deserialize, Serialize};
use tiny_http::{Header, Method, Request, Response};

use crate::rollouts::{RolloutSet, image_type};
use crate::session::{Question, Session, SessionError, Status, Verdict};

const PAGE: &str = include_str!("page/index.html");
const SCRIPT: &str = include_str!("page/app.js");
const STYLE: &str = include_str!("page/style.css");

/// Something the server did that its caller may want to report.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// An answer was written and synced.
    Answered(Status),
    /// A question was skipped.
    Skipped(Status),
    /// An answer was retracted.
    Undone(Status),
    /// A request was refused (403): why.
    Refused(&'static str),
}

/// Errors of the server.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The address could not be bound.
    #[error("cannot listen on {addr}: {message}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        message: String,
    },
    /// The session failed (the answer file could not be written).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The system's random source failed while making the token.
    #[error("cannot make a session token: {0}")]
    Token(String),
}

/// A fresh random token (128 bits, hex) from the operating system's generator.
///
/// # Errors
/// [`ServerError::Token`] if the generator fails.
pub fn new_token() -> Result<String, ServerError> {
    let mut bytes = [0u8; 16];
    rand::rngs::OsRng
        .try_fill_bytes(&mut bytes)
        .map_err(|e| ServerError::Token(e.to_string()))?;
    Ok(bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    }))
}

/// The page server.
pub struct Server {
    http: tiny_http::Server,
    addr: SocketAddr,
    token: String,
    annotator: String,
    session: Session,
    rollouts: RolloutSet,
    started: Instant,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

#[derive(Deserialize)]
struct AnswerBody {
    client: String,
    annotator: String,
    lease: u64,
    verdict: Verdict,
    #[serde(default)]
    time_s: Option<f64>,
}

#[derive(Deserialize)]
struct UndoBody {
    client: String,
    annotator: String,
}

#[derive(Serialize)]
struct QuestionsReply<'a> {
    status: &'a Status,
    questions: &'a [Question],
    strategy: &'a str,
}

type Reply = Response<std::io::Cursor<Vec<u8>>>;

fn header(name: &str, value: &str) -> Option<Header> {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).ok()
}

fn text(code: u16, body: &str) -> Reply {
    let r = Response::from_string(body).with_status_code(code);
    match header("Content-Type", "text/plain; charset=utf-8") {
        Some(h) => r.with_header(h),
        None => r,
    }
}

fn json(value: &impl Serialize) -> Reply {
    let body = serde_json::to_vec(value).unwrap_or_default();
    let r = Response::from_data(body);
    match header("Content-Type", "application/json") {
        Some(h) => r.with_header(h),
        None => r,
    }
}

/// The value of `key` in the query string of `url`.
fn query<'a>(url: &'a str, key: &str) -> Option<&'a str> {
    let (_, q) = url.split_once('?')?;
    q.split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

/// Equality that takes the same time wherever the strings differ.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

impl Server {
    /// Binds `addr` (port 0: a free port) for `session` over `rollouts`.
    ///
    /// # Errors
    /// [`ServerError::Bind`] if the address cannot be bound.
    pub fn bind(
        addr: SocketAddr,
        token: String,
        annotator: String,
        session: Session,
        rollouts: RolloutSet,
    ) -> Result<Self, ServerError> {
        let http = tiny_http::Server::http(addr).map_err(|e| ServerError::Bind {
            addr,
            message: e.to_string(),
        })?;
        let addr = http.server_addr().to_ip().unwrap_or(addr);
        Ok(Self {
            http,
            addr,
            token,
            annotator,
            session,
            rollouts,
            started: Instant::now(),
        })
    }

    /// The address served.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address, with the token.
    pub fn url(&self) -> String {
        format!("http://{}/?token={}", self.addr, self.token)
    }

    /// The session.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// Serves until `stop` is set, telling `on_event` about answers and refusals.
    pub fn serve(&mut self, stop: &AtomicBool, mut on_event: impl FnMut(&Event)) {
        while !stop.load(Ordering::Relaxed) {
            match self.http.recv_timeout(Duration::from_millis(100)) {
                Ok(Some(req)) => self.handle(req, &mut on_event),
                Ok(None) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }

    fn host_ok(&self, req: &Request) -> bool {
        let Some(host) = req.headers().iter().find(|h| h.field.equiv("Host")) else {
            return false;
        };
        let host = host.value.as_str();
        let port = self.addr.port();
        if self.addr.ip().is_unspecified() {
            // Listening on every interface: any name, but this port.
            return host
                .rsplit_once(':')
                .is_some_and(|(_, p)| p == port.to_string());
        }
        host == self.addr.to_string()
            || (self.addr.ip().is_loopback() && host == format!("localhost:{port}"))
    }

    fn token_ok(&self, req: &Request) -> bool {
        let from_header = req
            .headers()
            .iter()
            .find(|h| h.field.equiv("X-Token"))
            .map(|h| h.value.as_str().to_owned());
        let from_query = query(req.url(), "token").map(str::to_owned);
        from_header
            .or(from_query)
            .is_some_and(|t| same(&t, &self.token))
    }

    fn handle(&mut self, mut req: Request, on_event: &mut impl FnMut(&Event)) {
        let reply = if !self.host_ok(&req) {
            on_event(&Event::Refused("Host header is not the served address"));
            text(403, "forbidden: the Host header is not the served address")
        } else if !self.token_ok(&req) {
            on_event(&Event::Refused("missing or wrong token"));
            text(403, "forbidden: missing or wrong token")
        } else {
            let mut body = String::new();
            if req
                .as_reader()
                .take(1 << 16)
                .read_to_string(&mut body)
                .is_err()
            {
                body.clear();
            }
            let range = req
                .headers()
                .iter()
                .find(|h| h.field.equiv("Range"))
                .map(|h| h.value.as_str().to_owned());
            self.route(req.method(), req.url(), &body, range.as_deref(), on_event)
        };
        // The client may have gone; nothing to do about it.
        let _ = req.respond(reply);
    }

    fn now(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    fn route(
        &mut self,
        method: &Method,
        url: &str,
        body: &str,
        range: Option<&str>,
        on_event: &mut impl FnMut(&Event),
    ) -> Reply {
        let path = url.split('?').next().unwrap_or("");
        match (method, path) {
            (Method::Get, "/") => self.page(),
            (Method::Get, "/api/questions") => {
                let client = query(url, "client").unwrap_or("default").to_owned();
                self.questions_reply(&client)
            }
            (Method::Post, "/api/answer") => self.answer(body, on_event),
            (Method::Post, "/api/undo") => self.undo(body, on_event),
            (Method::Get, p) if p.starts_with("/api/rollout/") => {
                let id = p.trim_start_matches("/api/rollout/").parse::<usize>().ok();
                match id.and_then(|id| self.rollouts.display(id)) {
                    Some(v) => json(&v),
                    None => text(404, "no such rollout"),
                }
            }
            (Method::Get, p) if p.starts_with("/media/") => self.media(&p["/media/".len()..]),
            (Method::Get, p) if p.starts_with("/video/") => {
                let id = p.trim_start_matches("/video/").parse::<usize>().ok();
                self.video(id, range)
            }
            _ => text(404, "not found"),
        }
    }

    fn page(&self) -> Reply {
        let html = PAGE
            .replace("/*STYLE*/", STYLE)
            .replace("/*SCRIPT*/", SCRIPT)
            .replace(
                "__ANNOTATOR__",
                &serde_json::to_string(&self.annotator).unwrap_or_default(),
            );
        let mut r = Response::from_string(html);
        for (k, v) in [
            ("Content-Type", "text/html; charset=utf-8"),
            (
                "Content-Security-Policy",
                "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; media-src 'self'; img-src 'self'",
            ),
            ("Cache-Control", "no-store"),
        ] {
            if let Some(h) = header(k, v) {
                r = r.with_header(h);
            }
        }
        r
    }

    fn questions_reply(&mut self, client: &str) -> Reply {
        let now = self.now();
        let questions = self.session.questions(client, now);
        let status = self.session.status();
        json(&QuestionsReply {
            status: &status,
            questions: &questions,
            strategy: self.session_strategy(),
        })
    }

    fn session_strategy(&self) -> &'static str {
        self.session.config().strategy.name()
    }

    fn answer(&mut self, body: &str, on_event: &mut impl FnMut(&Event)) -> Reply {
        let Ok(a) = serde_json::from_str::<AnswerBody>(body) else {
            return text(400, "expected {client, annotator, lease, verdict, time_s}");
        };
        let who = Some(a.annotator.as_str()).filter(|s| !s.is_empty());
        match self.session.answer(a.lease, a.verdict, who, a.time_s) {
            Ok(status) => {
                on_event(&if a.verdict == Verdict::Skip {
                    Event::Skipped(status)
                } else {
                    Event::Answered(status)
                });
                self.questions_reply(&a.client)
            }
            Err(e @ SessionError::UnknownLease(_)) => text(409, &e.to_string()),
            Err(e) => text(500, &e.to_string()),
        }
    }

    fn undo(&mut self, body: &str, on_event: &mut impl FnMut(&Event)) -> Reply {
        let Ok(u) = serde_json::from_str::<UndoBody>(body) else {
            return text(400, "expected {client, annotator}");
        };
        let who = Some(u.annotator.as_str()).filter(|s| !s.is_empty());
        let now = self.now();
        match self.session.undo(&u.client, who, now) {
            Ok(done) => {
                if done {
                    on_event(&Event::Undone(self.session.status()));
                }
                self.questions_reply(&u.client)
            }
            Err(e) => text(500, &e.to_string()),
        }
    }

    /// The video of rollout `id`, whole or the byte range asked for (browsers seek with
    /// ranges, which the page's clock sync relies on).
    fn video(&self, id: Option<usize>, range: Option<&str>) -> Reply {
        let path = id
            .and_then(|id| self.rollouts.behaviours.iter().find(|b| b.id == id))
            .and_then(|b| b.video.as_deref());
        let Some(path) = path else {
            return text(404, "no video for this rollout");
        };
        let Ok(bytes) = std::fs::read(path) else {
            return text(404, "video unreadable");
        };
        let len = bytes.len();
        let (code, part, content_range) = match range.and_then(|r| byte_range(r, len)) {
            Some((a, b)) => (
                206,
                bytes.get(a..=b).unwrap_or_default().to_vec(),
                Some(format!("bytes {a}-{b}/{len}")),
            ),
            None => (200, bytes, None),
        };
        let mut r = Response::from_data(part).with_status_code(code);
        let headers = [
            Some(("Content-Type", video_type(path).to_owned())),
            Some(("Accept-Ranges", "bytes".to_owned())),
            content_range.map(|c| ("Content-Range", c)),
        ];
        for (k, v) in headers.into_iter().flatten() {
            if let Some(h) = header(k, &v) {
                r = r.with_header(h);
            }
        }
        r
    }
}

impl Server {
    /// Media `k` of rollout `id` (0 its video, `1 + i` frame `i`), asked as `<id>/<k>`: only
    /// files named in the rollouts file, whole (the page seeks videos through `/video/<id>`).
    fn media(&self, spec: &str) -> Reply {
        let path = spec
            .split_once('/')
            .and_then(|(id, k)| Some((id.parse().ok()?, k.parse().ok()?)))
            .and_then(|(id, k)| self.rollouts.media(id, k));
        let Some(path) = path else {
            return text(404, "no such media");
        };
        let Ok(bytes) = std::fs::read(path) else {
            return text(404, "media unreadable");
        };
        let mut r = Response::from_data(bytes);
        let kind = image_type(path).unwrap_or_else(|| video_type(path));
        // The page preloads a rollout's frames once; the browser may keep them.
        for (k, v) in [
            ("Content-Type", kind),
            ("Cache-Control", "private, max-age=3600"),
        ] {
            if let Some(h) = header(k, v) {
                r = r.with_header(h);
            }
        }
        r
    }
}

/// The inclusive byte range of a `Range: bytes=a-b` header (`a-`, `-n` too) within `len`.
fn byte_range(header: &str, len: usize) -> Option<(usize, usize)> {
    let spec = header.trim().strip_prefix("bytes=")?;
    let (a, b) = spec.split_once('-')?;
    let last = len.checked_sub(1)?;
    let (start, end) = match (a.trim(), b.trim()) {
        ("", n) => (len.saturating_sub(n.parse().ok()?), last),
        (a, "") => (a.parse().ok()?, last),
        (a, b) => (a.parse().ok()?, b.parse::<usize>().ok()?.min(last)),
    };
    (start <= end).then_some((start, end))
}

fn video_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("webm") => "video/webm",
        Some("ogv" | "ogg") => "video/ogg",
        _ => "video/mp4",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_ranges_as_browsers_send_them() {
        assert_eq!(byte_range("bytes=0-", 10), Some((0, 9)));
        assert_eq!(byte_range("bytes=2-4", 10), Some((2, 4)));
        assert_eq!(byte_range("bytes=5-100", 10), Some((5, 9)));
        assert_eq!(byte_range("bytes=-3", 10), Some((7, 9)));
        assert_eq!(byte_range("bytes=9-2", 10), None);
        assert_eq!(byte_range("bytes=0-", 0), None);
        assert_eq!(byte_range("items=0-1", 10), None);
    }

    #[test]
    fn query_values_and_constant_time_equality() {
        assert_eq!(
            query("/api/questions?client=c1&token=t", "token"),
            Some("t")
        );
        assert_eq!(query("/api/questions?client=c1", "token"), None);
        assert!(same("abc", "abc") && !same("abc", "abd") && !same("abc", "ab"));
    }
}
