//! `alight bench` end to end: its rows, its frames on disk, and its errors.

mod common;

use common::{alight, assert_fails_naming, broken_png, json_lines, run_ok, tmp};
use std::ffi::OsStr;
use std::path::Path;

/// The rows of `alight bench --repeat 1 --json --only ROW --frames DIR ARGS...`.
fn bench_on(dir: &Path, row: &str, args: &[&OsStr]) -> Vec<serde_json::Value> {
    let only = [
        "bench", "--repeat", "1", "--json", "--only", row, "--frames",
    ];
    json_lines(alight().args(only).arg(dir).args(args))
}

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
    let again = bench_on(
        &frames,
        "runway.acquire",
        &["--camera".as_ref(), cam.as_os_str()],
    );
    assert_eq!(found(&again), by_cli);
}

/// On colour image files the bench also times what `alight runway` runs on them (the paved strip
/// by its chroma) and finds what it finds.
#[test]
fn on_colour_frames_the_runway_subcommand_s_own_path_is_timed() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/real/horizon-uav-runways");
    let rows = bench_on(&dir, "runway.colour", &[]);
    assert_eq!(rows.len(), 1, "{rows:?}");
    let mut jpgs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "jpg"))
        .collect();
    jpgs.sort();
    assert_eq!(rows[0]["frames"], jpgs.len());
    let out = json_lines(alight().args(["runway", "--json"]).args(&jpgs));
    let by_cli = out.iter().filter(|r| r["found"] == true).count();
    assert!(by_cli >= 4, "{by_cli} found by alight runway");
    assert_eq!(rows[0]["found"], by_cli);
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
