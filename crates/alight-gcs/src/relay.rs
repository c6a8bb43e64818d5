//! A station relayed from another process's: `alight gcs --attach URL` connects to a flight's
//! station (`alight simulate --gcs`, `alight fly --gcs`) as one browser would, serves what it
//! publishes to browsers of its own (on its own address, with its own token) and sends their
//! controls to the flight. However many watch, the flight serves one socket; and a flight that
//! serves loopback only can be watched from beyond its machine through a relay that has a token.

use crate::station::Station;
use crate::GcsError;
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio_tungstenite::tungstenite::Message;

/// Longest wait for a flight's station to open its socket and send its first message.
const ATTACH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// The WebSocket address of the station at `url`: `http://HOST:PORT/` as `alight simulate`
/// prints it (with its `?token=T`), `HOST:PORT`, or the socket's own `ws://HOST:PORT/ws`.
///
/// # Errors
/// [`GcsError::Attach`] for anything else (another scheme, no port).
pub fn websocket_url(url: &str) -> Result<String, GcsError> {
    let bad = |why: &str| GcsError::Attach {
        url: url.to_string(),
        reason: why.to_string(),
    };
    let rest = match url.split_once("://") {
        Some(("http" | "ws", rest)) => rest,
        Some((scheme, _)) => return Err(bad(&format!("{scheme}: use http:// or ws://"))),
        None => url,
    };
    let (host, path) = rest.split_at(rest.find(['/', '?']).unwrap_or(rest.len()));
    let port_ok = host
        .rsplit_once(':')
        .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok());
    if !port_ok {
        return Err(bad("no HOST:PORT"));
    }
    let query = path.split_once('?').map(|(_, q)| q);
    let path = path.split('?').next().unwrap_or("");
    if !matches!(path, "" | "/" | "/ws") {
        return Err(bad(&format!("{path}: not a station's page or socket")));
    }
    Ok(match query {
        Some(q) => format!("ws://{host}/ws?{q}"),
        None => format!("ws://{host}/ws"),
    })
}

/// The socket address `ws` asking for every message, not a browser's pace
/// ([`pace`](crate::pace)).
fn every_message(ws: &str) -> String {
    let join = if ws.contains('?') { '&' } else { '?' };
    format!("{ws}{join}stream=all")
}

/// What a relay passed on, counted when the flight's station closed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RelayStats {
    /// Ticks, frames and events received from the flight and published.
    pub relayed: u64,
    /// Controls sent to the flight.
    pub controls: u64,
    /// Controls the flight's station refused.
    pub refused: u64,
}

/// A flight's station, attached: its socket open and its first message read.
pub struct Upstream {
    url: String,
    runtime: tokio::runtime::Runtime,
    socket: Socket,
    hello: Value,
    ticks: Vec<Value>,
}

impl Upstream {
    /// Connects to the station at `url` (as [`websocket_url`] reads it) and reads what it tells
    /// a browser first: what flies, and the last minute of ticks.
    ///
    /// # Errors
    /// [`GcsError::Attach`] when it cannot be reached, refuses the socket (a wrong token), or
    /// is not a live flight's station (a replay takes no controls: open it directly).
    pub fn attach(url: &str) -> Result<Upstream, GcsError> {
        Upstream::attach_within(url, ATTACH_TIMEOUT)
    }

    /// [`attach`](Self::attach), waiting at most `timeout` for the socket and its first message.
    ///
    /// # Errors
    /// As [`attach`](Self::attach), and [`GcsError::Attach`] when `timeout` passes first.
    pub fn attach_within(url: &str, timeout: std::time::Duration) -> Result<Upstream, GcsError> {
        // every tick and frame: the relay's own server paces its browsers
        let ws = every_message(&websocket_url(url)?);
        let fail = |reason: String| GcsError::Attach {
            url: url.to_string(),
            reason,
        };
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let opening = async {
            let (mut socket, _) = tokio_tungstenite::connect_async(ws.as_str())
                .await
                .map_err(|e| fail(e.to_string()))?;
            loop {
                match socket.next().await {
                    Some(Ok(Message::Text(t))) => break Ok((socket, t.to_string())),
                    Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
                    Some(Ok(m)) => break Err(fail(format!("began with {m:?}, not its history"))),
                    Some(Err(e)) => break Err(fail(e.to_string())),
                    None => break Err(fail("closed before its first message".into())),
                }
            }
        };
        let (socket, first) = runtime
            .block_on(async { tokio::time::timeout(timeout, opening).await })
            .map_err(|_| fail(format!("no answer in {:.1} s", timeout.as_secs_f64())))??;
        let first: Value = serde_json::from_str(&first)
            .map_err(|e| fail(format!("its first message is not JSON ({e})")))?;
        if first["kind"] != "history" || !first["hello"].is_object() {
            return Err(fail("its first message is not a station's history".into()));
        }
        if first["hello"]["mode"] != "live" {
            return Err(fail("not a live flight (open a replay directly)".into()));
        }
        Ok(Upstream {
            url: url.to_string(),
            runtime,
            socket,
            hello: first["hello"].clone(),
            ticks: first["ticks"].as_array().cloned().unwrap_or_default(),
        })
    }

    /// What the flight's station says of itself (`/api/hello`: what flies, the camera's size).
    pub fn hello(&self) -> &Value {
        &self.hello
    }

    /// Publishes the flight's last minute, then everything its station sends, to `station`,
    /// and sends the controls `station` takes to the flight, until the flight's station closes.
    ///
    /// # Errors
    /// [`GcsError::Attach`] when the socket fails before the flight's station closes it.
    pub fn relay(self, station: &Station) -> Result<RelayStats, GcsError> {
        let Upstream {
            url,
            runtime,
            mut socket,
            ticks,
            ..
        } = self;
        let mut stats = RelayStats::default();
        for t in &ticks {
            republish_text(station, t, t.to_string(), &mut stats);
        }
        let lost = |e: tokio_tungstenite::tungstenite::Error| GcsError::Attach {
            url: url.clone(),
            reason: format!("lost: {e}"),
        };
        runtime.block_on(async {
            loop {
                tokio::select! {
                    m = socket.next() => match m {
                        Some(Ok(Message::Text(t))) => match serde_json::from_str::<Value>(&t) {
                            Ok(v) => republish_text(station, &v, t.to_string(), &mut stats),
                            Err(e) => eprintln!("alight gcs: {url}: not JSON, dropped ({e})"),
                        },
                        Some(Ok(Message::Binary(b))) => {
                            stats.relayed += 1;
                            station.publish_frame_message(b);
                        }
                        Some(Ok(Message::Close(_))) | None => return Ok(stats),
                        Some(Ok(_)) => {}
                        Some(Err(e)) => return Err(lost(e)),
                    },
                    () = station.control_queued() => {
                        for c in station.take_controls() {
                            let m = json!({"control": c.control, "id": c.id}).to_string();
                            socket.send(Message::Text(m.into())).await.map_err(lost)?;
                            stats.controls += 1;
                        }
                    }
                }
            }
        })
    }
}

/// One text message of the flight's station (`m`, as `text`), published to `station` as the
/// flight sent it: ticks (kept for late joiners) and events; the flight's answers to controls
/// are the relay's own.
fn republish_text(station: &Station, m: &Value, text: String, stats: &mut RelayStats) {
    match m["kind"].as_str() {
        Some("tick") => match m["time_s"].as_f64() {
            Some(time_s) if time_s.is_finite() => {
                station.publish_tick_text(time_s, text);
                stats.relayed += 1;
            }
            _ => eprintln!("alight gcs: a tick without its time, dropped"),
        },
        Some("event") => {
            station.publish_event_text(text);
            stats.relayed += 1;
        }
        Some("refused") => {
            // the relay acknowledged the control; the operator is told that the flight did not
            stats.refused += 1;
            let why = m["reason"].as_str().unwrap_or("no reason given");
            eprintln!("alight gcs: the flight's station refused a control: {why}");
            station.publish_event(&json!({
                "text": format!("the flight's station refused a control: {why}")
            }));
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_station_s_printed_url_its_address_and_its_socket_name_the_same_socket() {
        for (given, want) in [
            ("http://127.0.0.1:8080/", "ws://127.0.0.1:8080/ws"),
            (
                "http://127.0.0.1:8080/?token=abc",
                "ws://127.0.0.1:8080/ws?token=abc",
            ),
            ("127.0.0.1:8080", "ws://127.0.0.1:8080/ws"),
            ("ws://[::1]:9/ws?token=t", "ws://[::1]:9/ws?token=t"),
            ("localhost:80?token=x", "ws://localhost:80/ws?token=x"),
        ] {
            assert_eq!(websocket_url(given).unwrap(), want, "{given}");
        }
        assert_eq!(
            every_message("ws://127.0.0.1:8080/ws?token=abc"),
            "ws://127.0.0.1:8080/ws?token=abc&stream=all"
        );
        assert_eq!(
            every_message("ws://127.0.0.1:8080/ws"),
            "ws://127.0.0.1:8080/ws?stream=all"
        );
        for bad in [
            "https://127.0.0.1:8080/",
            "127.0.0.1",
            ":8080",
            "127.0.0.1:99999",
            "http://127.0.0.1:8080/api/hello",
        ] {
            assert!(websocket_url(bad).is_err(), "{bad}");
        }
    }
}
