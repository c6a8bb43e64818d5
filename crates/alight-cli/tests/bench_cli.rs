//! `alight bench` end to end: its rows, its frames on disk, and its errors.

mod common;

use common::{alight, assert_fails_naming, broken_png, json_lines, run_ok, tmp};

/// The rows of a rendered kind: every kernel and the kind's detectors, one thread and (with
/// `--jobs`) a batch; the figures are ordered; and what the detector found on the rendered
/// frames is what `alight runway` finds on the same frames written to disk, and what the bench
/// finds reading them back.
#[test]
fn bench_rows_run_the_detectors_the_subcommands_run() {
    let dir = tmp("bench-rows");
    let rows = json_lines(
        alight()
            .args([
                "bench",
                "--render",
                "runway",
                "--size",
                "360x240",
                "--count",
                "3",
                "--repeat",
                "1",
                "--jobs",
                "2",
                "--json",
                "--save-frames",
            ])
            .arg(&dir),
    );
    let names: Vec<&str> = rows
        .iter()
        .filter(|r| r["threads"] == 1)
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names.iter().filter(|n| n.starts_with("kernel.")).count(),
        16
    );
    for n in [
        "kernel.median5",
        "kernel.canny",
        "runway.acquire",
        "runway.track",
        "runway.paper",
    ] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    assert!(!names
        .iter()
        .any(|n| n.starts_with("horizon.") || n.starts_with("target.")));
    for r in &rows {
        assert_eq!(r["size"], serde_json::json!([360, 240]), "{r}");
        let (med, p95) = (
            r["median_ms"].as_f64().unwrap(),
            r["p95_ms"].as_f64().unwrap(),
        );
        assert!(med > 0.0 && med <= p95, "{r}");
        let frames = if r["name"] == "runway.track" { 2 } else { 3 };
        assert_eq!(r["frames"], frames, "{r}");
        assert!(r["found"].as_u64().unwrap() <= frames, "{r}");
        assert!(
            r["threads"] == 1 || (r["threads"] == 2 && r["name"] != "runway.track"),
            "{r}"
        );
    }
    let found = |rows: &[serde_json::Value]| {
        rows.iter()
            .find(|r| r["name"] == "runway.acquire" && r["threads"] == 1)
            .unwrap()["found"]
            .as_u64()
            .unwrap()
    };
    let frames = dir.join("runway");
    let cam = frames.join("camera.toml");
    let pngs: Vec<_> = (0..3).map(|i| frames.join(format!("{i:04}.png"))).collect();
    let out = json_lines(
        alight()
            .args(["runway", "--json", "--camera"])
            .arg(&cam)
            .args(&pngs),
    );
    let by_cli = out.iter().filter(|r| r["found"] == true).count() as u64;
    assert_eq!(found(&rows), by_cli);
    let again = json_lines(
        alight()
            .args([
                "bench",
                "--repeat",
                "1",
                "--json",
                "--only",
                "runway.acquire",
                "--frames",
            ])
            .arg(&frames)
            .arg("--camera")
            .arg(&cam),
    );
    assert_eq!(found(&again), by_cli);
}

#[test]
fn bench_refuses_bad_frames_and_options_in_one_line() {
    let dir = tmp("bench-bad");
    let bad = broken_png(&dir);
    let out = alight()
        .args(["bench", "--frames"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_fails_naming(&out, &bad.display().to_string());
    let empty = tmp("bench-empty");
    let out = alight()
        .args(["bench", "--frames"])
        .arg(&empty)
        .output()
        .unwrap();
    assert_fails_naming(&out, "no image files");
    let out = alight()
        .args([
            "bench",
            "--render",
            "synthetic",
            "--count",
            "1",
            "--only",
            "nothing.",
        ])
        .output()
        .unwrap();
    assert_fails_naming(&out, "--only nothing.");
    let out = alight().args(["bench", "--size", "720"]).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    run_ok(alight().args([
        "bench",
        "--render",
        "synthetic",
        "--size",
        "64x48",
        "--count",
        "1",
        "--repeat",
        "1",
        "--only",
        "kernel.median3",
    ]));
}
