//! What the station's tests share: a live station on loopback, a WebSocket client.

#![allow(dead_code)]

use alight_gcs::{Server, Station};
use futures_util::StreamExt;
use serde_json::json;
use std::net::SocketAddr;
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::{Error as WsError, Message};

pub fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().unwrap()
}

pub fn live(token: Option<&str>) -> (Station, Server) {
    let station = Station::live(json!({"what": "test"}), token.map(str::to_string));
    let server = Server::start(station.clone(), loopback()).unwrap();
    (station, server)
}

pub type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

pub async fn connect(
    addr: SocketAddr,
    query: &str,
    origin: Option<&str>,
) -> Result<Socket, WsError> {
    let mut req = format!("ws://{addr}/ws{query}").into_client_request()?;
    if let Some(o) = origin {
        req.headers_mut().insert("Origin", o.parse().unwrap());
    }
    tokio_tungstenite::connect_async(req).await.map(|(s, _)| s)
}

pub async fn next_text(ws: &mut Socket) -> serde_json::Value {
    loop {
        match tokio::time::timeout(Duration::from_secs(5), ws.next()).await {
            Ok(Some(Ok(Message::Text(t)))) => return serde_json::from_str(&t).unwrap(),
            Ok(Some(Ok(Message::Ping(_) | Message::Pong(_)))) => continue,
            other => panic!("no text message: {other:?}"),
        }
    }
}
