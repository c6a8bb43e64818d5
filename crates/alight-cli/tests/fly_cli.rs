//! `alight fly` end to end on loopback: a Y4M stream of rendered T frames on standard input, an
//! autopilot played by a UDP socket that answers TIMESYNC and puts garbage on the link (the
//! parser skips it to the next valid frame); and the
//! one-line errors for inputs that cannot be flown. (`tools/fly_check.py` checks every field
//! against pymavlink and the render's truth in `.ci/run`.)

mod common;

use alight_image::y4m::Y4mWriter;
use alight_link::dialect::{MavFrame, MavMessage, TIMESYNC_DATA};
use alight_link::heartbeat::header;
use alight_link::mavlink::{self, MavlinkReader};
use common::{alight, run_ok, tmp};
use std::io::Write;
use std::net::UdpSocket;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Renders `count` target frames at 320x240 and returns the folder.
fn rendered(name: &str, count: usize) -> std::path::PathBuf {
    let dir = tmp(name);
    std::fs::write(
        dir.join("cam.toml"),
        "width = 320\nheight = 240\nhfov_deg = 80.0\n",
    )
    .unwrap();
    run_ok(
        alight()
            .args([
                "render",
                "target",
                "--count",
                &count.to_string(),
                "--seed",
                "5",
            ])
            .args(["--no-target-fraction", "0", "--camera"])
            .arg(dir.join("cam.toml"))
            .arg("--out")
            .arg(dir.join("set")),
    );
    dir
}

/// The frames of `dir/set` as one Y4M stream.
fn y4m(dir: &std::path::Path, count: usize) -> Vec<u8> {
    let mut w = Y4mWriter::new(Vec::new(), 320, 240, (10, 1)).unwrap();
    for i in 0..count {
        let img = image::open(dir.join("set").join(format!("{i:04}.png")))
            .unwrap()
            .to_luma8();
        w.write_frame(&img).unwrap();
    }
    w.finish().unwrap()
}

/// `alight fly --mode vtol` for ArduPilot on `dir`'s frames from standard input, its link to
/// the autopilot at `port` on loopback.
fn fly_vtol(dir: &std::path::Path, port: u16) -> std::process::Command {
    let mut c = alight();
    c.args([
        "fly",
        "--mode",
        "vtol",
        "--autopilot",
        "ardupilot",
        "--video",
        "-",
    ])
    .args(["--mavlink", &format!("udpout:127.0.0.1:{port}"), "--camera"])
    .arg(dir.join("set").join("camera.toml"))
    .stdin(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

/// The autopilot's answer to a TIMESYNC request, its clock 3 s ahead of ours.
fn timesync_answer(ts: &TIMESYNC_DATA) -> Vec<u8> {
    let answer = MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: ts.ts1 + 3_000_000_000,
        ts1: ts.ts1,
        target_system: 1,
        target_component: 191,
    });
    let mut out = Vec::new();
    mavlink::write_v2_msg(&mut out, header(1, 0), &answer).unwrap();
    out
}

#[test]
fn landing_targets_reach_the_autopilot_through_garbage_on_the_link() {
    let count = 6;
    let dir = rendered("fly-loop", count);
    let stream = y4m(&dir, count);
    let autopilot = UdpSocket::bind("127.0.0.1:0").unwrap();
    autopilot
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let port = autopilot.local_addr().unwrap().port();
    let mut fly = fly_vtol(&dir, port)
        .args(["--stall-s", "5"])
        .spawn()
        .unwrap();
    // the stream's header now (the runtime reads it before it opens the link), its frames once
    // the autopilot has answered a TIMESYNC (ArduPilot's messages wait for its clock)
    let split = stream.iter().position(|&b| b == b'\n').unwrap() + 1;
    let mut stdin = fly.stdin.take();
    stdin.as_mut().unwrap().write_all(&stream[..split]).unwrap();
    let mut targets = Vec::new();
    let mut requests = 0;
    let start = Instant::now();
    let mut buf = [0u8; 2048];
    while start.elapsed() < Duration::from_secs(30) {
        let Ok((n, from)) = autopilot.recv_from(&mut buf) else {
            if fly.try_wait().unwrap().is_some() {
                break;
            }
            continue;
        };
        let Ok((_, msg)) = MavlinkReader::new(&buf[..n]).read_any_message::<MavMessage>() else {
            continue;
        };
        match msg {
            MavMessage::TIMESYNC(ts) if ts.tc1 == 0 => {
                requests += 1;
                // garbage first, then the answer: the runtime must skip the one and take the other
                autopilot
                    .send_to(b"\xfd\x09garbage\x00\xff\xfe not mavlink", from)
                    .unwrap();
                autopilot.send_to(&timesync_answer(&ts), from).unwrap();
                // at the second request the first answer has long been taken: the frames, then the
                // end of the stream (dropping the pipe closes it)
                if requests == 2 {
                    if let Some(mut s) = stdin.take() {
                        s.write_all(&stream[split..]).unwrap();
                    }
                }
            }
            MavMessage::LANDING_TARGET(t) => targets.push(t),
            _ => {}
        }
    }
    let status = fly.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut fly.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    // every frame shows the T: each gives a LANDING_TARGET in BODY_FRD, stamped in the
    // autopilot's clock (3 s ahead of ours)
    assert_eq!(targets.len(), count, "{err}");
    for t in &targets {
        assert_eq!(t.frame, MavFrame::MAV_FRAME_BODY_FRD);
        assert!(t.distance > 1.0 && t.distance < 8.0, "{t:?}");
        assert!(t.time_usec > 3_000_000, "{t:?}");
    }
}

#[test]
fn inputs_that_cannot_be_flown_are_one_line_errors() {
    let dir = tmp("fly-bad");
    std::fs::write(
        dir.join("cam.toml"),
        "width = 640\nheight = 480\nhfov_deg = 80.0\n",
    )
    .unwrap();
    let cam = dir.join("cam.toml");
    let small = {
        let mut w = Y4mWriter::new(Vec::new(), 64, 48, (10, 1)).unwrap();
        w.write_frame(&image::GrayImage::new(64, 48)).unwrap();
        w.finish().unwrap()
    };
    let cases: Vec<(Vec<&str>, Vec<u8>, &str)> = vec![
        (
            vec!["--mode", "vtol", "--control"],
            vec![],
            "--control and --runway-threshold are for --mode fixed-wing",
        ),
        (
            vec!["--mode", "fixed-wing", "--runway-threshold", "91,0,0,0"],
            vec![],
            "LAT (-90..90)",
        ),
        (
            vec!["--mode", "vtol"],
            small,
            "cam.toml: the camera is 640x480",
        ),
        (vec!["--mode", "vtol"], b"not a y4m stream".to_vec(), "-: "),
        (
            vec!["--mode", "vtol", "--latency-ms", "NaN"],
            vec![],
            "--latency-ms",
        ),
    ];
    for (args, input, says) in cases {
        let mut c = alight();
        c.args(["fly", "--autopilot", "px4", "--video", "-", "--mavlink"])
            .arg("udpout:127.0.0.1:9")
            .arg("--camera")
            .arg(&cam)
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = c.spawn().unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let _ = stdin.write_all(&input);
        drop(stdin);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        // one line naming the problem (clap adds its pointer to --help below a flag's)
        let first = err.lines().next().unwrap_or("");
        let lines = err
            .lines()
            .filter(|l| !l.is_empty() && !l.contains("--help"))
            .count();
        assert!(first.contains(says) && lines == 1, "{args:?}: {err}");
    }
    // ffmpeg missing from PATH: said, naming the source
    let out = alight()
        .args([
            "fly",
            "--mode",
            "vtol",
            "--autopilot",
            "px4",
            "--video",
            "in.mp4",
            "--camera",
        ])
        .arg(&cam)
        .env("PATH", "")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("in.mp4: cannot run ffmpeg"), "{err}");
}

/// The station's next message within `limit`: text as JSON, a frame as its header.
fn station_message(
    ws: &mut tungstenite::WebSocket<std::net::TcpStream>,
    limit: Duration,
) -> Option<serde_json::Value> {
    let start = Instant::now();
    while start.elapsed() < limit {
        match ws.read() {
            Ok(tungstenite::Message::Text(t)) => return serde_json::from_str(&t).ok(),
            Ok(tungstenite::Message::Binary(b)) => {
                let n = u32::from_le_bytes(b[..4].try_into().unwrap()) as usize;
                let mut h: serde_json::Value = serde_json::from_slice(&b[4..4 + n]).unwrap();
                h["kind"] = "frame".into();
                h["jpeg_bytes"] = (b.len() - 4 - n).into();
                return Some(h);
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => panic!("station: {e}"),
        }
    }
    None
}

#[test]
fn the_ground_station_watches_a_live_run_engages_it_and_aborts_it() {
    let count = 6;
    let dir = rendered("fly-gcs", count);
    let stream = y4m(&dir, count);
    let split = stream.iter().position(|&b| b == b'\n').unwrap() + 1;
    let frame_len = (stream.len() - split) / count;
    let autopilot = UdpSocket::bind("127.0.0.1:0").unwrap();
    autopilot
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let port = autopilot.local_addr().unwrap().port();
    let gcs = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let mut fly = fly_vtol(&dir, port)
        .args(["--stall-s", "30", "--gcs", &gcs.to_string()])
        .spawn()
        .unwrap();
    let mut stdin = fly.stdin.take().unwrap();
    stdin.write_all(&stream[..split]).unwrap();
    // the autopilot: answers TIMESYNC, counts LANDING_TARGET
    let targets = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let ap = {
        let (targets, done) = (targets.clone(), done.clone());
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                let Ok((n, from)) = autopilot.recv_from(&mut buf) else {
                    continue;
                };
                match MavlinkReader::new(&buf[..n]).read_any_message::<MavMessage>() {
                    Ok((_, MavMessage::TIMESYNC(ts))) if ts.tc1 == 0 => {
                        autopilot.send_to(&timesync_answer(&ts), from).unwrap();
                    }
                    Ok((_, MavMessage::LANDING_TARGET(_))) => {
                        targets.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                    _ => {}
                }
            }
        })
    };
    let start = Instant::now();
    let tcp = loop {
        match std::net::TcpStream::connect(gcs) {
            Ok(s) => break s,
            Err(e) if start.elapsed() > Duration::from_secs(20) => panic!("{gcs}: {e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    };
    tcp.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    // every message (the frames come back to back here, faster than a browser's pace)
    let (mut ws, _) = tungstenite::client(format!("ws://{gcs}/ws?stream=all"), tcp).unwrap();
    // the next `want` frames' headers, and the last tick that came with them
    let frames = |ws: &mut tungstenite::WebSocket<std::net::TcpStream>, want: usize| {
        let (mut got, mut tick) = (Vec::new(), serde_json::Value::Null);
        let start = Instant::now();
        while got.len() < want && start.elapsed() < Duration::from_secs(20) {
            match station_message(ws, Duration::from_millis(200)) {
                Some(m) if m["kind"] == "frame" => got.push(m),
                Some(m) if m["kind"] == "tick" => tick = m,
                _ => {}
            }
        }
        // a frame's tick follows it
        if let Some(m) = station_message(ws, Duration::from_secs(2)) {
            if m["kind"] == "tick" {
                tick = m;
            }
        }
        (got, tick)
    };
    // not engaged: the frames and the T found on them reach the station, nothing the autopilot
    std::thread::sleep(Duration::from_millis(1500));
    stdin
        .write_all(&stream[split..split + 3 * frame_len])
        .unwrap();
    let (before, tick) = frames(&mut ws, 3);
    assert_eq!(before.len(), 3);
    assert_eq!(tick["phase"], "standby", "{tick}");
    assert!(
        tick["link"]["messages"]["tx LANDING_TARGET"].is_null(),
        "{tick}"
    );
    assert!(
        tick["link"]["messages"]["rx TIMESYNC"][0].as_u64().unwrap() >= 1,
        "{tick}"
    );
    for h in &before {
        assert!(
            h["overlay"]["target"]["outline"].as_array().unwrap().len() >= 4,
            "{h}"
        );
        assert!(h["jpeg_bytes"].as_u64().unwrap() > 1000);
    }
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(targets.load(std::sync::atomic::Ordering::Relaxed), 0);
    // engaged: each frame's T goes to the autopilot
    ws.send(tungstenite::Message::Text(
        r#"{"control":"engage","id":1}"#.into(),
    ))
    .unwrap();
    let start = Instant::now();
    let mut engaged = false;
    while !engaged && start.elapsed() < Duration::from_secs(10) {
        if let Some(m) = station_message(&mut ws, Duration::from_millis(200)) {
            engaged = m["kind"] == "event" && m["id"] == 1;
        }
    }
    assert!(engaged, "the engage was taken");
    // one by one, as a camera sends them (the station's ticks are at most 25 a second)
    for k in 3..count {
        let at = split + k * frame_len;
        stdin.write_all(&stream[at..at + frame_len]).unwrap();
        std::thread::sleep(Duration::from_millis(150));
    }
    let (after, tick) = frames(&mut ws, 3);
    assert_eq!(after.len(), 3);
    let start = Instant::now();
    while targets.load(std::sync::atomic::Ordering::Relaxed) < 3
        && start.elapsed() < Duration::from_secs(10)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(targets.load(std::sync::atomic::Ordering::Relaxed), 3);
    // what was sent, as the station shows it: the three, each counted as it went
    assert_eq!(
        tick["link"]["messages"]["tx LANDING_TARGET"][0], 3,
        "{tick}"
    );
    assert_eq!(tick["phase"], "track", "{tick}");
    let depth = tick["landing_point_cam_m"][2].as_f64().unwrap();
    assert!(depth > 1.0 && depth < 8.0, "{tick}");
    // abort: the runtime stops, its stream still open
    ws.send(tungstenite::Message::Text(
        r#"{"control":"abort","id":2}"#.into(),
    ))
    .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = fly.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "the abort stopped the runtime"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    ap.join().unwrap();
    drop(stdin);
    let mut err = String::new();
    std::io::Read::read_to_string(&mut fly.stderr.take().unwrap(), &mut err).unwrap();
    assert!(
        status.success() && err.contains("aborted from the ground station"),
        "{err}"
    );
}
