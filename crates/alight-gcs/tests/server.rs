//! The station's server on loopback, from the outside: raw HTTP for the page and its guards, a
//! WebSocket client for the live stream and the controls.

mod common;

use alight_gcs::overlay::Overlay;
use alight_gcs::{Control, ControlRequest, FrameHeader, GcsError, Recording, Server, Station};
use common::{connect, live, loopback, next_text, Socket};
use futures_util::{SinkExt, StreamExt};
use serde_json::json;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;
use tokio_tungstenite::tungstenite::{Error as WsError, Message};

/// GET `path` with `headers` (a Host header naming the server unless one is given): the status
/// and the body.
fn get(addr: SocketAddr, path: &str, headers: &[(&str, &str)]) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    let mut req = format!("GET {path} HTTP/1.1\r\nConnection: close\r\n");
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        req += &format!("Host: {addr}\r\n");
    }
    for (k, v) in headers {
        req += &format!("{k}: {v}\r\n");
    }
    req += "\r\n";
    s.write_all(req.as_bytes()).unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    let mut body = raw[split + 4..].to_vec();
    if head
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked")
    {
        body = unchunk(&body);
    }
    (status, body)
}

fn unchunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let eol = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let n = usize::from_str_radix(std::str::from_utf8(&b[..eol]).unwrap().trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + n]);
        b = &b[eol + 4 + n..];
    }
}

fn refused_with(r: Result<Socket, WsError>) -> Option<u16> {
    match r {
        Err(WsError::Http(resp)) => Some(resp.status().as_u16()),
        _ => None,
    }
}

#[test]
fn an_address_beyond_loopback_needs_a_token_and_is_not_bound_without_one() {
    let station = Station::live(json!({}), None);
    let r = Server::start(station, "0.0.0.0:0".parse().unwrap());
    assert!(matches!(r, Err(GcsError::TokenNeeded { .. })));
    assert!(alight_gcs::check_token("a-Good_token.1~").is_ok());
    for bad in ["", "has space", "semi;colon", "a&b=c"] {
        assert!(alight_gcs::check_token(bad).is_err(), "{bad:?}");
    }
}

#[tokio::test]
async fn with_a_token_every_request_and_websocket_must_carry_it() {
    let (_station, server) = live(Some("s3cret"));
    let a = server.addr();
    assert_eq!(get(a, "/", &[]).0, 403);
    assert_eq!(get(a, "/?token=wrong", &[]).0, 403);
    assert_eq!(get(a, "/?token=s3cre", &[]).0, 403);
    assert_eq!(get(a, "/api/hello", &[]).0, 403);
    let (status, body) = get(a, "/?token=s3cret", &[]);
    assert_eq!(status, 200);
    assert!(String::from_utf8_lossy(&body).contains("gcs.js"));
    assert_eq!(
        get(a, "/gcs.js", &[("Authorization", "Bearer s3cret")]).0,
        200
    );
    assert_eq!(refused_with(connect(a, "", None).await), Some(403));
    assert_eq!(
        refused_with(connect(a, "?token=nope", None).await),
        Some(403)
    );
    assert!(connect(a, "?token=s3cret", None).await.is_ok());
}

#[tokio::test]
async fn without_a_token_only_the_loopback_host_and_its_own_pages_are_served() {
    let (_station, server) = live(None);
    let a = server.addr();
    assert_eq!(get(a, "/", &[]).0, 200);
    let port = a.port();
    assert_eq!(
        get(a, "/", &[("Host", &format!("localhost:{port}"))]).0,
        200
    );
    // a name that resolves here (DNS rebinding) is not the station's
    assert_eq!(
        get(a, "/", &[("Host", &format!("evil.example:{port}"))]).0,
        403
    );
    assert_eq!(get(a, "/api/hello", &[("Host", "evil.example")]).0, 403);
    // another site's page cannot open the WebSocket (and so cannot send controls)
    let evil = connect(a, "", Some("http://evil.example")).await;
    assert_eq!(refused_with(evil), Some(403));
    assert!(connect(a, "", Some(&format!("http://{a}"))).await.is_ok());
    let (status, body) = get(a, "/api/hello", &[]);
    let hello: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(status, 200);
    assert_eq!(
        (hello["mode"].as_str(), hello["controls"].as_bool()),
        (Some("live"), Some(true))
    );
}

#[tokio::test]
async fn ticks_frames_and_events_reach_a_browser_and_its_controls_reach_the_flight() {
    let (station, server) = live(None);
    let mut ws = connect(server.addr(), "", None).await.unwrap();
    let history = next_text(&mut ws).await;
    assert_eq!(history["kind"], "history");
    assert_eq!(history["ticks"].as_array().unwrap().len(), 0);
    // what the page's /api/hello says, for a client with the socket alone (a relay)
    assert_eq!(
        (
            history["hello"]["what"].as_str(),
            history["hello"]["mode"].as_str()
        ),
        (Some("test"), Some("live"))
    );

    station.publish_tick(1.5, &json!({"time_s": 1.5, "phase": "track"}));
    let frame = image::GrayImage::from_fn(36, 24, |u, v| image::Luma([(u * 7 + v * 3) as u8]));
    let jpeg = alight_gcs::frame::jpeg(&frame).unwrap();
    let header = FrameHeader {
        seq: 4,
        time_s: 1.5,
        capture_unix_ms: 1.0e12,
        width: 36,
        height: 24,
        runway_frame: false,
        stages_ms: Default::default(),
        overlay: Overlay::default(),
    };
    station.publish_frame(&header, &jpeg);
    station.publish_event(&json!({"time_s": 1.6, "text": "phase: flare"}));

    let tick = next_text(&mut ws).await;
    assert_eq!(
        (tick["kind"].as_str(), tick["time_s"].as_f64()),
        (Some("tick"), Some(1.5))
    );
    let bin = match tokio::time::timeout(Duration::from_secs(5), ws.next()).await {
        Ok(Some(Ok(Message::Binary(b)))) => b,
        other => panic!("no frame: {other:?}"),
    };
    let n = u32::from_le_bytes(bin[..4].try_into().unwrap()) as usize;
    let head: serde_json::Value = serde_json::from_slice(&bin[4..4 + n]).unwrap();
    assert_eq!(
        (head["seq"].as_u64(), head["width"].as_u64()),
        (Some(4), Some(36))
    );
    let decoded = image::load_from_memory(&bin[4 + n..]).unwrap().to_luma8();
    assert_eq!(decoded.dimensions(), (36, 24));
    let err: f64 = decoded
        .pixels()
        .zip(frame.pixels())
        .map(|(a, b)| (a[0] as f64 - b[0] as f64).abs())
        .sum::<f64>()
        / (36.0 * 24.0);
    assert!(err < 4.0, "the JPEG is the frame: mean error {err}");
    assert_eq!(next_text(&mut ws).await["kind"], "event");

    ws.send(Message::Text(r#"{"control":"go_around","id":7}"#.into()))
        .await
        .unwrap();
    let ack = next_text(&mut ws).await;
    assert_eq!(
        (ack["kind"].as_str(), ack["id"].as_u64()),
        (Some("ack"), Some(7))
    );
    assert_eq!(
        station.take_controls(),
        vec![ControlRequest {
            control: Control::GoAround,
            id: 7
        }]
    );
    assert!(station.take_controls().is_empty());
}

#[tokio::test]
async fn bad_and_oversized_messages_are_dropped_and_the_station_goes_on() {
    let (station, server) = live(None);
    let mut ws = connect(server.addr(), "", None).await.unwrap();
    next_text(&mut ws).await;
    for bad in [
        "garbage".to_string(),
        r#"{"control":"self_destruct","id":1}"#.to_string(),
        r#"{"control":"abort"}"#.to_string(),
        format!(
            r#"{{"control":"abort","id":1,"pad":"{}"}}"#,
            "x".repeat(2000)
        ),
    ] {
        ws.send(Message::Text(bad.into())).await.unwrap();
        assert_eq!(next_text(&mut ws).await["kind"], "refused");
    }
    ws.send(Message::Binary(vec![1, 2, 3].into()))
        .await
        .unwrap();
    ws.send(Message::Text(r#"{"control":"abort","id":2}"#.into()))
        .await
        .unwrap();
    assert_eq!(next_text(&mut ws).await["kind"], "ack");
    assert_eq!(station.stats().dropped, 5);
    assert_eq!(station.take_controls().len(), 1);
    // a message past the socket's limit closes that socket only
    let _ = ws.send(Message::Text("y".repeat(200_000).into())).await;
    let closed = tokio::time::timeout(Duration::from_secs(5), async {
        while let Some(Ok(_)) = ws.next().await {}
    })
    .await;
    assert!(closed.is_ok(), "the oversized socket is closed");
    let mut again = connect(server.addr(), "", None).await.unwrap();
    assert_eq!(next_text(&mut again).await["kind"], "history");
}

#[tokio::test]
async fn a_browser_that_falls_behind_skips_and_the_flight_never_waits() {
    let (station, server) = live(None);
    // every message asked for (as a relay does), so that the queue itself falls behind
    let ws = connect(server.addr(), "?stream=all", None).await.unwrap();
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while station.stats().clients == 0 && std::time::Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    // the browser reads nothing: its socket's buffers fill, then its queue
    let big = vec![7u8; 100_000];
    let header = FrameHeader {
        seq: 0,
        time_s: 0.0,
        capture_unix_ms: 0.0,
        width: 1,
        height: 1,
        runway_frame: false,
        stages_ms: Default::default(),
        overlay: Overlay::default(),
    };
    let clock = std::time::Instant::now();
    for _ in 0..2000 {
        station.publish_frame(&header, &big);
    }
    let publishing = clock.elapsed();
    assert!(
        publishing < Duration::from_secs(5),
        "publishing waited: {publishing:?}"
    );
    // reading again, it is told what it missed
    let mut ws = ws;
    let mut read = 0;
    while station.stats().skipped == 0 && read < 1000 {
        match tokio::time::timeout(Duration::from_secs(5), ws.next()).await {
            Ok(Some(Ok(_))) => read += 1,
            other => panic!("the socket ended: {other:?}"),
        }
    }
    let s = station.stats();
    assert!(s.skipped > 1000 && read < 600, "{s:?}, read {read}");
    drop(ws);
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while station.stats().clients > 0 && std::time::Instant::now() < deadline {
        station.publish_frame(&header, &big);
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(station.stats().clients, 0, "a browser gone costs nothing");
}

#[tokio::test]
async fn a_browser_is_sent_ticks_at_its_pace_the_newest_last_and_events_in_order() {
    let (station, server) = live(None);
    let mut ws = connect(server.addr(), "", None).await.unwrap();
    assert_eq!(next_text(&mut ws).await["kind"], "history");
    // an unpaced flight's burst of ticks, then an event
    for k in 0..200 {
        let t = k as f64 * 0.02;
        station.publish_tick(t, &json!({"time_s": t, "phase": "track"}));
    }
    station.publish_event(&json!({"time_s": 4.0, "text": "phase: flare"}));
    let mut times = Vec::new();
    loop {
        let m = next_text(&mut ws).await;
        if m["kind"] == "event" {
            break;
        }
        times.push(m["time_s"].as_f64().unwrap());
    }
    // the first at once, the newest before the event, none twice or out of order, and far
    // fewer than were published (the rest superseded, not queued)
    assert_eq!(times.first(), Some(&0.0));
    assert_eq!(times.last(), Some(&(199.0 * 0.02)));
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    let s = station.stats();
    assert!(times.len() < 20, "{} ticks sent", times.len());
    assert_eq!(s.superseded + times.len() as u64, 200, "{s:?}");
    assert_eq!(s.skipped, 0, "{s:?}");
}

#[tokio::test]
async fn a_browser_that_joins_late_gets_the_last_minute() {
    let (station, server) = live(None);
    for i in 0..=100 {
        let t = i as f64;
        station.publish_tick(t, &json!({"time_s": t}));
    }
    let mut ws = connect(server.addr(), "", None).await.unwrap();
    let h = next_text(&mut ws).await;
    let times: Vec<f64> = h["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["time_s"].as_f64().unwrap())
        .collect();
    assert_eq!(times.first(), Some(&40.0));
    assert_eq!(times.last(), Some(&100.0));
    assert_eq!(times.len(), 61);
}

#[tokio::test]
async fn a_replay_serves_its_recording_and_takes_no_controls() {
    let frame = image::GrayImage::from_pixel(8, 6, image::Luma([90]));
    let jpeg = alight_gcs::frame::jpeg(&frame).unwrap();
    let rec = Recording {
        ticks: vec![json!({"time_s": 0.02}), json!({"time_s": 0.04})],
        frames: vec![(json!({"seq": 0, "time_s": 0.02}), jpeg.clone())],
    };
    let station = Station::replay(json!({}), rec, None);
    let server = Server::start(station.clone(), loopback()).unwrap();
    let a = server.addr();
    let (status, body) = get(a, "/api/replay", &[]);
    assert_eq!(status, 200);
    let r: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(r["ticks"].as_array().unwrap().len(), 2);
    assert_eq!(r["frames"][0]["seq"], 0);
    let (status, body) = get(a, "/api/frame/0.jpg", &[]);
    assert_eq!((status, body), (200, jpeg));
    assert_eq!(get(a, "/api/frame/1", &[]).0, 404);
    assert_eq!(get(a, "/api/frame/-1", &[]).0, 404);
    let hello: serde_json::Value = serde_json::from_slice(&get(a, "/api/hello", &[]).1).unwrap();
    assert_eq!(
        (hello["mode"].as_str(), hello["controls"].as_bool()),
        (Some("replay"), Some(false))
    );
    let mut ws = connect(a, "", None).await.unwrap();
    next_text(&mut ws).await;
    ws.send(Message::Text(r#"{"control":"abort","id":1}"#.into()))
        .await
        .unwrap();
    assert_eq!(next_text(&mut ws).await["kind"], "refused");
    assert!(station.take_controls().is_empty());
    // a live station has no recording
    let (_live, live_server) = live(None);
    assert_eq!(get(live_server.addr(), "/api/replay", &[]).0, 404);
}
