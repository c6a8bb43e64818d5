//! The ground station from the command line: a watched flight is the flight (the station and
//! the camera log change nothing in it), its recording is what `alight gcs --replay` serves, and
//! bad input is named in one line.

mod common;

use common::{alight, assert_fails_naming, run_ok, tmp};
use std::io::{Read, Write};

const SHORT: &str = "seed = 3\n[approach]\nstart_distance_m = 500.0\nturbulence = \"calm\"\n";

/// A watched flight's summary and frame headers, after checking that it is the plain one's
/// flight tick for tick and that it recorded every frame.
fn same_flight_and_frames(
    plain: &std::path::Path,
    watched: &std::path::Path,
) -> (serde_json::Value, Vec<serde_json::Value>) {
    let read = |p: &std::path::Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(&plain.join("log.csv")), read(&watched.join("log.csv")));
    let s: serde_json::Value = serde_json::from_str(&read(&watched.join("summary.json"))).unwrap();
    let headers: Vec<serde_json::Value> = read(&watched.join("camera/frames.jsonl"))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        headers.len() as u64,
        s["vision"]["frames"].as_u64().unwrap()
    );
    (s, headers)
}

#[test]
fn a_watched_flight_is_the_same_flight_and_records_every_frame() {
    let d = tmp("gcs-same");
    let sc = d.join("short.toml");
    std::fs::write(&sc, SHORT).unwrap();
    let plain = d.join("plain");
    let watched = d.join("watched");
    run_ok(alight().arg("simulate").arg(&sc).arg("--out").arg(&plain));
    // served on loopback (nobody attached), unpaced, engaged at once, its camera recorded
    run_ok(
        alight()
            .arg("simulate")
            .arg(&sc)
            .arg("--out")
            .arg(&watched)
            .args(["--gcs", "127.0.0.1:0", "--engaged", "--speed", "0"]),
    );
    let (_, headers) = same_flight_and_frames(&plain, &watched);
    // every frame's JPEG is there and is a frame of the camera's size
    for h in headers.iter().step_by(37) {
        let jpeg = std::fs::read(watched.join("camera").join(h["file"].as_str().unwrap())).unwrap();
        let img = image::load_from_memory(&jpeg).unwrap();
        assert_eq!((img.width(), img.height()), (360, 240));
    }
    // runway frames at 2 Hz carry the runway found on them, drawn inside the frame
    let runways: Vec<&serde_json::Value> = headers
        .iter()
        .filter(|h| h["overlay"]["runway"].is_object())
        .collect();
    assert!(runways.len() > 10, "{} runway overlays", runways.len());
    assert!(runways.iter().all(|h| h["runway_frame"] == true));
    for h in &runways {
        for e in h["overlay"]["runway"]["edges"].as_array().unwrap() {
            for p in e.as_array().unwrap() {
                let (u, v) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
                assert!(
                    (-0.51..=359.51).contains(&u) && (-0.51..=239.51).contains(&v),
                    "{p}"
                );
            }
        }
    }
    let read = |p: &std::path::Path| std::fs::read_to_string(p).unwrap();
    let station: serde_json::Value =
        serde_json::from_str(&read(&watched.join("station.json"))).unwrap();
    assert_eq!(station["camera"], serde_json::json!([360, 240]));
    let first: serde_json::Value =
        serde_json::from_str(read(&watched.join("log.jsonl")).lines().next().unwrap()).unwrap();
    assert!(first["phase"].is_string() && first["truth"]["height_m"].is_number());
}

#[test]
fn a_watched_vtol_landing_is_the_same_landing_and_its_frames_carry_the_t() {
    let d = tmp("gcs-vtol");
    let plain = d.join("plain");
    let watched = d.join("watched");
    let vtol = ["simulate", "--scenario", "vtol", "--seed", "4", "--out"];
    run_ok(alight().args(vtol).arg(&plain));
    run_ok(alight().args(vtol).arg(&watched).arg("--record-camera"));
    let (s, headers) = same_flight_and_frames(&plain, &watched);
    let with_t: Vec<&serde_json::Value> = headers
        .iter()
        .filter(|h| h["overlay"]["target"].is_object())
        .collect();
    // a frame carries the T exactly when the flight took a fix from it
    assert_eq!(with_t.len() as u64, s["vision"]["fixes"].as_u64().unwrap());
    assert!(
        with_t.len() * 2 > headers.len(),
        "{} of {}",
        with_t.len(),
        headers.len()
    );
    for h in with_t {
        // the T's eight vertices, inside the frame
        let outline = h["overlay"]["target"]["outline"].as_array().unwrap();
        assert_eq!(outline.len(), 8);
        let (w, ht) = (h["width"].as_f64().unwrap(), h["height"].as_f64().unwrap());
        for p in outline {
            let (u, v) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            assert!((-1.0..w).contains(&u) && (-1.0..ht).contains(&v), "{p}");
        }
    }
}

/// A loopback address with a port free just now.
fn free_loopback() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().to_string()
}

/// GET `path` from `addr`, retrying while the server starts: the status and the body.
fn get(addr: &str, path: &str) -> (u16, String) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    loop {
        match std::net::TcpStream::connect(addr) {
            Ok(mut s) => {
                write!(
                    s,
                    "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
                )
                .unwrap();
                let mut raw = String::new();
                s.read_to_string(&mut raw).unwrap();
                let status = raw.split(' ').nth(1).unwrap().parse().unwrap();
                let body = raw
                    .split_once("\r\n\r\n")
                    .map(|(_, b)| b.to_string())
                    .unwrap();
                return (status, body);
            }
            Err(e) if std::time::Instant::now() > deadline => panic!("{addr}: {e}"),
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(100)),
        }
    }
}

#[test]
fn a_recorded_flight_is_replayed_and_bad_recordings_are_named() {
    let d = tmp("gcs-replay");
    let sc = d.join("short.toml");
    std::fs::write(&sc, SHORT).unwrap();
    let out = d.join("out");
    run_ok(
        alight()
            .arg("simulate")
            .arg(&sc)
            .arg("--out")
            .arg(&out)
            .arg("--record-camera"),
    );
    let addr = free_loopback();
    let mut gcs = alight()
        .args(["gcs", "--listen", &addr, "--replay"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let (status, hello) = get(&addr, "/api/hello");
    let (rstatus, replay) = get(&addr, "/api/replay");
    let _ = gcs.kill();
    let _ = gcs.wait();
    assert_eq!((status, rstatus), (200, 200));
    assert!(
        hello.contains("\"replay\"") && hello.contains("glide_deg"),
        "{hello}"
    );
    let count = |p: &str| {
        std::fs::read_to_string(out.join(p))
            .unwrap()
            .lines()
            .count()
    };
    let r: serde_json::Value = serde_json::from_str(&replay).unwrap();
    assert_eq!(r["ticks"].as_array().unwrap().len(), count("log.jsonl"));
    assert_eq!(
        r["frames"].as_array().unwrap().len(),
        count("camera/frames.jsonl")
    );
    assert!(count("log.jsonl") > 100);

    // no log, a broken log line, a frame file gone: one line naming it, exit 2
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = alight()
        .args(["gcs", "--listen", "127.0.0.1:0", "--replay"])
        .arg(&empty)
        .output()
        .unwrap();
    assert_fails_naming(&o, "log.jsonl");
    let broken = d.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(
        broken.join("log.jsonl"),
        "{\"time_s\": 0.02, \"command\": {}}\n{\"time_s\": 0.0",
    )
    .unwrap();
    let o = alight()
        .args(["gcs", "--listen", "127.0.0.1:0", "--replay"])
        .arg(&broken)
        .output()
        .unwrap();
    assert_fails_naming(&o, "log.jsonl:2");
    let first = std::fs::read_to_string(out.join("camera/frames.jsonl")).unwrap();
    let name = serde_json::from_str::<serde_json::Value>(first.lines().next().unwrap()).unwrap()
        ["file"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::remove_file(out.join("camera").join(&name)).unwrap();
    let o = alight()
        .args(["gcs", "--listen", "127.0.0.1:0", "--replay"])
        .arg(&out)
        .output()
        .unwrap();
    assert_fails_naming(&o, &name);
}

#[test]
fn a_station_beyond_loopback_needs_a_token_and_bad_options_are_named() {
    let out = tmp("gcs-bad").join("out");
    let simulate = |args: &[&str]| {
        alight()
            .arg("simulate")
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = simulate(&["--gcs", "0.0.0.0:0", "--engaged"]);
    assert_fails_naming(&o, "--token");
    assert_fails_naming(
        &simulate(&["--gcs", "127.0.0.1:0", "--token", "a b"]),
        "token",
    );
    assert_fails_naming(
        &simulate(&["--gcs", "127.0.0.1:0", "--speed", "nan"]),
        "--speed",
    );
    assert_fails_naming(
        &simulate(&["--gcs", "127.0.0.1:0", "--runs", "2"]),
        "--runs",
    );
}

/// `alight ARGS --gcs ADDR --engaged --out OUT` started, its standard error piped.
fn simulate_engaged(args: &[&str], addr: &str, out: &std::path::Path) -> std::process::Child {
    alight()
        .args(args)
        .args(["--gcs", addr, "--engaged", "--out"])
        .arg(out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn over_the_link_the_station_is_the_alight_fly_beside_the_autopilot() {
    let out = tmp("gcs-through").join("out");
    let addr = free_loopback();
    let vtol = [
        "simulate",
        "--scenario",
        "vtol",
        "--through-mavlink",
        "--autopilot",
        "px4",
    ];
    let sim = simulate_engaged(&vtol, &addr, &out);
    let (status, hello) = get(&addr, "/api/hello");
    let done = sim.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{err}");
    assert!(err.contains(&format!("http://{addr}/")), "{err}");
    assert_eq!(status, 200);
    let hello: serde_json::Value = serde_json::from_str(&hello).unwrap();
    assert_eq!(hello["what"], "alight fly: VTOL (live)");
    assert_eq!(hello["controls"], true);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["outcome"], "landed", "{s}");
}

#[test]
fn an_abort_at_the_station_ends_the_flight_aborted_with_its_files() {
    let link = |autopilot| ["--through-mavlink", "--autopilot", autopilot];
    for (name, scenario, beside) in [
        (
            "vtol-link",
            &["--scenario", "vtol"][..],
            &link("ardupilot")[..],
        ),
        ("fixed-wing-link", &[][..], &link("px4")[..]),
        ("fixed-wing", &[][..], &[][..]),
    ] {
        let out = tmp(&format!("gcs-abort-{name}")).join("out");
        let addr = free_loopback();
        let sim = simulate_engaged(&[&["simulate"][..], scenario, beside].concat(), &addr, &out);
        // over the link the station is alight fly's: wait for it, then abort two seconds into
        // the flight
        let (status, _) = get(&addr, "/api/hello");
        assert_eq!(status, 200);
        std::thread::sleep(std::time::Duration::from_secs(2));
        let tcp = std::net::TcpStream::connect(&addr).unwrap();
        let (mut ws, _) = tungstenite::client(format!("ws://{addr}/ws"), tcp).unwrap();
        ws.send(tungstenite::Message::Text(
            r#"{"control":"abort","id":1}"#.into(),
        ))
        .unwrap();
        let done = sim.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&done.stderr);
        assert!(done.status.success(), "{name}: {err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["outcome"], "aborted", "{name}: {s}");
        // stopped well before the landing's end (12 s for the VTOL, 70 s for the fixed wing),
        // its files written
        assert!(s["duration_s"].as_f64().unwrap() < 8.0, "{name}: {s}");
        for f in ["log.csv", "report.html"] {
            assert!(out.join(f).is_file(), "{name}: {f}");
        }
    }
}

#[test]
fn a_station_attached_to_a_running_flight_serves_it_again_and_its_controls_reach_it() {
    let out = tmp("gcs-attach").join("out");
    let flight_addr = free_loopback();
    // a VTOL landing as fast as it goes, once the operator engages
    let sim = alight()
        .args(["simulate", "--scenario", "vtol", "--speed", "0", "--gcs"])
        .arg(&flight_addr)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    assert_eq!(get(&flight_addr, "/api/hello").0, 200);
    let relay_addr = free_loopback();
    let relay = alight()
        .args(["gcs", "--attach", &format!("http://{flight_addr}/")])
        .args(["--listen", &relay_addr])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (status, hello) = get(&relay_addr, "/api/hello");
    assert_eq!(status, 200);
    let hello: serde_json::Value = serde_json::from_str(&hello).unwrap();
    assert_eq!(
        (hello["vehicle"].as_str(), hello["controls"].as_bool()),
        (Some("vtol"), Some(true))
    );

    // Engage pressed on the relay's page flies the flight; its ticks come back through the relay
    let tcp = std::net::TcpStream::connect(&relay_addr).unwrap();
    // every message asked for, not a browser's pace: what the relay passes on is seen whole
    let (mut ws, _) = tungstenite::client(format!("ws://{relay_addr}/ws?stream=all"), tcp).unwrap();
    ws.send(tungstenite::Message::Text(
        r#"{"control":"engage","id":5}"#.into(),
    ))
    .unwrap();
    let (mut ticks, mut frames, mut engaged_event, mut closed) = (0, 0, false, false);
    while let Ok(m) = ws.read() {
        match m {
            tungstenite::Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                ticks += usize::from(v["kind"] == "tick");
                engaged_event |= v["kind"] == "event" && v["id"] == 5;
            }
            tungstenite::Message::Binary(_) => frames += 1,
            tungstenite::Message::Close(_) => closed = true,
            _ => {}
        }
    }
    let done = sim.wait_with_output().unwrap();
    let relayed = relay.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&relayed.stderr);
    assert!(done.status.success() && relayed.status.success(), "{err}");
    assert!(err.contains("the flight's station closed"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["outcome"], "landed", "{s}");
    assert!(
        engaged_event && closed,
        "engaged {engaged_event}, closed {closed}"
    );
    // unpaced, the queue may skip; most of the flight's ticks (25 a second) and frames came
    let duration_s = s["duration_s"].as_f64().unwrap();
    assert!(
        ticks as f64 > 10.0 * duration_s && frames > 20,
        "{ticks} ticks, {frames} frames"
    );

    // no flight there: one line naming it, a failing exit
    let gone = alight()
        .args(["gcs", "--attach", &format!("http://{flight_addr}/")])
        .args(["--listen", &free_loopback()])
        .output()
        .unwrap();
    assert_fails_naming(&gone, &flight_addr);
}
