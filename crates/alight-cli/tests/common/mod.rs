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

/// Runs `c`, which must succeed, and parses its standard output as JSON Lines.
pub fn json_lines(c: &mut Command) -> Vec<serde_json::Value> {
    let out = run_ok(c);
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}
