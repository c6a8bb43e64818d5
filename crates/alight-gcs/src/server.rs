//! The HTTP and WebSocket server: the embedded page, `/api/hello` (what is being shown),
//! `/api/replay` and `/api/frame/{i}` (a recording), `/ws` (a live flight's messages out, the
//! operator's controls in).
//!
//! Security: with a token every request must carry it (`?token=` or `Authorization: Bearer`);
//! an address other than loopback is refused without one. Without a token the `Host` header
//! must name the loopback address (a page elsewhere cannot reach the station through a name
//! that resolves to it), and a WebSocket's `Origin`, when sent, must be the station itself (a
//! page elsewhere cannot send controls).

use crate::pace::{Gate, Offer, Pace, Stream, FRAME_GAP, TICK_GAP};
use crate::station::{Control, ControlRequest, Outgoing, Station};
use crate::{page, GcsError};
use axum::body::Body;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{ConnectInfo, Path, RawQuery, Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde::Deserialize;
use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use tokio::sync::broadcast::error::RecvError;

/// Largest message a browser may send that is read, bytes (a control is tens of bytes).
pub const MAX_CONTROL_BYTES: usize = 1024;

/// Longest the server waits, when it stops, for its sessions to close their sockets.
const CLOSE_WAIT: std::time::Duration = std::time::Duration::from_secs(1);

/// Largest WebSocket message accepted at all, bytes; a larger one closes that socket.
const MAX_WS_BYTES: usize = 64 * 1024;

/// A running server; it stops when dropped.
pub struct Server {
    addr: SocketAddr,
    station: Station,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Serves `station` on `addr` (port 0: any free port) from a thread of its own.
    ///
    /// # Errors
    /// [`GcsError::TokenNeeded`] for an address other than loopback without a token,
    /// [`GcsError::Bind`] when the address cannot be bound, [`GcsError::Io`] when the runtime
    /// cannot start.
    pub fn start(station: Station, addr: SocketAddr) -> Result<Server, GcsError> {
        if !addr.ip().is_loopback() && station.shared.token.is_none() {
            return Err(GcsError::TokenNeeded { addr });
        }
        let listener =
            std::net::TcpListener::bind(addr).map_err(|source| GcsError::Bind { addr, source })?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let app = router(station.clone());
        let sessions = station.clone();
        let thread = std::thread::Builder::new()
            .name("alight-gcs".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let listener = match tokio::net::TcpListener::from_std(listener) {
                        Ok(l) => l,
                        Err(e) => {
                            eprintln!("alight gcs: {addr}: {e}");
                            return;
                        }
                    };
                    let app = app.into_make_service_with_connect_info::<SocketAddr>();
                    let served = axum::serve(listener, app).with_graceful_shutdown(async {
                        let _ = stopped.await;
                    });
                    if let Err(e) = served.await {
                        eprintln!("alight gcs: {addr}: {e}");
                    }
                    // the sessions send their browsers the Close they were given, briefly
                    let closing = tokio::time::Instant::now();
                    while sessions.shared.clients.load(Ordering::Relaxed) > 0
                        && closing.elapsed() < CLOSE_WAIT
                    {
                        tokio::time::sleep(std::time::Duration::from_millis(5)).await;
                    }
                })
            })?;
        Ok(Server {
            addr,
            station,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    /// The address served.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        // every browser is told the station closes (a relay tells that from a lost link)
        self.station.close();
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        // a socket still open after CLOSE_WAIT ends with the runtime
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn router(station: Station) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", page::INDEX) }),
        )
        .route(
            "/gcs.js",
            get(|| async { asset("text/javascript", page::SCRIPT) }),
        )
        .route("/gcs.css", get(|| async { asset("text/css", page::STYLE) }))
        .route("/api/hello", get(hello))
        .route("/api/replay", get(replay))
        .route("/api/frame/{i}", get(frame))
        .route("/ws", get(websocket))
        .layer(middleware::from_fn_with_state(station.clone(), authorise))
        .with_state(station)
}

fn asset(kind: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, kind)], body).into_response()
}

/// The token a request carries, in its query or its `Authorization` header.
fn token_of(req: &Request) -> Option<String> {
    let from_query = req.uri().query().and_then(|q| {
        q.split('&')
            .find_map(|kv| kv.strip_prefix("token="))
            .map(str::to_string)
    });
    from_query.or_else(|| {
        req.headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::to_string)
    })
}

/// Equal strings, in a time that does not depend on where they differ.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

fn host_is_loopback(host: &str) -> bool {
    let name = match host.rsplit_once(':') {
        Some((n, port)) if port.bytes().all(|b| b.is_ascii_digit()) => n,
        _ => host,
    };
    matches!(name, "127.0.0.1" | "localhost" | "[::1]")
}

async fn authorise(State(station): State<Station>, req: Request, next: Next) -> Response {
    let refuse = |why: &str| (StatusCode::FORBIDDEN, format!("{why}\n")).into_response();
    match &station.shared.token {
        Some(t) => {
            if !token_of(&req).is_some_and(|given| same(&given, t)) {
                return refuse("a token is needed: open the page as /?token=...");
            }
        }
        None => {
            let host = req
                .headers()
                .get(header::HOST)
                .and_then(|h| h.to_str().ok());
            if !host.is_some_and(host_is_loopback) {
                return refuse("this station serves its loopback address only");
            }
        }
    }
    next.run(req).await
}

async fn hello(State(station): State<Station>) -> Response {
    axum::Json(station.hello()).into_response()
}

async fn replay(State(station): State<Station>) -> Response {
    let Some(r) = &station.shared.recording else {
        return (StatusCode::NOT_FOUND, "not a replay\n").into_response();
    };
    let frames: Vec<&serde_json::Value> = r.frames.iter().map(|(h, _)| h).collect();
    axum::Json(serde_json::json!({ "ticks": r.ticks, "frames": frames })).into_response()
}

async fn frame(State(station): State<Station>, Path(i): Path<String>) -> Response {
    let jpeg = station.shared.recording.as_ref().and_then(|r| {
        let i: usize = i.strip_suffix(".jpg").unwrap_or(&i).parse().ok()?;
        r.frames.get(i).map(|(_, j)| j.clone())
    });
    match jpeg {
        Some(j) => ([(header::CONTENT_TYPE, "image/jpeg")], Body::from(j)).into_response(),
        None => (StatusCode::NOT_FOUND, "no such frame\n").into_response(),
    }
}

/// The `Origin` of a WebSocket is the station itself (or absent: not a browser page).
fn same_origin(headers: &HeaderMap) -> bool {
    let Some(origin) = headers.get(header::ORIGIN).and_then(|o| o.to_str().ok()) else {
        return true;
    };
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    let origin_host = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"));
    matches!((origin_host, host), (Some(o), Some(h)) if o == h)
}

async fn websocket(
    State(station): State<Station>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
    ws: WebSocketUpgrade,
) -> Response {
    if !same_origin(&headers) {
        return (StatusCode::FORBIDDEN, "another site's page\n").into_response();
    }
    // `stream=all`: every tick and frame, unpaced (a relay, which paces its own browsers)
    let pace = if query.is_some_and(|q| q.split('&').any(|kv| kv == "stream=all")) {
        Pace::Every
    } else {
        Pace::Browser
    };
    ws.max_message_size(MAX_WS_BYTES)
        .on_upgrade(move |socket| session(socket, station, peer, pace))
}

/// What a browser sends.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FromBrowser {
    control: Control,
    id: u64,
}

/// One browser's WebSocket: the station's messages out (ticks and frames at `pace`),
/// controls in.
async fn session(mut socket: WebSocket, station: Station, peer: SocketAddr, pace: Pace) {
    let shared = &station.shared;
    let mut rx = shared.tx.subscribe();
    shared.clients.fetch_add(1, Ordering::Relaxed);
    let mut out = Paced::new(pace);
    let history = Message::Text(station.history().into());
    if socket.send(history).await.is_ok() {
        loop {
            let due = out.due_at();
            tokio::select! {
                m = socket.recv() => match m {
                    Some(Ok(Message::Text(t))) => {
                        let reply = take(&station, peer, t.as_str());
                        if socket.send(Message::Text(reply.into())).await.is_err() {
                            break;
                        }
                    }
                    Some(Ok(Message::Binary(b))) => {
                        shared.dropped.fetch_add(1, Ordering::Relaxed);
                        eprintln!("alight gcs: {peer}: dropped a binary message ({} bytes)", b.len());
                    }
                    Some(Ok(Message::Close(_))) | None => break,
                    Some(Ok(_)) => {}
                    Some(Err(e)) => {
                        eprintln!("alight gcs: {peer}: {e}");
                        break;
                    }
                },
                got = rx.recv() => match got {
                    Ok(m) => {
                        let last = matches!(m.message, Message::Close(_));
                        let (now_out, superseded) = out.offer(tokio::time::Instant::now(), m);
                        if superseded {
                            shared.superseded.fetch_add(1, Ordering::Relaxed);
                        }
                        if !send_all(&mut socket, now_out).await || last {
                            break;
                        }
                    }
                    Err(RecvError::Lagged(n)) => {
                        shared.skipped.fetch_add(n, Ordering::Relaxed);
                    }
                    Err(RecvError::Closed) => break,
                },
                _ = sleep_until(due), if due.is_some() => {
                    let now_out = out.take_due(tokio::time::Instant::now());
                    if !send_all(&mut socket, now_out).await {
                        break;
                    }
                }
            }
        }
    }
    shared.clients.fetch_sub(1, Ordering::Relaxed);
}

/// Sleeps until `at` (forever for `None`; the select's guard keeps that branch off then).
async fn sleep_until(at: Option<tokio::time::Instant>) {
    match at {
        Some(t) => tokio::time::sleep_until(t).await,
        None => std::future::pending().await,
    }
}

/// Sends `messages` in order; false when the socket is gone.
async fn send_all(socket: &mut WebSocket, messages: Batch) -> bool {
    for m in messages.into_iter().flatten() {
        if socket.send(m).await.is_err() {
            return false;
        }
    }
    true
}

/// The messages to send at once, in order (at most a held tick, a held frame and the one that
/// came): no allocation a message.
type Batch = [Option<Message>; 3];

/// A browser's outgoing messages: ticks and frames through their gates at a browser's pace,
/// events at once (after whatever the gates hold, so that the order published is the order
/// seen).
struct Paced {
    gates: Option<(Gate<Message>, Gate<Message>)>,
}

impl Paced {
    fn new(pace: Pace) -> Self {
        Paced {
            gates: (pace == Pace::Browser).then(|| (Gate::new(TICK_GAP), Gate::new(FRAME_GAP))),
        }
    }

    /// What to send now for `m` arriving at `now`, and whether it superseded a held message.
    fn offer(&mut self, now: tokio::time::Instant, m: Outgoing) -> (Batch, bool) {
        let Some((ticks, frames)) = &mut self.gates else {
            return ([Some(m.message), None, None], false);
        };
        let gate = match m.stream {
            Stream::Tick => ticks,
            Stream::Frame => frames,
            Stream::Event => {
                return (
                    [ticks.flush(now), frames.flush(now), Some(m.message)],
                    false,
                );
            }
        };
        match gate.offer(now, m.message) {
            Offer::Send(m) => ([Some(m), None, None], false),
            Offer::Held { replaced } => ([None, None, None], replaced),
        }
    }

    /// When the earliest held message is due.
    fn due_at(&self) -> Option<tokio::time::Instant> {
        let (ticks, frames) = self.gates.as_ref()?;
        match (ticks.due_at(), frames.due_at()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The held messages due at `now`.
    fn take_due(&mut self, now: tokio::time::Instant) -> Batch {
        let Some((ticks, frames)) = &mut self.gates else {
            return [None, None, None];
        };
        [ticks.take_due(now), frames.take_due(now), None]
    }
}

/// A browser's message: a control queued for the flight, or dropped with a log line. The
/// reply names which.
fn take(station: &Station, peer: SocketAddr, text: &str) -> String {
    let drop = |why: String| {
        station.shared.dropped.fetch_add(1, Ordering::Relaxed);
        eprintln!("alight gcs: {peer}: dropped a message: {why}");
        serde_json::json!({ "kind": "refused", "reason": why }).to_string()
    };
    if text.len() > MAX_CONTROL_BYTES {
        return drop(format!("{} bytes, over {MAX_CONTROL_BYTES}", text.len()));
    }
    let m: FromBrowser = match serde_json::from_str(text) {
        Ok(m) => m,
        Err(e) => return drop(format!("not a control ({e})")),
    };
    if !station.shared.accepts_controls {
        return drop(format!("{:?}: this station takes no controls", m.control));
    }
    station.queue_control(ControlRequest {
        control: m.control,
        id: m.id,
    });
    serde_json::json!({ "kind": "ack", "id": m.id, "control": m.control }).to_string()
}
