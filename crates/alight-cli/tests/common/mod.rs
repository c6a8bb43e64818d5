//! Helpers shared by the binary's end-to-end tests.
#![allow(dead_code)] // each test binary uses its own share of them

use std::path::PathBuf;
use std::process::Command;

/// The `alight` binary under test.
pub fn alight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alight"))
}

/// A fresh temporary folder for one test.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("alight-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `c`, which must succeed.
pub fn run_ok(c: &mut Command) -> std::process::Output {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Renders `count` frames of `kind` from `seed` at two rays a pixel into `dir`, with the
/// `extra` options.
pub fn render(kind: &str, seed: u64, dir: &std::path::Path, count: u32, extra: &[&str]) {
    run_ok(
        alight()
            .args(["render", kind, "--count", &count.to_string()])
            .args(["--seed", &seed.to_string(), "--supersample", "2", "--out"])
            .arg(dir)
            .args(extra),
    );
}

/// Runs `c`, which must succeed, and parses its standard output as JSON Lines.
pub fn json_lines(c: &mut Command) -> Vec<serde_json::Value> {
    let out = run_ok(c);
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// A file `DIR/broken.png` that starts as a PNG and is not one.
pub fn broken_png(dir: &std::path::Path) -> PathBuf {
    let bad = dir.join("broken.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    bad
}

/// The contract for bad input: exit 2 and one line on standard error naming `what`.
pub fn assert_fails_naming(out: &std::process::Output, what: &str) {
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(what) && err.lines().count() == 1, "{err}");
}

/// Runs `subcommand --json --camera DIR/camera.toml DIR/0000.png broken.png` and checks the
/// contract for a bad input among good ones: exit 2, one line on standard error naming the bad
/// file, and the good frame's JSON line still printed.
pub fn assert_bad_file_reported(subcommand: &str, dir: &std::path::Path) {
    let bad = broken_png(dir);
    let out = alight()
        .args([subcommand, "--json", "--camera"])
        .arg(dir.join("camera.toml"))
        .arg(dir.join("0000.png"))
        .arg(&bad)
        .output()
        .unwrap();
    assert_fails_naming(&out, "broken.png");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).lines().count(),
        1,
        "the good frame's line"
    );
}

/// The contract of a flight's `report.html`: one self-contained page (no file or address it
/// loads), its data inline: the summary rounded with units, ticks at 10 a second over the
/// flight, frames with their overlays. Returns the data.
pub fn report_data(out: &std::path::Path) -> serde_json::Value {
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for outside in ["src=\"", "href=\"", "http://", "https://"] {
        assert!(!html.contains(outside), "report.html loads {outside}");
    }
    let key = "window.ALIGHT_REPORT = ";
    let start = html.find(key).unwrap() + key.len();
    let end = start + html[start..].find(";</script>").unwrap();
    let data: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rows = data["summary"].as_array().unwrap();
    assert_eq!(rows[0][1], summary["outcome"]);
    for r in rows {
        // rounded: no value with more than three decimals
        let v = r[1].as_str().unwrap();
        let decimals = v.split_once('.').map_or(0, |(_, d)| {
            d.chars().take_while(char::is_ascii_digit).count()
        });
        assert!(decimals <= 3, "{r}");
    }
    let duration = summary["duration_s"].as_f64().unwrap();
    let ticks = data["ticks"].as_array().unwrap().len() as f64;
    assert!(
        (ticks - duration * 10.0).abs() <= 2.0,
        "{ticks} ticks over {duration} s"
    );
    assert!(!data["frames"].as_array().unwrap().is_empty());
    data
}
