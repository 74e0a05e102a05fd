//! The local labelling page over HTTP/1.1 (issue 18: nothing a local process sends can kill,
//! freeze or corrupt it).
//!
//! The stack is hyper 1.x on a one-thread tokio runtime, not `tiny_http` 0.12: that version
//! aborts the process on `Content-Length: 100000000000000` (its body reader allocates the
//! announced length when the request is dropped), reads bodies on the one serving thread with
//! no socket timeout (a client announcing a body and never sending it stalls everyone), and
//! spends a thread per connection; none of this can be fixed in front of it. hyper parses with
//! a bounded buffer, lets the body be read (or not) by the handler, and serves connections as
//! tasks. Measured on these 2 cores: a clean debug build of hyper + hyper-util + tokio takes
//! 18 s (`tiny_http`: 3 s; axum: 114 s), a release build 71 s, once per clean build
//! (`docs/label.md`).
//!
//! Limits ([`Limits`]), all enforced before anything is allocated or waited for: at most 512
//! connections (further ones wait in the kernel's queue; 512 stays under the usual limit of 1,024
//! open files); a request's head must arrive within
//! 10 s and be at most 8 KiB with 64 headers (else 431 or a closed connection), which also
//! closes idle keep-alive connections; a body at most 16 KiB, checked against `Content-Length`
//! before reading and while streaming (413), within 10 s (408); a client that stops reading a
//! reply is dropped after 30 s. Session work (answers, which fsync) runs on a small blocking
//! pool under the session's lock, so a slow disk does not stop the page or the videos.
//!
//! Security: the server binds where it is told (127.0.0.1 by default, the caller warns for
//! other addresses); every request must carry the session token (`?token=` or the `X-Token`
//! header), else 403; the `Host` header must name the served address (stops DNS rebinding),
//! else 403; a POST must also come from the page's own origin (`Origin` equal to it, or
//! `Sec-Fetch-Site: same-origin`), else 403; the only files served are those of the
//! [`MediaTable`], looked up by rollout id and index — a request never names a path. Operator
//! text (the annotator name) goes into the page as JSON with `<`, `>` and `&` escaped.
//!
//! Routes: `GET /` the page (HTML, JS and CSS embedded in the binary); `GET /api/questions`,
//! `POST /api/answer`, `POST /api/undo` (JSON, below); `GET /api/rollout/<id>` what the page
//! shows of a rollout; `GET /video/<id>` its video (media 0) and `GET /media/<id>/<k>` its media
//! `k`, whole or a byte range (RFC 9110: 206, or 416 when unsatisfiable), streamed from disk;
//! `HEAD` for the page and media; `GET /operator` the operator's view of the annotators
//! (HTML, [`crate::operator`]) and `GET /api/annotators` the same as JSON (`tp2p infer --json`'s
//! `annotators`, Crowd-BT on the answers so far).

use std::convert::Infallible;
use std::fmt::Write as _;
use std::io::{self, Seek, SeekFrom};
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::task::{Context, Poll, ready};
use std::time::{Duration, Instant};

use http_body_util::{BodyExt, LengthLimitError, Limited};
use hyper::body::{Body, Bytes, Frame, Incoming, SizeHint};
use hyper::header::{self, HeaderMap, HeaderValue};
use hyper::server::conn::http1;
use hyper::service::service_fn;
use hyper::{Method, Request, Response, StatusCode};
use hyper_util::rt::{TokioIo, TokioTimer};
use rand::TryRngCore;
use serde::{Deserialize, Serialize};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore, mpsc};

use crate::media::{MediaError, MediaTable};
use crate::rollouts::RolloutSet;
use crate::session::{Question, Session, SessionError, Status, Verdict};

const PAGE: &str = include_str!("page/index.html");
const SCRIPT: &str = include_str!("page/app.js");
const STYLE: &str = include_str!("page/style.css");

/// Refused requests reported one by one as [`Event::Refused`]; later ones are only counted
/// ([`Server::refused`]).
pub const REFUSALS_REPORTED: u64 = 5;

/// Something the server did that its caller may want to report.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// An answer was written and synced.
    Answered(Status),
    /// A question was skipped.
    Skipped(Status),
    /// An answer was retracted: its id, and the status after.
    Undone(String, Status),
    /// A request was refused: why, and its number among refusals (only the first
    /// [`REFUSALS_REPORTED`] are reported).
    Refused {
        /// Why.
        why: &'static str,
        /// 1 for the first refusal.
        nth: u64,
    },
}

/// Errors of the server.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The address could not be bound.
    #[error("cannot listen on {addr}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The session failed (the answer file could not be written).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// A media file of the rollouts cannot be served.
    #[error(transparent)]
    Media(#[from] MediaError),
    /// The system's random source failed while making the token.
    #[error("cannot make a session token: {0}")]
    Token(String),
}

/// What the server accepts of a client, enforced before it allocates or waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Connections served at once; further ones wait to be accepted.
    pub connections: usize,
    /// Bytes of a request's head (request line and headers).
    pub head_bytes: usize,
    /// Headers of a request.
    pub headers: usize,
    /// Time for a request's head to arrive; also how long an idle connection is kept.
    pub head_timeout: Duration,
    /// Bytes of a request body.
    pub body_bytes: usize,
    /// Time for a request body to arrive.
    pub body_timeout: Duration,
    /// Time a client may go without reading any of a reply before it is dropped.
    pub write_idle: Duration,
}

impl Default for Limits {
    /// 512 connections, 8 KiB and 64 headers in 10 s, 16 KiB bodies in 10 s, 30 s write idle.
    fn default() -> Self {
        Self {
            connections: 512,
            head_bytes: 8 * 1024,
            headers: 64,
            head_timeout: Duration::from_secs(10),
            body_bytes: 16 * 1024,
            body_timeout: Duration::from_secs(10),
            write_idle: Duration::from_secs(30),
        }
    }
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

/// What every connection's task shares.
struct Shared {
    addr: SocketAddr,
    token: String,
    annotator: String,
    session: Mutex<Session>,
    rollouts: RolloutSet,
    media: MediaTable,
    limits: Limits,
    started: Instant,
    refused: AtomicU64,
    events: mpsc::UnboundedSender<Event>,
}

/// The page server.
pub struct Server {
    runtime: tokio::runtime::Runtime,
    listener: Arc<TcpListener>,
    shared: Arc<Shared>,
    events: mpsc::UnboundedReceiver<Event>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("addr", &self.shared.addr)
            .field("limits", &self.shared.limits)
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
struct QuestionsReply {
    status: Status,
    questions: Vec<Question>,
    strategy: &'static str,
}

#[derive(Serialize)]
struct UndoReply {
    #[serde(flatten)]
    next: QuestionsReply,
    /// The id of the answer withdrawn, `null` if there was none.
    undone: Option<String>,
}

/// A reply's body: bytes in memory, or a file streamed from disk.
enum Out {
    Bytes(Option<Bytes>),
    File {
        file: tokio::fs::File,
        left: u64,
        buf: Box<[u8]>,
    },
}

/// Bytes read from disk per chunk of a streamed file.
const CHUNK: usize = 64 * 1024;

impl Body for Out {
    type Data = Bytes;
    type Error = io::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, io::Error>>> {
        match self.get_mut() {
            Self::Bytes(b) => Poll::Ready(b.take().map(|b| Ok(Frame::data(b)))),
            Self::File { file, left, buf } => {
                if *left == 0 {
                    return Poll::Ready(None);
                }
                let n = usize::try_from(*left).unwrap_or(CHUNK).min(buf.len());
                let mut rb = ReadBuf::new(buf.get_mut(..n).unwrap_or_default());
                ready!(Pin::new(file).poll_read(cx, &mut rb))?;
                let got = rb.filled();
                if got.is_empty() {
                    // The file shrank while it was served: end the reply short (an error).
                    return Poll::Ready(Some(Err(io::ErrorKind::UnexpectedEof.into())));
                }
                *left -= got.len() as u64;
                Poll::Ready(Some(Ok(Frame::data(Bytes::copy_from_slice(got)))))
            }
        }
    }

    fn is_end_stream(&self) -> bool {
        match self {
            Self::Bytes(b) => b.is_none(),
            Self::File { left, .. } => *left == 0,
        }
    }

    fn size_hint(&self) -> SizeHint {
        match self {
            Self::Bytes(b) => SizeHint::with_exact(b.as_ref().map_or(0, |b| b.len() as u64)),
            Self::File { left, .. } => SizeHint::with_exact(*left),
        }
    }
}

type Reply = Response<Out>;

fn reply(code: u16, kind: &str, body: impl Into<Bytes>) -> Reply {
    let mut r = Response::new(Out::Bytes(Some(body.into())));
    *r.status_mut() = StatusCode::from_u16(code).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    if let Ok(v) = HeaderValue::from_str(kind) {
        r.headers_mut().insert(header::CONTENT_TYPE, v);
    }
    r
}

fn text(code: u16, body: &str) -> Reply {
    reply(code, "text/plain; charset=utf-8", body.to_owned())
}

fn json(value: &impl Serialize) -> Reply {
    reply(
        200,
        "application/json",
        serde_json::to_vec(value).unwrap_or_default(),
    )
}

/// The value of `key` in a query string.
fn query<'a>(q: Option<&'a str>, key: &str) -> Option<&'a str> {
    q?.split('&')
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

fn get<'a>(h: &'a HeaderMap, name: &str) -> Option<&'a str> {
    h.get(name).and_then(|v| v.to_str().ok())
}

/// `value` as JSON that can stand inside an HTML `<script>`: no `<`, `>` or `&` (so no
/// `</script>` or `<!--`), and no U+2028/U+2029 line separators, all as `\u` escapes.
fn script_json(value: &str) -> String {
    let json = serde_json::to_string(value).unwrap_or_else(|_| "\"\"".to_owned());
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        match c {
            '<' | '>' | '&' | '\u{2028}' | '\u{2029}' => {
                let _ = write!(out, "\\u{:04x}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out
}

impl Server {
    /// Binds `addr` (port 0: a free port) for `session` over `rollouts`, with the default
    /// [`Limits`].
    ///
    /// # Errors
    /// [`ServerError::Bind`] if the address cannot be bound, [`ServerError::Media`] if a video
    /// of the rollouts is not a regular file.
    pub fn bind(
        addr: SocketAddr,
        token: String,
        annotator: String,
        session: Session,
        rollouts: RolloutSet,
    ) -> Result<Self, ServerError> {
        Self::bind_with(addr, token, annotator, session, rollouts, Limits::default())
    }

    /// [`Server::bind`] with other limits.
    ///
    /// # Errors
    /// As [`Server::bind`].
    pub fn bind_with(
        addr: SocketAddr,
        token: String,
        annotator: String,
        session: Session,
        rollouts: RolloutSet,
        limits: Limits,
    ) -> Result<Self, ServerError> {
        let media = MediaTable::from_rollouts(&rollouts)?;
        let bind = |source| ServerError::Bind { addr, source };
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            // Session work and file reads; each answer holds the session's lock anyway.
            .max_blocking_threads(4)
            .build()
            .map_err(bind)?;
        let std_listener = std::net::TcpListener::bind(addr).map_err(bind)?;
        std_listener.set_nonblocking(true).map_err(bind)?;
        let addr = std_listener.local_addr().map_err(bind)?;
        let listener = {
            let _in_runtime = runtime.enter();
            TcpListener::from_std(std_listener).map_err(bind)?
        };
        let (tx, events) = mpsc::unbounded_channel();
        let shared = Shared {
            addr,
            token,
            annotator,
            session: Mutex::new(session),
            rollouts,
            media,
            limits,
            started: Instant::now(),
            refused: AtomicU64::new(0),
            events: tx,
        };
        Ok(Self {
            runtime,
            listener: Arc::new(listener),
            shared: Arc::new(shared),
            events,
        })
    }

    /// The address served.
    pub fn addr(&self) -> SocketAddr {
        self.shared.addr
    }

    /// The page's address, with the token.
    pub fn url(&self) -> String {
        format!("http://{}/?token={}", self.shared.addr, self.shared.token)
    }

    /// The operator view's address, with the token.
    pub fn operator_url(&self) -> String {
        format!(
            "http://{}/operator?token={}",
            self.shared.addr, self.shared.token
        )
    }

    /// Where the session stands.
    pub fn status(&self) -> Status {
        self.shared.lock().status()
    }

    /// Runs `f` on the session (under its lock).
    pub fn with_session<T>(&self, f: impl FnOnce(&Session) -> T) -> T {
        f(&self.shared.lock())
    }

    /// Requests refused so far (403, 408, 413).
    pub fn refused(&self) -> u64 {
        self.shared.refused.load(Ordering::Relaxed)
    }

    /// Serves until `stop` is set, telling `on_event` about answers and refusals (on this
    /// thread). An answer being written when `stop` is set is finished first.
    pub fn serve(&mut self, stop: &AtomicBool, mut on_event: impl FnMut(&Event)) {
        let Self {
            runtime,
            listener,
            shared,
            events,
        } = self;
        runtime.block_on(async {
            let accept = tokio::spawn(accept_loop(Arc::clone(listener), Arc::clone(shared)));
            while !stop.load(Ordering::Relaxed) {
                let next = tokio::time::timeout(Duration::from_millis(100), events.recv());
                if let Ok(Some(e)) = next.await {
                    on_event(&e);
                }
            }
            accept.abort();
            while let Ok(e) = events.try_recv() {
                on_event(&e);
            }
        });
    }
}

async fn accept_loop(listener: Arc<TcpListener>, shared: Arc<Shared>) {
    let slots = Arc::new(Semaphore::new(shared.limits.connections.max(1)));
    loop {
        // A slot first: past the limit, connections wait in the kernel's queue.
        let Ok(slot) = Arc::clone(&slots).acquire_owned().await else {
            return;
        };
        match listener.accept().await {
            Ok((stream, _)) => {
                let _ = stream.set_nodelay(true);
                tokio::spawn(connection(stream, Arc::clone(&shared), slot));
            }
            // Out of file descriptors and the like: wait a little rather than spin.
            Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

async fn connection(stream: TcpStream, shared: Arc<Shared>, _slot: OwnedSemaphorePermit) {
    let limits = shared.limits;
    let io = TokioIo::new(WriteIdle::new(stream, limits.write_idle));
    let service = service_fn(move |req| {
        let shared = Arc::clone(&shared);
        async move { Ok::<_, Infallible>(shared.handle(req).await) }
    });
    let mut http = http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.head_timeout)
        .max_header_size(limits.head_bytes)
        .max_headers(limits.headers)
        .max_buf_size((limits.head_bytes.max(CHUNK)).max(8192));
    // A client that breaks the protocol or times out just loses its connection.
    let _ = http.serve_connection(io, service).await;
}

/// A refusal's status and reason.
type Refusal = (u16, &'static str);

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, Session> {
        self.session.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn now(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Counts a refusal, reports the first few, and answers it (closing the connection, so
    /// an unread body is never drained).
    fn refuse(&self, (code, why): Refusal) -> Reply {
        let nth = self.refused.fetch_add(1, Ordering::Relaxed) + 1;
        if nth <= REFUSALS_REPORTED {
            let _ = self.events.send(Event::Refused { why, nth });
        }
        let mut r = text(code, &format!("refused: {why}"));
        r.headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
        r
    }

    fn host_ok(&self, h: &HeaderMap) -> bool {
        let Some(host) = get(h, "host") else {
            return false;
        };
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

    fn token_ok(&self, h: &HeaderMap, q: Option<&str>) -> bool {
        get(h, "x-token")
            .or_else(|| query(q, "token"))
            .is_some_and(|t| same(t, &self.token))
    }

    /// Whether a POST comes from the page itself: `Origin` (every browser sends it with a
    /// POST) is this server's, and `Sec-Fetch-Site`, when sent, says `same-origin`. One of
    /// the two must be there.
    fn same_origin(h: &HeaderMap) -> bool {
        let host = get(h, "host").unwrap_or_default();
        let origin = h
            .get(header::ORIGIN)
            .map(|o| o.to_str().is_ok_and(|o| o == format!("http://{host}")));
        let site = h
            .get("sec-fetch-site")
            .map(|s| s.to_str().is_ok_and(|s| s == "same-origin"));
        match (origin, site) {
            (None, None) => false,
            (o, s) => o != Some(false) && s != Some(false),
        }
    }

    async fn handle(self: Arc<Self>, req: Request<Incoming>) -> Reply {
        let (parts, body) = req.into_parts();
        let (h, q) = (&parts.headers, parts.uri.query());
        if !self.host_ok(h) {
            return self.refuse((403, "the Host header is not the served address"));
        }
        if !self.token_ok(h, q) {
            return self.refuse((403, "missing or wrong token"));
        }
        if parts.method != Method::POST && !body.is_end_stream() {
            // Only POSTs have bodies here; another's is not drained (it may never end).
            return self.refuse((400, "a request other than POST has a body"));
        }
        let path = parts.uri.path();
        let head = parts.method == Method::HEAD;
        match (&parts.method, path) {
            (&Method::GET | &Method::HEAD, "/") => self.page(),
            (&Method::GET, "/api/questions") => {
                let client = query(q, "client").unwrap_or("default").to_owned();
                self.blocking(move |s, sh| json(&sh.questions(s, &client)))
                    .await
            }
            (&Method::POST, "/api/answer" | "/api/undo") => {
                if !Self::same_origin(h) {
                    return self.refuse((403, "a POST must come from the page (Origin)"));
                }
                let body = match read_body(body, &self.limits).await {
                    Ok(b) => b,
                    Err(refusal) => return self.refuse(refusal),
                };
                if path == "/api/answer" {
                    self.blocking(move |s, sh| sh.answer(s, &body)).await
                } else {
                    self.blocking(move |s, sh| sh.undo(s, &body)).await
                }
            }
            (&Method::GET, "/api/annotators") => {
                self.blocking(|s, _| match s.annotators() {
                    Ok(a) => json(&a),
                    Err(e) => text(500, &format!("cannot fit the annotators: {e}")),
                })
                .await
            }
            (&Method::GET, "/operator") => self.blocking(|s, _| operator(s)).await,
            (&Method::GET, p) if p.starts_with("/api/rollout/") => {
                let id = p.trim_start_matches("/api/rollout/").parse::<usize>().ok();
                match id.and_then(|id| self.rollouts.display(id)) {
                    Some(v) => json(&v),
                    None => text(404, "no such rollout"),
                }
            }
            (&Method::GET | &Method::HEAD, p) => match media_ref(p) {
                Some((id, k)) => self.media(id, k, get(h, "range"), head).await,
                None => text(404, "not found"),
            },
            _ => text(405, "method not allowed"),
        }
    }

    /// Runs `f` on the session, on the blocking pool (an answer waits for the disk).
    async fn blocking(
        self: &Arc<Self>,
        f: impl FnOnce(&mut Session, &Self) -> Reply + Send + 'static,
    ) -> Reply {
        let me = Arc::clone(self);
        tokio::task::spawn_blocking(move || {
            let mut s = me.lock();
            f(&mut s, &me)
        })
        .await
        .unwrap_or_else(|_| text(500, "internal error"))
    }

    fn page(&self) -> Reply {
        let html = PAGE
            .replace("/*STYLE*/", STYLE)
            .replace("/*SCRIPT*/", SCRIPT)
            .replace("__ANNOTATOR__", &script_json(&self.annotator));
        let mut r = reply(200, "text/html; charset=utf-8", html);
        for (k, v) in [
            (
                header::CONTENT_SECURITY_POLICY,
                "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; media-src 'self'; img-src 'self'",
            ),
            (header::CACHE_CONTROL, "no-store"),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ] {
            r.headers_mut().insert(k, HeaderValue::from_static(v));
        }
        r
    }

    fn questions(&self, s: &mut Session, client: &str) -> QuestionsReply {
        QuestionsReply {
            questions: s.questions(client, self.now()),
            status: s.status(),
            strategy: s.config().strategy.name(),
        }
    }

    fn answer(&self, s: &mut Session, body: &[u8]) -> Reply {
        let Ok(a) = serde_json::from_slice::<AnswerBody>(body) else {
            return text(400, "expected {client, annotator, lease, verdict, time_s}");
        };
        let who = Some(a.annotator.as_str()).filter(|s| !s.is_empty());
        match s.answer(&a.client, a.lease, a.verdict, who, a.time_s, self.now()) {
            Ok(status) => {
                let _ = self.events.send(if a.verdict == Verdict::Skip {
                    Event::Skipped(status)
                } else {
                    Event::Answered(status)
                });
                json(&self.questions(s, &a.client))
            }
            Err(e @ SessionError::Store(_)) => {
                text(500, &format!("not saved (the question stays open): {e}"))
            }
            Err(e) => text(409, &e.to_string()),
        }
    }

    fn undo(&self, s: &mut Session, body: &[u8]) -> Reply {
        let Ok(u) = serde_json::from_slice::<UndoBody>(body) else {
            return text(400, "expected {client, annotator}");
        };
        let who = Some(u.annotator.as_str()).filter(|s| !s.is_empty());
        match s.undo(&u.client, who, self.now()) {
            Ok(done) => {
                if let Some(id) = &done {
                    let _ = self.events.send(Event::Undone(id.clone(), s.status()));
                }
                json(&UndoReply {
                    next: self.questions(s, &u.client),
                    undone: done,
                })
            }
            Err(e) => text(500, &format!("not withdrawn: {e}")),
        }
    }

    /// Media `k` of rollout `id`: whole, or the byte range asked for (browsers seek with
    /// ranges, which the page's clock sync relies on), streamed from disk.
    async fn media(&self, id: usize, k: usize, range: Option<&str>, head: bool) -> Reply {
        let Some(m) = self.media.get(id, k).cloned() else {
            return text(404, "no such media");
        };
        let kind = m.content_type;
        let opened = tokio::task::spawn_blocking(move || m.open()).await;
        let Ok(Ok((mut file, len))) = opened else {
            return text(404, "media unreadable");
        };
        let (code, start, end) = match range.map_or(Range::Whole, |r| byte_range(r, len)) {
            Range::Whole => (200, 0, len),
            Range::Part(a, b) => (206, a, b + 1),
            Range::Unsatisfiable => {
                let mut r = text(416, "range not satisfiable");
                if let Ok(v) = HeaderValue::from_str(&format!("bytes */{len}")) {
                    r.headers_mut().insert(header::CONTENT_RANGE, v);
                }
                return r;
            }
        };
        if start > 0 && file.seek(SeekFrom::Start(start)).is_err() {
            return text(500, "media unreadable");
        }
        let body = if head {
            Out::Bytes(None)
        } else {
            Out::File {
                file: tokio::fs::File::from_std(file),
                left: end - start,
                buf: vec![0; CHUNK].into_boxed_slice(),
            }
        };
        let mut r = Response::new(body);
        *r.status_mut() = StatusCode::from_u16(code).unwrap_or(StatusCode::OK);
        let mut headers = vec![
            (header::CONTENT_TYPE, kind.to_owned()),
            (header::ACCEPT_RANGES, "bytes".to_owned()),
            (header::CONTENT_LENGTH, (end - start).to_string()),
        ];
        if code == 206 {
            let range = format!("bytes {start}-{}/{len}", end - 1);
            headers.push((header::CONTENT_RANGE, range));
        }
        for (k, v) in headers {
            if let Ok(v) = HeaderValue::from_str(&v) {
                r.headers_mut().insert(k, v);
            }
        }
        r
    }
}

/// `/video/<id>` (media 0) or `/media/<id>/<k>`.
/// The operator page ([`crate::operator`]), with the page's security headers.
fn operator(s: &Session) -> Reply {
    let Ok(annotators) = s.annotators() else {
        return text(500, "cannot fit the annotators");
    };
    let html = crate::operator::operator_html(&s.status(), &annotators);
    let mut r = reply(200, "text/html; charset=utf-8", html);
    for (k, v) in [
        (
            header::CONTENT_SECURITY_POLICY,
            "default-src 'none'; style-src 'unsafe-inline'",
        ),
        (header::CACHE_CONTROL, "no-store"),
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
    ] {
        r.headers_mut().insert(k, HeaderValue::from_static(v));
    }
    r
}

fn media_ref(path: &str) -> Option<(usize, usize)> {
    if let Some(id) = path.strip_prefix("/video/") {
        return Some((id.parse().ok()?, 0));
    }
    let (id, k) = path.strip_prefix("/media/")?.split_once('/')?;
    Some((id.parse().ok()?, k.parse().ok()?))
}

/// Reads a request body of at most `limits.body_bytes`, refusing a larger `Content-Length`
/// before reading anything, a larger body while it streams, and a body slower than
/// `limits.body_timeout`.
async fn read_body(body: Incoming, limits: &Limits) -> Result<Bytes, Refusal> {
    const TOO_LARGE: Refusal = (413, "the request body is too large");
    if body.size_hint().lower() > limits.body_bytes as u64 {
        return Err(TOO_LARGE);
    }
    let collect = Limited::new(body, limits.body_bytes).collect();
    match tokio::time::timeout(limits.body_timeout, collect).await {
        Err(_) => Err((408, "the request body did not arrive in time")),
        Ok(Err(e)) if e.is::<LengthLimitError>() => Err(TOO_LARGE),
        Ok(Err(_)) => Err((400, "the request body broke off")),
        Ok(Ok(c)) => Ok(c.to_bytes()),
    }
}

/// What a `Range` header asks of a representation (RFC 9110 section 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Range {
    /// No usable range (absent, malformed, several ranges, another unit): send it all (200).
    Whole,
    /// The inclusive byte range `a..=b` (206).
    Part(u64, u64),
    /// A valid range that selects nothing of it (416).
    Unsatisfiable,
}

/// The [`Range`] of a `Range: bytes=a-b` header (`a-` and `-n` too) on `len` bytes. A server
/// may ignore ranges it does not serve (several ranges, another unit), so those are `Whole`.
fn byte_range(header: &str, len: u64) -> Range {
    let Some((unit, spec)) = header.trim().split_once('=') else {
        return Range::Whole;
    };
    if !unit.trim().eq_ignore_ascii_case("bytes") || spec.contains(',') {
        return Range::Whole;
    }
    let Some((a, b)) = spec.split_once('-') else {
        return Range::Whole;
    };
    let num = |s: &str| -> Option<u64> {
        let s = s.trim();
        (!s.is_empty() && s.bytes().all(|c| c.is_ascii_digit()))
            .then(|| s.parse().ok())
            .flatten()
    };
    match (a.trim(), b.trim()) {
        ("", n) => match num(n) {
            None => Range::Whole,
            // A suffix of a zero-length representation, or of zero bytes, selects nothing.
            Some(0) => Range::Unsatisfiable,
            Some(_) if len == 0 => Range::Whole,
            Some(n) => Range::Part(len.saturating_sub(n), len - 1),
        },
        (a, b) => {
            let (Some(first), last) = (num(a), num(b)) else {
                return Range::Whole;
            };
            if !b.is_empty() && last.is_none_or(|l| l < first) {
                return Range::Whole; // invalid: ignored
            }
            if first >= len {
                return Range::Unsatisfiable;
            }
            Range::Part(first, last.unwrap_or(u64::MAX).min(len - 1))
        }
    }
}

/// A TCP stream that fails a write which has made no progress for `idle` (a client that
/// stopped reading its reply), so it cannot hold a connection slot for ever.
struct WriteIdle {
    inner: TcpStream,
    idle: Duration,
    timer: Pin<Box<tokio::time::Sleep>>,
    armed: bool,
}

impl WriteIdle {
    fn new(inner: TcpStream, idle: Duration) -> Self {
        Self {
            inner,
            idle,
            timer: Box::pin(tokio::time::sleep(idle)),
            armed: false,
        }
    }

    fn track<T>(&mut self, cx: &mut Context<'_>, p: Poll<io::Result<T>>) -> Poll<io::Result<T>> {
        if p.is_ready() {
            self.armed = false;
            return p;
        }
        if !self.armed {
            self.armed = true;
            let deadline = tokio::time::Instant::now() + self.idle;
            self.timer.as_mut().reset(deadline);
        }
        if self.timer.as_mut().poll(cx).is_ready() {
            return Poll::Ready(Err(io::ErrorKind::TimedOut.into()));
        }
        Poll::Pending
    }
}

impl AsyncRead for WriteIdle {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        // Reads are bounded by hyper's head timeout and the body timeout.
        Pin::new(&mut self.get_mut().inner).poll_read(cx, buf)
    }
}

impl AsyncWrite for WriteIdle {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let me = self.get_mut();
        let p = Pin::new(&mut me.inner).poll_write(cx, buf);
        me.track(cx, p)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let me = self.get_mut();
        let p = Pin::new(&mut me.inner).poll_write_vectored(cx, bufs);
        me.track(cx, p)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let me = self.get_mut();
        let p = Pin::new(&mut me.inner).poll_flush(cx);
        me.track(cx, p)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let me = self.get_mut();
        let p = Pin::new(&mut me.inner).poll_shutdown(cx);
        me.track(cx, p)
    }
}

/// A missing or irregular media file is the rollouts' fault; binding and the token are the run's.
impl tp2p_fault::Classify for ServerError {
    fn fault(&self) -> tp2p_fault::Fault {
        match self {
            Self::Session(s) => s.fault(),
            Self::Media(m) => m.fault(),
            Self::Bind { .. } | Self::Token(_) => tp2p_fault::Fault::Run,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_ranges_per_rfc_9110() {
        use Range::{Part, Unsatisfiable, Whole};
        assert_eq!(byte_range("bytes=0-", 10), Part(0, 9));
        assert_eq!(byte_range("bytes=2-4", 10), Part(2, 4));
        assert_eq!(byte_range("bytes=5-100", 10), Part(5, 9));
        assert_eq!(byte_range("bytes=-3", 10), Part(7, 9));
        assert_eq!(byte_range("bytes=-30", 10), Part(0, 9));
        assert_eq!(byte_range("Bytes = 9-9", 10), Part(9, 9));
        // Past the end, or nothing of it: 416.
        assert_eq!(byte_range("bytes=10-", 10), Unsatisfiable);
        assert_eq!(byte_range("bytes=12-20", 10), Unsatisfiable);
        assert_eq!(byte_range("bytes=0-", 0), Unsatisfiable);
        assert_eq!(byte_range("bytes=-0", 10), Unsatisfiable);
        // Invalid, several ranges or another unit: ignored (the whole representation).
        assert_eq!(byte_range("bytes=9-2", 10), Whole);
        assert_eq!(byte_range("bytes=a-", 10), Whole);
        assert_eq!(byte_range("bytes=+1-2", 10), Whole);
        assert_eq!(byte_range("bytes=0-1,4-5", 10), Whole);
        assert_eq!(byte_range("items=0-1", 10), Whole);
        assert_eq!(byte_range("bytes=-", 10), Whole);
        assert_eq!(byte_range("bytes=99999999999999999999-", 10), Whole);
    }

    #[test]
    fn query_values_and_constant_time_equality() {
        assert_eq!(query(Some("client=c1&token=t"), "token"), Some("t"));
        assert_eq!(query(Some("client=c1"), "token"), None);
        assert_eq!(query(None, "token"), None);
        assert!(same("abc", "abc") && !same("abc", "abd") && !same("abc", "ab"));
        assert_eq!(media_ref("/video/3"), Some((3, 0)));
        assert_eq!(media_ref("/media/3/7"), Some((3, 7)));
        assert_eq!(media_ref("/media/3/../x"), None);
        assert_eq!(media_ref("/video/x"), None);
    }

    #[test]
    fn operator_text_cannot_close_the_script() {
        let evil = "</script><script>alert(1)</script><!-- & \u{2028}";
        let js = script_json(evil);
        assert!(
            !js.contains('<') && !js.contains('>') && !js.contains('&'),
            "{js}"
        );
        assert!(!js.contains('\u{2028}'));
        // Still the same string to a JSON (and so JavaScript) parser.
        assert_eq!(serde_json::from_str::<String>(&js).unwrap(), evil);
    }

    #[test]
    fn a_post_must_come_from_the_page() {
        let h = |pairs: &[(&'static str, &'static str)]| {
            let mut m = HeaderMap::new();
            m.insert("host", HeaderValue::from_static("127.0.0.1:8000"));
            for (k, v) in pairs {
                m.insert(*k, HeaderValue::from_static(v));
            }
            m
        };
        assert!(Shared::same_origin(&h(&[(
            "origin",
            "http://127.0.0.1:8000"
        )])));
        assert!(Shared::same_origin(&h(&[(
            "sec-fetch-site",
            "same-origin"
        )])));
        assert!(Shared::same_origin(&h(&[
            ("origin", "http://127.0.0.1:8000"),
            ("sec-fetch-site", "same-origin")
        ])));
        assert!(!Shared::same_origin(&h(&[])));
        assert!(!Shared::same_origin(&h(&[(
            "origin",
            "http://evil.example"
        )])));
        assert!(!Shared::same_origin(&h(&[("origin", "null")])));
        assert!(!Shared::same_origin(&h(&[(
            "sec-fetch-site",
            "cross-site"
        )])));
        assert!(!Shared::same_origin(&h(&[
            ("origin", "http://evil.example"),
            ("sec-fetch-site", "same-origin")
        ])));
    }
}
