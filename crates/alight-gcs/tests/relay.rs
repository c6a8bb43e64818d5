//! A relay between a flight's station and browsers of its own, all on loopback: what the flight
//! publishes reaches the relay's browsers byte for byte, their controls reach the flight, the
//! flight serves one socket however many watch, and the relay ends when the flight's station does.

mod common;

use alight_gcs::overlay::Overlay;
use alight_gcs::relay::Upstream;
use alight_gcs::{Control, ControlRequest, FrameHeader, GcsError, Recording, Server, Station};
use common::{connect, live, loopback, next_text};
use futures_util::{SinkExt, StreamExt};
use serde_json::json;
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;

/// Waits until `ok` holds, for at most 5 s.
fn until(what: &str, ok: impl Fn() -> bool) {
    let start = Instant::now();
    while !ok() {
        assert!(start.elapsed() < Duration::from_secs(5), "{what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_relay_serves_the_flight_to_its_browsers_and_their_controls_to_the_flight() {
    let (flight, flight_server) = live(None);
    let third = 1.0_f64 / 3.0;
    flight.publish_tick(0.5, &json!({"time_s": 0.5, "phase": "search", "x": third}));
    let upstream = Upstream::attach(&format!("http://{}/", flight_server.addr())).unwrap();
    assert_eq!(upstream.hello()["what"], "test");
    let relay = Station::live(upstream.hello().clone(), None);
    let relay_server = Server::start(relay.clone(), loopback()).unwrap();
    let relaying = std::thread::spawn({
        let relay = relay.clone();
        move || upstream.relay(&relay)
    });
    until("the flight's last minute relayed", || {
        relay.stats().published >= 1
    });

    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let header = FrameHeader {
        seq: 3,
        time_s: 1.0,
        capture_unix_ms: 1.0e12,
        width: 8,
        height: 6,
        runway_frame: true,
        stages_ms: Default::default(),
        overlay: Overlay::default(),
    };
    let jpeg =
        alight_gcs::frame::jpeg(&image::GrayImage::from_pixel(8, 6, image::Luma([70]))).unwrap();
    rt.block_on(async {
        let mut browsers = Vec::new();
        for _ in 0..3 {
            let mut ws = connect(relay_server.addr(), "", None).await.unwrap();
            let history = next_text(&mut ws).await;
            assert_eq!(history["hello"]["what"], "test");
            assert_eq!(history["ticks"][0]["time_s"], 0.5);
            // the numbers to the bit (the relay parses and writes the history again)
            assert_eq!(history["ticks"][0]["x"].as_f64(), Some(third));
            browsers.push(ws);
        }
        assert_eq!((flight.stats().clients, relay.stats().clients), (1, 3));

        flight.publish_tick(
            1.0,
            &json!({"time_s": 1.0, "phase": "track", "x": 0.1 + 0.2}),
        );
        flight.publish_frame(&header, &jpeg);
        flight.publish_event(&json!({"time_s": 1.1, "text": "phase: flare"}));
        for ws in &mut browsers {
            let tick = next_text(ws).await;
            assert_eq!(
                (tick["kind"].as_str(), tick["time_s"].as_f64()),
                (Some("tick"), Some(1.0))
            );
            match tokio::time::timeout(Duration::from_secs(5), ws.next()).await {
                Ok(Some(Ok(Message::Binary(b)))) => {
                    assert_eq!(
                        b.as_ref(),
                        alight_gcs::station::frame_message(&header, &jpeg)
                    )
                }
                other => panic!("no frame: {other:?}"),
            }
            assert_eq!(next_text(ws).await["text"], "phase: flare");
        }

        let ws = &mut browsers[1];
        ws.send(Message::Text(r#"{"control":"go_around","id":9}"#.into()))
            .await
            .unwrap();
        assert_eq!(next_text(ws).await["kind"], "ack");
    });
    let asked = vec![ControlRequest {
        control: Control::GoAround,
        id: 9,
    }];
    let start = Instant::now();
    let mut taken = Vec::new();
    while taken.is_empty() && start.elapsed() < Duration::from_secs(5) {
        taken = flight.take_controls();
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(taken, asked);

    drop(flight_server);
    let stats = relaying.join().unwrap().unwrap();
    assert_eq!((stats.relayed, stats.controls, stats.refused), (4, 1, 0));
}

#[test]
fn a_replay_a_wrong_token_and_no_station_are_refused_in_one_line() {
    let replay = Station::replay(json!({}), Recording::default(), None);
    let replay_server = Server::start(replay, loopback()).unwrap();
    let (_flight, guarded) = live(Some("s3cret"));
    let nothing = std::net::TcpListener::bind(loopback())
        .unwrap()
        .local_addr()
        .unwrap();
    for (url, why) in [
        (
            format!("http://{}/", replay_server.addr()),
            "not a live flight",
        ),
        (format!("http://{}/?token=wrong", guarded.addr()), "403"),
        (format!("http://{nothing}/"), "refused"),
    ] {
        match Upstream::attach(&url) {
            Err(e @ GcsError::Attach { .. }) => {
                let line = e.to_string();
                assert!(line.starts_with(&url) && line.contains(why), "{line}");
                assert!(!line.contains('\n'), "{line}");
            }
            Err(e) => panic!("{url}: {e}"),
            Ok(_) => panic!("{url}: attached"),
        }
    }
    // a socket that is accepted and never answered
    let silent = std::net::TcpListener::bind(loopback()).unwrap();
    let url = format!("http://{}/", silent.local_addr().unwrap());
    match Upstream::attach_within(&url, Duration::from_millis(300)) {
        Err(e) => assert!(e.to_string().contains("no answer in 0.3 s"), "{e}"),
        Ok(_) => panic!("{url}: attached"),
    }
    // the right token is let in
    assert!(Upstream::attach(&format!("http://{}/?token=s3cret", guarded.addr())).is_ok());
}
