//! Output folders and the files written into them: JSON, CSV rows, per-tick logs.

use anyhow::{Context, Result};
use serde_json::Value;
use std::io::Write;
use std::path::Path;

/// The output folder, created.
pub fn create_out(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create output folder", out.display()))
}

type Writer = std::io::BufWriter<std::fs::File>;

/// The per-tick logs `log.csv` and `log.jsonl` in `out`, created.
pub fn log_writers(out: &Path) -> Result<(Writer, Writer)> {
    let open = |name: &str| -> Result<Writer> {
        let path = out.join(name);
        let f = std::fs::File::create(&path).with_context(|| format!("{}", path.display()))?;
        Ok(std::io::BufWriter::new(f))
    };
    Ok((open("log.csv")?, open("log.jsonl")?))
}

/// Writes `value` as pretty JSON to `out/name`.
pub fn write_json(out: &Path, name: &str, value: &serde_json::Value) -> Result<()> {
    std::fs::write(out.join(name), serde_json::to_string_pretty(value)?)
        .with_context(|| format!("{}: cannot write {name}", out.display()))
}

/// `runs.csv`: one row per run, the `keys` of its summary.
pub fn write_csv(out: &Path, rows: &[Value], keys: &[&str]) -> Result<()> {
    let path = out.join("runs.csv");
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&path).with_context(|| format!("{}", path.display()))?,
    );
    writeln!(f, "{}", keys.join(","))?;
    for r in rows {
        let cells: Vec<String> = keys
            .iter()
            .map(|k| match &r[*k] {
                Value::Null => String::new(),
                Value::String(s) => s.clone(),
                v => v.to_string(),
            })
            .collect();
        writeln!(f, "{}", cells.join(","))?;
    }
    f.flush()?;
    Ok(())
}
